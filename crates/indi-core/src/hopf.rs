//! Singularity-free attitude reference for the quaternion law: the thrust direction and a
//! heading on two charts of the Hopf fibration (Watterson & Kumar, 2020).
//!
//! # Why
//! The TCST paper defines yaw as the heading of b_x, its eq. (11); that is undefined when b_x is
//! vertical, so the feed-forward (12)–(15) is singular there. A vertical loop at constant yaw
//! puts b_x through the vertical twice a lap. No heading defined on all of SO(3) is free of this
//! (the circle bundle SO(3) → S² has no global section), so two charts are used.
//!
//! # The charts
//! With b = b_z the body z axis (from the thrust vector: b = −(τ b_z)/‖τ b_z‖) and `R_N(b)` the
//! minimal rotation taking i_z to b,
//!
//! ```text
//! R_N(b) = [ 1 − b₁²/(1+b₃)   −b₁b₂/(1+b₃)    b₁ ]
//!          [ −b₁b₂/(1+b₃)     1 − b₂²/(1+b₃)  b₂ ]
//!          [ −b₁              −b₂             b₃ ]
//! ```
//!
//! the attitude is `R = P R_N(Pᵀ b) R_z(ψ_c)` with `P = I` on the **north** chart (singular only
//! at b = −i_z, upside down) and `P = diag(−1, 1, −1)` (a half turn about i_y) on the **south**
//! chart (singular only at b = +i_z, hover attitude). On the north chart ψ_c is the yaw after a
//! tilt without twist; for a tilt in the heading plane it equals the ZYX yaw, and it differs from
//! it by O(φθ) otherwise. On the plane b₂ = 0 both charts give the same R for the same ψ_c, so a
//! loop flown in the heading plane never sees the switch.
//!
//! # The heading state ([`HeadingChart`])
//! The reference heading is `ψ_c = ψ_ref + o`, with an offset o kept by the controller:
//! - The chart follows the reference thrust direction with hysteresis: north → south when
//!   b₃ < −[`SWITCH_B3`] (tilt above 120°), south → north when b₃ > +[`SWITCH_B3`] (below 60°).
//!   On the active chart `1 + (Pᵀb)₃ ≥ 1 − SWITCH_B3 = 0.5`, so every term below stays bounded:
//!   no singular point on any reference with nonzero thrust.
//! - At a switch o jumps by the angle δ with `R_z(δ) = R_N(b'')ᵀ P''ᵀ P' R_N(b')` (the two
//!   charts' parametrisations of the same attitude differ by a rotation about b), so the
//!   reference attitude is continuous.
//! - o then moves as a critically damped second-order system toward its target, 0 on the north
//!   chart, with natural frequency [`HEADING_BLEND_RAD_S`]; its rate and acceleration enter the
//!   feed-forward. What is left of o on returning north is the geometric phase of the path of b
//!   around the pole: 0 (mod 2π) for a loop or a roll in one vertical plane, π for a split-S at
//!   constant ψ_ref (a half roll, then a half loop). The blend turns the vehicle back to the
//!   requested ψ_ref at a bounded rate.
//!
//! # Feed-forward: the TCST eqs. (14), (15) on this chart
//! With `w = vee(R_Nᵀ Ṙ_N)` (`c₁`, `c₂` the first columns of R_N(b'), ` ' ` the chart frame),
//! `w = [−c₂·ḃ', c₁·ḃ', (b'₂ḃ'₁ − b'₁ḃ'₂)/(1+b'₃)]` and
//! `ẇ = [w_z w_y − c₂·b̈', −w_z w_x + c₁·b̈', (b'₂b̈'₁ − b'₁b̈'₂ − ḃ'₃ w_z)/(1+b'₃)]`;
//! then `Ω_ref = R_z(ψ_c)ᵀ w + ψ̇_c i_z` and `Ω̇_ref = R_z(ψ_c)ᵀ ẇ − ψ̇_c i_z × R_z(ψ_c)ᵀ w +
//! ψ̈_c i_z`. ḃ and b̈ come from jerk and snap (the derivatives of τ b_z with f_ext constant, as
//! Sec. II-B of the TCST assumes): with n = t/‖t‖, r = ‖t‖,
//! `ṅ = (j − n ṙ)/r`, `n̈ = (s − 2ṅṙ − n r̈)/r`, `ṙ = n·j`, `r̈ = ṅ·j + n·s`, and b = −n.
use nalgebra::{Matrix3, Vector3};

use crate::linear_accel::MIN_THRUST_VECTOR_M_S2;
use crate::{c, Real};

/// |b₃| beyond which the heading changes chart (hysteresis): south below −0.5, north above 0.5.
pub const SWITCH_B3: f64 = 0.5;
/// Natural frequency of the heading-offset blend [rad/s] (critically damped): 2 rad/s removes a
/// half-turn offset in ≈ 3 s with a peak yaw rate of ≈ 2.3 rad/s.
pub const HEADING_BLEND_RAD_S: f64 = 2.0;
/// Smallest `1 + b₃` used as a divisor in [`tilt_frame`] (the chart's own pole).
pub const MIN_ONE_PLUS_B3: f64 = 1e-3;

/// One of the two charts of the heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chart {
    /// P = I: singular only upside down (b = −i_z).
    North,
    /// P = diag(−1, 1, −1): singular only at the hover attitude (b = +i_z).
    South,
}

impl Chart {
    /// `Pᵀ v` (P is symmetric and its own inverse).
    #[inline(always)]
    pub fn to_chart<T: Real>(self, v: &Vector3<T>) -> Vector3<T> {
        match self {
            Chart::North => *v,
            Chart::South => Vector3::new(-v[0], v[1], -v[2]),
        }
    }

    /// `P M`.
    #[inline(always)]
    fn apply_p<T: Real>(self, m: &Matrix3<T>) -> Matrix3<T> {
        match self {
            Chart::North => *m,
            Chart::South => {
                let mut p = *m;
                for j in 0..3 {
                    p[(0, j)] = -m[(0, j)];
                    p[(2, j)] = -m[(2, j)];
                }
                p
            }
        }
    }
}

/// `R_N(b)`, the minimal rotation from i_z to the unit vector b (formula in the module docs), with
/// `1 + b₃` raised to at least [`MIN_ONE_PLUS_B3`]. The second value is `false` where that
/// guard acted (b within 2.6° of −i_z): the first two columns are then not meaningful.
#[inline]
pub fn tilt_frame<T: Real>(b: &Vector3<T>) -> (Matrix3<T>, bool) {
    let den = T::one() + b[2];
    let ok = den >= c::<T>(MIN_ONE_PLUS_B3);
    let k = T::one() / if ok { den } else { c::<T>(MIN_ONE_PLUS_B3) };
    let (b1, b2, b3) = (b[0], b[1], b[2]);
    let b12 = -b1 * b2 * k;
    #[rustfmt::skip]
    let m = Matrix3::new(
        T::one() - b1 * b1 * k, b12,                    b1,
        b12,                    T::one() - b2 * b2 * k, b2,
        -b1,                    -b2,                    b3,
    );
    (m, ok)
}

/// `R_z(ψ)` applied from the right: `M R_z(ψ)` with (sin ψ, cos ψ) = `(sp, cp)`.
#[inline(always)]
fn times_rz<T: Real>(m: &Matrix3<T>, sp: T, cp: T) -> Matrix3<T> {
    let mut r = *m;
    for i in 0..3 {
        let (x, y) = (m[(i, 0)], m[(i, 1)]);
        r[(i, 0)] = x * cp + y * sp;
        r[(i, 1)] = -x * sp + y * cp;
    }
    r
}

/// `R_z(ψ)ᵀ v` with (sin ψ, cos ψ) = `(sp, cp)`.
#[inline(always)]
fn rz_t<T: Real>(v: &Vector3<T>, sp: T, cp: T) -> Vector3<T> {
    Vector3::new(cp * v[0] + sp * v[1], -sp * v[0] + cp * v[1], v[2])
}

/// The attitude `R = P R_N(Pᵀ b) R_z(ψ_c)` on `chart` for body z axis `b` (unit) and heading
/// (sin ψ_c, cos ψ_c) = `(sp, cp)`. The flag is [`tilt_frame`]'s: `false` if b is at the
/// chart's pole, where the heading is not defined.
#[inline]
pub fn attitude<T: Real>(chart: Chart, b: &Vector3<T>, sp: T, cp: T) -> (Matrix3<T>, bool) {
    let (m, ok) = tilt_frame(&chart.to_chart(b));
    (chart.apply_p(&times_rz(&m, sp, cp)), ok)
}

/// The chart's twist rate `w_z = (b'₂ḃ'₁ − b'₁ḃ'₂)/(1 + b'₃)` (b' = Pᵀb, 1 + b'₃ guarded): the
/// body z rate of `P R_N(Pᵀ b(t))` as b moves at `b_dot`. Ω_ref,z = w_z + ψ̇_c.
#[inline]
pub fn twist_rate<T: Real>(chart: Chart, b: &Vector3<T>, b_dot: &Vector3<T>) -> T {
    let bp = chart.to_chart(b);
    let bd = chart.to_chart(b_dot);
    (bp[1] * bd[0] - bp[0] * bd[1]) / crate::max_nn(T::one() + bp[2], c::<T>(MIN_ONE_PLUS_B3))
}

/// The heading ψ of an attitude `rot` on `chart`: `rot = P R_N(Pᵀ b) R_z(ψ)` with b its body z
/// axis. The flag is `false` at the chart's pole (ψ undefined there; 0 is returned).
pub fn heading_of<T: Real>(chart: Chart, rot: &Matrix3<T>) -> (T, bool) {
    let b = rot.column(2).into_owned();
    let (m, ok) = tilt_frame(&chart.to_chart(&b));
    let x = chart.to_chart(&rot.column(0).into_owned());
    let psi = m.column(1).dot(&x).fatan2(m.column(0).dot(&x));
    (if ok { psi } else { T::zero() }, ok)
}

/// The heading chart and offset o of the reference (module docs): `ψ_c = ψ_ref + o`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingChart<T> {
    chart: Chart,
    offset_rad: T,
    offset_rate_rad_s: T,
    target_rad: T,
}

impl<T: Real> Default for HeadingChart<T> {
    fn default() -> Self {
        HeadingChart {
            chart: Chart::North,
            offset_rad: T::zero(),
            offset_rate_rad_s: T::zero(),
            target_rad: T::zero(),
        }
    }
}

/// ψ_c and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading<T> {
    /// Active chart.
    pub chart: Chart,
    /// ψ_c = ψ_ref + o \[rad\].
    pub psi_rad: T,
    /// ψ̇_c [rad/s].
    pub psi_dot_rad_s: T,
    /// ψ̈_c [rad/s²].
    pub psi_ddot_rad_s2: T,
}

impl<T: Real> HeadingChart<T> {
    /// The active chart.
    pub fn chart(&self) -> Chart {
        self.chart
    }

    /// The offset o \[rad\].
    pub fn offset_rad(&self) -> T {
        self.offset_rad
    }

    fn offset_acc(&self) -> T {
        let w = c::<T>(HEADING_BLEND_RAD_S);
        -c::<T>(2.0) * w * self.offset_rate_rad_s - w * w * (self.offset_rad - self.target_rad)
    }

    /// Advances the state over `dt_s` for the reference body z axis `b_ref` (unit) and its rate
    /// `b_ref_dot` (the disturbance-free reference, so that the chart is a function of the
    /// trajectory alone), then returns the heading for (ψ_ref, ψ̇_ref, ψ̈_ref). Non-finite inputs
    /// leave the state as it is.
    ///
    /// At a switch the offset jumps by δ (attitude continuous) and its rate by the difference of
    /// the two charts' twist rates ([`twist_rate`]), so that Ω_ref stays continuous too: without
    /// it Ω_ref,z would step by up to 2‖ḃ‖ (≈ 10 rad/s in a split-S).
    pub fn step(
        &mut self,
        b_ref: &Vector3<T>,
        b_ref_dot: &Vector3<T>,
        psi: T,
        psi_dot: T,
        psi_ddot: T,
        dt_s: T,
    ) -> Heading<T> {
        let h = c::<T>(SWITCH_B3);
        let next = match self.chart {
            Chart::North if b_ref[2] < -h => Chart::South,
            Chart::South if b_ref[2] > h => Chart::North,
            keep => keep,
        };
        if crate::all_finite(b_ref)
            && crate::all_finite(b_ref_dot)
            && psi.is_finite()
            && dt_s.is_finite()
        {
            // Semi-implicit Euler of o'' = −2ω o' − ω²(o − target) over the step that ends here,
            // on the chart that held over it; a switch then applies at its end (integrated
            // after the switch, the new rate would turn R_c by Δt times the twist-rate
            // difference within that one step: a one-step spike of up to 2‖ḃ‖ in its rate).
            self.offset_rate_rad_s += dt_s * self.offset_acc();
            self.offset_rad += dt_s * self.offset_rate_rad_s;
            if next != self.chart {
                // δ with R_z(δ) = R_N(b'')ᵀ P''ᵀ P' R_N(b'): compare the first column.
                let (old, _) = attitude(self.chart, b_ref, T::zero(), T::one());
                let (new, _) = attitude(next, b_ref, T::zero(), T::one());
                let x_old = old.column(0);
                let delta = new.column(1).dot(&x_old).fatan2(new.column(0).dot(&x_old));
                let raw = self.offset_rad + delta;
                let wrapped = crate::kinematics::wrap_pi(raw);
                let shift = wrapped - raw;
                self.offset_rad = wrapped;
                self.offset_rate_rad_s +=
                    twist_rate(self.chart, b_ref, b_ref_dot) - twist_rate(next, b_ref, b_ref_dot);
                self.target_rad = match next {
                    Chart::North => T::zero(),
                    Chart::South => self.target_rad + delta + shift,
                };
                self.chart = next;
            }
        }
        Heading {
            chart: self.chart,
            psi_rad: psi + self.offset_rad,
            psi_dot_rad_s: psi_dot + self.offset_rate_rad_s,
            psi_ddot_rad_s2: psi_ddot + self.offset_acc(),
        }
    }
}

/// The reference attitude and its feed-forward (TCST eqs. (14), (15) on the Hopf chart).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HopfReference<T> {
    /// R_ref = P R_N(Pᵀ b_ref) R_z(ψ_c).
    pub rotation: Matrix3<T>,
    /// τ_ref [m/s²] (negative), magnitude at least `tau_min`.
    pub tau_ref: T,
    /// Ω_ref [rad/s], reference body frame (eq. 14).
    pub omega_ref: Vector3<T>,
    /// Ω̇_ref [rad/s²], reference body frame (eq. 15).
    pub omega_ref_dot: Vector3<T>,
    /// (sin ψ_c, cos ψ_c), for the commanded attitude of the same step.
    pub sin_cos_psi: (T, T),
    /// The thrust vector was shorter than `tau_min`, or b_ref sat at the chart's pole.
    pub degenerate: bool,
}

/// Unit body z axis from a specific-thrust vector t = τ b_z (τ < 0): b = −t/‖t‖, or `fallback`
/// if ‖t‖ is below [`MIN_THRUST_VECTOR_M_S2`] or not finite. Also returns ‖t‖.
#[inline]
pub fn body_z_from_thrust<T: Real>(t: &Vector3<T>, fallback: &Vector3<T>) -> (Vector3<T>, T) {
    let r = T::fnorm(t);
    if r > c::<T>(MIN_THRUST_VECTOR_M_S2) && r.is_finite() {
        (-t / r, r)
    } else {
        (*fallback, r)
    }
}

/// ḃ of `b = −t/‖t‖` for ṫ = `j`: `−(j − n(n·j))/‖t‖` with n = t/‖t‖ (0 if ‖t‖ is below
/// `min_norm` or not finite).
#[inline]
pub fn body_z_rate<T: Real>(t: &Vector3<T>, j: &Vector3<T>, min_norm: T) -> Vector3<T> {
    let r = T::fnorm(t);
    if r.is_finite() && r > min_norm {
        let n = t / r;
        -(j - n * n.dot(j)) / r
    } else {
        Vector3::zeros()
    }
}

/// The body z axis of a thrust vector and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustAxis<T> {
    /// b = −t/‖t‖ (i_z if ‖t‖ is below [`MIN_THRUST_VECTOR_M_S2`] or not finite).
    pub b: Vector3<T>,
    /// ḃ [1/s].
    pub b_dot: Vector3<T>,
    /// b̈ [1/s²].
    pub b_ddot: Vector3<T>,
    /// ‖t‖ [m/s²].
    pub norm: T,
}

/// b = −n, n = t/r, r = ‖t‖, and its derivatives for ṫ = `j`, ẗ = `s`: `ṙ = n·j`,
/// `ṅ = (j − n ṙ)/r_e`, `r̈ = ṅ·j + n·s`, `n̈ = (s − 2ṅṙ − n r̈)/r_e`, with r_e = max(r,
/// `min_norm`) (the free-fall guard of the divisions).
#[inline]
pub fn thrust_axis<T: Real>(
    t: &Vector3<T>,
    j: &Vector3<T>,
    s: &Vector3<T>,
    min_norm: T,
) -> ThrustAxis<T> {
    let (b, r) = body_z_from_thrust(t, &Vector3::z());
    let r_eff = crate::max_nn(r, min_norm);
    let n = -b;
    let r_dot = n.dot(j);
    let n_dot = (j - n * r_dot) / r_eff;
    let r_ddot = n_dot.dot(j) + n.dot(s);
    let n_ddot = (s - n_dot * (c::<T>(2.0) * r_dot) - n * r_ddot) / r_eff;
    ThrustAxis {
        b,
        b_dot: -n_dot,
        b_ddot: -n_ddot,
        norm: r,
    }
}

/// TCST eqs. (14), (15) without the yaw singularity: Ω_ref and Ω̇_ref from the thrust vector
/// `t_ref` = τ b_z, jerk `j` and snap `s` (derivatives of τ b_z) and the heading `hd`, on
/// `hd.chart` (formulas in the module docs). `tau_min_m_s2` bounds ‖t‖ from below in the
/// divisions.
pub fn reference<T: Real>(
    t_ref: &Vector3<T>,
    j: &Vector3<T>,
    s: &Vector3<T>,
    hd: &Heading<T>,
    tau_min_m_s2: T,
) -> HopfReference<T> {
    let ax = thrust_axis(t_ref, j, s, tau_min_m_s2);
    let b = ax.b;
    let mut degenerate = ax.norm.is_nan_value() || ax.norm < tau_min_m_s2;
    let r_eff = crate::max_nn(ax.norm, tau_min_m_s2);
    let chart = hd.chart;
    let bp = chart.to_chart(&b);
    let bd = chart.to_chart(&ax.b_dot);
    let bdd = chart.to_chart(&ax.b_ddot);
    let (m, ok) = tilt_frame(&bp);
    degenerate |= !ok;
    let (c1, c2) = (m.column(0), m.column(1));
    let k = T::one() / crate::max_nn(T::one() + bp[2], c::<T>(MIN_ONE_PLUS_B3));
    let wz = twist_rate(chart, &b, &ax.b_dot);
    let w = Vector3::new(-c2.dot(&bd), c1.dot(&bd), wz);
    let w_dot = Vector3::new(
        wz * w[1] - c2.dot(&bdd),
        -wz * w[0] + c1.dot(&bdd),
        (bp[1] * bdd[0] - bp[0] * bdd[1] - bd[2] * wz) * k,
    );
    let (sp, cp) = hd.psi_rad.fsin_cos();
    let rotation = chart.apply_p(&times_rz(&m, sp, cp));
    let wb = rz_t(&w, sp, cp);
    let pd = hd.psi_dot_rad_s;
    let omega_ref = wb + Vector3::z() * pd;
    let w_dot_b = rz_t(&w_dot, sp, cp);
    // −ψ̇ i_z × R_zᵀw = ψ̇ [w_y, −w_x, 0] in the rotated frame.
    let omega_ref_dot = Vector3::new(
        w_dot_b[0] + pd * wb[1],
        w_dot_b[1] - pd * wb[0],
        w_dot_b[2] + hd.psi_ddot_rad_s2,
    );
    HopfReference {
        rotation,
        tau_ref: -r_eff,
        omega_ref,
        omega_ref_dot,
        sin_cos_psi: (sp, cp),
        degenerate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(v: Vector3<f64>) -> Vector3<f64> {
        v / v.norm()
    }

    #[test]
    fn tilt_frame_is_the_minimal_rotation() {
        for b in [
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(-0.7, 0.5, -0.4),
            Vector3::new(1.0, 0.0, 0.0),
        ] {
            let b = unit(b);
            let (m, ok) = tilt_frame(&b);
            assert!(ok);
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-12);
            assert!((m.determinant() - 1.0).abs() < 1e-12);
            assert!((m.column(2) - b).norm() < 1e-15);
            // Minimal: the rotation axis is i_z × b (no twist).
            let axis = nalgebra::Rotation3::from_matrix_unchecked(m).scaled_axis();
            assert!(axis.dot(&Vector3::z()).abs() < 1e-12, "{axis}");
        }
    }

    #[test]
    fn charts_agree_in_the_heading_plane_and_differ_by_a_twist_elsewhere() {
        for th in [0.3, 1.5, 2.5, -2.0] {
            let b = Vector3::new(f64::sin(th), 0.0, f64::cos(th));
            let (n, _) = attitude(Chart::North, &b, 0.2f64.sin(), 0.2f64.cos());
            let (s, _) = attitude(Chart::South, &b, 0.2f64.sin(), 0.2f64.cos());
            assert!((n - s).norm() < 1e-12, "θ={th}");
        }
        let b = unit(Vector3::new(0.2, 0.7, -0.3));
        let (n, _) = attitude(Chart::North, &b, 0.0, 1.0);
        let (s, _) = attitude(Chart::South, &b, 0.0, 1.0);
        let m = s.transpose() * n; // a rotation about z
        assert!((m.column(2) - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn feedforward_matches_finite_differences_on_both_charts() {
        // Ω_ref = vee(Rᵀ Ṙ) and Ω̇_ref by central differences of R(t) along an analytic thrust
        // vector and heading, on a fixed chart (away from its pole).
        let t_of = |t: f64| {
            let (a, w): (f64, f64) = (2.0, 1.3);
            Vector3::new(
                3.0 * (w * t).sin() + 0.4,
                a * (0.7 * w * t).cos(),
                -9.0 * (w * t).cos() + 1.0,
            )
        };
        let dn = |t: f64, n: i32| {
            let (a, w): (f64, f64) = (2.0, 1.3);
            let p = core::f64::consts::FRAC_PI_2 * n as f64;
            Vector3::new(
                3.0 * w.powi(n) * (w * t + p).sin(),
                a * (0.7 * w).powi(n) * (0.7 * w * t + p).cos(),
                -9.0 * w.powi(n) * (w * t + p).cos(),
            )
        };
        let psi = |t: f64| (0.4 * t.sin() + 0.1 * t, 0.4 * t.cos() + 0.1, -0.4 * t.sin());
        let hd = |t: f64, chart| {
            let (p, pd, pdd) = psi(t);
            Heading {
                chart,
                psi_rad: p,
                psi_dot_rad_s: pd,
                psi_ddot_rad_s2: pdd,
            }
        };
        let vee = |m: Matrix3<f64>| Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
        let mut checked = 0;
        for i in 0..60 {
            let t = 0.1 * i as f64;
            let (b, _) = body_z_from_thrust(&t_of(t), &Vector3::z());
            for chart in [Chart::North, Chart::South] {
                if 1.0 + chart.to_chart(&b)[2] < 0.3 {
                    continue;
                }
                let rf = |t: f64| reference(&t_of(t), &dn(t, 1), &dn(t, 2), &hd(t, chart), 1.0);
                let r0 = reference(&t_of(t), &dn(t, 1), &dn(t, 2), &hd(t, chart), 1.0);
                let h = 1e-5;
                let rd = (rf(t + h).rotation - rf(t - h).rotation) / (2.0 * h);
                let om = vee(r0.rotation.transpose() * rd);
                assert!(
                    (om - r0.omega_ref).norm() < 1e-6,
                    "t={t} {chart:?}: {om} vs {}",
                    r0.omega_ref
                );
                let h2 = 1e-4;
                let od = (rf(t + h2).omega_ref - rf(t - h2).omega_ref) / (2.0 * h2);
                assert!(
                    (od - r0.omega_ref_dot).norm() < 1e-5,
                    "t={t} {chart:?}: {od} vs {}",
                    r0.omega_ref_dot
                );
                assert!((r0.rotation.column(2) - b).norm() < 1e-12);
                checked += 1;
            }
        }
        assert!(checked > 60, "{checked}");
    }

    #[test]
    fn heading_is_continuous_through_the_switches() {
        // b goes once around a vertical plane (a loop) tilted out of the heading plane, so the
        // charts switch twice with a nonzero twist.
        let mut hc = HeadingChart::<f64>::default();
        let dt = 1e-3;
        let b_of = |t: f64| unit(Vector3::new(t.sin(), 0.35 * t.sin(), t.cos()));
        let b_dot = |t: f64| (b_of(t + 1e-6) - b_of(t - 1e-6)) / 2e-6;
        let mut prev: Option<(Matrix3<f64>, f64)> = None;
        let mut switches = 0;
        let mut last = Chart::North;
        for i in 0..(2.0 * core::f64::consts::PI / dt) as usize {
            let t = i as f64 * dt;
            let b = b_of(t);
            let h = hc.step(&b, &b_dot(t), 0.3, 0.0, 0.0, dt);
            if h.chart != last {
                switches += 1;
                last = h.chart;
            }
            let (r, ok) = attitude(h.chart, &b, h.psi_rad.sin(), h.psi_rad.cos());
            assert!(ok);
            // Ω_ref,z = w_z + ψ̇_c: continuous through the switch as well.
            let omega_z = twist_rate(h.chart, &b, &b_dot(t)) + h.psi_dot_rad_s;
            if let Some((p, oz)) = prev {
                assert!((r - p).norm() < 0.01, "jump at t={t}: {}", (r - p).norm());
                assert!(
                    (omega_z - oz).abs() < 0.02,
                    "Ω_z jump at t={t}: {oz} → {omega_z}"
                );
            }
            prev = Some((r, omega_z));
        }
        assert_eq!(switches, 2);
        assert_eq!(hc.chart(), Chart::North);
    }

    #[test]
    fn a_wrapped_switch_shifts_offset_and_target_together() {
        // North → south with an offset near π, so that o + δ leaves (−π, π] and is wrapped:
        // the target moves by the same δ + shift, so the blend (o − target) sees no jump.
        for o in [3.0, -3.0] {
            let mut hc = HeadingChart::<f64> {
                offset_rad: o,
                ..HeadingChart::default()
            };
            let b = unit(Vector3::new(0.5, 0.4, -0.7));
            let z = Vector3::zeros();
            hc.step(&b, &z, 0.0, 0.0, 0.0, 0.0);
            assert_eq!(hc.chart(), Chart::South);
            assert!(hc.offset_rad.abs() <= core::f64::consts::PI);
            assert!(
                (hc.offset_rad - hc.target_rad - o).abs() < 1e-12,
                "o {o}: offset {} target {}",
                hc.offset_rad,
                hc.target_rad
            );
        }
    }

    #[test]
    fn offset_blends_back_to_the_requested_heading() {
        // A split-S-like path: out through the y-z plane (roll), back through the x-z plane
        // (pitch), at constant ψ_ref. Leaves an offset of π, which the blend removes.
        let mut hc = HeadingChart::<f64>::default();
        let dt = 1e-3;
        let pi = core::f64::consts::PI;
        for i in 0..=1000 {
            let a = pi * i as f64 / 1000.0;
            let w = pi / 1000.0 / dt;
            hc.step(
                &Vector3::new(0.0, -a.sin(), a.cos()),
                &(Vector3::new(0.0, -a.cos(), -a.sin()) * w),
                0.0,
                0.0,
                0.0,
                dt,
            );
        }
        assert_eq!(hc.chart(), Chart::South);
        let mut left = 0.0;
        for i in 0..=1000 {
            let a = pi * (1.0 - i as f64 / 1000.0);
            let w = -pi / 1000.0 / dt;
            let h = hc.step(
                &Vector3::new(a.sin(), 0.0, a.cos()),
                &(Vector3::new(a.cos(), 0.0, -a.sin()) * w),
                0.0,
                0.0,
                0.0,
                dt,
            );
            if h.chart == Chart::North && left == 0.0 {
                left = hc.offset_rad().abs(); // just after the switch
            }
        }
        assert_eq!(hc.chart(), Chart::North);
        assert!(
            (left - pi).abs() < 0.05,
            "geometric phase π expected, offset {left}"
        );
        let mut peak_rate: f64 = 0.0;
        for _ in 0..10_000 {
            let h = hc.step(&Vector3::z(), &Vector3::zeros(), 0.0, 0.0, 0.0, dt);
            peak_rate = peak_rate.max(h.psi_dot_rad_s.abs());
        }
        assert!(hc.offset_rad().abs() < 1e-4, "{}", hc.offset_rad());
        // Critically damped: peak rate ω·o₀/e.
        assert!(peak_rate < HEADING_BLEND_RAD_S * left / core::f64::consts::E * 1.05 + 1e-3);
    }

    #[test]
    fn no_singular_point_on_random_references() {
        // Random smooth thrust-vector paths (sums of sinusoids; magnitude kept above 2 m/s²)
        // through every attitude, flown through the chart state at 1 kHz in f64 and f32: the
        // feed-forward stays finite and |Ω_ref| ≤ √5 ‖ḃ‖ + |ψ̇_c| (on the active chart
        // 1 + b'₃ ≥ 0.5, so the twist rate is at most 2‖ḃ‖).
        let mut rng = crate::TestRng(0x2545_f491_4f6c_dd1d);
        let mut switches = 0;
        for _case in 0..24 {
            let amp: [[f64; 3]; 3] =
                core::array::from_fn(|_| core::array::from_fn(|_| 12.0 * rng.uniform()));
            let freq: [f64; 3] = core::array::from_fn(|_| 0.5 + 2.5 * rng.uniform().abs());
            let phase: [f64; 3] = core::array::from_fn(|_| 3.0 * rng.uniform());
            let yaw_rate = 2.0 * rng.uniform();
            let f = |t: f64, n: i32| {
                let mut v = Vector3::zeros();
                for k in 0..3 {
                    let w = freq[k];
                    let a = w * t + phase[k] + n as f64 * core::f64::consts::FRAC_PI_2;
                    v += Vector3::new(amp[k][0], amp[k][1], amp[k][2]) * w.powi(n) * a.sin();
                }
                if n == 0 {
                    v[2] -= 9.80665;
                }
                v
            };
            let mut hc = HeadingChart::<f64>::default();
            let mut hc32 = HeadingChart::<f32>::default();
            let mut chart = Chart::North;
            for i in 0..3000 {
                let t = i as f64 * 1e-3;
                let tv = f(t, 0);
                if tv.norm() < 2.0 {
                    continue;
                }
                let (b, _) = body_z_from_thrust(&tv, &Vector3::z());
                let bd = body_z_rate(&tv, &f(t, 1), 1.0);
                let hd = hc.step(&b, &bd, yaw_rate * t, yaw_rate, 0.0, 1e-3);
                if hd.chart != chart {
                    switches += 1;
                    chart = hd.chart;
                }
                let r = reference(&tv, &f(t, 1), &f(t, 2), &hd, 1.0);
                assert!(!r.degenerate, "t={t}");
                let n = tv / tv.norm();
                let j = f(t, 1);
                let b_dot = (j - n * n.dot(&j)).norm() / tv.norm();
                let bound = 5f64.sqrt() * b_dot + hd.psi_dot_rad_s.abs() + 1e-9;
                assert!(
                    r.omega_ref.norm() <= bound,
                    "t={t}: {} > {bound}",
                    r.omega_ref.norm()
                );
                assert!(r.omega_ref_dot.iter().all(|x| x.is_finite()));
                let cast = |v: Vector3<f64>| v.map(|x| x as f32);
                let hd32 = hc32.step(
                    &cast(b),
                    &cast(bd),
                    (yaw_rate * t) as f32,
                    yaw_rate as f32,
                    0.0,
                    1e-3,
                );
                let r32 = reference(&cast(tv), &cast(j), &cast(f(t, 2)), &hd32, 1.0);
                assert!(r32
                    .omega_ref
                    .iter()
                    .chain(r32.omega_ref_dot.iter())
                    .all(|x| x.is_finite()));
            }
        }
        assert!(
            switches > 10,
            "the cases must exercise the chart switch: {switches}"
        );
    }

    #[test]
    fn heading_of_inverts_attitude() {
        for chart in [Chart::North, Chart::South] {
            for b in [
                Vector3::new(0.3, -0.5, 0.2),
                Vector3::new(-0.1, 0.2, -0.9),
                Vector3::x(),
            ] {
                let b = unit(b);
                let psi = 2.7;
                let (r, _) = attitude(chart, &b, f64::sin(psi), f64::cos(psi));
                let (h, ok) = heading_of(chart, &r);
                assert!(ok && (h - psi).abs() < 1e-12, "{chart:?} {b}: {h}");
            }
        }
    }

    #[test]
    fn free_fall_and_nan_are_finite_and_flagged() {
        let hd = Heading {
            chart: Chart::North,
            psi_rad: 0.0,
            psi_dot_rad_s: 0.0,
            psi_ddot_rad_s2: 0.0,
        };
        let z = Vector3::zeros();
        let r = reference(
            &z,
            &Vector3::new(1.0, 2.0, 3.0),
            &Vector3::new(3.0, 1.0, 0.0),
            &hd,
            1.0,
        );
        assert!(r.degenerate);
        assert!(r
            .omega_ref
            .iter()
            .chain(r.omega_ref_dot.iter())
            .all(|x: &f64| x.is_finite()));
        let mut hc = HeadingChart::<f64>::default();
        let h = hc.step(
            &Vector3::new(f64::NAN, 0.0, 1.0),
            &Vector3::zeros(),
            0.1,
            0.0,
            0.0,
            1e-3,
        );
        assert_eq!(h.psi_rad, 0.1);
        // Any one non-finite input holds the whole state (no blend step either), from a state
        // that the blend would move: offset 0.5 rad towards target 0.
        let moving = HeadingChart {
            offset_rad: 0.5,
            ..HeadingChart::<f64>::default()
        };
        let b = unit(Vector3::new(0.1, 0.0, 1.0));
        let z = Vector3::zeros();
        let nan_b_dot = Vector3::new(0.0, f64::NAN, 0.0);
        for (b_dot, psi, dt) in [
            (nan_b_dot, 0.1, 1e-3),
            (z, f64::NAN, 1e-3),
            (z, 0.1, f64::NAN),
        ] {
            let mut hc = moving;
            hc.step(&b, &b_dot, psi, 0.0, 0.0, dt);
            assert_eq!(hc, moving, "{b_dot:?} {psi} {dt}");
        }
        let mut hc = moving;
        hc.step(&b, &z, 0.1, 0.0, 0.0, 1e-3);
        assert!(hc.offset_rad < 0.5, "the blend moves a finite step");
        // At the chart's own pole the flag is raised.
        let (_, ok) = attitude(Chart::North, &Vector3::new(0.0, 0.0, -1.0), 0.0, 1.0);
        assert!(!ok);
    }
}
