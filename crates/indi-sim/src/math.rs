//! Small rotation helpers shared by the plant, the sensors and the logs.
//!
//! Conventions (paper, Sec. II): `R = [b_x b_y b_z]` maps body to inertial coordinates, ZYX
//! Euler angles ξ = \[φ θ ψ\] with `R = Rz(ψ) Ry(θ) Rx(φ)`. Quaternions are `nalgebra`
//! `Quaternion`s `w + xi + yj + zk` representing the same body → inertial rotation. The plant
//! never integrates Euler angles; they are only computed for logs and metrics.
//!
//! `wrap_pi`, `euler_zyx` and `rotation_zyx` deliberately do not call indi-core's
//! `kinematics` twins: the logs and metrics that judge the controller must not share its code.
use core::f64::consts::PI;

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// Wraps an angle to (−π, π] \[rad\].
pub fn wrap_pi(x_rad: f64) -> f64 {
    let y = (x_rad + PI).rem_euclid(2.0 * PI) - PI;
    if y <= -PI {
        y + 2.0 * PI
    } else {
        y
    }
}

/// Rotation matrix (body → inertial) of a quaternion; the quaternion need not be exactly
/// unit (it is normalised here).
#[inline]
pub fn rotation_of_quaternion(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let n2 = w * w + x * x + y * y + z * z;
    // s = 2/|q|² makes the formula exact for a non-unit q (e.g. inside an RK4 stage).
    let s = if n2 > 0.0 { 2.0 / n2 } else { 0.0 };
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    Matrix3::new(
        1.0 - yy - zz,
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - xx - zz,
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - xx - yy,
    )
}

/// Unit quaternion of a rotation matrix (body → inertial), `w ≥ 0`.
pub fn quaternion_of_rotation(r: &Matrix3<f64>) -> Quaternion<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(r)).into_inner();
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

/// ZYX Euler angles \[φ θ ψ\] of R: φ = atan2(R₃₂, R₃₃), θ = −asin(R₃₁), ψ = atan2(R₂₁, R₁₁) \[rad\].
pub fn euler_zyx(r: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        r[(2, 1)].atan2(r[(2, 2)]),
        -r[(2, 0)].clamp(-1.0, 1.0).asin(),
        yaw_zyx(r),
    )
}

/// ψ of the ZYX Euler angles of `r` \[rad\] (the third element of [`euler_zyx`]).
#[inline]
pub fn yaw_zyx(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

/// `R = Rz(ψ) Ry(θ) Rx(φ)` from ZYX Euler angles \[rad\].
pub fn rotation_zyx(phi_rad: f64, theta_rad: f64, psi_rad: f64) -> Matrix3<f64> {
    let (sf, cf) = phi_rad.sin_cos();
    let (st, ct) = theta_rad.sin_cos();
    let (sp, cp) = psi_rad.sin_cos();
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// Rotation matrix `exp([δ]×)` of a rotation vector δ \[rad\] (axis · angle).
pub fn rotation_of_vector(delta_rad: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*delta_rad).into_inner()
}

/// Hamilton product `q ⊗ (0, ω)`, half of which is the quaternion rate of eq. (3) written on
/// SO(3): `q̇ = ½ q ⊗ (0, Ω)` with Ω in body axes \[rad/s\].
pub fn quaternion_rate(q: &Quaternion<f64>, omega_body_rad_s: &Vector3<f64>) -> Quaternion<f64> {
    let w = Quaternion::new(
        0.0,
        omega_body_rad_s.x,
        omega_body_rad_s.y,
        omega_body_rad_s.z,
    );
    (q * w) * 0.5
}

/// The minimal rotation taking i_z to the unit vector `b` (north Hopf chart, defined for
/// b₃ > −1): `R_N(b) = [[1 − b₁²/(1+b₃), −b₁b₂/(1+b₃), b₁], [−b₁b₂/(1+b₃), 1 − b₂²/(1+b₃), b₂],
/// [−b₁, −b₂, b₃]]`.
fn hopf_north(b: &Vector3<f64>) -> Matrix3<f64> {
    let k = 1.0 / (1.0 + b.z);
    Matrix3::new(
        1.0 - b.x * b.x * k,
        -b.x * b.y * k,
        b.x,
        -b.x * b.y * k,
        1.0 - b.y * b.y * k,
        b.y,
        -b.x,
        -b.y,
        b.z,
    )
}

/// The attitude with body z axis `b` (unit) and heading ψ on the two-chart Hopf fibration:
/// `R = R_N(b) R_z(ψ)` for b₃ ≥ 0 and `R = R_S(b) R_z(ψ)` for b₃ < 0 (more than 90° of tilt),
/// with the south chart `R_S(b) = P R_N(Pᵀ b)`, P = diag(−1, 1, −1) (rotation by π about y),
/// defined away from b = +i_z. Both charts give `R e₃ = b`; ψ is the rotation about b from
/// the chart's zero-heading frame.
pub fn hopf_attitude(b: &Vector3<f64>, psi_rad: f64) -> Matrix3<f64> {
    let (s, c) = psi_rad.sin_cos();
    let rz = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    if b.z >= 0.0 {
        hopf_north(b) * rz
    } else {
        let p = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        p * hopf_north(&(p * b)) * rz
    }
}

/// Heading (yaw) error of the attitude `r` against `r_ref` by the swing–twist decomposition:
/// the minimal rotation (the swing) that takes the reference body z axis onto the actual one
/// is applied to `r_ref`; the remaining rotation `(swing · r_ref)ᵀ r` is a rotation about body
/// z, and its angle (the twist, actual relative to reference) wrapped to (−π, π] is returned.
/// `None` when the tilt error ∠(r_ref e₃, r e₃) exceeds 90° (the twist is then dominated by
/// the choice of swing and not a meaningful heading error).
pub fn swing_twist_yaw_error(r_ref: &Matrix3<f64>, r: &Matrix3<f64>) -> Option<f64> {
    let (b_ref, b) = (r_ref.column(2).into_owned(), r.column(2).into_owned());
    let c = b_ref.dot(&b);
    if c < 0.0 {
        return None;
    }
    let axis = b_ref.cross(&b);
    let s = axis.norm();
    let swing = if s > 1e-12 {
        rotation_of_vector(&(axis / s * s.atan2(c)))
    } else {
        Matrix3::identity()
    };
    let m = (swing * r_ref).transpose() * r;
    Some(wrap_pi(m[(1, 0)].atan2(m[(0, 0)])))
}

/// `true` if every element of the slice is finite.
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_half_open() {
        assert!((wrap_pi(PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_pi(0.3) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn hopf_charts_put_b_on_body_z_and_reduce_to_yaw_when_level() {
        for b in [
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(0.5, 0.4, -0.7),
            Vector3::new(0.0, 0.0, -1.0),
        ] {
            let b = b.normalize();
            let r = hopf_attitude(&b, 0.8);
            assert!((r.column(2) - b).norm() < 1e-12);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
        // The charts' transition (metrics docs): R_N(b) R_z(ψ) = R_S(b) R_z(ψ − 2 atan2(b₂, b₁)).
        let (psi, b) = (0.4, Vector3::new(0.3, 0.4, 0.5).normalize());
        let north = hopf_attitude(&b, psi);
        let p = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        let south = p * hopf_north(&(p * b)) * rotation_zyx(0.0, 0.0, psi - 2.0 * b.y.atan2(b.x));
        assert!((north - south).norm() < 1e-12);
        let level = hopf_attitude(&Vector3::z(), 0.8);
        assert!((level - rotation_zyx(0.0, 0.0, 0.8)).norm() < 1e-12);
    }

    #[test]
    fn swing_twist_yaw_error_is_the_yaw_difference_when_level_and_through_pitch() {
        let e = swing_twist_yaw_error(&rotation_zyx(0.0, 0.0, 0.3), &rotation_zyx(0.0, 0.0, -0.4));
        assert!((e.unwrap() + 0.7).abs() < 1e-12);
        // Pitched through 90° and beyond: a twist δ about body z added to the reference is
        // recovered exactly, whatever the swing on top of it.
        for pitch in [1.4, core::f64::consts::FRAC_PI_2, 2.0, 3.0] {
            let r_ref = rotation_zyx(0.1, pitch, 0.5);
            let twist = rotation_zyx(0.0, 0.0, 0.25);
            // A swing: about an axis perpendicular to the reference body z.
            let b_ref = r_ref.column(2).into_owned();
            let tilt = rotation_of_vector(&(b_ref.cross(&Vector3::new(0.3, -0.2, 0.5)) * 0.2));
            let e = swing_twist_yaw_error(&r_ref, &(tilt * r_ref * twist)).unwrap();
            assert!((e - 0.25).abs() < 1e-9, "pitch {pitch}: {e}");
        }
        // More than 90° of tilt error: undefined.
        let flipped = rotation_zyx(2.0, 0.0, 0.0);
        assert_eq!(swing_twist_yaw_error(&Matrix3::identity(), &flipped), None);
    }

    #[test]
    fn euler_round_trip_and_quaternion_agree() {
        let r = rotation_zyx(0.3, -0.4, 2.5);
        let e = euler_zyx(&r);
        assert!((e - Vector3::new(0.3, -0.4, 2.5)).norm() < 1e-12);
        let q = quaternion_of_rotation(&r);
        assert!((rotation_of_quaternion(&q) - r).norm() < 1e-12);
        // Same rotation for a scaled quaternion, and the same as nalgebra's.
        assert!((rotation_of_quaternion(&(q * 1.7)) - r).norm() < 1e-12);
        let n = UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .into_inner();
        assert!((n - r).norm() < 1e-12);
    }
}
