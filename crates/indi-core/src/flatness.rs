//! Table I, "Jerk and snap tracking (differential flatness)", Sec. II-B: eqs. (8)–(15).
//!
//! The feed-forward is evaluated on the **reference state** that the flat outputs define
//! (τ_ref, ξ_ref, Ω_ref from the thrust vector, j_ref and ψ_ref), not on the measured state: the
//! paper calls ξ̇_ref, ξ̈_ref "reference states ... directly obtained from the reference
//! trajectory", and evaluating on the reference keeps measurement noise out of the feed-forward.
//! Because the paper derives eq. (10) with f_ext "considered constant", the pipeline's thrust
//! vector is `a_ref − g i_z − f̂_ext/m` with the INDI estimate of eq. (18)
//! ([`crate::Features::flatness_with_f_ext`]); [`reference()`] is the disturbance-free case.
use nalgebra::{Matrix3, Vector3};

use crate::kinematics::{guard_cos, rotation_rp, s_dot_rp, s_inv_rp, skew, RollPitchTrig};
use crate::linear_accel::tilt_from_thrust_vector;
use crate::{c, Real};

/// Eq. (8) flat outputs σ_ref = [x_ref, ψ_ref] and their derivatives (x to 4th, ψ to 2nd order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatOutput<T> {
    /// x_ref \[m\], inertial (z down).
    pub position_m: Vector3<T>,
    /// v_ref [m/s].
    pub velocity_m_s: Vector3<T>,
    /// a_ref [m/s²].
    pub acceleration_m_s2: Vector3<T>,
    /// j_ref [m/s³].
    pub jerk_m_s3: Vector3<T>,
    /// s_ref [m/s⁴].
    pub snap_m_s4: Vector3<T>,
    /// ψ_ref \[rad\] (any real number; errors are wrapped).
    pub yaw_rad: T,
    /// ψ̇_ref [rad/s].
    pub yaw_rate_rad_s: T,
    /// ψ̈_ref [rad/s²].
    pub yaw_acc_rad_s2: T,
}

impl<T: Real> FlatOutput<T> {
    /// Hover at `position_m` with yaw `yaw_rad`, all derivatives zero.
    pub fn hover(position_m: Vector3<T>, yaw_rad: T) -> Self {
        let z = Vector3::zeros();
        FlatOutput {
            position_m,
            velocity_m_s: z,
            acceleration_m_s2: z,
            jerk_m_s3: z,
            snap_m_s4: z,
            yaw_rad,
            yaw_rate_rad_s: T::zero(),
            yaw_acc_rad_s2: T::zero(),
        }
    }

    /// `true` if every field is finite.
    pub fn is_finite(&self) -> bool {
        crate::all_finite(&self.position_m)
            && crate::all_finite(&self.velocity_m_s)
            && crate::all_finite(&self.acceleration_m_s2)
            && crate::all_finite(&self.jerk_m_s3)
            && crate::all_finite(&self.snap_m_s4)
            && self.yaw_rad.is_finite()
            && self.yaw_rate_rad_s.is_finite()
            && self.yaw_acc_rad_s2.is_finite()
    }
}

/// The reference state and feed-forward terms derived from the flat outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessReference<T> {
    /// τ_ref [m/s²] (negative), magnitude at least `tau_min`.
    pub tau_ref: T,
    /// τ̇_ref = b_zᵀ j_ref [m/s³].
    pub tau_ref_dot: T,
    /// ξ_ref = [φ_ref, θ_ref, ψ_ref] \[rad\].
    pub xi_ref: Vector3<T>,
    /// Eq. (10): ξ̇_ref [rad/s].
    pub xi_ref_dot: Vector3<T>,
    /// Eq. (13): ξ̈_ref [rad/s²].
    pub xi_ref_ddot: Vector3<T>,
    /// Ω_ref = S⁻¹ ξ̇_ref [rad/s], body frame, of the reference state (whatever the switches).
    pub omega_ref: Vector3<T>,
    /// Ω̇_ref = S⁻¹(ξ̈_ref − Ṡ Ω_ref) [rad/s²], body frame, of the reference state.
    pub omega_ref_dot: Vector3<T>,
    /// `true` if τ_ref was raised to `tau_min` (near free fall) or |cos φ_ref| hit its guard
    /// (C of eq. (14) singular).
    pub degenerate: bool,
}

/// The 3×2 left factor of eqs. (10) and (13): `(1/τ) [−b_yᵀ; b_xᵀ/cos φ; 0] v`.
fn tilt_rates_from<T: Real>(rot: &Matrix3<T>, tau: T, cos_phi: T, v: &Vector3<T>) -> Vector3<T> {
    let bx = rot.column(0);
    let by = rot.column(1);
    Vector3::new(-by.dot(v) / tau, bx.dot(v) / (cos_phi * tau), T::zero())
}

/// The yaw column of eqs. (10) and (13): `[sin θ, −cos θ tan φ, 1]`.
fn yaw_column<T: Real>(trig: &RollPitchTrig<T>, cos_phi: T) -> Vector3<T> {
    Vector3::new(trig.st, -trig.ct * trig.sf / cos_phi, T::one())
}

/// Eq. (14): C(φ, θ, ψ, τ) = [τ ∂b_z/∂φ, τ ∂b_z/∂θ, b_z], the Jacobian of τ b_z with respect
/// to (φ, θ, τ). Used to state eq. (13); the step evaluates `diag(1,1,0) C⁻¹ e` through the
/// equivalent rows of eq. (10) (see [`reference()`]).
pub fn c_matrix<T: Real>(xi: &Vector3<T>, tau: T) -> Matrix3<T> {
    let (sf, cf) = xi[0].fsin_cos();
    let (st, ct) = xi[1].fsin_cos();
    let (sp, cp) = xi[2].fsin_cos();
    #[rustfmt::skip]
    let m = Matrix3::new(
        tau * (cf * sp - cp * sf * st), tau * cf * cp * ct, sp * sf + cp * st * cf,
        -tau * (cf * cp + sf * sp * st), tau * cf * ct * sp, -cp * sf + sp * st * cf,
        -tau * ct * sf,                 -tau * cf * st,     ct * cf,
    );
    m
}

/// Eq. (15): `e = R((2τ̇ + τ[Ω]×)[i_z]×ᵀ Ω − τ [i_z]×ᵀ S⁻¹ Ṡ Ω)`.
pub fn e_vector<T: Real>(
    rot: &Matrix3<T>,
    xi: &Vector3<T>,
    xi_dot: &Vector3<T>,
    omega: &Vector3<T>,
    tau: T,
    tau_dot: T,
) -> Vector3<T> {
    let trig = RollPitchTrig::new(xi);
    let s_inv_s_dot_omega = s_inv_rp(&trig) * (s_dot_rp(&trig, xi_dot) * omega);
    e_vector_rp(rot, &s_inv_s_dot_omega, omega, tau, tau_dot)
}

/// [`e_vector`] with `S⁻¹ṠΩ` given.
fn e_vector_rp<T: Real>(
    rot: &Matrix3<T>,
    s_inv_s_dot_omega: &Vector3<T>,
    omega: &Vector3<T>,
    tau: T,
    tau_dot: T,
) -> Vector3<T> {
    let iz_x_t = skew(&Vector3::z()).transpose();
    let two = c::<T>(2.0);
    let first = (Matrix3::identity() * (two * tau_dot) + skew(omega) * tau) * (iz_x_t * omega);
    let second = iz_x_t * s_inv_s_dot_omega * tau;
    rot * (first - second)
}

/// Eqs. (10), (13)–(15) on the reference state.
///
/// `tau_min_m_s2` (> 0) bounds |τ_ref| from below, so that the 1/τ of eqs. (10) and (13) stays
/// finite when the reference asks for free fall; `jerk_ff`/`snap_ff` switch the feed-forward
/// terms (off: only the yaw derivatives remain).
pub fn reference<T: Real>(
    r: &FlatOutput<T>,
    g_m_s2: T,
    tau_min_m_s2: T,
    jerk_ff: bool,
    snap_ff: bool,
) -> FlatnessReference<T> {
    let mut t_ref = r.acceleration_m_s2;
    t_ref[2] -= g_m_s2;
    reference_at(&t_ref, r, tau_min_m_s2, jerk_ff, snap_ff)
}

/// Eqs. (10), (13)–(15) at the specific-thrust vector `t_ref` = τ b_z (with ψ_ref, j_ref, s_ref
/// of `r`): [`reference()`] uses `a_ref − g i_z`; the pipeline may include the estimated
/// external force, which eq. (10) treats as constant.
pub fn reference_at<T: Real>(
    t_ref: &Vector3<T>,
    r: &FlatOutput<T>,
    tau_min_m_s2: T,
    jerk_ff: bool,
    snap_ff: bool,
) -> FlatnessReference<T> {
    let t_ref = *t_ref;
    let norm = T::fnorm(&t_ref);
    let mut degenerate = norm.is_nan_value() || norm < tau_min_m_s2;
    let tau = -crate::max_nn(norm, tau_min_m_s2);
    let psi = r.yaw_rad;
    let (phi, theta) = tilt_from_thrust_vector(&t_ref, psi, &Vector3::z());
    let xi = Vector3::new(phi, theta, psi);
    // R, S⁻¹ and Ṡ below share one sin/cos evaluation per angle.
    let trig = RollPitchTrig::new(&xi);
    let (sp, cp) = psi.fsin_cos();
    let rot = rotation_rp(&trig, sp, cp);
    let cos_phi = guard_cos(trig.cf);
    let w = yaw_column(&trig, cos_phi);
    let psi_dot = r.yaw_rate_rad_s;
    let psi_ddot = r.yaw_acc_rad_s2;

    // Eq. (10). The true ξ̇_ref is always computed (Ω_ref and e of eq. (15) need it); the
    // switches only decide what is fed forward.
    let xi_dot = tilt_rates_from(&rot, tau, cos_phi, &r.jerk_m_s3) + w * psi_dot;
    let tau_dot = rot.column(2).dot(&r.jerk_m_s3);
    let omega = s_inv_rp(&trig) * xi_dot;

    // Eqs. (13)–(15). The rows of diag(1,1,0) C⁻¹ equal the left factor of eq. (10)
    // (`c_inverse_rows_equal_eq10_factor` checks it), so C⁻¹e is evaluated as
    // (1/τ)[−b_yᵀe, b_xᵀe/cos φ, 0] with the guarded cos φ: identical to the printed form
    // wherever C is invertible, and without the cond(C)² rounding of a 3×3 inverse near φ = ±90°.
    let s_inv = s_inv_rp(&trig);
    let s_inv_s_dot_omega = s_inv * (s_dot_rp(&trig, &xi_dot) * omega);
    let e = e_vector_rp(&rot, &s_inv_s_dot_omega, &omega, tau, tau_dot);
    let xi_ddot = tilt_rates_from(&rot, tau, cos_phi, &(r.snap_m_s4 - e)) + w * psi_ddot;
    let omega_ref_dot = s_inv * xi_ddot - s_inv_s_dot_omega;
    degenerate |= trig.cf.abs() < c::<T>(crate::kinematics::MIN_COS);

    let xi_dot_ff = if jerk_ff {
        xi_dot
    } else {
        Vector3::new(T::zero(), T::zero(), psi_dot)
    };
    let xi_ddot_ff = if snap_ff {
        xi_ddot
    } else {
        Vector3::new(T::zero(), T::zero(), psi_ddot)
    };
    FlatnessReference {
        tau_ref: tau,
        tau_ref_dot: tau_dot,
        xi_ref: xi,
        xi_ref_dot: xi_dot_ff,
        xi_ref_ddot: xi_ddot_ff,
        omega_ref: omega,
        omega_ref_dot,
        degenerate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rotation_from_euler;

    /// Eq. (36) with analytic derivatives, written out independently here.
    fn lissajous(t: f64, k: f64, yaw_rate: f64) -> FlatOutput<f64> {
        let (rxy, rz) = (1.5, 0.5);
        // d^n/dt^n of sin(a t), cos(a t)
        let ds = |a: f64, n: u32| {
            a.powi(n as i32) * (a * t + n as f64 * core::f64::consts::FRAC_PI_2).sin()
        };
        let dc = |a: f64, n: u32| {
            a.powi(n as i32) * (a * t + n as f64 * core::f64::consts::FRAC_PI_2).cos()
        };
        let p = |n: u32| {
            let x = rxy * (ds(k, n) + dc(k, n) - dc(2.0 * k, n));
            let y = rxy
                * (dc(k, n) - dc(2.0 * k, n) + dc(2.0 * k / 3.0, n)
                    - if n == 0 { 1.0 } else { 0.0 });
            let z = rz * (dc(2.0 * k, n) + ds(k, n) - if n == 0 { 1.0 } else { 0.0 });
            Vector3::new(x, y, z)
        };
        FlatOutput {
            position_m: p(0),
            velocity_m_s: p(1),
            acceleration_m_s2: p(2),
            jerk_m_s3: p(3),
            snap_m_s4: p(4),
            yaw_rad: yaw_rate * t,
            yaw_rate_rad_s: yaw_rate,
            yaw_acc_rad_s2: 0.0,
        }
    }

    #[test]
    fn feedforward_matches_finite_differences_along_eq36() {
        let g = 9.80665;
        for &(k, yr) in &[
            (0.9, 0.0),
            (1.125, 0.0),
            (0.9, core::f64::consts::FRAC_PI_2),
            (0.9, core::f64::consts::PI),
        ] {
            for i in 0..40 {
                let t = 0.37 * i as f64;
                let h = 1e-4;
                let xi = |t: f64| reference(&lissajous(t, k, yr), g, 1.0, true, true).xi_ref;
                let r0 = reference(&lissajous(t, k, yr), g, 1.0, true, true);
                let d1 = (xi(t + h) - xi(t - h)) / (2.0 * h);
                let d2 = (xi(t + h) - 2.0 * r0.xi_ref + xi(t - h)) / (h * h);
                assert!(
                    (d1 - r0.xi_ref_dot).norm() < 1e-6,
                    "k={k} t={t}: {d1} vs {}",
                    r0.xi_ref_dot
                );
                assert!(
                    (d2 - r0.xi_ref_ddot).norm() < 1e-3,
                    "k={k} t={t}: {d2} vs {}",
                    r0.xi_ref_ddot
                );
            }
        }
    }

    #[test]
    fn c_matrix_is_jacobian_of_thrust_vector() {
        // C = ∂(τ b_z)/∂(φ, θ, τ): check by finite differences.
        let xi = Vector3::new(0.3, -0.5, 1.2);
        let tau = -11.0;
        let tv = |xi: Vector3<f64>, tau: f64| rotation_from_euler(&xi).column(2).into_owned() * tau;
        let h = 1e-6;
        let c = c_matrix(&xi, tau);
        let d_phi = (tv(xi + Vector3::x() * h, tau) - tv(xi - Vector3::x() * h, tau)) / (2.0 * h);
        let d_theta = (tv(xi + Vector3::y() * h, tau) - tv(xi - Vector3::y() * h, tau)) / (2.0 * h);
        let d_tau = (tv(xi, tau + h) - tv(xi, tau - h)) / (2.0 * h);
        assert!((c.column(0) - d_phi).norm() < 1e-7);
        assert!((c.column(1) - d_theta).norm() < 1e-7);
        assert!((c.column(2) - d_tau).norm() < 1e-7);
    }

    #[test]
    fn c_inverse_rows_equal_eq10_factor() {
        // The first two rows of C⁻¹ v equal (1/τ)[−b_yᵀ v, b_xᵀ v / cos φ] for any v.
        let xi = Vector3::new(0.4_f64, -0.6, 2.1);
        let tau = -13.0;
        let rot = rotation_from_euler(&xi);
        let ci = c_matrix(&xi, tau).try_inverse().unwrap();
        for v in [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -2.0, 5.0),
            Vector3::new(0.0, 0.0, 1.0),
        ] {
            let a = ci * v;
            let b = tilt_rates_from(&rot, tau, xi[0].cos(), &v);
            assert!(
                (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12,
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn snap_feedforward_does_not_depend_on_the_jerk_switch() {
        let r = lissajous(1.3, 0.9, core::f64::consts::PI);
        let both = reference(&r, 9.80665, 1.0, true, true);
        let snap_only = reference(&r, 9.80665, 1.0, false, true);
        assert_eq!(both.xi_ref_ddot, snap_only.xi_ref_ddot);
        assert_eq!(
            snap_only.xi_ref_dot,
            Vector3::new(0.0, 0.0, core::f64::consts::PI)
        );
    }

    #[test]
    fn free_fall_reference_is_finite_and_flagged() {
        let mut r = FlatOutput::hover(Vector3::zeros(), 0.3);
        r.acceleration_m_s2 = Vector3::new(0.0, 0.0, 9.80665);
        r.jerk_m_s3 = Vector3::new(5.0, -3.0, 1.0);
        r.snap_m_s4 = Vector3::new(-50.0, 30.0, 10.0);
        let f = reference(&r, 9.80665, 1.0, true, true);
        assert!(f.degenerate);
        assert!(f
            .xi_ref_dot
            .iter()
            .chain(f.xi_ref_ddot.iter())
            .all(|x: &f64| x.is_finite()));
    }

    #[test]
    fn switches_leave_only_yaw_terms() {
        let r = lissajous(1.3, 0.9, 1.0);
        let f = reference(&r, 9.80665, 1.0, false, false);
        assert_eq!(f.xi_ref_dot, Vector3::new(0.0, 0.0, 1.0));
        assert_eq!(f.xi_ref_ddot, Vector3::new(0.0, 0.0, 0.0));
    }
}
