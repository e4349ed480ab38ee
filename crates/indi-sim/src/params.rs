//! The true vehicle the plant flies: the controller's [`QuadrotorParams`] times per-run
//! perturbation factors, so that the plant is never exactly the controller's model.
use indi_core::QuadrotorParams;
use nalgebra::{Matrix3, Vector3, Vector4};

use crate::error::{finite_all, non_negative, positive, SimError};
use crate::rng::{NoiseStream, Source};

/// Multiplicative (and one additive) deviations of the true vehicle from the controller's model.
///
/// [`Perturbation::default`] is [`Perturbation::typical`] (the realistic plant is not the
/// model); [`Perturbation::none`] makes the plant's rigid body and rotors equal to the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    /// True mass / model mass.
    pub mass_factor: f64,
    /// Per-axis factors f on the inertia tensor: `J_true = D J D`, `D = diag(√f)`
    /// (keeps J symmetric positive definite; for a diagonal J this is `J_ii · f_i`).
    pub inertia_factors: Vector3<f64>,
    /// Per-motor factors on the thrust coefficient k_τ (propeller-to-propeller spread).
    pub k_tau_factors: Vector4<f64>,
    /// Per-motor factors on the drag-torque coefficient k_μz.
    pub k_mu_z_factors: Vector4<f64>,
    /// Factor on the rotor inertia J_rz.
    pub j_rz_factor: f64,
    /// Factor on both moment arms l_x, l_y.
    pub arm_factor: f64,
    /// Factor on the motor time constant τ_m (`QuadrotorParams::motor_time_constant_s`).
    pub motor_time_constant_factor: f64,
    /// Factor on the highest speed the motors can physically reach (the plant clips ω to
    /// `omega_max · factor`).
    pub omega_max_factor: f64,
    /// Centre-of-mass offset from the geometric centre of the rotors, body FRD \[m\]. The rotors
    /// sit at `(±l_x, ±l_y, 0) − offset` relative to the true centre of mass.
    pub com_offset_m: Vector3<f64>,
}

impl Perturbation {
    /// No deviation at all: the plant's rigid body and rotors are the controller's model.
    pub fn none() -> Self {
        Perturbation {
            mass_factor: 1.0,
            inertia_factors: Vector3::repeat(1.0),
            k_tau_factors: Vector4::repeat(1.0),
            k_mu_z_factors: Vector4::repeat(1.0),
            j_rz_factor: 1.0,
            arm_factor: 1.0,
            motor_time_constant_factor: 1.0,
            omega_max_factor: 1.0,
            com_offset_m: Vector3::zeros(),
        }
    }

    /// A modest, documented model error of the size a careful identification leaves:
    ///
    /// | quantity | factor | reasoning |
    /// |---|---|---|
    /// | mass | 1.03 | cables, markers, a heavier battery than weighed |
    /// | inertia | 1.08 / 1.06 / 1.05 | inertia is rarely known better than 5–10 % |
    /// | k_τ per motor | 0.97 / 1.02 / 1.00 / 0.98 | propeller-to-propeller spread of a few % |
    /// | k_μz per motor | 1.10 / 1.05 / 1.08 / 0.95 | torque coefficients are identified less well than thrust |
    /// | J_rz | 1.20 | motor bell + prop inertia is usually only estimated |
    /// | arms | 1.00 | frame geometry is known |
    /// | τ_m | 1.10 | 33 ms true vs 30 ms identified (UZH agile_flight's motors: 33 ms) |
    /// | ω_max | 1.00 | |
    /// | CoM offset | (+2, −1, +5) mm | battery strap placement; z below the rotor plane |
    pub fn typical() -> Self {
        Perturbation {
            mass_factor: 1.03,
            inertia_factors: Vector3::new(1.08, 1.06, 1.05),
            k_tau_factors: Vector4::new(0.97, 1.02, 1.00, 0.98),
            k_mu_z_factors: Vector4::new(1.10, 1.05, 1.08, 0.95),
            j_rz_factor: 1.20,
            arm_factor: 1.0,
            motor_time_constant_factor: 1.10,
            omega_max_factor: 1.0,
            com_offset_m: Vector3::new(0.002, -0.001, 0.005),
        }
    }

    /// Checks every factor is finite and > 0 and the offset is finite.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("mass_factor", self.mass_factor)?;
        for &f in self.inertia_factors.iter() {
            positive("inertia_factors", f)?;
        }
        for &f in self.k_tau_factors.iter() {
            positive("k_tau_factors", f)?;
        }
        for &f in self.k_mu_z_factors.iter() {
            positive("k_mu_z_factors", f)?;
        }
        positive("j_rz_factor", self.j_rz_factor)?;
        positive("arm_factor", self.arm_factor)?;
        positive(
            "motor_time_constant_factor",
            self.motor_time_constant_factor,
        )?;
        positive("omega_max_factor", self.omega_max_factor)?;
        finite_all("com_offset_m", self.com_offset_m.as_slice())
    }
}

/// Half-widths of the uniform distributions of [`Perturbation::random`]: each factor is drawn
/// uniformly in `[1 − s, 1 + s]`, each CoM component in `[−s, s]` \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerturbationSpread {
    /// Mass (0.10).
    pub mass: f64,
    /// Inertia, per axis (0.15).
    pub inertia: f64,
    /// Thrust coefficient k_τ, per rotor (0.05).
    pub k_tau: f64,
    /// Drag-torque coefficient k_μz, per rotor (0.15).
    pub k_mu_z: f64,
    /// Rotor inertia J_rz (0.30).
    pub j_rz: f64,
    /// Motor time constant τ_m (0.30).
    pub motor_time_constant: f64,
    /// CoM offset per axis \[m\] (0.005).
    pub com_offset_m: f64,
}

impl Default for PerturbationSpread {
    /// ±10 % mass, ±15 % inertia per axis, ±5 % k_τ and ±15 % k_μz per rotor, ±30 % J_rz,
    /// ±30 % τ_m, ±5 mm CoM per axis: wider than [`Perturbation::typical`], the
    /// spread of an unidentified vehicle of the same build (payload and battery changes, props
    /// from different batches, motors of different age, strap placement).
    fn default() -> Self {
        PerturbationSpread {
            mass: 0.10,
            inertia: 0.15,
            k_tau: 0.05,
            k_mu_z: 0.15,
            j_rz: 0.30,
            motor_time_constant: 0.30,
            com_offset_m: 0.005,
        }
    }
}

impl PerturbationSpread {
    /// Every relative half-width finite and in \[0, 1), the CoM half-width finite and ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, x) in [
            ("spread.mass", self.mass),
            ("spread.inertia", self.inertia),
            ("spread.k_tau", self.k_tau),
            ("spread.k_mu_z", self.k_mu_z),
            ("spread.j_rz", self.j_rz),
            ("spread.motor_time_constant", self.motor_time_constant),
        ] {
            non_negative(name, x)?;
            if x >= 1.0 {
                return Err(SimError::InvalidArgument { name, value: x });
            }
        }
        non_negative("spread.com_offset_m", self.com_offset_m)?;
        Ok(())
    }
}

impl Perturbation {
    /// A random vehicle for `seed`: every factor uniform in `1 ± spread` (independently per
    /// axis / rotor), CoM offset uniform in `±spread.com_offset_m` per axis, arm and ω_max
    /// factors 1. Deterministic from the seed, from its own random stream
    /// ([`crate::rng::Source::VehiclePerturbation`]), so the same seed gives the same vehicle
    /// and it does not change any sensor or wind noise. Draw order: mass, inertia x/y/z, k_τ
    /// 1–4, k_μz 1–4, J_rz, τ_m, CoM x/y/z. An invalid spread
    /// ([`PerturbationSpread::validate`]) gives [`Perturbation::none`]; use
    /// [`Perturbation::try_random`] to see the error.
    pub fn random(seed: u64, spread: &PerturbationSpread) -> Perturbation {
        Self::try_random(seed, spread).unwrap_or_else(|_| Perturbation::none())
    }

    /// [`Perturbation::random`], with the spread checked.
    pub fn try_random(seed: u64, spread: &PerturbationSpread) -> Result<Perturbation, SimError> {
        spread.validate()?;
        let mut r = NoiseStream::new(seed, Source::VehiclePerturbation);
        let mut f = |s: f64| 1.0 + s * (2.0 * r.uniform() - 1.0);
        let mass_factor = f(spread.mass);
        let inertia_factors = Vector3::new(f(spread.inertia), f(spread.inertia), f(spread.inertia));
        let k_tau_factors = Vector4::new(
            f(spread.k_tau),
            f(spread.k_tau),
            f(spread.k_tau),
            f(spread.k_tau),
        );
        let k_mu_z_factors = Vector4::new(
            f(spread.k_mu_z),
            f(spread.k_mu_z),
            f(spread.k_mu_z),
            f(spread.k_mu_z),
        );
        let j_rz_factor = f(spread.j_rz);
        let motor_time_constant_factor = f(spread.motor_time_constant);
        let c = spread.com_offset_m;
        let com_offset_m = Vector3::new(f(c) - 1.0, f(c) - 1.0, f(c) - 1.0);
        Ok(Perturbation {
            mass_factor,
            inertia_factors,
            k_tau_factors,
            k_mu_z_factors,
            j_rz_factor,
            arm_factor: 1.0,
            motor_time_constant_factor,
            omega_max_factor: 1.0,
            com_offset_m,
        })
    }
}

impl Default for Perturbation {
    /// [`Perturbation::typical`].
    fn default() -> Self {
        Perturbation::typical()
    }
}

/// The true rigid body and rotors of the plant (eqs. (1)–(7) with per-motor coefficients).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// True mass m \[kg\].
    pub mass_kg: f64,
    /// True inertia J about the true centre of mass, body axes \[kg·m²\].
    pub inertia_kg_m2: Matrix3<f64>,
    /// J⁻¹ \[1/(kg·m²)\].
    pub inertia_inv: Matrix3<f64>,
    /// Rotor hub positions relative to the true centre of mass, body FRD \[m\], motor order of
    /// eq. (6): 1 front-left (+l_x, −l_y), 2 front-right (+l_x, +l_y), 3 rear-right (−l_x, +l_y),
    /// 4 rear-left (−l_x, −l_y).
    pub rotor_position_m: [Vector3<f64>; 4],
    /// Thrust coefficient per rotor k_τ,i \[N/(rad/s)²\].
    pub k_tau_n_s2_rad2: Vector4<f64>,
    /// Drag-torque coefficient per rotor k_μz,i \[N·m/(rad/s)²\].
    pub k_mu_z_nm_s2_rad2: Vector4<f64>,
    /// Rotor inertia J_rz \[kg·m²\].
    pub j_rz_kg_m2: f64,
    /// First-order motor time constant τ_m of `ω̇ = (ω_ss − ω)/τ_m` \[s\] (model's τ_m × factor;
    /// the default 30 ms model value is typical of 1 kg-class motors, 20–40 ms).
    pub motor_time_constant_s: f64,
    /// Highest physical motor speed \[rad/s\]; ω is clipped to \[0, this\].
    pub omega_max_rad_s: f64,
    /// Spin direction seen from above: +1 clockwise (angular momentum along +b_z, motors 1, 3),
    /// −1 counter-clockwise (motors 2, 4). The yaw drag torque of rotor i on the body is
    /// `−s_i k_μz ω²` and the spin-up reaction `−s_i J_rz ω̇` (rows 3 of eqs. (6), (7)).
    pub spin: Vector4<f64>,
}

impl PlantParams {
    /// The true vehicle: `model` perturbed by `p`.
    pub fn new(model: &QuadrotorParams<f64>, p: &Perturbation) -> Result<Self, SimError> {
        p.validate()?;
        // Also validates the model parameters themselves.
        indi_core::Quadrotor::new(*model)?;
        let d = Matrix3::from_diagonal(&p.inertia_factors.map(f64::sqrt));
        let j = d * model.inertia_kg_m2 * d;
        let j = (j + j.transpose()) * 0.5;
        let inertia_inv = j.try_inverse().ok_or(SimError::InvalidArgument {
            name: "inertia_factors",
            value: f64::NAN,
        })?;
        let (lx, ly) = (model.l_x_m * p.arm_factor, model.l_y_m * p.arm_factor);
        let c = p.com_offset_m;
        let rotor_position_m = [
            Vector3::new(lx, -ly, 0.0) - c,
            Vector3::new(lx, ly, 0.0) - c,
            Vector3::new(-lx, ly, 0.0) - c,
            Vector3::new(-lx, -ly, 0.0) - c,
        ];
        Ok(PlantParams {
            mass_kg: model.mass_kg * p.mass_factor,
            inertia_kg_m2: j,
            inertia_inv,
            rotor_position_m,
            k_tau_n_s2_rad2: p.k_tau_factors * model.k_tau_n_s2_rad2,
            k_mu_z_nm_s2_rad2: p.k_mu_z_factors * model.k_mu_z_nm_s2_rad2,
            j_rz_kg_m2: model.j_rz_kg_m2 * p.j_rz_factor,
            motor_time_constant_s: model.motor_time_constant_s * p.motor_time_constant_factor,
            omega_max_rad_s: model.omega_max_rad_s * p.omega_max_factor,
            spin: Vector4::new(1.0, -1.0, 1.0, -1.0),
        })
    }

    /// Steady rotor speeds that produce the body-frame moment `moment_nm` and the total thrust
    /// magnitude `thrust_n` (> 0, along −b_z) with this vehicle's true G1, ignoring the
    /// rotor-inertia term; speeds are clipped to \[0, ω_max\]. Used to start a flight on the
    /// reference state.
    pub fn speeds_for_wrench(&self, moment_nm: &Vector3<f64>, thrust_n: f64) -> Vector4<f64> {
        let g1 = self.g1_true();
        let rhs = nalgebra::Vector4::new(moment_nm.x, moment_nm.y, moment_nm.z, -thrust_n);
        let w2 = g1
            .try_inverse()
            .map(|inv| inv * rhs)
            .unwrap_or_else(|| Vector4::repeat(thrust_n / self.k_tau_n_s2_rad2.sum()));
        w2.map(|x| x.max(0.0).sqrt().min(self.omega_max_rad_s))
    }

    /// Hover speed of the true vehicle `√(m g / Σ k_τ,i)` \[rad/s\] (equal speeds giving the weight).
    pub fn hover_speed_rad_s(&self, gravity_m_s2: f64) -> f64 {
        (self.mass_kg * gravity_m_s2 / self.k_tau_n_s2_rad2.sum()).sqrt()
    }

    /// The true effectiveness matrix mapping ω°² to \[μ; T\] (the plant's eq. (6)), including the
    /// centre-of-mass offset and the per-motor coefficients.
    pub fn g1_true(&self) -> nalgebra::Matrix4<f64> {
        let mut g = nalgebra::Matrix4::zeros();
        for i in 0..4 {
            let f = Vector3::new(0.0, 0.0, -self.k_tau_n_s2_rad2[i]);
            let m = self.rotor_position_m[i].cross(&f);
            g[(0, i)] = m.x;
            g[(1, i)] = m.y;
            g[(2, i)] = m.z - self.spin[i] * self.k_mu_z_nm_s2_rad2[i];
            g[(3, i)] = -self.k_tau_n_s2_rad2[i];
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use indi_core::Quadrotor;

    #[test]
    fn unperturbed_plant_matches_model_g1() {
        let q = Quadrotor::paper_default();
        let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
        let d = p.g1_true() - q.g1();
        assert!(d.abs().max() < 1e-15, "{d}");
    }

    #[test]
    fn rejects_bad_factors() {
        let q = Quadrotor::paper_default();
        let mut p = Perturbation::none();
        p.mass_factor = 0.0;
        assert!(matches!(
            PlantParams::new(q.params(), &p),
            Err(SimError::OutOfRange {
                name: "mass_factor",
                ..
            })
        ));
        let mut p = Perturbation::none();
        p.com_offset_m.x = f64::NAN;
        assert!(PlantParams::new(q.params(), &p).is_err());
    }
}
