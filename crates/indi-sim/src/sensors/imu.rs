//! IMU: gyroscope and accelerometer, sampled at the IMU rate (default 100 Hz, paper Sec. IV-A)
//! and held until the next sample.
//!
//! * gyro = Ω_true + b_g + n_g
//! * accelerometer = Rᵀ (v̇_true − g i_z) + b_a + n_a: the body-frame specific force computed
//!   from the plant's **true** state derivative (thrust, drag, wind, disturbances all included),
//!   not from a nominal model.
//!
//! White noise: discrete standard deviation `σ = N · √(f_s / 2)` from the one-sided noise
//! density N over a band up to the Nyquist frequency f_s/2 (the IMU's digital low-pass
//! is assumed to limit the band to ≈ f_s/2; the stricter `N · √f_s` convention of some
//! IMU-preintegration tools would give √2 more). Biases: constant per run, each axis
//! N(0, σ_b²) drawn from the seed.
//!
//! Defaults (Bosch BMI088 class): gyro N = 0.014 °/s/√Hz = 2.44·10⁻⁴ rad/s/√Hz, accelerometer
//! N = 175 µg/√Hz = 1.72·10⁻³ m/s²/√Hz (datasheet 160–190 µg/√Hz); at 100 Hz σ_g = 1.73 mrad/s,
//! σ_a = 0.0121 m/s². Bias σ: gyro 3 mrad/s (residual after a power-on calibration), accelerometer
//! 0.05 m/s² (≈ 5 mg; uncalibrated offset spec ±20 mg).
use nalgebra::Vector3;

use super::clock::SampleClock;
use crate::error::{non_negative, SimError};
use crate::rng::{NoiseStream, Source};

/// IMU noise parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuOptions {
    /// Gyro white-noise density \[rad/s/√Hz\].
    pub gyro_noise_density_rad_s_sqrt_hz: f64,
    /// Accelerometer white-noise density \[m/s²/√Hz\].
    pub accel_noise_density_m_s2_sqrt_hz: f64,
    /// Standard deviation of the constant gyro bias, per axis \[rad/s\].
    pub gyro_bias_sigma_rad_s: f64,
    /// Standard deviation of the constant accelerometer bias, per axis \[m/s²\].
    pub accel_bias_sigma_m_s2: f64,
    /// Start of a dropout \[s\]: from `dropout_start_s` for `dropout_duration_s` the IMU delivers
    /// no new samples and the last one stays held (stale data, as a flight computer sees a
    /// stalled sensor bus).
    pub dropout_start_s: f64,
    /// Length of the dropout \[s\] (0: none).
    pub dropout_duration_s: f64,
}

impl Default for ImuOptions {
    fn default() -> Self {
        ImuOptions {
            gyro_noise_density_rad_s_sqrt_hz: 0.014_f64.to_radians(),
            accel_noise_density_m_s2_sqrt_hz: 175e-6 * 9.80665,
            gyro_bias_sigma_rad_s: 3e-3,
            accel_bias_sigma_m_s2: 0.05,
            dropout_start_s: 0.0,
            dropout_duration_s: 0.0,
        }
    }
}

impl ImuOptions {
    /// All values finite and ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        non_negative(
            "imu.gyro_noise_density_rad_s_sqrt_hz",
            self.gyro_noise_density_rad_s_sqrt_hz,
        )?;
        non_negative(
            "imu.accel_noise_density_m_s2_sqrt_hz",
            self.accel_noise_density_m_s2_sqrt_hz,
        )?;
        non_negative("imu.gyro_bias_sigma_rad_s", self.gyro_bias_sigma_rad_s)?;
        non_negative("imu.accel_bias_sigma_m_s2", self.accel_bias_sigma_m_s2)?;
        non_negative("imu.dropout_start_s", self.dropout_start_s)?;
        non_negative("imu.dropout_duration_s", self.dropout_duration_s)?;
        Ok(())
    }
}

impl ImuOptions {
    /// `true` while the configured dropout lasts.
    pub fn in_dropout(&self, t_s: f64) -> bool {
        t_s >= self.dropout_start_s && t_s < self.dropout_start_s + self.dropout_duration_s
    }
}

/// Discrete white-noise standard deviation of a sensor with one-sided noise density
/// `density` (unit/√Hz) sampled at `rate_hz`: `density · √(rate/2)`.
pub fn discrete_sigma(density: f64, rate_hz: f64) -> f64 {
    density * (0.5 * rate_hz).sqrt()
}

/// One IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Gyro reading, body \[rad/s\].
    pub gyro_rad_s: Vector3<f64>,
    /// Accelerometer reading (specific force), body \[m/s²\].
    pub accel_m_s2: Vector3<f64>,
}

/// The IMU of one flight.
#[derive(Debug, Clone)]
pub struct Imu {
    clock: SampleClock,
    gyro_sigma: f64,
    accel_sigma: f64,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    gyro_rng: NoiseStream,
    accel_rng: NoiseStream,
    last: ImuSample,
}

impl Imu {
    /// An IMU at `rate_hz`; `noise`/`biases` switch the white noise and the constant biases.
    pub fn new(
        o: &ImuOptions,
        rate_hz: f64,
        noise: bool,
        biases: bool,
        seed: u64,
    ) -> Result<Self, SimError> {
        o.validate()?;
        let mut bias_rng = NoiseStream::new(seed, Source::ImuBias);
        let gb = bias_rng.normal3(&Vector3::repeat(o.gyro_bias_sigma_rad_s));
        let ab = bias_rng.normal3(&Vector3::repeat(o.accel_bias_sigma_m_s2));
        let on = |b: bool, x: f64| if b { x } else { 0.0 };
        Ok(Imu {
            clock: SampleClock::new(rate_hz),
            gyro_sigma: on(
                noise,
                discrete_sigma(o.gyro_noise_density_rad_s_sqrt_hz, rate_hz),
            ),
            accel_sigma: on(
                noise,
                discrete_sigma(o.accel_noise_density_m_s2_sqrt_hz, rate_hz),
            ),
            gyro_bias: if biases { gb } else { Vector3::zeros() },
            accel_bias: if biases { ab } else { Vector3::zeros() },
            gyro_rng: NoiseStream::new(seed, Source::GyroNoise),
            accel_rng: NoiseStream::new(seed, Source::AccelNoise),
            last: ImuSample {
                gyro_rad_s: Vector3::zeros(),
                accel_m_s2: Vector3::zeros(),
            },
        })
    }

    /// `true` if a sample is due at `t_s` (advances the clock).
    #[inline]
    pub fn due(&mut self, t_s: f64) -> bool {
        self.clock.due(t_s)
    }

    /// Takes a sample of the true body rate and body specific force.
    pub fn sample(
        &mut self,
        omega_body_rad_s: &Vector3<f64>,
        specific_force_body_m_s2: &Vector3<f64>,
    ) {
        let ng = self.gyro_rng.normal3(&Vector3::repeat(self.gyro_sigma));
        let na = self.accel_rng.normal3(&Vector3::repeat(self.accel_sigma));
        self.last = ImuSample {
            gyro_rad_s: omega_body_rad_s + self.gyro_bias + ng,
            accel_m_s2: specific_force_body_m_s2 + self.accel_bias + na,
        };
    }

    /// The held sample.
    pub fn last(&self) -> &ImuSample {
        &self.last
    }

    /// The biases in use (gyro \[rad/s\], accelerometer \[m/s²\]).
    pub fn biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro_bias, self.accel_bias)
    }

    /// The discrete noise σ in use (gyro \[rad/s\], accelerometer \[m/s²\]).
    pub fn sigmas(&self) -> (f64, f64) {
        (self.gyro_sigma, self.accel_sigma)
    }
}
