//! [`PlantOptions`]: everything about the simulated world that is not the vehicle's rigid body
//! (that is [`crate::PlantParams`] / [`crate::Perturbation`]): rates, which effects are on,
//! and their coefficients.
//!
//! `PlantOptions::default()` is the realistic plant: every effect on with the documented
//! defaults of each module. [`PlantOptions::ideal`] switches every effect off: the plant then is
//! exactly the paper's model, eqs. (1)–(7), with first-order motors, an ESC equal to the
//! controller's polynomial, a constant battery, no aerodynamics, and perfect sensors (still at
//! their own rates, sample-and-hold).
//!
//! ## Hardware timing
//! The realistic plant has the timing of real hardware; [`PlantOptions::ideal`] has none of it
//! (every delay 0, no vibration, symmetric constant-τ motors, idealised mocap velocity):
//!
//! | field | default | source |
//! |---|---|---|
//! | `mocap.latency_s` | 18 ms | Tal & Karaman, IEEE TCST 29(3) 2021, Sec. V-A (OptiTrack, 360 Hz, "average latency of 18 ms") |
//! | `mocap.latency_jitter_s` | 1 ms σ, truncated ±3σ | assumption for a networked mocap link |
//! | `mocap_velocity_from_positions` | on | a tracker differentiates its own positions ([`crate::sensors::mocap`]) |
//! | `mocap.velocity_cutoff_hz` | 30 Hz | the paper's IMU/motor filter cut-off (CDC 2018, Sec. IV-A) |
//! | `mocap.velocity_noise_m_s` | 0 | extra white noise, optional |
//! | `imu.delay_s` | 2 ms | DLPF group delay √2/ω_c of a ≈ 100 Hz second-order filter = 2.25 ms (BMI088 / ICM-42688 class) |
//! | `imu.vibration_accel_m_s2` | 2.0 m/s² RMS per axis at hover | assumption; ≈ 1/15 of ArduPilot's 30 m/s² "acceptable" VIBE bound on raw samples |
//! | `imu.vibration_gyro_rad_s` | 0.05 rad/s RMS per axis at hover | assumption |
//! | `encoder.delay_s` | 0.5 ms | assumption: encoder read-out skew / bus transport relative to the IMU |
//! | `actuator_delay_s` | 1 ms | assumption: ≈ 0.5 ms computation + half of a ≈ 1 kHz ESC update period |
//! | `motor_spin_down_ratio` | 1.3 | assumption: τ_down/τ_up of an ESC without active braking (spin-down is load-driven) |
//! | `motor_tau_speed_exponent` | 0.5 | physical reasoning, see [`crate::dynamics`] |
//!
//! [`crate::timing::nominal_timing`] gives the mean delay of each signal path for the
//! controller's calibration.
use nalgebra::Vector3;

use crate::aero::AeroOptions;
use crate::battery::BatteryOptions;
use crate::disturbance::Disturbance;
use crate::error::{non_negative, positive, SimError};
use crate::esc::EscOptions;
use crate::fault::RotorFault;
use crate::feasibility::FeasibilityLimits;
// From the sensor files themselves, not `sensors/mod.rs` (which reads `PlantOptions` to build
// the suite): no import circle options -> sensors -> options.
use crate::sensors::encoder::EncoderOptions;
use crate::sensors::imu::ImuOptions;
use crate::sensors::mocap::MocapOptions;
use crate::wind::WindOptions;

/// Options of the simulated plant and its sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantOptions {
    /// Gravity of the simulated world g \[m/s²\] (9.80665).
    pub gravity_m_s2: f64,
    /// RK4 integration rate \[Hz\] (1000); an integer multiple of the controller rate. A rate
    /// below the controller's is raised to the controller rate (one plant step per control
    /// period, [`PlantOptions::at_controller_rate`]): a 2 kHz controller gets a 0.5 ms step.
    pub plant_rate_hz: f64,
    /// IMU rate \[Hz\] (100, paper Sec. IV-A).
    pub imu_rate_hz: f64,
    /// Motion-capture rate \[Hz\] (360, paper).
    pub mocap_rate_hz: f64,
    /// Motor-encoder rate \[Hz\] (400, paper).
    pub encoder_rate_hz: f64,
    /// Controller rate \[Hz\]. `None` (default): the controller's own `ControllerConfig::rate_hz`
    /// (500 Hz in the paper). `Some(r)` must equal it (a check against silent mismatch).
    pub controller_rate_hz: Option<f64>,

    /// Rotor drag linear in body airspeed (Faessler et al. 2018).
    pub rotor_drag: bool,
    /// Quadratic body drag.
    pub body_drag: bool,
    /// Rotational aerodynamic damping moment.
    pub aero_moment: bool,
    /// Rotor gyroscopic moment −Ω × h_r (not in the paper's eq. (4)).
    pub rotor_gyroscopic: bool,
    /// Constant (mean) wind.
    pub constant_wind: bool,
    /// Wind gusts (Ornstein–Uhlenbeck per axis).
    pub gusts: bool,
    /// Battery voltage sag (else the battery stays at the ESC's nominal voltage).
    pub battery_sag: bool,
    /// True ESC polynomial differs from the controller's p (else they are equal).
    pub esc_mismatch: bool,
    /// White noise on every sensor (IMU, mocap, encoder timing).
    pub sensor_noise: bool,
    /// Constant IMU biases.
    pub sensor_biases: bool,
    /// Mocap latency.
    pub mocap_latency: bool,
    /// Encoder period measurement and timer quantisation (else ideal instantaneous speed).
    pub encoder_quantisation: bool,
    /// Mocap velocity derived by the tracker from its own noisy position samples (backward
    /// difference + 30 Hz Butterworth, [`crate::sensors::mocap`]); else the true velocity at
    /// the sample instant plus white noise. Default on; `ideal()`: off.
    pub mocap_velocity_from_positions: bool,
    /// Actuation delay \[s\] (0.001; 0 to 1 s): the PWM computed at controller step t_k reaches the ESC at
    /// the first plant instant ≥ t_k + delay (resolution: the plant step; before the first
    /// command arrives the ESC holds the initial speeds). ≈ 0.5 ms of computation plus half of
    /// a ≈ 1 kHz ESC update period (an assumption). `ideal()`: 0.
    pub actuator_delay_s: f64,
    /// Motor spin-down/spin-up time-constant ratio r = τ_down/τ_up (1.3, assumption:
    /// ESCs without active braking decelerate only by the propeller load). The mean of τ_up and
    /// τ_down is τ_m ([`crate::dynamics`]). `ideal()`: 1.
    pub motor_spin_down_ratio: f64,
    /// Exponent e of the speed dependence τ ∝ (ω_hover/ω)^e of the motor time constant (0.5;
    /// 0 to 2; [`crate::dynamics`]). `ideal()`: 0 (constant τ_m).
    pub motor_tau_speed_exponent: f64,

    /// Aerodynamic coefficients (and the optional drag plate).
    pub aero: AeroOptions,
    /// Wind mean and gust parameters.
    pub wind: WindOptions,
    /// Battery and power train.
    pub battery: BatteryOptions,
    /// True ESC map.
    pub esc: EscOptions,
    /// IMU noise and biases.
    pub imu: ImuOptions,
    /// Motion-capture noise and latency.
    pub mocap: MocapOptions,
    /// Encoder resolution and jitter.
    pub encoder: EncoderOptions,
    /// Scheduled force/moment steps (rope pulls); empty by default.
    pub disturbances: Vec<Disturbance>,
    /// Propeller damage ([`crate::RotorFault`]); empty by default.
    pub rotor_faults: Vec<RotorFault>,
    /// Limits of the feasibility check before flight.
    pub feasibility: FeasibilityLimits,
    /// Stop the flight (as [`SimError::Diverged`]) when the position error exceeds this \[m\] (5 m).
    pub abort_position_error_m: f64,
    /// Start this far from the reference state at t = 0 \[m\] (default 0: on the reference).
    pub initial_position_offset_m: Vector3<f64>,
    /// Start with the heading turned by this much about the inertial z axis \[rad\] (default 0).
    pub initial_yaw_offset_rad: f64,
}

impl Default for PlantOptions {
    /// The realistic plant: everything on.
    fn default() -> Self {
        PlantOptions {
            gravity_m_s2: indi_core::STANDARD_GRAVITY_M_S2,
            plant_rate_hz: 1000.0,
            imu_rate_hz: 100.0,
            mocap_rate_hz: 360.0,
            encoder_rate_hz: 400.0,
            controller_rate_hz: None,
            rotor_drag: true,
            body_drag: true,
            aero_moment: true,
            rotor_gyroscopic: true,
            constant_wind: true,
            gusts: true,
            battery_sag: true,
            esc_mismatch: true,
            sensor_noise: true,
            sensor_biases: true,
            mocap_latency: true,
            encoder_quantisation: true,
            mocap_velocity_from_positions: true,
            actuator_delay_s: 0.001,
            motor_spin_down_ratio: 1.3,
            motor_tau_speed_exponent: 0.5,
            aero: AeroOptions::default(),
            wind: WindOptions::default(),
            battery: BatteryOptions::default(),
            esc: EscOptions::default(),
            imu: ImuOptions::default(),
            mocap: MocapOptions::default(),
            encoder: EncoderOptions::default(),
            disturbances: Vec::new(),
            rotor_faults: Vec::new(),
            feasibility: FeasibilityLimits::default(),
            abort_position_error_m: 5.0,
            initial_position_offset_m: Vector3::zeros(),
            initial_yaw_offset_rad: 0.0,
        }
    }
}

impl PlantOptions {
    /// The realistic plant (same as `default()`).
    pub fn realistic() -> Self {
        Self::default()
    }

    /// Every effect off (see the module documentation); rates as in `default()`.
    pub fn ideal() -> Self {
        let d = Self::default();
        PlantOptions {
            rotor_drag: false,
            body_drag: false,
            aero_moment: false,
            rotor_gyroscopic: false,
            constant_wind: false,
            gusts: false,
            battery_sag: false,
            esc_mismatch: false,
            sensor_noise: false,
            sensor_biases: false,
            mocap_latency: false,
            encoder_quantisation: false,
            mocap_velocity_from_positions: false,
            actuator_delay_s: 0.0,
            motor_spin_down_ratio: 1.0,
            motor_tau_speed_exponent: 0.0,
            imu: ImuOptions {
                delay_s: 0.0,
                vibration_accel_m_s2: 0.0,
                vibration_gyro_rad_s: 0.0,
                ..d.imu
            },
            mocap: MocapOptions {
                latency_jitter_s: 0.0,
                ..d.mocap
            },
            encoder: EncoderOptions {
                delay_s: 0.0,
                ..d.encoder
            },
            aero: AeroOptions {
                drag_plate_cd_a_m2: 0.0,
                ..d.aero
            },
            disturbances: Vec::new(),
            rotor_faults: Vec::new(),
            ..d
        }
    }

    /// These options as flown with a controller at `controller_rate_hz`: `plant_rate_hz` raised
    /// to the controller rate if it is lower (the plant must step at least once per control
    /// period, and the plant instants must include the controller instants), otherwise
    /// unchanged, so that every rate that divides 1 kHz flies exactly as before. A non-finite or
    /// non-positive controller rate leaves the options unchanged (the flight reports it).
    pub fn at_controller_rate(&self, controller_rate_hz: f64) -> PlantOptions {
        let mut o = self.clone();
        if controller_rate_hz.is_finite() && controller_rate_hz > o.plant_rate_hz {
            o.plant_rate_hz = controller_rate_hz;
        }
        o
    }

    /// Validates every rate and coefficient. Sensor rates may not exceed the plant rate.
    /// (The plant/controller ratio is checked by [`crate::Scenario::simulate`], which knows the controller.)
    pub fn validate(&self) -> Result<(), SimError> {
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive("plant_rate_hz", self.plant_rate_hz)?;
        positive("abort_position_error_m", self.abort_position_error_m)?;
        for (name, x) in [
            (
                "initial_position_offset_m",
                self.initial_position_offset_m.x,
            ),
            (
                "initial_position_offset_m",
                self.initial_position_offset_m.y,
            ),
            (
                "initial_position_offset_m",
                self.initial_position_offset_m.z,
            ),
            ("initial_yaw_offset_rad", self.initial_yaw_offset_rad),
        ] {
            crate::error::finite(name, x)?;
        }
        for (name, r) in [
            ("plant_rate_hz/imu_rate_hz", self.imu_rate_hz),
            ("plant_rate_hz/mocap_rate_hz", self.mocap_rate_hz),
            ("plant_rate_hz/encoder_rate_hz", self.encoder_rate_hz),
        ] {
            positive(name, r)?;
            if r > self.plant_rate_hz * (1.0 + 1e-12) {
                return Err(SimError::RateMismatch {
                    name,
                    fast_hz: self.plant_rate_hz,
                    slow_hz: r,
                });
            }
        }
        if let Some(r) = self.controller_rate_hz {
            positive("controller_rate_hz", r)?;
        }
        non_negative("actuator_delay_s", self.actuator_delay_s)?;
        if self.actuator_delay_s > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "actuator_delay_s",
                value: self.actuator_delay_s,
            });
        }
        positive("motor_spin_down_ratio", self.motor_spin_down_ratio)?;
        non_negative("motor_tau_speed_exponent", self.motor_tau_speed_exponent)?;
        if self.motor_tau_speed_exponent > 2.0 {
            return Err(SimError::InvalidArgument {
                name: "motor_tau_speed_exponent",
                value: self.motor_tau_speed_exponent,
            });
        }
        self.aero.validate()?;
        self.wind.validate()?;
        self.battery.validate()?;
        positive("esc.nominal_voltage_v", self.esc.nominal_voltage_v)?;
        self.imu.validate()?;
        self.mocap.validate()?;
        self.encoder.validate()?;
        for d in &self.disturbances {
            d.validate()?;
        }
        for f in &self.rotor_faults {
            f.validate()?;
        }
        self.feasibility.validate()?;
        Ok(())
    }
}
