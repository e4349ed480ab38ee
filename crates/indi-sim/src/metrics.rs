//! The rows of Table II, computed from a flight log.
//!
//! Time window: the whole flight, every controller step t_k = k / f_c, k = 0 .. N−1 (with the
//! flight started on the reference state at t = 0, see [`crate::Scenario::simulate`]), equally weighted.
//! All quantities use the **true** plant state, not the sensor readings:
//! * position error ‖x_ref − x‖;
//! * yaw error: reference heading − true heading wrapped to (−180°, 180°], each as the attitude
//!   law defines yaw ([`crate::Flight::ref_heading_rad`], [`crate::Flight::heading_rad`]): ZYX ψ
//!   under the Euler law (as the CDC paper); the Hopf heading on the reference's chart under the
//!   quaternion law, which stays defined while pitching through 90° (it is undefined only within
//!   2.6° of the chart's pole, which the chart hysteresis keeps ≥ 60° from the reference; such a
//!   row counts as 0);
//! * speed ‖v‖;
//! * specific thrust ‖a − g i_z‖ with a the true acceleration (the paper's "acceleration", 19 m/s² = 2 g).
//!
//! RMS is `sqrt(mean(x²))`, max is the largest |x|.
use crate::math::wrap_pi;

/// Calls `$m!` with every row of Table II that [`Metrics`] holds, in order, as `/// doc` lines
/// then the field name (all `f64`): the one list of them. It defines [`Metrics`] and
/// [`METRICS_FIELDS`] here and the Python bindings' metrics dict.
#[macro_export]
macro_rules! metrics_fields {
    ($m:ident) => {
        $m! {
            /// RMS position error \[m\].
            rms_pos_err_m,
            /// Max position error \[m\].
            max_pos_err_m,
            /// RMS yaw error \[deg\].
            rms_yaw_err_deg,
            /// Max |yaw error| \[deg\].
            max_yaw_err_deg,
            /// RMS speed \[m/s\].
            rms_speed_m_s,
            /// Max speed \[m/s\].
            max_speed_m_s,
            /// RMS ‖a − g i_z‖ \[m/s²\].
            rms_thrust_acc_m_s2,
            /// Max ‖a − g i_z‖ \[m/s²\].
            max_thrust_acc_m_s2,
        }
    };
}

macro_rules! define_metrics {
    ($( $(#[$doc:meta])* $name:ident ),* $(,)?) => {
        /// Table II: tracking errors and flight envelope.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Metrics {
            $( $(#[$doc])* pub $name: f64, )*
        }

        /// The names of [`Metrics`]' fields, in order ([`metrics_fields!`]).
        pub const METRICS_FIELDS: &[&str] = &[$(stringify!($name)),*];
    };
}

metrics_fields!(define_metrics);

/// Running RMS and max of |x|.
#[derive(Debug, Default, Clone, Copy)]
struct Acc {
    sum_sq: f64,
    max: f64,
    n: usize,
}

impl Acc {
    fn push(&mut self, x: f64) {
        self.sum_sq += x * x;
        self.max = self.max.max(x.abs());
        self.n += 1;
    }
    fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The Table II metrics accumulated row by row, without a log: what
/// [`crate::Scenario::simulate_metrics`] keeps instead of a [`crate::Flight`]. Pushing the rows of a log
/// in order gives bit for bit [`Metrics::of_flight`] of that log (that function is this
/// accumulator run over the log's columns).
#[derive(Debug, Clone, Copy, Default)]
pub struct MetricsAccumulator {
    gravity_m_s2: f64,
    pos: Acc,
    yaw: Acc,
    speed: Acc,
    thrust_acc: Acc,
}

impl MetricsAccumulator {
    /// No rows yet, under gravity `gravity_m_s2` (for ‖a − g i_z‖).
    pub fn new(gravity_m_s2: f64) -> Self {
        MetricsAccumulator {
            gravity_m_s2,
            ..Default::default()
        }
    }

    /// One row: reference and true position \[m\], reference yaw and true ZYX yaw \[rad\], true
    /// velocity \[m/s\] and acceleration v̇ \[m/s²\].
    pub fn push(
        &mut self,
        ref_position_m: &[f64; 3],
        position_m: &[f64; 3],
        ref_yaw_rad: f64,
        yaw_rad: f64,
        velocity_m_s: &[f64; 3],
        acceleration_m_s2: &[f64; 3],
    ) {
        let (r, x, a) = (ref_position_m, position_m, acceleration_m_s2);
        self.pos
            .push(norm(&[r[0] - x[0], r[1] - x[1], r[2] - x[2]]));
        self.yaw.push(wrap_pi(ref_yaw_rad - yaw_rad).to_degrees());
        self.speed.push(norm(velocity_m_s));
        self.thrust_acc
            .push(norm(&[a[0], a[1], a[2] - self.gravity_m_s2]));
    }

    /// Rows pushed.
    pub fn len(&self) -> usize {
        self.pos.n
    }

    /// `true` before the first row.
    pub fn is_empty(&self) -> bool {
        self.pos.n == 0
    }

    /// The metrics of the rows pushed so far (all zero before the first row).
    pub fn metrics(&self) -> Metrics {
        Metrics {
            rms_pos_err_m: self.pos.rms(),
            max_pos_err_m: self.pos.max,
            rms_yaw_err_deg: self.yaw.rms(),
            max_yaw_err_deg: self.yaw.max,
            rms_speed_m_s: self.speed.rms(),
            max_speed_m_s: self.speed.max,
            rms_thrust_acc_m_s2: self.thrust_acc.rms(),
            max_thrust_acc_m_s2: self.thrust_acc.max,
        }
    }
}

impl Metrics {
    /// Metrics of time-aligned columns: rows `0 .. n` with n the length of the shortest column.
    pub fn compute(
        ref_position_m: &[[f64; 3]],
        position_m: &[[f64; 3]],
        ref_heading_rad: &[f64],
        heading_rad: &[f64],
        velocity_m_s: &[[f64; 3]],
        acceleration_m_s2: &[[f64; 3]],
        gravity_m_s2: f64,
    ) -> Metrics {
        let n = [
            ref_position_m.len(),
            position_m.len(),
            ref_heading_rad.len(),
            heading_rad.len(),
            velocity_m_s.len(),
            acceleration_m_s2.len(),
        ]
        .into_iter()
        .min()
        .unwrap_or(0);
        let mut acc = MetricsAccumulator::new(gravity_m_s2);
        for k in 0..n {
            acc.push(
                &ref_position_m[k],
                &position_m[k],
                ref_heading_rad[k],
                heading_rad[k],
                &velocity_m_s[k],
                &acceleration_m_s2[k],
            );
        }
        acc.metrics()
    }

    /// Metrics of a flight log under gravity `gravity_m_s2`.
    pub fn of_flight(f: &crate::Flight, gravity_m_s2: f64) -> Metrics {
        Metrics::compute(
            &f.ref_position_m,
            &f.position_m,
            &f.ref_heading_rad,
            &f.heading_rad,
            &f.velocity_m_s,
            &f.acceleration_m_s2,
            gravity_m_s2,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_and_max_and_yaw_wrap() {
        let r = [[0.0; 3]; 2];
        let x = [[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]];
        let yr = [179.0_f64.to_radians(), 0.0];
        let e = [-179.0_f64.to_radians(), 0.0];
        let v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let a = [[0.0, 0.0, 9.81], [0.0, 0.0, 9.81]];
        let m = Metrics::compute(&r, &x, &yr, &e, &v, &a, 9.81);
        assert!((m.rms_pos_err_m - (12.5f64).sqrt()).abs() < 1e-12);
        assert_eq!(m.max_pos_err_m, 5.0);
        assert!(
            (m.max_yaw_err_deg - 2.0).abs() < 1e-9,
            "{}",
            m.max_yaw_err_deg
        );
        assert_eq!(m.rms_speed_m_s, 1.0);
        assert_eq!(m.max_thrust_acc_m_s2, 0.0);
    }

    #[test]
    fn the_accumulator_counts_its_rows() {
        let mut acc = MetricsAccumulator::new(9.81);
        assert!(acc.is_empty());
        assert_eq!(acc.len(), 0);
        let z = [0.0; 3];
        acc.push(&z, &[0.1, 0.0, 0.0], 0.0, 0.0, &z, &z);
        assert!(!acc.is_empty() && acc.len() == 1);
    }
}
