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

/// The refusal of `traj`: (quantity, peak, limit, time of the peak).
fn refusal_at(traj: &dyn Trajectory, lim: &FeasibilityLimits) -> (&'static str, f64, f64, f64) {
    match check_feasibility(traj, &Quadrotor::paper_default(), G, 1.0, lim) {
        Err(SimError::Infeasible {
            quantity,
            peak,
            limit,
            t_s,
        }) => (quantity, peak, limit, t_s),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

/// The refusal of a [`ConstantAccel`], which reaches its peak at every sample: it must name
/// the first, t = 0. Returns (quantity, peak, limit).
fn refusal(traj: &ConstantAccel, lim: &FeasibilityLimits) -> (&'static str, f64, f64) {
    let (q, peak, limit, t_s) = refusal_at(traj, lim);
    assert!(
        t_s == 0.0,
        "{q}: refused at t = {t_s}, its first sample is t = 0"
    );
    (q, peak, limit)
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
fn specific_thrust_is_refused() {
    // Climbing at 25 m/s²: ‖a − g i_z‖ = 34.8 m/s², above 90 % of the 4 k_τ ω_max² / m available.
    let t = ConstantAccel {
        a: Vector3::new(0.0, 0.0, -25.0),
        yaw_rate: 0.0,
    };
    let lim = FeasibilityLimits::default();
    let (q, peak, limit) = refusal(&t, &lim);
    assert!(
        q.starts_with("specific thrust") && (peak - (25.0 + G)).abs() < 1e-9 && peak > limit,
        "{q} {peak} {limit}"
    );
}

#[test]
fn near_free_fall_is_refused() {
    // Falling at g − 0.5 m/s²: ‖a − g i_z‖ = 0.5 m/s², below the minimum specific thrust.
    let t = ConstantAccel {
        a: Vector3::new(0.0, 0.0, G - 0.5),
        yaw_rate: 0.0,
    };
    let lim = FeasibilityLimits::default();
    let (q, peak, limit) = refusal(&t, &lim);
    assert!(
        q.starts_with("minimum specific thrust") && (peak - 0.5).abs() < 1e-9 && peak < limit,
        "{q} {peak} {limit}"
    );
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
    let (q, peak, limit, _) = refusal_at(&t, &lim);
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
    let (q, ..) = refusal_at(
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

/// The continuity check's tolerance scales with the derivative (½ h max‖ẋ‖, the trapezoid's
/// error bound): a reference moving at 2 m/s with a 2 cm step in its position at t = 0.4 s (along
/// x, then along z) is refused at that step with the step's size, and the same reference
/// without the step passes.
#[test]
fn a_small_step_in_a_moving_reference_is_found() {
    struct Moving {
        step_m: Vector3<f64>,
    }
    impl Trajectory for Moving {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            let v = Vector3::new(2.0, 0.0, 0.0);
            let p = v * t
                + if t < 0.4 {
                    Vector3::zeros()
                } else {
                    self.step_m
                };
            let mut f = FlatOutput::hover(p, 0.0);
            f.velocity_m_s = v;
            f
        }
    }
    let q = Quadrotor::paper_default();
    let lim = FeasibilityLimits::default();
    let none = Moving {
        step_m: Vector3::zeros(),
    };
    check_feasibility(&none, &q, G, 1.0, &lim).unwrap();
    for step in [Vector3::new(0.02, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.02)] {
        match check_feasibility(&Moving { step_m: step }, &q, G, 1.0, &lim) {
            Err(SimError::Discontinuous {
                field: "position_m",
                t_s,
                mismatch,
            }) => {
                assert!(t_s > 0.39 && t_s < 0.41, "{t_s}");
                assert!((mismatch - 0.02).abs() < 1e-9, "{step}: {mismatch}");
            }
            other => panic!("expected the step {step} to be found, got {other:?}"),
        }
    }
}

/// The limits' documented ranges are closed where they say ≤: a thrust fraction of exactly 1 is
/// accepted, one just above it refused by name.
#[test]
fn a_thrust_fraction_of_one_is_accepted_and_above_it_refused() {
    let at = FeasibilityLimits {
        thrust_fraction: 1.0,
        ..FeasibilityLimits::default()
    };
    at.validate().unwrap();
    let above = FeasibilityLimits {
        thrust_fraction: 1.0 + 1e-12,
        ..at
    };
    assert!(matches!(
        above.validate(),
        Err(SimError::InvalidArgument {
            name: "feasibility.thrust_fraction",
            ..
        })
    ));
}

/// Out-of-range limits and durations are refused by name: a tilt limit above 180°, and a
/// duration whose samples would exceed 10⁸ (refused before anything is sampled).
#[test]
fn a_tilt_limit_above_180_degrees_and_an_endless_duration_are_refused() {
    let lim = FeasibilityLimits {
        max_tilt_deg: 200.0,
        ..FeasibilityLimits::default()
    };
    assert!(matches!(
        lim.validate(),
        Err(SimError::InvalidArgument {
            name: "feasibility.max_tilt_deg",
            ..
        })
    ));
    FeasibilityLimits {
        max_tilt_deg: 180.0,
        ..lim
    }
    .validate()
    .unwrap();
    let hover = ConstantAccel {
        a: Vector3::zeros(),
        yaw_rate: 0.0,
    };
    let q = Quadrotor::paper_default();
    let lim = FeasibilityLimits::default();
    assert!(matches!(
        check_feasibility(&hover, &q, G, 1e9, &lim),
        Err(SimError::InvalidArgument {
            name: "duration_s",
            ..
        })
    ));
}

/// The report's available specific thrust is 4 k_τ ω_max² / m.
#[test]
fn the_report_gives_the_available_specific_thrust() {
    let q = Quadrotor::paper_default();
    let hover = ConstantAccel {
        a: Vector3::zeros(),
        yaw_rate: 0.0,
    };
    let r = check_feasibility(&hover, &q, G, 1.0, &FeasibilityLimits::default()).unwrap();
    let p = q.params();
    let want = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s * p.omega_max_rad_s / p.mass_kg;
    assert!((r.max_available_specific_thrust_m_s2 / want - 1.0).abs() < 1e-12);
    assert!((r.peak_specific_thrust_m_s2 - G).abs() < 1e-9);
}

/// A circle flown with the heading along it (x = r(cos ωt, sin ωt), ψ = ωt): the thrust axis
/// cones about the vertical at ω, and the body rates are constant. The chart-free estimate
/// of the roll/pitch moment (check 7 without the tilt limit) stays an upper bound of the
/// Euler-angle check's exact moment, conservative here because its two parts (J_max ‖Ω̇‖ and the
/// gyroscopic bound) add in magnitude: measured 2.58 times it, bounds [1, 5.2] (2×; the
/// estimate's Ω̇ with the sign of its ḃ_z ψ̇ term flipped reads 6.25).
#[test]
fn chart_free_moments_track_the_euler_angle_checks_on_a_coning_circle() {
    struct Circle {
        r: f64,
        w: f64,
    }
    impl Trajectory for Circle {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            let (r, w) = (self.r, self.w);
            let d = |n: i32| {
                let p = w * t + n as f64 * std::f64::consts::FRAC_PI_2;
                Vector3::new(r * w.powi(n) * p.cos(), r * w.powi(n) * p.sin(), 0.0)
            };
            let mut f = FlatOutput::hover(d(0), w * t);
            f.velocity_m_s = d(1);
            f.acceleration_m_s2 = d(2);
            f.jerk_m_s3 = d(3);
            f.snap_m_s4 = d(4);
            f.yaw_rate_rad_s = w;
            f
        }
    }
    let q = Quadrotor::paper_default();
    let c = Circle { r: 1.0, w: 3.0 };
    let lim = FeasibilityLimits::default();
    let euler = check_feasibility(&c, &q, G, 2.0, &lim).unwrap();
    let free = FeasibilityLimits {
        limit_tilt: false,
        ..lim
    };
    let chart_free = check_feasibility(&c, &q, G, 2.0, &free).unwrap();
    let usage = chart_free.peak_moment_usage / euler.peak_moment_usage;
    assert!((1.0..=5.2).contains(&usage), "{usage}");
}
