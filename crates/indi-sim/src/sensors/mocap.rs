//! Motion capture: position, velocity and attitude at the mocap rate (default 360 Hz, paper
//! Sec. IV-A), delivered after a fixed latency through a delay buffer, then held.
//!
//! * position = x_true + n_x, n_x ~ N(0, σ_x²) per axis
//! * attitude = R_true · exp(\[δ\]×), δ ~ N(0, σ_R²) per body axis
//! * velocity = v_true + n_v — as delivered by the mocap's own estimator at the same instant
//!   and with the same latency (a raw one-frame difference of 0.3 mm-noise positions would
//!   have σ ≈ √2·0.3 mm·360 Hz ≈ 0.15 m/s; a tracker-side filter brings that to ≈ 1 cm/s).
//!
//! Defaults: σ_x = 0.3 mm (Vicon: ≈ 0.15 mm static, < 2 mm dynamic — Merriaux et al. 2017),
//! σ_R = 0.1°, σ_v = 0.01 m/s, latency 3 ms. Before the first delayed sample arrives the
//! system holds a sample of the initial state (as if it had been running before t = 0).
use std::collections::VecDeque;

use nalgebra::{Matrix3, Vector3};

use super::clock::SampleClock;
use crate::dynamics::PlantState;
use crate::error::{non_negative, SimError};
use crate::math::rotation_of_vector;
use crate::rng::{NoiseStream, Source};

/// Motion-capture parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapOptions {
    /// Position noise σ per axis \[m\].
    pub position_noise_m: f64,
    /// Attitude noise σ per body axis \[rad\].
    pub attitude_noise_rad: f64,
    /// Velocity noise σ per axis \[m/s\].
    pub velocity_noise_m_s: f64,
    /// Latency from the sampling instant to the controller \[s\].
    pub latency_s: f64,
}

impl Default for MocapOptions {
    fn default() -> Self {
        MocapOptions {
            position_noise_m: 0.3e-3,
            attitude_noise_rad: 0.1_f64.to_radians(),
            velocity_noise_m_s: 0.01,
            latency_s: 0.003,
        }
    }
}

impl MocapOptions {
    /// All values finite and ≥ 0 (latency ≤ 1 s).
    pub fn validate(&self) -> Result<(), SimError> {
        non_negative("mocap.position_noise_m", self.position_noise_m)?;
        non_negative("mocap.attitude_noise_rad", self.attitude_noise_rad)?;
        non_negative("mocap.velocity_noise_m_s", self.velocity_noise_m_s)?;
        non_negative("mocap.latency_s", self.latency_s)?;
        if self.latency_s > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "mocap.latency_s",
                value: self.latency_s,
            });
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

/// The mocap system of one flight.
#[derive(Debug, Clone)]
pub struct Mocap {
    clock: SampleClock,
    sigma_x: f64,
    sigma_r: f64,
    sigma_v: f64,
    latency_s: f64,
    rng_x: NoiseStream,
    rng_r: NoiseStream,
    rng_v: NoiseStream,
    buffer: VecDeque<(f64, MocapSample)>,
    current: MocapSample,
}

impl Mocap {
    /// A mocap system at `rate_hz`, holding a sample of `initial` until the first delayed
    /// sample arrives.
    pub fn new(
        o: &MocapOptions,
        rate_hz: f64,
        noise: bool,
        latency: bool,
        seed: u64,
        initial: &PlantState,
    ) -> Result<Self, SimError> {
        o.validate()?;
        let on = |b: bool, x: f64| if b { x } else { 0.0 };
        let latency_s = on(latency, o.latency_s);
        let cap = (latency_s * rate_hz).ceil() as usize + 4;
        let mut m = Mocap {
            clock: SampleClock::new(rate_hz),
            sigma_x: on(noise, o.position_noise_m),
            sigma_r: on(noise, o.attitude_noise_rad),
            sigma_v: on(noise, o.velocity_noise_m_s),
            latency_s,
            rng_x: NoiseStream::new(seed, Source::MocapPosition),
            rng_r: NoiseStream::new(seed, Source::MocapAttitude),
            rng_v: NoiseStream::new(seed, Source::MocapVelocity),
            buffer: VecDeque::with_capacity(cap),
            current: MocapSample {
                position_m: initial.position_m,
                velocity_m_s: initial.velocity_m_s,
                rotation: initial.rotation(),
            },
        };
        m.current = m.measure(initial);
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

    /// Called at every plant instant `t_s` with the true state: samples if due, and releases
    /// the samples whose latency has elapsed.
    pub fn update(&mut self, t_s: f64, x: &PlantState) {
        if self.clock.due(t_s) {
            let s = self.measure(x);
            self.buffer.push_back((t_s + self.latency_s, s));
        }
        while let Some(&(t_avail, s)) = self.buffer.front() {
            if t_avail <= t_s + 1e-9 {
                self.current = s;
                self.buffer.pop_front();
            } else {
                break;
            }
        }
    }

    /// The sample the controller sees now.
    pub fn current(&self) -> &MocapSample {
        &self.current
    }
}
