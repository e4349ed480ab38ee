//! Sensors, each at its own rate with sample-and-hold to the controller: IMU
//! ([`imu`]), motion capture ([`mocap`]), motor encoders ([`encoder`]). All noise is seeded
//! from one master seed split per source ([`crate::rng`]).
pub mod clock;
pub mod encoder;
pub mod imu;
pub mod mocap;

use indi_core::Measurement;

pub use encoder::{EncoderOptions, Encoders};
pub use imu::{discrete_sigma, Imu, ImuOptions, ImuSample};
pub use mocap::{Mocap, MocapOptions, MocapSample};

use crate::error::SimError;
use crate::options::PlantOptions;
use crate::plant::Plant;
use crate::rng::{NoiseStream, Source};

/// The sensor suite of one flight.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    imu: Imu,
    /// The IMU's options, for its dropout window.
    imu_options: ImuOptions,
    mocap: Mocap,
    encoders: Encoders,
}

impl SensorSuite {
    /// Sensors on `plant` (at t = 0), configured by `o`, seeded by `seed`; every sensor takes
    /// its first sample now.
    pub fn new(o: &PlantOptions, seed: u64, plant: &Plant) -> Result<Self, SimError> {
        let x = plant.state();
        let imu = Imu::new(&o.imu, o.imu_rate_hz, o.sensor_noise, o.sensor_biases, seed)?;
        let mocap = Mocap::new(
            &o.mocap,
            o.mocap_rate_hz,
            o.sensor_noise,
            o.mocap_latency,
            seed,
            x,
        )?;
        let encoders = Encoders::new(
            &o.encoder,
            o.encoder_rate_hz,
            o.encoder_quantisation,
            o.sensor_noise,
            seed,
            &x.motor_speed_rad_s,
            &x.rotor_angle_rad,
        )?;
        let mut s = SensorSuite {
            imu,
            imu_options: o.imu,
            mocap,
            encoders,
        };
        s.update(plant);
        Ok(s)
    }

    /// Random initial rotor angles in [0, 2π) (where the encoder strips are at t = 0).
    pub fn initial_rotor_angles(seed: u64) -> nalgebra::Vector4<f64> {
        let mut r = NoiseStream::new(seed, Source::RotorPhase);
        nalgebra::Vector4::from_fn(|_, _| 2.0 * core::f64::consts::PI * r.uniform())
    }

    /// Called after every plant step: each due sensor samples the true state.
    pub fn update(&mut self, plant: &Plant) {
        let t = plant.time_s();
        let x = plant.state();
        if self.imu.due(t) && !self.imu_options.in_dropout(t) {
            self.imu
                .sample(&x.body_rate_rad_s, &plant.specific_force_body_m_s2());
        }
        self.mocap.update(t, x);
        self.encoders
            .update(t, &x.rotor_angle_rad, &x.motor_speed_rad_s);
    }

    /// The measurement the controller sees now (latest held sample of every sensor).
    pub fn measurement(&self) -> Measurement<f64> {
        let m = self.mocap.current();
        let i = self.imu.last();
        Measurement {
            position_m: m.position_m,
            velocity_m_s: m.velocity_m_s,
            rotation: m.rotation,
            gyro_rad_s: i.gyro_rad_s,
            accel_m_s2: i.accel_m_s2,
            motor_speeds_rad_s: *self.encoders.reading(),
        }
    }

    /// The IMU (biases, σ).
    pub fn imu(&self) -> &Imu {
        &self.imu
    }
}
