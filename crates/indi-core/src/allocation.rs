//! Table I, "Moment and thrust control (inversion)", Sec. III-E: eq. (34), solved for the motor
//! speeds by projected Newton iteration with the analytic Jacobian.
//!
//! `F(ω) = G1 ω°² + Δt⁻¹ G2 (ω − ω_f) − [μ_c; T_c]`, `∂F/∂ω = 2 G1 diag(ω) + Δt⁻¹ G2`.
//! Iterates start at the filtered speeds ω_f and are clamped to [ω_min, ω_max] after every
//! step. Convergence is judged on the scaled residual `maxᵢ |Fᵢ| / sᵢ` with
//! `sᵢ = Σⱼ |G1ᵢⱼ| ω_max²` (each row's largest possible magnitude), so moments and thrust are
//! weighed alike.
use nalgebra::{Vector3, Vector4};

use crate::{c, Quadrotor, Real};

/// Settings of the Newton solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings<T> {
    /// Maximum iterations (≥ 1).
    pub max_iter: u8,
    /// Tolerance on the scaled residual.
    pub tol: T,
    /// `false`: exactly one iteration from ω_f, i.e. the linearised inversion of
    /// state-of-the-art INDI.
    pub full_newton: bool,
}

/// Result of the inversion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inversion<T> {
    /// ω_c [rad/s], within bounds.
    pub omega_c: Vector4<T>,
    /// Iterations performed.
    pub iterations: u8,
    /// Final scaled residual (dimensionless).
    pub residual: T,
    /// Residual below tolerance.
    pub converged: bool,
    /// Bit i set if motor i+1 ended on a speed bound.
    pub saturated: u8,
}

/// Scaled residual `maxᵢ |Fᵢ| / sᵢ`.
fn scaled_residual<T: Real>(f: &Vector4<T>, scale: &Vector4<T>) -> T {
    let mut r = T::zero();
    for i in 0..4 {
        let v = f[i].abs() / scale[i];
        // NaN-propagating max: a NaN residual is reported, never hidden.
        if !(v <= r) {
            r = v;
        }
    }
    r
}

/// Eq. (34): solves `[μ_c; T_c] = G1 ω_c°² + Δt⁻¹ G2 (ω_c − ω_f)` for ω_c.
///
/// Never panics; with a singular Jacobian (impossible for ω > 0 unless G1 is singular, which
/// [`Quadrotor::new`] excludes) it stops and reports the residual reached.
pub fn invert<T: Real>(
    quad: &Quadrotor<T>,
    mu_c: &Vector3<T>,
    thrust_c: T,
    omega_f: &Vector4<T>,
    dt_s: T,
    settings: &NewtonSettings<T>,
) -> Inversion<T> {
    let (w_min, w_max) = quad.omega_bounds();
    let g1 = quad.g1();
    let g2_dt = quad.g2() / dt_s;
    let target = Vector4::new(mu_c[0], mu_c[1], mu_c[2], thrust_c);
    let w_max2 = w_max * w_max;
    let scale = Vector4::from_fn(|i, _| g1.row(i).abs().sum() * w_max2);
    let w_floor = w_max * c::<T>(1e-3);
    let clamp = |w: Vector4<T>| w.map(|x| if x.is_finite() { x.clamp(w_min, w_max) } else { w_min });

    let residual_at = |w: &Vector4<T>| g1 * w.component_mul(w) + g2_dt * (w - omega_f) - target;
    let mut w = clamp(*omega_f);
    let mut f = residual_at(&w);
    let mut r = scaled_residual(&f, &scale);
    let max_iter = if settings.full_newton { settings.max_iter.max(1) } else { 1 };
    let mut iterations = 0u8;
    while iterations < max_iter && (!settings.full_newton || !(r < settings.tol)) {
        let w_j = w.map(|x| x.max(w_floor));
        let jac = g1 * nalgebra::Matrix4::from_diagonal(&(w_j * c::<T>(2.0))) + g2_dt;
        let step = match jac.lu().solve(&f) {
            Some(s) if crate::all_finite(&s) => s,
            _ => break,
        };
        w = clamp(w - step);
        f = residual_at(&w);
        r = scaled_residual(&f, &scale);
        iterations += 1;
    }
    let mut saturated = 0u8;
    for i in 0..4 {
        if w[i] <= w_min || w[i] >= w_max {
            saturated |= 1 << i;
        }
    }
    Inversion { omega_c: w, iterations, residual: r, converged: r < settings.tol, saturated }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> NewtonSettings<f64> {
        NewtonSettings { max_iter: 8, tol: 1e-12, full_newton: true }
    }

    #[test]
    fn round_trip_recovers_speeds() {
        let q = Quadrotor::paper_default();
        let dt = 0.002;
        let omega_f = Vector4::new(1300.0, 1450.0, 1250.0, 1500.0);
        let omega_true = Vector4::new(1400.0, 1380.0, 1500.0, 1600.0);
        // Forward model eq. (34) with ω̇ = (ω − ω_f)/Δt.
        let (mu, t) = q.wrench(&omega_true, &((omega_true - omega_f) / dt));
        let inv = invert(&q, &mu, t, &omega_f, dt, &settings());
        assert!(inv.converged, "{inv:?}");
        assert!((inv.omega_c - omega_true).norm() < 1e-6, "{}", inv.omega_c - omega_true);
        assert!(inv.iterations <= 6);
        assert_eq!(inv.saturated, 0);
    }

    #[test]
    fn linearised_step_is_worse_than_newton_for_large_changes() {
        let q = Quadrotor::paper_default();
        let dt = 0.002;
        let omega_f = Vector4::repeat(1000.0);
        let omega_true = Vector4::new(1800.0, 1700.0, 1900.0, 1600.0);
        let (mu, t) = q.wrench(&omega_true, &((omega_true - omega_f) / dt));
        let lin = invert(&q, &mu, t, &omega_f, dt, &NewtonSettings { full_newton: false, ..settings() });
        let newton = invert(&q, &mu, t, &omega_f, dt, &settings());
        assert_eq!(lin.iterations, 1);
        assert!(lin.residual > 1e3 * newton.residual.max(1e-15));
    }

    #[test]
    fn infeasible_request_is_clamped_and_flagged() {
        let q = Quadrotor::paper_default();
        let inv = invert(&q, &Vector3::zeros(), -500.0, &Vector4::repeat(1400.0), 0.002, &settings());
        assert_eq!(inv.saturated, 0b1111);
        assert!(!inv.converged);
        assert!(inv.omega_c.iter().all(|&w| w == 2400.0));
    }

    #[test]
    fn handles_zero_and_nan_start() {
        let q = Quadrotor::paper_default();
        let inv = invert(&q, &Vector3::zeros(), -9.6, &Vector4::new(0.0, f64::NAN, 0.0, 0.0), 0.002, &settings());
        assert!(inv.omega_c.iter().all(|w| w.is_finite()));
    }
}
