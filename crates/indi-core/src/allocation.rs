//! Table I, "Moment and thrust control (inversion)", Sec. III-E: eq. (34), solved for the motor
//! speeds by projected Newton iteration with the analytic Jacobian.
//!
//! `F(ω) = G1 ω°² + Δt⁻¹ G2 (ω − ω_f) − [μ_c; T_c]`, `∂F/∂ω = 2 G1 diag(ω) + Δt⁻¹ G2`.
//! The Newton step `(∂F/∂ω)⁻¹ F` is applied in closed form (Sherman–Morrison on the rank-one
//! G2, see `newton_step`), not by a 4×4 elimination.
//! Iterates start at the filtered speeds ω_f and are clamped to [ω_min, ω_max] after every
//! step. Convergence is judged on the scaled residual `maxᵢ |Fᵢ| / sᵢ` with
//! `sᵢ = Σⱼ |G1ᵢⱼ| ω_max²` (each row's largest possible magnitude), so moments and thrust are
//! weighed alike.
//!
//! ## Saturation priority
//! When the Newton solution of the full command ends on a speed bound, [`prioritize`] checks
//! the requested wrench against the bounds in the steady-state sense (ω°² = G1⁻¹[μ; T] within
//! [ω_min², ω_max²], the G2 transient left out — linear constraints,
//! so the largest feasible command is found in closed form by interval intersection), and, if it
//! is out of reach, gives up in this order, as weighted-least-squares allocators with axis
//! priorities do (Paparazzi, INDIflight): (1) the yaw moment is replaced by the feasible one closest to the request;
//! (2) if no yaw moment makes it feasible, the thrust is moved toward the feasible range (roll and
//! pitch kept), then as much yaw as fits is restored; (3) if roll/pitch alone are out of reach at
//! that thrust, the roll/pitch moment is scaled down. The Newton solve then inverts the reduced
//! wrench (with the G2 term), clamping any remaining transient excess.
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
    /// Apply the saturation priority of [`prioritize`] first (`false`: clamp only).
    pub prioritize: bool,
}

/// Bits of [`Inversion::priority`]: which parts of the command [`prioritize`] gave up.
pub mod priority {
    /// The yaw moment was reduced.
    pub const YAW: u8 = 1;
    /// The thrust was changed.
    pub const THRUST: u8 = 2;
    /// The roll/pitch moment was scaled down.
    pub const ROLL_PITCH: u8 = 4;
}

/// The interval of s for which `lo ≤ base + s·dir ≤ hi` holds component-wise, if non-empty.
pub fn feasible_interval<T: Real>(
    base: &Vector4<T>,
    dir: &Vector4<T>,
    lo: T,
    hi: T,
) -> Option<(T, T)> {
    let big = T::max_value().unwrap_or(c::<T>(1e30));
    let (mut a, mut b) = (-big, big);
    for i in 0..4 {
        let d = dir[i];
        if d.abs() <= T::default_epsilon() * (T::one() + base[i].abs()) {
            if base[i] < lo || base[i] > hi {
                return None;
            }
            continue;
        }
        let (s1, s2) = ((lo - base[i]) / d, (hi - base[i]) / d);
        let (smin, smax) = if s1 <= s2 { (s1, s2) } else { (s2, s1) };
        a = crate::max_nn(smin, a); // a is never NaN
        b = crate::min_nn(smax, b);
    }
    if a <= b && a.is_finite() && b.is_finite() {
        Some((a, b))
    } else {
        None
    }
}

/// Saturation priority (module docs): returns the reduced `(μ, T)` and the [`priority`] bits.
// Out of line: it runs only on saturation (see `invert`).
#[inline(never)]
pub fn prioritize<T: Real>(
    quad: &Quadrotor<T>,
    mu_c: &Vector3<T>,
    thrust_c: T,
) -> (Vector3<T>, T, u8) {
    let (w_min, w_max) = quad.omega_bounds();
    let (lo, hi) = (w_min * w_min, w_max * w_max);
    let gi = quad.g1_inv();
    let z = T::zero();
    let u = |mx: T, my: T, mz: T, t: T| gi * Vector4::new(mx, my, mz, t);
    let within = |v: &Vector4<T>| v.iter().all(|&x| x >= lo && x <= hi);
    let (mx, my, mz, t) = (mu_c[0], mu_c[1], mu_c[2], thrust_c);
    if within(&u(mx, my, mz, t)) {
        return (*mu_c, t, 0);
    }
    let yaw_dir = gi.column(2).into_owned();
    let thrust_dir = gi.column(3).into_owned();
    // (1) Yaw: the μz closest to the request that fits.
    if let Some((a, b)) = feasible_interval(&u(mx, my, z, t), &yaw_dir, lo, hi) {
        return (Vector3::new(mx, my, mz.clamp(a, b)), t, priority::YAW);
    }
    // (2) Thrust, with μz = 0: the T closest to the request that fits roll/pitch.
    if let Some((a, b)) = feasible_interval(&u(mx, my, z, z), &thrust_dir, lo, hi) {
        let t2 = t.clamp(a, b);
        let mz2 = feasible_interval(&u(mx, my, z, t2), &yaw_dir, lo, hi)
            .map_or(z, |(a, b)| mz.clamp(a, b));
        let bits = priority::THRUST | if mz2 == mz { 0 } else { priority::YAW };
        return (Vector3::new(mx, my, mz2), t2, bits);
    }
    // (3) Roll/pitch: at the thrust closest to the request within [T(ω_max), T(ω_min)], the
    // largest scale γ ∈ [0, 1] of (μx, μy) that fits (γ = 0 always fits there).
    let t_lo = -quad.params().k_tau_n_s2_rad2 * c::<T>(4.0) * hi;
    let t_hi = -quad.params().k_tau_n_s2_rad2 * c::<T>(4.0) * lo;
    let t3 = t.clamp(t_lo, t_hi);
    let gamma = feasible_interval(&u(z, z, z, t3), &u(mx, my, z, z), lo, hi)
        .map_or(z, |(_, b)| b.clamp(z, T::one()));
    (
        Vector3::new(mx * gamma, my * gamma, z),
        t3,
        priority::YAW | priority::THRUST | priority::ROLL_PITCH,
    )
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
    /// What [`prioritize`] gave up ([`priority`] bits; 0: the full command was feasible).
    pub priority: u8,
    /// The moment actually inverted (after prioritisation) [N·m].
    pub moment_nm: Vector3<T>,
    /// The thrust actually inverted (after prioritisation) \[N\].
    pub thrust_n: T,
}

/// Scaled residual `maxᵢ |Fᵢ| / sᵢ`.
fn scaled_residual<T: Real>(f: &Vector4<T>, scale: &Vector4<T>) -> T {
    let mut r = T::zero();
    for i in 0..4 {
        let v = f[i].abs() / scale[i];
        // NaN-propagating max: a NaN residual is reported, never hidden.
        if v.is_nan_value() || v > r {
            r = v;
        }
    }
    r
}

/// Eq. (34): solves `[μ_c; T_c] = G1 ω_c°² + Δt⁻¹ G2 (ω_c − ω_f)` for ω_c.
///
/// The full command is tried first; only if its solution ends on a speed bound (or does not
/// converge) and `settings.prioritize` is set is the command reduced by [`prioritize`] and
/// solved again. Never panics; with a singular Jacobian (impossible for ω > 0 unless G1 is
/// singular, which [`Quadrotor::new`] excludes) it stops and reports the residual reached.
pub fn invert<T: Real>(
    quad: &Quadrotor<T>,
    mu_c: &Vector3<T>,
    thrust_c: T,
    omega_f: &Vector4<T>,
    dt_s: T,
    settings: &NewtonSettings<T>,
) -> Inversion<T> {
    // One call site of `newton` (a loop of at most two passes). `newton` and `prioritize`
    // stay out of line (#[inline(never)]): inlined, their registers and slots made the
    // whole step spill more (measured on the M4F: +90 and +130 instructions per step).
    let (mut mu, mut thrust, mut prio) = (*mu_c, thrust_c, 0u8);
    loop {
        let mut inv = newton(quad, &mu, thrust, omega_f, dt_s, settings);
        if prio != 0 {
            inv.priority = prio;
            return inv;
        }
        if !settings.prioritize || (inv.saturated == 0 && inv.converged) {
            return inv;
        }
        (mu, thrust, prio) = prioritize(quad, mu_c, thrust_c);
        if prio == 0 {
            return inv;
        }
    }
}

/// The Newton step `δ = Jac⁻¹ F` for the Jacobian of eq. (34), `Jac = G1 D + Δt⁻¹ G2` with
/// `D = diag(2ω)` (ω already floored, so D is invertible).
///
/// G2 of eq. (7) has one non-zero row, the yaw row g₂ᵀ = J_rz [−1 1 −1 1], so
/// `Jac = G1 D (I + u vᵀ)` with `v = g₂ / Δt` and `u = D⁻¹ G1⁻¹ e₃`, and Sherman–Morrison gives,
/// with the G1⁻¹ that [`Quadrotor`] precomputes,
///
/// `δ = y − u (vᵀ y) / (1 + vᵀ u)`, `y = D⁻¹ G1⁻¹ F`.
///
/// No elimination and no pivot search: ~40 multiply-adds instead of a 4×4 LU. For the
/// eq. (6) layout G1⁻¹ e₃ = [−1 1 −1 1] / (4 k_μz), so `vᵀu = Σᵢ J_rz / (8 k_μz ωᵢ Δt) ≥ 0`
/// and the denominator is ≥ 1 (= 1 without rotor inertia). `None` if the step is not finite.
fn newton_step<T: Real>(
    g1_inv: &nalgebra::Matrix4<T>,
    g2_yaw_dt: &Vector4<T>,
    two_w: &Vector4<T>,
    f: &Vector4<T>,
) -> Option<Vector4<T>> {
    let y = (g1_inv * f).component_div(two_w);
    let u = g1_inv.column(2).component_div(two_w);
    let step = y - u * (g2_yaw_dt.dot(&y) / (T::one() + g2_yaw_dt.dot(&u)));
    if crate::all_finite(&step) {
        Some(step)
    } else {
        None
    }
}

/// Projected Newton iteration for eq. (34) (no prioritisation).
#[inline(never)]
fn newton<T: Real>(
    quad: &Quadrotor<T>,
    mu: &Vector3<T>,
    thrust: T,
    omega_f: &Vector4<T>,
    dt_s: T,
    settings: &NewtonSettings<T>,
) -> Inversion<T> {
    let (w_min, w_max) = quad.omega_bounds();
    let (g1, g1_inv) = (quad.g1(), quad.g1_inv());
    let g2_yaw_dt = quad.g2().row(2).transpose() / dt_s;
    let target = Vector4::new(mu[0], mu[1], mu[2], thrust);
    let scale = *quad.residual_scale();
    let w_floor = w_max * c::<T>(1e-3);
    // Projection onto [ω_min, ω_max]; NaN and ±∞ go to ω_min. Written with the finite-range
    // test first (two comparisons in the common case); same result as
    // `if x.is_finite() { x.clamp(w_min, w_max) } else { w_min }`.
    let clamp = |w: Vector4<T>| {
        w.map(|x| {
            if x >= w_min && x <= w_max {
                x
            } else if x > w_max && x.is_finite() {
                w_max
            } else {
                w_min
            }
        })
    };

    let residual_at = |w: &Vector4<T>| {
        let mut f = g1 * w.component_mul(w) - target;
        f.z += g2_yaw_dt.dot(&(w - omega_f));
        f
    };
    // Converged: |Fᵢ| < tol·sᵢ in every row, i.e. scaled residual < tol, tested without a
    // division per row (false for NaN: keep iterating). The residual is reported once, at the end.
    let tol_f = scale * settings.tol;
    let done = |f: &Vector4<T>| (0..4).all(|i| f[i].abs() < tol_f[i]);
    let mut w = clamp(*omega_f);
    let mut f = residual_at(&w);
    let max_iter = if settings.full_newton {
        settings.max_iter.max(1)
    } else {
        1
    };
    let mut iterations = 0u8;
    while iterations < max_iter && (!settings.full_newton || !done(&f)) {
        // w is finite and ≥ ω_min here (clamped): the floor only matters if ω_min is below
        // it (a plain comparison then equals `max`).
        let two_w = if w_min >= w_floor {
            w * c::<T>(2.0)
        } else {
            w.map(|x| (if x > w_floor { x } else { w_floor }) * c::<T>(2.0))
        };
        let Some(step) = newton_step(g1_inv, &g2_yaw_dt, &two_w, &f) else {
            break;
        };
        w = clamp(w - step);
        f = residual_at(&w);
        iterations += 1;
    }
    let mut saturated = 0u8;
    for i in 0..4 {
        if w[i] <= w_min || w[i] >= w_max {
            saturated |= 1 << i;
        }
    }
    Inversion {
        omega_c: w,
        iterations,
        residual: scaled_residual(&f, &scale),
        converged: done(&f),
        saturated,
        priority: 0,
        moment_nm: *mu,
        thrust_n: thrust,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> NewtonSettings<f64> {
        NewtonSettings {
            max_iter: 8,
            tol: 1e-12,
            full_newton: true,
            prioritize: true,
        }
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
        assert!(
            (inv.omega_c - omega_true).norm() < 1e-6,
            "{}",
            inv.omega_c - omega_true
        );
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
        let lin = invert(
            &q,
            &mu,
            t,
            &omega_f,
            dt,
            &NewtonSettings {
                full_newton: false,
                ..settings()
            },
        );
        let newton = invert(&q, &mu, t, &omega_f, dt, &settings());
        assert_eq!(lin.iterations, 1);
        assert!(lin.residual > 1e3 * newton.residual.max(1e-15));
    }

    #[test]
    fn infeasible_request_is_clamped_and_flagged() {
        let q = Quadrotor::paper_default();
        let inv = invert(
            &q,
            &Vector3::zeros(),
            -500.0,
            &Vector4::repeat(1400.0),
            0.002,
            &NewtonSettings {
                prioritize: false,
                ..settings()
            },
        );
        assert_eq!(inv.saturated, 0b1111);
        assert!(!inv.converged);
        assert!(inv.omega_c.iter().all(|&w| w == 2400.0));
        // With priority: thrust is brought into range and then met exactly.
        let inv = invert(
            &q,
            &Vector3::zeros(),
            -500.0,
            &Vector4::repeat(1400.0),
            0.030,
            &settings(),
        );
        assert_eq!(inv.priority & priority::THRUST, priority::THRUST);
        assert!((inv.thrust_n + 4.0 * 1.25e-6 * 2400.0f64.powi(2)).abs() < 1e-9);
    }

    fn steady_speeds_within(q: &Quadrotor<f64>, mu: &Vector3<f64>, t: f64) -> bool {
        let u = q.g1_inv() * Vector4::new(mu[0], mu[1], mu[2], t);
        u.iter().all(|&x| {
            x >= 200.0f64.powi(2) * (1.0 - 1e-12) && x <= 2400.0f64.powi(2) * (1.0 + 1e-12)
        })
    }

    #[test]
    fn priority_gives_up_yaw_first_then_thrust_then_roll_pitch() {
        let q = Quadrotor::paper_default();
        let hover_t = -0.98 * 9.80665;
        // Feasible: untouched.
        let m = Vector3::new(0.1, -0.1, 0.02);
        assert_eq!(prioritize(&q, &m, hover_t), (m, hover_t, 0));
        // Too much yaw: only μz shrinks, as little as possible (on the boundary).
        let m = Vector3::new(0.2, 0.1, 1.0);
        let (m2, t2, bits) = prioritize(&q, &m, hover_t);
        assert_eq!(bits, priority::YAW);
        assert_eq!((m2[0], m2[1], t2), (0.2, 0.1, hover_t));
        assert!(m2[2] > 0.0 && m2[2] < 1.0 && steady_speeds_within(&q, &m2, t2));
        assert!(!steady_speeds_within(
            &q,
            &Vector3::new(0.2, 0.1, m2[2] * 1.001),
            t2
        ));
        // Roll demand too big at full thrust: thrust gives way, roll kept.
        let m = Vector3::new(1.2, 0.0, 0.0);
        let (m2, t2, bits) = prioritize(&q, &m, -28.0);
        assert_eq!(bits & priority::THRUST, priority::THRUST);
        assert_eq!(bits & priority::ROLL_PITCH, 0);
        assert_eq!(m2[0], 1.2);
        assert!(t2 > -28.0 && steady_speeds_within(&q, &m2, t2));
        // Roll demand beyond any thrust: scaled down, still on the boundary.
        let m = Vector3::new(5.0, 5.0, 0.5);
        let (m2, t2, bits) = prioritize(&q, &m, hover_t);
        assert_eq!(
            bits,
            priority::YAW | priority::THRUST | priority::ROLL_PITCH
        );
        assert!(steady_speeds_within(&q, &m2, t2));
        assert!((m2[0] / m2[1] - 1.0).abs() < 1e-12 && m2[0] < 5.0);
    }

    #[test]
    fn speeds_below_the_minimum_are_clamped_to_it() {
        // Almost no thrust and no priority: Newton asks for ω ≈ 45 rad/s, below ω_min = 200;
        // the projection gives ω_min (not ω_max) and flags every motor.
        let q = Quadrotor::paper_default();
        let no_priority = NewtonSettings {
            prioritize: false,
            ..settings()
        };
        let inv = invert(
            &q,
            &Vector3::zeros(),
            -0.01,
            &Vector4::repeat(1400.0),
            0.002,
            &no_priority,
        );
        assert_eq!(inv.saturated, 0b1111);
        assert!(inv.omega_c.iter().all(|&w| w == 200.0), "{}", inv.omega_c);
    }

    #[test]
    fn reported_residual_is_the_scaled_residual_of_the_returned_speeds() {
        // One Newton step from far away (not converged): the reported residual is
        // maxᵢ |Fᵢ| / sᵢ of eq. (34) at the returned ω_c, recomputed from the forward model.
        let q = Quadrotor::paper_default();
        let (dt, omega_f) = (0.002, Vector4::new(900.0, 1900.0, 1100.0, 1700.0));
        let (mu, t) = (Vector3::new(0.3, -0.2, 0.05), -12.0);
        let one_step = NewtonSettings {
            max_iter: 1,
            prioritize: false,
            ..settings()
        };
        let inv = invert(&q, &mu, t, &omega_f, dt, &one_step);
        assert!(!inv.converged && inv.saturated == 0, "{inv:?}");
        let w = inv.omega_c;
        let (mu_w, t_w) = q.wrench(&w, &((w - omega_f) / dt));
        let f = Vector4::new(mu_w[0] - mu[0], mu_w[1] - mu[1], mu_w[2] - mu[2], t_w - t);
        let s = q.residual_scale();
        let want = (0..4).map(|i| f[i].abs() / s[i]).fold(0.0, f64::max);
        assert!(want > 1e-6, "{want}");
        assert!(
            (inv.residual - want).abs() <= 1e-9 * want,
            "{} vs {want}",
            inv.residual
        );
    }

    #[test]
    fn newton_from_standstill_with_zero_minimum_speed_converges() {
        // ω_min = 0 lies below the Jacobian floor 1e-3 ω_max: the floor keeps 2ω invertible
        // for the motor at rest and leaves the others' Jacobian exact.
        let mut p = crate::QuadrotorParams::paper_default();
        p.omega_min_rad_s = 0.0;
        let q = Quadrotor::new(p).unwrap();
        let dt = 0.002;
        let omega_f = Vector4::new(0.0, 1450.0, 1250.0, 1500.0);
        let omega_true = Vector4::new(1400.0, 1380.0, 1500.0, 1600.0);
        let (mu, t) = q.wrench(&omega_true, &((omega_true - omega_f) / dt));
        let inv = invert(&q, &mu, t, &omega_f, dt, &settings());
        assert!(inv.converged, "{inv:?}");
        assert!((inv.omega_c - omega_true).norm() < 1e-6, "{}", inv.omega_c);
    }

    #[test]
    fn an_unconverged_step_inside_the_bounds_is_still_prioritised() {
        // −0.1 N needs ω ≈ 141 rad/s < ω_min: one Newton step from 1400 rad/s lands at ≈ 707,
        // inside the bounds but not converged; the priority still raises the thrust to the
        // least the motors give (4 k_τ ω_min² = 0.2 N).
        let q = Quadrotor::paper_default();
        let one_step = NewtonSettings {
            max_iter: 1,
            ..settings()
        };
        let (dt, w0) = (0.002, Vector4::repeat(1400.0));
        let first = newton(&q, &Vector3::zeros(), -0.1, &w0, dt, &one_step);
        assert!(first.saturated == 0 && !first.converged, "{first:?}");
        let inv = invert(&q, &Vector3::zeros(), -0.1, &w0, dt, &one_step);
        assert_eq!(inv.priority & priority::THRUST, priority::THRUST, "{inv:?}");
        assert!((inv.thrust_n + 4.0 * 1.25e-6 * 200.0f64.powi(2)).abs() < 1e-12);
    }

    #[test]
    fn handles_zero_and_nan_start() {
        let q = Quadrotor::paper_default();
        let inv = invert(
            &q,
            &Vector3::zeros(),
            -9.6,
            &Vector4::new(0.0, f64::NAN, 0.0, 0.0),
            0.002,
            &settings(),
        );
        assert!(inv.omega_c.iter().all(|w| w.is_finite()));
    }
}
