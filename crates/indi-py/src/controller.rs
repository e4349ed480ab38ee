//! `indiquad._core.Controller` and `ControlOutput`.
use indi_core::{ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor};
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{attr_f64, attr_vector, matrix3, to_py1, vector};
use crate::errors::{config_error, shape_error};
use crate::model::{features_from_py, gains_from_py, quad_from_py};

/// Reads an `indiquad.Measurement`. Shapes are checked; values may be non-finite (the
/// controller screens them, see docs/controller-step.md).
pub fn measurement_from_py(py: Python<'_>, m: &Bound<'_, PyAny>) -> PyResult<Measurement<f64>> {
    let o = "measurement";
    Ok(Measurement {
        position_m: attr_vector::<3>(py, o, m, "position")?,
        velocity_m_s: attr_vector::<3>(py, o, m, "velocity")?,
        rotation: matrix3(py, "measurement.rotation", &m.getattr("rotation")?)?,
        gyro_rad_s: attr_vector::<3>(py, o, m, "gyro")?,
        accel_m_s2: attr_vector::<3>(py, o, m, "accel")?,
        motor_speeds_rad_s: attr_vector::<4>(py, o, m, "motor_speeds")?,
        mocap_age_s: attr_f64(py, o, m, "mocap_age_s")?,
    })
}

/// Reads an `indiquad.FlatOutput`.
pub fn flat_output_from_py(py: Python<'_>, r: &Bound<'_, PyAny>) -> PyResult<FlatOutput<f64>> {
    let o = "reference";
    Ok(FlatOutput {
        position_m: attr_vector::<3>(py, o, r, "position")?,
        velocity_m_s: attr_vector::<3>(py, o, r, "velocity")?,
        acceleration_m_s2: attr_vector::<3>(py, o, r, "acceleration")?,
        jerk_m_s3: attr_vector::<3>(py, o, r, "jerk")?,
        snap_m_s4: attr_vector::<3>(py, o, r, "snap")?,
        yaw_rad: attr_f64(py, o, r, "yaw")?,
        yaw_rate_rad_s: attr_f64(py, o, r, "yaw_rate")?,
        yaw_acc_rad_s2: attr_f64(py, o, r, "yaw_acc")?,
    })
}

/// `$m!(name, kind)` for every `ControllerConfig` field that `indiquad.ControllerOptions`
/// carries under the same name, besides `features` and `attitude`: one table for reading the
/// options ([`config_from_py`]) and for the defaults Python reads ([`controller_defaults`]).
/// kind: `f64`, `opt` (an `Option<f64>`), `u32`, `u8` or `bool`.
macro_rules! option_fields {
    ($m:ident, $($a:tt)*) => {
        $m!($($a)* filter_cutoff_rad_s, f64);
        $m!($($a)* gravity_m_s2, f64);
        $m!($($a)* max_feedback_accel_m_s2, f64);
        $m!($($a)* tau_min_m_s2, f64);
        $m!($($a)* newton_tol, f64);
        $m!($($a)* inversion_dt_s, opt);
        $m!($($a)* mocap_latency_s, f64);
        $m!($($a)* mocap_velocity_lag_s, f64);
        $m!($($a)* imu_delay_s, f64);
        $m!($($a)* encoder_delay_s, f64);
        $m!($($a)* max_invalid_steps, u32);
        $m!($($a)* newton_max_iter, u8);
        $m!($($a)* adapt_effectiveness, bool);
    };
}

/// Reads option `$name` of kind `$kind` from `$get` into `$c` (see [`option_fields`]).
macro_rules! read_option {
    ($py:ident, $get:ident, $c:ident, $name:ident, f64) => {
        if let Some(v) = $get(stringify!($name))? {
            $c.$name = real($py, stringify!($name), &v)?;
        }
    };
    ($py:ident, $get:ident, $c:ident, $name:ident, opt) => {
        if let Some(v) = $get(stringify!($name))? {
            $c.$name = Some(real($py, stringify!($name), &v)?);
        }
    };
    ($py:ident, $get:ident, $c:ident, $name:ident, bool) => {
        if let Some(v) = $get(stringify!($name))? {
            $c.$name = v
                .extract::<bool>()
                .map_err(|_| shape_error($py, stringify!($name), "expected a bool".into()))?;
        }
    };
    ($py:ident, $get:ident, $c:ident, $name:ident, $int:ident) => {
        if let Some(v) = $get(stringify!($name))? {
            let x = v
                .extract::<i64>()
                .map_err(|_| shape_error($py, stringify!($name), "expected an integer".into()))?;
            $c.$name = $int::try_from(x).map_err(|_| {
                config_error(
                    $py,
                    "",
                    indi_core::ConfigError::OutOfRange {
                        param: stringify!($name),
                        value: x as f64,
                    },
                )
            })?;
        }
    };
}

/// Puts field `$name` of `$c` into the dict `$d` (see [`option_fields`]).
macro_rules! put_option {
    ($d:ident, $c:ident, $name:ident, $kind:ident) => {
        $d.set_item(stringify!($name), $c.$name)?;
    };
}

fn real(py: Python<'_>, k: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>()
        .map_err(|_| shape_error(py, k, "expected a real number".into()))
}

/// The name of an attitude law in `ControllerOptions.attitude`.
fn attitude_name(a: indi_core::AttitudeLaw) -> &'static str {
    match a {
        indi_core::AttitudeLaw::Quaternion => "quaternion",
        indi_core::AttitudeLaw::Euler => "euler",
    }
}

/// What a core controller is built from, converted once for `Controller.__new__` and for a
/// simulated flight (`scenario_from_py` in `sim.rs`): the quadrotor, the gains and the
/// configuration of [`config_from_py`].
pub fn controller_parts_from_py(
    py: Python<'_>,
    quad: &Bound<'_, PyAny>,
    gains: &Bound<'_, PyAny>,
    rate_hz: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Quadrotor<f64>, Gains<f64>, ControllerConfig<f64>)> {
    Ok((
        quad_from_py(py, quad)?,
        gains_from_py(py, gains)?,
        config_from_py(py, rate_hz, options)?,
    ))
}

/// Builds a core controller configuration: `rate_hz` plus an options mapping with any of the
/// fields of [`option_fields`], `features` and `attitude` ("quaternion" or "euler"); missing
/// or `None`: the core's default.
pub fn config_from_py(
    py: Python<'_>,
    rate_hz: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<ControllerConfig<f64>> {
    let mut c = ControllerConfig::default_for_rate(rate_hz);
    let Some(o) = options else { return Ok(c) };
    let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        Ok(o.get_item(k)?.filter(|v| !v.is_none()))
    };
    option_fields!(read_option, py, get, c,);
    if let Some(v) = get("features")? {
        c.features = features_from_py(&v)?;
    }
    if let Some(v) = get("attitude")? {
        let laws = [
            indi_core::AttitudeLaw::Quaternion,
            indi_core::AttitudeLaw::Euler,
        ];
        let name = v.extract::<String>().ok();
        c.attitude = match laws
            .into_iter()
            .find(|a| name.as_deref() == Some(attitude_name(*a)))
        {
            Some(a) => a,
            None => {
                return Err(crate::errors::raise::<crate::errors::OutOfRangeError>(
                    py,
                    format!("attitude: expected 'quaternion' or 'euler', got {v}"),
                    &[],
                ))
            }
        };
    }
    Ok(c)
}

/// The core's default controller options (`ControllerConfig::default_for_rate`; none of them
/// depends on the rate), keyed as `indiquad.ControllerOptions`: `features` is a dict of the
/// feature switches, `attitude` the law's name. `ControllerOptions` takes its defaults from here.
#[pyfunction]
pub fn controller_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let c = ControllerConfig::<f64>::default_for_rate(500.0);
    let d = PyDict::new(py);
    option_fields!(put_option, d, c,);
    d.set_item("features", crate::model::features_dict(py, &c.features)?)?;
    d.set_item("attitude", attitude_name(c.attitude))?;
    Ok(d)
}

/// The controller of Table I (Tal & Karaman), f64.
#[pyclass(module = "indiquad._core")]
pub struct Controller {
    inner: indi_core::Controller<f64>,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (quad, gains, rate_hz = 500.0, options = None))]
    fn new(
        py: Python<'_>,
        quad: &Bound<'_, PyAny>,
        gains: &Bound<'_, PyAny>,
        rate_hz: f64,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (q, g, c) = controller_parts_from_py(py, quad, gains, rate_hz, options)?;
        let inner = indi_core::Controller::new(q, g, c).map_err(|e| config_error(py, "", e))?;
        Ok(Controller { inner })
    }

    /// One control step; see `indiquad.Controller.step`.
    #[pyo3(signature = (measurement, reference, dt_s = None))]
    fn step(
        &mut self,
        py: Python<'_>,
        measurement: &Bound<'_, PyAny>,
        reference: &Bound<'_, PyAny>,
        dt_s: Option<f64>,
    ) -> PyResult<ControlOutput> {
        let m = measurement_from_py(py, measurement)?;
        let r = flat_output_from_py(py, reference)?;
        let out = match dt_s {
            Some(dt) => self.inner.step_dt(&m, &r, dt),
            None => self.inner.step(&m, &r),
        };
        Ok(ControlOutput::from(out))
    }

    /// One control step from arrays (see `indiquad.Controller.step_arrays`): shapes checked
    /// here, values screened by the core (hold last valid, flags), no Python dataclasses.
    #[pyo3(signature = (position, velocity, rotation, gyro, accel, motor_speeds, ref_position, ref_velocity = None, ref_acceleration = None, ref_jerk = None, ref_snap = None, ref_yaw = 0.0, ref_yaw_rate = 0.0, ref_yaw_acc = 0.0, mocap_age_s = 0.0, dt_s = None))]
    #[allow(clippy::too_many_arguments)]
    fn step_arrays(
        &mut self,
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        rotation: &Bound<'_, PyAny>,
        gyro: &Bound<'_, PyAny>,
        accel: &Bound<'_, PyAny>,
        motor_speeds: &Bound<'_, PyAny>,
        ref_position: &Bound<'_, PyAny>,
        ref_velocity: Option<&Bound<'_, PyAny>>,
        ref_acceleration: Option<&Bound<'_, PyAny>>,
        ref_jerk: Option<&Bound<'_, PyAny>>,
        ref_snap: Option<&Bound<'_, PyAny>>,
        ref_yaw: f64,
        ref_yaw_rate: f64,
        ref_yaw_acc: f64,
        mocap_age_s: f64,
        dt_s: Option<f64>,
    ) -> PyResult<ControlOutput> {
        let v3 = |name: &str, o: &Bound<'_, PyAny>| vector::<3>(py, name, o);
        let opt3 = |name: &str, o: Option<&Bound<'_, PyAny>>| match o {
            Some(o) if !o.is_none() => v3(name, o),
            _ => Ok(Vector3::zeros()),
        };
        let m = Measurement {
            position_m: v3("position", position)?,
            velocity_m_s: v3("velocity", velocity)?,
            rotation: matrix3(py, "rotation", rotation)?,
            gyro_rad_s: v3("gyro", gyro)?,
            accel_m_s2: v3("accel", accel)?,
            motor_speeds_rad_s: vector::<4>(py, "motor_speeds", motor_speeds)?,
            mocap_age_s,
        };
        let r = FlatOutput {
            position_m: v3("ref_position", ref_position)?,
            velocity_m_s: opt3("ref_velocity", ref_velocity)?,
            acceleration_m_s2: opt3("ref_acceleration", ref_acceleration)?,
            jerk_m_s3: opt3("ref_jerk", ref_jerk)?,
            snap_m_s4: opt3("ref_snap", ref_snap)?,
            yaw_rad: ref_yaw,
            yaw_rate_rad_s: ref_yaw_rate,
            yaw_acc_rad_s2: ref_yaw_acc,
        };
        let out = match dt_s {
            Some(dt) => self.inner.step_dt(&m, &r, dt),
            None => self.inner.step(&m, &r),
        };
        Ok(ControlOutput::from(out))
    }

    /// Back to the freshly constructed state.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Controller period Δt [s].
    #[getter]
    fn dt_s(&self) -> f64 {
        1.0 / self.inner.config().rate_hz
    }

    /// The eq. (35) integrator values (PWM duty per motor).
    #[getter]
    fn motor_integrals<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        to_py1(py, self.inner.motor_integrals().as_slice()).into_any()
    }
}

/// Output of one controller step. Arrays are float64 numpy copies; SI units.
#[pyclass(module = "indiquad._core", frozen)]
#[derive(Clone)]
pub struct ControlOutput {
    inner: indi_core::ControlOutput<f64>,
}

impl From<indi_core::ControlOutput<f64>> for ControlOutput {
    fn from(inner: indi_core::ControlOutput<f64>) -> Self {
        ControlOutput { inner }
    }
}

impl ControlOutput {
    /// The core output (for the simulator bindings).
    #[allow(dead_code)]
    pub fn core(&self) -> &indi_core::ControlOutput<f64> {
        &self.inner
    }
}

/// A getter's value as Python: `v3`/`v4` vectors as float64 numpy arrays, scalars as they are.
macro_rules! to_python {
    ($py:ident, v3, $e:expr) => {
        Ok(to_py1($py, $e.as_slice()).into_any())
    };
    ($py:ident, v4, $e:expr) => {
        Ok(to_py1($py, $e.as_slice()).into_any())
    };
    ($py:ident, scalar, $e:expr) => {
        pyo3::IntoPyObjectExt::into_bound_py_any($e, $py)
    };
}

/// `ControlOutput`'s Python class from one table of its fields: `/// doc` lines, then
/// `name: kind = |o| expression` of the core output `o` (kind `v3`, `v4` or `scalar`). The
/// `fields` are also [`FIELDS`], the keys of `to_dict()` (the Python tests read them from
/// `ControlOutput.FIELDS`); the `derived` ones are shorthand getters only; `methods` are the
/// rest of the class.
macro_rules! control_output {
    (
        fields { $( $(#[$d:meta])* $name:ident: $kind:ident = |$o:ident| $e:expr; )* }
        derived { $( $(#[$dd:meta])* $dname:ident: $dkind:ident = |$do:ident| $de:expr; )* }
        methods { $($methods:tt)* }
    ) => {
        /// Field names exposed by `ControlOutput` (also the keys of `to_dict()`).
        const FIELDS: &[&str] = &[$(stringify!($name)),*];

        #[pymethods]
        impl ControlOutput {
            $(
                $(#[$d])*
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    let $o = &self.inner;
                    to_python!(py, $kind, $e)
                }
            )*
            $(
                $(#[$dd])*
                #[getter]
                fn $dname<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    let $do = &self.inner;
                    to_python!(py, $dkind, $de)
                }
            )*
            $($methods)*
        }
    };
}

control_output! {
    fields {
        /// ζ, normalised PWM duty per motor, eq. (35).
        pwm: v4 = |o| o.pwm;
        /// ω_c [rad/s], eq. (34).
        motor_speed_cmd: v4 = |o| o.motor_speed_cmd_rad_s;
        /// T_c [N] (negative), eq. (21).
        thrust_cmd: scalar = |o| o.thrust_cmd_n;
        /// μ_c [N·m], eq. (33).
        moment_cmd: v3 = |o| o.moment_cmd_nm;
        /// a_c [m/s²], eq. (17).
        accel_cmd: v3 = |o| o.accel_cmd_m_s2;
        /// (τ b_z)_c [m/s²], eq. (20).
        thrust_vector_cmd: v3 = |o| o.thrust_vector_cmd_m_s2;
        /// ξ_c = [φ_c, θ_c, ψ_ref] [rad], eqs. (22), (23).
        attitude_cmd: v3 = |o| o.attitude_cmd_rad();
        /// ξ̇_ref [rad/s], eq. (10).
        xi_ref_dot: v3 = |o| o.xi_ref_dot_rad_s;
        /// ξ̈_ref [rad/s²], eq. (13).
        xi_ref_ddot: v3 = |o| o.xi_ref_ddot_rad_s2;
        /// Attitude error of the PD law (28) [rad] (Euler: ξ_c − ξ; quaternion: tilt/twist angles).
        attitude_error: v3 = |o| o.attitude_error_rad;
        /// Ω_ref [rad/s], reference body frame.
        omega_ref: v3 = |o| o.omega_ref_rad_s;
        /// Ω̇_ref [rad/s²], reference body frame.
        omega_ref_dot: v3 = |o| o.omega_ref_dot_rad_s2;
        /// Ω̇_c [rad/s²], eq. (30).
        angular_accel_cmd: v3 = |o| o.angular_accel_cmd_rad_s2;
        /// f_ext estimate [N], eq. (18).
        f_ext_est: v3 = |o| o.f_ext_est_n;
        /// μ_ext estimate [N·m], eq. (31).
        mu_ext_est: v3 = |o| o.mu_ext_est_nm;
        /// η̂: estimated thrust effectiveness per rotor (scale on k_τ,i; adaptive INDI).
        effectiveness_est: v4 = |o| o.effectiveness_est;
        /// ζ̂: estimated drag-torque effectiveness per rotor (scale on k_μz,i).
        torque_effectiveness_est: v4 = |o| o.torque_effectiveness_est;
        /// ĵ: estimated scale on J_rz.
        j_rz_scale_est: scalar = |o| o.j_rz_scale_est;
        /// τ̂_m [s]: estimated time constant per motor (adaptive INDI; reported, not used).
        motor_time_constant_est_s: v4 = |o| o.motor_time_constant_est_s;
        /// x̂ [m]: the motion-capture position propagated over its age (latency compensation).
        position_est: v3 = |o| o.position_est_m;
        /// v̂ [m/s]: the motion-capture velocity propagated over its age.
        velocity_est: v3 = |o| o.velocity_est_m_s;
        /// Bit i: motor i+1 commanded at a speed bound.
        saturated_motors: scalar = |o| o.status.saturated_motors;
        /// Bit i: ζ of motor i+1 clipped to the PWM limits.
        pwm_saturated: scalar = |o| o.status.pwm_saturated;
        /// Newton iterations performed for eq. (34).
        newton_iterations: scalar = |o| o.status.newton_iterations;
        /// Final scaled Newton residual.
        newton_residual: scalar = |o| o.status.newton_residual;
        /// Residual below tolerance.
        newton_converged: scalar = |o| o.status.newton_converged;
        /// Bit mask of channels replaced by their last valid value (1 position, 2 velocity,
        /// 4 rotation, 8 gyro, 16 accel, 32 motor speeds, 64 reference).
        invalid_inputs: scalar = |o| o.status.invalid_inputs;
        /// Consecutive steps with invalid input.
        invalid_count: scalar = |o| o.status.invalid_count;
        /// The failsafe command (all motors at hover speed) was output.
        failsafe: scalar = |o| o.status.failsafe;
        /// The flatness feed-forward hit a guard (near free fall or singular C).
        flatness_degenerate: scalar = |o| o.status.flatness_degenerate;
        /// What the saturation priority gave up before eq. (34): bit 1 yaw, 2 thrust, 4 roll/pitch.
        allocation_priority: scalar = |o| o.status.allocation_priority;
        /// The `dt_s` given to `step` was rejected (not finite, ≤ 0 or > 10× the period) and the
        /// nominal period used.
        dt_rejected: scalar = |o| o.status.dt_rejected;
        /// The motion-capture sample was used without latency compensation (age not finite,
        /// negative, or older than the IMU history).
        latency_uncompensated: scalar = |o| o.status.latency_uncompensated;
    }
    derived {
        /// `True` if any motor command is on a speed bound.
        saturated: scalar = |o| o.status.saturated_motors != 0;
        /// `True` if any input channel was invalid this step.
        invalid_input: scalar = |o| o.status.invalid_inputs != 0;
    }
    methods {
        /// The field names, in order (the keys of `to_dict()`).
        #[classattr]
        #[pyo3(name = "FIELDS")]
        fn fields_attr(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyTuple>> {
            pyo3::types::PyTuple::new(py, FIELDS)
        }

    /// All fields as a dict.
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(slf.py());
        for f in FIELDS {
            d.set_item(*f, slf.getattr(*f)?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let o = &self.inner;
        format!(
            "ControlOutput(pwm={:?}, motor_speed_cmd={:?}, thrust_cmd={:.6}, moment_cmd={:?}, newton_iterations={}, invalid_inputs={}, failsafe={})",
            o.pwm.as_slice(), o.motor_speed_cmd_rad_s.as_slice(), o.thrust_cmd_n, o.moment_cmd_nm.as_slice(),
            o.status.newton_iterations, o.status.invalid_inputs, o.status.failsafe
        )
    }
    }
}
