//! Table I, "LPF": second-order Butterworth low-pass filter with derivative output (Sec. III).
//!
//! ## Realisation
//! The continuous filter `H(s) = ω_c² / (s² + √2 ω_c s + ω_c²)` is written in controllable
//! canonical form with states `x₁ = y` (filtered signal) and `x₂ = ẏ` (its derivative — the
//! paper's Ω̇_f "readily available if a canonical realization is used"):
//!
//! ```text
//! ẋ₁ = x₂
//! ẋ₂ = −ω_c² x₁ − √2 ω_c x₂ + ω_c² u
//! ```
//!
//! ## Discretisation: trapezoidal rule (Tustin) with prewarping
//! `(I − AΔt/2) x[k+1] = (I + AΔt/2) x[k] + (BΔt/2)(u[k] + u[k+1])`, with ω_c replaced by
//! `ω_c' = (2/Δt) tan(ω_c Δt/2)`. Why: (i) the output transfer function is then exactly the
//! standard digital Butterworth (bilinear transform, as `scipy.signal.butter` and the biquads of
//! Paparazzi/Crazyflie), with the −3 dB point exactly at ω_c; (ii) it is A-stable and maps the
//! whole jω axis, so there is no aliasing of the response near Nyquist; (iii) the derivative
//! state obeys the trapezoid identity `(y[k+1] − y[k])/Δt = (ẏ[k] + ẏ[k+1])/2` exactly, so the
//! derivative output is consistent with the filtered signal it differentiates (needed so that
//! Ω̇_f and Ω_f of eqs. (31), (33) describe the same signal).
//!
//! The same coefficients are used for every channel ([`FilterBank`]), so accelerometer, gyro
//! and motor speeds incur the same phase lag (Sec. III-B).
use nalgebra::SVector;

use crate::error::check;
use crate::{c, ConfigError, Real};

/// Discrete coefficients of the Tustin-discretised Butterworth-2 state-space filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2Coeffs<T> {
    /// `Ad = (I − AΔt/2)⁻¹ (I + AΔt/2)`, row-major 2×2.
    ad: [[T; 2]; 2],
    /// `Bd = (I − AΔt/2)⁻¹ BΔt/2`.
    bd: [T; 2],
    cutoff_rad_s: T,
    rate_hz: T,
}

impl<T: Real> Butterworth2Coeffs<T> {
    /// Designs the filter for cutoff ω_c [rad/s] at sample rate \[Hz\]. Requires rate > 0 and
    /// 0 < ω_c < π·rate (Nyquist).
    pub fn new(cutoff_rad_s: T, rate_hz: T) -> Result<Self, ConfigError> {
        check::positive("rate_hz", rate_hz)?;
        check::positive("filter_cutoff_rad_s", cutoff_rad_s)?;
        let nyquist = T::pi() * rate_hz;
        if cutoff_rad_s >= nyquist {
            return Err(ConfigError::AboveNyquist {
                param: "filter_cutoff_rad_s",
                cutoff_rad_s: check::to_f64(cutoff_rad_s),
                nyquist_rad_s: check::to_f64(nyquist),
            });
        }
        let dt = T::one() / rate_hz;
        let two = c::<T>(2.0);
        let wc = two / dt * (cutoff_rad_s * dt / two).ftan(); // prewarped
        let a21 = -wc * wc;
        let a22 = -c::<T>(core::f64::consts::SQRT_2) * wc; // −√2 ω_c'
        let h = dt / two;
        // M = I − A h = [[1, −h], [−a21 h, 1 − a22 h]], N = I + A h.
        let (m11, m12, m21, m22) = (T::one(), -h, -a21 * h, T::one() - a22 * h);
        let det = m11 * m22 - m12 * m21;
        let (i11, i12, i21, i22) = (m22 / det, -m12 / det, -m21 / det, m11 / det);
        let (n11, n12, n21, n22) = (T::one(), h, a21 * h, T::one() + a22 * h);
        let ad = [
            [i11 * n11 + i12 * n21, i11 * n12 + i12 * n22],
            [i21 * n11 + i22 * n21, i21 * n12 + i22 * n22],
        ];
        let b2 = wc * wc * h; // B h = [0, ω_c'² h]
        let bd = [i12 * b2, i22 * b2];
        Ok(Butterworth2Coeffs {
            ad,
            bd,
            cutoff_rad_s,
            rate_hz,
        })
    }

    /// Cutoff ω_c [rad/s] (the design value; the digital −3 dB point).
    pub fn cutoff_rad_s(&self) -> T {
        self.cutoff_rad_s
    }
    /// Sample rate \[Hz\].
    pub fn rate_hz(&self) -> T {
        self.rate_hz
    }
}

/// State of one filter channel: `[y, ẏ]` and the previous input.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ChannelState<T> {
    y: T,
    y_dot: T,
    u_prev: T,
}

/// `N` channels sharing one set of coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterBank<T: Real, const N: usize> {
    coeffs: Butterworth2Coeffs<T>,
    state: [ChannelState<T>; N],
    initialised: bool,
}

impl<T: Real, const N: usize> FilterBank<T, N> {
    /// A bank of `N` channels; starts un-initialised (the first sample sets the state at rest).
    pub fn new(coeffs: Butterworth2Coeffs<T>) -> Self {
        let z = ChannelState {
            y: T::zero(),
            y_dot: T::zero(),
            u_prev: T::zero(),
        };
        FilterBank {
            coeffs,
            state: [z; N],
            initialised: false,
        }
    }

    /// Forgets all state; the next sample re-initialises at rest.
    pub fn reset(&mut self) {
        self.initialised = false;
    }

    /// Sets every channel at rest on `u` (y = u, ẏ = 0).
    pub fn init_at_rest(&mut self, u: &SVector<T, N>) {
        for (s, &ui) in self.state.iter_mut().zip(u.iter()) {
            *s = ChannelState {
                y: ui,
                y_dot: T::zero(),
                u_prev: ui,
            };
        }
        self.initialised = true;
    }

    /// Feeds one sample per channel; returns `(y, ẏ)`. The first sample after construction or
    /// [`reset`](Self::reset) initialises at rest. Non-finite inputs must be screened by the caller.
    pub fn step(&mut self, u: &SVector<T, N>) -> (SVector<T, N>, SVector<T, N>) {
        if !self.initialised {
            self.init_at_rest(u);
        }
        let a = &self.coeffs.ad;
        let b = &self.coeffs.bd;
        let mut y = SVector::<T, N>::zeros();
        let mut yd = SVector::<T, N>::zeros();
        for (i, s) in self.state.iter_mut().enumerate() {
            let us = s.u_prev + u[i];
            let y1 = a[0][0] * s.y + a[0][1] * s.y_dot + b[0] * us;
            let y2 = a[1][0] * s.y + a[1][1] * s.y_dot + b[1] * us;
            *s = ChannelState {
                y: y1,
                y_dot: y2,
                u_prev: u[i],
            };
            y[i] = y1;
            yd[i] = y2;
        }
        (y, yd)
    }

    /// The coefficients.
    pub fn coeffs(&self) -> &Butterworth2Coeffs<T> {
        &self.coeffs
    }
}

/// A single-channel filter (convenience for users and tests).
pub type Butterworth2<T> = FilterBank<T, 1>;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    /// After `reset` the next sample starts the filter at rest on it (y = u, ẏ = 0), as the
    /// first sample after construction does; without it the old state carries on.
    #[test]
    fn reset_restarts_at_rest_on_the_next_sample() {
        let coeffs = Butterworth2Coeffs::new(crate::FILTER_CUTOFF_RAD_S, 500.0).unwrap();
        let mut f = FilterBank::<f64, 2>::new(coeffs);
        for _ in 0..50 {
            f.step(&nalgebra::Vector2::new(10.0, -4.0));
        }
        let u = nalgebra::Vector2::new(3.0, 7.0);
        let mut carried = f;
        f.reset();
        assert_eq!(f.step(&u), (u, nalgebra::Vector2::zeros()));
        let (y, _) = carried.step(&u);
        assert!((y - u).abs().min() > 1.0, "{y}");
    }

    /// Steady-state gain and phase of the filter at `f_hz`, by least-squares fit of its
    /// response to a long sinusoid (independent of the realisation's algebra).
    fn measured_response(wc: f64, rate: f64, f_hz: f64) -> (f64, f64) {
        let mut f = Butterworth2::<f64>::new(Butterworth2Coeffs::new(wc, rate).unwrap());
        let dt = 1.0 / rate;
        let n = (rate * 4.0) as usize;
        let (mut sc, mut ss) = (0.0, 0.0);
        let mut cnt = 0.0;
        for k in 0..n {
            let t = k as f64 * dt;
            let w = 2.0 * core::f64::consts::PI * f_hz;
            let (y, _) = f.step(&Vector1::new((w * t).sin()));
            if k > n / 2 {
                sc += y[0] * (w * t).cos();
                ss += y[0] * (w * t).sin();
                cnt += 1.0;
            }
        }
        let (a, b) = (2.0 * ss / cnt, 2.0 * sc / cnt);
        ((a * a + b * b).sqrt(), b.atan2(a))
    }

    #[test]
    fn cutoff_is_minus_3db() {
        // At the CDC paper's 500 Hz and the TCST vehicle's 2 kHz (the coefficients depend on
        // the rate; the response at the cut-off must not).
        for rate in [500.0, 2000.0] {
            let (g, _) = measured_response(188.5, rate, 188.5 / (2.0 * core::f64::consts::PI));
            assert!(
                (g - core::f64::consts::FRAC_1_SQRT_2).abs() < 2e-3,
                "{rate}: {g}"
            );
        }
    }

    #[test]
    fn matches_analytic_continuous_at_low_frequency() {
        // At f ≪ rate the digital filter approaches the analog Butterworth.
        let wc = 188.5;
        for f_hz in [1.0, 3.0] {
            let w = 2.0 * core::f64::consts::PI * f_hz;
            let x = w / wc;
            let mag = 1.0 / (1.0 + x.powi(4)).sqrt();
            let ph = -(2f64.sqrt() * x).atan2(1.0 - x * x);
            let (g, p) = measured_response(wc, 5000.0, f_hz);
            assert!(
                (g - mag).abs() < 2e-3 && (p - ph).abs() < 5e-3,
                "{f_hz}: {g} {mag} {p} {ph}"
            );
        }
    }

    #[test]
    fn derivative_obeys_trapezoid_identity() {
        let mut f = Butterworth2::<f64>::new(Butterworth2Coeffs::new(188.5, 500.0).unwrap());
        let dt = 1.0 / 500.0;
        let (mut y0, mut d0) = f.step(&Vector1::new(0.0));
        for k in 1..400 {
            let u = (0.1 * k as f64).sin() + if k > 100 { 1.0 } else { 0.0 };
            let (y1, d1) = f.step(&Vector1::new(u));
            let lhs = (y1[0] - y0[0]) / dt;
            let rhs = 0.5 * (d0[0] + d1[0]);
            assert!((lhs - rhs).abs() < 1e-9 * (1.0 + lhs.abs()));
            y0 = y1;
            d0 = d1;
        }
    }

    #[test]
    fn rejects_bad_design() {
        assert!(matches!(
            Butterworth2Coeffs::new(2000.0, 500.0),
            Err(ConfigError::AboveNyquist { .. })
        ));
        assert!(Butterworth2Coeffs::new(100.0, 0.0).is_err());
        assert!(Butterworth2Coeffs::new(-1.0, 500.0).is_err());
        assert!(Butterworth2Coeffs::new(f64::NAN, 500.0).is_err());
    }
}
