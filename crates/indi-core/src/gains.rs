//! Controller gains and the feature switches used for ablation studies.
use nalgebra::Vector3;

use crate::error::check;
use crate::{c, ConfigError, Quadrotor, Real};

/// Diagonal gains of eqs. (17), (28) and the integral gain of eq. (35).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains<T> {
    /// K_x of eq. (17) [1/s²].
    pub k_x: Vector3<T>,
    /// K_v of eq. (17) [1/s].
    pub k_v: Vector3<T>,
    /// K_a of eq. (17) [-].
    pub k_a: Vector3<T>,
    /// K_ξ of eq. (28) [1/s²].
    pub k_xi: Vector3<T>,
    /// K_ξ̇ of eq. (28) [1/s].
    pub k_xi_dot: Vector3<T>,
    /// K_Iω of eq. (35) [PWM duty per rad] (ζ per (rad/s · s)).
    pub k_i_omega: T,
}

/// Closed-loop design targets from which [`Gains::from_poles`] computes the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleDesign {
    /// Natural frequency of the position error dynamics [rad/s].
    pub position_omega_rad_s: f64,
    /// Damping ratio of the position error dynamics.
    pub position_zeta: f64,
    /// Acceleration feedback gain K_a (same on all axes).
    pub k_a: f64,
    /// Natural frequency of the roll/pitch error dynamics [rad/s].
    pub tilt_omega_rad_s: f64,
    /// Damping ratio of roll/pitch.
    pub tilt_zeta: f64,
    /// Natural frequency of the yaw error dynamics [rad/s].
    pub yaw_omega_rad_s: f64,
    /// Damping ratio of yaw.
    pub yaw_zeta: f64,
    /// Bandwidth of the eq. (35) integrator loop [rad/s].
    pub motor_integral_omega_rad_s: f64,
}

impl PoleDesign {
    /// The design behind [`Gains::paper_default`].
    ///
    /// Time-scale separation from the inside out. The motors (τ_m ≈ 30 ms, ≈ 33 rad/s) and the
    /// IMU delay (≈ 6 ms at a 100 Hz IMU) bound the INDI angular-acceleration loop, so roll and
    /// pitch are placed at 14 rad/s, critically damped (with the rate feedback on the unfiltered
    /// gyro, [`Features::unfiltered_rate_feedback`]). Yaw has ≈ 40× less authority (k_μz
    /// against l·k_τ) and is placed at 7 rad/s. Position sits at 6 rad/s with ζ = 1.1, 2.33×
    /// slower than tilt. The motor-speed integrator is slow (5 rad/s): it only has to remove the
    /// slowly growing p(ω) mismatch of battery sag.
    ///
    /// Chosen in the realistic plant with the hardware timing of the TCST vehicle (18 ms motion
    /// capture latency, compensated) on the Table II flights with the **tuning seeds 100–104**
    /// only (the reported figures use seeds 0–9), checked at true τ_m × 1.6 and mass × 0.7 / 1.3.
    /// Mean RMS on the tuning seeds: 12 / 5 / 6 gives 2.64 / 1.57 / 1.67 / 2.60 cm; 14 / 6 / 7
    /// gives 1.74 / 1.05 / 1.08 / 1.35 cm and stays below 5 cm max error at τ_m × 1.6; 15 / 6
    /// diverges at τ_m × 1.6 (ψ̇ = π/2, π) and 16 / 6.5 at mass × 0.7. [`crate::design`] puts
    /// this design at a sensitivity peak of 2.4 (3.65 at τ_m × 1.6).
    pub const fn paper_default() -> Self {
        PoleDesign {
            position_omega_rad_s: 6.0,
            position_zeta: 1.1,
            k_a: 0.0,
            tilt_omega_rad_s: 14.0,
            tilt_zeta: 1.0,
            yaw_omega_rad_s: 7.0,
            yaw_zeta: 1.0,
            motor_integral_omega_rad_s: 5.0,
        }
    }
}

impl<T: Real> Gains<T> {
    /// Pole placement of the linearised loops.
    ///
    /// * Position, eq. (17): with the inner loops ideal (a = a_c, a_f = a), the error
    ///   e = x_ref − x obeys `(1 + K_a) ë + K_v ė + K_x e = 0`, so `K_x = (1+K_a) ω²`,
    ///   `K_v = (1+K_a) 2ζω`.
    /// * Attitude, eqs. (26), (28), (29): the NDI-linearised loop is ξ̈ = u + ξ̈_ref, so the
    ///   error obeys `ë + K_ξ̇ ė + K_ξ e = 0`: `K_ξ = ω²`, `K_ξ̇ = 2ζω`.
    /// * Motor speed, eq. (35): a PWM change δζ moves the steady speed by δζ / p'(ω), so the
    ///   integrator loop has bandwidth `K_Iω / p'(ω_hover)`: `K_Iω = ω_I p'(ω_hover)`.
    pub fn from_poles(d: &PoleDesign, quad: &Quadrotor<T>, g_m_s2: T) -> Result<Self, ConfigError> {
        let f = |name, x: f64| check::non_negative(name, c::<T>(x));
        let (wp, zp, ka) = (
            f("position_omega_rad_s", d.position_omega_rad_s)?,
            f("position_zeta", d.position_zeta)?,
            f("k_a", d.k_a)?,
        );
        let (wt, zt) = (
            f("tilt_omega_rad_s", d.tilt_omega_rad_s)?,
            f("tilt_zeta", d.tilt_zeta)?,
        );
        let (wy, zy) = (
            f("yaw_omega_rad_s", d.yaw_omega_rad_s)?,
            f("yaw_zeta", d.yaw_zeta)?,
        );
        let wi = f("motor_integral_omega_rad_s", d.motor_integral_omega_rad_s)?;
        let two = c::<T>(2.0);
        let one_ka = T::one() + ka;
        let w_h = quad.hover_speed_rad_s(g_m_s2);
        let p = quad.params().pwm_poly;
        let dp = p[1] + two * p[2] * w_h;
        Ok(Gains {
            k_x: Vector3::repeat(one_ka * wp * wp),
            k_v: Vector3::repeat(one_ka * two * zp * wp),
            k_a: Vector3::repeat(ka),
            k_xi: Vector3::new(wt * wt, wt * wt, wy * wy),
            k_xi_dot: Vector3::new(two * zt * wt, two * zt * wt, two * zy * wy),
            k_i_omega: wi * dp,
        })
    }

    /// Validates: every gain finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::non_negative_all("k_x", self.k_x.as_slice())?;
        check::non_negative_all("k_v", self.k_v.as_slice())?;
        check::non_negative_all("k_a", self.k_a.as_slice())?;
        check::non_negative_all("k_xi", self.k_xi.as_slice())?;
        check::non_negative_all("k_xi_dot", self.k_xi_dot.as_slice())?;
        check::non_negative("k_i_omega", self.k_i_omega)?;
        Ok(())
    }

    /// Converts to another scalar type.
    pub fn cast<U: Real>(&self) -> Gains<U> {
        let cv = |x: T| -> U { nalgebra::convert(check::to_f64(x)) };
        Gains {
            k_x: self.k_x.map(cv),
            k_v: self.k_v.map(cv),
            k_a: self.k_a.map(cv),
            k_xi: self.k_xi.map(cv),
            k_xi_dot: self.k_xi_dot.map(cv),
            k_i_omega: cv(self.k_i_omega),
        }
    }
}

impl Gains<f64> {
    /// [`PoleDesign::paper_default`] applied to [`Quadrotor::paper_default`] with g = 9.80665.
    pub fn paper_default() -> Self {
        let q = Quadrotor::paper_default();
        Gains::from_poles(
            &PoleDesign::paper_default(),
            &q,
            crate::STANDARD_GRAVITY_M_S2,
        )
        .unwrap_or(Gains {
            k_x: Vector3::zeros(),
            k_v: Vector3::zeros(),
            k_a: Vector3::zeros(),
            k_xi: Vector3::zeros(),
            k_xi_dot: Vector3::zeros(),
            k_i_omega: 0.0,
        })
    }
}

/// Switches for each part of the controller, all on by default. Turning one off replaces it
/// by the conventional alternative, for ablation studies (`indiquad ablation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Features {
    /// Eq. (20) incremental thrust vector; off: model-based `a_c − g i_z`.
    pub linear_indi: bool,
    /// Eq. (33) incremental moment; off: model-based `J Ω̇_c + Ω × JΩ`.
    pub angular_indi: bool,
    /// Eq. (10) attitude-rate feed-forward from jerk; off: [0, 0, ψ̇_ref].
    pub jerk_feedforward: bool,
    /// Eq. (13) attitude-acceleration feed-forward from snap; off: [0, 0, ψ̈_ref].
    pub snap_feedforward: bool,
    /// Eq. (34) solved by Newton's method; off: one linearised step (state-of-the-art INDI).
    pub newton_inversion: bool,
    /// Evaluate the flatness feed-forward (10), (13) at the thrust vector a_ref − g i_z − f̂_ext/m,
    /// f̂_ext from eq. (18) held constant as Sec. II-B says; off: at a_ref − g i_z (no disturbance).
    pub flatness_with_f_ext: bool,
    /// Saturation priority before eq. (34) (yaw, then thrust, then roll/pitch give way);
    /// off: the Newton iterates are only clamped to the speed bounds.
    pub saturation_priority: bool,
    /// Direction of the eq. (20) thrust vector anchored at the **measured** specific thrust,
    /// the body-z component of the filtered accelerometer `(a_f^b)_z`, instead of the modelled
    /// τ_f: `(τ b_z)_dir = (a_f^b)_z b_z + a_c − a_f` gives φ_c, θ_c of eqs. (22), (23); the
    /// magnitude, eq. (21), stays the paper's incremental `‖τ_f b_z + a_c − a_f‖`. With a mass
    /// (or k_τ) model error, τ_f is off by m_true/m_model and the paper's anchor scales every
    /// tilt increment by m_model/m_true, which eats the tilt/position time-scale separation: a
    /// true mass × 0.7 diverges. Not in the paper; off: eq. (20) for both.
    pub measured_thrust_direction: bool,
    /// The attitude-rate feedback of eq. (28) (ξ̇ = S Ω, and the L_f²h = ṠΩ term of eq. (30))
    /// uses the **unfiltered** (validated) gyro instead of the Butterworth output Ω_f. INDI needs
    /// the filter for Ω̇_f and to match μ_f (eqs. 31–33), not for the damping term, where its
    /// 7.5 ms group delay costs phase margin: with Ω_f a true τ_m × 1.6 diverges at k = 0.9.
    /// Not in the paper; off: Ω_f as eq. (28) writes it.
    pub unfiltered_rate_feedback: bool,
}

impl Default for Features {
    fn default() -> Self {
        Features {
            linear_indi: true,
            angular_indi: true,
            jerk_feedforward: true,
            snap_feedforward: true,
            newton_inversion: true,
            flatness_with_f_ext: true,
            saturation_priority: true,
            measured_thrust_direction: true,
            unfiltered_rate_feedback: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_gains_place_the_poles() {
        let g = Gains::paper_default();
        g.validate().unwrap();
        let d = PoleDesign::paper_default();
        // Characteristic polynomial s² + K_v/(1+K_a) s + K_x/(1+K_a): roots at −ζω ± ω√(ζ²−1).
        let (a1, a0) = (g.k_v[0] / (1.0 + g.k_a[0]), g.k_x[0] / (1.0 + g.k_a[0]));
        assert!((a0.sqrt() - d.position_omega_rad_s).abs() < 1e-12);
        assert!((a1 / (2.0 * a0.sqrt()) - d.position_zeta).abs() < 1e-12);
        assert!((g.k_xi[0].sqrt() - d.tilt_omega_rad_s).abs() < 1e-12);
        assert!(g.k_i_omega > 0.0);
    }
}
