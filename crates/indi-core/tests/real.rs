//! The elementary functions of `indi_core::Real`, for both precisions, against the standard
//! library (an independent implementation): the f64 methods must be libm's, the f32 ones
//! (`math32`) within a few ulp. cargo-mutants found `fsin`/`fcos` of f64 unguarded: the step
//! calls `fsin_cos`, so nothing else pinned them.
use indi_core::Real;

fn args() -> impl Iterator<Item = f64> {
    (-400..=400).map(|i| i as f64 * 0.0173 + 0.001)
}

#[test]
fn f64_methods_are_the_standard_functions() {
    for x in args() {
        assert_eq!(x.fsin(), x.sin(), "sin {x}");
        assert_eq!(x.fcos(), x.cos(), "cos {x}");
        assert_eq!(x.fsin_cos(), (x.sin(), x.cos()), "sin_cos {x}");
        assert_eq!(x.ftan(), x.tan(), "tan {x}");
        assert_eq!(x.fatan2(0.7 - x), x.atan2(0.7 - x), "atan2 {x}");
        let s = x / 7.0;
        assert_eq!(s.fasin().to_bits(), s.asin().to_bits(), "asin {s}");
        assert_eq!(x.abs().fsqrt(), x.abs().sqrt(), "sqrt {x}");
        assert!(!x.is_nan_value());
        let v = nalgebra::Vector3::new(x, 2.0 * x, -0.5);
        assert_eq!(f64::fnorm(&v), v.norm());
    }
    assert!(f64::NAN.is_nan_value() && f64::NAN.fsqrt().is_nan() && 2.0f64.fasin().is_nan());
}

#[test]
fn f32_methods_agree_with_the_standard_functions() {
    let close = |a: f32, b: f64, what: &str, x: f64| {
        assert!(
            ((a as f64) - b).abs() <= 4.0 * f32::EPSILON as f64 * (1.0 + b.abs()),
            "{what}({x}): {a} vs {b}"
        );
    };
    for x in args() {
        let xf = x as f32;
        let xd = xf as f64;
        close(xf.fsin(), xd.sin(), "sin", xd);
        close(xf.fcos(), xd.cos(), "cos", xd);
        let (s, c) = xf.fsin_cos();
        close(s, xd.sin(), "sin_cos.0", xd);
        close(c, xd.cos(), "sin_cos.1", xd);
        if xd.cos().abs() > 0.05 {
            let t = xd.tan();
            assert!(
                ((xf.ftan() as f64) - t).abs() <= 8.0 * f32::EPSILON as f64 * (1.0 + t * t),
                "tan {xd}"
            );
        }
        let y = 0.7f32 - xf;
        close(xf.fatan2(y), xd.atan2(y as f64), "atan2", xd);
        let a = xf / 7.0;
        close(a.fasin(), (a as f64).asin(), "asin", a as f64);
        assert_eq!(xf.abs().fsqrt(), xf.abs().sqrt(), "sqrt {xf}");
        assert!(!xf.is_nan_value());
    }
    assert!(f32::NAN.is_nan_value());
}
