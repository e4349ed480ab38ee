//! Online estimate of each motor's time constant τ_m (adaptive INDI, feature `adaptive`):
//! reported, not used by the control law (τ_m enters the gain design, a construction-time
//! computation, and the Δt of eq. (34)).
//!
//! A first-order motor, `ω̇ = (u − ω)/τ_m` with `u = p⁻¹(ζ)` the steady-state speed of the PWM
//! ζ applied (the ESC contract of eq. (35)'s p), stays first order through any linear filter F:
//! `ω̇_f = (u_f − ω_f)/τ_m`. The signals are those INDI already has, through the same
//! Butterworth-2 with derivative output and the same encoder alignment delay: `ω_f`, `ω̇_f` of
//! the motor-speed row, and `u_f` of the previous step's PWM (the one applied in between). Per
//! motor, with `x = u_f − ω_f` and `y = ω̇_f`, exponentially weighted sums (forgetting λ_τ)
//!
//! `S_xy ← λ_τ S_xy + x y`, `S_yy ← λ_τ S_yy + y²`, `τ̂ = Π(S_xy / S_yy)`
//!
//! regress x on y. The other way round (y on x, `1/τ̂ = S_xy/S_xx`) the encoder's quantisation
//! noise in ω_f enters S_xx and biases τ̂ upwards (+34 % at τ_m × 1.5 in the realistic plant,
//! `scripts/tau_m_feasibility.py`); in S_xy it cancels (a stationary noise is uncorrelated with
//! its own derivative), and what is left is the noise of ω̇_f in S_yy, small against the
//! derivative's excursions in flight. A sample enters only when `|ω̇_f| ≥ gate` (excitation), and
//! not on a frozen step (saturation, failsafe, invalid input, settling); Π clamps τ̂ to
//! \[min_scale, max_scale\] × the model's τ_m; τ̂ is the model's τ_m until [`MIN_SAMPLES`]
//! samples have entered.
use nalgebra::Vector4;

use crate::adaptive::AdaptiveConfig;
use crate::filter::{Butterworth2Coeffs, FilterBank};
use crate::latency::DelayLine;
use crate::{c, max_nn, min_nn, Quadrotor, Real};

/// Samples (counted with the forgetting, `n ← λ_τ n + 1`) before τ̂ leaves the model's value: a
/// ratio of a few noisy samples is not an estimate (500: 1 s of exciting samples at 500 Hz).
pub const MIN_SAMPLES: f64 = 500.0;

/// Per-motor τ_m estimate (module documentation).
#[derive(Debug, Clone)]
pub struct MotorLagEstimator<T: Real> {
    /// u through the motor speeds' alignment delay, then the Butterworth-2.
    align: DelayLine<T, 4>,
    filter: FilterBank<T, 4>,
    /// The PWM of the previous step (None before the first).
    last_pwm: Option<Vector4<T>>,
    s_xy: Vector4<T>,
    s_yy: Vector4<T>,
    /// Samples taken, with the forgetting.
    n: Vector4<T>,
    tau_s: Vector4<T>,
}

impl<T: Real> MotorLagEstimator<T> {
    /// At the model's τ_m, with the INDI filter's coefficients and the encoder alignment delay
    /// (`align_periods`, control periods) of the controller.
    pub fn new(coeffs: Butterworth2Coeffs<T>, align_periods: T, tau_nominal_s: T) -> Self {
        MotorLagEstimator {
            align: DelayLine::new(align_periods),
            filter: FilterBank::new(coeffs),
            last_pwm: None,
            s_xy: Vector4::zeros(),
            s_yy: Vector4::zeros(),
            n: Vector4::zeros(),
            tau_s: Vector4::repeat(tau_nominal_s),
        }
    }

    /// The estimate τ̂ per motor \[s\].
    pub fn estimate_s(&self) -> &Vector4<T> {
        &self.tau_s
    }

    /// One step: `omega_f`, `omega_dot_f` of the motor row (aligned, filtered), `pwm` the PWM this
    /// step outputs (applied until the next step), `freeze` as for the effectiveness
    /// (saturation, failsafe, invalid input, settling). From `cfg`: λ_τ
    /// ([`AdaptiveConfig::motor_lag_forgetting`]), the gate on |ω̇_f|
    /// ([`AdaptiveConfig::motor_lag_gate_rad_s2`]) and the bounds of Π as scales of the model's
    /// τ_m ([`AdaptiveConfig::min_scale`], [`AdaptiveConfig::max_scale`]).
    pub fn step(
        &mut self,
        q: &Quadrotor<T>,
        omega_f: &Vector4<T>,
        omega_dot_f: &Vector4<T>,
        pwm: &Vector4<T>,
        freeze: bool,
        cfg: &AdaptiveConfig<T>,
    ) {
        // u of the interval that just ended: the previous step's PWM (this step's on the first).
        let applied = self.last_pwm.unwrap_or(*pwm);
        self.last_pwm = Some(*pwm);
        let u = applied.map(|z| q.speed_of_pwm(z));
        if !crate::all_finite(&u) {
            return;
        }
        let (u_f, _) = self.filter.step(&self.align.step(&u));
        if freeze || !crate::all_finite(omega_f) || !crate::all_finite(omega_dot_f) {
            return;
        }
        let tau_m = q.params().motor_time_constant_s;
        let (forgetting, gate) = (cfg.motor_lag_forgetting, cfg.motor_lag_gate_rad_s2);
        let (lo, hi) = (cfg.min_scale * tau_m, cfg.max_scale * tau_m);
        let min_samples = c::<T>(MIN_SAMPLES);
        for i in 0..4 {
            let (x, y) = (u_f[i] - omega_f[i], omega_dot_f[i]);
            if y.abs() < gate {
                continue;
            }
            self.s_xy[i] = forgetting * self.s_xy[i] + x * y;
            self.s_yy[i] = forgetting * self.s_yy[i] + y * y;
            self.n[i] = forgetting * self.n[i] + T::one();
            if self.n[i] < min_samples {
                continue;
            }
            // Finite: a sample entered, so S_yy ≥ gate² > 0 (the gate is validated positive).
            let t = self.s_xy[i] / self.s_yy[i];
            self.tau_s[i] = max_nn(min_nn(t, hi), lo);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order motor (`ω̇ = (p⁻¹(ζ) − ω)/τ`, 10 sub-steps per control step) driven by a
    /// random-walk PWM, read by a quantising encoder (1 rad/s) and filtered by the controller's
    /// Butterworth-2; returns the estimate after `steps` control steps at 500 Hz.
    fn fly(tau_true_s: f64, steps: usize, freeze: bool) -> Vector4<f64> {
        let q = Quadrotor::<f64>::paper_default();
        let coeffs = Butterworth2Coeffs::new(crate::FILTER_CUTOFF_RAD_S, 500.0).unwrap();
        let mut est = MotorLagEstimator::new(coeffs, 0.0, q.params().motor_time_constant_s);
        let cfg = AdaptiveConfig::default_settings();
        let mut lpf = FilterBank::<f64, 4>::new(coeffs);
        let (dt, sub) = (0.002, 10);
        let mut zeta = Vector4::repeat(0.5);
        let mut w = zeta.map(|z| q.speed_of_pwm(z));
        let mut rng = crate::TestRng(0x9e37_79b9_7f4a_7c15);
        for _ in 0..steps {
            let z_prev = zeta;
            zeta = zeta.map(|z| (z + 0.02 * rng.uniform()).clamp(0.3, 0.7));
            // The PWM of the previous step drives the motor until this step's measurement.
            let u = z_prev.map(|z| q.speed_of_pwm(z));
            for _ in 0..sub {
                w += (u - w) * (dt / sub as f64 / tau_true_s);
            }
            let (w_f, w_dot_f) = lpf.step(&w.map(f64::round));
            est.step(&q, &w_f, &w_dot_f, &zeta, freeze, &cfg);
        }
        *est.estimate_s()
    }

    #[test]
    fn finds_the_time_constant_of_a_quantised_first_order_motor() {
        // The PWM is held over each step and sampled at its end: u_k stands for the interval
        // that ends at t_k, whose middle is Δt/2 earlier, so τ̂ ≈ τ − Δt/2 here (in flight, the
        // actuator delay of the plant, 1 ms by default, adds about as much back).
        for tau in [0.02, 0.03, 0.045] {
            let e = fly(tau, 6000, false);
            let want = tau - 0.001;
            assert!(
                ((e / want).add_scalar(-1.0)).abs().max() < 0.02,
                "τ {tau}: {e}"
            );
        }
    }

    #[test]
    fn slow_samples_below_the_gate_and_non_finite_speeds_do_not_enter() {
        let q = Quadrotor::<f64>::paper_default();
        let nominal = q.params().motor_time_constant_s;
        let coeffs = Butterworth2Coeffs::new(crate::FILTER_CUTOFF_RAD_S, 500.0).unwrap();
        let fresh = || MotorLagEstimator::new(coeffs, 0.0, nominal);
        let cfg = AdaptiveConfig::default_settings();
        let pwm = Vector4::repeat(0.5);
        let w = Vector4::repeat(q.speed_of_pwm(0.5) - 10.0);
        // |ω̇_f| = 299 rad/s < the 300 gate, for 2000 steps: nothing enters.
        let mut e = fresh();
        for _ in 0..2000 {
            e.step(&q, &w, &Vector4::repeat(299.0), &pwm, false, &cfg);
        }
        assert_eq!(*e.estimate_s(), Vector4::repeat(nominal));
        // A non-finite ω_f or ω̇_f (the other finite) skips the step: here, every step.
        for bad in 0..2 {
            let mut e = fresh();
            for _ in 0..2000 {
                let (mut wf, mut wd) = (w, Vector4::repeat(400.0));
                if bad == 0 {
                    wf[1] = f64::NAN;
                } else {
                    wd[2] = f64::INFINITY;
                }
                e.step(&q, &wf, &wd, &pwm, false, &cfg);
            }
            assert_eq!(*e.estimate_s(), Vector4::repeat(nominal), "{bad}");
        }
    }

    #[test]
    fn holds_the_model_value_when_frozen_or_before_enough_samples_and_clamps() {
        let nominal = Quadrotor::<f64>::paper_default()
            .params()
            .motor_time_constant_s;
        assert_eq!(fly(0.045, 6000, true), Vector4::repeat(nominal));
        assert_eq!(fly(0.045, 400, false), Vector4::repeat(nominal));
        // A motor slower than twice the model: at the bound 2 τ_m.
        assert_eq!(fly(0.1, 6000, false), Vector4::repeat(2.0 * nominal));
    }
}
