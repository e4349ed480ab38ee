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
//! Timing: a sample is taken at a plant instant t (the IMU clock, sample-and-hold) and delivered
//! through a [`DelayLine`] at the first plant instant ≥ t + `delay_s`, the internal digital
//! low-pass plus transport delay. Default `delay_s` = 2 ms: the DC group delay √2/ω_c of a
//! second-order low-pass at ≈ 100 Hz is 2.25 ms, and MEMS IMUs of the BMI088 / ICM-42688 class
//! run DLPF/anti-alias filters of this order at 100 Hz output rates (datasheet filter tables);
//! an assumption of that order, adjustable.
//!
//! Vibration ([`Vibration`]): rotor-harmonic vibration added to both sensors at the sample
//! instant (so the 100 Hz sampling aliases it, as on a real vehicle). Per rotor i and sensor, a
//! once-per-revolution sinusoid in the **true** rotor angle θ_r,i (integrated by the plant):
//! `s_i(t) = (ω_i/ω_hover)² · |H(ω_i)| · a_i sin(θ_r,i + φ_i)`, with `|H(ω)| = 1/√(1 + (ω/ω_lp)⁴)`
//! the IMU's internal second-order low-pass (`lowpass_hz`, default 100 Hz), and a fixed random direction and phase φ_i
//! per rotor and sensor drawn from the seed ([`Source::VibrationAccel`],
//! [`Source::VibrationGyro`]), scaled per axis so that the RMS per axis at hover (rotors at
//! ω_hover, at speeds that differ a little, as on any real vehicle, so that the rotors add
//! incoherently) equals `vibration_accel_m_s2` / `vibration_gyro_rad_s` **before** the low-pass;
//! the delivered samples carry `|H(ω_hover)|` of it (0.22 at 212 Hz: ≈ 0.44 m/s² and 0.011 rad/s
//! by default); sampling an unsynchronised sinusoid keeps its RMS. Rotors
//! phase-locked at exactly equal speeds would add coherently and give an RMS that depends on
//! their relative phase. Defaults 2.0 m/s² and 0.05 rad/s: an **assumption**, adjustable; about
//! an order of magnitude below ArduPilot's 30 m/s² "acceptable" VIBE bound on raw accelerometer
//! samples (the IMU's own DLPF attenuates what is left of the rotor harmonics in the delivered
//! samples). Vibration is independent of `sensor_noise`; [`crate::PlantOptions::ideal`] sets it to 0.
//!
//! Defaults (Bosch BMI088 class): gyro N = 0.014 °/s/√Hz = 2.44·10⁻⁴ rad/s/√Hz, accelerometer
//! N = 175 µg/√Hz = 1.72·10⁻³ m/s²/√Hz (datasheet 160–190 µg/√Hz); at 100 Hz σ_g = 1.73 mrad/s,
//! σ_a = 0.0121 m/s². Bias σ: gyro 3 mrad/s (residual after a power-on calibration), accelerometer
//! 0.05 m/s² (≈ 5 mg; uncalibrated offset spec ±20 mg).
use nalgebra::{Vector3, Vector4};

use super::clock::SampleClock;
use super::delay::DelayLine;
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
    /// Internal filter + transport delay \[s\] (0.002; see the module documentation).
    pub delay_s: f64,
    /// Rotor-harmonic vibration at the sensing element (before the IMU's internal low-pass),
    /// accelerometer RMS per axis at hover \[m/s²\] (2.0, assumption).
    pub vibration_accel_m_s2: f64,
    /// Rotor-harmonic vibration at the sensing element, gyro RMS per axis at hover \[rad/s\]
    /// (0.05, assumption).
    pub vibration_gyro_rad_s: f64,
    /// −3 dB frequency of the IMU's internal second-order low-pass \[Hz\] (100; its DC group
    /// delay √2/(2π·100 Hz) = 2.25 ms is what `delay_s` stands for). It attenuates the rotor
    /// harmonics by `1/√(1 + (f/f_lp)⁴)` before the output sampling aliases them (0.22 at the
    /// default vehicle's 212 Hz hover rotor frequency). `f64::INFINITY`: no attenuation.
    pub lowpass_hz: f64,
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
            delay_s: 0.002,
            vibration_accel_m_s2: 2.0,
            vibration_gyro_rad_s: 0.05,
            lowpass_hz: 100.0,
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
        non_negative("imu.delay_s", self.delay_s)?;
        if self.delay_s > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "imu.delay_s",
                value: self.delay_s,
            });
        }
        non_negative("imu.vibration_accel_m_s2", self.vibration_accel_m_s2)?;
        non_negative("imu.vibration_gyro_rad_s", self.vibration_gyro_rad_s)?;
        if self.lowpass_hz.is_nan() || self.lowpass_hz <= 0.0 {
            return Err(SimError::InvalidArgument {
                name: "imu.lowpass_hz",
                value: self.lowpass_hz,
            });
        }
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
    delay_s: f64,
    line: DelayLine<ImuSample>,
    primed: bool,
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
            delay_s: o.delay_s,
            line: DelayLine::new(rate_hz, o.delay_s),
            primed: false,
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

    /// Takes a sample of the true body rate and body specific force and makes it the held
    /// sample at once (no delay line; unit tests of the noise model).
    pub fn sample(
        &mut self,
        omega_body_rad_s: &Vector3<f64>,
        specific_force_body_m_s2: &Vector3<f64>,
    ) {
        self.last = self.measure(omega_body_rad_s, specific_force_body_m_s2);
    }

    fn measure(
        &mut self,
        omega_body_rad_s: &Vector3<f64>,
        specific_force_body_m_s2: &Vector3<f64>,
    ) -> ImuSample {
        let ng = self.gyro_rng.normal3(&Vector3::repeat(self.gyro_sigma));
        let na = self.accel_rng.normal3(&Vector3::repeat(self.accel_sigma));
        ImuSample {
            gyro_rad_s: omega_body_rad_s + self.gyro_bias + ng,
            accel_m_s2: specific_force_body_m_s2 + self.accel_bias + na,
        }
    }

    /// Takes a sample at plant instant `t_s` of the true body rate and specific force plus the
    /// vibration `(gyro, accel)` at that instant, and queues it for `t_s + delay`.
    pub fn sample_at(
        &mut self,
        t_s: f64,
        omega_body_rad_s: &Vector3<f64>,
        specific_force_body_m_s2: &Vector3<f64>,
        vibration: Option<(Vector3<f64>, Vector3<f64>)>,
    ) {
        let mut s = self.measure(omega_body_rad_s, specific_force_body_m_s2);
        if let Some((g, a)) = vibration {
            s.gyro_rad_s += g;
            s.accel_m_s2 += a;
        }
        if self.delay_s > 0.0 {
            self.line.push(t_s + self.delay_s, s);
            if !self.primed {
                // Until the first delayed sample arrives, the flight computer holds a sample of
                // the initial state (the IMU was running before t = 0).
                self.last = s;
            }
        } else {
            self.last = s;
        }
        self.primed = true;
    }

    /// Releases, at plant instant `t_s`, the newest queued sample whose delay has elapsed.
    pub fn deliver(&mut self, t_s: f64) {
        if let Some(s) = self.line.pop_due(t_s) {
            self.last = s;
        }
    }

    /// The delivery delay in use \[s\].
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// The held (delivered) sample.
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

/// Rotor-harmonic vibration of one IMU (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vibration {
    /// Per-rotor accelerometer amplitude vectors at hover \[m/s²\] (already scaled).
    accel_amp: [Vector3<f64>; 4],
    /// Per-rotor gyro amplitude vectors at hover \[rad/s\].
    gyro_amp: [Vector3<f64>; 4],
    accel_phase: Vector4<f64>,
    gyro_phase: Vector4<f64>,
    inv_omega_hover_sq: f64,
    /// 1 / ω_lp of the IMU's internal low-pass \[s/rad\] (0: none).
    inv_omega_lowpass: f64,
}

impl Vibration {
    /// Vibration with RMS per axis at hover `accel_rms_m_s2` and `gyro_rms_rad_s` at the sensing
    /// element, hover speed `omega_hover_rad_s` (> 0), the IMU's internal low-pass at
    /// `lowpass_hz` (∞: none), directions and phases drawn from `seed`. `None` if both RMS
    /// values are 0 (vibration off: no random numbers drawn, nothing added).
    pub fn new(
        accel_rms_m_s2: f64,
        gyro_rms_rad_s: f64,
        omega_hover_rad_s: f64,
        lowpass_hz: f64,
        seed: u64,
    ) -> Option<Self> {
        if (accel_rms_m_s2 <= 0.0 && gyro_rms_rad_s <= 0.0)
            || !(omega_hover_rad_s > 0.0 && omega_hover_rad_s.is_finite())
        {
            return None;
        }
        let (accel_amp, accel_phase) = Self::draw(
            &mut NoiseStream::new(seed, Source::VibrationAccel),
            accel_rms_m_s2,
        );
        let (gyro_amp, gyro_phase) = Self::draw(
            &mut NoiseStream::new(seed, Source::VibrationGyro),
            gyro_rms_rad_s,
        );
        Some(Vibration {
            accel_amp,
            gyro_amp,
            accel_phase,
            gyro_phase,
            inv_omega_hover_sq: 1.0 / (omega_hover_rad_s * omega_hover_rad_s),
            inv_omega_lowpass: 1.0 / (2.0 * core::f64::consts::PI * lowpass_hz),
        })
    }

    /// Four random unit directions and phases, then per-axis scaling so that the incoherent sum
    /// of the four sinusoids has RMS `rms` on every axis: `Σ_i a_ij² / 2 = rms²`.
    fn draw(rng: &mut NoiseStream, rms: f64) -> ([Vector3<f64>; 4], Vector4<f64>) {
        let mut dirs = [Vector3::zeros(); 4];
        for d in dirs.iter_mut() {
            let v = loop {
                let v = rng.normal3(&Vector3::repeat(1.0));
                if v.norm() > 1e-6 {
                    break v;
                }
            };
            *d = v / v.norm();
        }
        let phase = Vector4::from_fn(|_, _| 2.0 * core::f64::consts::PI * rng.uniform());
        let mut amp = dirs;
        for j in 0..3 {
            let ms: f64 = dirs.iter().map(|d| 0.5 * d[j] * d[j]).sum();
            let scale = if ms > 0.0 { rms / ms.sqrt() } else { 0.0 };
            for a in amp.iter_mut() {
                a[j] *= scale;
            }
        }
        (amp, phase)
    }

    /// The vibration `(gyro [rad/s], accel [m/s²])` at true rotor angles `angle_rad` and
    /// speeds `omega_rad_s`.
    pub fn at(
        &self,
        angle_rad: &Vector4<f64>,
        omega_rad_s: &Vector4<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let mut g = Vector3::zeros();
        let mut a = Vector3::zeros();
        for i in 0..4 {
            // Imbalance force ∝ ω², then the IMU's internal low-pass at the rotor frequency ω.
            let r2 = (omega_rad_s[i] * self.inv_omega_lowpass).powi(2);
            let s =
                omega_rad_s[i] * omega_rad_s[i] * self.inv_omega_hover_sq / (1.0 + r2 * r2).sqrt();
            a += self.accel_amp[i] * (s * (angle_rad[i] + self.accel_phase[i]).sin());
            g += self.gyro_amp[i] * (s * (angle_rad[i] + self.gyro_phase[i]).sin());
        }
        (g, a)
    }
}
