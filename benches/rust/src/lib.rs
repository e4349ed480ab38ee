//! Fixtures shared by the criterion benches (`benches/`) and the callgrind driver
//! (`src/bin/step_count.rs`) of indiquad.
//!
//! Every benchmark input comes from a real closed-loop flight: the paper's eq. (36) trajectory
//! (k = 0.9, one seed) flown in the realistic plant of `indi-sim` ([`Scenario::default`]),
//! recorded at the controller rate. Replaying the recorded measurements into a fresh
//! controller reproduces the flight's controller outputs exactly (the controller is
//! deterministic), so the benchmarked step sees flight-like inputs — tilts up to ~55°, moving
//! motors, sensor noise — not a constant hover. The per-stage inputs are obtained by running
//! the stage functions of `indi-core` in the order of `Controller::step` over the same data.
use indi_core::allocation::NewtonSettings;
use indi_core::filter::{Butterworth2Coeffs, FilterBank};
use indi_core::kinematics::euler_from_rotation;
use indi_core::{
    c, linear_accel, position, ControlOutput, Controller, ControllerConfig, FlatOutput, Gains,
    Measurement, Quadrotor, QuadrotorParams, Real,
};
use indi_sim::{initial_state, Lissajous, Plant, PlantParams, Scenario, SensorSuite};
use nalgebra::{Matrix3, SVector, Vector3, Vector4};

/// Seed of the recorded flight.
pub const SEED: u64 = 7;
/// Trajectory speed parameter k of eq. (36) [rad/s] (Table II's 0.9 flights).
pub const K: f64 = 0.9;
/// Constant yaw rate of the recorded flight [rad/s] (Table II's "0.9; π/2" row).
pub const YAW_RATE: f64 = core::f64::consts::FRAC_PI_2;

/// One recorded controller step.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// What the controller got.
    pub measurement: Measurement<f64>,
    /// The reference (flat outputs of eq. (36) at t_k).
    pub reference: FlatOutput<f64>,
    /// What the controller of the flight output.
    pub output: ControlOutput<f64>,
}

/// A recorded closed-loop flight.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The scenario flown (controller model, gains, configuration, plant).
    pub scenario: Scenario,
    /// One entry per controller step (500 Hz).
    pub steps: Vec<Step>,
    /// The plant at t = 0 (clone it to replay [`Recording::pwm`]).
    pub plant0: Plant,
    /// The PWM applied at each plant step (1 kHz).
    pub pwm: Vec<Vector4<f64>>,
}

/// The trajectory of the recording.
pub fn trajectory() -> Lissajous {
    // k = 0.9 is a valid, finite parameter set: `paper` cannot fail here.
    Lissajous::paper(K, YAW_RATE).unwrap_or_else(|e| panic!("Lissajous: {e}"))
}

/// Flies [`trajectory`] for `duration_s` in the realistic plant (seed [`SEED`]) exactly as
/// `indi_sim::Scenario::simulate` does (controller at 500 Hz, plant at 1 kHz, sensors sample-and-hold)
/// and records every controller step and every plant-step PWM.
pub fn record_flight(duration_s: f64) -> Recording {
    let scenario = Scenario::default();
    let traj = trajectory();
    let fc = scenario.controller.rate_hz;
    let sub = (scenario.plant.plant_rate_hz / fc).round() as usize;
    let g = scenario.plant.gravity_m_s2;
    let mut ctrl = Controller::new(scenario.quad, scenario.gains, scenario.controller)
        .unwrap_or_else(|e| panic!("controller: {e}"));
    let params = PlantParams::new(scenario.quad.params(), &scenario.perturbation)
        .unwrap_or_else(|e| panic!("plant params: {e}"));
    let x0 = initial_state(
        &traj,
        &params,
        g,
        SensorSuite::initial_rotor_angles(SEED),
        indi_core::AttitudeLaw::default(),
    );
    let plant0 = Plant::new(params, &scenario.plant, scenario.quad.params(), x0, SEED)
        .unwrap_or_else(|e| panic!("plant: {e}"));
    let mut p = plant0.clone();
    let mut sensors =
        SensorSuite::new(&scenario.plant, SEED, &p).unwrap_or_else(|e| panic!("sensors: {e}"));
    let n = (duration_s * fc).round() as usize;
    let mut steps = Vec::with_capacity(n);
    let mut pwm = Vec::with_capacity(n * sub);
    for k in 0..n {
        let reference = indi_sim::Trajectory::flat_output(&traj, k as f64 / fc);
        let measurement = sensors.measurement();
        let output = ctrl.step(&measurement, &reference);
        steps.push(Step {
            measurement,
            reference,
            output,
        });
        for _ in 0..sub {
            p.step(&output.pwm);
            sensors.update(&p);
            pwm.push(output.pwm);
        }
    }
    Recording {
        scenario,
        steps,
        plant0,
        pwm,
    }
}

#[inline]
fn cv3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(c::<T>)
}

/// The measurement in scalar type `T`.
pub fn cast_measurement<T: Real>(m: &Measurement<f64>) -> Measurement<T> {
    Measurement {
        position_m: cv3(&m.position_m),
        velocity_m_s: cv3(&m.velocity_m_s),
        rotation: m.rotation.map(c::<T>),
        gyro_rad_s: cv3(&m.gyro_rad_s),
        accel_m_s2: cv3(&m.accel_m_s2),
        motor_speeds_rad_s: m.motor_speeds_rad_s.map(c::<T>),
        mocap_age_s: c::<T>(m.mocap_age_s),
    }
}

/// The flat outputs in scalar type `T`.
pub fn cast_flat<T: Real>(r: &FlatOutput<f64>) -> FlatOutput<T> {
    FlatOutput {
        position_m: cv3(&r.position_m),
        velocity_m_s: cv3(&r.velocity_m_s),
        acceleration_m_s2: cv3(&r.acceleration_m_s2),
        jerk_m_s3: cv3(&r.jerk_m_s3),
        snap_m_s4: cv3(&r.snap_m_s4),
        yaw_rad: c::<T>(r.yaw_rad),
        yaw_rate_rad_s: c::<T>(r.yaw_rate_rad_s),
        yaw_acc_rad_s2: c::<T>(r.yaw_acc_rad_s2),
    }
}

/// The paper's vehicle, gains and 500 Hz configuration in scalar type `T` (what a flight
/// computer would build), calibrated to the realistic plant's timing as `Scenario::default`
/// is (latency compensation and INDI alignment on, as in every simulated flight).
pub fn setup<T: Real>() -> (Quadrotor<T>, Gains<T>, ControllerConfig<T>) {
    let quad = Quadrotor::new(QuadrotorParams::paper_default().cast::<T>())
        .unwrap_or_else(|e| panic!("quad: {e}"));
    let gains = Gains::paper_default().cast::<T>();
    let timed = Scenario::default().controller;
    let config = ControllerConfig {
        mocap_latency_s: c::<T>(timed.mocap_latency_s),
        mocap_velocity_lag_s: c::<T>(timed.mocap_velocity_lag_s),
        imu_delay_s: c::<T>(timed.imu_delay_s),
        encoder_delay_s: c::<T>(timed.encoder_delay_s),
        ..ControllerConfig::default_for_rate(c::<T>(500.0))
    };
    (quad, gains, config)
}

/// A fresh controller in scalar type `T` (see [`setup`]).
pub fn controller<T: Real>() -> Controller<T> {
    let (q, g, cfg) = setup::<T>();
    Controller::new(q, g, cfg).unwrap_or_else(|e| panic!("controller: {e}"))
}

/// The recorded (measurement, reference) sequence in scalar type `T`.
pub fn inputs<T: Real>(rec: &Recording) -> Vec<(Measurement<T>, FlatOutput<T>)> {
    rec.steps
        .iter()
        .map(|s| (cast_measurement(&s.measurement), cast_flat(&s.reference)))
        .collect()
}

/// The inputs of every Table I stage at one step of the recorded flight (scalar type `T`).
#[derive(Debug, Clone, Copy)]
pub struct StageInputs<T: Real> {
    /// LPF input: accelerometer then gyro.
    pub imu_in: SVector<T, 6>,
    /// LPF input: motor speeds.
    pub motor_in: Vector4<T>,
    /// R.
    pub rotation: Matrix3<T>,
    /// Filtered specific force a_f^b (eq. 16 input).
    pub a_f_body: Vector3<T>,
    /// x, v.
    pub position_m: Vector3<T>,
    /// v.
    pub velocity_m_s: Vector3<T>,
    /// The reference (eq. 17, flatness inputs).
    pub reference: FlatOutput<T>,
    /// a_f (eq. 16 output).
    pub a_f: Vector3<T>,
    /// a_c (eq. 17 output).
    pub a_c: Vector3<T>,
    /// τ_f.
    pub tau_f: T,
    /// b_z.
    pub b_z: Vector3<T>,
    /// ξ.
    pub xi: Vector3<T>,
    /// ξ_c (eqs. 22, 23 output).
    pub xi_c: Vector3<T>,
    /// ξ̇_ref (eq. 10 output).
    pub xi_ref_dot: Vector3<T>,
    /// ξ̈_ref (eq. 13 output).
    pub xi_ref_ddot: Vector3<T>,
    /// Ω_f.
    pub gyro_f: Vector3<T>,
    /// Ω̇_f.
    pub gyro_dot_f: Vector3<T>,
    /// μ_f (eq. 31).
    pub mu_f: Vector3<T>,
    /// Ω̇_c (eq. 30 output).
    pub omega_dot_c: Vector3<T>,
    /// μ_c (eq. 33 output).
    pub mu_c: Vector3<T>,
    /// T_c (eq. 21 output).
    pub thrust_c: T,
    /// ω_f.
    pub omega_f: Vector4<T>,
    /// ω̇_f.
    pub omega_dot_f: Vector4<T>,
    /// ω_c (eq. 34 output).
    pub omega_c: Vector4<T>,
    /// Unfiltered motor speeds (eq. 35 input).
    pub omega_meas: Vector4<T>,
}

/// The Newton settings `Controller::step` uses for `cfg`.
pub fn newton_settings<T: Real>(cfg: &ControllerConfig<T>) -> NewtonSettings<T> {
    NewtonSettings {
        max_iter: cfg.newton_max_iter,
        tol: cfg.newton_tol,
        full_newton: cfg.features.newton_inversion,
        prioritize: cfg.features.saturation_priority,
    }
}

/// Replays the recorded flight into a fresh `Controller<T>` and returns each stage's inputs per
/// step: the intermediate commands (a_c, ξ_c, ξ̇_ref, ξ̈_ref, Ω̇_c, μ_c, T_c, ω_c) are the ones
/// that controller output, the filtered signals come from filter banks stepped alongside it
/// (every input of the recording is valid, so no channel is held and the filters see what the
/// controller's filters see).
pub fn stage_inputs<T: Real>(rec: &Recording) -> Vec<StageInputs<T>> {
    let (q, _, cfg) = setup::<T>();
    let coeffs = Butterworth2Coeffs::new(cfg.filter_cutoff_rad_s, cfg.rate_hz)
        .unwrap_or_else(|e| panic!("filter: {e}"));
    let mut imu_f = FilterBank::<T, 6>::new(coeffs);
    let mut mot_f = FilterBank::<T, 4>::new(coeffs);
    let mut ctrl = controller::<T>();
    let g = cfg.gravity_m_s2;
    inputs::<T>(rec)
        .into_iter()
        .map(|(m, r)| {
            let out = ctrl.step(&m, &r);
            let imu_in = SVector::<T, 6>::from_fn(|i, _| {
                if i < 3 {
                    m.accel_m_s2[i]
                } else {
                    m.gyro_rad_s[i - 3]
                }
            });
            let (y, yd) = imu_f.step(&imu_in);
            let (omega_f, omega_dot_f) = mot_f.step(&m.motor_speeds_rad_s);
            let a_f_body = y.fixed_rows::<3>(0).into_owned();
            let (mu_f, thrust_f) = q.wrench(&omega_f, &omega_dot_f);
            StageInputs {
                imu_in,
                motor_in: m.motor_speeds_rad_s,
                rotation: m.rotation,
                a_f_body,
                position_m: m.position_m,
                velocity_m_s: m.velocity_m_s,
                reference: r,
                a_f: position::accel_inertial(&m.rotation, &a_f_body, g),
                a_c: out.accel_cmd_m_s2,
                tau_f: thrust_f / q.mass_kg(),
                b_z: linear_accel::body_z(&m.rotation),
                xi: euler_from_rotation(&m.rotation),
                xi_c: out.attitude_cmd_rad(),
                xi_ref_dot: out.xi_ref_dot_rad_s,
                xi_ref_ddot: out.xi_ref_ddot_rad_s2,
                gyro_f: y.fixed_rows::<3>(3).into_owned(),
                gyro_dot_f: yd.fixed_rows::<3>(3).into_owned(),
                mu_f,
                omega_dot_c: out.angular_accel_cmd_rad_s2,
                mu_c: out.moment_cmd_nm,
                thrust_c: out.thrust_cmd_n,
                omega_f,
                omega_dot_f,
                omega_c: out.motor_speed_cmd_rad_s,
                omega_meas: m.motor_speeds_rad_s,
            }
        })
        .collect()
}

/// A command beyond the vehicle's reach: 32 N of thrust (the rotors give 28.8 N at ω_max) with
/// large roll, pitch and yaw moments, from hover speeds. Eq. (34) saturates, the saturation
/// priority gives up yaw and thrust, and Newton is solved a second time.
pub fn saturated_command<T: Real>() -> (Vector3<T>, T, Vector4<T>) {
    let (q, _, cfg) = setup::<T>();
    let w_h = q.hover_speed_rad_s(cfg.gravity_m_s2);
    (
        Vector3::new(c::<T>(0.35), c::<T>(-0.3), c::<T>(0.06)),
        c::<T>(-32.0),
        Vector4::repeat(w_h),
    )
}

/// `size_of` of the controller state in both scalar types, as `(f32, f64)` bytes.
pub fn controller_sizes() -> (usize, usize) {
    (
        core::mem::size_of::<Controller<f32>>(),
        core::mem::size_of::<Controller<f64>>(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use indi_core::allocation;

    #[test]
    fn replay_reproduces_the_recorded_flight() {
        let rec = record_flight(0.5);
        let mut ctrl = Controller::new(
            rec.scenario.quad,
            rec.scenario.gains,
            rec.scenario.controller,
        )
        .unwrap();
        for s in &rec.steps {
            assert_eq!(ctrl.step(&s.measurement, &s.reference), s.output);
        }
        assert_eq!(rec.pwm.len(), 2 * rec.steps.len());
    }

    #[test]
    fn stage_inputs_rebuild_the_inversion() {
        // Eq. (34) on the stage inputs gives the controller's motor speed command: the filter
        // banks beside the controller see what its own filters see.
        let rec = record_flight(0.5);
        let (q, _, cfg) = setup::<f64>();
        let dt34 = q.params().motor_time_constant_s;
        for x in stage_inputs::<f64>(&rec) {
            let inv = allocation::invert(
                &q,
                &x.mu_c,
                x.thrust_c,
                &x.omega_f,
                dt34,
                &newton_settings(&cfg),
            );
            assert_eq!(inv.omega_c, x.omega_c);
        }
    }

    #[test]
    fn saturated_case_saturates() {
        let (q, _, cfg) = setup::<f64>();
        let (mu, t, w) = saturated_command::<f64>();
        let inv = allocation::invert(
            &q,
            &mu,
            t,
            &w,
            q.params().motor_time_constant_s,
            &newton_settings(&cfg),
        );
        assert_ne!(inv.saturated, 0);
        assert_ne!(inv.priority, 0);
    }
}
