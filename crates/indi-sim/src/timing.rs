//! The nominal timing of every signal path of a plant: the **mean** delay a calibrating
//! engineer would measure on the hardware the plant models (e.g. by cross-correlating each
//! sensor's output against a reference motion), for configuring the controller's latency
//! compensation and time alignment.
//!
//! Delays are counted from the instant the physical quantity had the reported value to the
//! instant the flight computer uses it. Every path runs at plant instants (step dt = 1/f_plant):
//! a sample taken at a plant instant and delayed by D arrives after `⌈D/dt⌉·dt`
//! ([`crate::sensors::delay::quantised_delay_s`]). A held sample of a sensor at rate f, read by
//! an observer at rate f_obs (the controller, or every plant instant), is on average
//! `h(f, f_obs)` old: computed exactly by running the sensor's [`SampleClock`] against the
//! observer's instants from t = 0, as the simulator does; for a sensor rate that divides the
//! observer rate, `h = (1/f − 1/f_obs)/2` (IMU at 100 Hz read at 500 Hz: 4 ms).
use core::f64::consts::PI;

use indi_core::Quadrotor;

use crate::error::{positive, SimError};
use crate::options::PlantOptions;
use crate::sensors::clock::SampleClock;
use crate::sensors::delay::quantised_delay_s;
use crate::sensors::mocap::velocity_lag_s;

/// Mean delay of each signal path \[s\] (see the module documentation and each field).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorTiming {
    /// Mean time from a mocap sample's instant to its **arrival** at the flight computer:
    /// `E[⌈(latency + jitter)/dt⌉·dt]` over the truncated Gaussian jitter (≈ latency + dt/2
    /// with jitter: the arrival waits for the next plant instant; exactly the quantised latency
    /// without). 0 with `mocap_latency` off. The time since arrival is not included: the
    /// controller gets it per step as `Measurement::mocap_age_s`; the full age of the mocap data
    /// is `mocap_age_s + mocap_latency_s`.
    pub mocap_latency_s: f64,
    /// Extra lag of the tracker's velocity behind its position: half a mocap period (backward
    /// difference) + the DC group delay of the digital Butterworth low-pass (≈ √2/(2π f_c) =
    /// 7.5 ms at 30 Hz); 0 when the velocity is not derived from positions.
    pub mocap_velocity_lag_s: f64,
    /// IMU: quantised `imu.delay_s` + the mean hold age h(f_imu, f_obs) of the sample-and-hold
    /// (2 ms + 4 ms = 6 ms at the defaults read at 500 Hz).
    pub imu_delay_s: f64,
    /// Encoders: quantised `encoder.delay_s` + the mean hold age h(f_enc, f_obs) + (with
    /// `encoder_quantisation`) the period-averaging delay `2π/(N ω_hover)`: the reported speed
    /// is the mean over the last complete strip period (centred half a period before its
    /// closing edge), and the read-out comes on average half a period after that edge.
    pub encoder_delay_s: f64,
    /// Actuation: quantised `actuator_delay_s`, from the controller step to the plant instant
    /// the PWM reaches the ESC (the motor's own lag τ_m is not included).
    pub actuator_delay_s: f64,
}

/// Mean age of the held sample of a sensor at `sensor_rate_hz`, observed at `observer_rate_hz`
/// (an integer divisor of `plant_rate_hz`; otherwise rounded to one), all clocks starting at
/// t = 0 on plant instants, as in [`crate::Scenario::simulate`] \[s\].
pub fn mean_hold_age_s(sensor_rate_hz: f64, plant_rate_hz: f64, observer_rate_hz: f64) -> f64 {
    let dt = 1.0 / plant_rate_hz;
    let every = (plant_rate_hz / observer_rate_hz).round().max(1.0) as usize;
    let n = (2.0 * plant_rate_hz).round().max(100.0) as usize;
    let mut clock = SampleClock::new(sensor_rate_hz);
    let (mut last, mut sum, mut count) = (0.0, 0.0, 0usize);
    for j in 0..n {
        let t = j as f64 * dt;
        if clock.due(t) {
            last = t;
        }
        if j % every == 0 {
            sum += t - last;
            count += 1;
        }
    }
    sum / count as f64
}

/// `E[⌈max(0, L + j)/dt⌉·dt]`, j ~ N(0, σ²) truncated to ±3σ (midpoint quadrature).
fn mean_quantised_jittered_delay_s(latency_s: f64, sigma_s: f64, dt_s: f64) -> f64 {
    if sigma_s <= 0.0 {
        return quantised_delay_s(latency_s, dt_s);
    }
    let n = 6000;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..n {
        let z = -3.0 + 6.0 * (i as f64 + 0.5) / n as f64;
        let w = (-0.5 * z * z).exp();
        num += w * quantised_delay_s((latency_s + sigma_s * z).max(0.0), dt_s);
        den += w;
    }
    num / den
}

/// [`nominal_timing_at`] observed by the controller at `o.controller_rate_hz`, or at every plant
/// instant when that is `None` (pass the controller's rate to [`nominal_timing_at`] to be exact:
/// a 500 Hz controller sees the 100 Hz IMU 0.5 ms younger than a 1 kHz observer).
pub fn nominal_timing(o: &PlantOptions, quad: &Quadrotor<f64>) -> SensorTiming {
    let obs = o.controller_rate_hz.unwrap_or(o.plant_rate_hz);
    nominal_timing_at(o, quad, obs).unwrap_or(SensorTiming {
        mocap_latency_s: f64::NAN,
        mocap_velocity_lag_s: f64::NAN,
        imu_delay_s: f64::NAN,
        encoder_delay_s: f64::NAN,
        actuator_delay_s: f64::NAN,
    })
}

/// The mean delay of each signal path of plant `o` with vehicle model `quad` (whose hover speed
/// sets the encoder averaging), as read by an observer (the controller) at `observer_rate_hz`.
/// Errors: invalid options ([`PlantOptions::validate`]) or observer rate.
pub fn nominal_timing_at(
    o: &PlantOptions,
    quad: &Quadrotor<f64>,
    observer_rate_hz: f64,
) -> Result<SensorTiming, SimError> {
    // The plant as flown with a controller at the observer's rate (its step may be raised).
    let o = &o.at_controller_rate(observer_rate_hz);
    o.validate()?;
    positive("observer_rate_hz", observer_rate_hz)?;
    let dt = 1.0 / o.plant_rate_hz;
    let f_obs = observer_rate_hz.min(o.plant_rate_hz);
    let mocap_latency_s = if o.mocap_latency {
        mean_quantised_jittered_delay_s(o.mocap.latency_s, o.mocap.latency_jitter_s, dt)
    } else {
        0.0
    };
    let mocap_velocity_lag_s = if o.mocap_velocity_from_positions {
        velocity_lag_s(o.mocap.velocity_cutoff_hz, o.mocap_rate_hz)
    } else {
        0.0
    };
    let imu_delay_s = quantised_delay_s(o.imu.delay_s, dt)
        + mean_hold_age_s(o.imu_rate_hz, o.plant_rate_hz, f_obs);
    let p = quad.params();
    let omega_hover = (p.mass_kg * o.gravity_m_s2 / (4.0 * p.k_tau_n_s2_rad2)).sqrt();
    let averaging = if o.encoder_quantisation && omega_hover > 0.0 {
        2.0 * PI / (o.encoder.pulses_per_rev as f64 * omega_hover)
    } else {
        0.0
    };
    let encoder_delay_s = quantised_delay_s(o.encoder.delay_s, dt)
        + mean_hold_age_s(o.encoder_rate_hz, o.plant_rate_hz, f_obs)
        + averaging;
    Ok(SensorTiming {
        mocap_latency_s,
        mocap_velocity_lag_s,
        imu_delay_s,
        encoder_delay_s,
        actuator_delay_s: quantised_delay_s(o.actuator_delay_s, dt),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_age_of_divisor_rates() {
        assert!((mean_hold_age_s(100.0, 1000.0, 500.0) - 0.004).abs() < 1e-12);
        assert!((mean_hold_age_s(100.0, 1000.0, 1000.0) - 0.0045).abs() < 1e-12);
        assert!(mean_hold_age_s(1000.0, 1000.0, 1000.0).abs() < 1e-12);
    }

    #[test]
    fn jittered_latency_is_about_half_a_step_more() {
        let m = mean_quantised_jittered_delay_s(0.018, 0.001, 0.001);
        assert!((m - 0.0185).abs() < 5e-5, "{m}");
        assert!((mean_quantised_jittered_delay_s(0.018, 0.0, 0.001) - 0.018).abs() < 1e-15);
    }

    /// Off the step grid (18.3 ms ± 1 ms at 1 ms steps) the mean depends on the weights: against
    /// the closed form Σ_k k Δt P(bin k) of the normal truncated to ±3σ, with Φ from the
    /// Abramowitz–Stegun erf 7.1.26 (error < 1.5·10⁻⁷).
    #[test]
    fn jittered_latency_off_the_grid_matches_the_normal_bins() {
        let erf = |x: f64| {
            let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
            let y = 1.0
                - t * (0.254_829_592
                    + t * (-0.284_496_736
                        + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))))
                    * (-x * x).exp();
            y.copysign(x)
        };
        let phi = |z: f64| 0.5 * (1.0 + erf(z / core::f64::consts::SQRT_2));
        let (l, s, dt) = (0.0183, 0.001, 0.001);
        let (lo, hi) = (l - 3.0 * s, l + 3.0 * s);
        let mut mean = 0.0;
        for k in 1..100 {
            let (a, b) = (((k - 1) as f64 * dt).max(lo), (k as f64 * dt).min(hi));
            if b > a {
                mean += k as f64 * dt * (phi((b - l) / s) - phi((a - l) / s));
            }
        }
        mean /= phi(3.0) - phi(-3.0);
        let m = mean_quantised_jittered_delay_s(l, s, dt);
        assert!((m - mean).abs() < 1e-8, "{m} vs {mean}");
    }
}
