//! The whole of Table I as one controller step (see `docs/controller-step.md` for the exact
//! contract, which the independent numpy reference in `tests/reference` also implements).
//! [`Controller::step_dt`] calls one method per row; they are in `rows.rs`.
use nalgebra::{Matrix3, Vector3, Vector4};

#[cfg(feature = "adaptive")]
use crate::adaptive::{AdaptiveConfig, EffectivenessEstimator};
use crate::error::check;
use crate::filter::{Butterworth2Coeffs, FilterBank};
pub use crate::flatness::FlatOutput;
use crate::hopf::HeadingChart;
use crate::latency::{DelayLine, ImuHistory};
use crate::motor::MotorSpeedControl;
#[cfg(feature = "adaptive")]
use crate::motor_lag::MotorLagEstimator;
use crate::{c, ConfigError, Features, Gains, Quadrotor, Real};

mod rows;

/// The attitude row of Table I: which law turns the thrust-vector command and the reference
/// into the angular-acceleration command Ω̇_c.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AttitudeLaw {
    /// The CDC paper's NDI law on ZYX Euler angles, eqs. (10), (13)–(15), (22)–(30)
    /// ([`crate::attitude`], [`crate::flatness`]). Singular at θ = ±90°; the simulator's
    /// pre-flight check limits tilt to 80° under it.
    Euler,
    /// The TCST quaternion form, eqs. (14), (15), (22)–(28) of the journal paper, on the
    /// two-chart Hopf heading ([`crate::hopf`]) with a tilt-prioritised error
    /// ([`crate::quaternion`]): no singular point on any reference with nonzero thrust.
    #[default]
    Quaternion,
}

/// The largest `max |RᵀR − I|` of a valid [`Measurement::rotation`]: a rotation further off
/// (or not finite) is an invalid channel, held at its last valid value and flagged
/// (`docs/controller-step.md`, "Input validation"). Python's `Measurement` refuses exactly the
/// finite rotations this rejects.
pub const ROTATION_TOLERANCE: f64 = 1e-2;

/// Sensor data for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T> {
    /// x \[m\], inertial (motion capture).
    pub position_m: Vector3<T>,
    /// v [m/s], inertial.
    pub velocity_m_s: Vector3<T>,
    /// R = [b_x b_y b_z], body (FRD) → inertial (z down); valid within [`ROTATION_TOLERANCE`].
    pub rotation: Matrix3<T>,
    /// Gyro Ω [rad/s], body frame.
    pub gyro_rad_s: Vector3<T>,
    /// Accelerometer specific force a^b = Rᵀ(a − g i_z) [m/s²], body frame (hover: [0, 0, −g]).
    pub accel_m_s2: Vector3<T>,
    /// Motor speeds ω [rad/s] (encoders), in the order of eq. (6).
    pub motor_speeds_rad_s: Vector4<T>,
    /// Time since the motion-capture sample (position, velocity, rotation) arrived at the
    /// flight computer \[s\] (0: it arrived at this step). Its total age, used by the latency
    /// compensation, is this plus [`ControllerConfig::mocap_latency_s`].
    pub mocap_age_s: T,
}

/// Configuration of the controller beyond vehicle and gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig<T> {
    /// Control rate \[Hz\]; Δt = 1/rate is also the Δt of eq. (34).
    pub rate_hz: T,
    /// Butterworth cutoff ω_c [rad/s] (default [`crate::FILTER_CUTOFF_RAD_S`], the paper's 30 Hz).
    pub filter_cutoff_rad_s: T,
    /// g [m/s²].
    pub gravity_m_s2: T,
    /// Lower bound on |τ_ref| in the flatness feed-forward [m/s²] (free-fall guard).
    pub tau_min_m_s2: T,
    /// Norm limit of the feedback part of eq. (17) [m/s²] (not in the paper; `∞` disables).
    pub max_feedback_accel_m_s2: T,
    /// Consecutive steps with invalid input before the failsafe command.
    pub max_invalid_steps: u32,
    /// Newton iterations at most.
    pub newton_max_iter: u8,
    /// Newton tolerance on the scaled residual.
    pub newton_tol: T,
    /// Feature switches (all on by default).
    pub features: Features,
    /// The attitude law (default: [`AttitudeLaw::Quaternion`]).
    pub attitude: AttitudeLaw,
    /// The finite-difference interval Δt of eq. (34) \[s\]: the time over which the motors are
    /// assumed to go from ω_f to ω_c. `None`: the vehicle's motor time constant τ_m. The
    /// literal reading of the paper, the control period, is `Some(1/rate_hz)`; it is unstable
    /// in yaw when τ_m ≫ 1/rate (see `docs/controller-step.md`, "Δt of eq. 34").
    pub inversion_dt_s: Option<T>,
    /// Calibrated motion-capture latency \[s\]: from the instant the tracker samples the vehicle
    /// to the sample's arrival at the flight computer (TCST hardware: 18 ms). The sample is
    /// propagated to the present over this plus [`Measurement::mocap_age_s`] with the IMU
    /// history ([`crate::latency`]). 0 (default): no compensation.
    pub mocap_latency_s: T,
    /// How much longer ago than the position the tracker's velocity refers to \[s\] (the group
    /// delay of the tracker's velocity estimate, e.g. a difference plus a low-pass). Default 0.
    pub mocap_velocity_lag_s: T,
    /// Mean delay of the IMU samples when they reach the step \[s\] (internal low-pass,
    /// transport, half the sample-and-hold period). Default 0.
    pub imu_delay_s: T,
    /// Mean delay of the encoder speeds when they reach the step \[s\] (period averaging,
    /// transport, half the read-out period). Default 0. The earlier of the IMU and the encoder
    /// signals is delayed by the difference before the filters, so that the INDI increments
    /// (eqs. 18–20, 31–33) compare signals of the same instant ([`crate::latency`]).
    pub encoder_delay_s: T,
    /// Adaptive INDI: estimate the per-rotor thrust and drag-torque effectiveness
    /// and the J_rz scale online ([`crate::adaptive`]) and use the estimated G1, G2 in the
    /// wrench of the filtered motor speeds and in eq. (34). Default `false`: the fixed model,
    /// bit for bit the controller without it. Only with the cargo feature `adaptive`.
    #[cfg(feature = "adaptive")]
    pub adapt_effectiveness: bool,
    /// Settings of the estimator of [`ControllerConfig::adapt_effectiveness`] (validated by
    /// [`Controller::new`]; default [`AdaptiveConfig::default_settings`]). Feature `adaptive`.
    #[cfg(feature = "adaptive")]
    pub adaptive: AdaptiveConfig<T>,
}

impl<T: Real> ControllerConfig<T> {
    /// The paper's setup at `rate_hz`: 30 Hz filter, g = 9.80665, τ_min = 1 m/s², failsafe after
    /// 25 invalid steps, 8 Newton iterations, tolerance 1e-10 (f64) or 1e-5 (f32).
    pub fn default_for_rate(rate_hz: T) -> Self {
        let eps = T::default_epsilon();
        let tol = if eps < c::<T>(1e-10) {
            c::<T>(1e-10)
        } else {
            c::<T>(1e-5)
        };
        ControllerConfig {
            rate_hz,
            filter_cutoff_rad_s: c::<T>(crate::FILTER_CUTOFF_RAD_S),
            gravity_m_s2: c::<T>(crate::STANDARD_GRAVITY_M_S2),
            tau_min_m_s2: T::one(),
            max_feedback_accel_m_s2: c::<T>(8.0),
            max_invalid_steps: 25,
            newton_max_iter: 8,
            newton_tol: tol,
            features: Features::default(),
            attitude: AttitudeLaw::default(),
            inversion_dt_s: None,
            mocap_latency_s: T::zero(),
            mocap_velocity_lag_s: T::zero(),
            imu_delay_s: T::zero(),
            encoder_delay_s: T::zero(),
            #[cfg(feature = "adaptive")]
            adapt_effectiveness: false,
            #[cfg(feature = "adaptive")]
            adaptive: AdaptiveConfig::default_settings(),
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        check::positive("rate_hz", self.rate_hz)?;
        check::positive("gravity_m_s2", self.gravity_m_s2)?;
        check::positive("tau_min_m_s2", self.tau_min_m_s2)?;
        if self.max_feedback_accel_m_s2.is_nan_value() || self.max_feedback_accel_m_s2 <= T::zero()
        {
            return Err(ConfigError::NonPositive {
                param: "max_feedback_accel_m_s2",
                value: check::to_f64(self.max_feedback_accel_m_s2),
            });
        }
        check::positive("newton_tol", self.newton_tol)?;
        if let Some(dt) = self.inversion_dt_s {
            check::positive("inversion_dt_s", dt)?;
        }
        if self.newton_max_iter == 0 {
            return Err(ConfigError::OutOfRange {
                param: "newton_max_iter",
                value: 0.0,
            });
        }
        check::non_negative("mocap_latency_s", self.mocap_latency_s)?;
        check::non_negative("mocap_velocity_lag_s", self.mocap_velocity_lag_s)?;
        check::non_negative("imu_delay_s", self.imu_delay_s)?;
        check::non_negative("encoder_delay_s", self.encoder_delay_s)?;
        // The history must hold the latency with room for the age since arrival.
        let span = crate::latency::history_span_s(self.rate_hz);
        if self.mocap_latency_s + self.mocap_velocity_lag_s > span {
            return Err(ConfigError::OutOfRange {
                param: "mocap_latency_s",
                value: check::to_f64(self.mocap_latency_s + self.mocap_velocity_lag_s),
            });
        }
        let align = (self.imu_delay_s - self.encoder_delay_s).abs() * self.rate_hz;
        if align > c::<T>((crate::latency::DELAY_LEN - 2) as f64) {
            return Err(ConfigError::OutOfRange {
                param: "imu_delay_s",
                value: check::to_f64(self.imu_delay_s - self.encoder_delay_s),
            });
        }
        if self.max_invalid_steps == 0 {
            return Err(ConfigError::OutOfRange {
                param: "max_invalid_steps",
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// Bits of [`Status::invalid_inputs`].
pub mod channel {
    /// Position.
    pub const POSITION: u8 = 1 << 0;
    /// Velocity.
    pub const VELOCITY: u8 = 1 << 1;
    /// Rotation matrix.
    pub const ROTATION: u8 = 1 << 2;
    /// Gyro.
    pub const GYRO: u8 = 1 << 3;
    /// Accelerometer.
    pub const ACCEL: u8 = 1 << 4;
    /// Motor speeds.
    pub const MOTORS: u8 = 1 << 5;
    /// Reference (flat outputs).
    pub const REFERENCE: u8 = 1 << 6;
}

/// Health of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status<T> {
    /// Bit i: motor i+1 commanded at a speed bound by eq. (34).
    pub saturated_motors: u8,
    /// Bit i: ζ of motor i+1 clipped to the PWM limits by eq. (35).
    pub pwm_saturated: u8,
    /// Newton iterations performed.
    pub newton_iterations: u8,
    /// Final scaled Newton residual.
    pub newton_residual: T,
    /// Newton residual below tolerance.
    pub newton_converged: bool,
    /// Channels replaced by their last valid value this step (bits of [`channel`]).
    pub invalid_inputs: u8,
    /// Consecutive steps with any invalid channel.
    pub invalid_count: u32,
    /// The failsafe command was output.
    pub failsafe: bool,
    /// Flatness feed-forward hit a guard (near free-fall reference or singular C).
    pub flatness_degenerate: bool,
    /// What the saturation priority of eq. (34) gave up (bits of
    /// [`crate::allocation::priority`]: 1 yaw, 2 thrust, 4 roll/pitch).
    pub allocation_priority: u8,
    /// The dt given to [`Controller::step_dt`] was rejected and the nominal period used.
    pub dt_rejected: bool,
    /// The motion-capture sample was used as it came, without latency compensation: its age
    /// was not finite, negative, or older than the IMU history (see [`crate::latency`]).
    pub latency_uncompensated: bool,
}

/// Everything one step computes (commands, intermediate commands, estimates, status).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<T> {
    /// ζ, normalised PWM duty per motor (eq. 35).
    pub pwm: Vector4<T>,
    /// ω_c [rad/s] (eq. 34).
    pub motor_speed_cmd_rad_s: Vector4<T>,
    /// T_c \[N\], negative (eq. 21).
    pub thrust_cmd_n: T,
    /// μ_c [N·m] (eq. 33).
    pub moment_cmd_nm: Vector3<T>,
    /// a_c [m/s²] (eq. 17).
    pub accel_cmd_m_s2: Vector3<T>,
    /// (τ b_z)_c [m/s²] (eq. 20).
    pub thrust_vector_cmd_m_s2: Vector3<T>,
    /// Commanded attitude, in the form its law computes it: ξ_c of eqs. (22), (23) (Euler law)
    /// or R_c (quaternion law). [`ControlOutput::attitude_cmd_rad`] gives ZYX angles for both.
    pub attitude_cmd: AttitudeCommand<T>,
    /// Attitude error the PD law of eq. (28) acts on \[rad\]: ξ_c − ξ wrapped (Euler law); the
    /// tilt-prioritised error angles in the body frame (quaternion law, [`crate::quaternion`]).
    pub attitude_error_rad: Vector3<T>,
    /// ξ̇_ref fed forward [rad/s] (eq. 10). Zero under the quaternion law.
    pub xi_ref_dot_rad_s: Vector3<T>,
    /// ξ̈_ref fed forward [rad/s²] (eq. 13). Zero under the quaternion law.
    pub xi_ref_ddot_rad_s2: Vector3<T>,
    /// Ω_ref [rad/s], reference body frame, of the reference state (whatever the feed-forward
    /// switches): S⁻¹ξ̇_ref (Euler law), TCST eq. (14) on the Hopf chart (quaternion law).
    pub omega_ref_rad_s: Vector3<T>,
    /// Ω̇_ref [rad/s²] of the reference state: S⁻¹(ξ̈_ref − ṠΩ_ref) (Euler), TCST eq. (15)
    /// (quaternion).
    pub omega_ref_dot_rad_s2: Vector3<T>,
    /// Ω̇_c [rad/s²] (eq. 30).
    pub angular_accel_cmd_rad_s2: Vector3<T>,
    /// f_ext estimate \[N\] (eq. 18).
    pub f_ext_est_n: Vector3<T>,
    /// μ_ext estimate [N·m] (eq. 31).
    pub mu_ext_est_nm: Vector3<T>,
    /// Position x̂ \[m\] the step used: the mocap sample propagated over its age.
    pub position_est_m: Vector3<T>,
    /// Velocity v̂ \[m/s\] the step used: the mocap sample propagated over its age.
    pub velocity_est_m_s: Vector3<T>,
    /// Estimated thrust effectiveness η_i of each rotor (scale on k_τ,i, eq. (6); 1 = nominal;
    /// constant 1 unless [`ControllerConfig::adapt_effectiveness`]). Feature `adaptive`.
    #[cfg(feature = "adaptive")]
    pub effectiveness_est: Vector4<T>,
    /// Estimated drag-torque effectiveness ζ_i of each rotor (scale on k_μz,i, eq. (6)).
    #[cfg(feature = "adaptive")]
    pub torque_effectiveness_est: Vector4<T>,
    /// Estimated scale j on J_rz (G2, eq. (7); not estimated, always 1).
    #[cfg(feature = "adaptive")]
    pub j_rz_scale_est: T,
    /// Estimated time constant τ_m of each motor \[s\] ([`crate::motor_lag`]; reported, not
    /// used by the law; the model's τ_m unless [`ControllerConfig::adapt_effectiveness`]).
    /// Feature `adaptive`.
    #[cfg(feature = "adaptive")]
    pub motor_time_constant_est_s: Vector4<T>,
    /// Status flags.
    pub status: Status<T>,
}

/// The commanded attitude as its law computes it, so that neither law pays for the other's
/// representation in the step (the ZYX angles of R_c cost two atan2 and an asin per step,
/// ≈ 4 % of the quaternion law's step on the Cortex-M4F).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AttitudeCommand<T> {
    /// ξ_c = [φ_c, θ_c, ψ_ref] \[rad\], ZYX, of eqs. (22), (23) (Euler law).
    Euler(Vector3<T>),
    /// R_c, body to inertial, orthonormal (quaternion law: TCST's R_c on the Hopf chart).
    Rotation(Matrix3<T>),
}

impl<T: Real> AttitudeCommand<T> {
    /// ZYX angles [φ, θ, ψ] \[rad\] (of R_c under the quaternion law: at θ = ±90° the split
    /// between φ and ψ is arbitrary; the law itself does not use them).
    pub fn euler_zyx_rad(&self) -> Vector3<T> {
        match self {
            AttitudeCommand::Euler(xi) => *xi,
            AttitudeCommand::Rotation(r) => crate::kinematics::euler_from_rotation(r),
        }
    }

    /// The commanded rotation matrix, body to inertial.
    pub fn rotation(&self) -> Matrix3<T> {
        match self {
            AttitudeCommand::Euler(xi) => crate::kinematics::rotation_from_euler(xi),
            AttitudeCommand::Rotation(r) => *r,
        }
    }
}

impl<T: Real> ControlOutput<T> {
    /// The commanded attitude as ZYX angles \[rad\]: ξ_c = [φ_c, θ_c, ψ_ref] under the Euler
    /// law, the ZYX angles of R_c under the quaternion law ([`AttitudeCommand::euler_zyx_rad`]).
    pub fn attitude_cmd_rad(&self) -> Vector3<T> {
        self.attitude_cmd.euler_zyx_rad()
    }
}

/// Last valid value of every input channel.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Held<T> {
    meas: Measurement<T>,
    reference: FlatOutput<T>,
}

/// The controller of Table I: filters, integrators and input-validation state.
#[derive(Debug, Clone)]
pub struct Controller<T: Real> {
    quad: Quadrotor<T>,
    gains: Gains<T>,
    config: ControllerConfig<T>,
    dt_s: T,
    inversion_dt_s: T,
    hover_speed_rad_s: T,
    imu_filter: FilterBank<T, 6>,
    motor_filter: FilterBank<T, 4>,
    motor_ctrl: MotorSpeedControl<T>,
    held: Held<T>,
    invalid_count: u32,
    history: ImuHistory<T>,
    imu_align: DelayLine<T, 6>,
    motor_align: DelayLine<T, 4>,
    heading: HeadingChart<T>,
    /// Adaptive INDI: the estimator; `quad` then carries its G1 scales (`Quadrotor::nominal`
    /// recovers the nominal model from the parameters).
    #[cfg(feature = "adaptive")]
    adaptive: EffectivenessEstimator<T>,
    /// Adaptive INDI: the motor time constants (reported only).
    #[cfg(feature = "adaptive")]
    motor_lag: MotorLagEstimator<T>,
    /// A motor speed or PWM was at a bound in the previous step (freezes the estimators).
    #[cfg(feature = "adaptive")]
    last_saturated: bool,
}

/// Non-finite components to zero: a compare and a select per component, with no branch and no
/// second copy of the loop (about 1 KB less flash than testing the vector first).
#[inline(always)]
fn sanitize3<T: Real>(v: Vector3<T>) -> Vector3<T> {
    // x·0 is ±0 exactly for finite x and NaN for ±∞ and NaN: `is_finite` by one multiply and a
    // compare with zero (18 instructions per step fewer on the M4F than |x| < ∞).
    v.map(|x| {
        if x * T::zero() == T::zero() {
            x
        } else {
            T::zero()
        }
    })
}

/// `max |RᵀR − I|` from the six distinct entries of the symmetric RᵀR (column dot products).
#[inline(always)]
fn orthonormality_error<T: Real>(r: &Matrix3<T>) -> T {
    let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
    let one = T::one();
    let e = [
        c0.dot(&c0) - one,
        c1.dot(&c1) - one,
        c2.dot(&c2) - one,
        c0.dot(&c1),
        c0.dot(&c2),
        c1.dot(&c2),
    ];
    e.iter()
        .fold(T::zero(), |acc, &x| crate::max_nn(x.abs(), acc))
}

impl<T: Real> Controller<T> {
    /// Validates gains and configuration (the vehicle is validated by [`Quadrotor::new`]),
    /// designs the filter (cutoff below Nyquist) and starts in the reset state.
    pub fn new(
        quad: Quadrotor<T>,
        gains: Gains<T>,
        config: ControllerConfig<T>,
    ) -> Result<Self, ConfigError> {
        gains.validate()?;
        config.validate()?;
        let coeffs = Butterworth2Coeffs::new(config.filter_cutoff_rad_s, config.rate_hz)?;
        let g = config.gravity_m_s2;
        let w_h = quad.hover_speed_rad_s(g);
        let z = Vector3::zeros();
        let held = Held {
            meas: Measurement {
                position_m: z,
                velocity_m_s: z,
                rotation: Matrix3::identity(),
                gyro_rad_s: z,
                accel_m_s2: Vector3::new(T::zero(), T::zero(), -g),
                motor_speeds_rad_s: Vector4::repeat(w_h),
                mocap_age_s: T::zero(),
            },
            reference: FlatOutput::hover(z, T::zero()),
        };
        // The encoder lags the IMU by this many control periods (negative: the IMU lags); the
        // motor speeds are delayed by it, the IMU by its negative (each line clamps at zero).
        let motor_align_periods = (config.imu_delay_s - config.encoder_delay_s) * config.rate_hz;
        Ok(Controller {
            quad,
            gains,
            config,
            dt_s: T::one() / config.rate_hz,
            inversion_dt_s: config
                .inversion_dt_s
                .unwrap_or(quad.params().motor_time_constant_s),
            hover_speed_rad_s: w_h,
            imu_filter: FilterBank::new(coeffs),
            motor_filter: FilterBank::new(coeffs),
            motor_ctrl: MotorSpeedControl::default(),
            held,
            invalid_count: 0,
            history: ImuHistory::new(),
            imu_align: DelayLine::new(-motor_align_periods),
            motor_align: DelayLine::new(motor_align_periods),
            heading: HeadingChart::default(),
            #[cfg(feature = "adaptive")]
            adaptive: EffectivenessEstimator::new(config.adaptive)?,
            #[cfg(feature = "adaptive")]
            motor_lag: MotorLagEstimator::new(
                coeffs,
                motor_align_periods,
                quad.params().motor_time_constant_s,
            ),
            #[cfg(feature = "adaptive")]
            last_saturated: false,
        })
    }

    /// Back to the state right after construction (filters re-initialise on the next sample,
    /// integrators zero, held inputs forgotten).
    pub fn reset(&mut self) {
        #[cfg(feature = "adaptive")]
        let quad = self.quad.nominal();
        #[cfg(not(feature = "adaptive"))]
        let quad = self.quad;
        if let Ok(fresh) = Controller::new(quad, self.gains, self.config) {
            *self = fresh;
        }
    }

    /// The vehicle model (with adaptive INDI: carrying the estimated G1 scales).
    pub fn quad(&self) -> &Quadrotor<T> {
        &self.quad
    }
    /// The gains.
    pub fn gains(&self) -> &Gains<T> {
        &self.gains
    }
    /// The configuration.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }
    /// Heading state of the quaternion law (chart and offset, [`crate::hopf`]); it follows the
    /// reference only, so a simulator can evaluate the reference heading ψ_c = ψ_ref + o.
    pub fn heading(&self) -> &HeadingChart<T> {
        &self.heading
    }
    /// Integrator state of eq. (35).
    pub fn motor_integrals(&self) -> &Vector4<T> {
        self.motor_ctrl.integral()
    }

    /// Screens every channel and replaces invalid ones by their last valid value. Out of line:
    /// inlined, the step took 2 KB more flash on the M4F (LLVM inlines the rest of the step
    /// differently), for 16 fewer instructions per step.
    #[inline(never)]
    fn validate_inputs(&mut self, m: &Measurement<T>, r: &FlatOutput<T>) -> u8 {
        use crate::{all_finite, max_abs};
        let h = &mut self.held;
        let mut bad = 0u8;
        let w_lim = self.quad.omega_bounds().1 * c::<T>(10.0);
        let ok_pos = all_finite(&m.position_m);
        let ok_vel = all_finite(&m.velocity_m_s);
        let ok_rot = all_finite(&m.rotation)
            && orthonormality_error(&m.rotation) <= c::<T>(ROTATION_TOLERANCE);
        let ok_gyro = all_finite(&m.gyro_rad_s) && max_abs(&m.gyro_rad_s) <= c::<T>(100.0);
        let ok_acc = all_finite(&m.accel_m_s2) && max_abs(&m.accel_m_s2) <= c::<T>(1000.0);
        let ok_mot = all_finite(&m.motor_speeds_rad_s) && max_abs(&m.motor_speeds_rad_s) <= w_lim;
        let ok_ref = r.is_finite();
        macro_rules! take {
            ($ok:expr, $bit:expr, $dst:expr, $src:expr) => {
                if $ok {
                    $dst = $src;
                } else {
                    bad |= $bit;
                }
            };
        }
        take!(ok_pos, channel::POSITION, h.meas.position_m, m.position_m);
        take!(
            ok_vel,
            channel::VELOCITY,
            h.meas.velocity_m_s,
            m.velocity_m_s
        );
        take!(ok_rot, channel::ROTATION, h.meas.rotation, m.rotation);
        take!(ok_gyro, channel::GYRO, h.meas.gyro_rad_s, m.gyro_rad_s);
        take!(ok_acc, channel::ACCEL, h.meas.accel_m_s2, m.accel_m_s2);
        take!(
            ok_mot,
            channel::MOTORS,
            h.meas.motor_speeds_rad_s,
            m.motor_speeds_rad_s
        );
        take!(ok_ref, channel::REFERENCE, h.reference, *r);
        bad
    }

    /// One control step: Table I top to bottom, assuming the nominal period 1/rate_hz. Never
    /// panics; every output is finite and ζ ∈ [ζ_min, ζ_max]. See `docs/controller-step.md`.
    pub fn step(
        &mut self,
        measurement: &Measurement<T>,
        reference: &FlatOutput<T>,
    ) -> ControlOutput<T> {
        self.step_dt(measurement, reference, self.dt_s)
    }

    /// One control step with the measured time since the previous step `dt_s` (jitter, a
    /// missed deadline). The eq. (35) integrator integrates over the measured dt; the filters
    /// keep their design period (their coefficients are fixed, as on a flight computer).
    /// A dt that is not finite, ≤ 0, or more than 10× the nominal period is rejected: the
    /// nominal period is used and `Status::dt_rejected` is set.
    ///
    /// The step reads as Table I, one method per row ([`rows`](self) in `pipeline/rows.rs`).
    pub fn step_dt(
        &mut self,
        measurement: &Measurement<T>,
        reference: &FlatOutput<T>,
        dt_s: T,
    ) -> ControlOutput<T> {
        let dt_ok = dt_s.is_finite() && dt_s > T::zero() && dt_s <= self.dt_s * c::<T>(10.0);
        let dt_step = if dt_ok { dt_s } else { self.dt_s };
        let invalid = self.validate_inputs(measurement, reference);
        self.invalid_count = if invalid == 0 {
            0
        } else {
            self.invalid_count.saturating_add(1)
        };
        let failsafe = self.invalid_count >= self.config.max_invalid_steps;
        // The reference the rows use: this step's when valid (no copy), else the held one.
        let held_ref;
        let r = if invalid & channel::REFERENCE == 0 {
            reference
        } else {
            held_ref = self.held.reference;
            &held_ref
        };

        let (m, latency_uncompensated) = self.latency_row(measurement.mocap_age_s, dt_step);
        let lpf = self.lpf_row(&m);
        #[cfg(feature = "adaptive")]
        if self.config.adapt_effectiveness {
            self.adaptation_row(&lpf, invalid != 0 || failsafe);
        }
        let pos = self.position_row(&m, r, &lpf);
        let lin = self.linear_accel_row(&m, &lpf, &pos);
        let att = self.attitude_row(&m, r, &lpf, &lin, dt_step);
        let ang = self.angular_accel_row(&lpf, &lin, &att);
        let inv = self.allocation_row(&ang, &lin, &lpf, failsafe);
        let pwm = self.motor_row(&inv, &m, dt_step, !failsafe);
        #[cfg(feature = "adaptive")]
        if self.config.adapt_effectiveness {
            if self.config.adaptive.estimate_motor_lag {
                self.motor_lag_row(&lpf, &pwm.pwm, invalid != 0 || failsafe);
            }
            self.last_saturated = inv.saturated != 0 || pwm.saturated != 0;
        }
        #[cfg(feature = "adaptive")]
        let est = self.adaptive.estimate();

        ControlOutput {
            pwm: pwm.pwm,
            motor_speed_cmd_rad_s: inv.omega_c,
            thrust_cmd_n: if lin.thrust_c.is_finite() {
                lin.thrust_c
            } else {
                T::zero()
            },
            moment_cmd_nm: sanitize3(ang.mu_c),
            accel_cmd_m_s2: sanitize3(pos.a_c),
            thrust_vector_cmd_m_s2: sanitize3(lin.t_c),
            attitude_cmd: match att.attitude_cmd {
                AttitudeCommand::Euler(xi) => AttitudeCommand::Euler(sanitize3(xi)),
                // R_c is built from unit vectors and sin/cos; a non-finite one (never seen)
                // reads as the identity, so that every output stays finite.
                AttitudeCommand::Rotation(r) => {
                    AttitudeCommand::Rotation(if crate::all_finite(&r) {
                        r
                    } else {
                        Matrix3::identity()
                    })
                }
            },
            attitude_error_rad: sanitize3(att.attitude_error_rad),
            xi_ref_dot_rad_s: sanitize3(att.xi_ref_dot),
            xi_ref_ddot_rad_s2: sanitize3(att.xi_ref_ddot),
            omega_ref_rad_s: sanitize3(att.omega_ref),
            omega_ref_dot_rad_s2: sanitize3(att.omega_ref_dot),
            angular_accel_cmd_rad_s2: sanitize3(att.omega_dot_c),
            f_ext_est_n: sanitize3(lin.f_ext),
            mu_ext_est_nm: sanitize3(ang.mu_ext),
            position_est_m: sanitize3(m.position_m),
            velocity_est_m_s: sanitize3(m.velocity_m_s),
            #[cfg(feature = "adaptive")]
            effectiveness_est: est.thrust_scale,
            #[cfg(feature = "adaptive")]
            torque_effectiveness_est: est.torque_scale,
            #[cfg(feature = "adaptive")]
            j_rz_scale_est: est.j_rz_scale,
            #[cfg(feature = "adaptive")]
            motor_time_constant_est_s: *self.motor_lag.estimate_s(),
            status: Status {
                saturated_motors: inv.saturated,
                pwm_saturated: pwm.saturated,
                newton_iterations: inv.iterations,
                newton_residual: if inv.residual.is_finite() {
                    inv.residual
                } else {
                    T::max_value().unwrap_or(T::one())
                },
                newton_converged: inv.converged,
                invalid_inputs: invalid,
                invalid_count: self.invalid_count,
                failsafe,
                flatness_degenerate: att.degenerate,
                allocation_priority: inv.priority,
                dt_rejected: !dt_ok,
                latency_uncompensated,
            },
        }
    }
}
