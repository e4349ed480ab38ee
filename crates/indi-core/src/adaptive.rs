//! Online estimation of the control effectiveness (adaptive INDI, issue 14): a per-rotor scale
//! η_i on column i of G1 (eq. (6)): k_τ,i and k_μz,i, rows μ_x, μ_y, μ_z and T, scaled alike
//! (blade damage scales thrust and drag torque together; the plant's `RotorFault` does). Nominal:
//! all 1. J_rz (G2, eq. (7)) and τ_m are taken as nominal.
//!
//! It works on the increments, against a running mean over ≈ W = `window_steps` control steps,
//! of the signals INDI already filters (the same second-order Butterworth for the IMU and the
//! encoders, eqs. (18)–(20), (31)–(33)):
//!
//! * thrust:  `m Δa_f,z = Σ η_i G1[3,i] Δ(ω_f,i²)`
//! * roll, pitch: `(J ΔΩ̇_f + Δ(Ω_f × J Ω_f))_{x,y} = Σ η_i G1[{0,1},i] Δ(ω_f,i²)`
//! * yaw: `(J ΔΩ̇_f + Δ(Ω_f × J Ω_f))_z − Σ G2[2,i] Δω̇_f,i = Σ η_i G1[2,i] Δ(ω_f,i²)`
//!
//! Increments cancel every slowly varying unmodelled force and moment (f_ext, μ_ext): a
//! constant disturbance does not enter the regression. `rows_per_step` rows per control step
//! (default 2), in turn (μ_x, μ_y, T, μ_z, μ_x, …), are each one scalar recursive
//! least-squares update of θ = η ∈ ℝ⁴ with exponential forgetting λ and the row's σ (cyclic
//! RLS: half the cost of all four rows per step; on the tuning seeds it estimates as well as
//! four rows per step with half the step limit):
//!
//! `k = P φ / (λ σ² + φᵀ P φ)`, `θ ← Π(θ + clamp(k (y − φᵀ θ), ±max_step))`, `P ← (P − k φᵀ P) / λ`
//!
//! bounded as follows: the update (and the forgetting) runs only when the regressor is
//! exciting (`‖φ‖ > excitation · σ`: with `excitation = 0` still not for φ = 0, which carries no
//! information and would only inflate P by 1/λ); P is scaled down whenever its trace exceeds
//! `max_covariance_trace`; one update moves no scale by more than `max_step` (a single
//! outlying increment cannot throw the model); Π clamps every scale to \[min_scale, max_scale\]
//! (positive, so the signs of G1 are kept); and the estimator is frozen (no update, the
//! increment window restarted) on motor saturation, failsafe, any non-finite input and for
//! `settle_steps` after construction (filter start-up transient).
//!
//! Separate drag-torque scales ζ_i (an earlier design: a second RLS on the yaw row alone) were
//! not identifiable in the realistic plant: 56–69 % RMS error on the tuning seeds 0–2, hitting
//! the bounds, because the yaw row's signal (k_μz ω²) is an order of magnitude below its noise
//! (J_zz Ω̇_z and the J_rz ω̇ reaction). With ζ_i = η_i the yaw row informs η instead, weighted
//! by its own σ_yaw. The default σ_yaw = 10⁻² N·m is also its gate: for the paper's vehicle,
//! whose yaw regressor k_μz Δω² stays below 10⁻² N·m, the yaw row is then skipped. On the tuning
//! seeds, letting it in (σ_yaw = 10⁻³) gave an error 0.5 s after 30 % damage of 8.3 % against
//! 5.8 % with the 100 Hz IMU, and 1.3 % against 2.5 % with a 500 Hz IMU: the default IMU decided.
//!
//! The estimate is only as good as the IMU signal: rotor vibration aliased by a slow IMU into
//! the filter band is correlated with each rotor's speed and reads as effectiveness. With the
//! default 100 Hz IMU the realistic plant's hover biases η by up to 25 %; with a 500 Hz IMU by
//! 5 % (`scripts/adaptive_eval.py`).
use nalgebra::{SMatrix, SVector, Vector3, Vector4};

use crate::error::{check, ConfigError};
use crate::{c, Quadrotor, Real};

/// Settings of [`EffectivenessEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveConfig<T> {
    /// Forgetting factor λ per update, 0 < λ ≤ 1 (memory ≈ Δt/(1 − λ)).
    pub forgetting: T,
    /// Initial covariance P₀ = p₀ I of the scales (dimensionless²).
    pub initial_covariance: T,
    /// Upper bound on trace(P).
    pub max_covariance_trace: T,
    /// σ of one thrust increment m Δa_f,z \[N\].
    pub sigma_thrust_n: T,
    /// σ of one roll or pitch moment increment (J ΔΩ̇_f + Δ(Ω_f × JΩ_f))_{x,y} \[N·m\].
    pub sigma_moment_nm: T,
    /// σ of one yaw-row output (the moment increment less the G2 reaction) \[N·m\].
    pub sigma_yaw_nm: T,
    /// Excitation gate: update a row only if ‖φ‖ > this × σ (never for φ = 0).
    pub excitation: T,
    /// Lower bound of every scale (fraction of nominal, > 0: signs kept).
    pub min_scale: T,
    /// Upper bound of every scale (fraction of nominal).
    pub max_scale: T,
    /// No update for this many steps after construction or reset (the filters settle from
    /// their initial state; their transient is not the vehicle's response).
    pub settle_steps: u32,
    /// Memory W of the increment reference \[control steps\], ≥ 1: Δ(·)_k = (·)_k − r_{k−1}
    /// with the running mean r_k = r_{k−1} + ((·)_k − r_{k−1}) / W (a first-order high-pass;
    /// constants cancel). Long enough that the motion in the increment stands above the encoder
    /// and IMU noise in the regressor (noise in φ biases least squares towards zero); one sample
    /// of state, not W.
    pub window_steps: u32,
    /// Largest change of any scale in one update (a rate limit, dimensionless).
    pub max_step: T,
    /// Regression rows updated per control step, 1–4, in turn (μ_x, μ_y, T, μ_z): the cost of
    /// the estimator against how fast it learns.
    pub rows_per_step: u8,
    /// Estimate each motor's time constant too ([`crate::motor_lag`]; reported in
    /// `ControlOutput::motor_time_constant_est_s`, not used by the law). On the Cortex-M4F it
    /// costs about 280 instructions per step (5 394 against 5 118 with adaptation on).
    pub estimate_motor_lag: bool,
    /// Forgetting factor λ_τ of the motor time-constant estimate ([`crate::motor_lag`]) per
    /// sample, 0 < λ_τ ≤ 1.
    pub motor_lag_forgetting: T,
    /// Excitation gate of the motor time-constant estimate: a motor's sample enters only when
    /// |ω̇_f| ≥ this \[rad/s²\] (> 0).
    pub motor_lag_gate_rad_s2: T,
}

impl<T: Real> AdaptiveConfig<T> {
    /// λ = 0.9998 (memory 5000 updates, 5 s at 500 Hz with two exciting rows per step),
    /// P₀ = 0.02, trace(P) ≤ 0.08, σ_T = 2·10⁻² N, σ_μ = 10⁻³ N·m, σ_yaw = 10⁻² N·m, gate 1, at
    /// most 4·10⁻³ per update, two rows per step, scales in \[0.25, 2\], 250 settling steps
    /// (0.5 s at 500 Hz), W = 32; motor time constants estimated with λ_τ = 0.9995 and a gate of
    /// 300 rad/s².
    /// Chosen on the tuning seeds 0–2 (k = 0.9 lap with and without 30 % damage, 60 s hover);
    /// reported figures use held-out seeds.
    pub fn default_settings() -> Self {
        AdaptiveConfig {
            forgetting: c::<T>(0.9998),
            initial_covariance: c::<T>(0.02),
            max_covariance_trace: c::<T>(0.08),
            sigma_thrust_n: c::<T>(2e-2),
            sigma_moment_nm: c::<T>(1e-3),
            sigma_yaw_nm: c::<T>(1e-2),
            excitation: T::one(),
            max_step: c::<T>(4e-3),
            min_scale: c::<T>(0.25),
            max_scale: c::<T>(2.0),
            settle_steps: 250,
            window_steps: 32,
            rows_per_step: 2,
            estimate_motor_lag: true,
            motor_lag_forgetting: c::<T>(0.9995),
            motor_lag_gate_rad_s2: c::<T>(300.0),
        }
    }

    /// Finite, positive values, λ ∈ (0, 1], min_scale < 1 < max_scale.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::unit_fraction("adaptive.forgetting", self.forgetting)?;
        check::positive("adaptive.initial_covariance", self.initial_covariance)?;
        check::positive("adaptive.max_covariance_trace", self.max_covariance_trace)?;
        check::positive("adaptive.sigma_thrust_n", self.sigma_thrust_n)?;
        check::positive("adaptive.sigma_moment_nm", self.sigma_moment_nm)?;
        check::positive("adaptive.sigma_yaw_nm", self.sigma_yaw_nm)?;
        check::positive("adaptive.max_step", self.max_step)?;
        check::positive("adaptive.motor_lag_gate_rad_s2", self.motor_lag_gate_rad_s2)?;
        check::unit_fraction("adaptive.motor_lag_forgetting", self.motor_lag_forgetting)?;
        if !(1..=4).contains(&self.rows_per_step) {
            return Err(ConfigError::OutOfRange {
                param: "adaptive.rows_per_step",
                value: f64::from(self.rows_per_step),
            });
        }
        if self.window_steps == 0 {
            return Err(ConfigError::OutOfRange {
                param: "adaptive.window_steps",
                value: 0.0,
            });
        }
        check::non_negative("adaptive.excitation", self.excitation)?;
        check::positive("adaptive.min_scale", self.min_scale)?;
        check::ordered("adaptive.min_scale", self.min_scale, T::one())?;
        check::ordered("adaptive.max_scale", T::one(), self.max_scale)?;
        Ok(())
    }
}

/// The current estimate: per-rotor thrust scale η (k_τ,i), drag-torque scale ζ (k_μz,i; equal
/// to η, see the module documentation) and the J_rz scale j (all 1 at nominal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effectiveness<T> {
    /// η_i, column i of G1 rows μ_x, μ_y, T.
    pub thrust_scale: Vector4<T>,
    /// ζ_i, G1\[2, i\] (the estimator ties it to η_i).
    pub torque_scale: Vector4<T>,
    /// j, row 3 of G2: not estimated (always 1; J_rz enters the yaw row with its nominal value).
    pub j_rz_scale: T,
}

impl<T: Real> Effectiveness<T> {
    /// All scales 1.
    pub fn nominal() -> Self {
        Effectiveness {
            thrust_scale: Vector4::repeat(T::one()),
            torque_scale: Vector4::repeat(T::one()),
            j_rz_scale: T::one(),
        }
    }
}

/// The signals of one step, as the controller filters them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredSignals<T> {
    /// ω_f \[rad/s\].
    pub omega_f: Vector4<T>,
    /// ω̇_f \[rad/s²\].
    pub omega_dot_f: Vector4<T>,
    /// Ω_f \[rad/s\].
    pub gyro_f: Vector3<T>,
    /// Ω̇_f \[rad/s²\].
    pub gyro_dot_f: Vector3<T>,
    /// a_f, body specific force \[m/s²\].
    pub accel_f: Vector3<T>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample<T> {
    w2: Vector4<T>,
    w_dot: Vector4<T>,
    /// [μ_x, μ_y, μ_z, T] as measured: J Ω̇_f + Ω_f × J Ω_f and m a_f,z.
    wrench: Vector4<T>,
}

/// Recursive least squares with forgetting on the effectiveness (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectivenessEstimator<T: Real> {
    config: AdaptiveConfig<T>,
    theta: Vector4<T>,
    p: SMatrix<T, 4, 4>,
    /// Running mean r of the samples (the increment reference).
    reference: Sample<T>,
    count: usize,
    settling: u32,
    /// The regression row of the next update (0 μ_x, 1 μ_y, 2 T, 3 μ_z).
    next_row: u8,
}

impl<T: Real> EffectivenessEstimator<T> {
    /// A nominal estimate (all scales 1) with covariance P₀.
    pub fn new(config: AdaptiveConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let p0 = config.initial_covariance;
        Ok(EffectivenessEstimator {
            config,
            theta: Vector4::repeat(T::one()),
            p: SMatrix::<T, 4, 4>::identity() * p0,
            reference: Sample {
                w2: Vector4::zeros(),
                w_dot: Vector4::zeros(),
                wrench: Vector4::zeros(),
            },
            count: 0,
            settling: config.settle_steps,
            next_row: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &AdaptiveConfig<T> {
        &self.config
    }

    /// Still in the settling steps after construction (no update yet).
    pub fn settling(&self) -> bool {
        self.settling > 0
    }

    /// The current estimate.
    pub fn estimate(&self) -> Effectiveness<T> {
        Effectiveness {
            thrust_scale: self.theta,
            torque_scale: self.theta,
            j_rz_scale: T::one(),
        }
    }

    /// One step on the filtered signals `s` of vehicle model `q` (its nominal G1, G2, J and m:
    /// the scales `q` carries do not enter). `freeze`: saturation, failsafe or invalid input
    /// this step (no update; the next increment starts here).
    pub fn step(&mut self, q: &Quadrotor<T>, s: &FilteredSignals<T>, freeze: bool) {
        let finite = crate::all_finite(&s.omega_f)
            && crate::all_finite(&s.omega_dot_f)
            && crate::all_finite(&s.gyro_f)
            && crate::all_finite(&s.gyro_dot_f)
            && crate::all_finite(&s.accel_f);
        if !finite {
            self.count = 0;
            return;
        }
        let j = q.inertia();
        let mu = j * s.gyro_dot_f + s.gyro_f.cross(&(j * s.gyro_f));
        let now = Sample {
            w2: s.omega_f.component_mul(&s.omega_f),
            w_dot: s.omega_dot_f,
            wrench: Vector4::new(mu.x, mu.y, mu.z, q.mass_kg() * s.accel_f.z),
        };
        let prev = if self.count == 0 { now } else { self.reference };
        let w = self.config.window_steps.max(1) as usize;
        let a = T::one() / c::<T>(w as f64);
        self.reference = Sample {
            w2: prev.w2 + (now.w2 - prev.w2) * a,
            w_dot: prev.w_dot + (now.w_dot - prev.w_dot) * a,
            wrench: prev.wrench + (now.wrench - prev.wrench) * a,
        };
        if freeze || self.settling > 0 {
            self.settling = self.settling.saturating_sub(1);
            self.count = 0;
            return;
        }
        let ready = self.count >= w;
        self.count = (self.count + 1).min(w);
        if !ready {
            return;
        }
        let dw2 = now.w2 - prev.w2;
        let dwd = now.w_dot - prev.w_dot;
        let dy = now.wrench - prev.wrench;
        // Constant indices only (panic-free without relying on the optimiser).
        let (g1, g2) = q.nominal_g1_g2();
        let cfg = self.config;
        let col = |r: nalgebra::RowVector4<T>| r.transpose().component_mul(&dw2);
        // `rows_per_step` rows per step, in turn (μ_x, μ_y, T, μ_z), with λ per update.
        for _ in 0..cfg.rows_per_step.min(4) {
            let (phi, y, sigma) = match self.next_row {
                0 => (col(g1.row(0).into_owned()), dy.x, cfg.sigma_moment_nm),
                1 => (col(g1.row(1).into_owned()), dy.y, cfg.sigma_moment_nm),
                2 => (col(g1.row(3).into_owned()), dy.w, cfg.sigma_thrust_n),
                // The rotor reaction G2 Δω̇_f (nominal J_rz) moves to the output side: its
                // regressor is the noisiest signal (a filtered second derivative of the encoders).
                _ => (
                    col(g1.row(2).into_owned()),
                    dy.z - g2.row(2).transpose().dot(&dwd),
                    cfg.sigma_yaw_nm,
                ),
            };
            self.next_row = (self.next_row + 1) % 4;
            rls_update(&mut self.theta, &mut self.p, &phi, y, sigma, &cfg);
        }
    }
}

/// One scalar RLS update with forgetting, gating, covariance bound and projection.
fn rls_update<T: Real, const N: usize>(
    theta: &mut SVector<T, N>,
    p: &mut SMatrix<T, N, N>,
    phi: &SVector<T, N>,
    y: T,
    sigma: T,
    cfg: &AdaptiveConfig<T>,
) {
    let gate = cfg.excitation * sigma;
    if phi.norm_squared() <= gate * gate || !y.is_finite() {
        return;
    }
    let lambda = cfg.forgetting;
    let p_phi = *p * phi;
    let denom = lambda * sigma * sigma + phi.dot(&p_phi);
    if !denom.is_finite() || denom <= T::zero() {
        return;
    }
    let k = p_phi / denom;
    let innovation = y - phi.dot(theta);
    let step = (k * innovation).map(|x| clamp(x, -cfg.max_step, cfg.max_step));
    let next = (*theta + step).map(|x| clamp(x, cfg.min_scale, cfg.max_scale));
    // (p_phi p_phiᵀ) scaled afterwards is exactly symmetric (a·b = b·a in floating point), so P
    // stays symmetric without a symmetrisation step.
    let mut p_next = (*p - (p_phi * p_phi.transpose()) * (T::one() / denom)) * (T::one() / lambda);
    let tr = p_next.trace();
    if tr > cfg.max_covariance_trace {
        p_next *= cfg.max_covariance_trace / tr;
    }
    if crate::all_finite(&next) && crate::all_finite(&p_next) {
        *theta = next;
        *p = p_next;
    }
}

#[inline]
fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix4;

    use crate::TestRng as Rng;

    struct Truth {
        eta: Vector4<f64>,
        zeta: Vector4<f64>,
        j: f64,
        mu_ext: Vector3<f64>,
        noise: f64,
    }

    /// Signals of a vehicle whose G1/G2 are the model's scaled by `t`, for `n` steps of random
    /// motor excitation of amplitude `amp` rad/s about hover; returns the estimator.
    fn fly(t: &Truth, n: usize, amp: f64, seed: u64) -> EffectivenessEstimator<f64> {
        let cfg = AdaptiveConfig {
            settle_steps: 0,
            ..AdaptiveConfig::default_settings()
        };
        fly_with(t, n, amp, seed, cfg)
    }

    fn fly_with(
        t: &Truth,
        n: usize,
        amp: f64,
        seed: u64,
        cfg: AdaptiveConfig<f64>,
    ) -> EffectivenessEstimator<f64> {
        let q = Quadrotor::<f64>::paper_default();
        let mut g1 = *q.g1();
        let mut g2 = *q.g2();
        for i in 0..4 {
            for r in [0, 1, 3] {
                g1[(r, i)] *= t.eta[i];
            }
            g1[(2, i)] *= t.zeta[i];
            g2[(2, i)] *= t.j;
        }
        let mut est = EffectivenessEstimator::new(cfg).unwrap();
        let w_h = q.hover_speed_rad_s(9.80665);
        let mut rng = Rng(seed | 1);
        let mut w = Vector4::repeat(w_h);
        let gyro = Vector3::new(0.2, -0.1, 0.5);
        for _ in 0..n {
            let wd = Vector4::from_fn(|_, _| amp * 50.0 * rng.uniform());
            w += wd * 0.002;
            w = w.map(|x| x.clamp(w_h - 3.0 * amp, w_h + 3.0 * amp));
            let s = signals(&q, &g1, &g2, &w, &wd, &gyro, t, &mut rng);
            est.step(&q, &s, false);
        }
        est
    }

    #[allow(clippy::too_many_arguments)]
    fn signals(
        q: &Quadrotor<f64>,
        g1: &Matrix4<f64>,
        g2: &Matrix4<f64>,
        w: &Vector4<f64>,
        wd: &Vector4<f64>,
        gyro: &Vector3<f64>,
        t: &Truth,
        rng: &mut Rng,
    ) -> FilteredSignals<f64> {
        let wr = g1 * w.component_mul(w) + g2 * wd;
        let j = q.inertia();
        let mu = Vector3::new(wr[0], wr[1], wr[2]) + t.mu_ext;
        let gyro_dot = q.inertia_inv() * (mu - gyro.cross(&(j * gyro)))
            + Vector3::from_fn(|_, _| t.noise * rng.uniform());
        FilteredSignals {
            omega_f: *w,
            omega_dot_f: *wd,
            gyro_f: *gyro,
            gyro_dot_f: gyro_dot,
            accel_f: Vector3::new(0.0, 0.0, wr[3] / q.mass_kg() + t.noise * rng.uniform()),
        }
    }

    fn intact() -> Truth {
        Truth {
            eta: Vector4::repeat(1.0),
            zeta: Vector4::repeat(1.0),
            j: 1.0,
            mu_ext: Vector3::zeros(),
            noise: 0.0,
        }
    }

    /// A turning vehicle: the gyroscopic moment Ω × JΩ changes from step to step (Ω = (3 sin t,
    /// 3 cos t, 2) rad/s, so the x/y components of Ω × JΩ swing by ±(J_z − J_x)·6 N·m). It is part
    /// of the measured moment μ = J Ω̇ + Ω × JΩ of eq. (31); left out, or with its sign flipped,
    /// its increments read as effectiveness changes.
    #[test]
    fn the_gyroscopic_moment_of_a_turning_vehicle_is_not_learnt() {
        let q = Quadrotor::<f64>::paper_default();
        let cfg = AdaptiveConfig {
            settle_steps: 0,
            ..AdaptiveConfig::default_settings()
        };
        let mut est = EffectivenessEstimator::new(cfg).unwrap();
        let (g1, g2) = (*q.g1(), *q.g2());
        let w_h = q.hover_speed_rad_s(9.80665);
        let mut rng = Rng(3);
        let mut w = Vector4::repeat(w_h);
        for k in 0..3000 {
            let t = k as f64 * 0.002;
            let gyro = Vector3::new(3.0 * t.sin(), 3.0 * t.cos(), 2.0);
            let wd = Vector4::from_fn(|_, _| 1000.0 * rng.uniform());
            w += wd * 0.002;
            w = w.map(|x| x.clamp(w_h - 60.0, w_h + 60.0));
            let s = signals(&q, &g1, &g2, &w, &wd, &gyro, &intact(), &mut rng);
            est.step(&q, &s, false);
        }
        let e = est.estimate().thrust_scale;
        assert!((e - Vector4::repeat(1.0)).abs().max() < 0.01, "{e}");
    }

    #[test]
    fn converges_to_a_damaged_rotor_under_noise() {
        let t = Truth {
            eta: Vector4::new(0.7, 1.0, 1.0, 1.0),
            zeta: Vector4::new(0.7, 1.0, 1.0, 1.0),
            j: 1.0,
            noise: 2e-3,
            ..intact()
        };
        for seed in 1..6 {
            let e = fly(&t, 2000, 20.0, seed).estimate();
            assert!((e.thrust_scale - t.eta).abs().max() < 0.05, "{e:?}");
            assert!((e.torque_scale - t.zeta).abs().max() < 0.10, "{e:?}");
        }
    }

    #[test]
    fn one_update_is_the_textbook_rls_step() {
        // Independent closed form: k = Pφ/(λσ² + φᵀPφ), θ' = θ + k(y − φᵀθ),
        // P' = (P − k φᵀ P)/λ, with the step limit and the bounds out of the way.
        let cfg = AdaptiveConfig {
            max_step: 1e9,
            max_covariance_trace: 1e9,
            min_scale: 1e-9,
            max_scale: 1e9,
            ..AdaptiveConfig::default_settings()
        };
        let a = Matrix4::new(
            0.3, 0.1, 0.0, 0.2, 0.0, 0.5, 0.1, 0.0, 0.2, 0.0, 0.4, 0.1, 0.1, 0.3, 0.0, 0.6,
        );
        let p0 = a * a.transpose() + Matrix4::identity() * 0.05;
        let phi = Vector4::new(0.02, -0.01, 0.03, 0.015);
        let (y, sigma) = (0.07, 1e-2);
        let mut theta: Vector4<f64> = Vector4::new(1.0, 0.9, 1.1, 1.2);
        let mut p = p0;
        let theta0 = theta;
        rls_update(&mut theta, &mut p, &phi, y, sigma, &cfg);
        let lambda = cfg.forgetting;
        let k = p0 * phi / (lambda * sigma * sigma + (phi.transpose() * p0 * phi)[0]);
        let want_theta = theta0 + k * (y - phi.dot(&theta0));
        let want_p = (p0 - k * phi.transpose() * p0) / lambda;
        assert!(
            (theta - want_theta).abs().max() < 1e-12,
            "{theta} {want_theta}"
        );
        assert!(
            (p - want_p).abs().max() < 1e-12 * p0.abs().max(),
            "{p} {want_p}"
        );
        // The step limit clamps each component of the update.
        let mut limited = theta0;
        let mut p = p0;
        let small = AdaptiveConfig {
            max_step: 1e-3,
            ..cfg
        };
        rls_update(&mut limited, &mut p, &phi, y, sigma, &small);
        let d = limited - theta0;
        for i in 0..4 {
            let full = want_theta[i] - theta0[i];
            assert!((d[i] - full.clamp(-1e-3, 1e-3)).abs() < 1e-15, "{d} {full}");
        }
    }

    #[test]
    fn a_non_finite_signal_skips_the_step_and_learning_resumes() {
        // Each signal non-finite in turn (the others finite) at step 1000 of a damaged vehicle:
        // that step changes nothing, and the estimator still finds the damage afterwards.
        let t = Truth {
            eta: Vector4::new(0.7, 1.0, 1.0, 1.0),
            zeta: Vector4::new(0.7, 1.0, 1.0, 1.0),
            ..intact()
        };
        for which in 0..5 {
            let q = Quadrotor::<f64>::paper_default();
            let mut g1 = *q.g1();
            for r in [0, 1, 2, 3] {
                g1[(r, 0)] *= 0.7;
            }
            let g2 = *q.g2();
            let cfg = AdaptiveConfig {
                settle_steps: 0,
                ..AdaptiveConfig::default_settings()
            };
            let mut est = EffectivenessEstimator::new(cfg).unwrap();
            let w_h = q.hover_speed_rad_s(9.80665);
            let (mut rng, mut w) = (Rng(7), Vector4::repeat(w_h));
            let gyro = Vector3::new(0.2, -0.1, 0.5);
            for k in 0..4000 {
                let wd = Vector4::from_fn(|_, _| 1000.0 * rng.uniform());
                w = (w + wd * 0.002).map(|x| x.clamp(w_h - 60.0, w_h + 60.0));
                let mut s = signals(&q, &g1, &g2, &w, &wd, &gyro, &t, &mut rng);
                if k == 1000 {
                    match which {
                        0 => s.omega_f[1] = f64::NAN,
                        1 => s.omega_dot_f[2] = f64::INFINITY,
                        2 => s.gyro_f[0] = f64::NAN,
                        3 => s.gyro_dot_f[1] = f64::NAN,
                        _ => s.accel_f[2] = f64::NAN,
                    }
                    let before = est;
                    est.step(&q, &s, false);
                    assert_eq!(est.estimate(), before.estimate(), "signal {which}");
                    continue;
                }
                est.step(&q, &s, false);
            }
            let eta = est.estimate().thrust_scale;
            assert!((eta[0] - 0.7).abs() < 0.03, "signal {which}: {eta}");
        }
    }

    #[test]
    fn an_unexciting_row_changes_nothing() {
        // ‖φ‖ below gate · σ: no update and no forgetting.
        let cfg = AdaptiveConfig::default_settings();
        let (mut theta, mut p) = (Vector4::new(1.0, 0.9, 1.1, 1.0), Matrix4::identity() * 0.02);
        let (theta0, p0) = (theta, p);
        let phi = Vector4::new(1e-4, 0.0, 0.0, 0.0); // ‖φ‖ = 1e-4 < 1 × σ = 1e-2
        rls_update(&mut theta, &mut p, &phi, 0.5, 1e-2, &cfg);
        assert_eq!((theta, p), (theta0, p0));
    }

    #[test]
    fn the_covariance_trace_is_bounded() {
        // Excitation along one direction only: P grows by 1/λ per update in the other three
        // until the trace bound rescales it; it then stays at the bound.
        let cfg = AdaptiveConfig::default_settings();
        let mut theta = Vector4::repeat(1.0);
        let mut p = Matrix4::identity() * (cfg.max_covariance_trace / 8.0);
        let phi = Vector4::new(0.05, 0.0, 0.0, 0.0);
        let mut reached = false;
        for _ in 0..20_000 {
            rls_update(&mut theta, &mut p, &phi, 0.05, 1e-2, &cfg);
            assert!(
                p.trace() <= cfg.max_covariance_trace * (1.0 + 1e-12),
                "{}",
                p.trace()
            );
            reached |= p.trace() > 0.999 * cfg.max_covariance_trace;
        }
        assert!(reached, "the bound was never reached: {}", p.trace());
    }

    /// The estimator on signals in which one row alone (`row`: 3 the thrust, 2 the yaw) says
    /// that rotor 1 is at 0.7, the other rows nominal; the other rows' σ large enough that the
    /// gate skips them. Returns η̂₁.
    fn one_row_says_damaged(row: usize, seed: u64) -> f64 {
        let q = Quadrotor::<f64>::paper_default();
        let mut g1 = *q.g1();
        g1[(row, 0)] *= 0.7;
        let g2 = *q.g2();
        let cfg = AdaptiveConfig {
            settle_steps: 0,
            sigma_moment_nm: 1e9,
            sigma_thrust_n: if row == 3 { 2e-2 } else { 1e9 },
            // The default σ_yaw gates this vehicle's yaw row off (see the module documentation).
            sigma_yaw_nm: if row == 2 { 1e-5 } else { 1e9 },
            ..AdaptiveConfig::default_settings()
        };
        let mut est = EffectivenessEstimator::new(cfg).unwrap();
        let w_h = q.hover_speed_rad_s(9.80665);
        let mut rng = Rng(seed | 1);
        let mut w = Vector4::repeat(w_h);
        let gyro = Vector3::new(0.2, -0.1, 0.5);
        let t = intact();
        for _ in 0..6000 {
            let wd = Vector4::from_fn(|_, _| 1000.0 * rng.uniform());
            w += wd * 0.002;
            w = w.map(|x| x.clamp(w_h - 60.0, w_h + 60.0));
            let s = signals(&q, &g1, &g2, &w, &wd, &gyro, &t, &mut rng);
            est.step(&q, &s, false);
        }
        est.estimate().thrust_scale[0]
    }

    #[test]
    fn the_thrust_row_and_the_yaw_row_each_inform_the_estimate() {
        // Each row on its own finds the damage (the others are gated off): the thrust row
        // m Δa_z, and the yaw row with its rotor reaction G2 Δω̇ moved to the output side.
        for row in [3, 2] {
            let eta = one_row_says_damaged(row, 11);
            assert!((eta - 0.7).abs() < 0.03, "row {row}: {eta}");
        }
    }

    #[test]
    fn a_constant_external_moment_does_not_bias_the_estimate() {
        let t = Truth {
            mu_ext: Vector3::new(0.02, -0.02, 0.01),
            ..intact()
        };
        let e = fly(&t, 2000, 20.0, 7).estimate();
        assert!((e.thrust_scale - t.eta).abs().max() < 1e-6, "{e:?}");
        assert!((e.torque_scale - t.zeta).abs().max() < 1e-6, "{e:?}");
    }

    /// With the gate at 0 a zero regressor still does not update (no forgetting of P on a
    /// sample without information); any non-zero one does.
    #[test]
    fn a_zero_regressor_never_updates_even_with_the_gate_off() {
        // P starts below the trace bound, so that an inflation by 1/λ would show.
        let cfg = AdaptiveConfig {
            excitation: 0.0,
            initial_covariance: 0.01,
            ..AdaptiveConfig::<f64>::default_settings()
        };
        let p0 = SMatrix::<f64, 4, 4>::identity() * cfg.initial_covariance;
        let (mut theta, mut p) = (SVector::<f64, 4>::repeat(1.0), p0);
        for _ in 0..10 {
            rls_update(&mut theta, &mut p, &SVector::zeros(), 0.5, 1e-3, &cfg);
        }
        assert_eq!((theta, p), (SVector::repeat(1.0), p0));
        let phi = SVector::<f64, 4>::new(1e-6, 0.0, 0.0, 0.0);
        rls_update(&mut theta, &mut p, &phi, 0.0, 1e-3, &cfg);
        assert!(p != p0 && theta[0] < 1.0, "{theta} {p}");
    }

    /// The covariance bound scales P back to exactly `max_covariance_trace` (not below it). A
    /// regressor along one parameter only: P shrinks there and grows by 1/λ per update in the
    /// other three, whose trace passes the bound after ln(4/3)/(1 − λ) ≈ 1440 updates.
    #[test]
    fn the_trace_bound_scales_the_covariance_back_to_the_bound() {
        let cfg = AdaptiveConfig::<f64>::default_settings();
        let p0 = SMatrix::<f64, 4, 4>::identity() * cfg.initial_covariance;
        let (mut theta, mut p) = (SVector::<f64, 4>::repeat(1.0), p0);
        let phi = SVector::<f64, 4>::new(0.0, 2e-3, 0.0, 0.0);
        for _ in 0..3000 {
            rls_update(&mut theta, &mut p, &phi, 2e-3, 1e-3, &cfg);
        }
        assert!(p[(0, 0)] > 1.2 * p0[(0, 0)], "{p}");
        assert!(
            (p.trace() / cfg.max_covariance_trace - 1.0).abs() < 1e-12,
            "{}",
            p.trace()
        );
    }

    #[test]
    fn without_excitation_nothing_moves_and_freeze_holds() {
        let t = Truth {
            eta: Vector4::new(0.5, 1.0, 1.0, 1.0),
            noise: 1e-3,
            ..intact()
        };
        let quiet = fly(&t, 5000, 0.0, 3);
        assert_eq!(quiet.estimate(), Effectiveness::nominal());
        assert_eq!(
            quiet.p,
            SMatrix::<f64, 4, 4>::identity() * quiet.config().initial_covariance
        );
        let q = Quadrotor::<f64>::paper_default();
        let mut est = fly(&t, 200, 20.0, 3);
        let before = est.estimate();
        let mut s = FilteredSignals {
            omega_f: Vector4::repeat(500.0),
            omega_dot_f: Vector4::zeros(),
            gyro_f: Vector3::zeros(),
            gyro_dot_f: Vector3::new(50.0, 0.0, 0.0),
            accel_f: Vector3::new(0.0, 0.0, -9.0),
        };
        for k in 0..50 {
            s.omega_f[0] += 10.0 * (k % 3) as f64;
            est.step(&q, &s, true);
        }
        s.gyro_dot_f.x = f64::NAN;
        est.step(&q, &s, false);
        assert_eq!(est.estimate(), before);
    }

    #[test]
    fn estimates_stay_in_the_bounds_and_covariance_is_bounded() {
        let t = Truth {
            eta: Vector4::new(0.05, 5.0, 1.0, 1.0),
            zeta: Vector4::new(0.05, 5.0, 1.0, 1.0),
            ..intact()
        };
        let est = fly(&t, 3000, 20.0, 9);
        let e = est.estimate();
        let all = [
            e.thrust_scale.as_slice(),
            e.torque_scale.as_slice(),
            &[e.j_rz_scale],
        ];
        for x in all.iter().flat_map(|s| s.iter()) {
            assert!((0.25..=2.0).contains(x), "{e:?}");
        }
        assert!(e.thrust_scale[0] < 0.3 && e.thrust_scale[1] > 1.9, "{e:?}");
        assert!(est.p.trace() <= est.config().max_covariance_trace + 1e-12);
    }

    #[test]
    fn nothing_is_learnt_while_the_filters_settle() {
        let t = Truth {
            eta: Vector4::new(0.5, 1.0, 1.0, 1.0),
            ..intact()
        };
        let d = AdaptiveConfig::default_settings();
        let settling = fly_with(&t, d.settle_steps as usize, 20.0, 5, d);
        assert_eq!(settling.estimate(), Effectiveness::nominal());
        // W steps to fill the increment reference, then 1000 exciting steps (2 s): 1 → 0.5.
        let after = fly_with(
            &t,
            (d.settle_steps + d.window_steps) as usize + 1000,
            20.0,
            5,
            d,
        );
        let eta0 = after.estimate().thrust_scale[0];
        assert!((eta0 - 0.5).abs() < 0.05, "{eta0}");
    }

    #[test]
    fn the_controller_refuses_bad_settings_by_name_and_starts_nominal() {
        use crate::{Controller, ControllerConfig, Gains};
        let quad = Quadrotor::<f64>::paper_default();
        let cfg = ControllerConfig {
            adapt_effectiveness: true,
            adaptive: AdaptiveConfig {
                max_scale: 0.5,
                ..AdaptiveConfig::default_settings()
            },
            ..ControllerConfig::default_for_rate(500.0)
        };
        let e = Controller::new(quad, Gains::paper_default(), cfg).unwrap_err();
        assert_eq!(e.param(), "adaptive.max_scale");
        let ok = ControllerConfig {
            adaptive: AdaptiveConfig::default_settings(),
            ..cfg
        };
        let c = Controller::new(quad, Gains::paper_default(), ok).unwrap();
        assert_eq!(*c.quad(), quad);
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let d = AdaptiveConfig::<f64>::default_settings();
        for (cfg, name) in [
            (
                AdaptiveConfig {
                    forgetting: 1.5,
                    ..d
                },
                "adaptive.forgetting",
            ),
            (
                AdaptiveConfig {
                    forgetting: 0.0,
                    ..d
                },
                "adaptive.forgetting",
            ),
            (
                AdaptiveConfig {
                    min_scale: 1.2,
                    ..d
                },
                "adaptive.min_scale",
            ),
            (
                AdaptiveConfig {
                    max_scale: 0.9,
                    ..d
                },
                "adaptive.max_scale",
            ),
            (
                AdaptiveConfig {
                    sigma_moment_nm: f64::NAN,
                    ..d
                },
                "adaptive.sigma_moment_nm",
            ),
            (
                AdaptiveConfig {
                    sigma_yaw_nm: -1.0,
                    ..d
                },
                "adaptive.sigma_yaw_nm",
            ),
            (AdaptiveConfig { max_step: 0.0, ..d }, "adaptive.max_step"),
            (
                AdaptiveConfig {
                    window_steps: 0,
                    ..d
                },
                "adaptive.window_steps",
            ),
            (
                AdaptiveConfig {
                    rows_per_step: 0,
                    ..d
                },
                "adaptive.rows_per_step",
            ),
            (
                AdaptiveConfig {
                    rows_per_step: 5,
                    ..d
                },
                "adaptive.rows_per_step",
            ),
            (
                AdaptiveConfig {
                    motor_lag_forgetting: 1.0 + 1e-9,
                    ..d
                },
                "adaptive.motor_lag_forgetting",
            ),
            (
                AdaptiveConfig {
                    motor_lag_forgetting: 0.0,
                    ..d
                },
                "adaptive.motor_lag_forgetting",
            ),
            (
                AdaptiveConfig {
                    motor_lag_gate_rad_s2: 0.0,
                    ..d
                },
                "adaptive.motor_lag_gate_rad_s2",
            ),
            (
                AdaptiveConfig {
                    motor_lag_gate_rad_s2: f64::INFINITY,
                    ..d
                },
                "adaptive.motor_lag_gate_rad_s2",
            ),
        ] {
            assert_eq!(EffectivenessEstimator::new(cfg).unwrap_err().param(), name);
        }
        assert!(EffectivenessEstimator::new(AdaptiveConfig::<f32>::default_settings()).is_ok());
        // λ = 1 (no forgetting) is the closed end of 0 < λ ≤ 1, for both forgetting factors.
        let no_forgetting = AdaptiveConfig {
            forgetting: 1.0,
            motor_lag_forgetting: 1.0,
            ..d
        };
        assert!(EffectivenessEstimator::new(no_forgetting).is_ok());
        // Above 1 is OutOfRange and carries the value; 0 is NonPositive.
        let err = EffectivenessEstimator::new(AdaptiveConfig {
            motor_lag_forgetting: 1.5,
            ..d
        })
        .unwrap_err();
        assert!(matches!(
            err,
            ConfigError::OutOfRange { value, .. } if value == 1.5
        ));
        let err = EffectivenessEstimator::new(AdaptiveConfig {
            forgetting: 0.0,
            ..d
        })
        .unwrap_err();
        assert!(matches!(err, ConfigError::NonPositive { .. }));
    }
}
