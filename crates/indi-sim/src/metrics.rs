//! The rows of Table II, computed from a flight log.
//!
//! Time window: the whole flight, every controller step t_k = k / f_c, k = 0 .. N−1 (with the
//! flight started on the reference state at t = 0, see [`crate::simulate`]), equally weighted.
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
//!
//! The yaw error above is a difference of ZYX Euler yaws, meaningless when the vehicle
//! pitches through 90° (inverted flight, [`crate::maneuvers`]). The **heading error** is
//! defined for any attitude, by the swing–twist decomposition
//! ([`crate::math::swing_twist_yaw_error`]):
//! * reference attitude `R_ref = R_N(b_ref) R_z(ψ_ref)` (north Hopf chart) when b_ref₃ ≥ 0,
//!   `R_S(b_ref) R_z(ψ_ref)` (south chart) beyond 90° of tilt ([`crate::math::hopf_attitude`]),
//!   with `b_ref = −(a_ref − g i_z)/‖a_ref − g i_z‖` the reference thrust axis;
//! * the minimal rotation taking R_ref's body z onto the true one is applied to R_ref; the
//!   heading error is the angle of the remaining rotation about body z, wrapped to (−180°, 180°];
//! * it is **undefined** when the tilt error ∠(b_ref, b) exceeds 90°: such rows are left out
//!   of its RMS and max and counted in [`Metrics::heading_undefined_steps`].
//!
//! For level reference and vehicle it equals the Euler yaw error. Tilted, ψ_ref read as the
//! Hopf chart's heading is not the ZYX yaw: under the Euler law, which tracks the ZYX yaw, the
//! heading error includes that chart difference (Lissajous k = 1.125, realistic plant, 8 s:
//! RMS 8.9° against a 0.6° Euler yaw error). It measures a law that defines heading on the
//! same charts. The two charts with the same ψ differ by a turn about b:
//! `R_N(b) R_z(ψ) = R_S(b) R_z(ψ − 2 atan2(b₂, b₁))` — none for b₂ = 0 (a loop in the x–z
//! plane), a half turn for b₁ = 0 (a barrel roll along x) — so with a constant ψ_ref the
//! reference heading jumps where the chart switches (b₃ = 0) unless the law carries ψ across
//! the switch by that angle; the chart and ψ convention here must be the law's. The Table II yaw rows keep the Euler definition; the heading
//! error is reported beside them.
use crate::math::{hopf_attitude, rotation_of_quaternion, swing_twist_yaw_error, wrap_pi};
use nalgebra::{Quaternion, Vector3};

/// Table II: tracking errors and flight envelope.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// RMS position error \[m\].
    pub rms_pos_err_m: f64,
    /// Max position error \[m\].
    pub max_pos_err_m: f64,
    /// RMS yaw error \[deg\].
    pub rms_yaw_err_deg: f64,
    /// Max |yaw error| \[deg\].
    pub max_yaw_err_deg: f64,
    /// RMS speed \[m/s\].
    pub rms_speed_m_s: f64,
    /// Max speed \[m/s\].
    pub max_speed_m_s: f64,
    /// RMS ‖a − g i_z‖ \[m/s²\].
    pub rms_thrust_acc_m_s2: f64,
    /// Max ‖a − g i_z‖ \[m/s²\].
    pub max_thrust_acc_m_s2: f64,
    /// RMS heading error (swing–twist, module docs) over the rows where it is defined \[deg\].
    pub rms_heading_err_deg: f64,
    /// Max |heading error| \[deg\].
    pub max_heading_err_deg: f64,
    /// Rows left out of the heading error (tilt error above 90°).
    pub heading_undefined_steps: usize,
}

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

/// The heading error (module docs) of the true attitude `quaternion_wxyz` \[w, x, y, z\]
/// against the reference acceleration \[m/s²\] and yaw \[rad\] under gravity `gravity_m_s2`
/// \[rad\], in (−π, π]; `None` when the tilt error exceeds 90°.
pub fn heading_error_rad(
    ref_acceleration_m_s2: &[f64; 3],
    ref_yaw_rad: f64,
    quaternion_wxyz: &[f64; 4],
    gravity_m_s2: f64,
) -> Option<f64> {
    let a = ref_acceleration_m_s2;
    let t = Vector3::new(a[0], a[1], a[2] - gravity_m_s2);
    let n = t.norm();
    let b_ref = if n > 1e-9 { -t / n } else { Vector3::z() };
    let q = quaternion_wxyz;
    let r = rotation_of_quaternion(&Quaternion::new(q[0], q[1], q[2], q[3]));
    swing_twist_yaw_error(&hopf_attitude(&b_ref, ref_yaw_rad), &r)
}

/// The Table II metrics accumulated row by row, without a log: what
/// [`crate::simulate_metrics`] keeps instead of a [`crate::Flight`]. Pushing the rows of a log
/// in order gives bit for bit [`Metrics::of_flight`] of that log (that function is this
/// accumulator run over the log's columns).
#[derive(Debug, Clone, Copy, Default)]
pub struct MetricsAccumulator {
    gravity_m_s2: f64,
    pos: Acc,
    yaw: Acc,
    speed: Acc,
    thrust_acc: Acc,
    heading: Acc,
    heading_undefined: usize,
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

    /// The heading error of one row (module docs): reference acceleration \[m/s²\] and yaw
    /// \[rad\], true attitude quaternion \[w, x, y, z\].
    pub fn push_heading(
        &mut self,
        ref_acceleration_m_s2: &[f64; 3],
        ref_yaw_rad: f64,
        quaternion_wxyz: &[f64; 4],
    ) {
        let e = heading_error_rad(
            ref_acceleration_m_s2,
            ref_yaw_rad,
            quaternion_wxyz,
            self.gravity_m_s2,
        );
        match e {
            Some(e) => self.heading.push(e.to_degrees()),
            None => self.heading_undefined += 1,
        }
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
            rms_heading_err_deg: self.heading.rms(),
            max_heading_err_deg: self.heading.max,
            heading_undefined_steps: self.heading_undefined,
        }
    }
}

impl Metrics {
    /// Metrics of time-aligned columns: rows `0 .. n` with n the length of the shortest column
    /// (without attitudes: the heading fields stay zero; [`Metrics::of_flight`] fills them).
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

    /// Metrics of a flight log under gravity `gravity_m_s2`, heading error included.
    pub fn of_flight(f: &crate::Flight, gravity_m_s2: f64) -> Metrics {
        let mut m = Metrics::compute(
            &f.ref_position_m,
            &f.position_m,
            &f.ref_heading_rad,
            &f.heading_rad,
            &f.velocity_m_s,
            &f.acceleration_m_s2,
            gravity_m_s2,
        );
        let mut acc = MetricsAccumulator::new(gravity_m_s2);
        let rows = f.ref_acceleration_m_s2.iter().zip(&f.ref_yaw_rad);
        for ((a, &psi), q) in rows.zip(&f.quaternion_wxyz) {
            acc.push_heading(a, psi, q);
        }
        let h = acc.metrics();
        m.rms_heading_err_deg = h.rms_heading_err_deg;
        m.max_heading_err_deg = h.max_heading_err_deg;
        m.heading_undefined_steps = h.heading_undefined_steps;
        m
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
    fn heading_error_inverted_and_undefined() {
        let g = 9.81;
        let mut acc = MetricsAccumulator::new(g);
        // Upside down at the top of a loop (a = 2g down: b_ref = −i_z), reference heading 0.3;
        // the vehicle inverted by a roll of π about its x axis after a yaw of 0.3 + 0.1.
        let half = |angle: f64, axis: [f64; 3]| {
            let (s, c) = (0.5 * angle).sin_cos();
            Quaternion::new(c, s * axis[0], s * axis[1], s * axis[2])
        };
        let ref_acc = [0.0, 0.0, 3.0 * g];
        let r_ref = hopf_attitude(&Vector3::new(0.0, 0.0, -1.0), 0.3);
        let q_ref = crate::math::quaternion_of_rotation(&r_ref);
        let q = q_ref * half(0.1, [0.0, 0.0, 1.0]);
        acc.push_heading(&ref_acc, 0.3, &[q.w, q.i, q.j, q.k]);
        // Level vehicle against an inverted reference: undefined, counted.
        acc.push_heading(&ref_acc, 0.3, &[1.0, 0.0, 0.0, 0.0]);
        let m = acc.metrics();
        assert!(
            (m.max_heading_err_deg - 0.1f64.to_degrees()).abs() < 1e-9,
            "{m:?}"
        );
        assert_eq!(m.heading_undefined_steps, 1);
    }
}
