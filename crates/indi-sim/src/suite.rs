//! The sensor suite of one flight: the [`crate::sensors`] configured by the plant options,
//! sampling the plant.
use indi_core::Measurement;

use crate::error::SimError;
use crate::options::PlantOptions;
use crate::plant::Plant;
use crate::rng::{NoiseStream, Source};
use crate::sensors::{Encoders, Imu, ImuOptions, Mocap, Vibration};

/// The sensor suite of one flight.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    imu: Imu,
    /// The IMU's options, for its dropout window.
    imu_options: ImuOptions,
    mocap: Mocap,
    encoders: Encoders,
    vibration: Option<Vibration>,
    t_s: f64,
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
            o.mocap_velocity_from_positions,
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
        let vibration = Vibration::new(
            o.imu.vibration_accel_m_s2,
            o.imu.vibration_gyro_rad_s,
            plant.hover_speed_rad_s(),
            o.imu.lowpass_hz,
            seed,
        );
        let mut s = SensorSuite {
            imu,
            imu_options: o.imu,
            mocap,
            encoders,
            vibration,
            t_s: plant.time_s(),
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
            let vib = self
                .vibration
                .as_ref()
                .map(|v| v.at(&x.rotor_angle_rad, &x.motor_speed_rad_s));
            self.imu.sample_at(
                t,
                &x.body_rate_rad_s,
                &plant.specific_force_body_m_s2(),
                vib,
            );
        }
        self.imu.deliver(t);
        self.mocap.update(t, x);
        self.t_s = t;
        self.encoders
            .update(t, &x.rotor_angle_rad, &x.motor_speed_rad_s);
    }

    /// The measurement the controller sees now, at the time of the last [`SensorSuite::update`]
    /// (latest delivered sample of every sensor; `mocap_age_s` = time since the mocap sample in
    /// use arrived, [`Mocap::age_s`]).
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
            mocap_age_s: self.mocap.age_s(self.t_s),
        }
    }

    /// The IMU (biases, σ).
    pub fn imu(&self) -> &Imu {
        &self.imu
    }

    /// The motion-capture system (latency, velocity lag).
    pub fn mocap(&self) -> &Mocap {
        &self.mocap
    }

    /// The rotor-harmonic vibration in use (`None`: off).
    pub fn vibration(&self) -> Option<&Vibration> {
        self.vibration.as_ref()
    }
}
