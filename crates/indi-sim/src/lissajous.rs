//! The paper's evaluation trajectory, eq. (36):
//!
//! ```text
//! x = r_xy (sin kt + cos kt − cos 2kt)
//! y = r_xy (cos kt − cos 2kt + cos(2kt/3) − 1)
//! z = r_z  (cos 2kt + sin kt − 1)                     (z down)
//! ψ = ψ̇_ref t
//! ```
//!
//! with analytic derivatives up to snap (`dⁿ/dtⁿ sin(ωt) = ωⁿ sin(ωt + nπ/2)`, evaluated
//! exactly by cycling sin/cos signs), ψ̇ = ψ̇_ref, ψ̈ = 0. One positional lap is the common
//! period of kt, 2kt and 2kt/3: 6π/k s. Paper values: r_xy = 1.5 m, r_z = 0.5 m, k = 1.125 or
//! 0.9 rad/s, ψ̇_ref = 0, π/2, π rad/s.
use core::f64::consts::PI;

use indi_core::FlatOutput;
use nalgebra::Vector3;

use crate::error::{finite, non_negative, positive, SimError};
use crate::trajectory::Trajectory;

/// Eq. (36) with validated parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lissajous {
    k: f64,
    yaw_rate: f64,
    r_xy: f64,
    r_z: f64,
}

/// `dⁿ/dtⁿ [sin(ωt), cos(ωt)]` at t for n = 0..=4.
fn sin_cos_derivs(w: f64, t: f64) -> [[f64; 2]; 5] {
    let (s, c) = (w * t).sin_cos();
    let mut out = [[0.0; 2]; 5];
    let mut wn = 1.0;
    for (n, o) in out.iter_mut().enumerate() {
        // sin(θ + nπ/2) = s, c, −s, −c; cos(θ + nπ/2) = c, −s, −c, s.
        let (sn, cn) = match n % 4 {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        };
        *o = [wn * sn, wn * cn];
        wn *= w;
    }
    out
}

impl Lissajous {
    /// Eq. (36) with k \[rad/s\] > 0, yaw rate ψ̇_ref \[rad/s\], radii r_xy, r_z \[m\] ≥ 0; every
    /// value finite.
    pub fn new(k: f64, yaw_rate_rad_s: f64, r_xy_m: f64, r_z_m: f64) -> Result<Self, SimError> {
        Ok(Lissajous {
            k: positive("k", k)?,
            yaw_rate: finite("yaw_rate", yaw_rate_rad_s)?,
            r_xy: non_negative("r_xy", r_xy_m)?,
            r_z: non_negative("r_z", r_z_m)?,
        })
    }

    /// The paper's radii r_xy = 1.5 m, r_z = 0.5 m.
    pub fn paper(k: f64, yaw_rate_rad_s: f64) -> Result<Self, SimError> {
        Self::new(k, yaw_rate_rad_s, 1.5, 0.5)
    }

    /// k \[rad/s\].
    pub fn k(&self) -> f64 {
        self.k
    }
    /// ψ̇_ref \[rad/s\].
    pub fn yaw_rate(&self) -> f64 {
        self.yaw_rate
    }
    /// r_xy \[m\].
    pub fn r_xy(&self) -> f64 {
        self.r_xy
    }
    /// r_z \[m\].
    pub fn r_z(&self) -> f64 {
        self.r_z
    }

    /// The n-th derivative (n = 0..=4) of the position at t.
    fn position_deriv(
        &self,
        d1: &[[f64; 2]; 5],
        d2: &[[f64; 2]; 5],
        d23: &[[f64; 2]; 5],
        n: usize,
    ) -> Vector3<f64> {
        let (s1, c1) = (d1[n][0], d1[n][1]);
        let c2 = d2[n][1];
        let c23 = d23[n][1];
        let konst = if n == 0 { 1.0 } else { 0.0 };
        Vector3::new(
            self.r_xy * (s1 + c1 - c2),
            self.r_xy * (c1 - c2 + c23 - konst),
            self.r_z * (c2 + s1 - konst),
        )
    }
}

impl Trajectory for Lissajous {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        let d1 = sin_cos_derivs(self.k, t_s);
        let d2 = sin_cos_derivs(2.0 * self.k, t_s);
        let d23 = sin_cos_derivs(2.0 * self.k / 3.0, t_s);
        FlatOutput {
            position_m: self.position_deriv(&d1, &d2, &d23, 0),
            velocity_m_s: self.position_deriv(&d1, &d2, &d23, 1),
            acceleration_m_s2: self.position_deriv(&d1, &d2, &d23, 2),
            jerk_m_s3: self.position_deriv(&d1, &d2, &d23, 3),
            snap_m_s4: self.position_deriv(&d1, &d2, &d23, 4),
            yaw_rad: self.yaw_rate * t_s,
            yaw_rate_rad_s: self.yaw_rate,
            yaw_acc_rad_s2: 0.0,
        }
    }

    /// 6π/k.
    fn lap_time_s(&self) -> Option<f64> {
        Some(6.0 * PI / self.k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_at_origin_and_is_periodic() {
        let l = Lissajous::paper(0.9, 0.0).unwrap();
        let f0 = l.flat_output(0.0);
        assert!(f0.position_m.norm() < 1e-15);
        let f1 = l.flat_output(l.lap_time_s().unwrap());
        assert!((f1.position_m - f0.position_m).norm() < 1e-12);
        assert!((f1.snap_m_s4 - f0.snap_m_s4).norm() < 1e-10);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(matches!(
            Lissajous::paper(0.0, 0.0),
            Err(SimError::OutOfRange { name: "k", .. })
        ));
        assert!(Lissajous::paper(f64::NAN, 0.0).is_err());
        assert!(Lissajous::paper(f64::INFINITY, 0.0).is_err());
        assert!(Lissajous::paper(1.0, f64::NAN).is_err());
        assert!(matches!(
            Lissajous::new(1.0, 0.0, -1.0, 0.5),
            Err(SimError::InvalidArgument { name: "r_xy", .. })
        ));
        assert!(Lissajous::new(1.0, 0.0, 1.0, f64::INFINITY).is_err());
    }
}
