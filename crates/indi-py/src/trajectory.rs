//! Trajectories: the native `Lissajous` (eq. (36)), `Polynomial` and `Hover` (`Maneuver` is in
//! `maneuver.rs`, the dispatch over them in `native.rs`), and Python objects with
//! `flat_output(t)` ([`PyTrajectory`]).
use std::cell::RefCell;

use indi_core::FlatOutput;
use indi_sim::{
    Hover as CoreHover, Lissajous as CoreLissajous, Polynomial as CorePolynomial, Trajectory,
};
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

use crate::controller::flat_output_from_py;
use crate::convert::to_py1;
use crate::errors::{obj, raise, sim_error};

/// Eq. (36): the paper's 3-D Lissajous-like reference with constant yaw rate, evaluated
/// natively with analytic derivatives up to snap.
#[pyclass(module = "indiquad._core", frozen)]
#[derive(Clone)]
pub struct Lissajous {
    pub inner: CoreLissajous,
}

#[pymethods]
impl Lissajous {
    #[new]
    #[pyo3(signature = (k, yaw_rate = None, r_xy = None, r_z = None))]
    fn new(
        py: Python<'_>,
        k: &Bound<'_, PyAny>,
        yaw_rate: Option<&Bound<'_, PyAny>>,
        r_xy: Option<&Bound<'_, PyAny>>,
        r_z: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let opt = |name: &str, v: Option<&Bound<'_, PyAny>>, default: f64| {
            v.map_or(Ok(default), |v| crate::convert::real_arg(py, name, v))
        };
        let inner = CoreLissajous::new(
            crate::convert::real_arg(py, "k", k)?,
            opt("yaw_rate", yaw_rate, 0.0)?,
            opt("r_xy", r_xy, 1.5)?,
            opt("r_z", r_z, 0.5)?,
        )
        .map_err(|e| sim_error(py, e))?;
        Ok(Lissajous { inner })
    }

    /// Speed parameter k [rad/s].
    #[getter]
    fn k(&self) -> f64 {
        self.inner.k()
    }
    /// Constant reference yaw rate ψ̇_ref [rad/s].
    #[getter]
    fn yaw_rate(&self) -> f64 {
        self.inner.yaw_rate()
    }
    /// Horizontal radius r_xy [m].
    #[getter]
    fn r_xy(&self) -> f64 {
        self.inner.r_xy()
    }
    /// Vertical radius r_z [m].
    #[getter]
    fn r_z(&self) -> f64 {
        self.inner.r_z()
    }
    /// One lap, 6π/k [s].
    #[getter]
    fn lap_time_s(&self) -> Option<f64> {
        self.inner.lap_time_s()
    }

    /// Flat outputs at `t` [s] as an `indiquad.FlatOutput`.
    fn flat_output<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        to_py_flat(py, &self.inner.flat_output(t))
    }

    fn __getnewargs__(&self) -> (f64, f64, f64, f64) {
        (
            self.inner.k(),
            self.inner.yaw_rate(),
            self.inner.r_xy(),
            self.inner.r_z(),
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Lissajous(k={}, yaw_rate={}, r_xy={}, r_z={})",
            self.inner.k(),
            self.inner.yaw_rate(),
            self.inner.r_xy(),
            self.inner.r_z()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Lissajous>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }
}

/// A constant reference: hover at `position` [m] (inertial, z down) with heading `yaw` [rad],
/// evaluated natively (flights with it run without the GIL).
#[pyclass(module = "indiquad._core", frozen)]
#[derive(Clone)]
pub struct Hover {
    pub inner: CoreHover,
}

#[pymethods]
impl Hover {
    #[new]
    #[pyo3(signature = (position = None, yaw = None))]
    fn new(
        py: Python<'_>,
        position: Option<&Bound<'_, PyAny>>,
        yaw: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let p = match position {
            Some(p) => crate::convert::vector::<3>(py, "position", p)?,
            None => Vector3::zeros(),
        };
        let y = yaw.map_or(Ok(0.0), |v| crate::convert::real_arg(py, "yaw", v))?;
        // Checked here to name the Python arguments (`position`, `yaw`).
        let bad = p.iter().map(|&x| ("position", x)).chain([("yaw", y)]);
        if let Some((name, value)) = bad.into_iter().find(|(_, x)| !x.is_finite()) {
            return Err(sim_error(
                py,
                indi_sim::SimError::InvalidArgument { name, value },
            ));
        }
        Ok(Hover {
            inner: CoreHover::new(p, y),
        })
    }

    /// Position, inertial (z down) [m], shape (3,).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        to_py1(py, self.inner.position_m.as_slice())
    }
    /// Heading ψ [rad].
    #[getter]
    fn yaw(&self) -> f64 {
        self.inner.yaw_rad
    }
    /// None: a hover has no lap (give `duration_s` to `simulate`).
    #[getter]
    fn lap_time_s(&self) -> Option<f64> {
        self.inner.lap_time_s()
    }

    /// Flat outputs at `t` [s] (the same at every t) as an `indiquad.FlatOutput`.
    fn flat_output<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        to_py_flat(py, &self.inner.flat_output(t))
    }

    fn __getnewargs__(&self) -> ([f64; 3], f64) {
        let p = self.inner.position_m;
        ([p[0], p[1], p[2]], self.inner.yaw_rad)
    }

    fn __repr__(&self) -> String {
        let p = self.inner.position_m;
        format!(
            "Hover(position=[{}, {}, {}], yaw={})",
            p[0], p[1], p[2], self.inner.yaw_rad
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Hover>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }
}

/// The class `indiquad.FlatOutput`, looked up once (it is needed on every step of a flight with
/// a Python trajectory, and at every native `flat_output` call).
fn flat_output_class(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    static CLASS: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    CLASS.import(py, "indiquad", "FlatOutput")
}

/// Converts a native flat output to an `indiquad.FlatOutput`.
pub fn to_py_flat<'py>(py: Python<'py>, f: &FlatOutput<f64>) -> PyResult<Bound<'py, PyAny>> {
    let cls = flat_output_class(py)?;
    cls.call1((
        to_py1(py, f.position_m.as_slice()),
        to_py1(py, f.velocity_m_s.as_slice()),
        to_py1(py, f.acceleration_m_s2.as_slice()),
        to_py1(py, f.jerk_m_s3.as_slice()),
        to_py1(py, f.snap_m_s4.as_slice()),
        f.yaw_rad,
        f.yaw_rate_rad_s,
        f.yaw_acc_rad_s2,
    ))
}

/// `(breaks, xyz coefficients per segment, yaw coefficients per segment)`: the constructor's
/// arguments, for pickling.
type PolynomialArgs = (Vec<f64>, Vec<Vec<Vec<f64>>>, Vec<Vec<f64>>);

/// Piecewise polynomials per axis and yaw (C⁴ position, C² yaw checked), evaluated natively.
/// `coefficients[i][axis]` are the ascending-power coefficients of x, y, z in the local time
/// t − breaks[i]; `yaw_coefficients[i]` likewise for ψ (default: ψ = 0).
#[pyclass(module = "indiquad._core", frozen)]
#[derive(Clone)]
pub struct Polynomial {
    pub inner: CorePolynomial,
}

#[pymethods]
impl Polynomial {
    #[new]
    #[pyo3(signature = (breaks, coefficients, yaw_coefficients = None))]
    fn new(
        py: Python<'_>,
        breaks: Vec<f64>,
        coefficients: Vec<Vec<Vec<f64>>>,
        yaw_coefficients: Option<Vec<Vec<f64>>>,
    ) -> PyResult<Self> {
        let m = coefficients.len();
        let yaw = yaw_coefficients.unwrap_or_else(|| vec![vec![0.0]; m]);
        if yaw.len() != m {
            return Err(crate::errors::shape_error(
                py,
                "yaw_coefficients",
                format!("expected {m} segments, got {}", yaw.len()),
            ));
        }
        let mut segs = Vec::with_capacity(m);
        for (i, (c, y)) in coefficients.into_iter().zip(yaw).enumerate() {
            let [x, yy, z]: [Vec<f64>; 3] = c.try_into().map_err(|c: Vec<Vec<f64>>| {
                crate::errors::shape_error(
                    py,
                    "coefficients",
                    format!("segment {i}: expected 3 axes, got {}", c.len()),
                )
            })?;
            segs.push([x, yy, z, y]);
        }
        let inner = CorePolynomial::new(breaks, segs).map_err(|e| sim_error(py, e))?;
        Ok(Polynomial { inner })
    }

    /// Knot times [s].
    #[getter]
    fn breaks(&self) -> Vec<f64> {
        self.inner.breaks_s().to_vec()
    }

    /// Total duration [s] (also the default simulated duration).
    #[getter]
    fn lap_time_s(&self) -> f64 {
        self.inner.duration_s()
    }

    /// Flat outputs at `t` [s] as an `indiquad.FlatOutput`.
    fn flat_output<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        to_py_flat(py, &self.inner.flat_output(t))
    }

    fn __getnewargs__(&self) -> PolynomialArgs {
        let c = self.inner.coefficients();
        (
            self.inner.breaks_s().to_vec(),
            c.iter()
                .map(|s| vec![s[0].clone(), s[1].clone(), s[2].clone()])
                .collect(),
            c.iter().map(|s| s[3].clone()).collect(),
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Polynomial>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    fn __repr__(&self) -> String {
        format!(
            "Polynomial(segments={}, duration_s={})",
            self.inner.coefficients().len(),
            self.inner.duration_s()
        )
    }
}

/// A Python object with `flat_output(t) -> FlatOutput`, called under the GIL. The first error
/// is kept (and re-raised after the flight); meanwhile it returns NaN, which the simulator's
/// checks turn into a clean stop. An exception the method raises becomes an
/// `indiquad.TrajectoryError` naming the call and its time, with the original exception as its
/// `__cause__`; a return value that is not a `FlatOutput` raises `indiquad.ArgumentTypeError`
/// naming the call, the time and the type returned.
pub struct PyTrajectory<'py> {
    pub obj: Bound<'py, PyAny>,
    pub lap_time_s: Option<f64>,
    pub error: RefCell<Option<PyErr>>,
}

/// `trajectory.flat_output(t)` at `t_s` raised `cause`: a `TrajectoryError` with `t_s`,
/// chained to it.
fn raised_by_flat_output(py: Python<'_>, t_s: f64, cause: PyErr) -> PyErr {
    let what = cause
        .get_type(py)
        .name()
        .map_or_else(|_| "an exception".to_string(), |n| n.to_string());
    let err = raise::<crate::errors::TrajectoryError>(
        py,
        format!(
            "trajectory.flat_output(t) raised {what} at t = {t_s} s: {}",
            cause.value(py)
        ),
        &[
            ("param", obj(py, "trajectory.flat_output")),
            ("t_s", obj(py, t_s)),
        ],
    );
    err.set_cause(py, Some(cause));
    err
}

impl Trajectory for PyTrajectory<'_> {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        if self.error.borrow().is_none() {
            let py = self.obj.py();
            let r = self
                .obj
                .call_method1("flat_output", (t_s,))
                .map_err(|e| raised_by_flat_output(py, t_s, e))
                .and_then(|f| {
                    if f.is_instance(flat_output_class(py)?)? {
                        flat_output_from_py(py, &f)
                    } else {
                        let got = f.get_type().name()?.to_string();
                        Err(raise::<crate::errors::ArgumentTypeError>(
                            py,
                            format!("trajectory.flat_output(t): expected an indiquad.FlatOutput at t = {t_s} s, got {got}"),
                            &[
                                ("param", obj(py, "trajectory.flat_output")),
                                ("t_s", obj(py, t_s)),
                                ("value", f.unbind()),
                            ],
                        ))
                    }
                });
            match r {
                Ok(f) => return f,
                Err(e) => *self.error.borrow_mut() = Some(e),
            }
        }
        let n = Vector3::repeat(f64::NAN);
        FlatOutput {
            position_m: n,
            velocity_m_s: n,
            acceleration_m_s2: n,
            jerk_m_s3: n,
            snap_m_s4: n,
            yaw_rad: f64::NAN,
            yaw_rate_rad_s: f64::NAN,
            yaw_acc_rad_s2: f64::NAN,
        }
    }

    fn lap_time_s(&self) -> Option<f64> {
        self.lap_time_s
    }
}
