//! Each refusal of the pre-flight check on its own: a reference built to break exactly one limit
//! is refused naming that limit, with its peak above (or minimum below) the limit, and passes
//! when that limit is lifted.
use indi_core::{FlatOutput, Quadrotor};
use indi_sim::{check_feasibility, FeasibilityLimits, SimError, Trajectory};
use nalgebra::Vector3;

const G: f64 = 9.80665;

/// x(t) = a t²/2 (constant acceleration `a`, z down) with yaw ψ̇ t.
struct ConstantAccel {
    a: Vector3<f64>,
    yaw_rate: f64,
}
impl Trajectory for ConstantAccel {
    fn flat_output(&self, t: f64) -> FlatOutput<f64> {
        let mut f = FlatOutput::hover(self.a * (0.5 * t * t), self.yaw_rate * t);
        f.velocity_m_s = self.a * t;
        f.acceleration_m_s2 = self.a;
        f.yaw_rate_rad_s = self.yaw_rate;
        f
    }
}

/// x(t) = A sin(ω t) along i_x: a fast small shake (large angular acceleration, little thrust).
struct Shake {
    amp_m: f64,
    w: f64,
}
impl Trajectory for Shake {
    fn flat_output(&self, t: f64) -> FlatOutput<f64> {
        let d = |n: i32| {
            let p = self.w * t + n as f64 * std::f64::consts::FRAC_PI_2;
            Vector3::new(self.amp_m * self.w.powi(n) * p.sin(), 0.0, 0.0)
        };
        let mut f = FlatOutput::hover(d(0), 0.0);
        f.velocity_m_s = d(1);
        f.acceleration_m_s2 = d(2);
        f.jerk_m_s3 = d(3);
        f.snap_m_s4 = d(4);
        f
    }
}

fn refusal(traj: &dyn Trajectory, lim: &FeasibilityLimits) -> (&'static str, f64, f64) {
    match check_feasibility(traj, &Quadrotor::paper_default(), G, 1.0, lim) {
        Err(SimError::Infeasible {
            quantity,
            peak,
            limit,
            ..
        }) => (quantity, peak, limit),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

fn accepted(traj: &dyn Trajectory, lim: &FeasibilityLimits) -> bool {
    check_feasibility(traj, &Quadrotor::paper_default(), G, 1.0, lim).is_ok()
}

#[test]
fn tilt_is_refused_only_with_the_tilt_limit() {
    // Sideways 15 m/s² while accelerating down at 8 m/s²: tilt 83°, thrust 15.1 m/s².
    let t = ConstantAccel {
        a: Vector3::new(15.0, 0.0, 8.0),
        yaw_rate: 0.0,
    };
    let lim = FeasibilityLimits::default();
    let (q, peak, limit) = refusal(&t, &lim);
    assert!(
        // measured 83.132° (atan(15 / (g − 8)) exactly); was within 0.2° of 83.1
        q.starts_with("tilt") && peak > limit && (peak - 83.132).abs() < 1e-3,
        "{q} {peak} {limit}"
    );
    assert!(accepted(
        &t,
        &FeasibilityLimits {
            limit_tilt: false,
            ..lim
        }
    ));
    assert!(accepted(
        &t,
        &FeasibilityLimits {
            max_tilt_deg: 85.0,
            ..lim
        }
    ));
}

#[test]
fn body_rate_is_refused() {
    // Hover yawing at 30 rad/s: ‖Ω‖ = 30 > 25 rad/s, nothing else near a limit.
    let t = ConstantAccel {
        a: Vector3::zeros(),
        yaw_rate: 30.0,
    };
    let lim = FeasibilityLimits::default();
    let (q, peak, limit) = refusal(&t, &lim);
    assert!(
        // measured exactly 30; 1e-12 is a rounding margin (was 1e-6)
        q.starts_with("body rate") && (peak - 30.0).abs() < 1e-12 && limit == 25.0,
        "{q} {peak}"
    );
    assert!(accepted(
        &t,
        &FeasibilityLimits {
            max_body_rate_rad_s: 31.0,
            ..lim
        }
    ));
    // The same without the tilt limit (the chart-free rate estimate).
    let (q, ..) = refusal(
        &t,
        &FeasibilityLimits {
            limit_tilt: false,
            ..lim
        },
    );
    assert!(q.starts_with("body rate"), "{q}");
}

#[test]
fn moment_is_refused() {
    // 1 cm at 25 rad/s: 6.3 m/s² of shake, body rate ≈ 10 rad/s, angular acceleration ≈ 400 rad/s².
    let t = Shake {
        amp_m: 0.01,
        w: 25.0,
    };
    let lim = FeasibilityLimits::default();
    let (q, peak, limit) = refusal(&t, &lim);
    assert!(
        q.starts_with("roll/pitch moment") && peak > limit,
        "{q} {peak} {limit}"
    );
    assert!(accepted(
        &t,
        &FeasibilityLimits {
            moment_fraction: peak * 1.01,
            ..lim
        }
    ));
    let (q, ..) = refusal(
        &t,
        &FeasibilityLimits {
            limit_tilt: false,
            ..lim
        },
    );
    assert!(q.starts_with("roll/pitch moment"), "{q}");
    // A gentler shake passes.
    assert!(accepted(
        &Shake {
            amp_m: 0.01,
            w: 8.0
        },
        &lim
    ));
}

/// The chart-free checks 6–7 (`limit_tilt = false`) against the Euler-angle ones on Table II
/// references, where both apply (tilt below 30°): the body-rate estimate √(‖ḃ_z‖² + ψ̇²) and the
/// worst-direction moment bound must track the exact central-difference values. Measured: rate
/// 0.80 / 0.99 / 0.95 and moment usage 1.054 / 1.032 / 0.977 of the Euler-angle values for
/// (k, ψ̇) = (0.9, π), (1.125, 0), (0.9, 1.5); bounds [0.75, 1.05] and [0.9, 1.1] (the rate
/// estimate takes the body yaw rate as ψ̇, which at ψ̇ = π misses 20 %).
#[test]
fn chart_free_rates_and_moments_track_the_euler_angle_checks() {
    use indi_sim::Lissajous;
    let q = Quadrotor::paper_default();
    for (k, yaw_rate) in [(0.9, std::f64::consts::PI), (1.125, 0.0), (0.9, 1.5)] {
        let l = Lissajous::paper(k, yaw_rate).unwrap();
        let lim = FeasibilityLimits::default();
        let lap = 6.0 * std::f64::consts::PI / k;
        let euler = check_feasibility(&l, &q, 9.80665, lap, &lim).unwrap();
        let free = FeasibilityLimits {
            limit_tilt: false,
            ..lim
        };
        let chart_free = check_feasibility(&l, &q, 9.80665, lap, &free).unwrap();
        let rate = chart_free.peak_body_rate_rad_s / euler.peak_body_rate_rad_s;
        let usage = chart_free.peak_moment_usage / euler.peak_moment_usage;
        assert!(
            (0.75..=1.05).contains(&rate),
            "k {k}, ψ̇ {yaw_rate}: rate ratio {rate}"
        );
        assert!(
            (0.9..=1.1).contains(&usage),
            "k {k}, ψ̇ {yaw_rate}: usage ratio {usage}"
        );
    }
    // An inertia off the body axes (products of inertia 10 % of J_x) takes the eigenvalue bound
    // ½(λ_max − λ_min)‖Ω‖² of the gyroscopic moment, more conservative: measured 1.30 of the
    // Euler-angle usage at (0.9, π); bounds [1.0, 1.6].
    let mut p = *q.params();
    let jxy = 0.1 * p.inertia_kg_m2[(0, 0)];
    p.inertia_kg_m2[(0, 1)] = jxy;
    p.inertia_kg_m2[(1, 0)] = jxy;
    let tilted = Quadrotor::new(p).unwrap();
    let l = Lissajous::paper(0.9, std::f64::consts::PI).unwrap();
    let lap = 6.0 * std::f64::consts::PI / 0.9;
    let lim = FeasibilityLimits::default();
    let euler = check_feasibility(&l, &tilted, 9.80665, lap, &lim).unwrap();
    let free = FeasibilityLimits {
        limit_tilt: false,
        ..lim
    };
    let usage = check_feasibility(&l, &tilted, 9.80665, lap, &free)
        .unwrap()
        .peak_moment_usage
        / euler.peak_moment_usage;
    assert!(
        (1.0..=1.6).contains(&usage),
        "off-axis inertia: usage ratio {usage}"
    );
}
