//! Wind: a constant mean plus gusts, each axis a first-order Gauss–Markov
//! (Ornstein–Uhlenbeck) process — the first-order, Dryden-like spectrum
//! `Φ(f) ∝ σ² T / (1 + (2π f T)²)` with intensity σ and correlation time T:
//!
//! `dg = −g/T dt + σ √(2/T) dW`, discretised exactly per plant step:
//! `g[k+1] = a g[k] + σ √(1 − a²) n[k]`, `a = e^{−Δt/T}`, n ~ N(0, 1), g\[0\] ~ N(0, σ²).
//!
//! The wind is held constant within a plant step (RK4 stages see the same value).
//!
//! Defaults: a gentle indoor draught (air handling / fans of a flight hall): mean
//! (0.8, −0.5, 0) m/s, gust σ = (0.3, 0.3, 0.15) m/s, T = 2 s.
use nalgebra::Vector3;

use crate::error::{finite_all, non_negative_all, positive, SimError};
use crate::rng::{NoiseStream, Source};

/// Wind parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindOptions {
    /// Mean wind velocity, inertial frame (z down) \[m/s\].
    pub mean_m_s: Vector3<f64>,
    /// Gust intensity σ per inertial axis \[m/s\].
    pub gust_sigma_m_s: Vector3<f64>,
    /// Gust correlation time T \[s\].
    pub gust_correlation_time_s: f64,
}

impl Default for WindOptions {
    fn default() -> Self {
        WindOptions {
            mean_m_s: Vector3::new(0.8, -0.5, 0.0),
            gust_sigma_m_s: Vector3::new(0.3, 0.3, 0.15),
            gust_correlation_time_s: 2.0,
        }
    }
}

impl WindOptions {
    /// Mean finite, σ ≥ 0, T > 0.
    pub fn validate(&self) -> Result<(), SimError> {
        finite_all("wind.mean_m_s", self.mean_m_s.as_slice())?;
        non_negative_all("wind.gust_sigma_m_s", self.gust_sigma_m_s.as_slice())?;
        positive("wind.gust_correlation_time_s", self.gust_correlation_time_s)?;
        Ok(())
    }
}

/// Wind state of one flight.
#[derive(Debug, Clone)]
pub struct Wind {
    mean_m_s: Vector3<f64>,
    sigma_m_s: Vector3<f64>,
    a: f64,
    b: f64,
    gust_m_s: Vector3<f64>,
    rng: NoiseStream,
}

impl Wind {
    /// Wind for a flight with plant step `dt_s`; `mean_on`/`gusts_on` switch the two parts.
    pub fn new(
        o: &WindOptions,
        mean_on: bool,
        gusts_on: bool,
        dt_s: f64,
        seed: u64,
    ) -> Result<Self, SimError> {
        o.validate()?;
        let mut rng = NoiseStream::new(seed, Source::Gusts);
        let sigma = if gusts_on {
            o.gust_sigma_m_s
        } else {
            Vector3::zeros()
        };
        let a = (-dt_s / o.gust_correlation_time_s).exp();
        let gust = rng.normal3(&sigma);
        Ok(Wind {
            mean_m_s: if mean_on {
                o.mean_m_s
            } else {
                Vector3::zeros()
            },
            sigma_m_s: sigma,
            a,
            b: (1.0 - a * a).max(0.0).sqrt(),
            gust_m_s: gust,
            rng,
        })
    }

    /// Current wind velocity, inertial \[m/s\].
    #[inline]
    pub fn velocity_m_s(&self) -> Vector3<f64> {
        self.mean_m_s + self.gust_m_s
    }

    /// Advances the gust process by one plant step.
    #[inline]
    pub fn advance(&mut self) {
        if self.sigma_m_s == Vector3::zeros() {
            return;
        }
        let n = self.rng.normal3(&self.sigma_m_s);
        self.gust_m_s = self.gust_m_s * self.a + n * self.b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gust_statistics_match_sigma_and_correlation() {
        let o = WindOptions::default();
        let dt = 0.01;
        let mut w = Wind::new(&o, false, true, dt, 3).unwrap();
        let n = 400_000; // 4000 s = 2000 correlation times
        let (mut s2, mut lag) = (0.0, 0.0);
        let k = (o.gust_correlation_time_s / dt) as usize;
        let mut hist = vec![0.0; n];
        for h in hist.iter_mut() {
            w.advance();
            *h = w.velocity_m_s().x;
            s2 += *h * *h;
        }
        for i in 0..n - k {
            lag += hist[i] * hist[i + k];
        }
        let var = s2 / n as f64;
        let rho = lag / (n - k) as f64 / var;
        assert!((var.sqrt() / 0.3 - 1.0).abs() < 0.08, "{}", var.sqrt());
        assert!((rho - (-1.0f64).exp()).abs() < 0.08, "{rho}");
    }
}
