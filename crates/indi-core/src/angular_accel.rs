//! Table I, "Angular acceleration control (INDI)", Sec. III-D: eqs. (31)–(33).
use nalgebra::{Matrix3, Vector3};

use crate::Real;

/// Eq. (31): external moment estimate `μ_ext = J Ω̇_f − μ_f + Ω_f × J Ω_f` [N·m].
#[inline]
pub fn external_moment<T: Real>(
    j: &Matrix3<T>,
    omega_f: &Vector3<T>,
    omega_dot_f: &Vector3<T>,
    mu_f: &Vector3<T>,
) -> Vector3<T> {
    j * omega_dot_f - mu_f + omega_f.cross(&(j * omega_f))
}

/// Eq. (33): `μ_c = μ_f + J (Ω̇_c − Ω̇_f)` [N·m].
#[inline]
pub fn moment_incremental<T: Real>(
    j: &Matrix3<T>,
    mu_f: &Vector3<T>,
    omega_dot_c: &Vector3<T>,
    omega_dot_f: &Vector3<T>,
) -> Vector3<T> {
    mu_f + j * (omega_dot_c - omega_dot_f)
}

/// Model-based alternative to eq. (33) (angular INDI switched off): eq. (4) inverted with
/// μ_ext = 0, `μ_c = J Ω̇_c + Ω × J Ω`.
#[inline]
pub fn moment_model<T: Real>(
    j: &Matrix3<T>,
    omega: &Vector3<T>,
    omega_dot_c: &Vector3<T>,
) -> Vector3<T> {
    j * omega_dot_c + omega.cross(&(j * omega))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incremental_law_rejects_constant_external_moment() {
        // Eq. (32): with exact measurements, applying μ_c gives Ω̇ = Ω̇_c whatever μ_ext is.
        let j = Matrix3::new(6e-3, 1e-4, 0.0, 1e-4, 6.5e-3, 0.0, 0.0, 0.0, 11e-3);
        let om = Vector3::new(1.0, -2.0, 0.5);
        let mu_ext = Vector3::new(0.02, -0.01, 0.005);
        let mu_f = Vector3::new(0.1, 0.05, -0.02);
        let plant =
            |mu: Vector3<f64>| j.try_inverse().unwrap() * (mu + mu_ext - om.cross(&(j * om)));
        let om_dot_f = plant(mu_f);
        assert!((external_moment(&j, &om, &om_dot_f, &mu_f) - mu_ext).norm() < 1e-12);
        let om_dot_c = Vector3::new(5.0, -3.0, 1.0);
        let mu_c = moment_incremental(&j, &mu_f, &om_dot_c, &om_dot_f);
        assert!((plant(mu_c) - om_dot_c).norm() < 1e-9);
    }
}
