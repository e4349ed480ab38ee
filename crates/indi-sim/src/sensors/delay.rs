//! A transport delay line shared by the mocap link, the IMU, the encoders and the actuation
//! path: a value pushed with an availability time `t_avail` is released at the first plant
//! instant `t ≥ t_avail` (times quantised to the plant step, as everything in the plant loop).
//!
//! Delivery order is preserved: a value never becomes available before one pushed earlier
//! (its availability time is raised to the previous one's if needed), as on a FIFO link.
//! Storage is a ring buffer allocated once with the capacity the delay needs at the producer's
//! rate, so steady-state operation allocates nothing.
use std::collections::VecDeque;

/// Tolerance on time comparisons \[s\] (well below any plant step), as in [`super::clock`].
const TOL_S: f64 = 1e-9;

/// A FIFO of timestamped values released when their availability time has come.
#[derive(Debug, Clone)]
pub struct DelayLine<S> {
    buffer: VecDeque<(f64, S)>,
    last_avail_s: f64,
}

impl<S: Copy> DelayLine<S> {
    /// A delay line for a producer at `rate_hz` whose delay is at most `max_delay_s`
    /// (only sizes the initial allocation; longer delays still work).
    pub fn new(rate_hz: f64, max_delay_s: f64) -> Self {
        let cap = (max_delay_s.max(0.0) * rate_hz).ceil().min(1.0e6) as usize + 4;
        DelayLine {
            buffer: VecDeque::with_capacity(cap),
            last_avail_s: f64::NEG_INFINITY,
        }
    }

    /// Queues `value`, available from `t_avail_s` on (or from the availability time of the
    /// previous value, if that is later). Returns the availability time used.
    pub fn push(&mut self, t_avail_s: f64, value: S) -> f64 {
        let t = t_avail_s.max(self.last_avail_s);
        self.last_avail_s = t;
        self.buffer.push_back((t, value));
        t
    }

    /// The newest value available at `t_s`, if any became available since the last call
    /// (older available values are dropped: they were superseded within one plant step).
    pub fn pop_due(&mut self, t_s: f64) -> Option<S> {
        let mut out = None;
        while let Some(&(t_avail, v)) = self.buffer.front() {
            if t_avail <= t_s + TOL_S {
                out = Some(v);
                self.buffer.pop_front();
            } else {
                break;
            }
        }
        out
    }

    /// Number of values in flight.
    pub fn len(&self) -> usize {
        self.buffer.len()
    }

    /// `true` if nothing is in flight.
    pub fn is_empty(&self) -> bool {
        self.buffer.is_empty()
    }
}

/// The effective delay of a fixed delay `delay_s` from a producer at plant instants: the value
/// arrives at the first plant instant at or after `t + delay_s`, i.e. after
/// `⌈delay_s / dt⌉ · dt` \[s\].
pub fn quantised_delay_s(delay_s: f64, dt_s: f64) -> f64 {
    if delay_s <= 0.0 {
        0.0
    } else {
        (delay_s / dt_s - TOL_S / dt_s).ceil().max(0.0) * dt_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn releases_at_the_first_instant_at_or_after_the_availability_time() {
        let mut d = DelayLine::new(100.0, 0.01);
        d.push(0.0025, 1);
        assert_eq!(d.pop_due(0.002), None);
        assert_eq!(d.pop_due(0.003), Some(1));
        assert_eq!(d.pop_due(0.004), None);
        d.push(0.005, 2);
        d.push(0.004, 3); // raised to 0.005: order preserved
        assert_eq!(d.pop_due(0.005), Some(3));
        assert!(d.is_empty());
        assert_eq!(quantised_delay_s(0.0025, 0.001), 0.003);
        assert_eq!(quantised_delay_s(0.002, 0.001), 0.002);
        assert_eq!(quantised_delay_s(0.0, 0.001), 0.0);
    }
}
