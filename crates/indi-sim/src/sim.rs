//! The closed loop: trajectory → controller (at its rate) → plant (sub-stepped at the plant
//! rate) → sensors (each at its rate) → controller.
//!
//! ## How a flight starts
//! On the reference state at t = 0: position and velocity of the reference; attitude R_ref
//! from the thrust direction a_ref − g i_z and ψ_ref; body rates Ω_ref from the jerk
//! (eq. (9)); motor speeds that produce, with the **true** vehicle, the thrust m‖a_ref − g i_z‖
//! and the moment `J Ω̇_ref + Ω_ref × J Ω_ref` (Ω̇_ref by a one-sided finite difference,
//! drag at t = 0 not compensated); battery settled at that load; controller freshly
//! constructed (filters start at rest on their first sample, eq. (35) integrators zero);
//! every sensor takes its first sample at t = 0 (the mocap holds it until its first delayed
//! sample arrives).
//!
//! ## Timing
//! Controller step k at `t_k = k / f_c`, k = 0 .. N−1, `N = round(duration · f_c)`. Its PWM
//! reaches the ESC after `PlantOptions::actuator_delay_s` (compute + ESC update, default 1 ms):
//! at the first plant instant ≥ t_k + delay (resolution: the plant step), through a
//! [`crate::sensors::DelayLine`], and is held until the next command arrives; before the first
//! command arrives the ESC holds the initial motor speeds. With delay 0 the PWM is applied at
//! t_k and held for the `f_plant / f_c` plant steps to t_{k+1}. Sensors sample at plant
//! instants; the measurement of step k is that of the plant instant t_k (its `mocap_age_s` is
//! the time since the mocap sample in use arrived). One log row per controller step ([`Flight`]).
use indi_core::{
    AttitudeLaw, ControlOutput, Controller, ControllerConfig, FlatOutput, Gains, Measurement,
    Quadrotor,
};
use nalgebra::Vector3;

use crate::dynamics::PlantState;
use crate::error::{positive, SimError};
use crate::feasibility::check_feasibility;
use crate::flight::Flight;
use crate::math::{euler_zyx, quaternion_of_rotation, yaw_zyx};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::options::PlantOptions;
use crate::params::{Perturbation, PlantParams};
use crate::plant::Plant;
use crate::reference::reference_state;
use crate::suite::SensorSuite;
use crate::trajectory::Trajectory;

/// Largest number of controller steps (log rows) one flight may have (5·10⁶ ≈ 2.8 h at 500 Hz).
pub const MAX_STEPS: usize = 5_000_000;

/// Everything but the trajectory, the duration and the seed: the controller's vehicle model,
/// gains and configuration, the plant options and the plant's deviation from the model.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The controller's vehicle model (also the source of the true vehicle, perturbed).
    pub quad: Quadrotor<f64>,
    /// Controller gains.
    pub gains: Gains<f64>,
    /// Controller configuration (its `rate_hz` is the controller rate).
    pub controller: ControllerConfig<f64>,
    /// Plant options.
    pub plant: PlantOptions,
    /// True vehicle vs model.
    pub perturbation: Perturbation,
}

impl Default for Scenario {
    /// The paper's vehicle and gains at 500 Hz in the realistic plant with the typical
    /// perturbation, the controller calibrated with the plant's nominal timing
    /// ([`Scenario::with_nominal_timing`]).
    fn default() -> Self {
        Scenario {
            quad: Quadrotor::paper_default(),
            gains: Gains::paper_default(),
            controller: ControllerConfig::default_for_rate(500.0),
            plant: PlantOptions::default(),
            perturbation: Perturbation::default(),
        }
        .with_nominal_timing()
    }
}

impl Scenario {
    /// The controller's timing calibration (`mocap_latency_s`, `mocap_velocity_lag_s`,
    /// `imu_delay_s`, `encoder_delay_s` of [`ControllerConfig`]) set to the plant's nominal
    /// timing as read at the controller rate ([`crate::timing::nominal_timing_at`]): what a
    /// calibrated controller knows. Call again after changing the plant's timing; leaves the
    /// configuration unchanged if the plant options are invalid (the flight then reports them).
    pub fn with_nominal_timing(mut self) -> Self {
        if let Ok(t) =
            crate::timing::nominal_timing_at(&self.plant, &self.quad, self.controller.rate_hz)
        {
            self.controller.mocap_latency_s = t.mocap_latency_s;
            self.controller.mocap_velocity_lag_s = t.mocap_velocity_lag_s;
            self.controller.imu_delay_s = t.imu_delay_s;
            self.controller.encoder_delay_s = t.encoder_delay_s;
        }
        self
    }

    /// The paper's vehicle and gains at 500 Hz in the ideal plant, unperturbed (and the
    /// controller's timing calibration left at zero, as before the timing effects existed; the
    /// ideal plant's only delays are the sample-and-hold ages).
    pub fn ideal() -> Self {
        Scenario {
            quad: Quadrotor::paper_default(),
            gains: Gains::paper_default(),
            controller: ControllerConfig::default_for_rate(500.0),
            plant: PlantOptions::ideal(),
            perturbation: Perturbation::none(),
        }
    }

    /// Flies `traj` in closed loop for `duration_s` seconds (None: one lap,
    /// [`Trajectory::lap_time_s`]; required for non-periodic trajectories).
    ///
    /// * the controller is [`Scenario::quad`], [`Scenario::gains`], [`Scenario::controller`]
    ///   (its `rate_hz` is the controller rate);
    /// * the simulated world is [`Scenario::plant`] ([`PlantOptions::default`] is the realistic
    ///   plant), and the true vehicle differs from `quad` by [`Scenario::perturbation`];
    /// * `seed`: master seed of every random source; the log is bitwise reproducible for a seed.
    ///
    /// Before flight: options, rates (the plant rate must be an integer multiple of the
    /// controller rate) and the trajectory's feasibility ([`check_feasibility`]) are checked. The
    /// flight starts on the reference state (module documentation). Returns the log with the
    /// Table II [`Metrics`] over the whole flight, or [`SimError::Diverged`] (with the partial
    /// log) if the state became non-finite or the position error exceeded
    /// `plant.abort_position_error_m`.
    pub fn simulate<Tr: Trajectory + ?Sized>(
        &self,
        traj: &Tr,
        duration_s: Option<f64>,
        seed: u64,
    ) -> Result<Flight, SimError> {
        let run = Run::prepare(traj, self, self.duration(traj, duration_s)?, seed)?;
        let mut log = Flight::with_capacity(run.steps);
        run.header(&mut log);
        let stop = run.fly(traj, &mut log);
        log.metrics = Metrics::of_flight(&log, self.plant.gravity_m_s2);
        match stop {
            None => Ok(log),
            Some(stop) => Err(stop.error(log)),
        }
    }

    /// [`Scenario::simulate`] without the log: the same flight (bit for bit: same checks, same
    /// start, same random streams, same steps), of which only the Table II [`Metrics`] are
    /// accumulated row by row ([`MetricsAccumulator`]), so a flight of any length allocates
    /// nothing per step — what Monte-Carlo sweeps need. The metrics equal
    /// `simulate(..)?.metrics` exactly. On divergence the [`SimError::Diverged`] flight has no
    /// rows; its `metrics` are those up to the stop.
    pub fn simulate_metrics<Tr: Trajectory + ?Sized>(
        &self,
        traj: &Tr,
        duration_s: Option<f64>,
        seed: u64,
    ) -> Result<Metrics, SimError> {
        let run = Run::prepare(traj, self, self.duration(traj, duration_s)?, seed)?;
        let mut acc = MetricsAccumulator::new(self.plant.gravity_m_s2);
        let mut header = Flight::default();
        run.header(&mut header);
        match run.fly(traj, &mut acc) {
            None => Ok(acc.metrics()),
            Some(stop) => Err(stop.error(Flight {
                metrics: acc.metrics(),
                ..header
            })),
        }
    }

    /// `duration_s`, or one lap of a periodic trajectory.
    fn duration<Tr: Trajectory + ?Sized>(
        &self,
        traj: &Tr,
        duration_s: Option<f64>,
    ) -> Result<f64, SimError> {
        match duration_s {
            Some(d) => Ok(d),
            None => traj.lap_time_s().ok_or(SimError::MissingDuration),
        }
    }
}

/// The initial plant state on the reference at t = 0: [`state_on_reference`] at 0.
pub fn initial_state<Tr: Trajectory + ?Sized>(
    traj: &Tr,
    params: &PlantParams,
    gravity_m_s2: f64,
    rotor_angle_rad: nalgebra::Vector4<f64>,
    attitude: AttitudeLaw,
) -> PlantState {
    state_on_reference(traj, 0.0, params, gravity_m_s2, rotor_angle_rad, attitude).0
}

/// The plant state on the reference at `t_s` (position, velocity, attitude, body rates and the
/// motor speeds that give the reference thrust and the moment J Ω̇ + Ω × J Ω of the reference
/// angular acceleration), with the rotor angles `rotor_angle_rad`, and that angular
/// acceleration Ω̇_ref \[rad/s²\]. The attitude is the law's own definition of the reference
/// attitude: ZYX flatness (Euler law, Ω̇ by one-sided differences of step 1e-4 s), or the Hopf
/// chart's attitude with ψ_ref and the TCST eqs. (14), (15) (quaternion law, `indi_core::hopf`;
/// the north chart unless the reference is within 2.6° of upside down). The motor speeds are
/// the true vehicle's (`params`), bounded to [0, ω_max].
pub fn state_on_reference<Tr: Trajectory + ?Sized>(
    traj: &Tr,
    t_s: f64,
    params: &PlantParams,
    gravity_m_s2: f64,
    rotor_angle_rad: nalgebra::Vector4<f64>,
    attitude: AttitudeLaw,
) -> (PlantState, Vector3<f64>) {
    let f0 = traj.flat_output(t_s);
    let r0 = reference_state(&f0, gravity_m_s2);
    let (rotation, om, mut w_dot) = match attitude {
        AttitudeLaw::Euler => {
            let h = 1e-4;
            let w1 = reference_state(&traj.flat_output(t_s + h), gravity_m_s2).body_rate_rad_s;
            let w2 =
                reference_state(&traj.flat_output(t_s + 2.0 * h), gravity_m_s2).body_rate_rad_s;
            let w_dot = (w1 * 4.0 - r0.body_rate_rad_s * 3.0 - w2) / (2.0 * h);
            (r0.rotation, r0.body_rate_rad_s, w_dot)
        }
        AttitudeLaw::Quaternion => {
            use indi_core::hopf::{self, Chart, Heading};
            let mut t = f0.acceleration_m_s2;
            t[2] -= gravity_m_s2;
            let (b, _) = hopf::body_z_from_thrust(&t, &Vector3::z());
            let (_, north_ok) = hopf::tilt_frame(&b);
            let hd = Heading {
                chart: if north_ok { Chart::North } else { Chart::South },
                psi_rad: f0.yaw_rad,
                psi_dot_rad_s: f0.yaw_rate_rad_s,
                psi_ddot_rad_s2: f0.yaw_acc_rad_s2,
            };
            let r = hopf::reference(&t, &f0.jerk_m_s3, &f0.snap_m_s4, &hd, 1.0);
            (r.rotation, r.omega_ref, r.omega_ref_dot)
        }
    };
    if !w_dot.iter().all(|x| x.is_finite()) {
        w_dot = Vector3::zeros();
    }
    let j = &params.inertia_kg_m2;
    let moment = j * w_dot + om.cross(&(j * om));
    let thrust = params.mass_kg * r0.specific_thrust_m_s2;
    let state = PlantState {
        position_m: f0.position_m,
        velocity_m_s: f0.velocity_m_s,
        attitude: quaternion_of_rotation(&rotation),
        body_rate_rad_s: om,
        motor_speed_rad_s: params.speeds_for_wrench(&moment, thrust),
        rotor_angle_rad,
    };
    (state, w_dot)
}

/// Moves the start away from the reference: position by `initial_position_offset_m`, heading by
/// `initial_yaw_offset_rad` about the inertial z axis (velocity and body rates unchanged, so a
/// vehicle starting on a moving reference keeps its speed).
fn apply_initial_offset(x0: &mut PlantState, plant: &PlantOptions) {
    x0.position_m += plant.initial_position_offset_m;
    let q_yaw =
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), plant.initial_yaw_offset_rad);
    let q = q_yaw * nalgebra::UnitQuaternion::from_quaternion(x0.attitude);
    x0.attitude = q.into_inner();
    x0.velocity_m_s = q_yaw * x0.velocity_m_s;
}

fn check_rates(plant: &PlantOptions, ctrl: &ControllerConfig<f64>) -> Result<usize, SimError> {
    let fc = positive("controller.rate_hz", ctrl.rate_hz)?;
    if let Some(r) = plant.controller_rate_hz {
        if (r - fc).abs() > 1e-12 * fc {
            return Err(SimError::RateMismatch {
                name: "controller_rate_hz/ControllerConfig::rate_hz",
                fast_hz: r,
                slow_hz: fc,
            });
        }
    }
    let ratio = plant.plant_rate_hz / fc;
    let sub = ratio.round();
    if sub < 1.0 || (ratio - sub).abs() > 1e-9 * ratio {
        return Err(SimError::RateMismatch {
            name: "plant_rate_hz/controller_rate_hz",
            fast_hz: plant.plant_rate_hz,
            slow_hz: fc,
        });
    }
    Ok(sub as usize)
}

#[inline]
fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

#[inline]
fn v4(v: &nalgebra::Vector4<f64>) -> [f64; 4] {
    [v[0], v[1], v[2], v[3]]
}

/// Where and why [`Run::fly`] stopped a flight as diverged.
struct Stop {
    t_s: f64,
    position_error_m: f64,
}

impl Stop {
    /// [`SimError::Diverged`] carrying `flight` (the log, or only its header and metrics).
    fn error(self, flight: Flight) -> SimError {
        SimError::Diverged {
            t_s: self.t_s,
            position_error_m: self.position_error_m,
            flight: Box::new(flight),
        }
    }
}

/// What the closed loop hands to a [`Recorder`] after each controller step (the row of
/// [`Flight`] at t_k).
struct Row<'a> {
    t_s: f64,
    flat: &'a FlatOutput<f64>,
    /// (reference heading, true heading) as the attitude law defines yaw ([`Flight::heading_rad`]).
    heading_rad: (f64, f64),
    plant: &'a Plant,
    meas: &'a Measurement<f64>,
    out: &'a ControlOutput<f64>,
}

/// Where the rows of a flight go: a whole log ([`Flight`]) or only its metrics.
trait Recorder {
    fn record(&mut self, row: &Row<'_>);
}

impl Recorder for MetricsAccumulator {
    fn record(&mut self, row: &Row<'_>) {
        let x = row.plant.state();
        self.push(
            &v3(&row.flat.position_m),
            &v3(&x.position_m),
            row.heading_rad.0,
            row.heading_rad.1,
            &v3(&x.velocity_m_s),
            &v3(&row.plant.acceleration_m_s2()),
        );
    }
}

/// A flight set up and checked, not flown yet.
struct Run {
    controller: Controller<f64>,
    plant: Plant,
    sensors: SensorSuite,
    steps: usize,
    sub: usize,
    rate_hz: f64,
    plant_rate_hz: f64,
    abort_m: f64,
    duration_s: f64,
    seed: u64,
    actuator_delay_s: f64,
}

impl Run {
    /// (reference heading, true heading) of this step as the controller's attitude law defines
    /// yaw: ZYX under the Euler law; the Hopf heading on the reference's chart, with the
    /// controller's heading offset, under the quaternion law.
    fn headings(&self, flat: &FlatOutput<f64>, rot: &nalgebra::Matrix3<f64>) -> (f64, f64) {
        match self.controller.config().attitude {
            AttitudeLaw::Euler => (flat.yaw_rad, yaw_zyx(rot)),
            AttitudeLaw::Quaternion => {
                let h = self.controller.heading();
                let (psi, ok) = indi_core::hopf::heading_of(h.chart(), rot);
                let psi_c = flat.yaw_rad + h.offset_rad();
                (psi_c, if ok { psi } else { psi_c })
            }
        }
    }

    /// The checks and the start of [`Scenario::simulate`].
    fn prepare<Tr: Trajectory + ?Sized>(
        traj: &Tr,
        scenario: &Scenario,
        duration_s: f64,
        seed: u64,
    ) -> Result<Run, SimError> {
        let Scenario {
            quad,
            gains,
            controller: ctrl,
            plant,
            perturbation: perturb,
        } = scenario;
        // The plant as flown: stepped at least at the controller rate (then validated, so that
        // a sensor may be as fast as a controller that is faster than the nominal plant rate).
        let plant = &plant.at_controller_rate(ctrl.rate_hz);
        plant.validate()?;
        positive("duration_s", duration_s)?;
        let sub = check_rates(plant, ctrl)?;
        let fc = ctrl.rate_hz;
        let steps = (duration_s * fc).round().max(1.0);
        if steps > MAX_STEPS as f64 {
            return Err(SimError::InvalidArgument {
                name: "duration_s",
                value: duration_s,
            });
        }
        let controller = Controller::new(*quad, *gains, *ctrl)?;
        let params = PlantParams::new(quad.params(), perturb)?;
        let g = plant.gravity_m_s2;
        // The tilt limit guards the Euler law's singularity; the quaternion law has none.
        let mut limits = plant.feasibility;
        limits.limit_tilt &= ctrl.attitude == AttitudeLaw::Euler;
        check_feasibility(traj, quad, g, duration_s, &limits)?;

        let mut x0 = initial_state(
            traj,
            &params,
            g,
            SensorSuite::initial_rotor_angles(seed),
            ctrl.attitude,
        );
        apply_initial_offset(&mut x0, plant);
        let p = Plant::new(params, plant, quad.params(), x0, seed)?;
        let sensors = SensorSuite::new(plant, seed, &p)?;
        Ok(Run {
            controller,
            plant: p,
            sensors,
            steps: steps as usize,
            sub,
            rate_hz: fc,
            plant_rate_hz: plant.plant_rate_hz,
            abort_m: plant.abort_position_error_m,
            duration_s,
            seed,
            actuator_delay_s: plant.actuator_delay_s,
        })
    }

    /// The log's rates, duration and seed.
    fn header(&self, log: &mut Flight) {
        log.controller_rate_hz = self.rate_hz;
        log.plant_rate_hz = self.plant_rate_hz;
        log.duration_s = self.duration_s;
        log.seed = self.seed;
    }

    /// The closed loop; `Some` if it was stopped as diverged.
    fn fly<Tr: Trajectory + ?Sized, R: Recorder>(mut self, traj: &Tr, rec: &mut R) -> Option<Stop> {
        let delayed = self.actuator_delay_s > 0.0;
        let mut line = crate::sensors::DelayLine::new(self.rate_hz, self.actuator_delay_s);
        let mut esc_pwm: Option<nalgebra::Vector4<f64>> = None;
        for k in 0..self.steps {
            let t = k as f64 / self.rate_hz;
            let flat = traj.flat_output(t);
            let meas = self.sensors.measurement();
            let out = self.controller.step(&meas, &flat);
            let x = *self.plant.state();
            let pos_err = (flat.position_m - x.position_m).norm();
            rec.record(&Row {
                t_s: t,
                flat: &flat,
                heading_rad: self.headings(&flat, &x.rotation()),
                plant: &self.plant,
                meas: &meas,
                out: &out,
            });
            if !x.is_finite() || !pos_err.is_finite() || pos_err > self.abort_m {
                return Some(Stop {
                    t_s: t,
                    position_error_m: pos_err,
                });
            }
            if delayed {
                line.push(t + self.actuator_delay_s, out.pwm);
                for _ in 0..self.sub {
                    if let Some(p) = line.pop_due(self.plant.time_s()) {
                        esc_pwm = Some(p);
                    }
                    match &esc_pwm {
                        Some(p) => self.plant.step(p),
                        None => self.plant.step_hold(),
                    }
                    self.sensors.update(&self.plant);
                }
            } else {
                for _ in 0..self.sub {
                    self.plant.step(&out.pwm);
                    self.sensors.update(&self.plant);
                }
            }
        }
        None
    }
}

/// The whole log: one row per controller step.
impl Recorder for Flight {
    fn record(&mut self, row: &Row<'_>) {
        let (log, flat, p, meas, out) = (self, row.flat, row.plant, row.meas, row.out);
        let x = p.state();
        let r = x.rotation();
        let q = &x.attitude;
        log.time_s.push(row.t_s);
        log.ref_position_m.push(v3(&flat.position_m));
        log.ref_velocity_m_s.push(v3(&flat.velocity_m_s));
        log.ref_acceleration_m_s2.push(v3(&flat.acceleration_m_s2));
        log.ref_yaw_rad.push(flat.yaw_rad);
        log.ref_heading_rad.push(row.heading_rad.0);
        log.heading_rad.push(row.heading_rad.1);
        log.position_m.push(v3(&x.position_m));
        log.velocity_m_s.push(v3(&x.velocity_m_s));
        log.quaternion_wxyz.push([q.w, q.i, q.j, q.k]);
        log.euler_rad.push(v3(&euler_zyx(&r)));
        log.body_rate_rad_s.push(v3(&x.body_rate_rad_s));
        log.acceleration_m_s2.push(v3(&p.acceleration_m_s2()));
        log.motor_speed_rad_s.push(v4(&x.motor_speed_rad_s));
        log.battery_voltage_v.push(p.battery_voltage_v());
        log.wind_m_s.push(v3(&p.wind_m_s()));
        log.meas_position_m.push(v3(&meas.position_m));
        log.meas_velocity_m_s.push(v3(&meas.velocity_m_s));
        log.meas_euler_rad.push(v3(&euler_zyx(&meas.rotation)));
        log.meas_gyro_rad_s.push(v3(&meas.gyro_rad_s));
        log.meas_accel_m_s2.push(v3(&meas.accel_m_s2));
        log.meas_motor_speed_rad_s
            .push(v4(&meas.motor_speeds_rad_s));
        log.cmd_pwm.push(v4(&out.pwm));
        log.cmd_motor_speed_rad_s
            .push(v4(&out.motor_speed_cmd_rad_s));
        log.cmd_thrust_n.push(out.thrust_cmd_n);
        log.cmd_moment_nm.push(v3(&out.moment_cmd_nm));
        log.cmd_accel_m_s2.push(v3(&out.accel_cmd_m_s2));
        log.cmd_attitude_rad.push(v3(&out.attitude_cmd_rad()));
        log.cmd_angular_accel_rad_s2
            .push(v3(&out.angular_accel_cmd_rad_s2));
        log.f_ext_est_n.push(v3(&out.f_ext_est_n));
        log.effectiveness_est.push(v4(&out.effectiveness_est));
        log.torque_effectiveness_est
            .push(v4(&out.torque_effectiveness_est));
        log.j_rz_scale_est.push(out.j_rz_scale_est);
        log.motor_time_constant_est_s
            .push(v4(&out.motor_time_constant_est_s));
        let s = &out.status;
        log.status_saturated_motors.push(s.saturated_motors);
        log.status_pwm_saturated.push(s.pwm_saturated);
        log.status_newton_iterations.push(s.newton_iterations);
        log.status_newton_converged.push(s.newton_converged);
        log.status_invalid_inputs.push(s.invalid_inputs);
        log.status_failsafe.push(s.failsafe);
        log.status_flatness_degenerate.push(s.flatness_degenerate);
        log.status_latency_uncompensated
            .push(s.latency_uncompensated);
    }
}
