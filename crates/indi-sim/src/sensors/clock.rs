//! Sample timing of a sensor running at its own rate inside the plant loop.
//!
//! Sample n is nominally due at `n / rate`. The plant advances in fixed steps, so a sample is
//! taken at the first plant instant at or after its nominal time (timestamps quantised to the
//! plant step, 1 ms by default — the jitter a real, unsynchronised sensor bus shows). Sensor
//! rates above the plant rate are rejected by [`crate::PlantOptions::validate`].

/// Decides, at each plant instant, whether a sensor takes a new sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleClock {
    rate_hz: f64,
    next_index: u64,
}

/// Tolerance on time comparisons \[s\] (well below any plant step).
const TOL_S: f64 = 1e-9;

impl SampleClock {
    /// A clock whose first sample is due at t = 0.
    pub fn new(rate_hz: f64) -> Self {
        SampleClock {
            rate_hz,
            next_index: 0,
        }
    }

    /// `true` if a sample is due at `t_s`; then the clock moves past `t_s`.
    #[inline]
    pub fn due(&mut self, t_s: f64) -> bool {
        if t_s + TOL_S < self.next_index as f64 / self.rate_hz {
            return false;
        }
        while self.next_index as f64 / self.rate_hz <= t_s + TOL_S {
            self.next_index += 1;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_the_right_number_of_samples() {
        let mut c = SampleClock::new(360.0);
        let n = (0..=10_000).filter(|&k| c.due(k as f64 * 1e-3)).count();
        assert_eq!(n, 3601); // samples at 0 .. 10 s inclusive
        let mut c = SampleClock::new(100.0);
        let n = (0..1000).filter(|&k| c.due(k as f64 * 1e-3)).count();
        assert_eq!(n, 100);
    }
}
