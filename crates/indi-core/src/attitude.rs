//! Table I, "Attitude and attitude rate control (NDI)", Sec. III-C: eqs. (24)–(30).
//!
//! The NDI system (24) has state χ = [ξ; Ω], input Ω̇ and output h(χ) = ξ (25). Its Lie
//! derivatives are `L_f h = SΩ`, `L_f² h = ṠΩ` and `L_g L_f h = S`, so the mapping (27) is
//! `ū = ṠΩ + S Ω̇` and its inverse (30) is `Ω̇_c = S⁻¹(ξ̈_c − ṠΩ)`.
use nalgebra::Vector3;

use crate::kinematics::{s_dot_rp, s_inv_rp, s_matrix_rp, wrap_pi, RollPitchTrig};
use crate::Real;

/// Output of the NDI attitude controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCommand<T> {
    /// ξ_c − ξ, wrapped ([`attitude_error`]) \[rad\].
    pub error: Vector3<T>,
    /// ξ̇_f = S(ξ) Ω_f, the filtered attitude rate of eq. (28) [rad/s].
    pub xi_dot_f: Vector3<T>,
    /// Eq. (28) virtual control u [rad/s²].
    pub u: Vector3<T>,
    /// Eq. (29) ξ̈_c [rad/s²].
    pub xi_ddot_c: Vector3<T>,
    /// Eq. (30) Ω̇_c [rad/s²], body frame.
    pub omega_dot_c: Vector3<T>,
}

/// Attitude error ξ_c − ξ with every component wrapped to (−π, π] (ψ_ref = ψ̇_ref t grows
/// without bound).
#[inline]
pub fn attitude_error<T: Real>(xi_c: &Vector3<T>, xi: &Vector3<T>) -> Vector3<T> {
    (xi_c - xi).map(wrap_pi)
}

/// Eqs. (28)–(30): `u = K_ξ(ξ_c − ξ) + K_ξ̇(ξ̇_ref − ξ̇_f)`, `ξ̈_c = u + ξ̈_ref`,
/// `Ω̇_c = S⁻¹(ξ̈_c − ṠΩ_f)`.
#[allow(clippy::too_many_arguments)]
pub fn angular_accel_command<T: Real>(
    k_xi: &Vector3<T>,
    k_xi_dot: &Vector3<T>,
    xi_c: &Vector3<T>,
    xi_ref_dot: &Vector3<T>,
    xi_ref_ddot: &Vector3<T>,
    xi: &Vector3<T>,
    omega_f: &Vector3<T>,
) -> AttitudeCommand<T> {
    // S, Ṡ and S⁻¹ of the same ξ: one sin/cos evaluation each for φ and θ.
    let trig = RollPitchTrig::new(xi);
    let xi_dot_f = s_matrix_rp(&trig) * omega_f;
    let error = attitude_error(xi_c, xi);
    let u = k_xi.component_mul(&error) + k_xi_dot.component_mul(&(xi_ref_dot - xi_dot_f));
    let xi_ddot_c = u + xi_ref_ddot;
    let l_f2_h = s_dot_rp(&trig, &xi_dot_f) * omega_f;
    let omega_dot_c = s_inv_rp(&trig) * (xi_ddot_c - l_f2_h);
    AttitudeCommand {
        error,
        xi_dot_f,
        u,
        xi_ddot_c,
        omega_dot_c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::s_matrix;

    #[test]
    fn ndi_inverts_the_euler_kinematics() {
        // If Ω̇ = Ω̇_c, then ξ̈ = Ṡ Ω + S Ω̇ must equal ξ̈_c (eq. 26). Check by differentiating
        // ξ̇ = S(ξ)Ω numerically along ξ(t) = ξ + ξ̇ t, Ω(t) = Ω + Ω̇_c t.
        let xi = Vector3::new(0.3, -0.6, 2.0);
        let om = Vector3::new(0.8, -0.5, 1.4);
        let k = Vector3::new(10.0, 20.0, 5.0);
        let cmd = angular_accel_command(
            &k,
            &k,
            &Vector3::new(0.2, 0.1, -3.0),
            &Vector3::zeros(),
            &Vector3::new(1.0, 2.0, 3.0),
            &xi,
            &om,
        );
        let h = 1e-6;
        let xid = s_matrix(&xi) * om;
        let rate = |s: f64| s_matrix(&(xi + xid * s)) * (om + cmd.omega_dot_c * s);
        let xi_ddot = (rate(h) - rate(-h)) / (2.0 * h);
        assert!(
            (xi_ddot - cmd.xi_ddot_c).norm() < 1e-6,
            "{xi_ddot} vs {}",
            cmd.xi_ddot_c
        );
    }

    #[test]
    fn yaw_error_is_wrapped() {
        let e = attitude_error(
            &Vector3::new(0.0, 0.0, 100.0 * core::f64::consts::PI + 0.1),
            &Vector3::zeros(),
        );
        assert!((e[2] - 0.1).abs() < 1e-9);
    }
}
