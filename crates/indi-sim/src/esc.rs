//! ESC map: normalised PWM duty ζ → steady-state motor speed ω_ss.
//!
//! The controller believes ζ = p(ω) = c0 + c1 ω + c2 ω² (eq. (35), `QuadrotorParams::pwm_poly`,
//! regressed from static tests at one battery voltage V_nom, by default 14.8 V). The true ESC follows a slightly
//! different quadratic p_true, and its speed scales with the battery voltage:
//!
//! `ω_ss(ζ, V) = clip(p_true⁻¹(ζ) · V / V_nom, 0, ω_max)`
//!
//! (speed ∝ applied voltage, ζ·V, for a BLDC motor with small winding resistance — the
//! simplification used here). With the ESC mismatch switched off, p_true = p; with battery sag
//! switched off, V = V_nom.
//!
//! Default p_true = 0.045 + 2.45·10⁻⁴ ω + 5.4·10⁻⁸ ω²: against the controller's default
//! p = 0.04 + 2.5·10⁻⁴ ω + 5·10⁻⁸ ω², the same ζ gives ≈ 2.4 % less speed at 500 rad/s,
//! ≈ 1.0 % less at hover (≈ 1390 rad/s) and ≈ 1.2 % less at 2000 rad/s.
use crate::error::{finite_all, positive, SimError};

/// ESC parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EscOptions {
    /// True PWM polynomial `[c0, c1, c2]`: ζ = c0 + c1 ω + c2 ω² at the nominal voltage.
    pub poly: [f64; 3],
    /// Battery voltage at which `poly` (and the controller's p) hold \[V\]
    /// (14.8 V = 3.7 V/cell, the nominal 4S voltage: a bench-supply setting for the static test).
    pub nominal_voltage_v: f64,
}

impl EscOptions {
    /// The true polynomial of the ESC of a vehicle whose modelled p is `model_poly`. `poly` is
    /// the true map of the default vehicle ([`indi_core::QuadrotorParams::paper_default`]);
    /// another vehicle's ESC departs from its own p by the same coefficient ratios,
    /// `c_true,i = (c_model,i / c_default,i) · poly_i` (exactly `poly` for the default vehicle,
    /// a ≈ 1 % speed error for any p of the same shape). A default coefficient of 0 keeps the
    /// model's coefficient.
    pub fn true_poly(&self, model_poly: &[f64; 3]) -> [f64; 3] {
        let d = indi_core::QuadrotorParams::paper_default().pwm_poly;
        let mut out = *model_poly;
        for i in 0..3 {
            if d[i] != 0.0 {
                out[i] = (model_poly[i] / d[i]) * self.poly[i];
            }
        }
        out
    }
}

impl Default for EscOptions {
    fn default() -> Self {
        EscOptions {
            poly: [0.045, 2.45e-4, 5.4e-8],
            nominal_voltage_v: 14.8,
        }
    }
}

/// The ESC map in use for one flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Esc {
    poly: [f64; 3],
    nominal_voltage_v: f64,
    zeta_min: f64,
    zeta_max: f64,
    omega_max_rad_s: f64,
}

impl Esc {
    /// An ESC with polynomial `poly`, nominal voltage, duty range and speed limit.
    /// Requires c1 > 0 (ζ increasing at ω = 0).
    pub fn new(
        poly: [f64; 3],
        nominal_voltage_v: f64,
        zeta_range: (f64, f64),
        omega_max_rad_s: f64,
    ) -> Result<Self, SimError> {
        finite_all("esc.poly", &poly)?;
        positive("esc.poly[1]", poly[1])?;
        positive("esc.nominal_voltage_v", nominal_voltage_v)?;
        positive("omega_max_rad_s", omega_max_rad_s)?;
        Ok(Esc {
            poly,
            nominal_voltage_v,
            zeta_min: zeta_range.0,
            zeta_max: zeta_range.1,
            omega_max_rad_s,
        })
    }

    /// p_true⁻¹(ζ) at the nominal voltage \[rad/s\] (0 below the dead band ζ < c0).
    pub fn speed_at_nominal_rad_s(&self, zeta: f64) -> f64 {
        indi_core::vehicle::speed_of_pwm_poly(self.poly, zeta.clamp(self.zeta_min, self.zeta_max))
    }

    /// Steady-state motor speed for duty ζ at battery voltage `voltage_v` \[rad/s\].
    pub fn steady_speed_rad_s(&self, zeta: f64, voltage_v: f64) -> f64 {
        if !zeta.is_finite() {
            return 0.0; // an ESC ignores a garbage command (treated as motor off)
        }
        let w = self.speed_at_nominal_rad_s(zeta) * (voltage_v / self.nominal_voltage_v);
        w.clamp(0.0, self.omega_max_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_the_controller_polynomial_is_exact() {
        let p = [0.04, 2.5e-4, 5.0e-8];
        let esc = Esc::new(p, 15.6, (0.0, 1.0), 2400.0).unwrap();
        for w in [300.0, 1000.0, 1386.0, 2200.0] {
            let z = p[0] + p[1] * w + p[2] * w * w;
            assert!((esc.steady_speed_rad_s(z, 15.6) - w).abs() < 1e-9);
        }
        assert_eq!(esc.steady_speed_rad_s(0.01, 15.6), 0.0);
        assert_eq!(esc.steady_speed_rad_s(f64::NAN, 15.6), 0.0);
    }

    #[test]
    fn default_mismatch_is_a_few_percent() {
        let p = [0.04, 2.5e-4, 5.0e-8];
        let esc = Esc::new(EscOptions::default().poly, 15.6, (0.0, 1.0), 2400.0).unwrap();
        for w in [500.0, 1386.0, 2000.0] {
            let z = p[0] + p[1] * w + p[2] * w * w;
            let rel = esc.steady_speed_rad_s(z, 15.6) / w - 1.0;
            assert!(rel < -0.005 && rel > -0.04, "{w}: {rel}");
        }
    }

    /// The default vehicle keeps `poly` bit for bit; the racer's ESC gets a mismatch of the
    /// same size relative to its own p (checked through the speed it delivers).
    #[test]
    fn mismatch_follows_the_vehicle_polynomial() {
        let o = EscOptions::default();
        let d = indi_core::QuadrotorParams::paper_default();
        assert_eq!(o.true_poly(&d.pwm_poly), o.poly);
        let r = indi_core::QuadrotorParams::racer();
        let p = r.pwm_poly;
        let esc = Esc::new(o.true_poly(&p), 14.8, (0.0, 1.0), r.omega_max_rad_s).unwrap();
        for w in [400.0, 978.0, 2000.0] {
            let z = p[0] + p[1] * w + p[2] * w * w;
            let rel = esc.steady_speed_rad_s(z, 14.8) / w - 1.0;
            assert!(rel.abs() > 1e-4 && rel.abs() < 0.04, "{w}: {rel}");
        }
    }
}
