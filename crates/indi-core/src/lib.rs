//! # indi-core
//!
//! The hard-real-time part of **indiquad**: the trajectory-tracking controller of
//! E. Tal and S. Karaman, *Accurate Tracking of Aggressive Quadrotor Trajectories using
//! Incremental Nonlinear Dynamic Inversion and Differential Flatness* (CDC 2018).
//!
//! `#![no_std]`, no heap, generic over `f32` and `f64`, panic-free step functions.
//! Constructors validate their parameters and return [`ConfigError`]; per-step functions are
//! infallible and report problems through [`pipeline::Status`].
//!
//! ## Table I, one module per row
//!
//! | Table I row | module | equations |
//! |---|---|---|
//! | LPF (IMU + motor speeds) | [`filter`] | Sec. III (Butterworth-2 with derivative output) |
//! | Position and velocity control (PD) | [`position`] | (16), (17) |
//! | Linear acceleration control (INDI) | [`linear_accel`] | (18)–(23) |
//! | Jerk and snap tracking (differential flatness) | [`flatness`] | (9)–(15) |
//! | Attitude and attitude-rate control (NDI) | [`attitude`] | (24)–(30) |
//! | Angular acceleration control (INDI) | [`angular_accel`] | (31)–(33) |
//! | Moment and thrust control (inversion) | [`allocation`] | (5)–(7), (34) |
//! | Motor speed control (integrative) | [`motor`] | (35) |
//!
//! With the cargo feature `adaptive` (off by default), `adaptive` estimates the rotor
//! effectiveness of eq. (6) online (adaptive INDI, `ControllerConfig::adapt_effectiveness`);
//! without it the crate has neither its code nor its state nor its output fields.
//!
//! [`pipeline::Controller`] composes them into one step. [`vehicle`] holds the G1/G2 model,
//! [`kinematics`] the ZYX Euler-angle kinematics (S, S⁻¹, Ṡ) shared by several rows.
//!
//! ## Conventions
//! Inertial frame z down (gravity `+g i_z`), body frame FRD, ZYX Euler angles ξ = [φ θ ψ],
//! `R = [b_x b_y b_z]` maps body to inertial coordinates, specific thrust τ = T/m is negative
//! (thrust acts along −b_z). SI units everywhere.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

#[cfg(feature = "adaptive")]
pub mod adaptive;
pub mod allocation;
pub mod angular_accel;
pub mod attitude;
pub mod design;
pub mod error;
pub mod filter;
pub mod flatness;
pub mod gains;
pub mod hopf;
pub mod kinematics;
pub mod latency;
pub mod linear_accel;
pub mod math32;
pub mod motor;
#[cfg(feature = "adaptive")]
pub mod motor_lag;
pub mod pipeline;
pub mod position;
pub mod quaternion;
pub mod vehicle;

pub use error::ConfigError;
pub use gains::{Features, Gains};
pub use pipeline::{
    AttitudeCommand, AttitudeLaw, ControlOutput, Controller, ControllerConfig, FlatOutput,
    Measurement, Status, ROTATION_TOLERANCE,
};
pub use vehicle::{Quadrotor, QuadrotorParams};

/// Floating-point scalar the controller is generic over (`f32` or `f64`).
///
/// Linear algebra goes through [`nalgebra::RealField`]. The elementary functions that a
/// controller step evaluates go through the methods below, so that each precision can pick
/// its implementation:
///
/// - `f64` delegates to `RealField`, which is libm under `no_std` and std's functions with
///   nalgebra's `std` feature. These are exactly the calls used before these methods
///   existed, so f64 results are bit-identical.
/// - `f32` uses [`math32`]: single-precision polynomials and the hardware square root, with
///   no `f64` arithmetic anywhere.
pub trait Real: nalgebra::RealField + Copy {
    /// `true` for NaN (nalgebra's `RealField` has `is_finite` but no `is_nan`).
    #[inline(always)]
    #[allow(clippy::eq_op)]
    fn is_nan_value(self) -> bool {
        self != self
    }
    /// (sin x, cos x), x in radians.
    fn fsin_cos(self) -> (Self, Self);
    /// sin x, x in radians.
    fn fsin(self) -> Self;
    /// cos x, x in radians.
    fn fcos(self) -> Self;
    /// tan x, x in radians.
    fn ftan(self) -> Self;
    /// atan2(self, x) ∈ [−π, π] in radians.
    fn fatan2(self, x: Self) -> Self;
    /// asin x ∈ [−π/2, π/2] in radians (NaN outside [−1, 1]).
    fn fasin(self) -> Self;
    /// √x, correctly rounded.
    fn fsqrt(self) -> Self;
    /// Euclidean norm of a 3-vector, `√(v·v)` (the same operations as nalgebra's `norm`).
    #[inline(always)]
    fn fnorm(v: &nalgebra::Vector3<Self>) -> Self {
        v.norm_squared().fsqrt()
    }
}

impl Real for f64 {
    #[inline(always)]
    fn fsin_cos(self) -> (f64, f64) {
        nalgebra::ComplexField::sin_cos(self)
    }
    #[inline(always)]
    fn fsin(self) -> f64 {
        nalgebra::ComplexField::sin(self)
    }
    #[inline(always)]
    fn fcos(self) -> f64 {
        nalgebra::ComplexField::cos(self)
    }
    #[inline(always)]
    fn ftan(self) -> f64 {
        nalgebra::ComplexField::tan(self)
    }
    #[inline(always)]
    fn fatan2(self, x: f64) -> f64 {
        nalgebra::RealField::atan2(self, x)
    }
    #[inline(always)]
    fn fasin(self) -> f64 {
        nalgebra::ComplexField::asin(self)
    }
    #[inline(always)]
    fn fsqrt(self) -> f64 {
        nalgebra::ComplexField::sqrt(self)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn fsin_cos(self) -> (f32, f32) {
        math32::sin_cos(self)
    }
    #[inline(always)]
    fn fsin(self) -> f32 {
        math32::sin_cos(self).0
    }
    #[inline(always)]
    fn fcos(self) -> f32 {
        math32::sin_cos(self).1
    }
    #[inline(always)]
    fn ftan(self) -> f32 {
        math32::tan(self)
    }
    #[inline(always)]
    fn fatan2(self, x: f32) -> f32 {
        math32::atan2(self, x)
    }
    #[inline(always)]
    fn fasin(self) -> f32 {
        math32::asin(self)
    }
    #[inline(always)]
    fn fsqrt(self) -> f32 {
        math32::sqrt(self)
    }
}

/// Converts an `f64` literal to the scalar type `T`.
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Standard gravity in m/s², used as `g` in eq. (2) unless a configuration says otherwise.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// The paper's Butterworth cutoff on the IMU and motor speeds, ω_c = 188.5 rad/s (30 Hz): the
/// default of [`ControllerConfig::filter_cutoff_rad_s`] and of the loop analysis in [`design`].
pub const FILTER_CUTOFF_RAD_S: f64 = 188.5;

/// `true` if every element is finite.
#[inline]
pub(crate) fn all_finite<T: Real, R: nalgebra::Dim, C: nalgebra::Dim, S>(
    m: &nalgebra::Matrix<T, R, C, S>,
) -> bool
where
    S: nalgebra::RawStorage<T, R, C>,
{
    // x·0 is ±0 for finite x and NaN for ±∞ and NaN, so the sum is 0 exactly when every
    // element is finite: the same answer as `iter().all(is_finite)`, without a branch per
    // element (this runs on every input channel and in every Newton iteration).
    m.iter().fold(T::zero(), |acc, &x| acc + x * T::zero()) == T::zero()
}

/// `a.max(b)` for a `b` that is not NaN (then equal: a NaN `a` gives `b`), by one comparison.
/// `f32::max` is a call to `fmaxf` on FPUs without `vmaxnm` (Cortex-M4F).
#[inline(always)]
pub(crate) fn max_nn<T: Real>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

/// `a.min(b)` for a `b` that is not NaN (then equal: a NaN `a` gives `b`), by one comparison.
#[inline(always)]
pub(crate) fn min_nn<T: Real>(a: T, b: T) -> T {
    if a < b {
        a
    } else {
        b
    }
}

/// Largest |element| of a matrix of finite elements (`m.abs().max()` without a call to `fmaxf`
/// per element).
#[inline(always)]
pub(crate) fn max_abs<T: Real, R: nalgebra::Dim, C: nalgebra::Dim, S>(
    m: &nalgebra::Matrix<T, R, C, S>,
) -> T
where
    S: nalgebra::RawStorage<T, R, C>,
{
    m.iter().fold(T::zero(), |acc, &x| max_nn(x.abs(), acc))
}

/// Unit-test noise: a deterministic uniform \[−1, 1) sequence (xorshift64 with shifts 13, 7,
/// 17; the top 53 bits scaled), so that a failure is reproducible. The seed must be non-zero.
#[cfg(test)]
pub(crate) struct TestRng(pub u64);

#[cfg(test)]
impl TestRng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}
