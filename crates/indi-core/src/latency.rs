//! Timing of the measurements (not a row of Table I; it feeds every row): latency compensation
//! of the motion-capture sample and time alignment of the INDI signals.
//!
//! ## Latency compensation (Tal & Karaman, IEEE TCST 2021, Sec. V-A)
//! The motion-capture sample that reaches the step was taken `h = mocap_latency_s +
//! mocap_age_s` ago (the calibrated transport latency plus the time since it arrived). The TCST
//! vehicle measured an average latency of 18 ms and corrected it "by propagating motion capture
//! data using integrated IMU measurements"; [`ImuHistory`] does the same with a fixed-size
//! history of the control intervals:
//!
//! * every step pushes one entry for the interval `(t_{k−1}, t_k]`: its length `dt_k`, the raw
//!   gyro and specific force of step k, the gyro-integrated orientation `Q_k = Q_{k−1} ⊗
//!   δq(Ω_k dt_k)` (a free-running relative orientation, re-normalised every step) and the
//!   inertial acceleration `a_k = R̂_k a^b_k + g i_z` at the propagated attitude `R̂_k`;
//! * attitude: `R̂_k = R_m · rot(Q(t_k − h)⁻¹ ⊗ Q_k)`, with `Q(t_k − h)` interpolated inside
//!   its interval (normalised linear interpolation of the two ends);
//! * velocity and position, for piecewise-constant `a_j` over the overlap `o_j` of interval j
//!   with a window: `S_v(w) = Σ a_j o_j` and `S_x(w) = Σ a_j o_j (t_k − mid_j)` over the last w
//!   seconds. With the tracker's velocity lagging its position by `ℓ = mocap_velocity_lag_s`:
//!   `v̂ = v_m + S_v(h + ℓ)`, `x̂ = x_m + (v_m + S_v(h + ℓ) − S_v(h)) h + S_x(h)`.
//!
//! If `h + ℓ` is not finite, negative, or longer than the history holds (at the start of a flight
//! or after a long stall), nothing is propagated: the raw sample is used and
//! `Status::latency_uncompensated` is set. With `h = ℓ = 0` the sample passes through unchanged.
//!
//! ## Time alignment
//! INDI subtracts a filtered measured acceleration from one computed from the filtered motor
//! speeds (eqs. 18, 20, 31, 33). Both go through the same Butterworth (the paper's "identical
//! LPF"), but the raw signals reach the step with different delays (IMU low-pass and
//! sample-and-hold, encoder period averaging). [`DelayLine`] delays the earlier of the two by
//! the difference of the configured mean delays `imu_delay_s − encoder_delay_s` (linear
//! interpolation between samples), so that the increments compare the same instant.
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use crate::{c, Real};

/// Entries of the history kept for the latency compensation (with [`MERGE_SPAN_S`], 256 ms at
/// every rate from 250 Hz to 2 kHz).
pub const HISTORY_LEN: usize = 64;

/// Entries of [`HISTORY_LEN`] kept free for the age since arrival: the configured latency
/// plus velocity lag may span at most `HISTORY_LEN − AGE_MARGIN` entries ([`history_span_s`]).
pub const AGE_MARGIN: usize = 8;

/// Longest span of one history entry made of merged control intervals \[s\]. A step whose
/// interval, added to the newest entry's, stays within this is merged into that entry (its
/// length and end orientation extended, its acceleration the time-weighted mean), so that one
/// entry covers 4 ms: two periods at 500 Hz, four at 1 kHz, eight at 2 kHz (one at 250 Hz).
///
/// Why 4 ms: the step walks the history back over the latency plus velocity lag (≈ 30 ms), and
/// that walk was a fifth of a step on the Cortex-M4F with one entry per 2 ms period; entries of
/// 4 ms halve it (−260 instructions per step at 500 Hz). The price is the attitude at t − h,
/// interpolated linearly inside an entry: it misses the rotation's curvature by α d²/8 (d the
/// entry length), 1.3e-4 rad at α = 63 rad/s², 14× below the tracker's 0.1° noise; position and
/// velocity are unchanged to the µm and 0.1 mm/s (`smooth_motion` tests), and so is Table II.
/// 64 entries then hold 256 ms, enough for the TCST's 18 ms latency, the tracker's ≈ 9 ms
/// velocity lag and the jittered age since arrival at any rate.
pub const MERGE_SPAN_S: f64 = 4.25e-3;

/// The time the configured latency plus velocity lag may span at control rate `rate_hz`:
/// `(HISTORY_LEN − AGE_MARGIN)` entries of `n / rate_hz` each, n the number of control periods
/// whose sum fits into [`MERGE_SPAN_S`] (at least 1, at most 16), as [`ImuHistory::step`] merges
/// them: 224 ms at 250 Hz (n = 1), 500 Hz (n = 2), 1 kHz (n = 4) and 2 kHz (n = 8). Comparisons only
/// (no `floor`), so that a constant rate folds at compile time.
pub fn history_span_s<T: Real>(rate_hz: T) -> T {
    let (merge, dt) = (c::<T>(MERGE_SPAN_S), T::one() / rate_hz);
    let mut n = T::one();
    let mut k = 0;
    while k < 15 && (n + T::one()) * dt <= merge {
        n += T::one();
        k += 1;
    }
    c::<T>((HISTORY_LEN - AGE_MARGIN) as f64) * n / rate_hz
}

/// Samples kept by a [`DelayLine`] (the longest alignment delay is `(DELAY_LEN − 2)` periods).
pub const DELAY_LEN: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Interval<T: Real> {
    /// Length of the interval \[s\].
    dt_s: T,
    /// Gyro-integrated orientation at the end of the interval.
    q: Quaternion<T>,
    /// Inertial acceleration over the interval \[m/s²\].
    accel_m_s2: Vector3<T>,
}

/// The motion-capture sample moved to the present.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Propagated<T: Real> {
    /// x̂ \[m\].
    pub position_m: Vector3<T>,
    /// v̂ \[m/s\].
    pub velocity_m_s: Vector3<T>,
    /// R̂ (orthonormal).
    pub rotation: Matrix3<T>,
    /// The sample could not be propagated (see the module documentation).
    pub uncompensated: bool,
}

/// Small-angle rotation quaternion of the rotation vector `theta` (first order, not normalised:
/// the product it enters is normalised).
#[inline]
fn delta_q<T: Real>(theta: &Vector3<T>) -> Quaternion<T> {
    let h = c::<T>(0.5);
    Quaternion::new(T::one(), theta.x * h, theta.y * h, theta.z * h)
}

/// `q / ‖q‖` with the scalar type's own square root ([`Real::fsqrt`]: the hardware instruction
/// in f32 on Cortex-M).
#[inline]
fn normalized<T: Real>(q: Quaternion<T>) -> Quaternion<T> {
    let n2 = q.w * q.w + q.i * q.i + q.j * q.j + q.k * q.k;
    q / n2.fsqrt()
}

/// Fixed-size history of the control intervals (module documentation).
#[derive(Debug, Clone)]
pub struct ImuHistory<T: Real> {
    buf: [Interval<T>; HISTORY_LEN],
    /// Index of the newest entry.
    head: usize,
    /// Entries filled (≤ HISTORY_LEN).
    len: usize,
    /// Sum of the interval lengths held \[s\].
    span_s: T,
}

impl<T: Real> ImuHistory<T> {
    /// An empty history.
    pub fn new() -> Self {
        let e = Interval {
            dt_s: T::zero(),
            q: Quaternion::identity(),
            accel_m_s2: Vector3::zeros(),
        };
        ImuHistory {
            buf: [e; HISTORY_LEN],
            head: 0,
            len: 0,
            span_s: T::zero(),
        }
    }

    /// Entry `i` steps before the newest (0: newest); `i < len`.
    #[inline]
    fn back(&self, i: usize) -> &Interval<T> {
        &self.buf[(self.head + HISTORY_LEN - i) % HISTORY_LEN]
    }

    /// Pushes the interval that ended now (length `dt_s`, raw gyro and specific force of this
    /// step), propagates the mocap sample `(x_m, v_m, R_m)` of age `age_s` (velocity lagging by
    /// `vel_lag_s` more), and records the inertial acceleration at the propagated attitude.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        dt_s: T,
        gyro_rad_s: &Vector3<T>,
        accel_body_m_s2: &Vector3<T>,
        g_m_s2: T,
        position_m: &Vector3<T>,
        velocity_m_s: &Vector3<T>,
        rotation: &Matrix3<T>,
        age_s: T,
        vel_lag_s: T,
    ) -> Propagated<T> {
        // Push the interval (t_{k−1}, t_k]. The first entry has no predecessor: length 0.
        let dt = if self.len == 0 { T::zero() } else { dt_s };
        let q_prev = if self.len == 0 {
            Quaternion::identity()
        } else {
            self.back(0).q
        };
        let q = q_prev * delta_q(&(gyro_rad_s * dt));
        let q = normalized(q);
        // Merge into the newest entry (never into the oldest, the anchor) while it stays within
        // MERGE_SPAN_S; `merged` keeps that entry's length and acceleration for the mean.
        let newest = *self.back(0);
        let merged = (self.len >= 2 && dt > T::zero() && newest.dt_s + dt <= c::<T>(MERGE_SPAN_S))
            .then_some((newest.dt_s, newest.accel_m_s2));
        if merged.is_some() {
            let e = &mut self.buf[self.head % HISTORY_LEN];
            e.dt_s += dt;
            e.q = q;
        } else {
            if self.len == HISTORY_LEN {
                self.span_s -= self.buf[(self.head + 1) % HISTORY_LEN].dt_s;
            }
            self.head = (self.head + 1) % HISTORY_LEN;
            self.len = (self.len + 1).min(HISTORY_LEN);
            self.buf[self.head % HISTORY_LEN] = Interval {
                dt_s: dt,
                q,
                accel_m_s2: Vector3::zeros(),
            };
        }
        self.span_s += dt;
        // The newest entry's acceleration: this step's, or the time-weighted mean with the
        // intervals merged into it.
        let record = |a: Vector3<T>| match merged {
            Some((d0, a0)) => (a0 * d0 + a * dt) / (d0 + dt),
            None => a,
        };

        let raw = Propagated {
            position_m: *position_m,
            velocity_m_s: *velocity_m_s,
            rotation: *rotation,
            uncompensated: false,
        };
        let total = age_s + vel_lag_s;
        // Comparisons only: a NaN fails each of them, and +∞ (either term) fails the last.
        let ok = age_s >= T::zero() && vel_lag_s >= T::zero() && total <= self.span_s;
        let mut g = Vector3::zeros();
        g[2] = g_m_s2;
        if !ok || !crate::all_finite(rotation) {
            self.buf[self.head % HISTORY_LEN].accel_m_s2 = record(rotation * accel_body_m_s2 + g);
            return Propagated {
                uncompensated: true,
                ..raw
            };
        }
        if total <= T::zero() {
            self.buf[self.head % HISTORY_LEN].accel_m_s2 = record(rotation * accel_body_m_s2 + g);
            return raw;
        }

        // Attitude: Q at t_k − h, inside the interval that contains it.
        let rot = if age_s > T::zero() {
            let mut elapsed = T::zero();
            let mut q_then = self.back(self.len - 1).q;
            let mut idx = self.head % HISTORY_LEN;
            for _ in 0..self.len - 1 {
                let before = (idx + HISTORY_LEN - 1) % HISTORY_LEN;
                let e = &self.buf[idx];
                if elapsed + e.dt_s >= age_s {
                    // Normalised linear interpolation between the ends of the interval.
                    let f = (age_s - elapsed) / e.dt_s;
                    q_then = e.q * (T::one() - f) + self.buf[before].q * f;
                    break;
                }
                elapsed += e.dt_s;
                idx = before;
            }
            let rel = UnitQuaternion::new_unchecked(normalized(q_then.conjugate() * q));
            rotation * rel.to_rotation_matrix().into_inner()
        } else {
            *rotation
        };
        self.buf[self.head % HISTORY_LEN].accel_m_s2 = record(rot * accel_body_m_s2 + g);

        // Velocity and position: S_v(h), S_x(h) over the last h, then S_v over [h, h + ℓ).
        let half = c::<T>(0.5);
        let (mut s_v_h, mut s_x_h, mut s_v_lag) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let mut elapsed = T::zero();
        let mut idx = self.head % HISTORY_LEN;
        let mut left = self.len;
        let step_back = |i: usize| (i + HISTORY_LEN - 1) % HISTORY_LEN;
        while left != 0 && elapsed < age_s {
            let e = &self.buf[idx];
            let end = crate::min_nn(elapsed + e.dt_s, age_s);
            let o = end - elapsed;
            s_v_h += e.accel_m_s2 * o;
            s_x_h += e.accel_m_s2 * (o * (elapsed + end) * half);
            if end < elapsed + e.dt_s {
                // The interval straddles t − h: its older part belongs to the lag window.
                break;
            }
            elapsed = end;
            idx = step_back(idx);
            left -= 1;
        }
        while left != 0 && elapsed < total {
            let e = &self.buf[idx];
            let start = crate::max_nn(elapsed, age_s);
            let end = crate::min_nn(elapsed + e.dt_s, total);
            s_v_lag += e.accel_m_s2 * (end - start);
            elapsed += e.dt_s;
            idx = step_back(idx);
            left -= 1;
        }
        let s_v_hl = s_v_h + s_v_lag;
        let v_then = velocity_m_s + s_v_lag;
        Propagated {
            position_m: position_m + v_then * age_s + s_x_h,
            velocity_m_s: velocity_m_s + s_v_hl,
            rotation: rot,
            uncompensated: false,
        }
    }
}

impl<T: Real> Default for ImuHistory<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// Delays an N-channel signal sampled at the control rate by a fixed, fractional number of
/// periods (linear interpolation between the two neighbouring samples).
#[derive(Debug, Clone)]
pub struct DelayLine<T: Real, const N: usize> {
    buf: [SVector<T, N>; DELAY_LEN],
    head: usize,
    filled: bool,
    /// Whole periods of delay.
    whole: usize,
    /// Fraction of a period on top of `whole`.
    frac: T,
}

impl<T: Real, const N: usize> DelayLine<T, N> {
    /// A delay of `delay_periods` control periods (≥ 0, at most `DELAY_LEN − 2`; larger is
    /// clamped: [`crate::ControllerConfig`] rejects it before).
    pub fn new(delay_periods: T) -> Self {
        let max = c::<T>((DELAY_LEN - 2) as f64);
        let d = if delay_periods.is_finite() && delay_periods > T::zero() {
            delay_periods.min(max)
        } else {
            T::zero()
        };
        let whole_t = d.floor();
        // Whole periods ≤ DELAY_LEN − 2, so the conversion below is exact.
        let mut whole = 0usize;
        while c::<T>(whole as f64 + 1.0) <= whole_t {
            whole += 1;
        }
        DelayLine {
            buf: [SVector::zeros(); DELAY_LEN],
            head: 0,
            filled: false,
            whole,
            frac: d - whole_t,
        }
    }

    /// `true` if the line delays at all.
    pub fn is_active(&self) -> bool {
        self.whole > 0 || self.frac > T::zero()
    }

    /// Pushes `u` and returns the delayed signal. Before the line has filled up, it reads as if
    /// the first sample had been there forever.
    pub fn step(&mut self, u: &SVector<T, N>) -> SVector<T, N> {
        if !self.filled {
            self.buf = [*u; DELAY_LEN];
            self.filled = true;
        }
        self.head = (self.head + 1) % DELAY_LEN;
        self.buf[self.head % DELAY_LEN] = *u;
        let at = |i: usize| self.buf[(self.head + DELAY_LEN - i) % DELAY_LEN];
        let a = at(self.whole);
        if self.frac > T::zero() {
            let b = at(self.whole + 1);
            a + (b - a) * self.frac
        } else {
            a
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.80665;

    /// An age inside the oldest interval (whose start attitude has left the history): the
    /// attitude is the oldest held one, off by less than Ω × that interval (250 Hz, yaw rate
    /// 2 rad/s, age = span − 1 ms: 3 ms short, 6 mrad), not the newest or a blend with it.
    #[test]
    fn an_age_in_the_oldest_interval_takes_the_oldest_attitude() {
        let (dt, w) = (0.004, Vector3::new(0.0, 0.0, 2.0));
        let z = Vector3::zeros();
        let gspec = Vector3::new(0.0, 0.0, -G);
        let mut h = ImuHistory::<f64>::new();
        for _ in 0..3 * HISTORY_LEN {
            h.step(dt, &w, &gspec, G, &z, &z, &Matrix3::identity(), 0.01, 0.0);
        }
        let age = HISTORY_LEN as f64 * dt - 0.001;
        let p = h.step(dt, &w, &gspec, G, &z, &z, &Matrix3::identity(), age, 0.0);
        assert!(!p.uncompensated);
        let yaw = p.rotation[(1, 0)].atan2(p.rotation[(0, 0)]);
        // 1e-5: the first-order quaternion steps (`delta_q`) leave 2.7e-6 rad over the 63
        // intervals; the wrong attitudes are ≥ 6e-3 rad away.
        assert!((yaw - 2.0 * (age - 0.003)).abs() < 1e-5, "{yaw}");
    }

    /// A step that cannot be compensated (a NaN age) still records its interval's acceleration,
    /// in the newest entry: the constant motion of `propagates_constant_motion_exactly`, with
    /// the sample of the steps 30–34 unusable, propagates exactly again from step 35 on, over a
    /// window that covers those steps.
    #[test]
    fn an_uncompensated_step_still_records_its_acceleration() {
        let dt = 0.002;
        let a = Vector3::new(1.0, -2.0, 0.5);
        let z = Vector3::zeros();
        let mut h = ImuHistory::<f64>::new();
        let spec = a - Vector3::new(0.0, 0.0, G);
        let (x0, v0) = (Vector3::new(0.3, 0.1, -1.0), Vector3::new(2.0, 0.0, -0.5));
        let (age, lag) = (0.013, 0.007);
        for k in 0..40 {
            let t = k as f64 * dt;
            let (tp, tv) = (t - age, t - age - lag);
            let x_m = x0 + v0 * tp + a * (0.5 * tp * tp);
            let v_m = v0 + a * tv;
            let bad = (30..35).contains(&k);
            let used_age = if bad { f64::NAN } else { age };
            let p = h.step(
                dt,
                &z,
                &spec,
                G,
                &x_m,
                &v_m,
                &Matrix3::identity(),
                used_age,
                lag,
            );
            // (Until the history spans age + lag, every step is uncompensated.)
            if k >= 20 {
                assert_eq!(p.uncompensated, bad, "step {k}");
            }
            if k >= 35 {
                let x_true = x0 + v0 * t + a * (0.5 * t * t);
                assert!((p.position_m - x_true).norm() < 1e-12, "step {k}");
                assert!((p.velocity_m_s - (v0 + a * t)).norm() < 1e-12, "step {k}");
            }
        }
    }

    /// Constant body rate and constant inertial acceleration: the propagation must be exact for
    /// the position and velocity, and the attitude must be the rotation by Ω h.
    #[test]
    fn propagates_constant_motion_exactly() {
        let dt = 0.002;
        let a = Vector3::new(1.0, -2.0, 0.5);
        let w = Vector3::new(0.0, 0.0, 0.0);
        let mut h = ImuHistory::<f64>::new();
        let spec = a - Vector3::new(0.0, 0.0, G); // R = I
        let (x0, v0) = (Vector3::new(0.3, 0.1, -1.0), Vector3::new(2.0, 0.0, -0.5));
        let mut out = None;
        let age = 0.013; // not a multiple of dt
        let lag = 0.007;
        for k in 0..50 {
            let t = k as f64 * dt;
            // The sample reports the state at t − age (position) and t − age − lag (velocity).
            let tp = t - age;
            let tv = t - age - lag;
            let x_m = x0 + v0 * tp + a * (0.5 * tp * tp);
            let v_m = v0 + a * tv;
            out = Some((
                t,
                h.step(dt, &w, &spec, G, &x_m, &v_m, &Matrix3::identity(), age, lag),
            ));
        }
        let (t, p) = out.unwrap();
        assert!(!p.uncompensated);
        let x_true = x0 + v0 * t + a * (0.5 * t * t);
        let v_true = v0 + a * t;
        assert!(
            (p.position_m - x_true).norm() < 1e-12,
            "{}",
            p.position_m - x_true
        );
        assert!((p.velocity_m_s - v_true).norm() < 1e-12);
    }

    /// At 2 kHz eight control intervals share an entry: the history then holds an age of 32.3 ms
    /// plus a 8.7 ms velocity lag (41 ms, more than 64 periods of 0.5 ms) and propagates
    /// constant motion exactly, and the attitude by Ω h; [`history_span_s`] is 224 ms at every
    /// rate from 250 Hz to 2 kHz.
    #[test]
    fn merged_entries_hold_a_long_latency_at_2_khz() {
        let dt = 0.0005;
        let (age, lag) = (0.0323, 0.0087);
        assert!(age + lag > HISTORY_LEN as f64 * dt);
        let a = Vector3::new(1.0, -2.0, 0.5);
        let spec = a - Vector3::new(0.0, 0.0, G);
        let (x0, v0) = (Vector3::new(0.3, 0.1, -1.0), Vector3::new(2.0, 0.0, -0.5));
        let mut h = ImuHistory::<f64>::new();
        let mut last = None;
        for k in 0..400 {
            let t = k as f64 * dt;
            let (tp, tv) = (t - age, t - age - lag);
            let x_m = x0 + v0 * tp + a * (0.5 * tp * tp);
            let v_m = v0 + a * tv;
            let p = h.step(
                dt,
                &Vector3::zeros(),
                &spec,
                G,
                &x_m,
                &v_m,
                &Matrix3::identity(),
                age,
                lag,
            );
            last = Some((t, p));
        }
        let (t, p) = last.unwrap();
        assert!(!p.uncompensated);
        assert!((p.position_m - (x0 + v0 * t + a * (0.5 * t * t))).norm() < 1e-12);
        assert!((p.velocity_m_s - (v0 + a * t)).norm() < 1e-12);

        let w = Vector3::new(0.0, 0.0, 2.0);
        let mut h = ImuHistory::<f64>::new();
        let mut r = Matrix3::zeros();
        for _ in 0..400 {
            let z = Vector3::zeros();
            let gspec = Vector3::new(0.0, 0.0, -G);
            let p = h.step(dt, &w, &gspec, G, &z, &z, &Matrix3::identity(), age, 0.0);
            assert!(!p.uncompensated || h.span_s < age);
            r = p.rotation;
        }
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        assert!((yaw - 2.0 * age).abs() < 1e-6, "{yaw}");

        for rate in [250.0, 500.0, 1000.0, 2000.0] {
            assert!((history_span_s(rate) - 0.224f64).abs() < 1e-12, "{rate}");
        }
        // Above 3.76 kHz more than 16 periods fit into an entry; the span counts 16 (the
        // documented cap: less than the history holds, never more).
        for rate in [4000.0, 8000.0, 16000.0] {
            let want = (HISTORY_LEN - AGE_MARGIN) as f64 * 16.0 / rate;
            assert!((history_span_s(rate) - want).abs() < 1e-12, "{rate}");
            let mut h = ImuHistory::<f64>::new();
            let z = Vector3::zeros();
            for _ in 0..40 * HISTORY_LEN {
                h.step(
                    1.0 / rate,
                    &z,
                    &z,
                    G,
                    &z,
                    &z,
                    &Matrix3::identity(),
                    0.0,
                    0.0,
                );
            }
            assert!(h.span_s > history_span_s(rate), "{rate}: {}", h.span_s);
        }
    }

    /// An entry holds as many intervals as fit into [`MERGE_SPAN_S`]: one at 250 Hz, two at
    /// 500 Hz, four at 1 kHz, eight at 2 kHz (the first entry, of length 0, is never merged
    /// into).
    #[test]
    fn entries_hold_the_intervals_that_fit_into_the_merge_span() {
        for (dt, per_entry) in [(0.004, 1), (0.002, 2), (0.001, 4), (0.0005, 8)] {
            let mut h = ImuHistory::<f64>::new();
            let z = Vector3::zeros();
            for k in 0..40usize {
                h.step(dt, &z, &z, G, &z, &z, &Matrix3::identity(), 0.0, 0.0);
                // Step 0 pushes the empty first entry; from step 1 on, entries of per_entry.
                assert_eq!(h.len, 1 + k.div_ceil(per_entry), "dt {dt}, step {k}");
            }
        }
    }

    #[test]
    fn attitude_is_rotated_by_the_gyro() {
        let dt = 0.001;
        let w = Vector3::new(0.0, 0.0, 2.0);
        let mut h = ImuHistory::<f64>::new();
        let spec = Vector3::new(0.0, 0.0, -G);
        let mut p = None;
        for _ in 0..40 {
            p = Some(h.step(
                dt,
                &w,
                &spec,
                G,
                &Vector3::zeros(),
                &Vector3::zeros(),
                &Matrix3::identity(),
                0.0185,
                0.0,
            ));
        }
        let r = p.unwrap().rotation;
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        assert!((yaw - 2.0 * 0.0185).abs() < 1e-6, "{yaw}");
    }

    #[test]
    fn too_old_or_invalid_age_is_not_propagated() {
        let mut h = ImuHistory::<f64>::new();
        let spec = Vector3::new(0.0, 0.0, -G);
        let x = Vector3::new(1.0, 2.0, 3.0);
        for _ in 0..10 {
            h.step(
                0.002,
                &Vector3::zeros(),
                &spec,
                G,
                &x,
                &x,
                &Matrix3::identity(),
                0.0,
                0.0,
            );
        }
        for age in [0.5, f64::NAN, -1e-3, f64::INFINITY] {
            let p = h.step(
                0.002,
                &Vector3::zeros(),
                &spec,
                G,
                &x,
                &x,
                &Matrix3::identity(),
                age,
                0.0,
            );
            assert!(p.uncompensated, "{age}");
            assert_eq!(p.position_m, x);
        }
        let p = h.step(
            0.002,
            &Vector3::zeros(),
            &spec,
            G,
            &x,
            &x,
            &Matrix3::identity(),
            0.0,
            0.0,
        );
        assert!(!p.uncompensated);
        assert_eq!(p.position_m, x);
    }

    #[test]
    fn delay_line_delays_by_fractional_periods() {
        let mut d = DelayLine::<f64, 1>::new(2.5);
        let mut out = 0.0;
        for k in 0..20 {
            out = d.step(&SVector::<f64, 1>::new(k as f64))[0];
        }
        assert!((out - (19.0 - 2.5)).abs() < 1e-12, "{out}");
        let mut z = DelayLine::<f64, 1>::new(0.0);
        assert!(!z.is_active());
        assert_eq!(z.step(&SVector::<f64, 1>::new(7.0))[0], 7.0);
        // Before it has filled up, the line reads as if its first sample had always been there.
        let mut fresh = DelayLine::<f64, 1>::new(2.5);
        assert_eq!(fresh.step(&SVector::<f64, 1>::new(4.0))[0], 4.0);
        assert_eq!(fresh.step(&SVector::<f64, 1>::new(5.0))[0], 4.0);
    }

    /// `span_s` is the sum of the interval lengths held, recomputed here from the entries
    /// themselves, while the history fills, once it is full (the oldest entry evicted), and with
    /// uneven intervals (cargo-mutants: the eviction's condition was unguarded).
    #[test]
    fn span_is_the_sum_of_the_held_intervals() {
        let mut h = ImuHistory::<f64>::new();
        let z = Vector3::zeros();
        for k in 0..3 * HISTORY_LEN {
            let dt = 0.002 + 1e-4 * (k % 7) as f64;
            h.step(dt, &z, &z, G, &z, &z, &Matrix3::identity(), 0.0, 0.0);
            let held: f64 = (0..h.len).map(|i| h.back(i).dt_s).sum();
            assert!(
                (h.span_s - held).abs() < 1e-12,
                "step {k}: {} vs {held}",
                h.span_s
            );
        }
        assert_eq!(h.len, HISTORY_LEN);
    }

    /// A zero-length interval (the pipeline never passes one; `ImuHistory` is public) gets an
    /// entry of its own, with its own acceleration, instead of being merged into the newest.
    #[test]
    fn a_zero_length_interval_is_not_merged() {
        let mut h = ImuHistory::<f64>::new();
        let z = Vector3::zeros();
        for _ in 0..3 {
            h.step(0.0005, &z, &z, G, &z, &z, &Matrix3::identity(), 0.0, 0.0);
        }
        let len = h.len;
        let a = Vector3::new(1.0, 2.0, -G + 3.0);
        h.step(0.0, &z, &a, G, &z, &z, &Matrix3::identity(), 0.0, 0.0);
        assert_eq!(h.len, len + 1);
        assert_eq!(h.back(0).dt_s, 0.0);
        assert!((h.back(0).accel_m_s2 - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        // Attitude age 0 (only the velocity lag to propagate) after zero-length intervals: the
        // measured attitude comes back as it is (no interpolation inside an interval of
        // length 0).
        let r = nalgebra::Rotation3::new(Vector3::new(0.2, -0.1, 0.4)).into_inner();
        let mut h2 = ImuHistory::<f64>::new();
        for dt in [0.002, 0.002, 0.0] {
            h2.step(dt, &z, &a, G, &z, &z, &r, 0.0, 0.0);
        }
        let p = h2.step(0.0, &z, &a, G, &z, &z, &r, 0.0, 0.001);
        assert!(!p.uncompensated);
        assert_eq!(p.rotation, r);
    }

    #[test]
    fn delta_q_is_the_rotation_by_theta_to_first_order() {
        // [1, θ/2] normalised equals exp(θ/2) up to O(|θ|³).
        let theta = Vector3::new(1e-3_f64, -2e-3, 1.5e-3);
        let exact = UnitQuaternion::from_scaled_axis(theta).into_inner();
        let d = normalized(delta_q(&theta));
        assert!((d - exact).norm() < 1e-8, "{d:?} vs {exact:?}");
    }

    #[test]
    fn normalized_gives_a_unit_quaternion() {
        for q in [
            Quaternion::new(1.0_f64, 0.0, 0.0, 0.0),
            Quaternion::new(0.0, 2.0, 0.0, 0.0),
            Quaternion::new(0.0, 0.0, 3.0, 0.0),
            Quaternion::new(0.0, 0.0, 0.0, 0.5),
            Quaternion::new(0.3, -0.4, 1.2, -0.7),
        ] {
            let n = normalized(q);
            assert!((n.norm() - 1.0).abs() < 1e-15, "{q:?}");
            assert!((n * q.norm() - q).norm() < 1e-15);
        }
    }
}

#[cfg(test)]
mod smooth_motion {
    use super::*;

    const G: f64 = 9.80665;

    /// Errors (position [m], velocity [m/s], attitude [rad]) of the propagation over the TCST
    /// latency on a smooth, aggressive motion (±10 m/s² per axis at 2 Hz, yaw rate ±5 rad/s at
    /// 2 Hz) against its closed form, at control rate `rate_hz`; the worst over 1 s.
    pub(super) fn errors(rate_hz: f64) -> (f64, f64, f64) {
        let dt = 1.0 / rate_hz;
        let (h, lag) = (0.020, 0.0087);
        let w = 4.0 * core::f64::consts::PI;
        let amp = Vector3::new(10.0, -7.0, 5.0) / (w * w);
        let x = |t: f64| amp * (w * t).sin();
        let v = |t: f64| amp * (w * (w * t).cos());
        let a = |t: f64| -amp * (w * w * (w * t).sin());
        let (b, wy) = (5.0 / w, w);
        let yaw = |t: f64| b * (wy * t).sin();
        let yaw_rate = |t: f64| b * wy * (wy * t).cos();
        let rot =
            |t: f64| *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw(t)).matrix();
        let mut hist = ImuHistory::<f64>::new();
        let (mut ex, mut ev, mut er) = (0.0f64, 0.0f64, 0.0f64);
        let steps = (2.0 * rate_hz) as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            // The gyro and accelerometer of step k: their mean over the interval just ended
            // (what an IMU's internal low-pass and decimation deliver), here by the midpoint.
            let tm = t - 0.5 * dt;
            let gyro = Vector3::new(0.0, 0.0, yaw_rate(tm));
            let spec = rot(tm).transpose() * (a(tm) - Vector3::new(0.0, 0.0, G));
            let p = hist.step(
                dt,
                &gyro,
                &spec,
                G,
                &x(t - h),
                &v(t - h - lag),
                &rot(t - h),
                h,
                lag,
            );
            if t > 1.0 {
                assert!(!p.uncompensated);
                ex = ex.max((p.position_m - x(t)).norm());
                ev = ev.max((p.velocity_m_s - v(t)).norm());
                let r_err = p.rotation.transpose() * rot(t);
                er = er.max(r_err[(1, 0)].atan2(r_err[(0, 0)]).abs());
            }
        }
        (ex, ev, er)
    }

    /// Position and velocity: the merged entries (4 ms) cost nothing measurable against
    /// one entry per step (1.25 ms merge span: 11.3 µm / 0.86 mm/s at 500 Hz, 2.8 µm /
    /// 0.21 mm/s at 2 kHz, measured when the span was changed); the bounds are 2× the figures
    /// measured with 4 ms entries. Attitude: the normalised linear interpolation inside an entry
    /// of length d misses the rotation's curvature by α d²/8 (α = 5 · 4π rad/s², the peak yaw
    /// acceleration; d = 4 ms: 1.26e-4 rad, 14× below the tracker's 0.1° noise), the error the
    /// flight sees at every rate at and above 500 Hz, where t − h falls inside an entry.
    #[test]
    fn smooth_motion_is_propagated_within_the_interpolation_error() {
        let alpha = 5.0 * 4.0 * core::f64::consts::PI;
        let curvature = alpha * 0.004f64.powi(2) / 8.0;
        for (rate, x_max, v_max) in [
            (500.0, 2.3e-5, 1.8e-3),
            (1000.0, 1.3e-5, 1.1e-3),
            (2000.0, 8e-6, 7.3e-4),
        ] {
            let (ex, ev, er) = errors(rate);
            assert!(ex < x_max && ev < v_max, "{rate} Hz: {ex} m, {ev} m/s");
            assert!(
                (er - curvature).abs() < 0.05 * curvature,
                "{rate} Hz: {er} rad vs {curvature}"
            );
        }
        // At 250 Hz every 4 ms step is its own entry and h = 20 ms is a whole number of them.
        let (ex, ev, er) = errors(250.0);
        assert!(ex < 4.6e-5 && ev < 3.5e-3 && er < 1.5e-5, "{ex} {ev} {er}");
    }
}
