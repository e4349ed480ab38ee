//! Typed errors of the simulator. Nothing in this crate panics on bad input: every
//! constructor and [`crate::Scenario::simulate`] validates and returns a [`SimError`].
use core::fmt;

use indi_core::ConfigError;

use crate::flight::Flight;

/// Why a simulation (or one of its building blocks) was refused or stopped.
pub enum SimError {
    /// An argument is out of its allowed range (non-finite, non-positive, ...).
    InvalidArgument {
        /// Name of the argument or option field (e.g. `"k"`, `"plant_rate_hz"`).
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// An argument is outside its allowed interval `(min, max]` (or is not finite).
    OutOfRange {
        /// Name of the argument (e.g. `"rate_rad_s"`).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Exclusive lower bound.
        min: f64,
        /// Inclusive upper bound (∞: none).
        max: f64,
    },
    /// The plant rate is not an integer multiple of the controller rate (or a sensor is
    /// faster than the plant).
    RateMismatch {
        /// Name of the faster/slower pair, e.g. `"plant_rate_hz/controller_rate_hz"`.
        name: &'static str,
        /// Rate that must be the (integer) multiple \[Hz\].
        fast_hz: f64,
        /// The other rate \[Hz\].
        slow_hz: f64,
    },
    /// The trajectory asks more of the vehicle than it can give (feasibility check before flight).
    Infeasible {
        /// The quantity that is over its limit, e.g. `"specific thrust (m/s^2)"`.
        quantity: &'static str,
        /// Its peak (or, for lower limits, its minimum) over the flight.
        peak: f64,
        /// The limit it violates.
        limit: f64,
        /// Time of the peak along the trajectory \[s\].
        t_s: f64,
    },
    /// The trajectory returned a non-finite value.
    NonFiniteTrajectory {
        /// The field of the flat output (e.g. `"snap_m_s4"`).
        field: &'static str,
        /// Time at which it was evaluated \[s\].
        t_s: f64,
    },
    /// The trajectory's derivatives are not consistent with its values (a jump, or a
    /// derivative that is not the derivative of the field above it): it is not C⁴.
    Discontinuous {
        /// The field whose change does not match the integral of its derivative.
        field: &'static str,
        /// Start of the sampling interval where the mismatch was found \[s\].
        t_s: f64,
        /// Mismatch found \[unit of the field\].
        mismatch: f64,
    },
    /// No duration was given and the trajectory is not periodic (`lap_time_s` is `None`).
    MissingDuration,
    /// The controller or vehicle configuration was rejected by `indi-core`.
    Config(ConfigError),
    /// The flight diverged (non-finite state or position error above
    /// [`crate::PlantOptions::abort_position_error_m`]). The log up to that point is kept.
    Diverged {
        /// Time at which the flight was stopped \[s\].
        t_s: f64,
        /// Position error at that time \[m\] (NaN if the state was not finite).
        position_error_m: f64,
        /// The log up to and including the last controller step.
        flight: Box<Flight>,
    },
}

impl From<ConfigError> for SimError {
    fn from(e: ConfigError) -> Self {
        SimError::Config(e)
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidArgument { name, value } => {
                write!(f, "invalid argument {name} = {value}")
            }
            SimError::OutOfRange { name, value, min, max } => write!(
                f,
                "invalid argument {name} = {value}: must be finite and in ({min}, {max}]"
            ),
            SimError::RateMismatch { name, fast_hz, slow_hz } => write!(
                f,
                "{name}: {fast_hz} Hz must be an integer multiple of (and not below) {slow_hz} Hz"
            ),
            SimError::Infeasible { quantity, peak, limit, t_s } => write!(
                f,
                "infeasible trajectory: {quantity} reaches {peak:.4} at t = {t_s:.3} s, limit {limit:.4}"
            ),
            SimError::NonFiniteTrajectory { field, t_s } => {
                write!(f, "trajectory returned a non-finite {field} at t = {t_s} s")
            }
            SimError::Discontinuous { field, t_s, mismatch } => write!(
                f,
                "trajectory is not smooth: {field} does not match the integral of its derivative \
                 near t = {t_s:.4} s (mismatch {mismatch:.3e})"
            ),
            SimError::MissingDuration => write!(
                f,
                "duration_s is required for a trajectory without a lap time"
            ),
            SimError::Config(e) => write!(f, "configuration rejected: {e}"),
            SimError::Diverged { t_s, position_error_m, .. } => write!(
                f,
                "flight diverged at t = {t_s:.3} s (position error {position_error_m:.3} m)"
            ),
        }
    }
}

impl fmt::Debug for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The Diverged variant carries a whole flight log: print the summary only.
        write!(f, "SimError({self})")
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Config(e) => Some(e),
            _ => None,
        }
    }
}

/// `Ok(x)` if `x` is finite and > 0, else [`SimError::OutOfRange`] with the interval (0, ∞].
pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        // OutOfRange names the allowed interval in its message.
        Err(SimError::OutOfRange {
            name,
            value: x,
            min: 0.0,
            max: f64::INFINITY,
        })
    }
}

/// `Ok(x)` if `x` is finite and ≥ 0, else [`SimError::InvalidArgument`].
pub(crate) fn non_negative(name: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(SimError::InvalidArgument { name, value: x })
    }
}

/// `Ok(x)` if `x` is finite, else [`SimError::InvalidArgument`].
pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SimError::InvalidArgument { name, value: x })
    }
}

/// Every element of a slice finite and ≥ 0.
pub(crate) fn non_negative_all(name: &'static str, v: &[f64]) -> Result<(), SimError> {
    v.iter()
        .try_for_each(|&x| non_negative(name, x).map(|_| ()))
}

/// Every element of a slice finite.
pub(crate) fn finite_all(name: &'static str, v: &[f64]) -> Result<(), SimError> {
    v.iter().try_for_each(|&x| finite(name, x).map(|_| ()))
}
