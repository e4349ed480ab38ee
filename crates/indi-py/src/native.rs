//! The native trajectory classes of `indiquad._core`, listed once: what a flight takes from a
//! Python object to fly it without the GIL.
use indi_core::FlatOutput;
use indi_sim::{
    Hover as CoreHover, Lissajous as CoreLissajous, Maneuver as CoreManeuver,
    Polynomial as CorePolynomial, Trajectory,
};
use pyo3::prelude::*;

use crate::maneuver::Maneuver;
use crate::trajectory::{Hover, Lissajous, Polynomial};

/// A copy of a native trajectory taken from its Python object: what flies without the GIL
/// (`simulate`, `simulate_many`, `reference_state`). The one list of the native classes.
#[derive(Clone)]
pub enum NativeTrajectory {
    Lissajous(CoreLissajous),
    Polynomial(CorePolynomial),
    Maneuver(CoreManeuver),
    Hover(CoreHover),
}

impl NativeTrajectory {
    /// The native trajectory `obj` is, or None for any other object.
    pub fn of(obj: &Bound<'_, PyAny>) -> Option<Self> {
        if let Ok(l) = obj.cast::<Lissajous>() {
            Some(Self::Lissajous(l.get().inner))
        } else if let Ok(p) = obj.cast::<Polynomial>() {
            Some(Self::Polynomial(p.get().inner.clone()))
        } else if let Ok(m) = obj.cast::<Maneuver>() {
            Some(Self::Maneuver(m.get().inner))
        } else if let Ok(h) = obj.cast::<Hover>() {
            Some(Self::Hover(h.get().inner))
        } else {
            None
        }
    }

    /// The trajectory behind the variant.
    fn get(&self) -> &dyn Trajectory {
        match self {
            Self::Lissajous(t) => t,
            Self::Polynomial(t) => t,
            Self::Maneuver(t) => t,
            Self::Hover(t) => t,
        }
    }
}

impl Trajectory for NativeTrajectory {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        self.get().flat_output(t_s)
    }

    fn lap_time_s(&self) -> Option<f64> {
        self.get().lap_time_s()
    }
}
