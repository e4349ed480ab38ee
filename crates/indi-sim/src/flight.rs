//! The log of a closed-loop flight: one row per controller step, time-aligned columns.
//!
//! Row k is taken at `t_k = k / controller_rate` (k = 0 .. N−1) right after the controller
//! step at t_k: the reference at t_k, the true state at t_k, the sensor readings the controller
//! was given at t_k, the commands it output at t_k (applied over [t_k, t_{k+1})), the true motor
//! speeds and the battery voltage at t_k, and the controller's status flags.
//! Vectors are stored as `[f64; 3]`, motor quantities as `[f64; 4]` (order of eq. (6)),
//! quaternions as `[w, x, y, z]`, Euler angles ZYX `[φ, θ, ψ]`.
use core::fmt;

use crate::metrics::Metrics;

/// A closed-loop flight log.
#[derive(Clone, Default, PartialEq)]
pub struct Flight {
    /// Controller rate \[Hz\].
    pub controller_rate_hz: f64,
    /// Plant rate \[Hz\].
    pub plant_rate_hz: f64,
    /// Requested duration \[s\].
    pub duration_s: f64,
    /// Master seed.
    pub seed: u64,

    /// t_k \[s\].
    pub time_s: Vec<f64>,
    /// x_ref \[m\].
    pub ref_position_m: Vec<[f64; 3]>,
    /// v_ref \[m/s\].
    pub ref_velocity_m_s: Vec<[f64; 3]>,
    /// a_ref \[m/s²\].
    pub ref_acceleration_m_s2: Vec<[f64; 3]>,
    /// ψ_ref \[rad\] (as given by the trajectory, not wrapped).
    pub ref_yaw_rad: Vec<f64>,
    /// The reference heading as the attitude law defines yaw \[rad\]: ψ_ref (Euler law);
    /// ψ_c = ψ_ref + o on the Hopf chart of the reference (quaternion law, `indi_core::hopf`).
    pub ref_heading_rad: Vec<f64>,
    /// The true attitude's heading in the same definition \[rad\]: its ZYX ψ (Euler law); its
    /// Hopf heading on the reference's chart (quaternion law), defined at any pitch.
    pub heading_rad: Vec<f64>,

    /// True position \[m\].
    pub position_m: Vec<[f64; 3]>,
    /// True velocity \[m/s\].
    pub velocity_m_s: Vec<[f64; 3]>,
    /// True attitude quaternion \[w, x, y, z\] (body → inertial).
    pub quaternion_wxyz: Vec<[f64; 4]>,
    /// True ZYX Euler angles \[φ, θ, ψ\] \[rad\].
    pub euler_rad: Vec<[f64; 3]>,
    /// True body rates Ω \[rad/s\].
    pub body_rate_rad_s: Vec<[f64; 3]>,
    /// True linear acceleration v̇ \[m/s²\] (from the state derivative).
    pub acceleration_m_s2: Vec<[f64; 3]>,
    /// True motor speeds ω \[rad/s\].
    pub motor_speed_rad_s: Vec<[f64; 4]>,
    /// Battery terminal voltage \[V\].
    pub battery_voltage_v: Vec<f64>,
    /// Wind velocity \[m/s\].
    pub wind_m_s: Vec<[f64; 3]>,

    /// Position given to the controller (mocap) \[m\].
    pub meas_position_m: Vec<[f64; 3]>,
    /// Velocity given to the controller (mocap) \[m/s\].
    pub meas_velocity_m_s: Vec<[f64; 3]>,
    /// Attitude given to the controller (mocap), as ZYX Euler angles \[rad\].
    pub meas_euler_rad: Vec<[f64; 3]>,
    /// Gyro reading \[rad/s\].
    pub meas_gyro_rad_s: Vec<[f64; 3]>,
    /// Accelerometer reading \[m/s²\].
    pub meas_accel_m_s2: Vec<[f64; 3]>,
    /// Encoder readings \[rad/s\].
    pub meas_motor_speed_rad_s: Vec<[f64; 4]>,

    /// PWM duties ζ (eq. 35).
    pub cmd_pwm: Vec<[f64; 4]>,
    /// Motor speed commands ω_c \[rad/s\] (eq. 34).
    pub cmd_motor_speed_rad_s: Vec<[f64; 4]>,
    /// Thrust command T_c \[N\] (negative, eq. 21).
    pub cmd_thrust_n: Vec<f64>,
    /// Moment command μ_c \[N·m\] (eq. 33).
    pub cmd_moment_nm: Vec<[f64; 3]>,
    /// Acceleration command a_c \[m/s²\] (eq. 17).
    pub cmd_accel_m_s2: Vec<[f64; 3]>,
    /// Attitude command ξ_c \[rad\] (eqs. 22, 23).
    pub cmd_attitude_rad: Vec<[f64; 3]>,
    /// Angular acceleration command Ω̇_c \[rad/s²\] (eq. 30).
    pub cmd_angular_accel_rad_s2: Vec<[f64; 3]>,
    /// Controller's external force estimate f_ext \[N\] (eq. 18).
    pub f_ext_est_n: Vec<[f64; 3]>,
    /// Estimated thrust effectiveness η_i per rotor (scale on k_τ,i; 1 without adaptation).
    pub effectiveness_est: Vec<[f64; 4]>,
    /// Estimated drag-torque effectiveness ζ_i per rotor (scale on k_μz,i).
    pub torque_effectiveness_est: Vec<[f64; 4]>,
    /// Estimated scale on J_rz.
    pub j_rz_scale_est: Vec<f64>,

    /// Status: motors at a speed bound in eq. (34) (bit i = motor i+1).
    pub status_saturated_motors: Vec<u8>,
    /// Status: PWM clipped in eq. (35) (bit mask).
    pub status_pwm_saturated: Vec<u8>,
    /// Status: Newton iterations.
    pub status_newton_iterations: Vec<u8>,
    /// Status: Newton converged.
    pub status_newton_converged: Vec<bool>,
    /// Status: invalid input channels (bit mask).
    pub status_invalid_inputs: Vec<u8>,
    /// Status: failsafe command output.
    pub status_failsafe: Vec<bool>,
    /// Status: flatness feed-forward degenerate.
    pub status_flatness_degenerate: Vec<bool>,
    /// Status: the mocap sample was used without latency compensation (older than the
    /// controller's IMU history, or at the start before the history fills).
    pub status_latency_uncompensated: Vec<bool>,

    /// Table II metrics over the whole log (see [`Metrics`]).
    pub metrics: Metrics,
}

impl Flight {
    /// An empty log with room for `n` rows in every column (no reallocation while flying).
    pub fn with_capacity(n: usize) -> Self {
        Flight {
            time_s: Vec::with_capacity(n),
            ref_position_m: Vec::with_capacity(n),
            ref_velocity_m_s: Vec::with_capacity(n),
            ref_acceleration_m_s2: Vec::with_capacity(n),
            ref_yaw_rad: Vec::with_capacity(n),
            ref_heading_rad: Vec::with_capacity(n),
            heading_rad: Vec::with_capacity(n),
            position_m: Vec::with_capacity(n),
            velocity_m_s: Vec::with_capacity(n),
            quaternion_wxyz: Vec::with_capacity(n),
            euler_rad: Vec::with_capacity(n),
            body_rate_rad_s: Vec::with_capacity(n),
            acceleration_m_s2: Vec::with_capacity(n),
            motor_speed_rad_s: Vec::with_capacity(n),
            battery_voltage_v: Vec::with_capacity(n),
            wind_m_s: Vec::with_capacity(n),
            meas_position_m: Vec::with_capacity(n),
            meas_velocity_m_s: Vec::with_capacity(n),
            meas_euler_rad: Vec::with_capacity(n),
            meas_gyro_rad_s: Vec::with_capacity(n),
            meas_accel_m_s2: Vec::with_capacity(n),
            meas_motor_speed_rad_s: Vec::with_capacity(n),
            cmd_pwm: Vec::with_capacity(n),
            cmd_motor_speed_rad_s: Vec::with_capacity(n),
            cmd_thrust_n: Vec::with_capacity(n),
            cmd_moment_nm: Vec::with_capacity(n),
            cmd_accel_m_s2: Vec::with_capacity(n),
            cmd_attitude_rad: Vec::with_capacity(n),
            cmd_angular_accel_rad_s2: Vec::with_capacity(n),
            f_ext_est_n: Vec::with_capacity(n),
            effectiveness_est: Vec::with_capacity(n),
            torque_effectiveness_est: Vec::with_capacity(n),
            j_rz_scale_est: Vec::with_capacity(n),
            status_saturated_motors: Vec::with_capacity(n),
            status_pwm_saturated: Vec::with_capacity(n),
            status_newton_iterations: Vec::with_capacity(n),
            status_newton_converged: Vec::with_capacity(n),
            status_invalid_inputs: Vec::with_capacity(n),
            status_failsafe: Vec::with_capacity(n),
            status_flatness_degenerate: Vec::with_capacity(n),
            status_latency_uncompensated: Vec::with_capacity(n),
            ..Default::default()
        }
    }

    /// Rows logged.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// `true` if nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}

impl fmt::Debug for Flight {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Flight")
            .field("rows", &self.len())
            .field("controller_rate_hz", &self.controller_rate_hz)
            .field("duration_s", &self.duration_s)
            .field("seed", &self.seed)
            .field("metrics", &self.metrics)
            .finish_non_exhaustive()
    }
}
