//! `indiquad.reference_state`: the vehicle state on a trajectory's reference, in indiquad's
//! frame, from `indi_sim::state_on_reference` (conversions only).
use std::cell::RefCell;

use indi_core::AttitudeLaw;
use indi_sim::{state_on_reference, Perturbation, PlantParams, Trajectory};
use nalgebra::{UnitQuaternion, Vector4};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{to_py1, to_py_matrix};
use crate::errors::sim_error;
use crate::model::quad_from_py;
use crate::native::NativeTrajectory;
use crate::trajectory::PyTrajectory;

/// Calls `f` on `trajectory`: a native one ([`NativeTrajectory`]), or any object with
/// `flat_output(t)` (whose exception, if it raises, is returned).
fn on_trajectory<R>(
    trajectory: &Bound<'_, PyAny>,
    f: impl FnOnce(&dyn Trajectory) -> R,
) -> PyResult<R> {
    if let Some(native) = NativeTrajectory::of(trajectory) {
        return Ok(f(&native));
    }
    let t = PyTrajectory {
        obj: trajectory.clone(),
        lap_time_s: None,
        error: RefCell::new(None),
    };
    let r = f(&t);
    match t.error.into_inner() {
        Some(e) => Err(e),
        None => Ok(r),
    }
}

/// The state on the reference at `t_s` (see `indiquad.reference_state`): a dict of numpy
/// arrays in indiquad's frame (inertial z down, body FRD).
#[pyfunction]
#[pyo3(signature = (trajectory, t_s, quad, gravity_m_s2, attitude))]
pub fn reference_state<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    t_s: f64,
    quad: &Bound<'py, PyAny>,
    gravity_m_s2: f64,
    attitude: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let q = quad_from_py(py, quad)?;
    let law = if attitude == "euler" {
        AttitudeLaw::Euler
    } else {
        AttitudeLaw::Quaternion
    };
    let params =
        PlantParams::new(q.params(), &Perturbation::none()).map_err(|e| sim_error(py, e))?;
    let (s, omega_dot) = on_trajectory(trajectory, |tr| {
        state_on_reference(tr, t_s, &params, gravity_m_s2, Vector4::zeros(), law)
    })?;
    let rot = UnitQuaternion::from_quaternion(s.attitude);
    let q4 = rot.quaternion();
    let d = PyDict::new(py);
    d.set_item("position", to_py1(py, s.position_m.as_slice()))?;
    d.set_item("velocity", to_py1(py, s.velocity_m_s.as_slice()))?;
    d.set_item("quaternion_wxyz", to_py1(py, &[q4.w, q4.i, q4.j, q4.k]))?;
    d.set_item(
        "rotation",
        to_py_matrix(py, rot.to_rotation_matrix().matrix())?,
    )?;
    d.set_item("body_rates", to_py1(py, s.body_rate_rad_s.as_slice()))?;
    d.set_item("angular_accel", to_py1(py, omega_dot.as_slice()))?;
    d.set_item("motor_speeds", to_py1(py, s.motor_speed_rad_s.as_slice()))?;
    Ok(d)
}
