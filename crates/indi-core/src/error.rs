//! Typed configuration errors returned by the fallible constructors.
use core::fmt;

/// Why a parameter set was rejected. Every variant names the offending parameter and,
/// where it is a single number, its value (as `f64`, whatever the scalar type).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// A parameter is NaN or infinite.
    NonFinite {
        /// Parameter name as in the parameter struct.
        param: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A parameter that must be strictly positive is not.
    NonPositive {
        /// Parameter name.
        param: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A parameter that must be non-negative is negative.
    Negative {
        /// Parameter name.
        param: &'static str,
        /// The bad value.
        value: f64,
    },
    /// A lower bound is not strictly below its upper bound.
    BoundsOrder {
        /// Name of the bound pair.
        param: &'static str,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A matrix that must be symmetric is not (largest asymmetry given).
    NotSymmetric {
        /// Parameter name.
        param: &'static str,
        /// max |J − Jᵀ|.
        asymmetry: f64,
    },
    /// A matrix that must be positive definite is not.
    NotPositiveDefinite {
        /// Parameter name.
        param: &'static str,
    },
    /// A filter cutoff at or above the Nyquist frequency of its sample rate.
    AboveNyquist {
        /// Parameter name.
        param: &'static str,
        /// The cutoff in rad/s.
        cutoff_rad_s: f64,
        /// The Nyquist frequency π·rate in rad/s.
        nyquist_rad_s: f64,
    },
    /// The PWM polynomial p(ω) of eq. (35) is not increasing on the motor speed range.
    NotMonotonic {
        /// Parameter name.
        param: &'static str,
        /// A speed (rad/s) where dp/dω ≤ 0.
        at: f64,
    },
    /// A value is outside its allowed range.
    OutOfRange {
        /// Parameter name.
        param: &'static str,
        /// The bad value.
        value: f64,
    },
}

impl ConfigError {
    /// The parameter the error is about.
    pub fn param(&self) -> &'static str {
        match *self {
            ConfigError::NonFinite { param, .. }
            | ConfigError::NonPositive { param, .. }
            | ConfigError::Negative { param, .. }
            | ConfigError::BoundsOrder { param, .. }
            | ConfigError::NotSymmetric { param, .. }
            | ConfigError::NotPositiveDefinite { param }
            | ConfigError::AboveNyquist { param, .. }
            | ConfigError::NotMonotonic { param, .. }
            | ConfigError::OutOfRange { param, .. } => param,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigError::NonFinite { param, value } => {
                write!(f, "{param} must be finite, got {value}")
            }
            ConfigError::NonPositive { param, value } => {
                write!(f, "{param} must be > 0, got {value}")
            }
            ConfigError::Negative { param, value } => {
                write!(f, "{param} must be >= 0, got {value}")
            }
            ConfigError::BoundsOrder { param, lower, upper } => {
                write!(f, "{param}: lower bound {lower} must be < upper bound {upper}")
            }
            ConfigError::NotSymmetric { param, asymmetry } => {
                write!(f, "{param} must be symmetric, max |J - J^T| = {asymmetry}")
            }
            ConfigError::NotPositiveDefinite { param } => {
                write!(f, "{param} must be positive definite")
            }
            ConfigError::AboveNyquist { param, cutoff_rad_s, nyquist_rad_s } => write!(
                f,
                "{param} = {cutoff_rad_s} rad/s must be below the Nyquist frequency {nyquist_rad_s} rad/s"
            ),
            ConfigError::NotMonotonic { param, at } => write!(
                f,
                "{param}: p(omega) must increase over the motor speed range, dp/domega <= 0 at {at} rad/s"
            ),
            ConfigError::OutOfRange { param, value } => {
                write!(f, "{param} is out of range: {value}")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// Small helpers the constructors share.
pub(crate) mod check {
    use super::ConfigError;
    use crate::Real;

    pub fn to_f64<T: Real>(x: T) -> f64 {
        nalgebra::try_convert(x).unwrap_or(f64::NAN)
    }

    pub fn finite<T: Real>(param: &'static str, x: T) -> Result<T, ConfigError> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(ConfigError::NonFinite {
                param,
                value: to_f64(x),
            })
        }
    }

    pub fn positive<T: Real>(param: &'static str, x: T) -> Result<T, ConfigError> {
        finite(param, x)?;
        if x > T::zero() {
            Ok(x)
        } else {
            Err(ConfigError::NonPositive {
                param,
                value: to_f64(x),
            })
        }
    }

    pub fn non_negative<T: Real>(param: &'static str, x: T) -> Result<T, ConfigError> {
        finite(param, x)?;
        if x >= T::zero() {
            Ok(x)
        } else {
            Err(ConfigError::Negative {
                param,
                value: to_f64(x),
            })
        }
    }

    pub fn ordered<T: Real>(param: &'static str, lo: T, hi: T) -> Result<(), ConfigError> {
        finite(param, lo)?;
        finite(param, hi)?;
        if lo < hi {
            Ok(())
        } else {
            Err(ConfigError::BoundsOrder {
                param,
                lower: to_f64(lo),
                upper: to_f64(hi),
            })
        }
    }

    /// 0 < x ≤ 1 (forgetting factors): non-positive or non-finite as in [`positive`], above 1
    /// [`ConfigError::OutOfRange`].
    #[cfg(feature = "adaptive")]
    pub fn unit_fraction<T: Real>(param: &'static str, x: T) -> Result<T, ConfigError> {
        positive(param, x)?;
        if x <= T::one() {
            Ok(x)
        } else {
            Err(ConfigError::OutOfRange {
                param,
                value: to_f64(x),
            })
        }
    }

    /// Every element non-negative (diagonal gain vectors).
    pub fn non_negative_all<T: Real>(param: &'static str, v: &[T]) -> Result<(), ConfigError> {
        for &x in v {
            non_negative(param, x)?;
        }
        Ok(())
    }
}
