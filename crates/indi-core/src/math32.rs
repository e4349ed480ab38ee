//! Single-precision elementary functions for `Controller<f32>`: sin/cos, tan, atan2, asin
//! and the square root, all computed in `f32` arithmetic.
//!
//! Why: `libm`'s `sinf`, `cosf`, `tanf`, `asinf`, `atan2f` evaluate their kernels in `f64`.
//! On a Cortex-M4F/M33, whose FPU is single precision only, that is software double
//! (`__aeabi_dmul`, `__aeabi_dadd`, ...) and made one controller step cost ~32k instructions.
//! These routines use only `f32` adds, multiplies, divides and one hardware square root
//! ([`indi_fpu::sqrtf`], `vsqrt.f32`), so an f32 step reaches no f64 code. `f64` keeps
//! `libm` (see [`crate::Real`]).
//!
//! Method: Cody–Waite argument reduction, then odd/even polynomials whose coefficients are
//! weighted-minimax fits (Lawson's iteratively reweighted least squares, relative error, on
//! 20 000 Chebyshev nodes) rounded to `f32`. Polynomial (approximation) error of each kernel,
//! before `f32` rounding: sin 3.8e-9, cos 1.2e-10, atan 2.1e-8, asin 4.9e-9 (relative), all
//! below half an `f32` ulp (6.0e-8 relative). Measured total errors, against the `f64`
//! `libm` functions, are checked by the unit tests below:
//!
//! | function | domain | max abs. error | max error in f32 ulps of the result |
//! |---|---|---|---|
//! | `sin_cos` | \|x\| ≤ 6 433 rad (abs.), \|x\| ≤ π (ulps) | 9.4e-8 | 1.6 |
//! | `atan2` | all finite (y, x) | 2.7e-7 rad | 3.1 |
//! | `asin` | \[−1, 1\] | 1.7e-7 rad | 2.4 |
//! | `tan` | \|x\| ≤ 1.5 rad | — | 2.9 |
//!
//! (Measured on dense grids by the tests below, which assert the bounds in the test module's
//! constants: 1.0e-7 / 2 ulp, 2.8e-7 / 3.2 ulp, 1.8e-7 / 2.5 ulp, 3 ulp.) Beyond |x| = 6 433 rad the reduction is no
//! longer exact (an `f32` ulp there is already 4.9e-4 rad), but `sin_cos` stays finite with
//! |sin|, |cos| ≤ 1 for every finite input. NaN in gives NaN out; ±∞ gives NaN (as libm).

use core::f32::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// π/2 = P1 + P2 + P3 (Cody–Waite). P1 has 8 and P2 12 significant bits, so `k·P1` and `k·P2`
/// are exact for |k| < 2¹² (|x| ≤ 6 433 rad).
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;

/// sin(r) = r + r³ (S0 + S1 r² + S2 r⁴) on |r| ≤ π/4.
const S0: f32 = -0.166_666_55;
const S1: f32 = 0.008_332_16;
const S2: f32 = -1.951_528_4e-4;
/// cos(r) = 1 − r²/2 + r⁴ (C0 + C1 r² + C2 r⁴) on |r| ≤ π/4.
const C0: f32 = 0.041_666_646;
const C1: f32 = -0.001_388_731_6;
const C2: f32 = 2.443_315_7e-5;
/// atan(t) = t + t³ (A0 + A1 t² + A2 t⁴ + A3 t⁶) on |t| ≤ tan(π/8).
const A0: f32 = -0.333_329_5;
const A1: f32 = 0.199_777_1;
const A2: f32 = -0.138_776_8;
const A3: f32 = 0.080_537_23;
/// asin(x) = x + x³ (B0 + B1 x² + … + B4 x⁸) on |x| ≤ 1/2.
const B0: f32 = 0.166_667_52;
const B1: f32 = 0.074_952_975;
const B2: f32 = 0.045_470_376;
const B3: f32 = 0.024_179_522;
const B4: f32 = 0.042_166_296;
/// tan(π/8): atan reduction threshold.
const TAN_PI_8: f32 = 0.414_213_57;

/// Hardware square root (`vsqrt.f32` on hard-float Arm), correctly rounded.
#[inline(always)]
pub fn sqrt(x: f32) -> f32 {
    indi_fpu::sqrtf(x)
}

/// (sin x, cos x) of the reduced argument |r| ≤ π/4.
#[inline(always)]
fn sin_cos_kernel(r: f32) -> (f32, f32) {
    let z = r * r;
    let s = r + r * z * (S0 + z * (S1 + z * S2));
    let c = 1.0 - 0.5 * z + z * z * (C0 + z * (C1 + z * C2));
    (s, c)
}

/// (sin x, cos x) for x in radians.
// Out of line: one copy in the image instead of one per call site (flash).
#[inline(never)]
pub fn sin_cos(x: f32) -> (f32, f32) {
    // k = round(x·2/π), saturating for huge |x| (`as` saturates, NaN → 0).
    let half = if x < 0.0 { -0.5 } else { 0.5 };
    let k = (x * FRAC_2_PI + half) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    // Exact reduction gives |r| ≤ π/4 (+ rounding); clamping only acts where it is not exact
    // (|x| > 6 433 rad) and keeps |sin|, |cos| ≤ 1 there. NaN passes through (`max`/`min`
    // would drop it, so compare explicitly).
    let lim = FRAC_PI_4 * 1.000_1;
    let r = if r > lim {
        lim
    } else if r < -lim {
        -lim
    } else {
        r
    };
    // ±∞ reduce to ±∞ and were clamped above: `x − x` is 0 for finite x and NaN for ±∞.
    #[allow(clippy::eq_op)]
    let nan_if_infinite = x - x;
    let (s, c) = sin_cos_kernel(r + nan_if_infinite);
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// tan x = sin x / cos x (used once per filter design, not per step).
#[inline]
pub fn tan(x: f32) -> f32 {
    let (s, c) = sin_cos(x);
    s / c
}

/// atan t for t ∈ [0, 1] (NaN passes through).
#[inline(always)]
fn atan_01(t: f32) -> f32 {
    // atan t = π/4 + atan((t − 1)/(t + 1)) moves t > tan(π/8) into |u| ≤ tan(π/8).
    let (u, base) = if t > TAN_PI_8 {
        ((t - 1.0) / (t + 1.0), FRAC_PI_4)
    } else {
        (t, 0.0)
    };
    let z = u * u;
    base + (u + u * z * (A0 + z * (A1 + z * (A2 + z * A3))))
}

/// atan2(y, x) ∈ [−π, π] in radians, with libm's conventions for signed zeros
/// (atan2(±0, −0) = ±π, atan2(±0, +0) = ±0) and NaN propagation.
// Out of line: one copy in the image instead of one per call site (flash).
#[inline(never)]
pub fn atan2(y: f32, x: f32) -> f32 {
    if x.is_nan() || y.is_nan() {
        return x + y;
    }
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    let t = if num == den {
        // Also ∞/∞ (→ π/4) and 0/0 (atan 1 is wrong there, handled below).
        1.0
    } else {
        num / den
    };
    let mut a = if ax == 0.0 && ay == 0.0 {
        0.0
    } else {
        atan_01(t)
    };
    if swap {
        a = FRAC_PI_2 - a;
    }
    if x.is_sign_negative() {
        a = PI - a;
    }
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

/// asin x ∈ [−π/2, π/2] in radians for x ∈ [−1, 1]; NaN outside.
// Out of line: one copy in the image instead of one per call site (flash).
#[inline(never)]
pub fn asin(x: f32) -> f32 {
    let ax = x.abs();
    let poly = |v: f32, z: f32| v + v * z * (B0 + z * (B1 + z * (B2 + z * (B3 + z * B4))));
    let a = if ax <= 0.5 {
        poly(ax, ax * ax)
    } else {
        // asin x = π/2 − 2 asin(√((1 − x)/2)); the argument is ≤ 1/2. x > 1 gives √(<0) = NaN.
        let z = (1.0 - ax) * 0.5;
        let s = sqrt(z);
        FRAC_PI_2 - 2.0 * poly(s, z)
    };
    if x.is_sign_negative() {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// Asserted bounds (the measured maxima of the module table, rounded up).
    const SIN_COS_MAX_ABS: f64 = 1.0e-7;
    const SIN_COS_MAX_ULP: f64 = 2.0;
    const TAN_MAX_ULP: f64 = 3.0;
    const ATAN2_MAX_ABS: f64 = 2.8e-7;
    const ATAN2_MAX_ULP: f64 = 3.2;
    const ASIN_MAX_ABS: f64 = 1.8e-7;
    const ASIN_MAX_ULP: f64 = 2.5;

    /// Distance in units of the f32 ulp at the reference value.
    fn ulps(got: f32, want: f64) -> f64 {
        let w = want as f32;
        let ulp = if w == 0.0 {
            f64::from(f32::MIN_POSITIVE)
        } else {
            f64::from((f32::from_bits(w.abs().to_bits() + 1) - w.abs()).abs())
        };
        (f64::from(got) - want).abs() / ulp
    }

    /// Deterministic sample of `n` points in [lo, hi] plus the end points.
    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |i| (lo + (hi - lo) * i as f64 / n as f64) as f32)
    }

    #[test]
    fn sin_cos_error_bound() {
        // Absolute error over the whole exactly reduced range; error in ulps where the
        // controller uses it most (Euler angles, |x| ≤ π) — near the zeros of sin and cos at
        // large |x| an ulp of the *result* is tiny and not a meaningful unit.
        let (mut abs, mut ulp) = (0.0f64, 0.0f64);
        for x in grid(-6433.0, 6433.0, 2_000_000) {
            let (s, c) = sin_cos(x);
            let xd = f64::from(x);
            abs = abs.max((f64::from(s) - xd.sin()).abs());
            abs = abs.max((f64::from(c) - xd.cos()).abs());
        }
        for x in grid(-std::f64::consts::PI, std::f64::consts::PI, 2_000_000)
            .chain(grid(-1e-3, 1e-3, 10_000))
        {
            let (s, c) = sin_cos(x);
            let xd = f64::from(x);
            ulp = ulp.max(ulps(s, xd.sin())).max(ulps(c, xd.cos()));
        }
        std::println!("sin_cos: max abs error {abs:.2e} (|x| ≤ 6433), max {ulp:.2} ulp (|x| ≤ π)");
        assert!(
            abs <= SIN_COS_MAX_ABS && ulp <= SIN_COS_MAX_ULP,
            "abs {abs:e}, ulp {ulp}"
        );
    }

    #[test]
    fn sin_cos_bounded_and_nan() {
        for x in [1e4f32, -3e5, 1e7, 1e20, -3.4e38, f32::MAX] {
            let (s, c) = sin_cos(x);
            assert!(s.abs() <= 1.0 && c.abs() <= 1.0, "{x}: {s} {c}");
        }
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "{x}");
        }
        // Odd and even also where the reduction is clamped (|x| > 6 433 rad): the clamp is
        // symmetric, like the reduction (up to |x| ≈ 3.4e9, where k = round(2x/π) saturates).
        for x in [0.3f32, 2.0, 100.0, 1e4, 3e5, 1e7, 1e9, 3e9] {
            let ((s, c), (sn, cn)) = (sin_cos(x), sin_cos(-x));
            assert!(sn == -s && cn == c, "{x}: ({s}, {c}) vs ({sn}, {cn})");
        }
        // The clamp keeps the kernel on its interval, where it is accurate: s² + c² = 1 also
        // where the reduction is not exact.
        for x in grid(6.5e3, 3e9, 20_000) {
            let (s, c) = sin_cos(x);
            assert!((s * s + c * c - 1.0).abs() < 1e-5, "{x}: {s} {c}");
        }
    }

    #[test]
    fn tan_error_bound() {
        let mut ulp = 0.0f64;
        for x in grid(-1.5, 1.5, 300_000) {
            ulp = ulp.max(ulps(tan(x), f64::from(x).tan()));
        }
        std::println!("tan: max {ulp:.2} ulp");
        assert!(ulp <= TAN_MAX_ULP, "{ulp}");
    }

    #[test]
    fn atan2_error_bound() {
        let (mut abs, mut ulp) = (0.0f64, 0.0f64);
        let mut check = |y: f32, x: f32| {
            let got = atan2(y, x);
            let want = f64::from(y).atan2(f64::from(x));
            abs = abs.max((f64::from(got) - want).abs());
            ulp = ulp.max(ulps(got, want));
        };
        // Full circle at several radii, and ratios spanning many magnitudes.
        for i in 0..=400_000 {
            let a = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * f64::from(i) / 400_000.0;
            for r in [1e-30, 1.0, 3.7e4] {
                check((r * a.sin()) as f32, (r * a.cos()) as f32);
            }
        }
        for e in -40..=40 {
            let t = 10f32.powi(e);
            for (y, x) in [(t, 1.0), (1.0, t), (-t, 1.0), (t, -1.0), (-1.0, -t)] {
                check(y, x);
            }
        }
        std::println!("atan2: max abs error {abs:.2e}, max {ulp:.2} ulp");
        assert!(
            abs <= ATAN2_MAX_ABS && ulp <= ATAN2_MAX_ULP,
            "abs {abs:e}, ulp {ulp}"
        );
    }

    #[test]
    fn atan2_special_cases_match_libm() {
        let v = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for &y in &v {
            for &x in &v {
                let (got, want) = (atan2(y, x), libm::atan2f(y, x));
                assert!(
                    (got.is_nan() && want.is_nan())
                        || (got.to_bits() == want.to_bits())
                        || f64::from((got - want).abs()) <= ATAN2_MAX_ABS,
                    "atan2({y}, {x}) = {got}, libm {want}"
                );
            }
        }
    }

    #[test]
    fn asin_error_bound() {
        let (mut abs, mut ulp) = (0.0f64, 0.0f64);
        for x in grid(-1.0, 1.0, 2_000_000).chain(grid(-1e-3, 1e-3, 10_000)) {
            let got = asin(x);
            let want = f64::from(x).asin();
            abs = abs.max((f64::from(got) - want).abs());
            ulp = ulp.max(ulps(got, want));
        }
        std::println!("asin: max abs error {abs:.2e}, max {ulp:.2} ulp");
        assert!(
            abs <= ASIN_MAX_ABS && ulp <= ASIN_MAX_ULP,
            "abs {abs:e}, ulp {ulp}"
        );
        assert!(asin(1.0 + f32::EPSILON).is_nan() && asin(f32::NAN).is_nan());
        assert_eq!(asin(1.0), FRAC_PI_2);
        assert_eq!(asin(-1.0), -FRAC_PI_2);
    }
}
