//! The native trajectory classes of `indiquad._core`, listed once: what a flight takes from a
//! Python object to fly it without the GIL.
use std::borrow::Cow;

use indi_core::FlatOutput;
use indi_sim::{
    Hover as CoreHover, Lissajous as CoreLissajous, Maneuver as CoreManeuver,
    Polynomial as CorePolynomial, Trajectory,
};
use pyo3::prelude::*;

use crate::maneuver::Maneuver;
use crate::trajectory::{Hover, Lissajous, Polynomial};

/// A native trajectory taken from its Python object: what flies without the GIL (`simulate`,
/// `simulate_many`, `reference_state`). The one list of the native classes. The small ones are
/// copied; a polynomial (whose segments can be long) is borrowed from its frozen Python object
/// for a call, and copied only by [`NativeTrajectory::into_owned`] (a `simulate_many` job).
#[derive(Clone)]
pub enum NativeTrajectory<'a> {
    Lissajous(CoreLissajous),
    Polynomial(Cow<'a, CorePolynomial>),
    Maneuver(CoreManeuver),
    Hover(CoreHover),
}

impl<'a> NativeTrajectory<'a> {
    /// The native trajectory `obj` is, or None for any other object.
    pub fn of(obj: &'a Bound<'_, PyAny>) -> Option<Self> {
        if let Ok(l) = obj.cast::<Lissajous>() {
            Some(Self::Lissajous(l.get().inner))
        } else if let Ok(p) = obj.cast::<Polynomial>() {
            Some(Self::Polynomial(Cow::Borrowed(&p.get().inner)))
        } else if let Ok(m) = obj.cast::<Maneuver>() {
            Some(Self::Maneuver(m.get().inner))
        } else if let Ok(h) = obj.cast::<Hover>() {
            Some(Self::Hover(h.get().inner))
        } else {
            None
        }
    }

    /// A copy that outlives `obj` (a job of `simulate_many`, flown after the conversion).
    pub fn into_owned(self) -> NativeTrajectory<'static> {
        match self {
            Self::Lissajous(t) => NativeTrajectory::Lissajous(t),
            Self::Polynomial(t) => NativeTrajectory::Polynomial(Cow::Owned(t.into_owned())),
            Self::Maneuver(t) => NativeTrajectory::Maneuver(t),
            Self::Hover(t) => NativeTrajectory::Hover(t),
        }
    }

    /// The trajectory behind the variant.
    fn get(&self) -> &dyn Trajectory {
        match self {
            Self::Lissajous(t) => t,
            Self::Polynomial(t) => t.as_ref(),
            Self::Maneuver(t) => t,
            Self::Hover(t) => t,
        }
    }
}

impl Trajectory for NativeTrajectory<'_> {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        self.get().flat_output(t_s)
    }

    fn lap_time_s(&self) -> Option<f64> {
        self.get().lap_time_s()
    }
}
