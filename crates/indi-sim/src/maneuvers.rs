//! Aerobatic maneuvers that go through inverted flight: a vertical loop, a barrel roll, a
//! split-S and a flip, as [`Trajectory`]s with analytic derivatives up to snap.
//!
//! **Construction.** Every maneuver is a fixed curve `c(φ)` traversed by a phase φ(t):
//!
//! ```text
//! x(t) = x₀ + X(φ) e + Y(φ) l + U(φ) u,   e = [cos ψ₀, sin ψ₀, 0], l = [−sin ψ₀, cos ψ₀, 0], u = −i_z
//! φ̇(t) = Ω · (S(t / T_e) − S((t − t_d) / T_x))
//! ```
//!
//! with e the heading (the direction of travel at entry), l its right-hand side, u up (the
//! inertial frame is z down), Ω the phase rate `rate_rad_s`, T_e/T_x the entry/exit
//! durations and S the degree-9 smoothstep of [`crate::jet`]: the rate ramps from 0 to Ω and
//! back, S′…S⁗ vanish at the junctions, so φ is C⁵ and x is C⁴ everywhere (also at t = 0 and
//! at the end, where the vehicle is at rest in hover: every derivative of φ is zero there). t_d
//! is chosen so that φ ends exactly at its total Φ (2π per lap): `t_d = Φ/Ω + (T_e − T_x)/2`,
//! duration `t_d + T_x`. Before t = 0 and after the end the maneuver holds its end points.
//! The derivatives are exact by forward-mode differentiation ([`crate::jet::Jet`]).
//!
//! **Curves** (r = `radius_m`):
//! * vertical loop: `X = r sin φ, U = r(1 − cos φ)`: a circle in the vertical plane of the
//!   heading, entered at its bottom; the tilt passes through 180° at the top;
//! * barrel roll: `X = (v_f/Ω) φ, Y = r sin φ, U = r(1 − cos φ)`: a helix around the direction
//!   of travel at forward speed v_f; the thrust turns once around e per lap (a 360° roll);
//! * split-S: `X = aφ − 2aπ Ĩ((φ − π)/π), Y = b(φ − sin φ), U = r(1 − cos φ) − h S(φ/2π)`, φ ∈
//!   \[0, 2π\], with a = v_f/Ω, b = `lateral_offset_m`/2π, h = `drop_m`: during φ ∈ \[0, π\] the
//!   vehicle climbs while its thrust rolls about e through the right side to straight down
//!   (the half roll, inverted at the top, still flying forward at v_f); during φ ∈ \[π, 2π\]
//!   the forward speed reverses (X′ goes from a to −a through the smoothstep) while the thrust
//!   turns back up through −e, tilted to the left where it stops the lateral drift (the half
//!   loop down, about 45° off the heading plane with the defaults); it ends `drop_m` lower,
//!   flying −e, offset `lateral_offset_m` to the right;
//! * flip: the loop (`Pitch`) or the helix without forward speed (`Roll`) at a small radius and
//!   a high rate.
//!
//! **Thrust.** At the top of every curve the downward acceleration is r Ω_top², with
//! Ω_top = Ω(1 + ε) the phase rate there ([`ManeuverParams::top_speedup`] ε); the specific
//! thrust ‖a − g i_z‖ there is r Ω_top² − g, so the constructors require `r Ω_top² > g`. Ramps are limited to
//! a quarter turn (`Ω T ≤ π`, so they end before the vehicle tilts past 90°). The remaining
//! margins (minimum thrust above free fall, peak thrust, body rate, moment) are the
//! pre-flight check's ([`crate::check_feasibility`] with
//! [`crate::FeasibilityLimits::limit_tilt`] off). Yaw is the constant heading ψ₀.
use core::f64::consts::PI;

use indi_core::FlatOutput;
use nalgebra::Vector3;

use crate::error::SimError;
use crate::jet::Jet;
use crate::trajectory::Trajectory;

/// Standard gravity \[m/s²\], the default of [`ManeuverParams::gravity_m_s2`].
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;
/// Most laps a looping maneuver may have.
pub const MAX_LAPS: u32 = 100;

/// The axis of a [`ManeuverKind::Flip`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlipAxis {
    /// About the body y axis: a small vertical loop in the heading plane.
    Pitch,
    /// About the body x axis: a small circle in the plane across the heading.
    Roll,
}

/// Which maneuver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ManeuverKind {
    /// Vertical loop in the heading plane.
    Loop,
    /// Helix around the direction of travel.
    BarrelRoll,
    /// Half roll to inverted, half loop down.
    SplitS,
    /// A tight 360° flip.
    Flip(FlipAxis),
}

/// Size and speed of a maneuver. Each constructor documents which fields it uses; the others
/// are ignored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManeuverParams {
    /// Radius r of the circle \[m\].
    pub radius_m: f64,
    /// Phase rate Ω once ramped up \[rad/s\]; r Ω²(1 + ε)² must exceed g.
    pub rate_rad_s: f64,
    /// Laps (loop, barrel roll, flip); the split-S is one.
    pub laps: u32,
    /// Duration T_e of the ramp from hover to Ω \[s\], in (0, π/Ω\].
    pub entry_s: f64,
    /// Duration T_x of the ramp from Ω back to hover \[s\], in (0, π/Ω\].
    pub exit_s: f64,
    /// Heading ψ₀: the yaw held and the direction of travel at entry \[rad\].
    pub heading_rad: f64,
    /// Start (and, for loops and flips, end) position x₀, inertial z down \[m\].
    pub start_m: Vector3<f64>,
    /// Forward speed v_f along the heading (barrel roll, split-S) \[m/s\].
    pub forward_speed_m_s: f64,
    /// Lateral offset of the split-S's end to the right of the heading \[m\].
    pub lateral_offset_m: f64,
    /// Altitude lost by the split-S \[m\].
    pub drop_m: f64,
    /// g for the `r Ω² > g` check \[m/s²\].
    pub gravity_m_s2: f64,
    /// Speed-up ε at the top, in \[0, 1): the curve is traversed at `φ = θ − ε sin θ` with θ
    /// the ramped phase, so φ̇ = Ω(1 + ε) at the top and Ω(1 − ε) at the bottom (more thrust
    /// where the vehicle is inverted, less where it is upright).
    pub top_speedup: f64,
}

impl ManeuverParams {
    /// The defaults of `kind`: sized for an 18 m × 7 m × 3 m room and, for the loop, roll and
    /// split-S, a peak speed above 4.5 m/s within 85 % of the default vehicle's thrust. All
    /// use the top speed-up ε = 0.3 (it cut the moment the pre-flight check asks for to a
    /// quarter on a grid of radius, rate and ε):
    /// * loop: r = 1.5 m, Ω = 3 rad/s (the issue's example), ramps 0.9 s;
    /// * barrel roll: the loop's circle across the heading, v_f = 2 m/s;
    /// * split-S: r = 1.3 m, Ω = 3 rad/s, v_f = 1.5 m/s, 5 m to the right, 0.3 m lower,
    ///   ramps 0.9 s; a wide lateral drift keeps the thrust up while it rolls through the
    ///   horizontal. Ω was 3.4 rad/s (7.5 m/s, 22.9 m/s² peak): on the tuning seeds 100–104 that
    ///   saturated the default vehicle in the pull-out (4.70 cm RMS with the quaternion law);
    ///   3 rad/s gives 6.7 m/s, 19.8 m/s² and 2.27 cm;
    /// * flip: r = 0.5 m, Ω = 5 rad/s, ramps 0.6 s.
    pub fn default_for(kind: ManeuverKind) -> Self {
        let base = ManeuverParams {
            radius_m: 1.5,
            rate_rad_s: 3.0,
            laps: 1,
            entry_s: 0.9,
            exit_s: 0.9,
            heading_rad: 0.0,
            start_m: Vector3::zeros(),
            forward_speed_m_s: 0.0,
            lateral_offset_m: 0.0,
            drop_m: 0.0,
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            top_speedup: 0.3,
        };
        match kind {
            ManeuverKind::Loop => base,
            ManeuverKind::BarrelRoll => ManeuverParams {
                forward_speed_m_s: 2.0,
                ..base
            },
            ManeuverKind::SplitS => ManeuverParams {
                radius_m: 1.3,
                forward_speed_m_s: 1.5,
                lateral_offset_m: 5.0,
                drop_m: 0.3,
                ..base
            },
            ManeuverKind::Flip(_) => ManeuverParams {
                radius_m: 0.5,
                rate_rad_s: 5.0,
                entry_s: 0.6,
                exit_s: 0.6,
                ..base
            },
        }
    }
}

/// A validated maneuver (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maneuver {
    kind: ManeuverKind,
    p: ManeuverParams,
    /// Total phase Φ \[rad\].
    phase_total_rad: f64,
    /// Start of the exit ramp t_d \[s\].
    t_down_s: f64,
}

/// `Ok(x)` if x is finite and `min < x ≤ max`, else [`SimError::OutOfRange`].
fn in_range(name: &'static str, x: f64, min: f64, max: f64) -> Result<f64, SimError> {
    if x.is_finite() && x > min && x <= max {
        Ok(x)
    } else {
        Err(SimError::OutOfRange {
            name,
            value: x,
            min,
            max,
        })
    }
}

/// `Ok(x)` if x is finite and ≥ 0.
fn non_negative(name: &'static str, x: f64) -> Result<f64, SimError> {
    if x == 0.0 {
        Ok(x)
    } else {
        in_range(name, x, 0.0, f64::INFINITY)
    }
}

impl Maneuver {
    /// Validates `p` for `kind`. Errors ([`SimError::OutOfRange`], naming the field, its value
    /// and the allowed interval (min, max\]): `radius_m` in (0, ∞); `top_speedup` in \[0, 1);
    /// `rate_rad_s` in (√(g/r)/(1 + ε), ∞) (thrust at the top); `laps` in 1..=[`MAX_LAPS`] (1 for the split-S);
    /// `entry_s`, `exit_s` in (0, π/Ω\]; `forward_speed_m_s` ≥ 0 (barrel roll) or > 0
    /// (split-S); `lateral_offset_m`, `drop_m` ≥ 0; `heading_rad`, `start_m` finite;
    /// `gravity_m_s2` > 0.
    pub fn new(kind: ManeuverKind, p: ManeuverParams) -> Result<Self, SimError> {
        let inf = f64::INFINITY;
        let g = in_range("gravity_m_s2", p.gravity_m_s2, 0.0, inf)?;
        let r = in_range("radius_m", p.radius_m, 0.0, inf)?;
        let eps = non_negative("top_speedup", p.top_speedup)?;
        if eps >= 1.0 {
            return Err(SimError::OutOfRange {
                name: "top_speedup",
                value: eps,
                min: 0.0,
                max: 1.0,
            });
        }
        let w_top = in_range(
            "rate_rad_s",
            p.rate_rad_s,
            (g / r).sqrt() / (1.0 + eps),
            inf,
        )?;
        let w = w_top;
        let max_laps = if kind == ManeuverKind::SplitS {
            1
        } else {
            MAX_LAPS
        };
        in_range("laps", p.laps as f64, 0.0, max_laps as f64)?;
        in_range("entry_s", p.entry_s, 0.0, PI / w)?;
        in_range("exit_s", p.exit_s, 0.0, PI / w)?;
        in_range("heading_rad", p.heading_rad, -inf, inf)?;
        for (i, name) in ["start_m[0]", "start_m[1]", "start_m[2]"]
            .iter()
            .enumerate()
        {
            in_range(name, p.start_m[i], -inf, inf)?;
        }
        match kind {
            ManeuverKind::BarrelRoll => {
                non_negative("forward_speed_m_s", p.forward_speed_m_s)?;
            }
            ManeuverKind::SplitS => {
                in_range("forward_speed_m_s", p.forward_speed_m_s, 0.0, inf)?;
                non_negative("lateral_offset_m", p.lateral_offset_m)?;
                non_negative("drop_m", p.drop_m)?;
            }
            _ => {}
        }
        let phase_total_rad = 2.0 * PI * p.laps as f64;
        Ok(Maneuver {
            kind,
            p,
            phase_total_rad,
            t_down_s: phase_total_rad / w + 0.5 * (p.entry_s - p.exit_s),
        })
    }

    /// [`Maneuver::new`] with [`ManeuverParams::default_for`] `kind`.
    pub fn default_for(kind: ManeuverKind) -> Self {
        Maneuver::new(kind, ManeuverParams::default_for(kind))
            .expect("the default parameters are valid")
    }

    /// The maneuver.
    pub fn kind(&self) -> ManeuverKind {
        self.kind
    }

    /// Its parameters.
    pub fn params(&self) -> &ManeuverParams {
        &self.p
    }

    /// Duration from hover to hover, `t_d + T_x` \[s\].
    pub fn duration_s(&self) -> f64 {
        self.t_down_s + self.p.exit_s
    }

    /// φ(t) as a jet (module docs, with the [`ManeuverParams::top_speedup`] warp).
    fn phase(&self, t_s: f64) -> Jet {
        let (te, tx, w) = (self.p.entry_s, self.p.exit_s, self.p.rate_rad_s);
        let up = Jet::affine(t_s, 0.0, te).smoothstep_integral();
        let down = Jet::affine(t_s, self.t_down_s, tx).smoothstep_integral();
        let theta = up.scale_add(w * te, 0.0).add(&down.scale_add(-w * tx, 0.0));
        if self.p.top_speedup == 0.0 {
            theta
        } else {
            theta.add(&theta.sin().scale_add(-self.p.top_speedup, 0.0))
        }
    }

    /// `[X, Y, U]` of the curve at the phase jet φ (module docs).
    fn curve(&self, phi: &Jet) -> [Jet; 3] {
        let r = self.p.radius_m;
        let zero = Jet::constant(0.0);
        let (s, c) = (phi.sin(), phi.cos());
        let up = c.scale_add(-r, r); // r (1 − cos φ)
        let drift = phi.scale_add(self.p.forward_speed_m_s / self.p.rate_rad_s, 0.0);
        match self.kind {
            ManeuverKind::Loop | ManeuverKind::Flip(FlipAxis::Pitch) => {
                [s.scale_add(r, 0.0), zero, up]
            }
            ManeuverKind::BarrelRoll | ManeuverKind::Flip(FlipAxis::Roll) => {
                let drift = if self.kind == ManeuverKind::BarrelRoll {
                    drift
                } else {
                    zero
                };
                [drift, s.scale_add(r, 0.0), up]
            }
            ManeuverKind::SplitS => {
                let a = self.p.forward_speed_m_s / self.p.rate_rad_s;
                let b = self.p.lateral_offset_m / (2.0 * PI);
                let reverse = phi.scale_add(1.0 / PI, -1.0).smoothstep_integral();
                let x = drift.add(&reverse.scale_add(-2.0 * a * PI, 0.0));
                let y = phi.add(&s.scale_add(-1.0, 0.0)).scale_add(b, 0.0);
                let drop = phi.scale_add(0.5 / PI, 0.0).smoothstep();
                [x, y, up.add(&drop.scale_add(-self.p.drop_m, 0.0))]
            }
        }
    }
}

impl Trajectory for Maneuver {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        let phi = self.phase(t_s);
        let [x, y, u] = self.curve(&phi);
        let (sp, cp) = self.p.heading_rad.sin_cos();
        let e = Vector3::new(cp, sp, 0.0);
        let l = Vector3::new(-sp, cp, 0.0);
        let up = Vector3::new(0.0, 0.0, -1.0);
        let d = |n: usize| e * x.0[n] + l * y.0[n] + up * u.0[n];
        FlatOutput {
            position_m: self.p.start_m + d(0),
            velocity_m_s: d(1),
            acceleration_m_s2: d(2),
            jerk_m_s3: d(3),
            snap_m_s4: d(4),
            yaw_rad: self.p.heading_rad,
            yaw_rate_rad_s: 0.0,
            yaw_acc_rad_s2: 0.0,
        }
    }

    /// Hover to hover: [`Maneuver::duration_s`].
    fn lap_time_s(&self) -> Option<f64> {
        Some(self.duration_s())
    }
}
