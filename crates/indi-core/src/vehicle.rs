//! Vehicle model: mass, inertia and the rotor effectiveness matrices G1, G2 of eqs. (5)–(7).
//!
//! ## Motor layout implied by eq. (6)
//! Body frame FRD (x forward, y right, z down). A rotor at body position (x, y) producing thrust
//! `k_τ ω²` along −b_z exerts the moment `(−y, x, 0)·k_τ ω²`. Matching the signs of the first two
//! rows of G1 gives
//!
//! | motor | position (x, y) | spin seen from above | yaw reaction (row 3) |
//! |---|---|---|---|
//! | 1 | front-left  (+l_x, −l_y) | clockwise         | −k_μz ω₁² |
//! | 2 | front-right (+l_x, +l_y) | counter-clockwise | +k_μz ω₂² |
//! | 3 | rear-right  (−l_x, +l_y) | clockwise         | −k_μz ω₃² |
//! | 4 | rear-left   (−l_x, −l_y) | counter-clockwise | +k_μz ω₄² |
//!
//! i.e. motors are numbered clockwise seen from above starting front-left. A rotor spinning
//! clockwise seen from above has its angular momentum along +z (down); the drag torque the
//! body feels is opposite, −z, hence the −k_μz of motors 1 and 3, and accelerating it takes
//! −J_rz ω̇ from the body: row 3 of G2, eq. (7).
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use crate::error::check;
use crate::{c, ConfigError, Real};

/// Raw vehicle parameters, as a user writes them down. Validate with [`Quadrotor::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorParams<T> {
    /// Vehicle mass m \[kg\].
    pub mass_kg: T,
    /// Full inertia tensor J about the centre of mass in body axes [kg·m²]; symmetric positive definite.
    pub inertia_kg_m2: Matrix3<T>,
    /// Moment arm l_x along b_x from the centre of mass to each rotor axis \[m\] (Fig. 1).
    pub l_x_m: T,
    /// Moment arm l_y along b_y \[m\].
    pub l_y_m: T,
    /// Rotor thrust coefficient k_τ: thrust = k_τ ω² [N/(rad/s)²].
    pub k_tau_n_s2_rad2: T,
    /// Rotor drag-torque coefficient k_μz: torque = k_μz ω² [N·m/(rad/s)²].
    pub k_mu_z_nm_s2_rad2: T,
    /// Rotor + propeller moment of inertia about its axis J_rz [kg·m²], eq. (7).
    pub j_rz_kg_m2: T,
    /// Lowest commanded motor speed (idle) [rad/s].
    pub omega_min_rad_s: T,
    /// Highest motor speed [rad/s].
    pub omega_max_rad_s: T,
    /// Coefficients `[c0, c1, c2]` of the PWM polynomial p(ω) = c0 + c1 ω + c2 ω² of eq. (35)
    /// (ζ is a normalised PWM duty, dimensionless; c1 in s/rad, c2 in s²/rad²).
    pub pwm_poly: [T; 3],
    /// Lowest PWM command ζ_min (normalised duty).
    pub pwm_min: T,
    /// Highest PWM command ζ_max (normalised duty).
    pub pwm_max: T,
    /// First-order time constant τ_m of the motors' speed response \[s\]. Used as the
    /// finite-difference interval Δt of eq. (34) unless the controller configuration overrides
    /// it (see `docs/controller-step.md`, "Δt of eq. 34").
    pub motor_time_constant_s: T,
}

impl QuadrotorParams<f64> {
    /// The documented default vehicle, modelled on the paper's 980 g quadrotor (Sec. IV-A).
    ///
    /// | parameter | value | source / reasoning |
    /// |---|---|---|
    /// | m | 0.980 kg | paper, Sec. IV-A |
    /// | J | diag(6.0, 6.5, 11.0)·10⁻³ kg·m² | scaled from RotorPy's hummingbird (0.5 kg, 3.7/3.7/7.0·10⁻³) to a 1 kg, 250 mm-class frame carrying a Jetson TX2 (heavier along x) |
    /// | l_x = l_y | 0.0884 m | 250 mm motor-to-motor diagonal X frame: 0.125 m · cos 45° |
    /// | k_τ | 1.25·10⁻⁶ N/(rad/s)² | 6-inch propeller class; 7.2 N per rotor at ω_max |
    /// | k_μz | 2.0·10⁻⁸ N·m/(rad/s)² | k_μz/k_τ = 0.016 m, typical for 6-inch props |
    /// | J_rz | 1.0·10⁻⁵ kg·m² | 6-inch prop (≈ 5·10⁻⁶) plus motor bell |
    /// | ω_min, ω_max | 200, 2400 rad/s | idle speed; 2300 KV motor on 4S under load |
    /// | p(ω) | 0.04 + 2.5·10⁻⁴ ω + 5·10⁻⁸ ω² | a plausible static-test regression; p(ω_hover ≈ 1386) ≈ 0.48, p(ω_max) ≈ 0.93 leaves ≈ 7 % for battery sag |
    /// | ζ range | [0, 1] | normalised duty |
    /// | τ_m | 0.030 s | 1 kg-class motors: 20–40 ms (INDIflight 25–40 ms, UZH agile_flight 33 ms) |
    ///
    /// Thrust-to-weight at ω_max: 4·7.2 N / (0.98·9.81 N) ≈ 3.0, i.e. ≈ 29 m/s² of specific
    /// thrust, against the 19 m/s² the k = 1.125 flight of Table II needs: ≥ 2 g plus a third
    /// of the thrust left for moments.
    pub fn paper_default() -> Self {
        QuadrotorParams {
            mass_kg: 0.980,
            inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(6.0e-3, 6.5e-3, 11.0e-3)),
            l_x_m: 0.0884,
            l_y_m: 0.0884,
            k_tau_n_s2_rad2: 1.25e-6,
            k_mu_z_nm_s2_rad2: 2.0e-8,
            j_rz_kg_m2: 1.0e-5,
            omega_min_rad_s: 200.0,
            omega_max_rad_s: 2400.0,
            pwm_poly: [0.04, 2.5e-4, 5.0e-8],
            pwm_min: 0.0,
            pwm_max: 1.0,
            motor_time_constant_s: 0.030,
        }
    }

    /// A 5-inch racing quadrotor modelled on the TCST vehicle (Tal & Karaman, IEEE TCST 29(3),
    /// 2021, Sec. V-A: 609 g, adjacent motors 18 cm apart, F40 Pro II 2400 KV motors, Gemfan
    /// Hulkie 5055 propellers, one 4S LiPo). "Agilicious" below is the 0.752 kg 5-inch racing
    /// platform of Foehn et al., *Science Robotics* 7(67), 2022 (uzh-rpg/agilicious, as
    /// transcribed into a RotorPy parameter file: J = diag(2.5, 2.1, 4.3)·10⁻³ kg·m², rotors at
    /// (±0.075, ±0.10) m, thrust map 1.5625·10⁻⁶ N/(rad/s)², κ = 0.022 m, τ_m = 33 ms,
    /// ω ∈ [150, 2800] rad/s).
    ///
    /// | parameter | value | source / reasoning |
    /// |---|---|---|
    /// | m | 0.609 kg | TCST, Sec. V-A ("total flying mass is 609 g") |
    /// | J | diag(2.0, 2.0, 3.6)·10⁻³ kg·m² | Agilicious scaled by m l²: J_xx ∝ m l_y², J_yy ∝ m l_x², J_zz ∝ m (l_x² + l_y²) to 0.609 kg and l = 0.09 m gives 1.64 / 2.45 / 3.61·10⁻³; roll and pitch set to their mean because the TCST frame is square |
    /// | l_x = l_y | 0.09 m | TCST: adjacent motors 18 cm apart, an X frame with the motors on a square: half of 18 cm on each axis |
    /// | k_τ | 1.5625·10⁻⁶ N/(rad/s)² | Agilicious thrust map (5-inch propellers); 12.25 N per rotor at ω_max |
    /// | k_μz | 3.4375·10⁻⁸ N·m/(rad/s)² | Agilicious κ = k_μz/k_τ = 0.022 m |
    /// | J_rz | 5.5·10⁻⁶ kg·m² | assumption, because no source gives it: a ≈ 4.3 g three-blade 5-inch propeller as three 63.5 mm rods, (1/3) m r² ≈ 5.8·10⁻⁶, less for tapered blades (≈ 3.5·10⁻⁶), plus a ≈ 10 g 2306 bell at 14 mm (≈ 2·10⁻⁶) |
    /// | ω_min, ω_max | 150, 2800 rad/s | Agilicious; 2800 rad/s = 26 700 rpm, 2400 KV at ≈ 11 V: a 4S pack under full load |
    /// | p(ω) | 0.03 + 2.7·10⁻⁴ ω + 1.84·10⁻⁸ ω² | c1 ≈ 1/(K_V V_nom) = 1/(251.3 rad/s/V · 14.8 V) = 2.69·10⁻⁴ (2400 KV on the simulator's 14.8 V nominal 4S); c0 = 0.03 an assumption (ESC start-up offset); c2 so that p(ω_max) = 0.93, the default vehicle's 7 % headroom for battery sag; p(ω_hover ≈ 978) ≈ 0.31 |
    /// | ζ range | [0, 1] | normalised duty |
    /// | τ_m | 0.033 s | Agilicious and UZH agile_flight (33 ms); inside the 25–40 ms of INDIflight's 5-inch profiles |
    ///
    /// Thrust-to-weight at ω_max: 4·12.25 N / (0.609·9.81 N) ≈ 8.2 (a 5-inch racer), i.e.
    /// ≈ 80 m/s² of specific thrust, of which the pre-flight check lets a reference use 85 %.
    ///
    /// Build it with `Quadrotor::new(QuadrotorParams::racer())` (valid: checked by a unit test).
    /// There is deliberately no `Quadrotor::racer()` next to [`Quadrotor::paper_default`]: a
    /// second f64 preset built through the same private constructor kept LLVM from folding
    /// the default vehicle into constants in the hard-float f32 firmware, which then linked
    /// f64 soft-float routines (`embedded/check_elf.py` refuses any).
    pub fn racer() -> Self {
        QuadrotorParams {
            mass_kg: 0.609,
            inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(2.0e-3, 2.0e-3, 3.6e-3)),
            l_x_m: 0.09,
            l_y_m: 0.09,
            k_tau_n_s2_rad2: 1.5625e-6,
            k_mu_z_nm_s2_rad2: 3.4375e-8,
            j_rz_kg_m2: 5.5e-6,
            omega_min_rad_s: 150.0,
            omega_max_rad_s: 2800.0,
            pwm_poly: [0.03, 2.7e-4, 1.84e-8],
            pwm_min: 0.0,
            pwm_max: 1.0,
            motor_time_constant_s: 0.033,
        }
    }
}

impl<T: Real> QuadrotorParams<T> {
    /// Converts the parameters to another scalar type (e.g. the f64 default to f32).
    pub fn cast<U: Real>(&self) -> QuadrotorParams<U> {
        let cv = |x: T| -> U { nalgebra::convert(check::to_f64(x)) };
        QuadrotorParams {
            mass_kg: cv(self.mass_kg),
            inertia_kg_m2: self.inertia_kg_m2.map(cv),
            l_x_m: cv(self.l_x_m),
            l_y_m: cv(self.l_y_m),
            k_tau_n_s2_rad2: cv(self.k_tau_n_s2_rad2),
            k_mu_z_nm_s2_rad2: cv(self.k_mu_z_nm_s2_rad2),
            j_rz_kg_m2: cv(self.j_rz_kg_m2),
            omega_min_rad_s: cv(self.omega_min_rad_s),
            omega_max_rad_s: cv(self.omega_max_rad_s),
            pwm_poly: self.pwm_poly.map(cv),
            pwm_min: cv(self.pwm_min),
            pwm_max: cv(self.pwm_max),
            motor_time_constant_s: cv(self.motor_time_constant_s),
        }
    }
}

/// A validated vehicle model with the effectiveness matrices of eqs. (6), (7) precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadrotor<T> {
    params: QuadrotorParams<T>,
    inertia_inv: Matrix3<T>,
    g1: Matrix4<T>,
    g1_inv: Matrix4<T>,
    g2: Matrix4<T>,
    /// Residual scale of eq. (34), `Σⱼ |G1ᵢⱼ| ω_max²` per row (N·m or N).
    residual_scale: Vector4<T>,
}

impl<T: Real> Quadrotor<T> {
    /// Validates the parameters: m, l_x, l_y, k_τ, k_μz > 0; J_rz ≥ 0; J finite, symmetric and
    /// positive definite; 0 ≤ ω_min < ω_max; ζ_min < ζ_max; τ_m > 0; p(ω) finite and increasing
    /// on [ω_min, ω_max].
    pub fn new(p: QuadrotorParams<T>) -> Result<Self, ConfigError> {
        check::positive("mass_kg", p.mass_kg)?;
        for x in p.inertia_kg_m2.iter() {
            check::finite("inertia_kg_m2", *x)?;
        }
        let asym = (p.inertia_kg_m2 - p.inertia_kg_m2.transpose()).abs().max();
        let scale = p.inertia_kg_m2.abs().max();
        if asym > scale * c::<T>(1e-6) {
            return Err(ConfigError::NotSymmetric {
                param: "inertia_kg_m2",
                asymmetry: check::to_f64(asym),
            });
        }
        let sym = (p.inertia_kg_m2 + p.inertia_kg_m2.transpose()) * c::<T>(0.5);
        if sym.cholesky().is_none() {
            return Err(ConfigError::NotPositiveDefinite {
                param: "inertia_kg_m2",
            });
        }
        check::positive("l_x_m", p.l_x_m)?;
        check::positive("l_y_m", p.l_y_m)?;
        check::positive("k_tau_n_s2_rad2", p.k_tau_n_s2_rad2)?;
        check::positive("k_mu_z_nm_s2_rad2", p.k_mu_z_nm_s2_rad2)?;
        check::non_negative("j_rz_kg_m2", p.j_rz_kg_m2)?;
        check::non_negative("omega_min_rad_s", p.omega_min_rad_s)?;
        check::ordered(
            "omega_min_rad_s/omega_max_rad_s",
            p.omega_min_rad_s,
            p.omega_max_rad_s,
        )?;
        check::ordered("pwm_min/pwm_max", p.pwm_min, p.pwm_max)?;
        check::positive("motor_time_constant_s", p.motor_time_constant_s)?;
        for x in p.pwm_poly {
            check::finite("pwm_poly", x)?;
        }
        // dp/dω = c1 + 2 c2 ω is affine: positive on the interval iff positive at both ends.
        for w in [p.omega_min_rad_s, p.omega_max_rad_s] {
            if p.pwm_poly[1] + c::<T>(2.0) * p.pwm_poly[2] * w <= T::zero() {
                return Err(ConfigError::NotMonotonic {
                    param: "pwm_poly",
                    at: check::to_f64(w),
                });
            }
        }
        let mut params = p;
        params.inertia_kg_m2 = sym;
        Ok(Self::build(params))
    }

    /// G1 of eq. (6) and G2 of eq. (7) from the parameters.
    fn effectiveness_matrices(p: &QuadrotorParams<T>) -> (Matrix4<T>, Matrix4<T>) {
        let (lx, ly, kt, km, jr) = (
            p.l_x_m,
            p.l_y_m,
            p.k_tau_n_s2_rad2,
            p.k_mu_z_nm_s2_rad2,
            p.j_rz_kg_m2,
        );
        #[rustfmt::skip]
        let g1 = Matrix4::new(
            ly * kt, -ly * kt, -ly * kt,  ly * kt,
            lx * kt,  lx * kt, -lx * kt, -lx * kt,
            -km,      km,      -km,       km,
            -kt,     -kt,      -kt,      -kt,
        );
        let z = T::zero();
        #[rustfmt::skip]
        let g2 = Matrix4::new(
            z,   z,  z,   z,
            z,   z,  z,   z,
            -jr, jr, -jr, jr,
            z,   z,  z,   z,
        );
        (g1, g2)
    }

    /// Precomputes J⁻¹, G1, G2 from parameters already validated.
    fn build(params: QuadrotorParams<T>) -> Self {
        let p = params;
        let inertia_inv = p
            .inertia_kg_m2
            .try_inverse()
            .unwrap_or_else(Matrix3::identity);
        let (g1, g2) = Self::effectiveness_matrices(&p);
        // G1 is invertible whenever l_x, l_y, k_τ, k_μz > 0 (its rows are orthogonal).
        let g1_inv = g1.try_inverse().unwrap_or_else(Matrix4::zeros);
        let w_max2 = params.omega_max_rad_s * params.omega_max_rad_s;
        let residual_scale = Vector4::from_fn(|i, _| g1.row(i).abs().sum() * w_max2);
        Quadrotor {
            params,
            inertia_inv,
            g1,
            g1_inv,
            g2,
            residual_scale,
        }
    }

    /// The validated parameters (inertia symmetrised).
    pub fn params(&self) -> &QuadrotorParams<T> {
        &self.params
    }
    /// m \[kg\].
    pub fn mass_kg(&self) -> T {
        self.params.mass_kg
    }
    /// J [kg·m²].
    pub fn inertia(&self) -> &Matrix3<T> {
        &self.params.inertia_kg_m2
    }
    /// J⁻¹ [1/(kg·m²)].
    pub fn inertia_inv(&self) -> &Matrix3<T> {
        &self.inertia_inv
    }
    /// Eq. (6): G1, mapping ω°² to [μ; T].
    pub fn g1(&self) -> &Matrix4<T> {
        &self.g1
    }
    /// G1⁻¹, mapping [μ; T] to the squared speeds ω°² of a steady state.
    pub fn g1_inv(&self) -> &Matrix4<T> {
        &self.g1_inv
    }
    /// Per-row scale of the eq. (34) residual, `Σⱼ |G1ᵢⱼ| ω_max²` (N·m for the moment rows,
    /// N for the thrust row), computed once here instead of in every inversion.
    pub fn residual_scale(&self) -> &Vector4<T> {
        &self.residual_scale
    }
    /// Eq. (7): G2, mapping ω̇ to [μ; T] (rotor spin-up reaction on yaw).
    pub fn g2(&self) -> &Matrix4<T> {
        &self.g2
    }
    /// Motor speed bounds `(ω_min, ω_max)` [rad/s].
    pub fn omega_bounds(&self) -> (T, T) {
        (self.params.omega_min_rad_s, self.params.omega_max_rad_s)
    }

    /// Eq. (5): `[μ; T] = G1 ω°² + G2 ω̇`. Returns (μ [N·m], T \[N\], negative upward).
    /// G2 of eq. (7) is zero but for its yaw row, so only that row is multiplied.
    pub fn wrench(
        &self,
        omega_rad_s: &Vector4<T>,
        omega_dot_rad_s2: &Vector4<T>,
    ) -> (Vector3<T>, T) {
        let mut w = self.g1 * omega_rad_s.component_mul(omega_rad_s);
        w[2] += self.g2.row(2).transpose().dot(omega_dot_rad_s2);
        (Vector3::new(w[0], w[1], w[2]), w[3])
    }

    /// Speed of every motor at hover, `sqrt(m g / (4 k_τ))` [rad/s].
    pub fn hover_speed_rad_s(&self, g_m_s2: T) -> T {
        (self.params.mass_kg * g_m_s2 / (c::<T>(4.0) * self.params.k_tau_n_s2_rad2)).fsqrt()
    }

    /// p(ω) of eq. (35), the static PWM that gives speed ω (normalised duty).
    pub fn pwm_of_speed(&self, omega_rad_s: T) -> T {
        let [c0, c1, c2] = self.params.pwm_poly;
        c0 + omega_rad_s * (c1 + omega_rad_s * c2)
    }

    /// p⁻¹(ζ): the steady-state speed \[rad/s\] an ESC that follows eq. (35)'s p exactly gives
    /// for duty ζ at the voltage p was measured at ([`speed_of_pwm_poly`]; no speed bounds
    /// applied). At battery voltage V the speed of such an ESC scales as V/V_nom (speed ∝ applied
    /// voltage, ζ·V, for a BLDC motor with small winding resistance), so a plant written
    /// around the controller should map ζ to `speed_of_pwm(ζ) · V/V_nom`.
    pub fn speed_of_pwm(&self, pwm: T) -> T {
        speed_of_pwm_poly(self.params.pwm_poly, pwm)
    }
}

/// The speed ω ≥ 0 with `c0 + c1 ω + c2 ω² = ζ` on the increasing branch of the polynomial
/// \[rad/s\]: 0 at or below the dead band ζ ≤ c0, the vertex `−c1/(2 c2)` beyond a downward
/// parabola's top, else `2 (ζ − c0) / (c1 + √(c1² + 4 c2 (ζ − c0)))` (the root without
/// cancellation, valid for c2 = 0 too). NaN for a NaN ζ.
pub fn speed_of_pwm_poly<T: Real>(poly: [T; 3], pwm: T) -> T {
    let [c0, c1, c2] = poly;
    let dz = pwm - c0;
    if dz <= T::zero() {
        return if dz.is_nan_value() { dz } else { T::zero() };
    }
    let disc = c1 * c1 + c::<T>(4.0) * c2 * dz;
    if disc <= T::zero() {
        return -c1 / (c::<T>(2.0) * c2);
    }
    c::<T>(2.0) * dz / (c1 + disc.fsqrt())
}

impl Quadrotor<f64> {
    /// The default vehicle of [`QuadrotorParams::paper_default`].
    pub fn paper_default() -> Self {
        // Valid by construction (checked by `default_vehicle_is_valid_and_has_two_g_margin`).
        Quadrotor::build(QuadrotorParams::paper_default())
    }
}

/// Adaptive INDI ([`crate::adaptive`], cargo feature `adaptive`): the model with estimated
/// rotor effectiveness.
#[cfg(feature = "adaptive")]
impl<T: Real> Quadrotor<T> {
    /// The nominal model of these parameters (G1, G2 of eqs. (6), (7) as [`Quadrotor::new`]
    /// builds them), whatever effectiveness scales this one carries.
    pub fn nominal(&self) -> Self {
        Self::build(self.params)
    }

    /// The nominal G1 of eq. (6) and G2 of eq. (7) of these parameters, whatever effectiveness
    /// scales this model carries (no inverse computed).
    pub fn nominal_g1_g2(&self) -> (Matrix4<T>, Matrix4<T>) {
        Self::effectiveness_matrices(&self.params)
    }

    /// The model with column i of the nominal G1 (eq. (6)) scaled by the estimated rotor scale
    /// η_i ([`crate::adaptive`]: k_τ,i and k_μz,i alike), G1⁻¹ and the residual scale of
    /// eq. (34) recomputed; G2 (eq. (7)) nominal. Idempotent: it always starts from the nominal
    /// model.
    ///
    /// G1⁻¹ in closed form: the rows r_k of the nominal G1 are orthogonal, so
    /// `G1ₙ⁻¹ = G1ₙᵀ diag(1/‖r_k‖²)`, and `(G1ₙ diag(η))⁻¹ = diag(1/η) G1ₙ⁻¹`. Unchanged
    /// (`*self`) unless every scale is finite and positive (the estimator keeps them in
    /// \[0.25, 2\]).
    pub fn with_rotor_scales(&self, eta: &Vector4<T>) -> Self {
        if !eta.iter().all(|x| x.is_finite() && *x > T::zero()) {
            return *self;
        }
        let (g1n, g2n) = Self::effectiveness_matrices(&self.params);
        let inv_row_norm2 = Vector4::from_fn(|k, _| T::one() / g1n.row(k).norm_squared());
        let inv_eta = eta.map(|x| T::one() / x);
        let g1_inv = Matrix4::from_fn(|i, k| g1n[(k, i)] * inv_row_norm2[k] * inv_eta[i]);
        let g1 = Matrix4::from_fn(|k, i| g1n[(k, i)] * eta[i]);
        let w_max2 = self.params.omega_max_rad_s * self.params.omega_max_rad_s;
        // `g2: g2n` equals self.g2 (nothing scales G2), but this form is the cheapest measured on
        // the Cortex-M4F with adaptation on (embedded/run.sh: 5106 instructions per step; without
        // the assignment 5309, all fields written out 5305, field assignments 5341). Its
        // "delete field g2" mutant is therefore equivalent (docs/testing.md).
        Quadrotor {
            g1,
            g1_inv,
            g2: g2n,
            residual_scale: Vector4::from_fn(|i, _| g1.row(i).abs().sum() * w_max2),
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    #[cfg(feature = "adaptive")]
    #[test]
    fn scaled_effectiveness_inverse_is_exact_and_starts_from_nominal() {
        let q = Quadrotor::<f64>::new(QuadrotorParams::paper_default()).unwrap();
        let eta = Vector4::new(0.7, 1.3, 0.25, 2.0);
        let s = q.with_rotor_scales(&eta);
        assert!((s.g1_inv() * s.g1() - Matrix4::identity()).abs().max() < 1e-12);
        assert!((s.g1()[(0, 0)] - 0.7 * q.g1()[(0, 0)]).abs() < 1e-18);
        assert!((s.g1()[(2, 1)] - 1.3 * q.g1()[(2, 1)]).abs() < 1e-18);
        assert_eq!(s.g2(), q.g2());
        // The residual scale of eq. (34), Σ_j |G1[i, j]| ω_max², of the scaled matrix.
        let w2 = q.params().omega_max_rad_s.powi(2);
        for i in 0..4 {
            let want: f64 = (0..4).map(|j| q.g1()[(i, j)].abs() * eta[j]).sum::<f64>() * w2;
            assert!(
                (s.residual_scale()[i] - want).abs() < 1e-12 * want,
                "row {i}"
            );
        }
        // Idempotent: scaling an adapted model starts again from the nominal one.
        assert_eq!(s.with_rotor_scales(&eta), s);
        let n = s.with_rotor_scales(&Vector4::repeat(1.0));
        assert!((n.g1_inv() - q.g1_inv()).abs().max() < 1e-12 * q.g1_inv().abs().max());
        assert_eq!(s.nominal(), q);
        // A non-positive or non-finite scale leaves the model as it is.
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(s.with_rotor_scales(&Vector4::new(bad, 1.0, 1.0, 1.0)), s);
        }
    }

    use super::*;

    #[test]
    fn default_vehicle_is_valid_and_has_two_g_margin() {
        let q = Quadrotor::new(QuadrotorParams::paper_default()).unwrap();
        let p = q.params();
        let t_max = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s.powi(2);
        let spec_thrust_max = t_max / p.mass_kg;
        assert!(spec_thrust_max > 2.0 * 9.81 + 5.0, "{spec_thrust_max}");
        // p(ω_max) must be reachable within the PWM range, with headroom.
        assert!(q.pwm_of_speed(p.omega_max_rad_s) < p.pwm_max);
    }

    /// Thrust per rotor at ω_max, T/W, hover speed and the PWM it needs, and the inertia
    /// against bounds from the mass and the arms alone.
    #[test]
    fn racer_is_consistent() {
        let g = crate::STANDARD_GRAVITY_M_S2;
        let q = Quadrotor::new(QuadrotorParams::racer()).unwrap();
        let p = q.params();
        let t_w = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s.powi(2) / (p.mass_kg * g);
        assert!(t_w >= 4.0, "T/W {t_w}");
        // Hover well inside the speed range, leaving room for 3 g (√3 ω_hover) below ω_max.
        let w_h = q.hover_speed_rad_s(g);
        assert!(w_h > 2.0 * p.omega_min_rad_s, "{w_h}");
        assert!(3.0f64.sqrt() * w_h < 0.7 * p.omega_max_rad_s, "{w_h}");
        // PWM: hover and ω_max reachable inside the duty range, with headroom at ω_max.
        let (z_h, z_max) = (q.pwm_of_speed(w_h), q.pwm_of_speed(p.omega_max_rad_s));
        assert!(
            p.pwm_min < z_h && z_h < z_max && z_max < p.pwm_max,
            "{z_h} {z_max}"
        );
        // The 18 cm between adjacent motors: 2 l_y (front pair) and 2 l_x (left pair).
        assert!((2.0 * p.l_y_m - 0.18).abs() < 1e-12 && (2.0 * p.l_x_m - 0.18).abs() < 1e-12);
        // Inertia: J_zz ≤ J_xx + J_yy (perpendicular-axis bound, equality for a flat body);
        // roll/pitch between a quarter of and all the mass at the arm's distance, m l².
        let j = p.inertia_kg_m2;
        assert!(j[(2, 2)] <= j[(0, 0)] + j[(1, 1)]);
        for (jj, l) in [(j[(0, 0)], p.l_y_m), (j[(1, 1)], p.l_x_m)] {
            let ml2 = p.mass_kg * l * l;
            assert!(0.25 * ml2 <= jj && jj <= ml2, "{jj} vs m l² = {ml2}");
        }
        // The default vehicle passes the same inertia bounds (the bounds are not racer-made).
        let d = QuadrotorParams::paper_default();
        let ml2 = d.mass_kg * d.l_y_m * d.l_y_m;
        assert!(0.25 * ml2 <= d.inertia_kg_m2[(0, 0)] && d.inertia_kg_m2[(0, 0)] <= ml2);
    }

    #[test]
    fn layout_matches_eq6() {
        let q = Quadrotor::paper_default();
        let z = Vector4::zeros();
        // Only motor 1 (front-left): positive roll (right side down) and positive pitch (nose up).
        let (mu, t) = q.wrench(&Vector4::new(1000.0, 0.0, 0.0, 0.0), &z);
        assert!(mu[0] > 0.0 && mu[1] > 0.0 && mu[2] < 0.0 && t < 0.0);
        // Moment from a force at a point: r × F with r = (l_x, −l_y, 0), F = (0, 0, −k ω²).
        let f = -q.params().k_tau_n_s2_rad2 * 1.0e6;
        let r = Vector3::new(0.0884, -0.0884, 0.0);
        let m = r.cross(&Vector3::new(0.0, 0.0, f));
        assert!((m[0] - mu[0]).abs() < 1e-12 && (m[1] - mu[1]).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_parameters() {
        let mut p = QuadrotorParams::paper_default();
        p.mass_kg = -1.0;
        assert_eq!(Quadrotor::new(p).unwrap_err().param(), "mass_kg");
        let mut p = QuadrotorParams::paper_default();
        p.inertia_kg_m2[(0, 1)] = 1e-3;
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::NotSymmetric { .. })
        ));
        let mut p = QuadrotorParams::paper_default();
        p.inertia_kg_m2[(2, 2)] = -1e-3;
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::NotPositiveDefinite { .. })
        ));
        let mut p = QuadrotorParams::paper_default();
        p.omega_min_rad_s = 3000.0;
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::BoundsOrder { .. })
        ));
        // Equal bounds are refused too (the doc's "ω_min < ω_max"): no speed range to allocate in.
        let mut p = QuadrotorParams::paper_default();
        p.omega_min_rad_s = p.omega_max_rad_s;
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::BoundsOrder { .. })
        ));
        let mut p = QuadrotorParams::paper_default();
        p.pwm_poly = [0.0, -1.0, 0.0];
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::NotMonotonic { .. })
        ));
        let mut p = QuadrotorParams::paper_default();
        p.k_tau_n_s2_rad2 = f64::NAN;
        assert!(matches!(
            Quadrotor::new(p),
            Err(ConfigError::NonFinite { .. })
        ));
    }
}
