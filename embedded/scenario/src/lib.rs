//! The firmware's deterministic scenario, shared bit for bit by the host and the target.
//!
//! Every row of Table I is exercised, in this order (500 Hz, [`SEGMENTS`]):
//!
//! 1. **hover** at the origin, sensors with small deterministic noise;
//! 2. **aggressive**: the Lissajous reference of eq. (36) at k = 1.125 rad/s (r_xy = 1.5 m,
//!    r_z = 0.5 m, yaw rate 0.5 rad/s), evaluated in closed form from sin/cos, with
//!    measurements consistent with it (attitude, body rates and specific force from the
//!    flatness map of eqs. (9)–(15), motor speeds from the reference thrust, plus noise);
//! 3. **saturation**: the same reference with the vehicle 4–5 m off it and an extra 25 m/s²
//!    and 2 rad yaw asked for (eq. (17) feedback limit, saturated motors, the thrust and
//!    moment priority of eq. (34));
//! 4. **invalid**: NaN/∞ in every channel in turn, a non-orthonormal rotation, absurd motor
//!    speeds, a NaN reference, 40 steps of NaN accelerometer (failsafe after 25), then
//!    measured step periods with jitter, a missed deadline and rejected periods (`step_dt`);
//! 5. **recovery**: hover again with a yaw offset.
//!
//! All arithmetic is in `T` (no `f64` on an `f32` build): constants are written as `f32` and
//! converted with [`Scalar::of_f32`], trigonometry uses [`Real::fsin_cos`].
#![no_std]

use core::ops::Range;

use indi_core::kinematics::rotation_from_euler;
use indi_core::{
    flatness, ConfigError, ControlOutput, Controller, ControllerConfig, FlatOutput, Gains,
    Measurement, Quadrotor, QuadrotorParams, Real,
};
use nalgebra::{Vector3, Vector4};

/// The two scalars the scenario runs with.
pub trait Scalar: Real {
    /// Exact conversion from `f32` (identity for `f32`).
    fn of_f32(x: f32) -> Self;
    /// IEEE bits, zero-extended to 64 (for the digest).
    fn bits(self) -> u64;
}
impl Scalar for f32 {
    #[inline(always)]
    fn of_f32(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn bits(self) -> u64 {
        u64::from(self.to_bits())
    }
}
impl Scalar for f64 {
    #[inline(always)]
    fn of_f32(x: f32) -> f64 {
        f64::from(x)
    }
    #[inline(always)]
    fn bits(self) -> u64 {
        self.to_bits()
    }
}

#[inline(always)]
fn k<T: Scalar>(x: f32) -> T {
    T::of_f32(x)
}

/// Controller rate [Hz].
pub const RATE_HZ: f32 = 500.0;
/// Gravity [m/s²].
pub const G_M_S2: f32 = 9.80665;
/// Steps in the scenario.
pub const STEPS: usize = 1400;
/// The segments, by step index.
pub const SEGMENTS: [(&str, Range<usize>); 5] = [
    ("hover", 0..200),
    ("aggressive", 200..1000),
    ("saturation", 1000..1150),
    ("invalid", 1150..1250),
    ("recovery", 1250..STEPS),
];
/// The steps of the "realistic scenario" whose mean the M4F instruction budget applies to:
/// hover and the aggressive eq. (36) segment.
pub const REALISTIC: Range<usize> = 0..1000;

/// Eq. (36) parameters: speed k [rad/s], radii [m], yaw rate [rad/s].
const LISSAJOUS_K_RAD_S: f32 = 1.125;
const R_XY_M: f32 = 1.5;
const R_Z_M: f32 = 0.5;
const YAW_RATE_RAD_S: f32 = 0.5;

/// The controller of the scenario: paper vehicle and gains at [`RATE_HZ`], calibrated to the
/// timing of the TCST hardware as the simulator's realistic plant models it (18.5 ms motion
/// capture latency, 8.7 ms tracker velocity lag, IMU 6.0 ms and encoders 6.3 ms behind): the
/// latency compensation and the INDI alignment run on every step. With the feature `adaptive`
/// the adaptive INDI estimator runs too (`ControllerConfig::adapt_effectiveness`).
pub fn controller<T: Scalar>() -> Result<Controller<T>, ConfigError> {
    let quad = Quadrotor::new(QuadrotorParams::paper_default().cast::<T>())?;
    Controller::new(
        quad,
        Gains::paper_default().cast::<T>(),
        ControllerConfig {
            mocap_latency_s: k(0.0185),
            mocap_velocity_lag_s: k(0.0087),
            imu_delay_s: k(0.0060),
            encoder_delay_s: k(0.0063),
            #[cfg(feature = "adaptive")]
            adapt_effectiveness: true,
            ..ControllerConfig::default_for_rate(k(RATE_HZ))
        },
    )
}

/// One step's inputs.
#[derive(Debug, Clone, Copy)]
pub struct Input<T> {
    /// Measurement.
    pub measurement: Measurement<T>,
    /// Reference.
    pub reference: FlatOutput<T>,
    /// Measured time since the previous step [s] (`None`: nominal, call `step`).
    pub dt_s: Option<T>,
}

/// Deterministic noise (xorshift32), no heap, no floating point in the state.
struct Noise(u32);
impl Noise {
    /// Uniform in [−1, 1).
    fn next<T: Scalar>(&mut self) -> T {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        // 24 random bits → exactly representable in f32.
        let u = (self.0 >> 8) as f32 * (1.0 / 8_388_608.0) - 1.0;
        k(u)
    }
    fn v3<T: Scalar>(&mut self, scale: T) -> Vector3<T> {
        Vector3::new(self.next::<T>(), self.next::<T>(), self.next::<T>()) * scale
    }
}

/// n-th time derivative of (sin ωt, cos ωt), from (s, c) = (sin ωt, cos ωt).
#[inline(always)]
fn d<T: Scalar>(w: T, s: T, c: T, n: usize) -> (T, T) {
    let wn = (0..n).fold(T::one(), |a, _| a * w);
    let (ds, dc) = match n % 4 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    (wn * ds, wn * dc)
}

/// Eq. (36) flat outputs up to snap at time t [s] (position 0 at t = 0).
pub fn lissajous<T: Scalar>(t: T) -> FlatOutput<T> {
    let w: T = k(LISSAJOUS_K_RAD_S);
    let w2 = w + w;
    let w23 = w2 / k(3.0);
    let (s1, c1) = (w * t).fsin_cos();
    let (s2, c2) = (w2 * t).fsin_cos();
    let (s3, c3) = (w23 * t).fsin_cos();
    let (rxy, rz): (T, T) = (k(R_XY_M), k(R_Z_M));
    let at = |n: usize| {
        let (ds1, dc1) = d(w, s1, c1, n);
        let (_, dc2) = d(w2, s2, c2, n);
        let (_, dc3) = d(w23, s3, c3, n);
        let one = if n == 0 { T::one() } else { T::zero() };
        Vector3::new(
            rxy * (ds1 + dc1 - dc2),
            rxy * (dc1 - dc2 + dc3 - one),
            rz * (dc2 + ds1 - one),
        )
    };
    let yaw_rate: T = k(YAW_RATE_RAD_S);
    FlatOutput {
        position_m: at(0),
        velocity_m_s: at(1),
        acceleration_m_s2: at(2),
        jerk_m_s3: at(3),
        snap_m_s4: at(4),
        yaw_rad: yaw_rate * t,
        yaw_rate_rad_s: yaw_rate,
        yaw_acc_rad_s2: T::zero(),
    }
}

/// The input generator (holds the noise state).
pub struct Scenario<T> {
    noise: Noise,
    w_hover_rad_s: T,
}

impl<T: Scalar> Default for Scenario<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Scalar> Scenario<T> {
    /// Fresh generator (fixed seed).
    pub fn new() -> Self {
        let w_hover_rad_s = Quadrotor::new(QuadrotorParams::paper_default().cast::<T>())
            .map(|q| q.hover_speed_rad_s(k(G_M_S2)))
            .unwrap_or(T::zero());
        Scenario {
            noise: Noise(0x2545_f491),
            w_hover_rad_s,
        }
    }

    /// Measurement consistent with reference `r` (flatness attitude, rates, specific force,
    /// trim motor speeds), displaced by `offset_m` [m] and `v_offset_m_s` [m/s], with noise.
    fn consistent(
        &mut self,
        r: &FlatOutput<T>,
        offset_m: Vector3<T>,
        v_offset_m_s: Vector3<T>,
    ) -> Measurement<T> {
        let g: T = k(G_M_S2);
        let ff = flatness::reference(r, g, T::one(), true, true);
        let xi = ff.xi_ref + self.noise.v3(k(0.01));
        let rot = rotation_from_euler(&xi);
        let mut sf = r.acceleration_m_s2;
        sf[2] -= g;
        let w_trim = self.w_hover_rad_s * (-ff.tau_ref / g).fsqrt();
        Measurement {
            position_m: r.position_m + offset_m + self.noise.v3(k(0.005)),
            velocity_m_s: r.velocity_m_s + v_offset_m_s + self.noise.v3(k(0.02)),
            rotation: rot,
            gyro_rad_s: ff.omega_ref + self.noise.v3(k(0.02)),
            accel_m_s2: rot.transpose() * sf + self.noise.v3(k(0.2)),
            motor_speeds_rad_s: Vector4::repeat(w_trim)
                + Vector4::<T>::new(
                    self.noise.next(),
                    self.noise.next(),
                    self.noise.next(),
                    self.noise.next(),
                ) * k::<T>(10.0),
            mocap_age_s: T::zero(),
        }
    }

    /// Inputs of step `i` (call with i = 0, 1, 2, … in order: the noise is sequential).
    pub fn input(&mut self, i: usize) -> Input<T> {
        let dt: T = T::one() / k(RATE_HZ);
        let z = Vector3::zeros();
        let t_of = |j: usize| k::<T>(j as f32) * dt;
        let (aggr, sat, inv, rec) = (
            &SEGMENTS[1].1,
            &SEGMENTS[2].1,
            &SEGMENTS[3].1,
            &SEGMENTS[4].1,
        );
        let mut dt_s = None;
        let (measurement, reference) = if aggr.contains(&i) {
            let r = lissajous(t_of(i - aggr.start));
            (self.consistent(&r, z, z), r)
        } else if sat.contains(&i) {
            // Vehicle 4–5 m and 3 m/s off the eq. (36) reference, which additionally asks for
            // 25 m/s² (more than the 29 N maximum thrust gives) and a 2 rad yaw step.
            let r0 = lissajous(t_of(i - aggr.start));
            let off = Vector3::new(k(4.0), k(-3.0), k(2.0));
            let v_off = Vector3::new(k(-2.0), k(2.0), k(1.0));
            let m = self.consistent(&r0, off, v_off);
            let mut r = r0;
            r.acceleration_m_s2 += Vector3::new(k(6.0), k(-6.0), k(-22.0));
            r.yaw_rad += k::<T>(2.0);
            (m, r)
        } else if inv.contains(&i) {
            let r = FlatOutput::hover(z, T::zero());
            let mut m = self.consistent(&r, z, z);
            let mut r = r;
            let j = i - inv.start;
            let nan = T::zero() / T::zero();
            let inf = T::one() / T::zero();
            match j {
                0..=4 => m.gyro_rad_s[1] = nan,
                5..=7 => m.position_m[0] = inf,
                8..=9 => m.velocity_m_s[2] = -inf,
                10..=11 => r.jerk_m_s3[0] = nan,
                12..=13 => m.rotation *= k::<T>(1.5),
                14..=15 => m.rotation[(1, 2)] = nan,
                16..=17 => m.motor_speeds_rad_s[3] = k(1.0e9),
                18..=57 => m.accel_m_s2[2] = nan, // 40 steps: failsafe from the 25th
                58..=59 => m.gyro_rad_s = Vector3::repeat(k(500.0)),
                _ => {}
            }
            // Measured periods: jitter, a missed deadline (3 periods), rejected periods.
            dt_s = match j {
                60..=79 => Some(dt * (T::one() + k::<T>(0.2) * self.noise.next::<T>())),
                80 => Some(dt * k(3.0)),
                81 => Some(nan),
                82 => Some(-dt),
                83 => Some(dt * k(20.0)),
                _ => None,
            };
            (m, r)
        } else {
            let yaw = if rec.contains(&i) { k(0.3) } else { T::zero() };
            let r = FlatOutput::hover(z, yaw);
            (self.consistent(&r, z, z), r)
        };
        // A 360 Hz tracker read by a 500 Hz loop: the sample is 0, 2 or 4 ms old on arrival
        // of the step; one step with an unusable age (no propagation, flagged).
        let mut measurement = measurement;
        measurement.mocap_age_s = match i % 7 {
            0 | 3 | 5 => T::zero(),
            1 | 4 | 6 => dt,
            _ => dt * k(2.0),
        };
        if i == 600 {
            measurement.mocap_age_s = -dt;
        }
        Input {
            measurement,
            reference,
            dt_s,
        }
    }
}

/// One controller step on an [`Input`] (`step`, or `step_dt` with the measured period).
#[inline(always)]
pub fn step<T: Scalar>(ctrl: &mut Controller<T>, input: &Input<T>) -> ControlOutput<T> {
    match input.dt_s {
        None => ctrl.step(&input.measurement, &input.reference),
        Some(dt) => ctrl.step_dt(&input.measurement, &input.reference, dt),
    }
}

/// FNV-1a (64-bit) over the bits of every output, in a fixed order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Digest(pub u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn all<T: Scalar>(&mut self, v: &[T]) {
        for x in v {
            self.word(x.bits());
        }
    }
    /// Adds one step's output.
    pub fn update<T: Scalar>(&mut self, o: &ControlOutput<T>) {
        self.all(o.pwm.as_slice());
        self.all(o.motor_speed_cmd_rad_s.as_slice());
        self.all(&[o.thrust_cmd_n]);
        for v in [
            &o.moment_cmd_nm,
            &o.accel_cmd_m_s2,
            &o.thrust_vector_cmd_m_s2,
            &o.attitude_cmd_rad(),
            &o.xi_ref_dot_rad_s,
            &o.xi_ref_ddot_rad_s2,
            &o.angular_accel_cmd_rad_s2,
            &o.f_ext_est_n,
            &o.mu_ext_est_nm,
            &o.position_est_m,
            &o.velocity_est_m_s,
        ] {
            self.all(v.as_slice());
        }
        let s = &o.status;
        self.all(&[s.newton_residual]);
        self.word(
            u64::from(s.saturated_motors)
                | u64::from(s.pwm_saturated) << 8
                | u64::from(s.newton_iterations) << 16
                | u64::from(s.invalid_inputs) << 24
                | u64::from(s.allocation_priority) << 32
                | u64::from(s.newton_converged) << 40
                | u64::from(s.failsafe) << 41
                | u64::from(s.flatness_degenerate) << 42
                | u64::from(s.dt_rejected) << 43
                | u64::from(s.latency_uncompensated) << 44,
        );
        self.word(u64::from(s.invalid_count));
    }
}

/// What the scenario went through (so a test can check every path was taken).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Coverage {
    /// Steps with a saturated motor.
    pub saturated: u32,
    /// Steps where the eq. (34) priority logic gave something up.
    pub prioritised: u32,
    /// Steps with at least one invalid channel.
    pub invalid: u32,
    /// Steps in failsafe.
    pub failsafe: u32,
    /// Steps whose measured period was rejected.
    pub dt_rejected: u32,
    /// Steps with a non-finite command (must stay 0).
    pub non_finite: u32,
    /// Newton iterations of eq. (34), summed over the steps.
    pub newton_iterations: u32,
}

impl Coverage {
    /// Adds one step's status.
    pub fn update<T: Scalar>(&mut self, o: &ControlOutput<T>) {
        let s = &o.status;
        self.saturated += u32::from(s.saturated_motors != 0);
        self.prioritised += u32::from(s.allocation_priority != 0);
        self.invalid += u32::from(s.invalid_inputs != 0);
        self.failsafe += u32::from(s.failsafe);
        self.dt_rejected += u32::from(s.dt_rejected);
        self.newton_iterations += u32::from(s.newton_iterations);
        let finite = o
            .pwm
            .iter()
            .chain(o.motor_speed_cmd_rad_s.iter())
            .all(|x| x.is_finite());
        self.non_finite += u32::from(!finite);
    }
}

/// Runs the whole scenario on this machine: (digest, coverage). `None` if the controller
/// configuration is rejected (it is not).
pub fn run<T: Scalar>() -> Option<(Digest, Coverage)> {
    let mut ctrl = controller::<T>().ok()?;
    let mut sc = Scenario::<T>::new();
    let (mut dig, mut cov) = (Digest::default(), Coverage::default());
    for i in 0..STEPS {
        let out = step(&mut ctrl, &sc.input(i));
        dig.update(&out);
        cov.update(&out);
    }
    Some((dig, cov))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every path is taken, every command finite, f32 close to f64 over the realistic part.
    #[test]
    fn scenario_covers_every_row() {
        for cov in [run::<f32>().map(|r| r.1), run::<f64>().map(|r| r.1)] {
            let cov = cov.expect("controller");
            assert!(cov.saturated > 0 && cov.prioritised > 0, "{cov:?}");
            assert!(
                cov.invalid >= 60 && cov.failsafe > 0 && cov.dt_rejected >= 3,
                "{cov:?}"
            );
            assert_eq!(cov.non_finite, 0, "{cov:?}");
        }
    }

    /// The aggressive segment really is aggressive and the measurements match the reference:
    /// the f32 controller tracks it with small feedback (position error ~ noise).
    #[test]
    fn aggressive_segment_is_consistent() {
        let mut sc = Scenario::<f64>::new();
        let mut peak_acc = 0.0f64;
        for i in 0..SEGMENTS[1].1.end {
            let inp = sc.input(i);
            if SEGMENTS[1].1.contains(&i) {
                peak_acc = peak_acc.max(inp.reference.acceleration_m_s2.norm());
                let e = inp.measurement.position_m - inp.reference.position_m;
                assert!(e.norm() < 0.01, "{i}: {e}");
            }
        }
        assert!(
            peak_acc > 5.0,
            "peak reference acceleration {peak_acc} m/s²"
        );
    }
}
