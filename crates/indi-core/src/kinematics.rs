//! ZYX Euler-angle kinematics shared by several rows of Table I: eq. (3) ξ̇ = SΩ, its inverse,
//! the time derivative Ṡ used in eqs. (12), (15) and (30), and rotation ↔ Euler conversions.
//!
//! ξ = [φ θ ψ] with `R = Rz(ψ) Ry(θ) Rx(φ)` mapping body (FRD) to inertial (z down) axes.
use nalgebra::{Matrix3, Vector3};

use crate::{c, Real};

/// Smallest |cos| used as a divisor at the ZYX singularities (θ = ±90°, φ = ±90°).
pub const MIN_COS: f64 = 1e-3;

/// Returns `x` with its magnitude raised to at least `MIN_COS`, keeping its sign (sign(0) = +).
#[inline]
pub fn guard_cos<T: Real>(x: T) -> T {
    let m = c::<T>(MIN_COS);
    if x >= T::zero() {
        if x < m {
            m
        } else {
            x
        }
    } else if x > -m {
        -m
    } else {
        x
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_pi<T: Real>(a: T) -> T {
    if !a.is_finite() {
        return T::zero();
    }
    // Fast path, bit-identical to the formula below: for |a| ≤ π/2, (a + π)/2π ∈ [1/4, 3/4]
    // floors to 0 and the formula returns a − 0 = a.
    if a.abs() <= T::frac_pi_2() {
        return a;
    }
    let two_pi = T::two_pi();
    let mut w = a - two_pi * ((a + T::pi()) / two_pi).floor();
    // w ∈ [−π, π); move −π to +π.
    if w <= -T::pi() {
        w += two_pi;
    }
    if w > T::pi() {
        w -= two_pi;
    }
    w
}

/// sin and cos of roll φ and pitch θ, computed once and shared by [`s_matrix_rp`],
/// [`s_inv_rp`], [`s_dot_rp`] and [`rotation_rp`] (a step needs S, S⁻¹ and Ṡ of the same
/// angles several times; each sin/cos pair is the most expensive part of those matrices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollPitchTrig<T> {
    /// sin φ.
    pub sf: T,
    /// cos φ.
    pub cf: T,
    /// sin θ.
    pub st: T,
    /// cos θ (not guarded).
    pub ct: T,
}

impl<T: Real> RollPitchTrig<T> {
    /// From ξ = [φ θ ψ] (ψ unused).
    #[inline(always)]
    pub fn new(xi: &Vector3<T>) -> Self {
        let (sf, cf) = xi[0].fsin_cos();
        let (st, ct) = xi[1].fsin_cos();
        RollPitchTrig { sf, cf, st, ct }
    }
}

/// `R = Rz(ψ) Ry(θ) Rx(φ)` from ξ = [φ θ ψ].
pub fn rotation_from_euler<T: Real>(xi: &Vector3<T>) -> Matrix3<T> {
    let (sp, cp) = xi[2].fsin_cos();
    rotation_rp(&RollPitchTrig::new(xi), sp, cp)
}

/// [`rotation_from_euler`] from the roll/pitch trigonometry and (sin ψ, cos ψ).
#[inline]
pub fn rotation_rp<T: Real>(t: &RollPitchTrig<T>, sp: T, cp: T) -> Matrix3<T> {
    let RollPitchTrig { sf, cf, st, ct } = *t;
    #[rustfmt::skip]
    let r = Matrix3::new(
        cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
        sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
        -st,     ct * sf,                ct * cf,
    );
    r
}

/// ZYX Euler angles of a rotation matrix: φ = atan2(R₃₂, R₃₃), θ = −asin(R₃₁), ψ = atan2(R₂₁, R₁₁).
pub fn euler_from_rotation<T: Real>(r: &Matrix3<T>) -> Vector3<T> {
    let s31 = r[(2, 0)].clamp(-T::one(), T::one());
    Vector3::new(
        r[(2, 1)].fatan2(r[(2, 2)]),
        -s31.fasin(),
        r[(1, 0)].fatan2(r[(0, 0)]),
    )
}

/// Eq. (3): S(ξ) with ξ̇ = S Ω (cos θ guarded).
pub fn s_matrix<T: Real>(xi: &Vector3<T>) -> Matrix3<T> {
    s_matrix_rp(&RollPitchTrig::new(xi))
}

/// [`s_matrix`] from the roll/pitch trigonometry.
#[inline]
pub fn s_matrix_rp<T: Real>(t: &RollPitchTrig<T>) -> Matrix3<T> {
    let (sf, cf, st) = (t.sf, t.cf, t.st);
    let ct = guard_cos(t.ct);
    let tt = st / ct;
    let (o, z) = (T::one(), T::zero());
    #[rustfmt::skip]
    let s = Matrix3::new(
        o, sf * tt, cf * tt,
        z, cf,      -sf,
        z, sf / ct, cf / ct,
    );
    s
}

/// S⁻¹(ξ) with Ω = S⁻¹ ξ̇ (defined everywhere).
pub fn s_inv<T: Real>(xi: &Vector3<T>) -> Matrix3<T> {
    s_inv_rp(&RollPitchTrig::new(xi))
}

/// [`s_inv`] from the roll/pitch trigonometry.
#[inline]
pub fn s_inv_rp<T: Real>(t: &RollPitchTrig<T>) -> Matrix3<T> {
    let RollPitchTrig { sf, cf, st, ct } = *t;
    let (o, z) = (T::one(), T::zero());
    #[rustfmt::skip]
    let s = Matrix3::new(
        o, z,   -st,
        z, cf,  sf * ct,
        z, -sf, cf * ct,
    );
    s
}

/// Ṡ(ξ, ξ̇) = ∂S/∂φ φ̇ + ∂S/∂θ θ̇, used in eqs. (12), (15) and L_f²h = ṠΩ of eq. (30).
pub fn s_dot<T: Real>(xi: &Vector3<T>, xi_dot: &Vector3<T>) -> Matrix3<T> {
    s_dot_rp(&RollPitchTrig::new(xi), xi_dot)
}

/// [`s_dot`] from the roll/pitch trigonometry.
#[inline]
pub fn s_dot_rp<T: Real>(t: &RollPitchTrig<T>, xi_dot: &Vector3<T>) -> Matrix3<T> {
    let (sf, cf, st) = (t.sf, t.cf, t.st);
    let ct = guard_cos(t.ct);
    let (fd, td) = (xi_dot[0], xi_dot[1]);
    let tt = st / ct;
    let sec2 = T::one() / (ct * ct);
    let z = T::zero();
    #[rustfmt::skip]
    let s = Matrix3::new(
        z, fd * cf * tt + td * sf * sec2,       -fd * sf * tt + td * cf * sec2,
        z, -fd * sf,                            -fd * cf,
        z, fd * cf / ct + td * sf * st * sec2,  -fd * sf / ct + td * cf * st * sec2,
    );
    s
}

/// Cross-product matrix `[v]×` with `[v]× w = v × w`.
pub fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    #[rustfmt::skip]
    let m = Matrix3::new(
        z,     -v[2], v[1],
        v[2],  z,     -v[0],
        -v[1], v[0],  z,
    );
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        for &(f, t, p) in &[(0.3, -0.4, 2.0), (-1.2, 1.1, -3.0), (0.0, 0.0, 3.1)] {
            let xi = Vector3::new(f, t, p);
            let back = euler_from_rotation(&rotation_from_euler(&xi));
            assert!((back - xi).norm() < 1e-12, "{back} vs {xi}");
        }
    }

    #[test]
    fn s_and_s_inv_are_inverses() {
        let xi = Vector3::new(0.4, -0.7, 1.0);
        let e = s_matrix(&xi) * s_inv(&xi) - Matrix3::identity();
        assert!(e.norm() < 1e-12);
    }

    #[test]
    fn s_dot_matches_finite_difference() {
        let xi = Vector3::new(0.4_f64, -0.7, 1.0);
        let xid = Vector3::new(0.9, -1.3, 0.2);
        let h = 1e-6;
        let fd = (s_matrix(&(xi + xid * h)) - s_matrix(&(xi - xid * h))) / (2.0 * h);
        assert!((fd - s_dot(&xi, &xid)).norm() < 1e-8);
    }

    #[test]
    fn s_maps_body_rates_to_euler_rates() {
        // Independent: d/dt R = R [Ω]×, differentiate Euler angles of R(t) numerically.
        let xi = Vector3::new(0.2_f64, 0.5, -0.3);
        let om = Vector3::new(0.7, -0.4, 1.1);
        let r = rotation_from_euler(&xi);
        let h = 1e-6;
        let exp = |w: Vector3<f64>| nalgebra::Rotation3::new(w).into_inner();
        let xp = euler_from_rotation(&(r * exp(om * h)));
        let xm = euler_from_rotation(&(r * exp(-om * h)));
        let fd = (xp - xm) / (2.0 * h);
        assert!((fd - s_matrix(&xi) * om).norm() < 1e-7);
    }

    #[test]
    fn wrap_is_half_open() {
        let pi = core::f64::consts::PI;
        assert!((wrap_pi(pi) - pi).abs() < 1e-15);
        assert!((wrap_pi(-pi) - pi).abs() < 1e-15);
        assert!((wrap_pi(3.0 * pi + 0.1) - (-pi + 0.1)).abs() < 1e-12);
        assert!((wrap_pi(1e6) - (1e6_f64).sin().atan2((1e6_f64).cos())).abs() < 1e-6);
        assert_eq!(wrap_pi(f64::NAN), 0.0);
        // In (π/2, π] the angle comes back bit for bit (the formula subtracts 2π·0).
        for a in [1.6, 2.0, 3.0, pi] {
            assert_eq!(wrap_pi(a), a);
            assert_eq!(wrap_pi(-a), if a == pi { pi } else { -a });
        }
    }

    #[test]
    fn wrap_f32_guards_rounding_above_pi() {
        // f32 at 18 500 rad: the floor formula alone gives 3.14258 > π; the result must still
        // be in (−π, π] and equal a mod 2π (reference in f64, within f32's ulp there).
        for a in [18_500.84_f32, -18_500.84, 7_000.3, 123_456.7] {
            let w = wrap_pi(a);
            let pi = core::f32::consts::PI;
            assert!(w > -pi && w <= pi, "{a}: {w}");
            let tp = 2.0 * core::f64::consts::PI;
            let want = f64::from(a) - tp * (f64::from(a) / tp).round();
            assert!((f64::from(w) - want).abs() < 0.02, "{a}: {w} vs {want}");
        }
    }

    #[test]
    fn guard_cos_keeps_the_sign_and_the_magnitude_floor() {
        let m = MIN_COS;
        assert_eq!(guard_cos(0.3), 0.3);
        assert_eq!(guard_cos(-0.3), -0.3);
        assert_eq!(guard_cos(0.5 * m), m);
        assert_eq!(guard_cos(-0.5 * m), -m);
        assert_eq!(guard_cos(0.0), m);
    }

    #[test]
    fn skew_is_the_cross_product() {
        let v = Vector3::new(0.3_f64, -1.7, 2.2);
        let w = Vector3::new(-0.9, 0.4, 1.3);
        assert!((skew(&v) * w - v.cross(&w)).norm() < 1e-15);
        assert_eq!(skew(&v).transpose(), -skew(&v));
    }
}
