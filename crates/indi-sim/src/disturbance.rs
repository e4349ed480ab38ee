//! Scheduled external disturbances: steps of inertial force and body moment over time
//! windows (a rope pulling the vehicle, a hit), part of f_ext / μ_ext in eqs. (2), (4).
use nalgebra::Vector3;

use crate::error::{finite, finite_all, SimError};

/// A force/moment step active for `t_start_s ≤ t < t_end_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disturbance {
    /// Start \[s\].
    pub t_start_s: f64,
    /// End \[s\] (exclusive).
    pub t_end_s: f64,
    /// Force in the inertial frame (z down) \[N\].
    pub force_inertial_n: Vector3<f64>,
    /// Moment in body axes \[N·m\].
    pub moment_body_nm: Vector3<f64>,
}

impl Disturbance {
    /// A rope pull: a constant inertial force, no moment.
    pub fn rope_pull(t_start_s: f64, t_end_s: f64, force_inertial_n: Vector3<f64>) -> Self {
        Disturbance {
            t_start_s,
            t_end_s,
            force_inertial_n,
            moment_body_nm: Vector3::zeros(),
        }
    }

    /// Finite values and `t_start_s ≤ t_end_s`.
    pub fn validate(&self) -> Result<(), SimError> {
        finite("disturbance.t_start_s", self.t_start_s)?;
        finite("disturbance.t_end_s", self.t_end_s)?;
        if self.t_end_s < self.t_start_s {
            return Err(SimError::InvalidArgument {
                name: "disturbance.t_end_s",
                value: self.t_end_s,
            });
        }
        finite_all(
            "disturbance.force_inertial_n",
            self.force_inertial_n.as_slice(),
        )?;
        finite_all("disturbance.moment_body_nm", self.moment_body_nm.as_slice())
    }

    /// `true` if active at `t_s`.
    #[inline]
    pub fn active(&self, t_s: f64) -> bool {
        t_s >= self.t_start_s && t_s < self.t_end_s
    }
}

/// Sum of the active disturbances at `t_s`: (inertial force \[N\], body moment \[N·m\]).
#[inline]
pub fn total_at(list: &[Disturbance], t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let mut f = Vector3::zeros();
    let mut m = Vector3::zeros();
    for d in list.iter().filter(|d| d.active(t_s)) {
        f += d.force_inertial_n;
        m += d.moment_body_nm;
    }
    (f, m)
}
