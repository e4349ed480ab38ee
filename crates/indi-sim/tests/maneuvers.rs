//! The maneuvers: analytic derivatives against finite differences, hover at both ends,
//! thrust above free fall, the shapes they promise, parameter errors and the pre-flight check
//! with and without the tilt limit.
use indi_core::{FlatOutput, Quadrotor};
use indi_sim::{
    check_feasibility, thrust_axis, FeasibilityLimits, FlipAxis, Maneuver, ManeuverKind,
    ManeuverParams, SimError, Trajectory,
};
use nalgebra::Vector3;

const G: f64 = 9.80665;

const KINDS: [ManeuverKind; 5] = [
    ManeuverKind::Loop,
    ManeuverKind::BarrelRoll,
    ManeuverKind::SplitS,
    ManeuverKind::Flip(FlipAxis::Pitch),
    ManeuverKind::Flip(FlipAxis::Roll),
];

/// A maneuver off the origin and heading, so that no component is trivially zero.
fn turned(kind: ManeuverKind) -> Maneuver {
    let mut p = ManeuverParams::default_for(kind);
    p.heading_rad = 0.7;
    p.start_m = Vector3::new(1.0, -2.0, -1.5);
    Maneuver::new(kind, p).unwrap()
}

fn derivs(f: &FlatOutput<f64>) -> [Vector3<f64>; 5] {
    [
        f.position_m,
        f.velocity_m_s,
        f.acceleration_m_s2,
        f.jerk_m_s3,
        f.snap_m_s4,
    ]
}

fn samples(m: &Maneuver, n: usize) -> impl Iterator<Item = f64> + '_ {
    let t_end = m.duration_s();
    (0..=n).map(move |k| t_end * k as f64 / n as f64)
}

#[test]
fn derivatives_match_central_differences() {
    let h = 1e-4;
    for kind in KINDS {
        let m = turned(kind);
        // Largest magnitude of each derivative: the scale of the tolerance.
        let mut scale = [0.0f64; 5];
        for t in samples(&m, 400) {
            for (s, d) in scale.iter_mut().zip(derivs(&m.flat_output(t))) {
                *s = s.max(d.norm());
            }
        }
        // Includes both ends and the ramp junctions.
        let te = m.params().entry_s;
        let td = m.duration_s() - m.params().exit_s;
        let extra = [0.0, te, td, m.duration_s(), -0.05, m.duration_s() + 0.05];
        for t in samples(&m, 97).chain(extra) {
            let (p, c, q) = (
                derivs(&m.flat_output(t + h)),
                derivs(&m.flat_output(t)),
                derivs(&m.flat_output(t - h)),
            );
            for n in 0..4 {
                let fd = (p[n] - q[n]) / (2.0 * h);
                let err = (fd - c[n + 1]).norm();
                assert!(
                    err < 1e-5 * scale[n + 1],
                    "{kind:?} t = {t}: order {} error {err:.3e}, scale {:.3e}",
                    n + 1,
                    scale[n + 1]
                );
            }
        }
    }
}

#[test]
fn starts_and_ends_at_rest_in_hover() {
    for kind in KINDS {
        let m = turned(kind);
        for t in [0.0, -1.0, m.duration_s(), m.duration_s() + 1.0] {
            let f = m.flat_output(t);
            for d in &derivs(&f)[1..] {
                // Measured ≤ 3.9e-11 (closed-form rounding); 1e-10 is its margin.
                assert!(d.norm() < 1e-10, "{kind:?} at t = {t}: {d:?}");
            }
            assert_eq!(f.yaw_rad, 0.7);
            assert_eq!((f.yaw_rate_rad_s, f.yaw_acc_rad_s2), (0.0, 0.0));
        }
        assert!((m.flat_output(0.0).position_m - m.params().start_m).norm() < 1e-12);
    }
}

/// Peak speed, peak tilt, specific thrust range and peak ‖ḃ_z‖ of a maneuver.
fn envelope(m: &Maneuver) -> (f64, f64, f64, f64, f64) {
    let (mut v, mut tilt, mut lo, mut hi, mut w) = (0.0f64, 0.0f64, f64::INFINITY, 0.0f64, 0.0f64);
    for t in samples(m, 4000) {
        let f = m.flat_output(t);
        let a = thrust_axis(&f, G);
        v = v.max(f.velocity_m_s.norm());
        tilt = tilt.max(a.b_z.z.clamp(-1.0, 1.0).acos().to_degrees());
        lo = lo.min(a.specific_thrust_m_s2);
        hi = hi.max(a.specific_thrust_m_s2);
        w = w.max(a.b_z_rate.norm());
    }
    (v, tilt, lo, hi, w)
}

#[test]
fn defaults_go_inverted_fast_with_thrust_to_spare() {
    let q = Quadrotor::<f64>::paper_default();
    let p = q.params();
    let max_thrust = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s.powi(2) / p.mass_kg;
    for kind in KINDS {
        let (v, tilt, lo, hi, w) = envelope(&Maneuver::default_for(kind));
        println!(
            "{kind:?}: peak speed {v:.2} m/s, tilt {tilt:.1} deg, ‖a − g i_z‖ {lo:.2}..{hi:.2} m/s², ‖ḃ_z‖ {w:.2} rad/s"
        );
        assert!(tilt > 179.0, "{kind:?} reaches only {tilt} deg");
        // Measured: tilt 180°, minimum specific thrust 9.13 m/s² (split-S; 9.81 the others).
        assert!(lo > 6.0, "{kind:?}: minimum specific thrust {lo}");
        assert!(
            hi < 0.85 * max_thrust,
            "{kind:?}: peak specific thrust {hi}"
        );
        if !matches!(kind, ManeuverKind::Flip(_)) {
            assert!(v >= 4.5, "{kind:?}: peak speed {v}"); // measured ≥ 5.85; the 4.5 m/s
        }
    }
}

#[test]
fn split_s_ends_lower_flying_back() {
    let m = turned(ManeuverKind::SplitS);
    let p = *m.params();
    let heading = Vector3::new(p.heading_rad.cos(), p.heading_rad.sin(), 0.0);
    let end = m.flat_output(m.duration_s()).position_m;
    // z down: lower means larger z, by exactly the drop.
    assert!((end.z - p.start_m.z - p.drop_m).abs() < 1e-14); // measured 5.6e-17; rounding margin
                                                             // Flying forward at the start of the cruise, backward at the start of the exit ramp.
    let v_in = m.flat_output(p.entry_s).velocity_m_s;
    assert!(v_in.dot(&heading) > 0.9 * p.forward_speed_m_s);
    // Arrives flying backward along the heading.
    let v_out = m.flat_output(m.duration_s() - 0.05).velocity_m_s;
    assert!(v_out.normalize().dot(&heading) < -0.99, "{v_out:?}");
    // Inverted (b_z up) at the top: φ = π is half-way (equal ramps).
    let top = m.flat_output(0.5 * m.duration_s());
    assert!(thrust_axis(&top, G).b_z.z < -0.99);
}

#[test]
fn loop_returns_to_its_start_and_inverts_at_the_top() {
    let m = turned(ManeuverKind::Loop);
    let end = m.flat_output(m.duration_s()).position_m;
    assert!((end - m.params().start_m).norm() < 2e-14); // measured 9.0e-15
                                                        // Top of the loop: 2r above the start, b_z pointing up.
    let (mut best, mut t_top) = (0.0, 0.0);
    for t in samples(&m, 2000) {
        let h = m.params().start_m.z - m.flat_output(t).position_m.z;
        if h > best {
            (best, t_top) = (h, t);
        }
    }
    assert!((best - 2.0 * m.params().radius_m).abs() < 1e-12); // measured 0: the top is a sample
    assert!(thrust_axis(&m.flat_output(t_top), G).b_z.z < -0.999);
}

fn out_of_range(r: Result<Maneuver, SimError>) -> (&'static str, f64, f64, f64) {
    match r {
        Err(SimError::OutOfRange {
            name,
            value,
            min,
            max,
        }) => (name, value, min, max),
        other => panic!("expected OutOfRange, got {other:?}"),
    }
}

#[test]
fn rejects_bad_parameters_naming_them() {
    let base = ManeuverParams::default_for(ManeuverKind::Loop);
    let with = |f: &dyn Fn(&mut ManeuverParams)| {
        let mut p = base;
        f(&mut p);
        Maneuver::new(ManeuverKind::Loop, p)
    };
    assert_eq!(out_of_range(with(&|p| p.radius_m = 0.0)).0, "radius_m");
    assert_eq!(out_of_range(with(&|p| p.radius_m = f64::NAN)).0, "radius_m");
    // r (Ω(1 + ε))² must exceed g: the lower bound is √(g/r)/(1 + ε).
    let (name, value, min, _) = out_of_range(with(&|p| p.rate_rad_s = 1.5));
    assert_eq!((name, value), ("rate_rad_s", 1.5));
    assert!((min - (G / 1.5).sqrt() / 1.3).abs() < 1e-12);
    let (name, _, _, max) = out_of_range(with(&|p| p.entry_s = 1.2));
    assert_eq!(name, "entry_s");
    assert!((max - core::f64::consts::PI / 3.0).abs() < 1e-12);
    assert_eq!(
        out_of_range(with(&|p| p.top_speedup = 1.0)).0,
        "top_speedup"
    );
    assert_eq!(
        out_of_range(with(&|p| p.top_speedup = -0.1)).0,
        "top_speedup"
    );
    assert_eq!(out_of_range(with(&|p| p.exit_s = -0.1)).0, "exit_s");
    assert_eq!(out_of_range(with(&|p| p.laps = 0)).0, "laps");
    assert_eq!(
        out_of_range(with(&|p| p.heading_rad = f64::INFINITY)).0,
        "heading_rad"
    );
    assert_eq!(
        out_of_range(with(&|p| p.start_m.y = f64::NAN)).0,
        "start_m[1]"
    );
    let mut s = ManeuverParams::default_for(ManeuverKind::SplitS);
    s.laps = 2;
    assert_eq!(
        out_of_range(Maneuver::new(ManeuverKind::SplitS, s)).0,
        "laps"
    );
    s.laps = 1;
    s.forward_speed_m_s = 0.0;
    assert_eq!(
        out_of_range(Maneuver::new(ManeuverKind::SplitS, s)).0,
        "forward_speed_m_s"
    );
    s.forward_speed_m_s = 2.8;
    s.drop_m = -1.0;
    assert_eq!(
        out_of_range(Maneuver::new(ManeuverKind::SplitS, s)).0,
        "drop_m"
    );
    let mut r = ManeuverParams::default_for(ManeuverKind::BarrelRoll);
    r.forward_speed_m_s = -1.0;
    assert_eq!(
        out_of_range(Maneuver::new(ManeuverKind::BarrelRoll, r)).0,
        "forward_speed_m_s"
    );
    // The message names the value and the interval.
    let msg = with(&|p| p.rate_rad_s = 1.5).unwrap_err().to_string();
    assert!(
        msg.contains("rate_rad_s = 1.5") && msg.contains("(1.96"),
        "{msg}"
    );
}

#[test]
fn preflight_check_refuses_tilt_only_with_the_tilt_limit() {
    let q = Quadrotor::<f64>::paper_default();
    let no_tilt = FeasibilityLimits {
        limit_tilt: false,
        ..Default::default()
    };
    for kind in KINDS {
        let m = Maneuver::default_for(kind);
        let d = m.duration_s();
        match check_feasibility(&m, &q, G, d, &FeasibilityLimits::default()) {
            Err(SimError::Infeasible { quantity, t_s, .. }) => {
                assert_eq!(quantity, "tilt (deg)");
                assert!(t_s > 0.0 && t_s < d);
            }
            other => panic!("{kind:?}: expected the tilt limit, got {other:?}"),
        }
        let rep =
            check_feasibility(&m, &q, G, d, &no_tilt).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
        println!("{kind:?}: {rep:?}");
        assert!(rep.peak_tilt_deg > 175.0); // sampled at 200 Hz
        assert!(rep.peak_body_rate_rad_s.is_finite() && rep.peak_moment_usage < 0.9);
    }
}

#[test]
fn too_fast_a_loop_is_refused_naming_the_limit_and_time() {
    let q = Quadrotor::<f64>::paper_default();
    let mut p = ManeuverParams::default_for(ManeuverKind::Loop);
    p.rate_rad_s = 3.45;
    p.top_speedup = 0.0; // r Ω² + g = 27.7 m/s² at the bottom, above 85 % of 29.4
    p.laps = 2; // the bottom at full rate, between the laps
    let m = Maneuver::new(ManeuverKind::Loop, p).unwrap();
    let lim = FeasibilityLimits {
        limit_tilt: false,
        ..Default::default()
    };
    match check_feasibility(&m, &q, G, m.duration_s(), &lim) {
        Err(e @ SimError::Infeasible { .. }) => {
            let SimError::Infeasible { quantity, t_s, .. } = e else {
                unreachable!()
            };
            assert!(quantity.starts_with("specific thrust"), "{quantity}");
            // The bottom of the loop between the laps: φ = 2π at t = 2π/Ω + T_e/2.
            let t_bottom = 2.0 * core::f64::consts::PI / p.rate_rad_s + 0.5 * p.entry_s;
            assert!((t_s - t_bottom).abs() < 0.004, "{t_s} vs {t_bottom}"); // measured 0.0025 s
        }
        other => panic!("expected the thrust limit, got {other:?}"),
    }
}

#[test]
fn thrust_axis_derivatives_match_central_differences() {
    let m = turned(ManeuverKind::SplitS);
    let h = 1e-5;
    for t in samples(&m, 53) {
        let (p, c, q) = (
            thrust_axis(&m.flat_output(t + h), G),
            thrust_axis(&m.flat_output(t), G),
            thrust_axis(&m.flat_output(t - h), G),
        );
        let d1 = (p.b_z - q.b_z) / (2.0 * h);
        let d2 = (p.b_z_rate - q.b_z_rate) / (2.0 * h);
        // Measured ≤ 2.7e-9 and 2.3e-8 of (1 + |x|); |b_z| − 1 and b_z · ḃ_z 2.2e-16 and
        // 1.1e-15 (rounding; the last two bounds are its margin). They were 1e-6, 1e-5,
        // 1e-12 and 1e-9.
        assert!(
            (d1 - c.b_z_rate).norm() < 5e-9 * (1.0 + c.b_z_rate.norm()),
            "t = {t}"
        );
        assert!(
            (d2 - c.b_z_acc).norm() < 4.5e-8 * (1.0 + c.b_z_acc.norm()),
            "t = {t}"
        );
        assert!((c.b_z.norm() - 1.0).abs() < 2e-15 && c.b_z.dot(&c.b_z_rate).abs() < 5e-15);
    }
}

/// The lap is hover to hover: `lap_time_s` is the duration, the reference is at rest (zero
/// velocity and acceleration) there and moving at mid-lap.
#[test]
fn the_lap_ends_in_hover() {
    use indi_sim::Trajectory;
    for kind in KINDS {
        let m = turned(kind);
        let t = m.lap_time_s().expect("a maneuver has a lap");
        assert_eq!(t, m.duration_s());
        let end = m.flat_output(t);
        assert!(
            end.velocity_m_s.norm() < 1e-9 && end.acceleration_m_s2.norm() < 1e-9,
            "{kind:?}"
        );
        assert!(m.flat_output(0.5 * t).velocity_m_s.norm() > 1.0, "{kind:?}");
    }
}

/// The barrel roll's helix travels forward (its default forward speed, 2 m/s, along the
/// heading): over the maneuver it advances by more than 2 m along i_x, where a roll in place
/// would return to its start.
#[test]
fn the_barrel_roll_travels_along_its_heading() {
    let m = Maneuver::new(
        ManeuverKind::BarrelRoll,
        ManeuverParams::default_for(ManeuverKind::BarrelRoll),
    )
    .unwrap();
    let (a, b) = (m.flat_output(0.0), m.flat_output(m.duration_s()));
    let advance = b.position_m.x - a.position_m.x;
    assert!(advance > 2.0, "advance {advance} m");
}

/// In free fall (a = g i_z, no thrust) the thrust axis has no direction: it is taken level,
/// with zero derivatives and zero specific thrust, never NaN.
#[test]
fn the_thrust_axis_in_free_fall_is_level() {
    let mut f = FlatOutput::hover(Vector3::zeros(), 0.0);
    f.acceleration_m_s2 = Vector3::new(0.0, 0.0, G);
    f.jerk_m_s3 = Vector3::new(1.0, 0.0, 0.0);
    let a = thrust_axis(&f, G);
    assert_eq!(a.b_z, Vector3::z());
    assert_eq!(
        (a.b_z_rate, a.b_z_acc),
        (Vector3::zeros(), Vector3::zeros())
    );
    assert_eq!(a.specific_thrust_m_s2, 0.0);
}

/// The defaults are the documented ones (`ManeuverParams::default_for`'s doc, the README's
/// maneuvers table): radius, rate, forward speed, lateral offset, drop, ramps and ε = 0.3.
#[test]
fn the_defaults_are_the_documented_ones() {
    let d = ManeuverParams::default_for;
    let shape = |p: ManeuverParams| {
        (
            p.radius_m,
            p.rate_rad_s,
            p.forward_speed_m_s,
            p.lateral_offset_m,
            p.drop_m,
            p.entry_s,
            p.exit_s,
        )
    };
    assert_eq!(
        shape(d(ManeuverKind::Loop)),
        (1.5, 3.0, 0.0, 0.0, 0.0, 0.9, 0.9)
    );
    assert_eq!(
        shape(d(ManeuverKind::BarrelRoll)),
        (1.5, 3.0, 2.0, 0.0, 0.0, 0.9, 0.9)
    );
    assert_eq!(
        shape(d(ManeuverKind::SplitS)),
        (1.3, 3.0, 1.5, 5.0, 0.3, 0.9, 0.9)
    );
    for axis in [FlipAxis::Pitch, FlipAxis::Roll] {
        assert_eq!(
            shape(d(ManeuverKind::Flip(axis))),
            (0.5, 5.0, 0.0, 0.0, 0.0, 0.6, 0.6)
        );
    }
    for kind in KINDS {
        let p = d(kind);
        assert_eq!(
            (p.top_speedup, p.laps, p.heading_rad),
            (0.3, 1, 0.0),
            "{kind:?}"
        );
    }
}

/// A maneuver flown at heading ψ is the one at heading 0 turned by ψ about the vertical: its
/// offset from the start and its velocity are R_z(ψ) times those of heading 0, for every kind
/// (the lateral axis is (−sin ψ, cos ψ, 0), to the right of the heading in NED).
#[test]
fn a_turned_maneuver_is_the_maneuver_rotated_about_the_vertical() {
    // At heading 0 the lateral axis is +i_y (to the right in NED): the split-S ends its lateral
    // offset (5 m) to the right of its start.
    let s = Maneuver::new(
        ManeuverKind::SplitS,
        ManeuverParams::default_for(ManeuverKind::SplitS),
    )
    .unwrap();
    let end = s.flat_output(s.duration_s()).position_m;
    assert!((end.y - s.params().lateral_offset_m).abs() < 1e-12, "{end}");
    let psi: f64 = 0.7;
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
    for kind in KINDS {
        let flat = Maneuver::new(kind, ManeuverParams::default_for(kind)).unwrap();
        let m = turned(kind);
        for t in samples(&m, 200) {
            let (a, b) = (flat.flat_output(t), m.flat_output(t));
            let off = b.position_m - m.params().start_m;
            assert!(
                (off - rz * a.position_m).norm() < 1e-12
                    && (b.velocity_m_s - rz * a.velocity_m_s).norm() < 1e-12,
                "{kind:?} at t = {t}: {off} vs {}",
                rz * a.position_m
            );
        }
    }
}

/// At exactly 90° of roll (b_z along −i_y, ψ = 0) the yaw-rate conversion of the Euler-angle
/// reference divides by the guarded cos φ (magnitude 1e-6), not by cos(π/2) ≈ 6e-17: with
/// ψ̇ = 1 rad/s its r is 10⁶ rad/s, not 10¹⁶.
#[test]
fn the_euler_reference_guards_its_cosine_at_90_degrees_of_roll() {
    use indi_sim::reference_state;
    let mut f = FlatOutput::hover(Vector3::zeros(), 0.0);
    f.acceleration_m_s2 = Vector3::new(0.0, G, G);
    f.yaw_rate_rad_s = 1.0;
    let r = reference_state(&f, G);
    assert!(
        (r.euler_rad.x - core::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "{}",
        r.euler_rad
    );
    let rr = r.body_rate_rad_s.z;
    assert!(rr.is_finite() && rr.abs() <= 1e6 * (1.0 + 1e-9), "{rr}");
}
