//! Eq. (36): analytic derivatives, lap time, and the feasibility check.
use std::f64::consts::PI;

use indi_core::{FlatOutput, Quadrotor};
use indi_sim::{
    check_feasibility, reference_state, FeasibilityLimits, Hover, Lissajous, SimError, Trajectory,
};
use nalgebra::{Matrix3, Vector3};

#[test]
fn derivatives_agree_with_central_differences_up_to_snap() {
    for (k, yr) in [(0.9, 0.0), (1.125, PI), (0.3, -1.0)] {
        let l = Lissajous::paper(k, yr).unwrap();
        let h = 1e-5;
        for i in 0..50 {
            let t = 0.37 * i as f64;
            let (a, b) = (l.flat_output(t - h), l.flat_output(t + h));
            let f = l.flat_output(t);
            let d = |p: Vector3<f64>, q: Vector3<f64>| (q - p) / (2.0 * h);
            // Measured ≤ 2.3e-10·(1 + |x|) (velocity to snap), mostly the rounding of a
            // central difference at h = 1e-5 (eps·|x|/h ≈ 1e-10); 1e-9 keeps a margin for it
            // (was 1e-6). The yaw acceleration below is measured exactly 0.
            let tol = |x: &Vector3<f64>| 1e-9 * (1.0 + x.norm());
            let chk = |name: &str, num: Vector3<f64>, ana: Vector3<f64>| {
                assert!(
                    (num - ana).norm() < tol(&ana),
                    "k {k} t {t} {name}: {num} vs {ana}"
                );
            };
            chk("velocity", d(a.position_m, b.position_m), f.velocity_m_s);
            chk(
                "acceleration",
                d(a.velocity_m_s, b.velocity_m_s),
                f.acceleration_m_s2,
            );
            chk(
                "jerk",
                d(a.acceleration_m_s2, b.acceleration_m_s2),
                f.jerk_m_s3,
            );
            chk("snap", d(a.jerk_m_s3, b.jerk_m_s3), f.snap_m_s4);
            // Measured 3.7e-10: rounding of a linear yaw (eps·|ψ|/h), 1e-9 its margin.
            assert!(((b.yaw_rad - a.yaw_rad) / (2.0 * h) - f.yaw_rate_rad_s).abs() < 1e-9);
            assert!(
                ((b.yaw_rate_rad_s - a.yaw_rate_rad_s) / (2.0 * h) - f.yaw_acc_rad_s2).abs() < 1e-9
            );
        }
    }
}

#[test]
fn lap_time_is_6_pi_over_k() {
    let l = Lissajous::paper(1.125, 0.0).unwrap();
    // Measured exactly equal; 1e-12 is a rounding margin.
    assert!((l.lap_time_s().unwrap() - 6.0 * PI / 1.125).abs() < 1e-12);
    assert_eq!(Hover::new(Vector3::zeros(), 0.0).lap_time_s(), None);
    // The accessors return what was built.
    let l = Lissajous::new(0.7, 0.3, 1.2, 0.4).unwrap();
    assert_eq!(
        (l.k(), l.yaw_rate(), l.r_xy(), l.r_z()),
        (0.7, 0.3, 1.2, 0.4)
    );
}

#[test]
fn reference_body_rates_match_the_rotation_derivative() {
    let l = Lissajous::paper(1.125, PI / 2.0).unwrap();
    let g = 9.80665;
    let h = 1e-6;
    for i in 0..40 {
        let t = 0.41 * i as f64;
        let r0 = reference_state(&l.flat_output(t), g);
        // b_z is the thrust direction.
        let a = l.flat_output(t).acceleration_m_s2 - Vector3::new(0.0, 0.0, g);
        // Measured 2.7e-16 at most (an ulp or two); 2e-15 is a rounding margin.
        assert!((r0.rotation.column(2) + a / a.norm()).norm() < 2e-15);
        let rm = reference_state(&l.flat_output(t - h), g).rotation;
        let rp = reference_state(&l.flat_output(t + h), g).rotation;
        let w: Matrix3<f64> = r0.rotation.transpose() * (rp - rm) / (2.0 * h);
        let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        assert!(
            // measured 3.5e-9 (h = 1e-6: rounding-dominated, eps/h ≈ 2e-10 per entry); was 1e-5
            (omega - r0.body_rate_rad_s).norm() < 1e-8,
            "t {t}: {omega} vs {}",
            r0.body_rate_rad_s
        );
    }
}

#[test]
fn paper_trajectory_peaks_and_feasibility() {
    let q = Quadrotor::paper_default();
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let rep = check_feasibility(
        &l,
        &q,
        9.80665,
        l.lap_time_s().unwrap(),
        &FeasibilityLimits::default(),
    )
    .unwrap();
    // reference-numbers.md: 6.5 m/s, 1.5 rad/s at k = 0.9. Its "47° tilt" is not what eq. (36)
    // gives: max atan(‖a_xy‖ / (g − a_z)) = 43.0° (checked independently by brute force).
    // Measured |differences|: 0.0196 m/s, 0.0245°, 0.057 rad/s (6.5 / 1.5 are rounded figures).
    assert!((rep.peak_speed_m_s - 6.5).abs() < 0.035, "{rep:?}");
    assert!((rep.peak_tilt_deg - 43.0).abs() < 0.045, "{rep:?}");
    assert!(
        (rep.peak_specific_thrust_m_s2 - 14.415).abs() < 0.01,
        "{rep:?}"
    );
    assert!((rep.peak_body_rate_rad_s - 1.5).abs() < 0.1, "{rep:?}");
    let l = Lissajous::paper(1.125, 0.0).unwrap();
    let rep = check_feasibility(
        &l,
        &q,
        9.80665,
        l.lap_time_s().unwrap(),
        &FeasibilityLimits::default(),
    )
    .unwrap();
    assert!((rep.peak_speed_m_s - 8.2).abs() < 0.09, "{rep:?}"); // measured 0.050
    assert!(
        (rep.peak_specific_thrust_m_s2 - 19.0).abs() < 1.0,
        "{rep:?}"
    );
}

#[test]
fn refuses_infeasible_and_broken_trajectories() {
    let q = Quadrotor::paper_default();
    let lim = FeasibilityLimits::default();
    let l = Lissajous::paper(2.0, 0.0).unwrap();
    match check_feasibility(&l, &q, 9.80665, 10.0, &lim) {
        Err(SimError::Infeasible {
            quantity,
            peak,
            limit,
            ..
        }) => {
            assert!(
                quantity.contains("specific thrust") && peak > limit,
                "{quantity} {peak} {limit}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Free fall: a = g i_z.
    struct Drop;
    impl Trajectory for Drop {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            let mut f = FlatOutput::hover(Vector3::new(0.0, 0.0, 0.5 * 9.80665 * t * t), 0.0);
            f.velocity_m_s.z = 9.80665 * t;
            f.acceleration_m_s2.z = 9.80665;
            f
        }
    }
    let e = check_feasibility(&Drop, &q, 9.80665, 1.0, &lim).unwrap_err();
    assert!(
        matches!(e, SimError::Infeasible { quantity, .. } if quantity.contains("minimum")),
        "{e}"
    );
    struct Nan;
    impl Trajectory for Nan {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            let mut f = FlatOutput::hover(Vector3::zeros(), 0.0);
            if t > 0.5 {
                f.snap_m_s4.y = f64::NAN;
            }
            f
        }
    }
    let e = check_feasibility(&Nan, &q, 9.80665, 1.0, &lim).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::NonFiniteTrajectory {
                field: "snap_m_s4",
                ..
            }
        ),
        "{e}"
    );
    struct Jump;
    impl Trajectory for Jump {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            FlatOutput::hover(Vector3::new(if t < 0.5 { 0.0 } else { 0.3 }, 0.0, 0.0), 0.0)
        }
    }
    let e = check_feasibility(&Jump, &q, 9.80665, 1.0, &lim).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::Discontinuous {
                field: "position_m",
                ..
            }
        ),
        "{e}"
    );
    // A jump in one component alone (y, at t = 0.4 s) is found, reported at its time (within
    // one check interval) with its size.
    struct JumpY;
    impl Trajectory for JumpY {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            FlatOutput::hover(Vector3::new(0.0, if t < 0.4 { 0.0 } else { 0.3 }, 0.0), 0.0)
        }
    }
    match check_feasibility(&JumpY, &q, 9.80665, 1.0, &lim).unwrap_err() {
        SimError::Discontinuous {
            field: "position_m",
            t_s,
            mismatch,
        } => {
            assert!(t_s > 0.39 && t_s < 0.41, "{t_s}");
            assert!((mismatch - 0.3).abs() < 1e-12, "{mismatch}");
        }
        e => panic!("{e}"),
    }
    // Yaw wrapping by 2π is not a discontinuity.
    struct Wrapped;
    impl Trajectory for Wrapped {
        fn flat_output(&self, t: f64) -> FlatOutput<f64> {
            let mut f = FlatOutput::hover(Vector3::zeros(), indi_sim::math::wrap_pi(3.0 * t));
            f.yaw_rate_rad_s = 3.0;
            f
        }
    }
    check_feasibility(&Wrapped, &q, 9.80665, 5.0, &lim).unwrap();
    assert!(matches!(
        check_feasibility(&l, &q, 9.80665, -1.0, &lim),
        Err(SimError::OutOfRange {
            name: "duration_s",
            ..
        })
    ));
}

/// A polynomial that ends moving: at its last break it is still the last segment (velocity
/// 1 m/s, yaw rate 0.5 rad/s), and only after it does it hold the end point at rest.
#[test]
fn a_polynomial_is_its_last_segment_at_the_end_and_holds_after_it() {
    use indi_sim::Polynomial;
    let p = Polynomial::new(
        vec![0.0, 2.0],
        vec![[vec![0.0, 1.0], vec![0.0], vec![-1.0], vec![0.0, 0.5]]],
    )
    .unwrap();
    assert_eq!(p.breaks_s(), &[0.0, 2.0]);
    let end = p.flat_output(2.0);
    assert_eq!(
        (end.position_m.x, end.velocity_m_s.x, end.yaw_rate_rad_s),
        (2.0, 1.0, 0.5)
    );
    let after = p.flat_output(2.5);
    assert_eq!(
        (
            after.position_m.x,
            after.velocity_m_s.x,
            after.yaw_rad,
            after.yaw_rate_rad_s
        ),
        (2.0, 0.0, 1.0, 0.0)
    );
}

/// A polynomial of two segments that starts at t₀ = 1 s: its duration is t_M − t₀, and each
/// time is evaluated on its own segment in the segment's local time τ. The segments differ in
/// their τ⁵ term only (continuous through snap, as `Polynomial::new` requires): x = τ⁵ on
/// [1, 2), x = (τ + 1)⁵ − τ⁵ on [2, 4], so the wrong segment gives a wrong value on either side.
#[test]
fn a_polynomial_evaluates_each_segment_in_its_local_time() {
    use indi_sim::Polynomial;
    let z = || vec![0.0];
    let p = Polynomial::new(
        vec![1.0, 2.0, 4.0],
        vec![
            [vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0], z(), z(), z()],
            [vec![1.0, 5.0, 10.0, 10.0, 5.0, 0.0], z(), z(), z()],
        ],
    )
    .unwrap();
    assert_eq!(p.duration_s(), 3.0);
    assert_eq!(p.coefficients().len(), 2);
    assert_eq!(p.coefficients()[1][0], vec![1.0, 5.0, 10.0, 10.0, 5.0, 0.0]);
    for t in [1.0, 1.5, 1.99, 2.0, 2.5, 3.0, 4.0] {
        let f = p.flat_output(t);
        let (x, v) = if t < 2.0 {
            ((t - 1.0f64).powi(5), 5.0 * (t - 1.0f64).powi(4))
        } else {
            let tau = t - 2.0;
            (
                (tau + 1.0f64).powi(5) - tau.powi(5),
                5.0 * ((tau + 1.0f64).powi(4) - tau.powi(4)),
            )
        };
        assert!(
            (f.position_m.x - x).abs() < 1e-12 && (f.velocity_m_s.x - v).abs() < 1e-12,
            "t = {t}: {} {} (want {x} {v})",
            f.position_m.x,
            f.velocity_m_s.x
        );
    }
}

/// A boxed or borrowed trajectory is the trajectory: its flat output and lap time pass through.
#[test]
fn a_boxed_trajectory_passes_everything_through() {
    let l = Lissajous::paper(0.9, 0.5).unwrap();
    let b: Box<dyn Trajectory> = Box::new(l);
    assert_eq!(b.lap_time_s(), l.lap_time_s());
    assert_eq!(b.flat_output(1.3), l.flat_output(1.3));
    // So is a borrowed one (`impl Trajectory for &T`, taken by generic code).
    fn through<Tr: Trajectory>(t: Tr) -> (Option<f64>, FlatOutput<f64>) {
        (t.lap_time_s(), t.flat_output(1.3))
    }
    let borrowed: &Lissajous = &l;
    assert_eq!(through(borrowed), (l.lap_time_s(), l.flat_output(1.3)));
    assert!(l.lap_time_s().is_some());
}

/// The start on the reference under the Euler law: its Ω̇_ref (one-sided differences of step
/// 10⁻⁴ s) is the derivative of the reference body rate, checked by central differences of step
/// 10⁻³ s at t = 1.3 s on eq. (36) (k = 0.9, ψ̇ = π), to 10⁻³ of its size.
#[test]
fn the_euler_start_state_has_the_reference_angular_acceleration() {
    use indi_core::AttitudeLaw;
    use indi_sim::{reference_state, state_on_reference, Perturbation, PlantParams};
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let l = Lissajous::paper(0.9, PI).unwrap();
    let (g, t, h) = (9.80665, 1.3, 1e-3);
    let (_, w_dot) =
        state_on_reference(&l, t, &p, g, nalgebra::Vector4::zeros(), AttitudeLaw::Euler);
    let rate = |s: f64| reference_state(&l.flat_output(s), g).body_rate_rad_s;
    let want = (rate(t + h) - rate(t - h)) / (2.0 * h);
    assert!(
        (w_dot - want).norm() < 1e-3 * want.norm(),
        "{w_dot} vs {want}"
    );
    // Its motors give the reference wrench through G1: the thrust m ‖a − g i_z‖ (Σ k_τ,i ω_i²)
    // and the moment J Ω̇ + Ω × JΩ of its own rate and angular acceleration (both laws).
    for law in [AttitudeLaw::Euler, AttitudeLaw::Quaternion] {
        let (s, w_dot) = state_on_reference(&l, t, &p, g, nalgebra::Vector4::zeros(), law);
        let wrench = p.g1_true() * s.motor_speed_rad_s.map(|w| w * w);
        let (j, om) = (p.inertia_kg_m2, s.body_rate_rad_s);
        let mu = j * w_dot + om.cross(&(j * om));
        let got = Vector3::new(wrench[0], wrench[1], wrench[2]);
        assert!(
            om.norm() > 1.0 && (got - mu).norm() < 1e-9 * mu.norm().max(1e-3),
            "{law:?}: {got} vs {mu}"
        );
        let thrust: f64 = (0..4)
            .map(|i| p.k_tau_n_s2_rad2[i] * s.motor_speed_rad_s[i].powi(2))
            .sum();
        let want = p.mass_kg * reference_state(&l.flat_output(t), g).specific_thrust_m_s2;
        assert!(
            (thrust / want - 1.0).abs() < 1e-9,
            "{law:?}: {thrust} vs {want}"
        );
    }
}
