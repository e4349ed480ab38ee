//! Thin PyO3 bindings of indiquad: conversions and error mapping only; all control logic is
//! in `indi-core`, all simulation in `indi-sim`. The Python package `indiquad` wraps this
//! native module `indiquad._core`.
use pyo3::prelude::*;

mod batch;
mod controller;
mod convert;
mod errors;
mod flight;
mod maneuver;
mod model;
mod native;
mod plant;
mod reference;
mod sim;
mod trajectory;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::resolve(m.py())?;
    m.add_function(wrap_pyfunction!(errors::error_classes, m)?)?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<controller::ControlOutput>()?;
    m.add_class::<model::Butterworth2>()?;
    m.add_class::<trajectory::Lissajous>()?;
    m.add_class::<trajectory::Polynomial>()?;
    m.add_class::<maneuver::Maneuver>()?;
    m.add_class::<trajectory::Hover>()?;
    m.add_function(wrap_pyfunction!(plant::default_plant, m)?)?;
    m.add_function(wrap_pyfunction!(plant::ideal_plant, m)?)?;
    plant::register(m)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(reference::reference_state, m)?)?;
    m.add_function(wrap_pyfunction!(model::speed_of_pwm, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(model::default_quadrotor, m)?)?;
    m.add_function(wrap_pyfunction!(model::racer_quadrotor, m)?)?;
    m.add_function(wrap_pyfunction!(model::default_gains, m)?)?;
    m.add_function(wrap_pyfunction!(model::gains_from_poles, m)?)?;
    m.add_function(wrap_pyfunction!(model::design_poles, m)?)?;
    m.add_function(wrap_pyfunction!(model::check_quadrotor, m)?)?;
    m.add_function(wrap_pyfunction!(model::check_gains, m)?)?;
    m.add_function(wrap_pyfunction!(model::effectiveness, m)?)?;
    m.add_function(wrap_pyfunction!(model::invert_wrench, m)?)?;
    m.add_function(wrap_pyfunction!(model::function_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(controller::controller_defaults, m)?)?;
    m.add("FILTER_CUTOFF_RAD_S", indi_core::FILTER_CUTOFF_RAD_S)?;
    m.add("STANDARD_GRAVITY_M_S2", indi_core::STANDARD_GRAVITY_M_S2)?;
    m.add("ROTATION_TOLERANCE", indi_core::ROTATION_TOLERANCE)?;
    m.add(
        "METRICS_FIELDS",
        pyo3::types::PyTuple::new(m.py(), indi_sim::METRICS_FIELDS)?,
    )?;
    m.add(
        "FLIGHT_COLUMNS",
        pyo3::types::PyTuple::new(m.py(), indi_sim::FLIGHT_COLUMNS)?,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
