//! HAL-agnostic example: `Controller<f32>` in the 2 kHz loop of a real flight computer.
//!
//! The board support (timer interrupt, SPI IMU driver, ESC telemetry, radio/UART mocap link,
//! PWM timer) stays behind the [`Board`] trait, so the loop below compiles against any HAL.
//! On a board, a 2 kHz hardware timer interrupt (or a `wfi` loop woken by it) calls
//! [`FlightLoop::tick`] once per period:
//!
//! 1. **Latch the newest samples.** IMU (gyro [rad/s] and specific force [m/s²], body FRD)
//!    typically arrives by SPI + DMA at ≥ 2 kHz; motor speeds [rad/s] from ESC telemetry or
//!    encoders; the motion-capture pose (position [m], velocity [m/s], rotation body → inertial,
//!    z down) asynchronously at 100–360 Hz. Channels without a new sample keep their last
//!    value (the controller's low-pass filters and INDI increments expect a sample every step;
//!    a stale mocap pose for a few steps is what the TCST vehicle flew with). Invalid samples
//!    (NaN, absurd values) need no special handling: the controller holds the last valid
//!    value per channel and enters its failsafe after 25 invalid steps.
//! 2. **Measure the period.** `dt` = now − previous tick from a free-running µs clock. If the
//!    previous step overran (a missed deadline) or an interrupt was late, `dt` is longer than
//!    1/2000 s: [`indi_core::Controller::step_dt`] integrates eq. (35) over the measured `dt`
//!    (the filters keep their design period); a `dt` that is ≤ 0, non-finite or more than 10
//!    periods is rejected (nominal period used, `status.dt_rejected` set). Count misses to
//!    raise a health flag.
//! 3. **Step** with the reference at the loop's time (a trajectory evaluated on board, or
//!    received from the ground station).
//! 4. **Write PWM**: `out.pwm` (normalised duty in [ζ_min, ζ_max], eq. (35)) goes to the timer
//!    compare registers right away, before any logging, to keep the output latency constant.
//!
//! At 2 kHz the step budget is 500 µs; an f32 step on a 168 MHz Cortex-M4F costs about
//! 3 500 instructions (a few tens of µs with flash wait states), see embedded/README.md.
//! [`demo`] runs this loop against a mock board in QEMU (part of `embedded/run.sh`).

use indi_core::{ControlOutput, Controller, ControllerConfig, FlatOutput, Measurement};
use nalgebra::{Matrix3, Vector3, Vector4};

/// One IMU sample (body FRD axes).
#[derive(Debug, Clone, Copy)]
pub struct ImuSample {
    /// Angular rate [rad/s].
    pub gyro_rad_s: [f32; 3],
    /// Specific force (accelerometer) [m/s²]; (0, 0, −g) at rest.
    pub accel_m_s2: [f32; 3],
}

/// One motion-capture sample (inertial frame, z down).
#[derive(Debug, Clone, Copy)]
pub struct MocapSample {
    /// Position [m].
    pub position_m: [f32; 3],
    /// Velocity [m/s] (from the mocap system or differentiated on board).
    pub velocity_m_s: [f32; 3],
    /// Rotation body → inertial, row-major (dimensionless).
    pub rotation: [[f32; 3]; 3],
}

/// What the loop needs from the board. Implement it on top of your HAL.
pub trait Board {
    /// Free-running microsecond clock [µs] (may wrap).
    fn now_us(&mut self) -> u32;
    /// The newest IMU sample, if one arrived since the last call.
    fn imu(&mut self) -> Option<ImuSample>;
    /// The newest motor speeds [rad/s], if they arrived since the last call.
    fn motor_speeds_rad_s(&mut self) -> Option<[f32; 4]>;
    /// The newest motion-capture sample, if one arrived since the last call.
    fn mocap(&mut self) -> Option<MocapSample>;
    /// Writes the four normalised PWM duties to the motor timer.
    fn write_pwm(&mut self, duty: &[f32; 4]);
}

/// Where the flat-output reference comes from (on-board trajectory, uplink, ...).
pub trait ReferenceSource {
    /// Flat outputs at loop time `t_s` [s].
    fn flat_output(&mut self, t_s: f32) -> FlatOutput<f32>;
}

/// The 2 kHz control loop around one controller.
pub struct FlightLoop {
    ctrl: Controller<f32>,
    meas: Measurement<f32>,
    period_us: u32,
    last_us: Option<u32>,
    /// Board time of the newest mocap sample's arrival [µs].
    mocap_arrival_us: Option<u32>,
    t_s: f32,
    /// Ticks whose measured period exceeded 1.5 nominal periods.
    pub missed_deadlines: u32,
}

impl FlightLoop {
    /// Loop rate [Hz].
    pub const RATE_HZ: f32 = 2000.0;

    /// Wraps a controller configured for [`Self::RATE_HZ`]; `initial` is the measurement used
    /// until every channel has reported once (e.g. at rest on the ground).
    pub fn new(ctrl: Controller<f32>, initial: Measurement<f32>) -> Self {
        FlightLoop {
            period_us: (1.0e6 / Self::RATE_HZ) as u32,
            ctrl,
            meas: initial,
            last_us: None,
            mocap_arrival_us: None,
            t_s: 0.0,
            missed_deadlines: 0,
        }
    }

    /// One loop iteration: latch samples, measure the period, step, write PWM.
    pub fn tick<B: Board, R: ReferenceSource>(
        &mut self,
        board: &mut B,
        reference: &mut R,
    ) -> ControlOutput<f32> {
        let now = board.now_us();
        // 1. Newest samples; channels without news keep their last value.
        if let Some(s) = board.imu() {
            self.meas.gyro_rad_s = Vector3::from(s.gyro_rad_s);
            self.meas.accel_m_s2 = Vector3::from(s.accel_m_s2);
        }
        if let Some(w) = board.motor_speeds_rad_s() {
            self.meas.motor_speeds_rad_s = Vector4::from(w);
        }
        if let Some(p) = board.mocap() {
            self.meas.position_m = Vector3::from(p.position_m);
            self.meas.velocity_m_s = Vector3::from(p.velocity_m_s);
            let r = p.rotation;
            self.meas.rotation = Matrix3::from_fn(|i, j| r[i][j]);
            self.mocap_arrival_us = Some(now);
        }
        // Time since the mocap sample arrived: the controller adds the calibrated transport
        // latency (`ControllerConfig::mocap_latency_s`) and propagates the sample over both.
        self.meas.mocap_age_s = self
            .mocap_arrival_us
            .map_or(0.0, |t| now.wrapping_sub(t) as f32 * 1e-6);
        // 2. Measured period (the first tick assumes the nominal one).
        let dt_us = self
            .last_us
            .map_or(self.period_us, |last| now.wrapping_sub(last));
        self.last_us = Some(now);
        if dt_us > self.period_us + self.period_us / 2 {
            self.missed_deadlines = self.missed_deadlines.saturating_add(1);
        }
        let dt_s = dt_us as f32 * 1.0e-6;
        self.t_s += dt_s;
        // 3. Step with the measured period.
        let r = reference.flat_output(self.t_s);
        let out = self.ctrl.step_dt(&self.meas, &r, dt_s);
        // 4. PWM out first.
        board.write_pwm(&[out.pwm[0], out.pwm[1], out.pwm[2], out.pwm[3]]);
        out
    }
}

/// A mock board for [`demo`]: hovering, IMU and motors every tick, mocap every 8th tick
/// (250 Hz), and one late tick (a missed deadline of 3 periods).
struct MockBoard {
    tick: u32,
    now_us: u32,
    w_hover_rad_s: f32,
    pwm_ok: bool,
}

impl Board for MockBoard {
    fn now_us(&mut self) -> u32 {
        self.tick += 1;
        self.now_us += if self.tick == 100 { 1500 } else { 500 };
        self.now_us
    }
    fn imu(&mut self) -> Option<ImuSample> {
        Some(ImuSample {
            gyro_rad_s: [0.0; 3],
            accel_m_s2: [0.0, 0.0, -indi_scenario::G_M_S2],
        })
    }
    fn motor_speeds_rad_s(&mut self) -> Option<[f32; 4]> {
        Some([self.w_hover_rad_s; 4])
    }
    fn mocap(&mut self) -> Option<MocapSample> {
        self.tick.is_multiple_of(8).then_some(MocapSample {
            position_m: [0.0; 3],
            velocity_m_s: [0.0; 3],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        })
    }
    fn write_pwm(&mut self, duty: &[f32; 4]) {
        self.pwm_ok &= duty
            .iter()
            .all(|d| d.is_finite() && (0.0..=1.0).contains(d));
    }
}

/// Hover at the origin.
struct HoverReference;
impl ReferenceSource for HoverReference {
    fn flat_output(&mut self, _t_s: f32) -> FlatOutput<f32> {
        FlatOutput::hover(Vector3::zeros(), 0.0)
    }
}

/// Runs 400 ticks of [`FlightLoop`] on the mock board; `true` if every PWM write was a
/// finite duty in [0, 1], exactly one missed deadline was seen, and its 3-period `dt` was
/// accepted by `step_dt` (not rejected).
pub fn demo() -> bool {
    let Ok(quad) = indi_core::Quadrotor::new(indi_core::QuadrotorParams::paper_default().cast())
    else {
        return false;
    };
    let Ok(ctrl) = Controller::new(
        quad,
        indi_core::Gains::paper_default().cast(),
        ControllerConfig {
            // The TCST hardware: 18 ms mocap latency; tracker velocity ≈ 9 ms behind.
            mocap_latency_s: 0.018,
            mocap_velocity_lag_s: 0.009,
            ..ControllerConfig::default_for_rate(FlightLoop::RATE_HZ)
        },
    ) else {
        return false;
    };
    let w = quad.hover_speed_rad_s(indi_scenario::G_M_S2);
    let rest = Measurement {
        position_m: Vector3::zeros(),
        velocity_m_s: Vector3::zeros(),
        rotation: Matrix3::identity(),
        gyro_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::new(0.0, 0.0, -indi_scenario::G_M_S2),
        motor_speeds_rad_s: Vector4::repeat(w),
        mocap_age_s: 0.0,
    };
    let mut fl = FlightLoop::new(ctrl, rest);
    let mut board = MockBoard {
        tick: 0,
        now_us: 0,
        w_hover_rad_s: w,
        pwm_ok: true,
    };
    let mut rejected = 0u32;
    for _ in 0..400 {
        let out = fl.tick(&mut board, &mut HoverReference);
        rejected += u32::from(out.status.dt_rejected);
    }
    board.pwm_ok && fl.missed_deadlines == 1 && rejected == 0
}
