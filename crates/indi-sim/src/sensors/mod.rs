//! Sensors, each at its own rate with sample-and-hold to the controller: IMU
//! ([`imu`]), motion capture ([`mocap`]), motor encoders ([`encoder`]). All noise is seeded
//! from one master seed split per source ([`crate::rng`]). Each sensor's samples reach the
//! flight computer through a [`delay::DelayLine`] (mocap latency and jitter, IMU filter and
//! transport delay, encoder read-out skew); [`crate::timing`] gives the mean delay of each path.
//! [`crate::suite::SensorSuite`] puts them together for one flight.
pub mod clock;
pub mod delay;
pub mod encoder;
pub mod imu;
pub mod mocap;

pub use delay::DelayLine;
pub use encoder::{EncoderOptions, Encoders};
pub use imu::{discrete_sigma, Imu, ImuOptions, ImuSample, Vibration};
pub use mocap::{Mocap, MocapOptions, MocapSample};
