//! Equations of motion of the plant: eqs. (1)–(4) of the paper with the rotor model of
//! eqs. (5)–(7) written per rotor, first-order motors, and the unmodelled aerodynamics and
//! disturbances as f_ext, μ_ext. Attitude is a quaternion (never Euler angles).
//!
//! State x = (x, v, q, Ω, ω, θ_r):
//! * (1) `ẋ = v`
//! * (2) `v̇ = g i_z + (R (−T b̂_z) + f_aero + f_dist) / m`, `T = Σ k_τ,i ωᵢ²` (thrust along −b_z)
//! * (3) on SO(3): `q̇ = ½ q ⊗ (0, Ω)`
//! * (4) `J Ω̇ = μ + μ_ext − Ω × (J Ω + h_r)`, with the rotor angular momentum
//!   `h_r = J_rz Σ sᵢ ωᵢ b̂_z` (sᵢ = +1 for the clockwise rotors 1, 3, whose momentum points
//!   down) — the rotor gyroscopic term, which the paper's model omits (switchable);
//!   `μ = Σ rᵢ × (0, 0, −k_τ,i ωᵢ²) + Σ (−sᵢ k_μz,i ωᵢ² − sᵢ J_rz ω̇ᵢ) b̂_z`: the rows 1–3 of
//!   G1 ω°² + G2 ω̇ (eqs. (5)–(7)) with the true coefficients, rotor positions rᵢ relative to the
//!   true centre of mass and the **true** ω̇.
//! * motors `ω̇ᵢ = (ω_ss,i − ωᵢ) / τ(ωᵢ, sign(ω_ss,i − ωᵢ))` (ω_ss from the ESC, held over a
//!   plant step) with an asymmetric, speed-dependent time constant
//!   `τ(ω, dir) = τ_m · r_dir · clamp((ω_ref/ω)^e, 0.5, 2)`: ω_ref the true vehicle's hover speed
//!   `√(m g / Σ k_τ,i)`; r_up = 2/(1+r), r_down = 2r/(1+r) with r = τ_down/τ_up
//!   (`PlantOptions::motor_spin_down_ratio`, default 1.3), so that their mean is τ_m; e =
//!   `PlantOptions::motor_tau_speed_exponent` (default 0.5). Physical reasoning: a
//!   voltage-driven BLDC with quadratic propeller load `k ω²` has the small-signal time
//!   constant `J / (2 k ω + k_e k_t / R)` — between ∝ 1/ω (load-dominated) and constant
//!   (back-EMF-dominated) — hence 0 ≤ e ≤ 1, and e = 0.5 half-way; spin-down is slower because
//!   a non-braking ESC lets only the propeller load decelerate the rotor. RotorPy and most
//!   simulators use a constant symmetric τ_m (r = 1, e = 0, [`crate::PlantOptions::ideal`]);
//!   then this is exactly the earlier first-order model `(ω_ss − ω)/τ_m`, bit for bit.
//! * rotor angles `θ̇_r,i = ωᵢ` (read by the optical encoders, see `sensors::encoder`).
//! * propeller damage ([`crate::fault::RotorFault`]): from its onset, ωᵢ² in the thrust of (2)
//!   and in the G1 moments of (4) is multiplied by the rotor's effectiveness ηᵢ(t), i.e.
//!   k_τ,i and k_μz,i are scaled by ηᵢ; the J_rz ω̇ᵢ term and the motor dynamics are kept.
use nalgebra::{Matrix3, Matrix3x4, Quaternion, Vector3, Vector4};

use crate::aero::AeroModel;
use crate::disturbance::{self, Disturbance};
use crate::fault::{self, RotorFault};
use crate::math::{quaternion_rate, rotation_of_quaternion};
use crate::params::PlantParams;

/// The full plant state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// x: position, inertial (z down) \[m\].
    pub position_m: Vector3<f64>,
    /// v: velocity, inertial \[m/s\].
    pub velocity_m_s: Vector3<f64>,
    /// q: attitude quaternion (body → inertial), unit norm.
    pub attitude: Quaternion<f64>,
    /// Ω: body angular rate \[rad/s\].
    pub body_rate_rad_s: Vector3<f64>,
    /// ω: rotor speeds, motor order of eq. (6) \[rad/s\] (magnitudes; spin direction is fixed).
    pub motor_speed_rad_s: Vector4<f64>,
    /// θ_r: accumulated rotor angles \[rad\] (not wrapped).
    pub rotor_angle_rad: Vector4<f64>,
}

impl PlantState {
    /// At rest at the origin, level, motors stopped.
    pub fn at_rest() -> Self {
        PlantState {
            position_m: Vector3::zeros(),
            velocity_m_s: Vector3::zeros(),
            attitude: Quaternion::identity(),
            body_rate_rad_s: Vector3::zeros(),
            motor_speed_rad_s: Vector4::zeros(),
            rotor_angle_rad: Vector4::zeros(),
        }
    }

    /// R (body → inertial).
    pub fn rotation(&self) -> Matrix3<f64> {
        rotation_of_quaternion(&self.attitude)
    }

    /// `true` if every component is finite.
    pub fn is_finite(&self) -> bool {
        crate::math::all_finite(self.position_m.as_slice())
            && crate::math::all_finite(self.velocity_m_s.as_slice())
            && crate::math::all_finite(self.attitude.coords.as_slice())
            && crate::math::all_finite(self.body_rate_rad_s.as_slice())
            && crate::math::all_finite(self.motor_speed_rad_s.as_slice())
            && crate::math::all_finite(self.rotor_angle_rad.as_slice())
    }

    fn add_scaled(&self, d: &StateDerivative, h: f64) -> PlantState {
        PlantState {
            position_m: self.position_m + d.velocity_m_s * h,
            velocity_m_s: self.velocity_m_s + d.acceleration_m_s2 * h,
            attitude: self.attitude + d.attitude_rate * h,
            body_rate_rad_s: self.body_rate_rad_s + d.angular_acceleration_rad_s2 * h,
            motor_speed_rad_s: self.motor_speed_rad_s + d.motor_acceleration_rad_s2 * h,
            rotor_angle_rad: self.rotor_angle_rad + d.motor_speed_rad_s * h,
        }
    }
}

/// Time derivative of [`PlantState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    /// ẋ = v \[m/s\].
    pub velocity_m_s: Vector3<f64>,
    /// v̇ \[m/s²\], the true linear acceleration (what an accelerometer senses, plus gravity).
    pub acceleration_m_s2: Vector3<f64>,
    /// q̇ \[1/s\].
    pub attitude_rate: Quaternion<f64>,
    /// Ω̇ \[rad/s²\].
    pub angular_acceleration_rad_s2: Vector3<f64>,
    /// ω̇ \[rad/s²\].
    pub motor_acceleration_rad_s2: Vector4<f64>,
    /// θ̇_r = ω \[rad/s\].
    pub motor_speed_rad_s: Vector4<f64>,
}

impl StateDerivative {
    fn combine(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        StateDerivative {
            velocity_m_s: (k1.velocity_m_s
                + (k2.velocity_m_s + k3.velocity_m_s) * 2.0
                + k4.velocity_m_s)
                / 6.0,
            acceleration_m_s2: (k1.acceleration_m_s2
                + (k2.acceleration_m_s2 + k3.acceleration_m_s2) * 2.0
                + k4.acceleration_m_s2)
                / 6.0,
            attitude_rate: (k1.attitude_rate
                + (k2.attitude_rate + k3.attitude_rate) * 2.0
                + k4.attitude_rate)
                / 6.0,
            angular_acceleration_rad_s2: (k1.angular_acceleration_rad_s2
                + (k2.angular_acceleration_rad_s2 + k3.angular_acceleration_rad_s2) * 2.0
                + k4.angular_acceleration_rad_s2)
                / 6.0,
            motor_acceleration_rad_s2: (k1.motor_acceleration_rad_s2
                + (k2.motor_acceleration_rad_s2 + k3.motor_acceleration_rad_s2) * 2.0
                + k4.motor_acceleration_rad_s2)
                / 6.0,
            motor_speed_rad_s: (k1.motor_speed_rad_s
                + (k2.motor_speed_rad_s + k3.motor_speed_rad_s) * 2.0
                + k4.motor_speed_rad_s)
                / 6.0,
        }
    }
}

/// Inputs held constant over one plant step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldInputs {
    /// ESC steady-state speed targets ω_ss \[rad/s\].
    pub omega_ss_rad_s: Vector4<f64>,
    /// Wind velocity, inertial \[m/s\].
    pub wind_m_s: Vector3<f64>,
}

/// The right-hand side of the equations of motion.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// True vehicle.
    pub params: PlantParams,
    /// Aerodynamics in force.
    pub aero: AeroModel,
    /// Motor time constant τ_m \[s\].
    pub motor_time_constant_s: f64,
    /// g \[m/s²\].
    pub gravity_m_s2: f64,
    /// Include the rotor gyroscopic moment −Ω × h_r.
    pub rotor_gyroscopic: bool,
    /// Scheduled disturbances.
    pub disturbances: Vec<Disturbance>,
    /// Propeller damage (empty: intact rotors).
    pub rotor_faults: Vec<RotorFault>,
    /// Rows 1–3 of the true G1 (moment per ω°², CoM offset and per-rotor coefficients included).
    moment_per_w2: Matrix3x4<f64>,
    /// Row 3 of the true G2: yaw reaction per ω̇, `−sᵢ J_rz`.
    yaw_per_w_dot: Vector4<f64>,
    /// 1/τ_m \[1/s\].
    inv_tau_m: f64,
    /// 1/m \[1/kg\].
    inv_mass: f64,
    /// Asymmetric / speed-dependent motor time constant; `None`: constant symmetric τ_m.
    motor_shape: Option<MotorShape>,
}

/// The asymmetric, speed-dependent motor time constant (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorShape {
    /// 1/(τ_m r_up) \[1/s\].
    inv_tau_up: f64,
    /// 1/(τ_m r_down) \[1/s\].
    inv_tau_down: f64,
    /// ω_ref \[rad/s\].
    omega_ref_rad_s: f64,
    /// e.
    exponent: f64,
}

impl MotorShape {
    /// The shape for τ_m, ratio r = τ_down/τ_up, exponent e, reference speed ω_ref.
    pub fn new(tau_m_s: f64, ratio: f64, exponent: f64, omega_ref_rad_s: f64) -> Self {
        let r_up = 2.0 / (1.0 + ratio);
        let r_down = 2.0 * ratio / (1.0 + ratio);
        MotorShape {
            inv_tau_up: 1.0 / (tau_m_s * r_up),
            inv_tau_down: 1.0 / (tau_m_s * r_down),
            omega_ref_rad_s,
            exponent,
        }
    }

    /// ω̇ of one motor at speed `w` with target `w_ss`.
    #[inline]
    pub fn rate(&self, w_ss: f64, w: f64) -> f64 {
        let e = w_ss - w;
        let inv_base = if e >= 0.0 {
            self.inv_tau_up
        } else {
            self.inv_tau_down
        };
        // τ factor (ω_ref/ω)^e in [0.5, 2]; its inverse (ω/ω_ref)^e in [0.5, 2].
        let inv_f = if self.exponent == 0.0 {
            1.0
        } else if w > 0.0 {
            let x = w / self.omega_ref_rad_s;
            // e = 0.5 (the default) by a square root: 16 powf per plant step would cost a
            // sizeable part of the step.
            let p = if self.exponent == 0.5 {
                x.sqrt()
            } else {
                x.powf(self.exponent)
            };
            p.clamp(0.5, 2.0)
        } else {
            0.5
        };
        e * inv_base * inv_f
    }

    /// The time constant τ(ω, dir) \[s\] at speed `w` for spin-up (`up`) or spin-down.
    pub fn tau_s(&self, w: f64, up: bool) -> f64 {
        let inv = if up {
            self.inv_tau_up
        } else {
            self.inv_tau_down
        };
        let f = if self.exponent == 0.0 {
            1.0
        } else if w > 0.0 {
            (self.omega_ref_rad_s / w)
                .powf(self.exponent)
                .clamp(0.5, 2.0)
        } else {
            2.0
        };
        f / inv
    }
}

impl Dynamics {
    /// The equations of motion of the vehicle `params` with the given effects.
    pub fn new(
        params: PlantParams,
        aero: AeroModel,
        motor_time_constant_s: f64,
        gravity_m_s2: f64,
        rotor_gyroscopic: bool,
        disturbances: Vec<Disturbance>,
    ) -> Self {
        let g1 = params.g1_true();
        let moment_per_w2 = g1.fixed_rows::<3>(0).into_owned();
        let yaw_per_w_dot = -params.spin * params.j_rz_kg_m2;
        let inv_mass = 1.0 / params.mass_kg;
        Dynamics {
            params,
            aero,
            motor_time_constant_s,
            gravity_m_s2,
            rotor_gyroscopic,
            disturbances,
            rotor_faults: Vec::new(),
            moment_per_w2,
            yaw_per_w_dot,
            inv_tau_m: 1.0 / motor_time_constant_s,
            inv_mass,
            motor_shape: None,
        }
    }

    /// With the asymmetric, speed-dependent motor time constant: ratio r = τ_down/τ_up,
    /// exponent e, reference speed ω_ref \[rad/s\]. With r = 1 and e = 0 the motors stay the
    /// constant symmetric first-order model (same arithmetic as before, bit for bit).
    pub fn with_motor_shape(mut self, ratio: f64, exponent: f64, omega_ref_rad_s: f64) -> Self {
        self.motor_shape = if ratio == 1.0 && exponent == 0.0 {
            None
        } else {
            Some(MotorShape::new(
                self.motor_time_constant_s,
                ratio,
                exponent,
                omega_ref_rad_s,
            ))
        };
        self
    }

    /// With propeller damage `faults` (module documentation).
    pub fn with_rotor_faults(mut self, faults: Vec<RotorFault>) -> Self {
        self.rotor_faults = faults;
        self
    }

    /// ηᵢ(t) ωᵢ² \[rad²/s²\]: the squared speeds as the damaged propellers load them (ωᵢ²
    /// without faults).
    #[inline]
    pub fn loaded_speed_sq(&self, t_s: f64, w: &Vector4<f64>) -> Vector4<f64> {
        let w2 = w.component_mul(w);
        if self.rotor_faults.is_empty() {
            w2
        } else {
            w2.component_mul(&fault::effectiveness_at(&self.rotor_faults, t_s))
        }
    }

    /// The motor shape in use (`None`: constant symmetric τ_m).
    pub fn motor_shape(&self) -> Option<&MotorShape> {
        self.motor_shape.as_ref()
    }

    /// ẋ = f(t, x, u) (see the module documentation for the equations).
    #[inline]
    pub fn derivative(&self, t_s: f64, x: &PlantState, u: &HeldInputs) -> StateDerivative {
        let p = &self.params;
        let r = rotation_of_quaternion(&x.attitude);
        let w = &x.motor_speed_rad_s;
        let w_dot = match &self.motor_shape {
            None => (u.omega_ss_rad_s - w) * self.inv_tau_m,
            Some(m) => Vector4::from_fn(|i, _| m.rate(u.omega_ss_rad_s[i], w[i])),
        };
        let w2 = self.loaded_speed_sq(t_s, w);

        // Rotor moments about the true centre of mass: rows 1–3 of G1 ω°² + G2 ω̇ (eqs. (5)–(7))
        // with the true coefficients, r_i × (0, 0, −k_τ,i ω_i²) and −s_i (k_μz,i ω_i² + J_rz ω̇_i).
        let mut mu = self.moment_per_w2 * w2;
        mu.z += self.yaw_per_w_dot.dot(&w_dot);

        let (f_dist, mu_dist) = self.disturbance_at(t_s);
        let acc = self.linear_acceleration(&r, x, &w2, &u.wind_m_s, &f_dist);

        let omega = &x.body_rate_rad_s;
        let mut h = p.inertia_kg_m2 * omega;
        if self.rotor_gyroscopic {
            h.z += p.j_rz_kg_m2 * p.spin.dot(w);
        }
        let mu_total = mu + self.aero.moment_nm(omega) + mu_dist;
        let omega_dot = p.inertia_inv * (mu_total - omega.cross(&h));

        StateDerivative {
            velocity_m_s: x.velocity_m_s,
            acceleration_m_s2: acc,
            attitude_rate: quaternion_rate(&x.attitude, omega),
            angular_acceleration_rad_s2: omega_dot,
            motor_acceleration_rad_s2: w_dot,
            motor_speed_rad_s: *w,
        }
    }

    #[inline]
    fn disturbance_at(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        if self.disturbances.is_empty() {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            disturbance::total_at(&self.disturbances, t_s)
        }
    }

    /// Eq. (2): `v̇ = g i_z + (−T b_z + f_aero + f_dist) / m` with `T = Σ k_τ,i ωᵢ²`.
    #[inline]
    fn linear_acceleration(
        &self,
        r: &Matrix3<f64>,
        x: &PlantState,
        w2: &Vector4<f64>,
        wind_m_s: &Vector3<f64>,
        f_dist: &Vector3<f64>,
    ) -> Vector3<f64> {
        let p = &self.params;
        let v_air = x.velocity_m_s - wind_m_s;
        let f_aero = self.aero.force_n(r, &v_air);
        let thrust = p.k_tau_n_s2_rad2.dot(w2);
        let f_thrust = r.column(2) * (-thrust);
        let mut acc = (f_thrust + f_aero + f_dist) * self.inv_mass;
        acc.z += self.gravity_m_s2;
        acc
    }

    /// Only the true linear acceleration v̇ at `(t_s, x)` in wind `wind_m_s` \[m/s²\] (it does not
    /// depend on the ESC targets); equal to `derivative(..).acceleration_m_s2`.
    pub fn acceleration_m_s2(
        &self,
        t_s: f64,
        x: &PlantState,
        wind_m_s: &Vector3<f64>,
    ) -> Vector3<f64> {
        let r = rotation_of_quaternion(&x.attitude);
        let w2 = self.loaded_speed_sq(t_s, &x.motor_speed_rad_s);
        let (f_dist, _) = self.disturbance_at(t_s);
        self.linear_acceleration(&r, x, &w2, wind_m_s, &f_dist)
    }

    /// One classical RK4 step of length `h_s` from `t_s`, then the quaternion is re-normalised
    /// and the motor speeds clipped to \[0, ω_max\].
    pub fn rk4_step(&self, t_s: f64, x: &PlantState, u: &HeldInputs, h_s: f64) -> PlantState {
        let k1 = self.derivative(t_s, x, u);
        let k2 = self.derivative(t_s + 0.5 * h_s, &x.add_scaled(&k1, 0.5 * h_s), u);
        let k3 = self.derivative(t_s + 0.5 * h_s, &x.add_scaled(&k2, 0.5 * h_s), u);
        let k4 = self.derivative(t_s + h_s, &x.add_scaled(&k3, h_s), u);
        let d = StateDerivative::combine(&k1, &k2, &k3, &k4);
        let mut next = x.add_scaled(&d, h_s);
        let n = next.attitude.norm();
        if n > 0.0 && n.is_finite() {
            next.attitude /= n;
        }
        let w_max = self.params.omega_max_rad_s;
        next.motor_speed_rad_s = next.motor_speed_rad_s.map(|w| w.clamp(0.0, w_max));
        next
    }

    /// Total rotor shaft power `Σ k_μz,i ωᵢ³` \[W\] (aerodynamic torque times speed).
    pub fn shaft_power_w(&self, x: &PlantState) -> f64 {
        let w = &x.motor_speed_rad_s;
        (0..4)
            .map(|i| self.params.k_mu_z_nm_s2_rad2[i] * w[i] * w[i] * w[i].abs())
            .sum()
    }
}
