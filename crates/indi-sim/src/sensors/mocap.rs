//! Motion capture: position, velocity and attitude at the mocap rate (default 360 Hz, paper
//! Sec. IV-A), delivered after a latency (with jitter) through a [`DelayLine`], then held.
//!
//! * position = x_true + n_x, n_x ~ N(0, σ_x²) per axis
//! * attitude = R_true · exp(\[δ\]×), δ ~ N(0, σ_R²) per body axis
//! * velocity, as a real tracker delivers it (`PlantOptions::mocap_velocity_from_positions`,
//!   default on): the backward difference of the tracker's **own noisy position samples**,
//!   `(p_n − p_{n−1}) / (t_n − t_{n−1})` at the mocap rate, smoothed by a second-order
//!   Butterworth low-pass designed by the bilinear transform (prewarped, as
//!   `scipy.signal.butter`) at the mocap rate with cut-off `velocity_cutoff_hz`, plus an optional
//!   extra white noise N(0, σ_v²); it travels in the same packet as the position, so it has the
//!   same latency, and it lags the position by [`Mocap::velocity_lag_s`] (half a sample for the
//!   difference plus the filter's group delay at DC). With the option off the velocity is the
//!   true velocity at the sample instant plus N(0, σ_v²) (an idealised tracker, the earlier
//!   model, kept for [`crate::PlantOptions::ideal`]).
//!
//! Timing: sample n is taken at the first plant instant t_n at or after n / rate
//! ([`super::clock`]); it arrives at the flight computer at the first plant instant at or after
//! `t_n + latency + j_n`, with j_n ~ N(0, σ_j²) truncated to ±3σ_j (redrawn outside), and never
//! before the previous sample (FIFO link, [`DelayLine`]). [`Mocap::age_s`] is the time since the
//! sample in use arrived (what `indi_core::Measurement::mocap_age_s` carries). Before the first
//! delayed sample arrives the system holds a sample of the initial state (as if it had been
//! running before t = 0: the velocity filter starts in steady state at the initial velocity).
//!
//! Defaults and their sources:
//! * σ_x = 0.3 mm (Vicon: ≈ 0.15 mm static, < 2 mm dynamic — Merriaux et al. 2017),
//!   σ_R = 0.1°.
//! * `latency_s` = 18 ms: Tal & Karaman, IEEE TCST 29(3) 2021, Sec. V-A, the same lab's
//!   OptiTrack at 360 Hz with an "average latency of 18 ms".
//! * `latency_jitter_s` = 1 ms (σ): an **assumption** for a networked mocap link (UDP over
//!   Wi-Fi/Ethernet to the vehicle); not measured in the papers.
//! * `velocity_cutoff_hz` = 30 Hz: the same 30 Hz cut-off as the paper's IMU/motor-speed
//!   filter (Tal & Karaman 2018, Sec. IV-A); the resulting velocity noise at σ_x = 0.3 mm is
//!   ≈ 2.4 cm/s RMS per axis (`tests/timing.rs`; 1.9 cm/s for exactly uniform sampling, the
//!   plant-instant quantisation of the sample times adds the rest), the lag ≈ 8.8 ms on top of the latency.
//! * `velocity_noise_m_s` = 0: the velocity noise now comes from the differenced positions;
//!   the extra white noise stays available (it was the whole velocity model before, 0.01).
use core::f64::consts::{PI, SQRT_2};

use nalgebra::{Matrix3, Vector3};

use super::clock::SampleClock;
use super::delay::DelayLine;
use crate::dynamics::PlantState;
use crate::error::{non_negative, positive, SimError};
use crate::math::rotation_of_vector;
use crate::rng::{NoiseStream, Source};

/// Motion-capture parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapOptions {
    /// Position noise σ per axis \[m\] (0.3 mm).
    pub position_noise_m: f64,
    /// Attitude noise σ per body axis \[rad\] (0.1°).
    pub attitude_noise_rad: f64,
    /// Extra white velocity noise σ per axis \[m/s\] (0; see the module documentation).
    pub velocity_noise_m_s: f64,
    /// Mean latency from the sampling instant to the flight computer \[s\] (0.018, TCST 2021).
    pub latency_s: f64,
    /// σ of the per-sample Gaussian latency jitter, truncated at ±3σ \[s\] (0.001, assumption).
    pub latency_jitter_s: f64,
    /// Cut-off of the tracker's velocity low-pass \[Hz\] (30, the paper's filter cut-off).
    pub velocity_cutoff_hz: f64,
}

impl Default for MocapOptions {
    fn default() -> Self {
        MocapOptions {
            position_noise_m: 0.3e-3,
            attitude_noise_rad: 0.1_f64.to_radians(),
            velocity_noise_m_s: 0.0,
            latency_s: 0.018,
            latency_jitter_s: 0.001,
            velocity_cutoff_hz: 30.0,
        }
    }
}

impl MocapOptions {
    /// All values finite and ≥ 0 (latency ≤ 1 s, jitter ≤ 0.1 s), cut-off > 0.
    pub fn validate(&self) -> Result<(), SimError> {
        non_negative("mocap.position_noise_m", self.position_noise_m)?;
        non_negative("mocap.attitude_noise_rad", self.attitude_noise_rad)?;
        non_negative("mocap.velocity_noise_m_s", self.velocity_noise_m_s)?;
        non_negative("mocap.latency_s", self.latency_s)?;
        non_negative("mocap.latency_jitter_s", self.latency_jitter_s)?;
        positive("mocap.velocity_cutoff_hz", self.velocity_cutoff_hz)?;
        for (name, x, max) in [
            ("mocap.latency_s", self.latency_s, 1.0),
            ("mocap.latency_jitter_s", self.latency_jitter_s, 0.1),
        ] {
            if x > max {
                return Err(SimError::InvalidArgument { name, value: x });
            }
        }
        Ok(())
    }
}

/// One mocap sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Position, inertial \[m\].
    pub position_m: Vector3<f64>,
    /// Velocity, inertial \[m/s\].
    pub velocity_m_s: Vector3<f64>,
    /// Attitude R (body → inertial), orthonormal.
    pub rotation: Matrix3<f64>,
}

/// Coefficients of a second-order Butterworth low-pass by the bilinear transform with
/// prewarping (`scipy.signal.butter(2, f_c, fs=f_s)`): `(b0, b1, b2, a1, a2)` of
/// `y_n = b0 u_n + b1 u_{n−1} + b2 u_{n−2} − a1 y_{n−1} − a2 y_{n−2}`.
/// Requires 0 < f_c < f_s / 2.
pub fn butterworth2_coefficients(cutoff_hz: f64, rate_hz: f64) -> [f64; 5] {
    let k = (PI * cutoff_hz / rate_hz).tan();
    let n = 1.0 / (1.0 + SQRT_2 * k + k * k);
    let b0 = k * k * n;
    [
        b0,
        2.0 * b0,
        b0,
        2.0 * (k * k - 1.0) * n,
        (1.0 - SQRT_2 * k + k * k) * n,
    ]
}

/// Group delay at DC of the digital filter of [`butterworth2_coefficients`] \[s\]:
/// `(Σ k b_k / Σ b_k − Σ k a_k / Σ a_k) / f_s` (a₀ = 1). Close to the analog √2 / (2π f_c)
/// (7.50 ms at 30 Hz; the digital filter at 360 Hz: 7.42 ms).
pub fn butterworth2_dc_group_delay_s(cutoff_hz: f64, rate_hz: f64) -> f64 {
    let [b0, b1, b2, a1, a2] = butterworth2_coefficients(cutoff_hz, rate_hz);
    let nb = (b1 + 2.0 * b2) / (b0 + b1 + b2);
    let na = (a1 + 2.0 * a2) / (1.0 + a1 + a2);
    (nb - na) / rate_hz
}

/// The tracker's velocity estimator: backward difference of positions, then the low-pass.
#[derive(Debug, Clone, Copy)]
struct VelocityFilter {
    c: [f64; 5],
    prev_t_s: f64,
    prev_p: Vector3<f64>,
    u1: Vector3<f64>,
    u2: Vector3<f64>,
    y1: Vector3<f64>,
    y2: Vector3<f64>,
}

impl VelocityFilter {
    /// In steady state at velocity `v0`, the last position `p0` taken at `t0`.
    fn new(cutoff_hz: f64, rate_hz: f64, t0: f64, p0: &Vector3<f64>, v0: &Vector3<f64>) -> Self {
        VelocityFilter {
            c: butterworth2_coefficients(cutoff_hz, rate_hz),
            prev_t_s: t0,
            prev_p: *p0,
            u1: *v0,
            u2: *v0,
            y1: *v0,
            y2: *v0,
        }
    }

    fn step(&mut self, t_s: f64, p: &Vector3<f64>) -> Vector3<f64> {
        let dt = t_s - self.prev_t_s;
        let u = if dt > 0.0 {
            (p - self.prev_p) / dt
        } else {
            self.u1
        };
        let [b0, b1, b2, a1, a2] = self.c;
        let y = u * b0 + self.u1 * b1 + self.u2 * b2 - self.y1 * a1 - self.y2 * a2;
        self.prev_t_s = t_s;
        self.prev_p = *p;
        self.u2 = self.u1;
        self.u1 = u;
        self.y2 = self.y1;
        self.y1 = y;
        y
    }
}

/// The mocap system of one flight.
#[derive(Debug, Clone)]
pub struct Mocap {
    clock: SampleClock,
    rate_hz: f64,
    sigma_x: f64,
    sigma_r: f64,
    sigma_v: f64,
    latency_s: f64,
    jitter_s: f64,
    rng_x: NoiseStream,
    rng_r: NoiseStream,
    rng_v: NoiseStream,
    rng_j: NoiseStream,
    velocity_filter: Option<VelocityFilter>,
    cutoff_hz: f64,
    line: DelayLine<MocapSample>,
    current: MocapSample,
    arrived_s: f64,
}

impl Mocap {
    /// A mocap system at `rate_hz`, holding a sample of `initial` until the first delayed
    /// sample arrives. `noise` switches the position/attitude/velocity noise, `latency` the
    /// latency and its jitter, `velocity_from_positions` the tracker-derived velocity.
    pub fn new(
        o: &MocapOptions,
        rate_hz: f64,
        noise: bool,
        latency: bool,
        velocity_from_positions: bool,
        seed: u64,
        initial: &PlantState,
    ) -> Result<Self, SimError> {
        o.validate()?;
        positive("mocap_rate_hz", rate_hz)?;
        if velocity_from_positions && o.velocity_cutoff_hz >= 0.5 * rate_hz {
            return Err(SimError::InvalidArgument {
                name: "mocap.velocity_cutoff_hz",
                value: o.velocity_cutoff_hz,
            });
        }
        let on = |b: bool, x: f64| if b { x } else { 0.0 };
        let latency_s = on(latency, o.latency_s);
        let jitter_s = on(latency, o.latency_jitter_s);
        let mut m = Mocap {
            clock: SampleClock::new(rate_hz),
            rate_hz,
            sigma_x: on(noise, o.position_noise_m),
            sigma_r: on(noise, o.attitude_noise_rad),
            sigma_v: on(noise, o.velocity_noise_m_s),
            latency_s,
            jitter_s,
            rng_x: NoiseStream::new(seed, Source::MocapPosition),
            rng_r: NoiseStream::new(seed, Source::MocapAttitude),
            rng_v: NoiseStream::new(seed, Source::MocapVelocity),
            rng_j: NoiseStream::new(seed, Source::MocapJitter),
            velocity_filter: None,
            cutoff_hz: o.velocity_cutoff_hz,
            line: DelayLine::new(rate_hz, latency_s + 3.0 * jitter_s),
            current: MocapSample {
                position_m: initial.position_m,
                velocity_m_s: initial.velocity_m_s,
                rotation: initial.rotation(),
            },
            arrived_s: 0.0,
        };
        m.current = m.measure(initial);
        if velocity_from_positions {
            // The previous (pre-flight) position sample one period earlier, consistent with
            // the initial velocity; the filter starts in steady state at that velocity.
            let t_prev = -1.0 / rate_hz;
            let p_prev = m.current.position_m - initial.velocity_m_s / rate_hz;
            m.velocity_filter = Some(VelocityFilter::new(
                o.velocity_cutoff_hz,
                rate_hz,
                t_prev,
                &p_prev,
                &initial.velocity_m_s,
            ));
        }
        Ok(m)
    }

    fn measure(&mut self, x: &PlantState) -> MocapSample {
        let nx = self.rng_x.normal3(&Vector3::repeat(self.sigma_x));
        let nr = self.rng_r.normal3(&Vector3::repeat(self.sigma_r));
        let nv = self.rng_v.normal3(&Vector3::repeat(self.sigma_v));
        MocapSample {
            position_m: x.position_m + nx,
            velocity_m_s: x.velocity_m_s + nv,
            rotation: x.rotation() * rotation_of_vector(&nr),
        }
    }

    /// One latency draw: latency + N(0, σ_j²) truncated to ±3σ_j (redrawn outside), ≥ 0.
    fn draw_latency_s(&mut self) -> f64 {
        if self.jitter_s <= 0.0 {
            return self.latency_s;
        }
        let j = loop {
            let z = self.rng_j.normal();
            if z.abs() <= 3.0 {
                break z;
            }
        };
        (self.latency_s + self.jitter_s * j).max(0.0)
    }

    /// Called at every plant instant `t_s` with the true state: samples if due, and releases
    /// the newest sample whose latency has elapsed.
    pub fn update(&mut self, t_s: f64, x: &PlantState) {
        if self.clock.due(t_s) {
            let mut s = self.measure(x);
            if let Some(f) = self.velocity_filter.as_mut() {
                let extra = s.velocity_m_s - x.velocity_m_s;
                s.velocity_m_s = f.step(t_s, &s.position_m) + extra;
            }
            let lat = self.draw_latency_s();
            self.line.push(t_s + lat, s);
        }
        if let Some(s) = self.line.pop_due(t_s) {
            self.current = s;
            self.arrived_s = t_s;
        }
    }

    /// The sample the controller sees now.
    pub fn current(&self) -> &MocapSample {
        &self.current
    }

    /// Time since the current sample arrived at the flight computer, at `t_s` \[s\] (0 at the
    /// plant instant it arrived; the held initial sample counts as arrived at t = 0).
    pub fn age_s(&self, t_s: f64) -> f64 {
        (t_s - self.arrived_s).max(0.0)
    }

    /// How much the delivered velocity lags the delivered position \[s\]: half a mocap period
    /// for the backward difference plus the low-pass group delay at DC
    /// ([`butterworth2_dc_group_delay_s`]); 0 for the idealised velocity.
    pub fn velocity_lag_s(&self) -> f64 {
        if self.velocity_filter.is_some() {
            velocity_lag_s(self.cutoff_hz, self.rate_hz)
        } else {
            0.0
        }
    }

    /// The latency in use (0 with `mocap_latency` off) and its jitter σ \[s\].
    pub fn latency_s(&self) -> (f64, f64) {
        (self.latency_s, self.jitter_s)
    }
}

/// Lag of the tracker velocity behind its position for cut-off `cutoff_hz` at `rate_hz` \[s\]:
/// `1 / (2 f_s)` (backward difference) + the Butterworth group delay at DC.
pub fn velocity_lag_s(cutoff_hz: f64, rate_hz: f64) -> f64 {
    0.5 / rate_hz + butterworth2_dc_group_delay_s(cutoff_hz, rate_hz)
}
