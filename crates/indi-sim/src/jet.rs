//! Order-4 jets: a scalar function of time with its first four time derivatives,
//! `[f, ḟ, f̈, f⃛, f⁗]`, and the arithmetic that keeps them exact (forward-mode
//! differentiation). The maneuvers ([`crate::maneuvers`]) are written as expressions in jets
//! of t, so their velocity, acceleration, jerk and snap are analytic by construction.
//!
//! * product: Leibniz, `(fg)⁽ⁿ⁾ = Σ C(n,k) f⁽ᵏ⁾ g⁽ⁿ⁻ᵏ⁾`;
//! * composition `F(g(t))` from the derivatives of F at g₀: Faà di Bruno up to order 4,
//!   `h' = F₁g₁`, `h'' = F₂g₁² + F₁g₂`, `h''' = F₃g₁³ + 3F₂g₁g₂ + F₁g₃`,
//!   `h'''' = F₄g₁⁴ + 6F₃g₁²g₂ + F₂(3g₂² + 4g₁g₃) + F₁g₄`;
//! * the degree-9 smoothstep `S(u) = 126u⁵ − 420u⁶ + 540u⁷ − 315u⁸ + 70u⁹` on \[0, 1\]
//!   (S = 0 before, 1 after; S′…S⁗ vanish at both ends, so S is C⁴ on ℝ) and its running
//!   integral `Ĩ(u) = ∫₀ᵘ S` (0 before, `u − ½` after; C⁵ on ℝ).

/// `[f, f′, f″, f‴, f⁗]` of a function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet(pub [f64; 5]);

/// Coefficients (ascending powers) of the degree-9 smoothstep S(u).
const SMOOTHSTEP: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
/// Coefficients of ∫₀ᵘ S (degree 10); its value at u = 1 is ½.
const SMOOTHSTEP_INTEGRAL: [f64; 11] =
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 21.0, -60.0, 67.5, -35.0, 7.0];

/// `dⁿ/duⁿ Σ cₖ uᵏ` at u.
fn poly_deriv(c: &[f64], n: usize, u: f64) -> f64 {
    let mut acc = 0.0;
    for k in (n..c.len()).rev() {
        let f: f64 = (0..n).map(|j| (k - j) as f64).product();
        acc = acc * u + f * c[k];
    }
    acc
}

impl Jet {
    /// A constant.
    pub fn constant(c: f64) -> Jet {
        Jet([c, 0.0, 0.0, 0.0, 0.0])
    }

    /// The affine function `(t − t0) / scale` at t (scale ≠ 0).
    pub fn affine(t: f64, t0: f64, scale: f64) -> Jet {
        Jet([(t - t0) / scale, 1.0 / scale, 0.0, 0.0, 0.0])
    }

    /// The value f.
    pub fn value(&self) -> f64 {
        self.0[0]
    }

    /// `a·self + b` (element-wise on the derivatives; b only on the value).
    pub fn scale_add(&self, a: f64, b: f64) -> Jet {
        let mut o = self.0.map(|x| a * x);
        o[0] += b;
        Jet(o)
    }

    /// Sum.
    pub fn add(&self, o: &Jet) -> Jet {
        Jet(core::array::from_fn(|n| self.0[n] + o.0[n]))
    }

    /// Leibniz product.
    pub fn mul(&self, o: &Jet) -> Jet {
        const C: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        Jet(core::array::from_fn(|n| {
            (0..=n).map(|k| C[n][k] * self.0[k] * o.0[n - k]).sum()
        }))
    }

    /// `F(self)` given `[F, F′, F″, F‴, F⁗]` at `self.value()` (Faà di Bruno).
    pub fn compose(&self, f: [f64; 5]) -> Jet {
        let [_, g1, g2, g3, g4] = self.0;
        Jet([
            f[0],
            f[1] * g1,
            f[2] * g1 * g1 + f[1] * g2,
            f[3] * g1.powi(3) + 3.0 * f[2] * g1 * g2 + f[1] * g3,
            f[4] * g1.powi(4)
                + 6.0 * f[3] * g1 * g1 * g2
                + f[2] * (3.0 * g2 * g2 + 4.0 * g1 * g3)
                + f[1] * g4,
        ])
    }

    /// sin of the jet.
    pub fn sin(&self) -> Jet {
        let (s, c) = self.value().sin_cos();
        self.compose([s, c, -s, -c, s])
    }

    /// cos of the jet.
    pub fn cos(&self) -> Jet {
        let (s, c) = self.value().sin_cos();
        self.compose([c, -s, -c, s, c])
    }

    /// The smoothstep S of the jet (0 for u ≤ 0, 1 for u ≥ 1).
    pub fn smoothstep(&self) -> Jet {
        let u = self.value();
        if u <= 0.0 {
            Jet::constant(0.0)
        } else if u >= 1.0 {
            Jet::constant(1.0)
        } else {
            self.compose(core::array::from_fn(|n| poly_deriv(&SMOOTHSTEP, n, u)))
        }
    }

    /// The running integral Ĩ(u) = ∫₀ᵘ S of the jet (0 for u ≤ 0, u − ½ for u ≥ 1).
    pub fn smoothstep_integral(&self) -> Jet {
        let u = self.value();
        if u <= 0.0 {
            Jet::constant(0.0)
        } else if u >= 1.0 {
            self.scale_add(1.0, -0.5)
        } else {
            self.compose(core::array::from_fn(|n| {
                poly_deriv(&SMOOTHSTEP_INTEGRAL, n, u)
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[f, f′, …]` of `t ↦ sin(t²) · Ĩ(t/2)` by jets vs central differences of the value.
    #[test]
    fn jets_match_finite_differences() {
        let f = |t: f64| {
            let t2 = Jet::affine(t, 0.0, 1.0).mul(&Jet::affine(t, 0.0, 1.0));
            t2.sin()
                .mul(&Jet::affine(t, 0.0, 2.0).smoothstep_integral())
        };
        let h = 1e-4;
        for &t in &[0.3, 1.1, 1.9, 2.5] {
            let j = f(t);
            for n in 0..4 {
                let d = (f(t + h).0[n] - f(t - h).0[n]) / (2.0 * h);
                let scale = 1.0 + j.0[n + 1].abs();
                assert!(
                    (d - j.0[n + 1]).abs() < 1e-5 * scale,
                    "t {t} order {}: {d} vs {}",
                    n + 1,
                    j.0[n + 1]
                );
            }
        }
    }

    #[test]
    fn smoothstep_is_flat_at_both_ends() {
        for u in [0.0, 1.0] {
            let j = Jet::affine(u, 0.0, 1.0)
                .compose(core::array::from_fn(|n| poly_deriv(&SMOOTHSTEP, n, u)));
            assert_eq!(j.0[0], u);
            assert!(j.0[1..].iter().all(|d| d.abs() < 1e-12), "{j:?}");
        }
        assert!((poly_deriv(&SMOOTHSTEP_INTEGRAL, 0, 1.0) - 0.5).abs() < 1e-12);
    }
}
