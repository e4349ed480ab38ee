//! `indiquad.simulate`: the closed loop of `indi-sim` with the GIL released for native
//! trajectories.
use std::cell::RefCell;

use indi_sim::Scenario;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::controller::controller_parts_from_py;
use crate::errors::sim_error;
use crate::flight::flight_to_dict;
use crate::native::NativeTrajectory;
use crate::plant::plant_from_py;
use crate::trajectory::PyTrajectory;

/// The scenario of a flight from the Python arguments of `simulate` (and of each
/// `simulate_many` job): the controller's gravity is the plant's.
pub fn scenario_from_py(
    py: Python<'_>,
    quad: &Bound<'_, PyAny>,
    gains: &Bound<'_, PyAny>,
    plant: &Bound<'_, PyAny>,
    rate_hz: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    let (quad, gains, mut controller) =
        controller_parts_from_py(py, quad, gains, rate_hz, options)?;
    let spec = plant_from_py(py, plant)?;
    controller.gravity_m_s2 = spec.options.gravity_m_s2;
    Ok(Scenario {
        quad,
        gains,
        controller,
        plant: spec.options,
        perturbation: spec.perturbation,
    })
}

/// Flies `trajectory` (a native one, [`NativeTrajectory`] — GIL released — or any object with
/// `flat_output(t)`) and returns the log as a dict (see `indiquad.simulate`).
#[pyfunction]
#[pyo3(signature = (trajectory, quad, gains, plant, duration_s, seed, rate_hz, options))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    trajectory: &Bound<'py, PyAny>,
    quad: &Bound<'py, PyAny>,
    gains: &Bound<'py, PyAny>,
    plant: &Bound<'py, PyAny>,
    duration_s: Option<f64>,
    seed: u64,
    rate_hz: f64,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let scenario = scenario_from_py(py, quad, gains, plant, rate_hz, options)?;
    let result = if let Some(native) = NativeTrajectory::of(trajectory) {
        py.detach(|| scenario.simulate(&native, duration_s, seed))
    } else {
        let lap = match trajectory.getattr("lap_time_s") {
            Ok(v) if !v.is_none() => v.extract::<f64>().ok(),
            _ => None,
        };
        let t = PyTrajectory {
            obj: trajectory.clone(),
            lap_time_s: lap,
            error: RefCell::new(None),
        };
        let r = scenario.simulate(&t, duration_s, seed);
        if let Some(e) = t.error.into_inner() {
            return Err(e);
        }
        r
    };
    match result {
        Ok(f) => flight_to_dict(py, f),
        Err(e) => Err(sim_error(py, e)),
    }
}
