//! Table I, "Position and velocity control (PD)", Sec. III-A.
use nalgebra::{Matrix3, Vector3};

use crate::Real;

/// Eq. (16): gravity-corrected filtered acceleration in the inertial frame,
/// `a_f = R a_f^b + g i_z`, from the filtered accelerometer (specific force) a_f^b.
#[inline]
pub fn accel_inertial<T: Real>(
    rotation: &Matrix3<T>,
    a_f_body: &Vector3<T>,
    g_m_s2: T,
) -> Vector3<T> {
    let mut a = rotation * a_f_body;
    a[2] += g_m_s2;
    a
}

/// Eq. (17): `a_c = K_x(x_ref − x) + K_v(v_ref − v) + K_a(a_ref − a_f) + a_ref` (diagonal gains
/// as vectors, applied component-wise), with the feedback part (everything but a_ref) limited
/// to the norm `max_feedback_m_s2` (not in the paper: keeps a large initial error from
/// commanding more than the vehicle has; +∞ disables it). Returns a_c [m/s²].
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn accel_command<T: Real>(
    k_x: &Vector3<T>,
    k_v: &Vector3<T>,
    k_a: &Vector3<T>,
    x_ref: &Vector3<T>,
    v_ref: &Vector3<T>,
    a_ref: &Vector3<T>,
    x: &Vector3<T>,
    v: &Vector3<T>,
    a_f: &Vector3<T>,
    max_feedback_m_s2: T,
) -> Vector3<T> {
    let fb = k_x.component_mul(&(x_ref - x))
        + k_v.component_mul(&(v_ref - v))
        + k_a.component_mul(&(a_ref - a_f));
    let n = T::fnorm(&fb);
    let fb = if n > max_feedback_m_s2 && n.is_finite() {
        fb * (max_feedback_m_s2 / n)
    } else {
        fb
    };
    fb + a_ref
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_accelerometer_gives_zero_inertial_accel() {
        let a = accel_inertial(&Matrix3::identity(), &Vector3::new(0.0, 0.0, -9.81), 9.81);
        assert!(a.norm() < 1e-15);
    }

    #[test]
    fn pd_is_componentwise() {
        let k = Vector3::new(1.0, 2.0, 3.0);
        let z = Vector3::zeros();
        let a = accel_command(
            &k,
            &z,
            &z,
            &Vector3::new(1.0, 1.0, 1.0),
            &z,
            &z,
            &z,
            &z,
            &z,
            f64::INFINITY,
        );
        assert_eq!(a, k);
        // The feedback part is limited in norm, the feed-forward a_ref is not.
        let a_ref = Vector3::new(0.0, 0.0, 3.0);
        let a = accel_command(
            &k,
            &z,
            &z,
            &Vector3::new(10.0, 10.0, 10.0),
            &z,
            &a_ref,
            &z,
            &z,
            &z,
            2.0,
        );
        assert!(((a - a_ref).norm() - 2.0).abs() < 1e-12);
        assert!(((a - a_ref).normalize() - k.normalize()).norm() < 1e-12);
    }
}
