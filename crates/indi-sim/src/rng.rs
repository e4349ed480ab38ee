//! Seeded random sources. One master seed is split into independent streams, one per noise
//! source, so that switching one effect off does not change the random numbers of the others
//! and a run is bitwise reproducible for a given seed.
//!
//! Each source is a ChaCha8 generator (`rand_chacha`) seeded from the master seed with its own
//! stream number (`set_stream`), sampled through `rand_distr::StandardNormal` and
//! `rand::RngExt::random` (uniform in [0, 1)).
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The noise sources of a simulation, each with its own random stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Source {
    /// Gyroscope white noise.
    GyroNoise = 1,
    /// Accelerometer white noise.
    AccelNoise = 2,
    /// Constant IMU biases (drawn once per run).
    ImuBias = 3,
    /// Motion-capture position noise.
    MocapPosition = 4,
    /// Motion-capture attitude noise.
    MocapAttitude = 5,
    /// Motion-capture velocity noise.
    MocapVelocity = 6,
    /// Encoder edge-timing jitter.
    EncoderJitter = 7,
    /// Wind gusts.
    Gusts = 8,
    /// Initial rotor phases (encoder strip position at t = 0).
    RotorPhase = 9,
    /// Per-sample mocap latency jitter.
    MocapJitter = 10,
    /// Directions and phases of the rotor-harmonic accelerometer vibration (drawn once per run).
    VibrationAccel = 11,
    /// Directions and phases of the rotor-harmonic gyro vibration (drawn once per run).
    VibrationGyro = 12,
    /// Per-seed random vehicle perturbation ([`crate::Perturbation::random`]).
    VehiclePerturbation = 13,
}

/// A seeded Gaussian/uniform generator for one [`Source`].
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rng: ChaCha8Rng,
}

impl NoiseStream {
    /// The stream of `source` under `master_seed`.
    pub fn new(master_seed: u64, source: Source) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(master_seed);
        rng.set_stream(source as u64);
        NoiseStream { rng }
    }

    /// One standard-normal sample N(0, 1).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Three independent N(0, σᵢ²) samples.
    #[inline]
    pub fn normal3(&mut self, sigma: &nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(
            sigma.x * self.normal(),
            sigma.y * self.normal(),
            sigma.z * self.normal(),
        )
    }

    /// One uniform sample in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.rng.random::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = NoiseStream::new(7, Source::GyroNoise);
        let mut b = NoiseStream::new(7, Source::GyroNoise);
        let mut c = NoiseStream::new(7, Source::AccelNoise);
        let mut d = NoiseStream::new(8, Source::GyroNoise);
        let (xa, xb, xc, xd) = (a.normal(), b.normal(), c.normal(), d.normal());
        assert_eq!(xa.to_bits(), xb.to_bits());
        assert_ne!(xa.to_bits(), xc.to_bits());
        assert_ne!(xa.to_bits(), xd.to_bits());
    }
}
