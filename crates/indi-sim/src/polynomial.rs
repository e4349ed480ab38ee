//! Piecewise-polynomial trajectories: per segment, one polynomial per position axis and one for
//! yaw in the local time τ = t − tᵢ, evaluated natively with analytic derivatives (position to
//! snap, yaw to yaw acceleration). The constructor checks C⁴ continuity of position and C²
//! continuity of yaw at every interior knot (the paper assumes x_ref ∈ C⁴, ψ_ref ∈ C²).
//!
//! Before the first knot the trajectory is evaluated on the first segment's polynomial; after
//! the last knot it **holds** the final position and yaw with zero derivatives, which is smooth
//! only if the final derivatives are zero (as for the rest-to-rest minimum-snap trajectories of `indiquad.trajectories.min_snap`);
//! the simulator's continuity check refuses it otherwise.
use indi_core::FlatOutput;
use nalgebra::Vector3;

use crate::error::SimError;
use crate::trajectory::Trajectory;

/// Highest polynomial degree accepted (number of coefficients − 1).
pub const MAX_DEGREE: usize = 15;

/// A piecewise-polynomial flat-output trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    /// Knot times t₀ < t₁ < … < t_M [s].
    breaks_s: Vec<f64>,
    /// Per segment: coefficients (ascending powers of τ) of x, y, z [m] and ψ [rad].
    coeffs: Vec<[Vec<f64>; 4]>,
}

/// `dⁿ/dτⁿ Σ cₖ τᵏ` at τ by Horner's rule on the differentiated coefficients.
fn poly_deriv(c: &[f64], n: usize, tau: f64) -> f64 {
    let mut acc = 0.0;
    for k in (n..c.len()).rev() {
        // k!/(k−n)!
        let mut f = 1.0;
        for j in 0..n {
            f *= (k - j) as f64;
        }
        acc = acc * tau + f * c[k];
    }
    acc
}

impl Polynomial {
    /// Builds the trajectory from `breaks_s` (M+1 strictly increasing, finite times) and, per
    /// segment, the ascending-power coefficients of x, y, z and ψ (each at most
    /// [`MAX_DEGREE`] + 1 long, finite). Refuses discontinuities: relative mismatch of position
    /// derivatives 0..=4 and yaw derivatives 0..=2 at interior knots above `1e-6`.
    pub fn new(breaks_s: Vec<f64>, coeffs: Vec<[Vec<f64>; 4]>) -> Result<Self, SimError> {
        if breaks_s.len() < 2 || coeffs.len() != breaks_s.len() - 1 {
            return Err(SimError::InvalidArgument {
                name: "breaks/coefficients: segment count",
                value: coeffs.len() as f64,
            });
        }
        for w in breaks_s.windows(2) {
            if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
                return Err(SimError::InvalidArgument {
                    name: "breaks (must increase strictly)",
                    value: w[1],
                });
            }
        }
        for seg in &coeffs {
            for c in seg {
                if c.is_empty() || c.len() > MAX_DEGREE + 1 {
                    return Err(SimError::InvalidArgument {
                        name: "coefficients (count per polynomial)",
                        value: c.len() as f64,
                    });
                }
                if let Some(&x) = c.iter().find(|x| !x.is_finite()) {
                    return Err(SimError::InvalidArgument {
                        name: "coefficients (non-finite)",
                        value: x,
                    });
                }
            }
        }
        let p = Polynomial { breaks_s, coeffs };
        for i in 1..p.coeffs.len() {
            let tau_end = p.breaks_s[i] - p.breaks_s[i - 1];
            for (axis, max_order) in [(0usize, 4usize), (1, 4), (2, 4), (3, 2)] {
                for n in 0..=max_order {
                    let left = poly_deriv(&p.coeffs[i - 1][axis], n, tau_end);
                    let right = poly_deriv(&p.coeffs[i][axis], n, 0.0);
                    let scale = 1.0 + left.abs().max(right.abs());
                    if (left - right).abs() > 1e-6 * scale {
                        return Err(SimError::Discontinuous {
                            field: ["x", "y", "z", "yaw"][axis],
                            t_s: p.breaks_s[i],
                            mismatch: left - right,
                        });
                    }
                }
            }
        }
        Ok(p)
    }

    /// Knot times \[s\].
    pub fn breaks_s(&self) -> &[f64] {
        &self.breaks_s
    }

    /// Per-segment coefficients (x, y, z, ψ), ascending powers of the local time.
    pub fn coefficients(&self) -> &[[Vec<f64>; 4]] {
        &self.coeffs
    }

    /// t_M − t₀ \[s\].
    pub fn duration_s(&self) -> f64 {
        self.breaks_s[self.breaks_s.len() - 1] - self.breaks_s[0]
    }

    /// `(segment, τ)` for time t (clamped to the first segment before t₀).
    fn locate(&self, t_s: f64) -> (usize, f64) {
        let m = self.coeffs.len();
        // partition_point: first break > t; segment index is one less.
        let i = self.breaks_s[1..m].partition_point(|&b| b <= t_s);
        (i, t_s - self.breaks_s[i])
    }
}

impl Trajectory for Polynomial {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        let t_end = self.breaks_s[self.breaks_s.len() - 1];
        let hold = t_s > t_end;
        let (i, tau) = if hold {
            self.locate(t_end)
        } else {
            self.locate(t_s)
        };
        let seg = &self.coeffs[i];
        let d = |n: usize| {
            if hold && n > 0 {
                Vector3::zeros()
            } else {
                Vector3::new(
                    poly_deriv(&seg[0], n, tau),
                    poly_deriv(&seg[1], n, tau),
                    poly_deriv(&seg[2], n, tau),
                )
            }
        };
        let y = |n: usize| {
            if hold && n > 0 {
                0.0
            } else {
                poly_deriv(&seg[3], n, tau)
            }
        };
        FlatOutput {
            position_m: d(0),
            velocity_m_s: d(1),
            acceleration_m_s2: d(2),
            jerk_m_s3: d(3),
            snap_m_s4: d(4),
            yaw_rad: y(0),
            yaw_rate_rad_s: y(1),
            yaw_acc_rad_s2: y(2),
        }
    }

    /// A polynomial trajectory is flown once: its duration.
    fn lap_time_s(&self) -> Option<f64> {
        Some(self.duration_s())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        // Two segments of a C⁴ spline: segment 2 is segment 1's polynomial re-expanded at τ = 1.
        let c1 = vec![0.1, -0.4, 0.3, 0.2, -0.05, 0.01, 0.002];
        // Taylor shift of c1 by 1.0: c2_k = Σ_j≥k C(j, k) c1_j.
        let c2: Vec<f64> = (0..c1.len())
            .map(|k| (k..c1.len()).map(|j| binom(j, k) * c1[j]).sum())
            .collect();
        let seg = |c: &Vec<f64>| {
            [
                c.clone(),
                c.iter().map(|x| 2.0 * x).collect(),
                c.iter().map(|x| -x).collect(),
                c.clone(),
            ]
        };
        let p = Polynomial::new(vec![0.0, 1.0, 2.5], vec![seg(&c1), seg(&c2)]).unwrap();
        let h = 1e-4;
        for &t in &[0.3, 0.999, 1.0, 1.7] {
            let f = p.flat_output(t);
            let fp = p.flat_output(t + h);
            let fm = p.flat_output(t - h);
            assert!(((fp.position_m - fm.position_m) / (2.0 * h) - f.velocity_m_s).norm() < 1e-6);
            assert!(((fp.jerk_m_s3 - fm.jerk_m_s3) / (2.0 * h) - f.snap_m_s4).norm() < 1e-5);
            assert!(
                ((fp.yaw_rate_rad_s - fm.yaw_rate_rad_s) / (2.0 * h) - f.yaw_acc_rad_s2).abs()
                    < 1e-6
            );
        }
        assert_eq!(p.lap_time_s(), Some(2.5));
    }

    fn binom(n: usize, k: usize) -> f64 {
        (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
    }

    #[test]
    fn refuses_discontinuity_and_bad_breaks() {
        let a = [vec![0.0, 1.0], vec![0.0], vec![0.0], vec![0.0]];
        let b = [vec![0.5, 1.0], vec![0.0], vec![0.0], vec![0.0]];
        assert!(matches!(
            Polynomial::new(vec![0.0, 1.0, 2.0], vec![a.clone(), b]),
            Err(SimError::Discontinuous { field: "x", .. })
        ));
        assert!(Polynomial::new(vec![0.0, 0.0], vec![a.clone()]).is_err());
        assert!(Polynomial::new(
            vec![0.0, 1.0],
            vec![[vec![f64::NAN], vec![0.0], vec![0.0], vec![0.0]]]
        )
        .is_err());
        assert!(Polynomial::new(vec![0.0, 1.0, 2.0], vec![a]).is_err());
    }

    #[test]
    fn holds_after_the_end() {
        let p = Polynomial::new(
            vec![0.0, 1.0],
            vec![[vec![1.0, 2.0], vec![3.0], vec![-1.0], vec![0.5]]],
        )
        .unwrap();
        let f = p.flat_output(5.0);
        assert_eq!(f.position_m, Vector3::new(3.0, 3.0, -1.0));
        assert_eq!(f.velocity_m_s, Vector3::zeros());
    }
}
