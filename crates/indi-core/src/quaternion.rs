//! Table I, "Attitude and angular rate control", the quaternion form of the TCST paper
//! (Tal & Karaman, IEEE TCST 29(3), 2021, Sec. III-C), for attitudes the ZYX law cannot fly.
//!
//! The commanded attitude is computed relative to the current one, as in the TCST eqs. (22)–(26),
//! then turned into error angles and the PD law (28). Two changes to the printed form:
//! - **Heading**: the yaw of the TCST eqs. (11), (24), (25) is the heading of b_x, undefined when
//!   b_x is vertical. The commanded attitude here is `R_c = P R_N(Pᵀ b_c) R_z(ψ_c)` on the Hopf
//!   chart and heading of [`crate::hopf`], which the feed-forward (14), (15) uses too.
//! - **Tilt priority**: eq. (27) takes the rotation vector of the whole incremental rotation, so a
//!   large yaw error tilts its axis and moves b_z along an indirect path. Here the increment is
//!   split as in eqs. (23), (26), `ξ_c = ξ̄_c ∘ ξ_ψ`: the swing ξ̄_c that aligns b_z with the
//!   command (in the body frame), then the twist ξ_ψ about the new b_z. The error angles are the
//!   swing's rotation vector (in the body x-y plane) and the twist angle wrapped to (−π, π]:
//!   the thrust axis is corrected along the great circle whatever the yaw error, and yaw has
//!   its own (lower) gain. To first order this is eq. (27).
//!
//! Singular points: the swing has none except a tilt error of exactly 180°, where its axis is
//! not defined and body x is chosen (the TCST "selecting any direction of rotation"); the twist is
//! not used (set to 0) when the tilt error exceeds [`MAX_TWIST_TILT_COS`]'s angle or the command
//! sits at the active chart's pole (more than 60° from the reference).
use nalgebra::{Matrix3, Vector3};

use crate::hopf::tilt_frame;
use crate::{c, Real};

/// The twist (yaw) error is only used while `cos(tilt error) > −0.9` (tilt error below 154°);
/// beyond, the intermediate frame of the swing is ill-conditioned.
pub const MAX_TWIST_TILT_COS: f64 = -0.9;

/// Tilt-prioritised error angles ξ_e \[rad\] of the current attitude `rot` against the commanded
/// body z axis `b_c` (unit, inertial) and commanded body x axis `x_c` (unit, inertial, ⊥ b_c).
/// `twist_ok = false` (the command at its chart's pole) sets the yaw error to 0.
///
/// With d = Rᵀ b_c (normalised): the swing is the rotation about i_z × d by α = atan2(‖d_xy‖, d_z), i.e.
/// `[ξ_e,x, ξ_e,y] = α/‖d_xy‖ · [−d_y, d_x]`; the twist γ is the angle about the new b_z from the
/// swung body x axis `R R_N(d) i_x` to `x_c`.
pub fn tilt_twist_error<T: Real>(
    rot: &Matrix3<T>,
    b_c: &Vector3<T>,
    x_c: &Vector3<T>,
    twist_ok: bool,
) -> Vector3<T> {
    // Normalised, so that a slightly non-orthonormal R (accepted up to 1e-2) still gives a
    // rotation R_N(d) below.
    let d_raw = rot.tr_mul(b_c);
    let d_norm = T::fnorm(&d_raw);
    let d = if d_norm > c::<T>(1e-6) {
        d_raw / d_norm
    } else {
        Vector3::z()
    };
    let s = (d[0] * d[0] + d[1] * d[1]).fsqrt();
    let alpha = s.fatan2(d[2]);
    let (ex, ey) = if s > c::<T>(1e-7) {
        let k = alpha / s;
        (-d[1] * k, d[0] * k)
    } else if d[2] > T::zero() {
        (-d[1], d[0]) // α/s → 1 as s → 0
    } else {
        (T::pi(), T::zero()) // exactly upside down: any axis; body x
    };
    let gamma = if twist_ok && d[2] > c::<T>(MAX_TWIST_TILT_COS) {
        let (m, _) = tilt_frame(&d);
        let x_b = rot.tr_mul(x_c);
        m.column(1).dot(&x_b).fatan2(m.column(0).dot(&x_b))
    } else {
        T::zero()
    };
    Vector3::new(ex, ey, gamma)
}

/// TCST eq. (27), as printed: the error angles of a unit quaternion `[w, x, y, z]`,
/// `ξ_e = 2 arccos(w)/√(1 − w²) [x, y, z]`, taken on the shorter rotation (w ≥ 0).
/// [`tilt_twist_error`] equals it to first order (tested); it is kept as the reference form.
pub fn tcst_error_angles<T: Real>(q: &[T; 4]) -> Vector3<T> {
    let sgn = if q[0] < T::zero() {
        -T::one()
    } else {
        T::one()
    };
    let v = Vector3::new(q[1], q[2], q[3]) * sgn;
    let s = T::fnorm(&v);
    // 2 arccos(w)/sin(arccos w) = 2 atan2(s, w)/s, which stays finite as s → 0.
    let k = if s > c::<T>(1e-7) {
        c::<T>(2.0) * s.fatan2(q[0] * sgn) / s
    } else {
        c::<T>(2.0)
    };
    v * k
}

/// TCST eq. (28): `Ω̇_c = K_ξ ξ_e + K_Ω (Ω_ref − Ω) + Ω̇_ref` [rad/s²], body frame (the gains of
/// the Euler law's eq. (28), K_ξ and K_ξ̇, which act on the same axes near hover).
#[inline]
pub fn angular_accel_command<T: Real>(
    k_xi: &Vector3<T>,
    k_omega: &Vector3<T>,
    xi_e: &Vector3<T>,
    omega_ref: &Vector3<T>,
    omega_ref_dot: &Vector3<T>,
    omega: &Vector3<T>,
) -> Vector3<T> {
    k_xi.component_mul(xi_e) + k_omega.component_mul(&(omega_ref - omega)) + omega_ref_dot
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, UnitQuaternion};

    fn quat_error(rot: &Matrix3<f64>, target: &Matrix3<f64>) -> Vector3<f64> {
        let q = UnitQuaternion::from_matrix(&(rot.transpose() * target));
        tcst_error_angles(&[q.w, q.i, q.j, q.k])
    }

    #[test]
    fn small_errors_equal_eq27() {
        let rot = Rotation3::from_euler_angles(0.4, -1.2, 2.0).into_inner();
        for w in [
            Vector3::new(0.01, -0.02, 0.015),
            Vector3::new(-0.003, 0.001, -0.02),
        ] {
            let target = rot * Rotation3::new(w).into_inner();
            let e = tilt_twist_error(
                &rot,
                &target.column(2).into_owned(),
                &target.column(0).into_owned(),
                true,
            );
            let e27 = quat_error(&rot, &target);
            assert!((e27 - w).norm() < 1e-12, "{e27} vs {w}");
            // First-order agreement: the difference is second order in the error.
            assert!((e - w).norm() < w.norm_squared(), "{e} vs {w}");
            let half = tilt_twist_error(
                &rot,
                &(rot * Rotation3::new(w * 0.5).into_inner())
                    .column(2)
                    .into_owned(),
                &(rot * Rotation3::new(w * 0.5).into_inner())
                    .column(0)
                    .into_owned(),
                true,
            );
            let ratio = (e - w).norm() / (half - w * 0.5).norm();
            assert!((ratio - 4.0).abs() < 0.1, "{ratio}");
        }
    }

    #[test]
    fn pure_tilt_and_pure_twist_are_exact() {
        let rot = Rotation3::from_euler_angles(2.5, 0.3, -1.0).into_inner();
        // Pure tilt of 2.0 rad about body axis (0.6, 0.8, 0): error is that rotation vector.
        let axis = Vector3::new(0.6, 0.8, 0.0);
        let target = rot * Rotation3::new(axis * 2.0).into_inner();
        let bc = target.column(2).into_owned();
        // Commanded x: the swung x, so no twist.
        let e = tilt_twist_error(&rot, &bc, &target.column(0).into_owned(), true);
        assert!((e - axis * 2.0).norm() < 1e-12, "{e}");
        // Pure twist of 2.9 rad about body z.
        let target = rot * Rotation3::from_axis_angle(&Vector3::z_axis(), 2.9).into_inner();
        let e = tilt_twist_error(
            &rot,
            &target.column(2).into_owned(),
            &target.column(0).into_owned(),
            true,
        );
        assert!((e - Vector3::new(0.0, 0.0, 2.9)).norm() < 1e-12, "{e}");
    }

    #[test]
    fn tilt_error_ignores_the_yaw_error() {
        // Priority: the same thrust-axis error gives the same tilt angles at any yaw error,
        // where eq. (27)'s tilt components change.
        let rot = Matrix3::identity();
        let tilt = Rotation3::new(Vector3::new(0.5, 0.0, 0.0)).into_inner();
        let mut e27_xy = [0.0; 2];
        for (i, yaw) in [0.0f64, 2.5].into_iter().enumerate() {
            let target = tilt * Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).into_inner();
            let e = tilt_twist_error(
                &rot,
                &target.column(2).into_owned(),
                &target.column(0).into_owned(),
                true,
            );
            assert!((e.xy() - nalgebra::Vector2::new(0.5, 0.0)).norm() < 1e-12);
            assert!((e[2] - yaw).abs() < 1e-12);
            e27_xy[i] = quat_error(&rot, &target).xy().norm();
        }
        assert!((e27_xy[1] - e27_xy[0]).abs() > 0.1, "{e27_xy:?}");
    }

    #[test]
    fn twist_is_dropped_at_the_pole_and_beyond_the_twist_tilt_limit() {
        use nalgebra::Rotation3;
        // A pure yaw error of 0.4 rad: γ = 0.4 with twist_ok, 0 without.
        let rot = Rotation3::from_euler_angles(0.0_f64, 0.0, 0.4).into_inner();
        let (b_c, x_c) = (Vector3::z(), Vector3::x());
        assert!((tilt_twist_error(&rot, &b_c, &x_c, true)[2] + 0.4).abs() < 1e-12);
        assert_eq!(tilt_twist_error(&rot, &b_c, &x_c, false)[2], 0.0);
        // Tilt error 170° (cos = −0.985 < −0.9) with a yaw offset: γ = 0 even with twist_ok.
        let tilt = Rotation3::from_euler_angles(170f64.to_radians(), 0.0, 0.3).into_inner();
        let e = tilt_twist_error(&tilt, &b_c, &x_c, true);
        assert_eq!(e[2], 0.0);
        assert!(e[0].abs() > 2.9, "{e}");
    }

    #[test]
    fn tcst_error_angles_are_the_rotation_vector() {
        // q = [cos(θ/2), sin(θ/2) n]: eq. (27) gives θ n.
        let n = Vector3::new(0.36_f64, -0.48, 0.8);
        for theta in [1e-9_f64, 0.3, 1.7, 3.0] {
            let (s, c) = (0.5 * theta).sin_cos();
            let e = tcst_error_angles(&[c, s * n.x, s * n.y, s * n.z]);
            assert!((e - n * theta).norm() < 1e-12, "θ {theta}: {e}");
        }
    }

    #[test]
    fn tcst_error_angles_take_the_shorter_rotation() {
        // q and −q are the same rotation: the same error angles.
        let q = [-0.6_f64, 0.48, -0.36, 0.528];
        let n: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        let q = q.map(|x| x / n);
        let (a, b) = (tcst_error_angles(&q), tcst_error_angles(&q.map(|x| -x)));
        assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        assert!(a.norm() < core::f64::consts::PI + 1e-12);
    }

    #[test]
    fn upside_down_error_is_finite() {
        let e = tilt_twist_error(
            &Matrix3::identity(),
            &Vector3::new(0.0, 0.0, -1.0),
            &Vector3::x(),
            true,
        );
        assert_eq!(e, Vector3::new(core::f64::consts::PI, 0.0, 0.0));
        let e = tcst_error_angles(&[1.0, 0.0, 0.0, 0.0]);
        assert_eq!(e, Vector3::zeros());
    }
}
