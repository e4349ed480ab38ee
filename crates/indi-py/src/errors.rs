//! Maps each `indi_core::ConfigError` variant to its own Python exception class, defined in
//! `indiquad/errors.py` (all subclasses of `indiquad.ParameterError`, itself a `ValueError`).
use indi_core::ConfigError;
use pyo3::prelude::*;

/// Builds `indiquad.errors.<class_name>(message)` with attributes set from `attrs`.
pub fn raise(
    py: Python<'_>,
    class_name: &str,
    message: String,
    attrs: &[(&str, Py<PyAny>)],
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let module = py.import("indiquad.errors")?;
        let cls = module.getattr(class_name)?;
        let exc = cls.call1((message.clone(),))?;
        for (k, v) in attrs {
            exc.setattr(*k, v.bind(py))?;
        }
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|e| e)
}

/// The Python class name of a core error.
fn class_of(e: &ConfigError) -> &'static str {
    match e {
        ConfigError::NonFinite { .. } => "NonFiniteParameterError",
        ConfigError::NonPositive { .. } => "NonPositiveParameterError",
        ConfigError::Negative { .. } => "NegativeParameterError",
        ConfigError::BoundsOrder { .. } => "BoundsOrderError",
        ConfigError::NotSymmetric { .. } => "NotSymmetricError",
        ConfigError::NotPositiveDefinite { .. } => "NotPositiveDefiniteError",
        ConfigError::AboveNyquist { .. } => "AboveNyquistError",
        ConfigError::NotMonotonic { .. } => "NotMonotonicError",
        ConfigError::OutOfRange { .. } => "OutOfRangeError",
    }
}

/// `ConfigError` → Python exception with `.param` (and `.value` where there is one).
/// `prefix` names the argument the parameter belongs to (e.g. "quad").
pub fn config_error(py: Python<'_>, prefix: &str, e: ConfigError) -> PyErr {
    let value: Option<f64> = match e {
        ConfigError::NonFinite { value, .. }
        | ConfigError::NonPositive { value, .. }
        | ConfigError::Negative { value, .. }
        | ConfigError::OutOfRange { value, .. } => Some(value),
        ConfigError::AboveNyquist { cutoff_rad_s, .. } => Some(cutoff_rad_s),
        _ => None,
    };
    let param = if prefix.is_empty() {
        e.param().to_string()
    } else {
        format!("{prefix}.{}", e.param())
    };
    let msg = if prefix.is_empty() {
        e.to_string()
    } else {
        format!("{prefix}: {e}")
    };
    let value_obj = value.map_or_else(|| py.None(), |v| obj(py, v));
    let param_obj = obj(py, param);
    raise(
        py,
        class_of(&e),
        msg,
        &[("param", param_obj), ("value", value_obj)],
    )
}

/// A shape/type problem with argument `name`.
pub fn shape_error(py: Python<'_>, name: &str, detail: String) -> PyErr {
    raise(
        py,
        "ShapeError",
        format!("{name}: {detail}"),
        &[("param", obj(py, name))],
    )
}

/// A wrong-type argument `name` (`indiquad.ArgumentTypeError`, a `TypeError`).
pub fn type_error(py: Python<'_>, name: &str, detail: String) -> PyErr {
    raise(
        py,
        "ArgumentTypeError",
        format!("{name}: {detail}"),
        &[("param", obj(py, name))],
    )
}

fn obj<'py, T: pyo3::IntoPyObject<'py>>(py: Python<'py>, v: T) -> Py<PyAny> {
    use pyo3::IntoPyObjectExt;
    v.into_py_any(py).unwrap_or_else(|_| py.None())
}

/// `indi_sim::SimError` → its Python exception (see `indiquad/errors.py`).
pub fn sim_error(py: Python<'_>, e: indi_sim::SimError) -> PyErr {
    use indi_sim::SimError as E;
    let msg = e.to_string();
    match e {
        E::InvalidArgument { name, value } => raise(
            py,
            "OutOfRangeError",
            msg,
            &[("param", obj(py, name)), ("value", obj(py, value))],
        ),
        E::OutOfRange {
            name,
            value,
            min,
            max,
        } => raise(
            py,
            "OutOfRangeError",
            msg,
            &[
                ("param", obj(py, name)),
                ("value", obj(py, value)),
                ("allowed", obj(py, (min, max))),
            ],
        ),
        E::RateMismatch {
            name,
            fast_hz,
            slow_hz,
        } => raise(
            py,
            "RateMismatchError",
            msg,
            &[
                ("param", obj(py, name)),
                ("value", obj(py, (fast_hz, slow_hz))),
            ],
        ),
        E::Infeasible {
            quantity,
            peak,
            limit,
            t_s,
        } => raise(
            py,
            "InfeasibleTrajectoryError",
            msg,
            &[
                ("param", obj(py, "trajectory")),
                ("quantity", obj(py, quantity)),
                ("peak", obj(py, peak)),
                ("limit", obj(py, limit)),
                ("t_s", obj(py, t_s)),
            ],
        ),
        E::NonFiniteTrajectory { field, t_s } => raise(
            py,
            "NonFiniteTrajectoryError",
            msg,
            &[
                ("param", obj(py, "trajectory")),
                ("field", obj(py, field)),
                ("t_s", obj(py, t_s)),
            ],
        ),
        E::Discontinuous {
            field,
            t_s,
            mismatch,
        } => raise(
            py,
            "DiscontinuousTrajectoryError",
            msg,
            &[
                ("param", obj(py, "trajectory")),
                ("field", obj(py, field)),
                ("t_s", obj(py, t_s)),
                ("value", obj(py, mismatch)),
            ],
        ),
        E::MissingDuration => raise(
            py,
            "MissingDurationError",
            msg,
            &[("param", obj(py, "duration_s"))],
        ),
        E::Config(c) => config_error(py, "", c),
        E::Diverged {
            t_s,
            position_error_m,
            flight,
        } => {
            let log = crate::sim::flight_to_dict(py, *flight)
                .map(|d| d.into_any().unbind())
                .unwrap_or_else(|_| py.None());
            raise(
                py,
                "FlightDivergedError",
                msg,
                &[
                    ("t_s", obj(py, t_s)),
                    ("position_error_m", obj(py, position_error_m)),
                    ("log", log),
                ],
            )
        }
    }
}
