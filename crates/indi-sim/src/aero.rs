//! Aerodynamic forces and moments the controller is not told about (they enter eqs. (2) and
//! (4) as f_ext and μ_ext).
//!
//! * Rotor drag (blade flapping / induced drag), linear in the body-frame airspeed, as in
//!   Faessler et al. (RA-L 2018): `f_rd = −m R D Rᵀ v_air`, `D = diag(d_x, d_y, d_z)`
//!   (mass-normalised, 1/s).
//! * Quadratic body (parasitic) drag: `f_bd = −½ ρ (C_D A) ‖v_air‖ v_air`, plus an optional
//!   drag plate that adds to C_D A (the robustness experiment of the journal version).
//! * A small rotational damping moment `μ_aero = −c ∘ Ω` (body axes).
//!
//! `v_air = v − w` is the velocity relative to the air (inertial frame), w the wind.
//!
//! Defaults: D = diag(0.40, 0.35, 0.15) 1/s — x and y between the Faessler et al. controller
//! configuration (0.54 / 0.39 / 0) and UZH agile_flight (0.26 / 0.26 / 0.30), x above y for a
//! frame longer than wide (the Jetson carrier), z between the two sources; C_D A = 0.02 m²
//! (C_D ≈ 1 on ≈ 0.02 m² frontal area; mass-normalised ½ρC_DA/m = 0.0125 1/m, close to
//! agile_flight's 0.015); ρ = 1.225 kg/m³ (ISA sea level); c = (1.0, 1.0, 0.5)·10⁻³ N·m·s/rad.
//! At 8 m/s the rotor drag is ≈ 3 m/s² and the body drag ≈ 0.8 m/s²: large next to the
//! ≈ 14 m/s² of kinematic acceleration at k = 1.125, which is what INDI has to absorb.
use nalgebra::{Matrix3, Vector3};

use crate::error::{non_negative, non_negative_all, SimError};

/// Aerodynamic coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroOptions {
    /// Mass-normalised rotor-drag coefficients (d_x, d_y, d_z) \[1/s\].
    pub rotor_drag_per_s: Vector3<f64>,
    /// Body drag area C_D·A \[m²\].
    pub body_cd_a_m2: f64,
    /// Extra drag area of an added plate \[m²\] (0 = no plate). Applied whenever > 0,
    /// independently of the `body_drag` switch.
    pub drag_plate_cd_a_m2: f64,
    /// Air density ρ \[kg/m³\].
    pub air_density_kg_m3: f64,
    /// Rotational damping c (body axes) \[N·m·s/rad\].
    pub moment_damping_nm_s_rad: Vector3<f64>,
}

impl Default for AeroOptions {
    fn default() -> Self {
        AeroOptions {
            rotor_drag_per_s: Vector3::new(0.40, 0.35, 0.15),
            body_cd_a_m2: 0.02,
            drag_plate_cd_a_m2: 0.0,
            air_density_kg_m3: 1.225,
            moment_damping_nm_s_rad: Vector3::new(1.0e-3, 1.0e-3, 0.5e-3),
        }
    }
}

impl AeroOptions {
    /// Every coefficient finite and ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        non_negative_all("aero.rotor_drag_per_s", self.rotor_drag_per_s.as_slice())?;
        non_negative("aero.body_cd_a_m2", self.body_cd_a_m2)?;
        non_negative("aero.drag_plate_cd_a_m2", self.drag_plate_cd_a_m2)?;
        non_negative("aero.air_density_kg_m3", self.air_density_kg_m3)?;
        non_negative_all(
            "aero.moment_damping_nm_s_rad",
            self.moment_damping_nm_s_rad.as_slice(),
        )
    }
}

/// The aerodynamic model in force for one flight: coefficients of switched-off effects are 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroModel {
    /// m·D \[kg/s\] (true mass times the rotor drag coefficients).
    pub rotor_drag_kg_s: Vector3<f64>,
    /// ½ ρ C_D A including the plate \[kg/m\].
    pub quadratic_kg_m: f64,
    /// Rotational damping \[N·m·s/rad\].
    pub damping_nm_s_rad: Vector3<f64>,
}

impl AeroModel {
    /// Builds the model for a vehicle of true mass `mass_kg` with the given switches.
    pub fn new(
        o: &AeroOptions,
        mass_kg: f64,
        rotor_drag: bool,
        body_drag: bool,
        aero_moment: bool,
    ) -> Self {
        let cda = if body_drag { o.body_cd_a_m2 } else { 0.0 } + o.drag_plate_cd_a_m2;
        AeroModel {
            rotor_drag_kg_s: if rotor_drag {
                o.rotor_drag_per_s * mass_kg
            } else {
                Vector3::zeros()
            },
            quadratic_kg_m: 0.5 * o.air_density_kg_m3 * cda,
            damping_nm_s_rad: if aero_moment {
                o.moment_damping_nm_s_rad
            } else {
                Vector3::zeros()
            },
        }
    }

    /// Total aerodynamic force in the inertial frame \[N\] for attitude `r` (body → inertial)
    /// and air-relative velocity `v_air_m_s` (inertial).
    #[inline]
    pub fn force_n(&self, r: &Matrix3<f64>, v_air_m_s: &Vector3<f64>) -> Vector3<f64> {
        let v_body = r.tr_mul(v_air_m_s);
        let rotor = -(r * self.rotor_drag_kg_s.component_mul(&v_body));
        let body = -*v_air_m_s * (self.quadratic_kg_m * v_air_m_s.norm());
        rotor + body
    }

    /// Aerodynamic moment in body axes \[N·m\].
    #[inline]
    pub fn moment_nm(&self, omega_body_rad_s: &Vector3<f64>) -> Vector3<f64> {
        -self.damping_nm_s_rad.component_mul(omega_body_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_opposes_motion_and_switches_off() {
        let o = AeroOptions::default();
        let m = AeroModel::new(&o, 1.0, true, true, true);
        let r = crate::math::rotation_zyx(0.2, -0.3, 1.0);
        let v = Vector3::new(5.0, -2.0, 1.0);
        assert!(m.force_n(&r, &v).dot(&v) < 0.0);
        // Level flight along x: rotor drag −m d_x v, body drag −½ρCdA v².
        let f = m.force_n(&Matrix3::identity(), &Vector3::new(8.0, 0.0, 0.0));
        let expect = -(0.40 * 8.0 + 0.5 * 1.225 * 0.02 * 64.0);
        assert!((f.x - expect).abs() < 1e-12);
        let off = AeroModel::new(&o, 1.0, false, false, false);
        assert_eq!(off.force_n(&r, &v), Vector3::zeros());
        assert_eq!(off.moment_nm(&v), Vector3::zeros());
    }
}
