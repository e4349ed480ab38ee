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
    // `Rotation3::from_matrix` iterates until it converges, which a non-finite matrix never
    // does (a hang); bounded here at 100 iterations with the same tolerance (f64::EPSILON), so
    // a converging input gives the same bits as before.
    let rot = Rotation3::from_matrix_eps(r, f64::EPSILON, 100, Rotation3::identity());
    let q = UnitQuaternion::from_rotation_matrix(&rot).into_inner();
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

/// `true` if every element of the slice is finite.
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-finite matrix returns (a NaN or identity quaternion) instead of hanging in the
    /// rotation fit; a rotation comes back as itself.
    #[test]
    fn quaternion_of_rotation_terminates_on_non_finite_input() {
        let q = quaternion_of_rotation(&Matrix3::repeat(f64::NAN));
        assert!(
            q.coords.iter().all(|x| x.is_nan()) || (q.w - 1.0).abs() < 1e-12,
            "{q:?}"
        );
        let r = rotation_zyx(0.3, -0.4, 2.5);
        let back = UnitQuaternion::from_quaternion(quaternion_of_rotation(&r)).to_rotation_matrix();
        assert!((back.matrix() - r).norm() < 1e-12);
    }

    #[test]
    fn wrap_is_half_open() {
        assert!((wrap_pi(PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_pi(0.3) - 0.3).abs() < 1e-15);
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
