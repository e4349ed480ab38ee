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

/// Calls `$m!` with every column of the log, in order, as `/// doc` lines then
/// `name: row_type` (`f64`, `[f64; N]`, `u8` or `bool`; the column is a `Vec` of it). This is
/// the one list of the columns: it defines [`Flight`]'s column fields,
/// [`Flight::with_capacity`] and [`FLIGHT_COLUMNS`] here, and the Python bindings' log dict.
#[macro_export]
macro_rules! flight_columns {
    ($m:ident) => {
        $m! {
            /// t_k \[s\].
            time_s: f64,
            /// x_ref \[m\].
            ref_position_m: [f64; 3],
            /// v_ref \[m/s\].
            ref_velocity_m_s: [f64; 3],
            /// a_ref \[m/s²\].
            ref_acceleration_m_s2: [f64; 3],
            /// ψ_ref \[rad\] (as given by the trajectory, not wrapped).
            ref_yaw_rad: f64,
            /// The reference heading as the attitude law defines yaw \[rad\]: ψ_ref (Euler law);
            /// ψ_c = ψ_ref + o on the Hopf chart of the reference (quaternion law, `indi_core::hopf`).
            ref_heading_rad: f64,
            /// The true attitude's heading in the same definition \[rad\]: its ZYX ψ (Euler law); its
            /// Hopf heading on the reference's chart (quaternion law), defined at any pitch.
            heading_rad: f64,

            /// True position \[m\].
            position_m: [f64; 3],
            /// True velocity \[m/s\].
            velocity_m_s: [f64; 3],
            /// True attitude quaternion \[w, x, y, z\] (body → inertial).
            quaternion_wxyz: [f64; 4],
            /// True ZYX Euler angles \[φ, θ, ψ\] \[rad\].
            euler_rad: [f64; 3],
            /// True body rates Ω \[rad/s\].
            body_rate_rad_s: [f64; 3],
            /// True linear acceleration v̇ \[m/s²\] (from the state derivative).
            acceleration_m_s2: [f64; 3],
            /// True motor speeds ω \[rad/s\].
            motor_speed_rad_s: [f64; 4],
            /// Battery terminal voltage \[V\].
            battery_voltage_v: f64,
            /// Wind velocity \[m/s\].
            wind_m_s: [f64; 3],

            /// Position given to the controller (mocap) \[m\].
            meas_position_m: [f64; 3],
            /// Velocity given to the controller (mocap) \[m/s\].
            meas_velocity_m_s: [f64; 3],
            /// Attitude given to the controller (mocap), as ZYX Euler angles \[rad\].
            meas_euler_rad: [f64; 3],
            /// Gyro reading \[rad/s\].
            meas_gyro_rad_s: [f64; 3],
            /// Accelerometer reading \[m/s²\].
            meas_accel_m_s2: [f64; 3],
            /// Encoder readings \[rad/s\].
            meas_motor_speed_rad_s: [f64; 4],

            /// PWM duties ζ (eq. 35).
            cmd_pwm: [f64; 4],
            /// Motor speed commands ω_c \[rad/s\] (eq. 34).
            cmd_motor_speed_rad_s: [f64; 4],
            /// Thrust command T_c \[N\] (negative, eq. 21).
            cmd_thrust_n: f64,
            /// Moment command μ_c \[N·m\] (eq. 33).
            cmd_moment_nm: [f64; 3],
            /// Acceleration command a_c \[m/s²\] (eq. 17).
            cmd_accel_m_s2: [f64; 3],
            /// Attitude command ξ_c \[rad\] (eqs. 22, 23).
            cmd_attitude_rad: [f64; 3],
            /// Angular acceleration command Ω̇_c \[rad/s²\] (eq. 30).
            cmd_angular_accel_rad_s2: [f64; 3],
            /// Controller's external force estimate f_ext \[N\] (eq. 18).
            f_ext_est_n: [f64; 3],
            /// Estimated thrust effectiveness η_i per rotor (scale on k_τ,i; 1 without adaptation).
            effectiveness_est: [f64; 4],
            /// Estimated drag-torque effectiveness ζ_i per rotor (scale on k_μz,i).
            torque_effectiveness_est: [f64; 4],
            /// Estimated scale on J_rz.
            j_rz_scale_est: f64,
            /// Estimated motor time constant τ_m per motor \[s\] (the model's without adaptation).
            motor_time_constant_est_s: [f64; 4],

            /// Status: motors at a speed bound in eq. (34) (bit i = motor i+1).
            status_saturated_motors: u8,
            /// Status: PWM clipped in eq. (35) (bit mask).
            status_pwm_saturated: u8,
            /// Status: Newton iterations.
            status_newton_iterations: u8,
            /// Status: Newton converged.
            status_newton_converged: bool,
            /// Status: invalid input channels (bit mask).
            status_invalid_inputs: u8,
            /// Status: failsafe command output.
            status_failsafe: bool,
            /// Status: flatness feed-forward degenerate.
            status_flatness_degenerate: bool,
            /// Status: the mocap sample was used without latency compensation (older than the
            /// controller's IMU history, or at the start before the history fills).
            status_latency_uncompensated: bool,
        }
    };
}

macro_rules! define_flight {
    ($( $(#[$doc:meta])* $name:ident: $row:tt ),* $(,)?) => {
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

            $( $(#[$doc])* pub $name: Vec<$row>, )*

            /// Table II metrics over the whole log (see [`Metrics`]).
            pub metrics: Metrics,
        }

        impl Flight {
            /// An empty log with room for `n` rows in every column (no reallocation while
            /// flying).
            pub fn with_capacity(n: usize) -> Self {
                Flight {
                    $( $name: Vec::with_capacity(n), )*
                    ..Default::default()
                }
            }
        }

        /// The names of the log's columns, in order ([`flight_columns!`]).
        pub const FLIGHT_COLUMNS: &[&str] = &[$(stringify!($name)),*];
    };
}

flight_columns!(define_flight);

impl Flight {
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
