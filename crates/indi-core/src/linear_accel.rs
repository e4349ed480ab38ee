//! Table I, "Linear acceleration control (INDI)", Sec. III-B: eqs. (18)–(23).
use nalgebra::{Matrix3, Vector3};

use crate::{c, Real};

/// Below this norm [m/s²] a thrust vector is treated as zero and has no direction.
pub const MIN_THRUST_VECTOR_M_S2: f64 = 1e-6;

/// Eq. (18): external force estimate `f_ext = m (a_f − τ_f b_z − g i_z)` \[N\].
#[inline]
pub fn external_force<T: Real>(
    mass_kg: T,
    a_f: &Vector3<T>,
    tau_f: T,
    b_z: &Vector3<T>,
    g_m_s2: T,
) -> Vector3<T> {
    let mut f = a_f - b_z * tau_f;
    f[2] -= g_m_s2;
    f * mass_kg
}

/// Eq. (20): incremental specific-thrust-vector command `(τ b_z)_c = τ_f b_z + a_c − a_f`.
#[inline]
pub fn thrust_vector_incremental<T: Real>(
    tau_f: T,
    b_z: &Vector3<T>,
    a_c: &Vector3<T>,
    a_f: &Vector3<T>,
) -> Vector3<T> {
    b_z * tau_f + a_c - a_f
}

/// Model-based alternative to eq. (20) (linear INDI switched off): from eq. (2) with
/// f_ext = 0, `(τ b_z)_c = a_c − g i_z`.
#[inline]
pub fn thrust_vector_model<T: Real>(a_c: &Vector3<T>, g_m_s2: T) -> Vector3<T> {
    let mut t = *a_c;
    t[2] -= g_m_s2;
    t
}

/// Eq. (21): `T_c = −m ‖(τ b_z)_c‖` \[N\] (negative: thrust acts along −b_z).
#[inline]
pub fn thrust_command<T: Real>(mass_kg: T, thrust_vector: &Vector3<T>) -> T {
    -mass_kg * T::fnorm(thrust_vector)
}

/// Eqs. (22), (23): roll and pitch that align −b_z with the thrust vector for yaw ψ.
///
/// Written with the commanded body axis `n = −(τ b_z)_c / ‖(τ b_z)_c‖`:
/// `φ = asin(n·(i_x sψ − i_y cψ))`, `θ = atan2(n·(i_x cψ + i_y sψ), n·i_z)`.
/// The paper prints (22) with `(τ b_z)_c` in place of n, which returns −φ because τ < 0
/// (see docs/controller-step.md); (23) is a ratio and unaffected, and atan2 extends it past
/// 90° tilt. If the thrust vector is shorter than [`MIN_THRUST_VECTOR_M_S2`], `fallback_b_z`
/// is used as n. Returns `(φ, θ)` \[rad\].
#[inline(always)]
pub fn tilt_from_thrust_vector<T: Real>(
    thrust_vector: &Vector3<T>,
    psi: T,
    fallback_b_z: &Vector3<T>,
) -> (T, T) {
    let norm = T::fnorm(thrust_vector);
    let n = if norm > c::<T>(MIN_THRUST_VECTOR_M_S2) && norm.is_finite() {
        -thrust_vector / norm
    } else {
        *fallback_b_z
    };
    let (sp, cp) = psi.fsin_cos();
    let roll_arg = (n[0] * sp - n[1] * cp).clamp(-T::one(), T::one());
    let phi = roll_arg.fasin();
    let theta = (n[0] * cp + n[1] * sp).fatan2(n[2]);
    (phi, theta)
}

/// Body z axis b_z = R e₃.
#[inline]
pub fn body_z<T: Real>(rotation: &Matrix3<T>) -> Vector3<T> {
    rotation.column(2).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rotation_from_euler;

    #[test]
    fn thrust_vector_model_is_eq2_without_f_ext() {
        // a = g i_z + τ b_z (eq. (2), f_ext = 0), so (τ b_z)_c = a_c − g i_z: at rest, −g i_z
        // (specific thrust upward in the z-down frame).
        let g = 9.80665;
        assert_eq!(
            thrust_vector_model(&Vector3::zeros(), g),
            Vector3::new(0.0, 0.0, -g)
        );
        let a_c = Vector3::new(1.0, -2.0, 0.5);
        assert_eq!(
            thrust_vector_model(&a_c, g),
            Vector3::new(1.0, -2.0, 0.5 - g)
        );
    }

    #[test]
    fn tilt_inverts_b_z() {
        for &(f, t, p) in &[
            (0.3_f64, -0.4_f64, 2.0_f64),
            (-0.9, 0.7, -3.0),
            (0.0, 1.2, 0.5),
            (0.5, 0.0, 0.0),
        ] {
            let xi = Vector3::new(f, t, p);
            let bz = rotation_from_euler(&xi).column(2).into_owned();
            let tau = -12.0;
            let (phi, theta) = tilt_from_thrust_vector(&(bz * tau), p, &Vector3::z());
            assert!(
                (phi - f).abs() < 1e-12 && (theta - t).abs() < 1e-12,
                "{phi} {theta} vs {f} {t}"
            );
        }
    }

    #[test]
    fn paper_eq22_as_printed_has_opposite_sign() {
        let xi = Vector3::new(0.3_f64, 0.0, 0.0);
        let tv = rotation_from_euler(&xi).column(2).into_owned() * -10.0;
        let printed = (tv.dot(&Vector3::new(0.0, -1.0, 0.0)) / tv.norm()).asin();
        assert!((printed + 0.3).abs() < 1e-12);
    }

    #[test]
    fn incremental_law_is_exact_for_constant_disturbance() {
        // Plant: a = τ b_z + g i_z + f/m. If the measured a_f, τ_f are exact, commanding
        // (τ b_z)_c makes a = a_c exactly (eq. 19), whatever f is.
        let g = 9.81;
        let f_over_m = Vector3::new(1.5, -2.0, 0.7);
        let bz = Vector3::new(0.1, -0.2, 1.0).normalize();
        let tau_f = -10.0;
        let a_f = bz * tau_f + Vector3::new(0.0, 0.0, g) + f_over_m;
        let a_c = Vector3::new(3.0, 1.0, -2.0);
        let tv = thrust_vector_incremental(tau_f, &bz, &a_c, &a_f);
        let a_new = tv + Vector3::new(0.0, 0.0, g) + f_over_m;
        assert!((a_new - a_c).norm() < 1e-12);
        let f_est = external_force(1.0, &a_f, tau_f, &bz, g);
        assert!((f_est - f_over_m).norm() < 1e-12);
    }
}
