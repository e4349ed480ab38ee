//! Feasibility check before flight: sample the trajectory and refuse it, with a typed error
//! naming the quantity, its peak and the limit, if the vehicle cannot fly it.
//!
//! The trajectory is sampled at `sample_rate_hz` (200 Hz) over \[0, duration\] including both
//! ends. At each sample the reference state ([`crate::reference`]) gives the specific thrust
//! ‖a − g i_z‖, the tilt and the body rates. Checks, in this order:
//! 1. every field finite ([`SimError::NonFiniteTrajectory`]);
//! 2. "obvious" C⁴ failures ([`SimError::Discontinuous`]): between consecutive samples each
//!    field must change by the trapezoidal integral of its derivative (position/velocity,
//!    velocity/acceleration, acceleration/jerk, jerk/snap, yaw/yaw rate (wrapped), yaw rate/yaw
//!    acceleration) within `0.5 · h · max‖derivative‖ + 10⁻⁹` — this catches jumps and fields
//!    that are not each other's derivatives, not fine smoothness defects;
//! 3. peak specific thrust ≤ `thrust_fraction` (0.85) · 4 k_τ ω_max² / m of the controller's
//!    vehicle model (the rest is left for moments and feedback);
//! 4. minimum specific thrust ≥ `min_specific_thrust_m_s2` (2 m/s²: no free fall, the thrust
//!    direction — and so the attitude — stays defined);
//! 5. peak tilt ≤ `max_tilt_deg` (80°);
//! 6. peak ‖Ω_ref‖ ≤ `max_body_rate_rad_s` (25 rad/s, well inside a ±2000 °/s gyro range);
//! 7. the roll/pitch moment the reference needs, `J Ω̇_ref + Ω_ref × J Ω_ref` (Ω̇_ref by central
//!    differences of Ω_ref), at the thrust it needs, uses at most `moment_fraction` (0.9) of what
//!    the motors can give at that thrust (steady state: ω°² = G1⁻¹[μx, μy, 0, T] within
//!    [ω_min², ω_max²]). A fast reference transient can pass checks 3–6 and still ask for more
//!    angular acceleration than the rotors have.
//!
//! **Without the tilt limit** ([`FeasibilityLimits::limit_tilt`] `= false`, for an attitude law
//! without the Euler singularity, e.g. for the maneuvers of [`crate::maneuvers`]), check 5 is
//! skipped (the peak tilt is still reported) and checks 6–7 use no Euler angles, since the ZYX
//! flatness of [`crate::reference`] is singular at 90° of pitch. From the thrust axis b_z and
//! its derivatives ([`crate::reference::thrust_axis`], analytic from jerk and snap):
//! 6. ‖Ω‖ is estimated as `√(‖ḃ_z‖² + ψ̇²)`: ‖ḃ_z‖ is exactly the roll/pitch rate at any
//!    attitude; the body yaw rate r is taken as ψ̇ (it differs by a chart-dependent term);
//! 7. the roll/pitch angular acceleration as `Ω̇⊥ = b_z × b̈_z + ψ̇ ḃ_z` (exact with r = ψ̇),
//!    and the roll/pitch moment it needs bounded by `max(J_x, J_y) ‖Ω̇⊥‖ + |ψ̇| ‖ḃ_z‖
//!    max(|J_z − J_x|, |J_z − J_y|)` for an inertia in principal body axes (the roll/pitch part
//!    of `Ω × JΩ` is `r (q (J_z − J_y), p (J_x − J_z))`), else by `max(J_x, J_y) ‖Ω̇⊥‖ +
//!    ½(λ_max − λ_min) ‖Ω‖²` (`Ω × JΩ = Ω × (J − cI)Ω`, c the mean of the extreme
//!    eigenvalues). The body axes are not known without a chart, so that moment is applied in
//!    the worst of 16 directions of the body x–y plane.
use indi_core::{FlatOutput, Quadrotor};

use crate::error::{positive, SimError};
use crate::math::wrap_pi;
use crate::reference::{reference_state, thrust_axis};
use crate::trajectory::Trajectory;

/// Limits of the feasibility check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityLimits {
    /// Sampling rate of the check \[Hz\].
    pub sample_rate_hz: f64,
    /// Largest usable fraction of the maximum specific thrust 4 k_τ ω_max² / m.
    pub thrust_fraction: f64,
    /// Smallest allowed specific thrust \[m/s²\].
    pub min_specific_thrust_m_s2: f64,
    /// Largest allowed tilt \[deg\] (check 5, applied only with `limit_tilt`).
    pub max_tilt_deg: f64,
    /// Apply the tilt limit and the ZYX Euler flatness (default `true`, for the Euler law);
    /// `false` for a singularity-free attitude law: no tilt limit, chart-free body rate and
    /// moment (module docs).
    pub limit_tilt: bool,
    /// Largest allowed ‖Ω_ref‖ \[rad/s\].
    pub max_body_rate_rad_s: f64,
    /// Largest fraction of the available roll/pitch moment the reference may need (check 7).
    pub moment_fraction: f64,
}

impl Default for FeasibilityLimits {
    fn default() -> Self {
        FeasibilityLimits {
            sample_rate_hz: 200.0,
            thrust_fraction: 0.85,
            min_specific_thrust_m_s2: 2.0,
            max_tilt_deg: 80.0,
            limit_tilt: true,
            max_body_rate_rad_s: 25.0,
            moment_fraction: 0.9,
        }
    }
}

impl FeasibilityLimits {
    /// Rates and limits finite and positive, thrust fraction ≤ 1, tilt ≤ 180°.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("feasibility.sample_rate_hz", self.sample_rate_hz)?;
        positive("feasibility.thrust_fraction", self.thrust_fraction)?;
        if self.thrust_fraction > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "feasibility.thrust_fraction",
                value: self.thrust_fraction,
            });
        }
        positive(
            "feasibility.min_specific_thrust_m_s2",
            self.min_specific_thrust_m_s2,
        )?;
        positive("feasibility.max_tilt_deg", self.max_tilt_deg)?;
        if self.max_tilt_deg > 180.0 {
            return Err(SimError::InvalidArgument {
                name: "feasibility.max_tilt_deg",
                value: self.max_tilt_deg,
            });
        }
        positive("feasibility.max_body_rate_rad_s", self.max_body_rate_rad_s)?;
        positive("feasibility.moment_fraction", self.moment_fraction)?;
        Ok(())
    }
}

/// Peaks found by a successful check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityReport {
    /// Largest ‖a − g i_z‖ \[m/s²\].
    pub peak_specific_thrust_m_s2: f64,
    /// Smallest ‖a − g i_z‖ \[m/s²\].
    pub min_specific_thrust_m_s2: f64,
    /// The vehicle's maximum specific thrust 4 k_τ ω_max² / m \[m/s²\].
    pub max_available_specific_thrust_m_s2: f64,
    /// Largest tilt \[deg\].
    pub peak_tilt_deg: f64,
    /// Largest ‖Ω_ref‖ \[rad/s\].
    pub peak_body_rate_rad_s: f64,
    /// Largest reference speed \[m/s\].
    pub peak_speed_m_s: f64,
    /// Peak fraction of the available roll/pitch moment the reference needs (check 7).
    pub peak_moment_usage: f64,
    /// Samples checked.
    pub samples: usize,
}

fn first_non_finite(f: &FlatOutput<f64>) -> Option<&'static str> {
    let v = |x: &nalgebra::Vector3<f64>| x.iter().all(|e| e.is_finite());
    if !v(&f.position_m) {
        Some("position_m")
    } else if !v(&f.velocity_m_s) {
        Some("velocity_m_s")
    } else if !v(&f.acceleration_m_s2) {
        Some("acceleration_m_s2")
    } else if !v(&f.jerk_m_s3) {
        Some("jerk_m_s3")
    } else if !v(&f.snap_m_s4) {
        Some("snap_m_s4")
    } else if !f.yaw_rad.is_finite() {
        Some("yaw_rad")
    } else if !f.yaw_rate_rad_s.is_finite() {
        Some("yaw_rate_rad_s")
    } else if !f.yaw_acc_rad_s2.is_finite() {
        Some("yaw_acc_rad_s2")
    } else {
        None
    }
}

/// Field pairs (value, derivative) of the continuity check.
type Pair = (
    &'static str,
    fn(&FlatOutput<f64>) -> [f64; 3],
    fn(&FlatOutput<f64>) -> [f64; 3],
);

const PAIRS: [Pair; 6] = [
    (
        "position_m",
        |f| f.position_m.into(),
        |f| f.velocity_m_s.into(),
    ),
    (
        "velocity_m_s",
        |f| f.velocity_m_s.into(),
        |f| f.acceleration_m_s2.into(),
    ),
    (
        "acceleration_m_s2",
        |f| f.acceleration_m_s2.into(),
        |f| f.jerk_m_s3.into(),
    ),
    ("jerk_m_s3", |f| f.jerk_m_s3.into(), |f| f.snap_m_s4.into()),
    (
        "yaw_rad",
        |f| [f.yaw_rad, 0.0, 0.0],
        |f| [f.yaw_rate_rad_s, 0.0, 0.0],
    ),
    (
        "yaw_rate_rad_s",
        |f| [f.yaw_rate_rad_s, 0.0, 0.0],
        |f| [f.yaw_acc_rad_s2, 0.0, 0.0],
    ),
];

fn norm3(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Checks that `traj` can be flown for `duration_s` by the vehicle `quad` under gravity
/// `g_m_s2` (see the module documentation).
pub fn check_feasibility<Tr: Trajectory + ?Sized>(
    traj: &Tr,
    quad: &Quadrotor<f64>,
    g_m_s2: f64,
    duration_s: f64,
    limits: &FeasibilityLimits,
) -> Result<FeasibilityReport, SimError> {
    limits.validate()?;
    positive("duration_s", duration_s)?;
    positive("gravity_m_s2", g_m_s2)?;
    let n = (duration_s * limits.sample_rate_hz).ceil().max(1.0) as usize;
    if n > 100_000_000 {
        return Err(SimError::InvalidArgument {
            name: "duration_s",
            value: duration_s,
        });
    }
    let h = duration_s / n as f64;
    let mut samples = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * h;
        let f = traj.flat_output(t);
        if let Some(field) = first_non_finite(&f) {
            return Err(SimError::NonFiniteTrajectory { field, t_s: t });
        }
        samples.push(f);
    }

    // Continuity: Δvalue vs trapezoidal integral of the derivative.
    for (name, val, der) in PAIRS {
        let scale = samples.iter().map(|f| norm3(&der(f))).fold(0.0, f64::max);
        let tol = 0.5 * h * scale + 1e-9;
        for (k, w) in samples.windows(2).enumerate() {
            let (a0, a1, d0, d1) = (val(&w[0]), val(&w[1]), der(&w[0]), der(&w[1]));
            let mut e = [0.0; 3];
            for i in 0..3 {
                let dv = a1[i] - a0[i] - 0.5 * h * (d0[i] + d1[i]);
                e[i] = if name == "yaw_rad" { wrap_pi(dv) } else { dv };
            }
            let m = norm3(&e);
            if m > tol {
                return Err(SimError::Discontinuous {
                    field: name,
                    t_s: k as f64 * h,
                    mismatch: m,
                });
            }
        }
    }

    let p = quad.params();
    let max_thrust = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s * p.omega_max_rad_s / p.mass_kg;
    let mut rep = FeasibilityReport {
        peak_specific_thrust_m_s2: 0.0,
        min_specific_thrust_m_s2: f64::INFINITY,
        max_available_specific_thrust_m_s2: max_thrust,
        peak_tilt_deg: 0.0,
        peak_body_rate_rad_s: 0.0,
        peak_speed_m_s: 0.0,
        peak_moment_usage: 0.0,
        samples: samples.len(),
    };
    let refs: Vec<_> = samples.iter().map(|f| reference_state(f, g_m_s2)).collect();
    let mut t_moment = 0.0;
    let (mut t_thrust, mut t_min, mut t_tilt, mut t_rate) = (0.0, 0.0, 0.0, 0.0);
    for (k, (f, r)) in samples.iter().zip(&refs).enumerate() {
        let t = k as f64 * h;
        if r.specific_thrust_m_s2 > rep.peak_specific_thrust_m_s2 {
            rep.peak_specific_thrust_m_s2 = r.specific_thrust_m_s2;
            t_thrust = t;
        }
        if r.specific_thrust_m_s2 < rep.min_specific_thrust_m_s2 {
            rep.min_specific_thrust_m_s2 = r.specific_thrust_m_s2;
            t_min = t;
        }
        let tilt = r.tilt_rad.to_degrees();
        if tilt > rep.peak_tilt_deg {
            rep.peak_tilt_deg = tilt;
            t_tilt = t;
        }
        let chart_free = (!limits.limit_tilt).then(|| chart_free_rates(quad, f, g_m_s2));
        let w = match chart_free {
            Some((w, _)) => w,
            None => r.body_rate_rad_s.norm(),
        };
        if w > rep.peak_body_rate_rad_s {
            rep.peak_body_rate_rad_s = w;
            t_rate = t;
        }
        rep.peak_speed_m_s = rep.peak_speed_m_s.max(f.velocity_m_s.norm());
        let usage = match chart_free {
            Some((_, mu)) => Some(worst_direction_usage(quad, mu, r.specific_thrust_m_s2)),
            None if k > 0 && k + 1 < refs.len() => {
                let w_dot = (refs[k + 1].body_rate_rad_s - refs[k - 1].body_rate_rad_s) / (2.0 * h);
                Some(moment_usage(
                    quad,
                    &w_dot,
                    &r.body_rate_rad_s,
                    r.specific_thrust_m_s2,
                ))
            }
            None => None,
        };
        if let Some(usage) = usage {
            if usage > rep.peak_moment_usage {
                rep.peak_moment_usage = usage;
                t_moment = t;
            }
        }
    }
    let thrust_limit = limits.thrust_fraction * max_thrust;
    // (quantity, peak or minimum, limit, time, violated?) in the order of the module docs.
    let checks = [
        (
            "specific thrust ||a - g i_z|| (m/s^2)",
            rep.peak_specific_thrust_m_s2,
            thrust_limit,
            t_thrust,
            rep.peak_specific_thrust_m_s2 > thrust_limit,
        ),
        (
            "minimum specific thrust ||a - g i_z|| (m/s^2, free fall)",
            rep.min_specific_thrust_m_s2,
            limits.min_specific_thrust_m_s2,
            t_min,
            rep.min_specific_thrust_m_s2 < limits.min_specific_thrust_m_s2,
        ),
        (
            "tilt (deg)",
            rep.peak_tilt_deg,
            limits.max_tilt_deg,
            t_tilt,
            limits.limit_tilt && rep.peak_tilt_deg > limits.max_tilt_deg,
        ),
        (
            "body rate ||Omega_ref|| (rad/s)",
            rep.peak_body_rate_rad_s,
            limits.max_body_rate_rad_s,
            t_rate,
            rep.peak_body_rate_rad_s > limits.max_body_rate_rad_s,
        ),
        (
            "roll/pitch moment (fraction of what the rotors give at that thrust)",
            rep.peak_moment_usage,
            limits.moment_fraction,
            t_moment,
            rep.peak_moment_usage > limits.moment_fraction,
        ),
    ];
    if let Some(&(quantity, peak, limit, t_s, _)) = checks.iter().find(|c| c.4) {
        return Err(SimError::Infeasible {
            quantity,
            peak,
            limit,
            t_s,
        });
    }
    Ok(rep)
}

/// Check 7: the fraction of the available roll/pitch moment that `J Ω̇ + Ω × JΩ` needs at the
/// specific thrust `tau` (∞ if the thrust alone is out of reach).
fn moment_usage(
    quad: &Quadrotor<f64>,
    w_dot: &nalgebra::Vector3<f64>,
    w: &nalgebra::Vector3<f64>,
    tau: f64,
) -> f64 {
    let j = quad.inertia();
    moment_usage_of(quad, &(j * w_dot + w.cross(&(j * w))), tau)
}

/// The fraction of the available roll/pitch moment that the body moment `mu` needs at the
/// specific thrust `tau` (∞ if out of reach).
fn moment_usage_of(quad: &Quadrotor<f64>, mu: &nalgebra::Vector3<f64>, tau: f64) -> f64 {
    let (w_min, w_max) = quad.omega_bounds();
    let gi = quad.g1_inv();
    let base = gi * nalgebra::Vector4::new(0.0, 0.0, 0.0, -quad.mass_kg() * tau);
    let dir = gi * nalgebra::Vector4::new(mu[0], mu[1], 0.0, 0.0);
    match indi_core::allocation::feasible_interval(&base, &dir, w_min * w_min, w_max * w_max) {
        Some((_, s_max)) if s_max > 0.0 => 1.0 / s_max,
        _ => f64::INFINITY,
    }
}

/// Checks 6–7 without a chart (module docs): `(‖Ω‖ estimate, bound on ‖μ_xy‖)`.
fn chart_free_rates(quad: &Quadrotor<f64>, f: &FlatOutput<f64>, g_m_s2: f64) -> (f64, f64) {
    let ax = thrust_axis(f, g_m_s2);
    let psi_dot = f.yaw_rate_rad_s;
    let w = (ax.b_z_rate.norm_squared() + psi_dot * psi_dot).sqrt();
    let w_dot = ax.b_z.cross(&ax.b_z_acc) + ax.b_z_rate * psi_dot;
    let j = quad.inertia();
    let (jx, jy, jz) = (j[(0, 0)], j[(1, 1)], j[(2, 2)]);
    let off_diagonal = (j - nalgebra::Matrix3::from_diagonal(&j.diagonal())).norm();
    let gyro = if off_diagonal == 0.0 {
        // Principal body axes: (Ω × JΩ)_xy = r (q (J_z − J_y), p (J_x − J_z)), r = ψ̇.
        psi_dot.abs() * ax.b_z_rate.norm() * (jz - jy).abs().max((jz - jx).abs())
    } else {
        let eig = j.symmetric_eigenvalues();
        0.5 * (eig.max() - eig.min()) * w * w
    };
    (w, jx.max(jy) * w_dot.norm() + gyro)
}

/// Largest [`moment_usage_of`] of a body moment of size `mu_nm` over 16 directions of the
/// body x–y plane.
fn worst_direction_usage(quad: &Quadrotor<f64>, mu_nm: f64, tau: f64) -> f64 {
    (0..16)
        .map(|i| {
            let (s, c) = (i as f64 * core::f64::consts::PI / 8.0).sin_cos();
            moment_usage_of(
                quad,
                &nalgebra::Vector3::new(mu_nm * c, mu_nm * s, 0.0),
                tau,
            )
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For the X frame with l_x = l_y the roll/pitch moment that needs the most rotor headroom
    /// points along a diagonal (π/4): each rotor's share is |μ_x|/(4 l_y k) + |μ_y|/(4 l_x k),
    /// largest where |cos θ| + |sin θ| is. The 16-direction search holds the diagonals, so it
    /// finds that maximum exactly, and no direction of a 720-point sweep exceeds it.
    #[test]
    fn worst_direction_is_the_diagonal_of_the_square_x_frame() {
        let q = Quadrotor::paper_default();
        assert_eq!(q.params().l_x_m, q.params().l_y_m);
        let (mu, tau) = (0.05, 9.80665);
        let worst = worst_direction_usage(&q, mu, tau);
        let d = core::f64::consts::FRAC_1_SQRT_2 * mu;
        let diagonal = moment_usage_of(&q, &nalgebra::Vector3::new(d, d, 0.0), tau);
        assert!(
            (worst - diagonal).abs() <= 1e-12 * diagonal,
            "{worst} vs {diagonal}"
        );
        let axis = moment_usage_of(&q, &nalgebra::Vector3::new(mu, 0.0, 0.0), tau);
        // |cos θ| + |sin θ| is √2 on the diagonal and 1 on an axis.
        assert!(
            (diagonal / axis - core::f64::consts::SQRT_2).abs() < 1e-9,
            "{}",
            diagonal / axis
        );
        for i in 0..720 {
            let (s, c) = (i as f64 * core::f64::consts::PI / 360.0).sin_cos();
            let u = moment_usage_of(&q, &nalgebra::Vector3::new(mu * c, mu * s, 0.0), tau);
            assert!(
                u <= worst * (1.0 + 1e-12),
                "direction {i}/720: {u} > {worst}"
            );
        }
    }

    /// The usage in closed form (every rotor at ω₀² = m τ / 4k): a roll moment μ moves each
    /// rotor's ω² by μ / (4 l_y k), and the rotors' headroom is the nearer speed bound, so the
    /// usage is μ / (4 l_y k · min(ω_max² − ω₀², ω₀² − ω_min²)); at hover, near the maximum and
    /// near the minimum thrust, so that each bound binds somewhere.
    #[test]
    fn the_usage_is_the_moment_over_the_rotor_headroom() {
        let q = Quadrotor::paper_default();
        let p = q.params();
        let mu = 0.05;
        let (w_min, w_max) = q.omega_bounds();
        let (lo, hi) = (w_min * w_min, w_max * w_max);
        let tau_of = |w2: f64| 4.0 * p.k_tau_n_s2_rad2 * w2 / p.mass_kg;
        let (mut up, mut down) = (false, false);
        for tau in [
            9.80665,
            tau_of(lo + 0.1 * (hi - lo)),
            tau_of(lo + 0.9 * (hi - lo)),
        ] {
            let w2 = p.mass_kg * tau / (4.0 * p.k_tau_n_s2_rad2);
            let room = (hi - w2).min(w2 - lo);
            up |= hi - w2 < w2 - lo;
            down |= hi - w2 > w2 - lo;
            let want = mu / (4.0 * p.l_y_m * p.k_tau_n_s2_rad2) / room;
            let got = moment_usage_of(&q, &nalgebra::Vector3::new(mu, 0.0, 0.0), tau);
            assert!((got / want - 1.0).abs() < 1e-9, "τ {tau}: {got} vs {want}");
        }
        assert!(up && down);
    }

    /// Beyond the thrust the rotors can give, no moment is available: the usage is infinite
    /// for every direction (never a negative or finite fraction).
    #[test]
    fn beyond_the_available_thrust_no_moment_is_available() {
        let q = Quadrotor::paper_default();
        let p = q.params();
        let max = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s * p.omega_max_rad_s / p.mass_kg;
        for tau in [1.2 * max, 2.0 * max] {
            for i in 0..16 {
                let (s, c) = (i as f64 * core::f64::consts::PI / 8.0).sin_cos();
                let mu = nalgebra::Vector3::new(0.05 * c, 0.05 * s, 0.0);
                let u = moment_usage_of(&q, &mu, tau);
                assert!(u == f64::INFINITY, "τ {tau}, direction {i}: {u}");
            }
        }
    }
}
