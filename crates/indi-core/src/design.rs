//! Vehicle-aware gain design by loop analysis (the response analysis of Tal & Karaman, IEEE
//! TCST 2021, Sec. IV, with the filter, the motor lag and the sensor and actuator delays).
//!
//! ## The loops, per axis, small-signal
//! * Actuator: `A(s) = e^{−s d_a} / (τ_m s + 1)` (eq. 35's speed loop is slow and left out).
//! * With the INDI signals time-aligned ([`crate::latency`]), the INDI loops of eqs. (20) and
//!   (33) pass the command to the acceleration through `A(s)` alone: `Ω̇ = A Ω̇_c + (1 − A F
//!   e^{−s d_i}) μ_ext/J`, where `F(s) = ω_c² / (s² + √2 ω_c s + ω_c²)` is the Butterworth-2 and
//!   `d_i` the IMU delay. The filter and the IMU delay only slow the disturbance rejection.
//! * Attitude, eq. (28) with eq. (30): `L_att = A (K_ξ + K_ξ̇ s F) e^{−s d_i} / s²` (the attitude
//!   comes from the propagated motion capture, which is as late as the gyro, d_i).
//! * Tilt closed loop `T_att = A K_ξ / (s² + A (K_ξ + K_ξ̇ s F) e^{−s d_i})`; with the linear
//!   INDI of eq. (20) (`g φ_c = g φ e^{−s d_i} + a_c − F e^{−s d_i} g φ`) the lateral acceleration
//!   follows `G_a = a / a_c = T_att / (1 − T_att e^{−s d_i} (1 − F))`.
//! * Position, eq. (17), would close `G_a (K_x + K_v s) / s²`; the peak of that loop's
//!   sensitivity was dominated by the ω_t/ω_p ratio and did not predict the simulated position
//!   loop, so the rule below sets position by a ratio instead.
//!
//! ## The rule
//! The robustness measure is the peak of the sensitivity `M_s = max_ω |1 / (1 + L(jω))|`
//! (M_s ≤ 2 guarantees a gain margin ≥ 6 dB and a phase margin ≥ 29°). The tilt natural
//! frequency ω_t (critically damped, `K_ξ = ω_t²`, `K_ξ̇ = 2ω_t`) is the largest on a 0.25 rad/s
//! grid for which `M_s ≤ ms_nominal` for `L_att` and for the INDI loop of `G_a` at the model's
//! τ_m, and `M_s ≤ ms_robust` at τ_m × 1.6 (slow motors are the critical side; × 0.6 only
//! improves the margins). Scanning upwards from a slow, stable design and stopping at the first
//! failure keeps the whole family stable: 1 + L cannot pass through zero while M_s stays
//! bounded. Position gets `ω_p = ω_t / POSITION_RATIO`, capped by the authority (`K_x · 0.2 m`
//! at most half the vehicle's spare specific thrust and at most the 8 m/s² feedback limit of
//! eq. (17)), yaw `YAW_RATIO · ω_t` (its authority k_μz is far below l k_τ).
use crate::error::check;
use crate::gains::PoleDesign;
use crate::{c, ConfigError, Gains, Quadrotor, Real};

/// Tilt natural frequency over position natural frequency (time-scale separation).
pub const POSITION_RATIO: f64 = 14.0 / 6.0;
/// Yaw natural frequency over tilt natural frequency (yaw authority k_μz ≪ l k_τ).
pub const YAW_RATIO: f64 = 0.5;

/// Timing and robustness targets of a design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopTiming {
    /// Control rate \[Hz\] (the command is held for one period: half a period of delay).
    pub rate_hz: f64,
    /// Butterworth cutoff ω_c \[rad/s\].
    pub filter_cutoff_rad_s: f64,
    /// Mean IMU delay d_i at the step \[s\].
    pub imu_delay_s: f64,
    /// Actuation delay (computation and ESC update) \[s\].
    pub actuator_delay_s: f64,
    /// The attitude-rate feedback goes through the Butterworth (the paper's eq. (28)); `false`
    /// for [`crate::Features::unfiltered_rate_feedback`] (the default).
    pub filtered_rate_feedback: bool,
    /// M_s bound at the model's τ_m.
    pub ms_nominal: f64,
    /// M_s bound at τ_m × 0.6 and × 1.6.
    pub ms_robust: f64,
}

impl LoopTiming {
    /// The realistic plant's timing at `rate_hz`: IMU 100 Hz with a 2 ms internal delay
    /// (d_i ≈ 6 ms: the 2 ms plus the mean age of the held 100 Hz sample at 500 Hz), 1 ms actuation delay, 30 Hz filter, rate feedback on the
    /// unfiltered gyro; M_s ≤ 2.45 at the
    /// model's τ_m and ≤ 3.7 at τ_m × 1.6. These two bounds are the attitude loop's values at
    /// the default vehicle's tuned design (tilt 14 rad/s, chosen on the tuning seeds 100–104), so
    /// that the rule reproduces it and moves other vehicles by their motor lag and delays. They
    /// are above the textbook 1.2–2.0 (Åström & Murray, *Feedback Systems*): flatness
    /// feed-forward carries the tracking and the feedback runs on thin margins (in the
    /// simulator the tilt loop diverges from M_s ≈ 4.5).
    pub fn typical(rate_hz: f64) -> Self {
        LoopTiming {
            rate_hz,
            filter_cutoff_rad_s: crate::FILTER_CUTOFF_RAD_S,
            imu_delay_s: 0.006,
            actuator_delay_s: 0.001,
            filtered_rate_feedback: false,
            ms_nominal: 2.45,
            ms_robust: 3.7,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Cx {
    re: f64,
    im: f64,
}

impl Cx {
    fn new(re: f64, im: f64) -> Self {
        Cx { re, im }
    }
    fn mul(self, o: Cx) -> Cx {
        Cx::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn div(self, o: Cx) -> Cx {
        let d = o.re * o.re + o.im * o.im;
        Cx::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn add(self, o: Cx) -> Cx {
        Cx::new(self.re + o.re, self.im + o.im)
    }
    fn scale(self, k: f64) -> Cx {
        Cx::new(self.re * k, self.im * k)
    }
    fn abs(self) -> f64 {
        libm_hypot(self.re, self.im)
    }
    /// e^{−jωd}.
    fn delay(w: f64, d: f64) -> Cx {
        let a: f64 = -w * d;
        Cx::new(real_cos(a), real_sin(a))
    }
}

fn real_cos(x: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::cos(x)
}
fn real_sin(x: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::sin(x)
}
fn libm_hypot(a: f64, b: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::sqrt(a * a + b * b)
}

const ONE: Cx = Cx { re: 1.0, im: 0.0 };

/// The attitude loop and the INDI loop of eq. (20) at frequency `w` for motor time constant
/// `tau` and tilt frequency `wt`.
fn loops(w: f64, tau: f64, t: &LoopTiming, wt: f64) -> (Cx, Cx) {
    let s = Cx::new(0.0, w);
    let wc = t.filter_cutoff_rad_s;
    let f = Cx::new(wc * wc, 0.0).div(
        s.mul(s)
            .add(s.scale(core::f64::consts::SQRT_2 * wc))
            .add(Cx::new(wc * wc, 0.0)),
    );
    let d_a = t.actuator_delay_s + 0.5 / t.rate_hz;
    let a = Cx::delay(w, d_a).div(s.scale(tau).add(ONE));
    let di = Cx::delay(w, t.imu_delay_s);
    let (k_xi, k_xi_dot) = (wt * wt, 2.0 * wt);
    // Rate feedback on the unfiltered gyro (Features::unfiltered_rate_feedback), or through F.
    let rate_path = if t.filtered_rate_feedback { f } else { ONE };
    let pd = Cx::new(k_xi, 0.0).add(s.mul(rate_path).scale(k_xi_dot));
    let s2 = s.mul(s);
    let l_att = a.mul(pd).mul(di).div(s2);
    let t_att = a.scale(k_xi).div(s2.add(a.mul(pd).mul(di)));
    // INDI loop of eq. (20): G_a = T_att / (1 + l_indi).
    let l_indi = t_att.mul(di).mul(ONE.add(f.scale(-1.0))).scale(-1.0);
    (l_att, l_indi)
}

/// Points of the frequency grid of [`peaks`].
const GRID_POINTS: usize = 600;

/// Point `i` of the log grid from 0.1 to 2000 rad/s, both ends included (`GRID_POINTS` points).
fn grid_rad_s(i: usize) -> f64 {
    let (lo, hi) = (
        <f64 as nalgebra::ComplexField>::ln(0.1),
        <f64 as nalgebra::ComplexField>::ln(2000.0),
    );
    <f64 as nalgebra::ComplexField>::exp(lo + (hi - lo) * i as f64 / (GRID_POINTS - 1) as f64)
}

/// Peak sensitivity of the two loops over 0.1–2000 rad/s (log grid, 600 points); NaN-free
/// inputs give finite results, an unstable-looking point gives ∞.
fn peaks(tau: f64, t: &LoopTiming, wt: f64) -> (f64, f64) {
    let (mut m_att, mut m_indi) = (0.0f64, 0.0f64);
    for i in 0..GRID_POINTS {
        let (l_att, l_indi) = loops(grid_rad_s(i), tau, t, wt);
        let sens = |x: Cx| {
            let d = ONE.add(x).abs();
            if d > 1e-12 {
                1.0 / d
            } else {
                f64::INFINITY
            }
        };
        m_att = m_att.max(sens(l_att));
        m_indi = m_indi.max(sens(l_indi));
    }
    (m_att, m_indi)
}

/// [`Gains::for_vehicle`] lives here, beside the design it applies, so that `gains` does not
/// depend on this module (which depends on `gains`).
impl<T: Real> Gains<T> {
    /// The vehicle-aware default: the pole frequencies of the loop analysis
    /// ([`design_poles`], with [`LoopTiming::typical`] at
    /// `rate_hz`) placed by [`Gains::from_poles`]. For [`Quadrotor::paper_default`] at 500 Hz
    /// this is [`PoleDesign::paper_default`]; slower motors, a lower rate or less authority
    /// give slower gains.
    pub fn for_vehicle(quad: &Quadrotor<T>, g_m_s2: T, rate_hz: f64) -> Result<Self, ConfigError> {
        check::positive("rate_hz", c::<T>(rate_hz))?;
        let d = design_poles(quad, g_m_s2, &LoopTiming::typical(rate_hz));
        Gains::from_poles(&d, quad, g_m_s2)
    }
}

/// Designs the pole frequencies for `quad` with timing `t` (module documentation). The
/// damping ratios, K_a and the motor-integrator bandwidth are those of
/// [`PoleDesign::paper_default`].
pub fn design_poles<T: Real>(quad: &Quadrotor<T>, g_m_s2: T, t: &LoopTiming) -> PoleDesign {
    let base = PoleDesign::paper_default();
    let p = quad.params();
    let f = |x: T| -> f64 { crate::error::check::to_f64(x) };
    let tau = f(p.motor_time_constant_s);
    let step = 0.25;
    let tilt_ok = |wt: f64| {
        let (a, i) = peaks(tau, t, wt);
        let (a_hi, i_hi) = peaks(1.6 * tau, t, wt);
        a.max(i) <= t.ms_nominal && a_hi.max(i_hi) <= t.ms_robust
    };
    let mut wt = 2.0;
    while wt + step <= 60.0 && tilt_ok(wt + step) {
        wt += step;
    }
    // Authority: K_x · 0.2 m within half of the spare specific thrust and within the default
    // feedback limit of eq. (17) (8 m/s²), so a 0.2 m error is corrected linearly.
    let g = f(g_m_s2);
    let tau_max =
        4.0 * f(p.k_tau_n_s2_rad2) * f(p.omega_max_rad_s) * f(p.omega_max_rad_s) / f(p.mass_kg);
    let spare = (tau_max - g).max(0.5);
    let wp_auth = <f64 as nalgebra::ComplexField>::sqrt((0.5 * spare).min(8.0) / 0.2);
    let wp = (wt / POSITION_RATIO).min(wp_auth);
    PoleDesign {
        position_omega_rad_s: wp,
        tilt_omega_rad_s: wt,
        yaw_omega_rad_s: YAW_RATIO * wt,
        ..base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frequency_grid_spans_its_band_in_equal_log_steps() {
        assert!((grid_rad_s(0) - 0.1).abs() < 1e-15);
        assert!((grid_rad_s(GRID_POINTS - 1) - 2000.0).abs() < 1e-9);
        let r = grid_rad_s(1) / grid_rad_s(0);
        assert!((grid_rad_s(300) / grid_rad_s(299) - r).abs() < 1e-12);
        assert!((r.powi(GRID_POINTS as i32 - 1) - 20_000.0).abs() < 1e-6);
    }

    #[test]
    fn loops_at_the_filter_cutoff_match_the_closed_form() {
        // τ = 0, no delays: A = 1, and the Butterworth-2 at its cutoff is F(jω_c) = −j/√2, so
        // L_att = (ω_t² + √2 ω_t ω_c)/(−ω_c²), T_att = ω_t²/(ω_t² + √2 ω_t ω_c − ω_c²),
        // L_indi = −T_att (1 − F) = −T_att (1 + j/√2).
        let t = LoopTiming {
            rate_hz: f64::INFINITY,
            imu_delay_s: 0.0,
            actuator_delay_s: 0.0,
            filtered_rate_feedback: true,
            ..LoopTiming::typical(500.0)
        };
        let (wc, wt) = (t.filter_cutoff_rad_s, 14.0);
        let (l_att, l_indi) = loops(wc, 0.0, &t, wt);
        let r2 = core::f64::consts::SQRT_2;
        let want_att = (wt * wt + r2 * wt * wc) / (-wc * wc);
        let t_att = wt * wt / (wt * wt + r2 * wt * wc - wc * wc);
        assert!(
            (l_att.re - want_att).abs() < 1e-12 && l_att.im.abs() < 1e-12,
            "{l_att:?}"
        );
        assert!((l_indi.re + t_att).abs() < 1e-12, "{l_indi:?}");
        assert!((l_indi.im + t_att / r2).abs() < 1e-12, "{l_indi:?}");
    }

    /// A delay d in the IMU path multiplies the attitude loop by exactly e^{−jωd} (cos ωd,
    /// −sin ωd), and the actuation delay plus the half sample of a rate does the same.
    #[test]
    fn a_delay_turns_the_attitude_loop_by_omega_d() {
        let none = LoopTiming {
            rate_hz: f64::INFINITY,
            imu_delay_s: 0.0,
            actuator_delay_s: 0.0,
            ..LoopTiming::typical(500.0)
        };
        let (w, d, tau, wt) = (20.0, 0.006, 0.03, 14.0);
        let base = loops(w, tau, &none, wt).0;
        for t in [
            LoopTiming {
                imu_delay_s: d,
                ..none
            },
            LoopTiming {
                actuator_delay_s: d - 0.001,
                rate_hz: 500.0,
                ..none
            },
        ] {
            let (c, s) = (libm::cos(w * d), libm::sin(w * d));
            let want = Cx::new(base.re * c + base.im * s, base.im * c - base.re * s);
            let got = loops(w, tau, &t, wt).0;
            assert!(
                (got.re - want.re).abs() < 1e-12 && (got.im - want.im).abs() < 1e-12,
                "{got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn slower_motors_and_longer_delays_give_slower_gains() {
        let q = Quadrotor::paper_default();
        let t = LoopTiming::typical(500.0);
        let d = design_poles(&q, 9.80665, &t);
        assert!(
            d.tilt_omega_rad_s > 4.0 && d.position_omega_rad_s > 1.0,
            "{d:?}"
        );
        let mut p = *q.params();
        p.motor_time_constant_s *= 2.0;
        let slow = design_poles(&Quadrotor::new(p).unwrap(), 9.80665, &t);
        assert!(
            slow.tilt_omega_rad_s < d.tilt_omega_rad_s,
            "{slow:?} vs {d:?}"
        );
        let late = LoopTiming {
            imu_delay_s: 0.02,
            ..t
        };
        let l = design_poles(&q, 9.80665, &late);
        assert!(l.tilt_omega_rad_s < d.tilt_omega_rad_s, "{l:?} vs {d:?}");
        assert!((d.position_omega_rad_s - d.tilt_omega_rad_s / POSITION_RATIO).abs() < 1e-12);
    }

    /// The rule reproduces the tuned default design for the default vehicle and timing.
    #[test]
    fn default_vehicle_gets_the_tuned_design() {
        let d = design_poles(
            &Quadrotor::paper_default(),
            9.80665,
            &LoopTiming::typical(500.0),
        );
        let p = PoleDesign::paper_default();
        assert_eq!(d.tilt_omega_rad_s, p.tilt_omega_rad_s, "{d:?}");
        assert!(
            (d.position_omega_rad_s - p.position_omega_rad_s).abs() < 1e-12,
            "{d:?}"
        );
        assert!(
            (d.yaw_omega_rad_s - p.yaw_omega_rad_s).abs() < 1e-12,
            "{d:?}"
        );
    }

    /// Closed form: ideal actuator and sensors, ζ = 1 PD on 1/s²: S = s²/(s + ω)², whose
    /// magnitude x²/(x² + ω²) rises monotonically towards 1 (no peak above 1).
    #[test]
    fn sensitivity_of_an_ideal_pd_double_integrator_has_no_peak() {
        let t = LoopTiming {
            rate_hz: 1e9,
            filter_cutoff_rad_s: 1e9,
            imu_delay_s: 0.0,
            actuator_delay_s: 0.0,
            filtered_rate_feedback: true,
            ms_nominal: 1.6,
            ms_robust: 2.2,
        };
        let (m, _) = peaks(1e-12, &t, 10.0);
        let x: f64 = 2000.0;
        assert!((m - x * x / (x * x + 100.0)).abs() < 1e-6, "{m}");
    }
}
