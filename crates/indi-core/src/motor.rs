//! Table I, "Motor speed control (integrative)", Sec. III-E: eq. (35),
//! `ζ = p(ω_c) + K_Iω ∫(ω_c − ω) dt`, with conditional-integration anti-windup at the PWM limits.
use nalgebra::Vector4;

use crate::{Quadrotor, Real};

/// Integrator state of the four motor-speed loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorSpeedControl<T> {
    integral: Vector4<T>,
}

/// Result of one step of eq. (35).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmCommand<T> {
    /// ζ, clipped to [ζ_min, ζ_max].
    pub pwm: Vector4<T>,
    /// Bit i set if ζ of motor i+1 was clipped.
    pub saturated: u8,
}

impl<T: Real> Default for MotorSpeedControl<T> {
    fn default() -> Self {
        MotorSpeedControl {
            integral: Vector4::zeros(),
        }
    }
}

impl<T: Real> MotorSpeedControl<T> {
    /// Zeroes the integrators.
    pub fn reset(&mut self) {
        self.integral = Vector4::zeros();
    }

    /// Current integrator values K_Iω ∫(ω_c − ω) dt (PWM duty).
    pub fn integral(&self) -> &Vector4<T> {
        &self.integral
    }

    /// Eq. (35) for one step of length `dt_s`. `omega_meas` is the **unfiltered** measured
    /// speed (Sec. III-E: "remains unfiltered here to minimize phase lag"). With
    /// `integrate = false` (failsafe) the integrators are frozen.
    ///
    /// Anti-windup: the integrator is not updated when ζ = p(ω_c) + I is already at a limit
    /// and the error would drive it further out; it is also bounded by ±(ζ_max − ζ_min).
    pub fn step(
        &mut self,
        quad: &Quadrotor<T>,
        k_i_omega: T,
        omega_c: &Vector4<T>,
        omega_meas: &Vector4<T>,
        dt_s: T,
        integrate: bool,
    ) -> PwmCommand<T> {
        let p = quad.params();
        let (lo, hi) = (p.pwm_min, p.pwm_max);
        let span = hi - lo;
        let mut pwm = Vector4::zeros();
        let mut saturated = 0u8;
        for i in 0..4 {
            let ff = quad.pwm_of_speed(omega_c[i]);
            let e = omega_c[i] - omega_meas[i];
            let unsat = ff + self.integral[i];
            let winding = (unsat >= hi && e > T::zero()) || (unsat <= lo && e < T::zero());
            if integrate && !winding && e.is_finite() {
                // Finite here (e is), so two plain comparisons equal `clamp`.
                let x = self.integral[i] + k_i_omega * e * dt_s;
                self.integral[i] = crate::max_nn(crate::min_nn(x, span), -span);
            }
            let z = ff + self.integral[i];
            // In range first (two comparisons in the common case); NaN and ±∞ go to ζ_min, as
            // `if z.is_finite() { z.clamp(lo, hi) } else { lo }`.
            let z_c = if z >= lo && z <= hi {
                z
            } else if z > hi && z.is_finite() {
                hi
            } else {
                lo
            };
            if z_c != z {
                saturated |= 1 << i;
            }
            pwm[i] = z_c;
        }
        PwmCommand { pwm, saturated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feedforward_only_at_zero_error() {
        let q = Quadrotor::paper_default();
        let mut m = MotorSpeedControl::default();
        let w = Vector4::repeat(1386.0);
        let out = m.step(&q, 0.002, &w, &w, 0.002, true);
        assert!((out.pwm[0] - q.pwm_of_speed(1386.0)).abs() < 1e-15);
    }

    /// Eq. (35) integrates over time, not steps: 20 ms of a constant 100 rad/s error gives
    /// K_Iω · 100 · 0.02 at 500 Hz (10 steps) and at 2 kHz (40 steps).
    #[test]
    fn reset_zeroes_the_integrators() {
        let q = Quadrotor::paper_default();
        let mut m = MotorSpeedControl::default();
        let (wc, wm) = (Vector4::repeat(1400.0), Vector4::repeat(1300.0));
        m.step(&q, 0.002, &wc, &wm, 0.002, true);
        assert!(m.integral()[0] > 0.0);
        m.reset();
        assert_eq!(*m.integral(), Vector4::zeros());
    }

    #[test]
    fn integrator_is_bounded_by_the_pwm_span() {
        // ζ_min = 0.1 above the feed-forward of a slow command (p(100 rad/s) = 0.0655): the
        // output saturates only at I = 0.9345, so the bound |I| ≤ ζ_max − ζ_min = 0.9 is what
        // stops the integrator.
        let mut p = crate::QuadrotorParams::paper_default();
        p.pwm_min = 0.1;
        let q = Quadrotor::new(p).unwrap();
        let mut m = MotorSpeedControl::default();
        let (wc, wm) = (Vector4::repeat(100.0), Vector4::zeros());
        for _ in 0..10_000 {
            m.step(&q, 0.002, &wc, &wm, 0.002, true);
        }
        assert!((m.integral()[0] - 0.9).abs() < 1e-12, "{}", m.integral()[0]);
        // A duty below ζ_min is output as ζ_min, flagged.
        let mut fresh = MotorSpeedControl::default();
        let out = fresh.step(&q, 0.002, &wc, &wc, 0.002, true);
        assert_eq!(out.pwm, Vector4::repeat(0.1));
        assert_eq!(out.saturated, 0b1111);
        // At ζ_min a negative error would only wind further down: the integrator holds.
        for _ in 0..100 {
            fresh.step(&q, 0.002, &wc, &Vector4::repeat(200.0), 0.002, true);
        }
        assert_eq!(*fresh.integral(), Vector4::zeros());
    }

    #[test]
    fn a_negative_error_winds_the_integrator_down() {
        // ω faster than commanded, output inside its range: the integrator decreases.
        let q = Quadrotor::paper_default();
        let mut m = MotorSpeedControl::default();
        let (wc, wm, ki) = (Vector4::repeat(1400.0), Vector4::repeat(1450.0), 0.002);
        for _ in 0..10 {
            m.step(&q, ki, &wc, &wm, 0.002, true);
        }
        assert!(
            (m.integral()[0] + 10.0 * ki * 50.0 * 0.002).abs() < 1e-12,
            "{}",
            m.integral()[0]
        );
    }

    #[test]
    fn integral_is_rate_independent() {
        let q = Quadrotor::paper_default();
        let (wc, wm, ki) = (Vector4::repeat(1400.0), Vector4::repeat(1300.0), 0.002);
        for (rate, n) in [(500.0, 10), (2000.0, 40)] {
            let mut m = MotorSpeedControl::default();
            for _ in 0..n {
                m.step(&q, ki, &wc, &wm, 1.0 / rate, true);
            }
            assert!(
                (m.integral()[0] - ki * 100.0 * 0.02).abs() < 1e-12,
                "{rate}"
            );
        }
    }

    #[test]
    fn integrator_ramps_linearly_and_stops_at_limit() {
        let q = Quadrotor::paper_default();
        let mut m = MotorSpeedControl::default();
        let wc = Vector4::repeat(1400.0);
        let wm = Vector4::repeat(1300.0);
        let ki = 0.002;
        for _ in 0..10 {
            m.step(&q, ki, &wc, &wm, 0.002, true);
        }
        assert!((m.integral()[0] - 10.0 * ki * 100.0 * 0.002).abs() < 1e-12);
        // Huge persistent error: output saturates, integrator stops growing (anti-windup).
        for _ in 0..100_000 {
            m.step(&q, ki, &wc, &Vector4::zeros(), 0.002, true);
        }
        let i_sat = m.integral()[0];
        let out = m.step(&q, ki, &wc, &Vector4::zeros(), 0.002, true);
        assert_eq!(out.saturated, 0b1111);
        assert_eq!(out.pwm, Vector4::repeat(1.0)); // ζ_max
        assert_eq!(m.integral()[0], i_sat);
        assert!(q.pwm_of_speed(1400.0) + i_sat <= 1.0 + ki * 1400.0 * 0.002);
    }
}
