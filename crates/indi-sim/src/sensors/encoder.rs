//! Optical motor encoders (paper Sec. III-F, Fig. 2): a reflective strip on each motor hub
//! passes an optical sensor; the firmware timestamps each passage with a hardware timer and
//! reports `ω = (2π / N) / (t_k − t_{k−1})`, the speed averaged over the last strip period,
//! read out at the encoder rate (default 400 Hz) and held.
//!
//! Model (`encoder_quantisation` on): the plant integrates each rotor angle θ_r; passage k of
//! motor i happens when θ_r,i crosses k·2π/N; its time is interpolated linearly within the plant
//! step, jittered by N(0, σ_t²) (`sensor_noise`) and rounded to the timer tick 1/f_clk. At a
//! read-out the reported speed is that of the last complete period, or `(2π/N)/(t − t_last)`
//! if that is lower (a rotor that slows down or stops is seen to do so). This gives the
//! encoder's true character: averaging over ≈ 4.5 ms at hover (≈ 2.3 ms delay), period
//! quantisation (≈ 0.3 rad/s at hover for 1 MHz) and timing noise.
//!
//! Defaults: N = 1 strip per revolution (Fig. 2), f_clk = 1 MHz, σ_t = 2 µs (≈ 0.9 rad/s at hover).
//! With `encoder_quantisation` off the encoder reports the true instantaneous speed.
//!
//! Timing: the reading taken at a read-out instant t is delivered through a
//! [`DelayLine`] at the first plant instant ≥ t + `delay_s`: the time skew of the encoder
//! read-out relative to the IMU (transport over the bus from the encoder micro-controller to
//! the flight computer). Default 0.5 ms, an **assumption** (one bus transaction of a few hundred
//! µs plus scheduling); [`crate::PlantOptions::ideal`] sets it to 0.
use core::f64::consts::PI;

use nalgebra::Vector4;

use super::clock::SampleClock;
use super::delay::DelayLine;
use crate::error::{non_negative, positive, SimError};
use crate::rng::{NoiseStream, Source};

/// Encoder parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderOptions {
    /// Reflective strips (pulses) per revolution N.
    pub pulses_per_rev: u32,
    /// Timer clock f_clk \[Hz\].
    pub timer_clock_hz: f64,
    /// Edge-detection timing jitter σ_t \[s\].
    pub edge_jitter_s: f64,
    /// Read-out-to-flight-computer delay (skew relative to the IMU) \[s\] (0.0005, assumption).
    pub delay_s: f64,
}

impl Default for EncoderOptions {
    fn default() -> Self {
        EncoderOptions {
            pulses_per_rev: 1,
            timer_clock_hz: 1.0e6,
            edge_jitter_s: 2.0e-6,
            delay_s: 0.0005,
        }
    }
}

impl EncoderOptions {
    /// N ≥ 1, f_clk > 0, σ_t ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.pulses_per_rev == 0 {
            return Err(SimError::InvalidArgument {
                name: "encoder.pulses_per_rev",
                value: 0.0,
            });
        }
        positive("encoder.timer_clock_hz", self.timer_clock_hz)?;
        non_negative("encoder.edge_jitter_s", self.edge_jitter_s)?;
        non_negative("encoder.delay_s", self.delay_s)?;
        if self.delay_s > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "encoder.delay_s",
                value: self.delay_s,
            });
        }
        Ok(())
    }
}

/// The four encoders of one flight.
#[derive(Debug, Clone)]
pub struct Encoders {
    clock: SampleClock,
    period_model: bool,
    pitch_rad: f64,
    tick_s: f64,
    jitter_s: f64,
    rng: NoiseStream,
    prev_t_s: f64,
    prev_angle_rad: Vector4<f64>,
    last_edge_s: [f64; 4],
    last_period_s: [f64; 4],
    next_edge_rad: Vector4<f64>,
    delay_s: f64,
    line: DelayLine<Vector4<f64>>,
    reading: Vector4<f64>,
}

impl Encoders {
    /// Encoders reading rotors that, at t = 0, turn at `omega0` with angles `angle0`; the
    /// previous passage is placed where a constant speed before t = 0 would have put it.
    pub fn new(
        o: &EncoderOptions,
        rate_hz: f64,
        quantisation: bool,
        noise: bool,
        seed: u64,
        omega0_rad_s: &Vector4<f64>,
        angle0_rad: &Vector4<f64>,
    ) -> Result<Self, SimError> {
        o.validate()?;
        let pitch = 2.0 * PI / o.pulses_per_rev as f64;
        let tick = 1.0 / o.timer_clock_hz;
        let mut last_edge = [f64::NEG_INFINITY; 4];
        let mut last_period = [f64::INFINITY; 4];
        for i in 0..4 {
            let w = omega0_rad_s[i];
            if w > 0.0 {
                let since = angle0_rad[i].rem_euclid(pitch) / w;
                last_edge[i] = -since;
                last_period[i] = ((pitch / w) / tick).round().max(1.0) * tick;
            }
        }
        let mut e = Encoders {
            clock: SampleClock::new(rate_hz),
            period_model: quantisation,
            pitch_rad: pitch,
            tick_s: tick,
            jitter_s: if noise { o.edge_jitter_s } else { 0.0 },
            rng: NoiseStream::new(seed, Source::EncoderJitter),
            prev_t_s: 0.0,
            prev_angle_rad: *angle0_rad,
            last_edge_s: last_edge,
            last_period_s: last_period,
            next_edge_rad: angle0_rad.map(|a| ((a / pitch).floor() + 1.0) * pitch),
            delay_s: o.delay_s,
            line: DelayLine::new(rate_hz, o.delay_s),
            reading: *omega0_rad_s,
        };
        if quantisation {
            e.reading = e.period_readout(0.0);
        }
        Ok(e)
    }

    fn period_readout(&self, t_s: f64) -> Vector4<f64> {
        Vector4::from_fn(|i, _| {
            let since = t_s - self.last_edge_s[i];
            let period = self.last_period_s[i].max(since);
            if period.is_finite() && period > 0.0 {
                self.pitch_rad / period
            } else {
                0.0
            }
        })
    }

    /// Called at every plant instant `t_s` with the true rotor angles and speeds.
    pub fn update(&mut self, t_s: f64, angle_rad: &Vector4<f64>, omega_rad_s: &Vector4<f64>) {
        if self.period_model {
            let dt = t_s - self.prev_t_s;
            for i in 0..4 {
                let (a0, a1) = (self.prev_angle_rad[i], angle_rad[i]);
                // Passages k·pitch in (a0, a1]; `next_edge_rad` is the first one above a0.
                while self.next_edge_rad[i] <= a1 {
                    let edge = self.next_edge_rad[i];
                    let frac = (edge - a0) / (a1 - a0);
                    let mut te = self.prev_t_s + frac * dt;
                    if self.jitter_s > 0.0 {
                        te += self.jitter_s * self.rng.normal();
                    }
                    let tq = (te / self.tick_s).round() * self.tick_s;
                    let period = tq - self.last_edge_s[i];
                    if period > 0.0 {
                        self.last_period_s[i] = period;
                        self.last_edge_s[i] = tq;
                    }
                    self.next_edge_rad[i] = edge + self.pitch_rad;
                }
            }
            self.prev_t_s = t_s;
            self.prev_angle_rad = *angle_rad;
        }
        if self.clock.due(t_s) {
            let r = if self.period_model {
                self.period_readout(t_s)
            } else {
                *omega_rad_s
            };
            if self.delay_s > 0.0 {
                self.line.push(t_s + self.delay_s, r);
            } else {
                self.reading = r;
            }
        }
        if let Some(r) = self.line.pop_due(t_s) {
            self.reading = r;
        }
    }

    /// The delivery delay in use \[s\].
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// The held reading \[rad/s\].
    pub fn reading(&self) -> &Vector4<f64> {
        &self.reading
    }
}
