//! Reference trajectories: anything that gives the flat outputs σ_ref = \[x, ψ\] with their
//! derivatives (eq. (8)) at a time.
use indi_core::FlatOutput;
use nalgebra::Vector3;

/// A reference trajectory in flat outputs.
pub trait Trajectory {
    /// Position (z down) with derivatives up to snap, yaw with derivatives up to yaw
    /// acceleration, at `t_s` seconds from the start.
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64>;

    /// Duration of one lap for periodic trajectories (the default simulated duration).
    fn lap_time_s(&self) -> Option<f64> {
        None
    }
}

/// Hover at a fixed position and yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hover {
    /// Position, inertial (z down) \[m\].
    pub position_m: Vector3<f64>,
    /// Yaw ψ \[rad\].
    pub yaw_rad: f64,
}

impl Hover {
    /// Hover at `position_m` with yaw `yaw_rad`.
    pub fn new(position_m: Vector3<f64>, yaw_rad: f64) -> Self {
        Hover {
            position_m,
            yaw_rad,
        }
    }
}

impl Trajectory for Hover {
    fn flat_output(&self, _t_s: f64) -> FlatOutput<f64> {
        FlatOutput::hover(self.position_m, self.yaw_rad)
    }
}

impl<T: Trajectory + ?Sized> Trajectory for &T {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        (**self).flat_output(t_s)
    }
    fn lap_time_s(&self) -> Option<f64> {
        (**self).lap_time_s()
    }
}

impl<T: Trajectory + ?Sized> Trajectory for Box<T> {
    fn flat_output(&self, t_s: f64) -> FlatOutput<f64> {
        (**self).flat_output(t_s)
    }
    fn lap_time_s(&self) -> Option<f64> {
        (**self).lap_time_s()
    }
}
