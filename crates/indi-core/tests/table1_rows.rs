//! Closed-form facts of single Table I rows, for the public functions whose mutants the
//! pipeline tests let through (cargo-mutants, issue 16). Each expected value comes from the
//! rigid-body equations, not from the implementation.
use indi_core::angular_accel::moment_model;
use nalgebra::{Matrix3, Vector3};

/// Eq. (4) with μ_ext = 0: the moment of `moment_model` makes the rigid body accelerate at the
/// commanded Ω̇_c (the gyroscopic term Ω × JΩ included, with its sign).
#[test]
fn model_moment_gives_the_commanded_angular_acceleration() {
    let j = Matrix3::new(6e-3, 1e-4, 0.0, 1e-4, 6.5e-3, 2e-4, 0.0, 2e-4, 11e-3);
    let om = Vector3::new(3.0, -2.0, 4.5);
    let om_dot_c = Vector3::new(5.0, -3.0, 1.0);
    let mu = moment_model(&j, &om, &om_dot_c);
    // Euler's equation J Ω̇ = μ − Ω × JΩ.
    let om_dot = j.try_inverse().unwrap() * (mu - om.cross(&(j * om)));
    // Measured 9.9e-16; 1e-14 is a rounding margin (was 1e-9).
    assert!((om_dot - om_dot_c).norm() < 1e-14, "{om_dot} vs {om_dot_c}");
    // The gyroscopic term is not negligible here (the test would not see its sign otherwise):
    // measured 2.2x the inertial term (was asserted > 0.1x).
    assert!(om.cross(&(j * om)).norm() > 1.2 * (j * om_dot_c).norm());
}

/// The tilt/twist error takes a slightly non-orthonormal R (the pipeline accepts 1e-2): its
/// inputs are normalised, so a uniformly scaled R gives the error of the rotation itself.
#[test]
fn tilt_twist_error_ignores_a_uniform_scale_of_the_rotation() {
    use indi_core::quaternion::tilt_twist_error;
    use nalgebra::Rotation3;
    let rot = Rotation3::from_euler_angles(0.4, -0.3, 1.1).into_inner();
    let b_c = Vector3::new(0.3, -0.2, 0.9).normalize();
    let x_c = Vector3::new(1.0, 0.4, 0.0)
        .cross(&b_c)
        .cross(&b_c)
        .normalize()
        * -1.0;
    let e = tilt_twist_error(&rot, &b_c, &x_c, true);
    assert!(e.norm() > 0.45, "{e}"); // a real error in all three components (measured 0.825)
    for scale in [0.992, 1.008] {
        let es = tilt_twist_error(&(rot * scale), &b_c, &x_c, true);
        assert!((es - e).norm() < 1e-15, "scale {scale}: {es} vs {e}"); // measured 1.3e-16
    }
}

/// Pole placement (`Gains::from_poles`): each loop's characteristic polynomial has the requested
/// frequency and damping, checked on the polynomial's coefficients with values that differ per
/// loop (so that a swapped or inverted factor shows), and K_Iω against a finite difference of
/// the PWM polynomial at hover.
#[test]
fn from_poles_places_every_loop_where_asked() {
    use indi_core::gains::PoleDesign;
    use indi_core::{Gains, Quadrotor};
    let q = Quadrotor::<f64>::paper_default();
    let d = PoleDesign {
        position_omega_rad_s: 5.0,
        position_zeta: 0.8,
        k_a: 0.3,
        tilt_omega_rad_s: 12.0,
        tilt_zeta: 0.9,
        yaw_omega_rad_s: 4.0,
        yaw_zeta: 1.3,
        motor_integral_omega_rad_s: 6.0,
    };
    let g = 9.80665;
    let k = Gains::from_poles(&d, &q, g).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    for i in 0..3 {
        // (1 + K_a) s² + K_v s + K_x = (1 + K_a)(s² + 2ζω s + ω²).
        assert!(close(k.k_a[i], 0.3));
        assert!(close(k.k_x[i] / (1.0 + k.k_a[i]), 25.0), "{:?}", k.k_x);
        assert!(
            close(k.k_v[i] / (1.0 + k.k_a[i]), 2.0 * 0.8 * 5.0),
            "{:?}",
            k.k_v
        );
    }
    // s² + K_ξ̇ s + K_ξ: tilt on roll and pitch, yaw on the third axis.
    for (i, (w, z)) in [(12.0, 0.9), (12.0, 0.9), (4.0, 1.3)]
        .into_iter()
        .enumerate()
    {
        assert!(close(k.k_xi[i], w * w), "{:?}", k.k_xi);
        assert!(close(k.k_xi_dot[i], 2.0 * z * w), "{:?}", k.k_xi_dot);
    }
    let w_h = q.hover_speed_rad_s(g);
    let p = q.params().pwm_poly;
    let pwm = |w: f64| p[0] + p[1] * w + p[2] * w * w;
    let h = 1e-3;
    let dp = (pwm(w_h + h) - pwm(w_h - h)) / (2.0 * h);
    assert!(
        (k.k_i_omega - 6.0 * dp).abs() < 1e-9 * dp,
        "{} vs {}",
        k.k_i_omega,
        6.0 * dp
    );
}

/// TCST eq. (28): the rate-error term vanishes on the reference rate and acts with gain K_Ω
/// against a rate error (values differ per axis).
#[test]
fn quaternion_rate_command_is_eq28() {
    use indi_core::quaternion::angular_accel_command;
    let (k_xi, k_om) = (
        Vector3::new(196.0, 150.0, 49.0),
        Vector3::new(28.0, 24.0, 14.0),
    );
    let xi_e = Vector3::new(0.01, -0.02, 0.03);
    let (om_ref, om_ref_dot) = (Vector3::new(1.0, -2.0, 0.5), Vector3::new(3.0, 0.5, -1.0));
    let on_ref = angular_accel_command(&k_xi, &k_om, &xi_e, &om_ref, &om_ref_dot, &om_ref);
    let want = k_xi.component_mul(&xi_e) + om_ref_dot;
    assert!((on_ref - want).norm() < 1e-12, "{on_ref} vs {want}");
    let om = om_ref + Vector3::new(0.1, 0.2, -0.3);
    let off = angular_accel_command(&k_xi, &k_om, &xi_e, &om_ref, &om_ref_dot, &om);
    let want = want - k_om.component_mul(&Vector3::new(0.1, 0.2, -0.3));
    assert!((off - want).norm() < 1e-14, "{off} vs {want}"); // measured 2.8e-15 (the one above: 0)
}

/// Eq. (35)'s static map p(ω) is the vehicle's PWM polynomial.
#[test]
fn pwm_of_speed_is_the_pwm_polynomial() {
    let q = indi_core::Quadrotor::<f64>::paper_default();
    let p = q.params().pwm_poly;
    for w in [0.0, 200.0, 1371.0, 2400.0] {
        let want = p[0] + p[1] * w + p[2] * w * w;
        assert!((q.pwm_of_speed(w) - want).abs() < 1e-15, "{w}");
    }
}

/// The chart switches with hysteresis (README, "Inverted flight"): north → south beyond 120° of
/// tilt, south → north below 60°, and not in between.
#[test]
fn heading_chart_switches_at_120_and_60_degrees_of_tilt() {
    use indi_core::hopf::{Chart, HeadingChart};
    let mut h = HeadingChart::<f64>::default();
    let dt = 0.002;
    let rate = 1.0; // rad/s of tilt about body x
    let mut fly = |deg: f64, sign: f64| {
        let th = deg.to_radians();
        let b = Vector3::new(0.0, -th.sin(), th.cos());
        let b_dot = Vector3::new(0.0, -th.cos(), -th.sin()) * (rate * sign);
        h.step(&b, &b_dot, 0.0, 0.0, 0.0, dt).chart
    };
    let mut up = None;
    for i in 0..=1800 {
        let deg = i as f64 * 0.1;
        if fly(deg, 1.0) == Chart::South && up.is_none() {
            up = Some(deg);
        }
    }
    let mut down = None;
    for i in (0..=1800).rev() {
        let deg = i as f64 * 0.1;
        if fly(deg, -1.0) == Chart::North && down.is_none() {
            down = Some(deg);
        }
    }
    let (up, down) = (up.unwrap(), down.unwrap());
    // At the first 0.1° sample past the threshold (cos 60° rounds to 0.5 + 1 ulp).
    assert!(up > 119.95 && up < 120.15, "north -> south at {up}°");
    assert!(down > 59.85 && down < 60.05, "south -> north at {down}°");
}

/// ḃ of b = −t/‖t‖ is 0 below the norm threshold and for a non-finite t, and matches a finite
/// difference of b elsewhere.
#[test]
fn body_z_rate_is_the_derivative_of_the_thrust_axis() {
    use indi_core::hopf::body_z_rate;
    let (t, j) = (Vector3::new(1.0, -2.0, -9.0), Vector3::new(3.0, 1.0, -2.0));
    let b = |s: f64| -(t + j * s) / (t + j * s).norm();
    let h = 1e-6;
    let fd = (b(h) - b(-h)) / (2.0 * h);
    assert!((body_z_rate(&t, &j, 1.0) - fd).norm() < 1e-10); // measured 5.5e-11 (was 1e-8)
    assert_eq!(body_z_rate(&(t * 0.05), &j, 1.0), Vector3::zeros()); // ‖t‖ = 0.46 < 1
    assert_eq!(
        body_z_rate(&Vector3::new(f64::INFINITY, 0.0, -9.0), &j, 1.0),
        Vector3::zeros()
    );
    assert_eq!(
        body_z_rate(&Vector3::new(f64::NAN, 0.0, -9.0), &j, 1.0),
        Vector3::zeros()
    );
}

/// The tilt frequency of `design_poles` is capped at 60 rad/s, however loose the margins.
#[test]
fn designed_tilt_frequency_is_capped_at_60_rad_s() {
    use indi_core::design::{design_poles, LoopTiming};
    let q = indi_core::Quadrotor::<f64>::paper_default();
    let t = LoopTiming {
        ms_nominal: 1e9,
        ms_robust: 1e9,
        ..LoopTiming::typical(500.0)
    };
    let d = design_poles(&q, 9.80665, &t);
    assert_eq!(d.tilt_omega_rad_s, 60.0);
    let tuned = design_poles(&q, 9.80665, &LoopTiming::typical(500.0));
    assert_eq!(tuned.tilt_omega_rad_s, 14.0); // the tuned default (README, "Default gains")
}

/// `thrust_axis`: b, ḃ and b̈ of b = −t/‖t‖ along t(s) = t + j s + ½ s_ s², against central
/// differences (b̈ in full, its component along b included).
#[test]
fn thrust_axis_derivatives_match_finite_differences() {
    use indi_core::hopf::thrust_axis;
    let (t, j, s) = (
        Vector3::new(1.0, -2.0, -9.0),
        Vector3::new(3.0, 1.0, -2.0),
        Vector3::new(-4.0, 6.0, 5.0),
    );
    let at = |u: f64| thrust_axis(&(t + j * u + s * (0.5 * u * u)), &(j + s * u), &s, 1.0);
    let h = 1e-5;
    let (lo, mid, hi) = (at(-h), at(0.0), at(h));
    // Measured: 0 and 0 (rounding margins); the central differences 1.5e-11 and 6.2e-11, the
    // rounding of a difference at h = 1e-5 (eps·|b|/h ≈ 2e-11), hence 1e-10 and 2e-10 (they
    // were 1e-8 and 1e-7).
    assert!((mid.b + t / t.norm()).norm() < 1e-15 && (mid.norm - t.norm()).abs() < 1e-12);
    assert!(
        (mid.b_dot - (hi.b - lo.b) / (2.0 * h)).norm() < 1e-10,
        "{}",
        mid.b_dot
    );
    assert!(
        (mid.b_ddot - (hi.b_dot - lo.b_dot) / (2.0 * h)).norm() < 2e-10,
        "{}",
        mid.b_ddot
    );
}

/// A purely fractional delay is a delay: `is_active`, and the output lags by it (linear
/// interpolation of a ramp).
#[test]
fn a_fractional_delay_line_is_active() {
    use indi_core::latency::DelayLine;
    use nalgebra::SVector;
    assert!(!DelayLine::<f64, 1>::new(0.0).is_active());
    assert!(DelayLine::<f64, 1>::new(2.0).is_active());
    let mut d = DelayLine::<f64, 1>::new(0.5);
    assert!(d.is_active());
    let mut out = 0.0;
    for k in 0..10 {
        out = d.step(&SVector::<f64, 1>::new(k as f64))[0];
    }
    assert!((out - 8.5).abs() < 1e-12, "{out}");
}

/// Eq. (17) with K_a ≠ 0 (the default K_a is 0, so the flights never see its sign):
/// a_c = K_x e_x + K_v e_v + K_a (a_ref − a_f) + a_ref, below the feedback limit.
#[test]
fn eq17_acceleration_term_has_its_sign() {
    use indi_core::position::accel_command;
    let (kx, kv, ka) = (
        Vector3::new(36.0, 30.0, 20.0),
        Vector3::new(13.2, 11.0, 9.0),
        Vector3::new(0.5, 0.3, 0.2),
    );
    let (xr, vr, ar) = (
        Vector3::new(1.0, 2.0, -1.0),
        Vector3::new(0.5, 0.0, 0.1),
        Vector3::new(2.0, -1.0, 0.5),
    );
    let (x, v, af) = (
        xr + Vector3::new(0.01, -0.02, 0.005),
        vr + Vector3::new(-0.03, 0.01, 0.0),
        Vector3::new(1.0, 0.5, -0.5),
    );
    let got = accel_command(&kx, &kv, &ka, &xr, &vr, &ar, &x, &v, &af, f64::INFINITY);
    let want = Vector3::new(
        kx[0] * (xr[0] - x[0]) + kv[0] * (vr[0] - v[0]) + ka[0] * (ar[0] - af[0]) + ar[0],
        kx[1] * (xr[1] - x[1]) + kv[1] * (vr[1] - v[1]) + ka[1] * (ar[1] - af[1]) + ar[1],
        kx[2] * (xr[2] - x[2]) + kv[2] * (vr[2] - v[2]) + ka[2] * (ar[2] - af[2]) + ar[2],
    );
    assert!((got - want).norm() < 1e-12, "{got} vs {want}");
}

/// `design_poles` on vehicles other than the default (where the rule reproduces the tuned
/// 14 / 6 / 7 rad/s and so cannot show its parts): yaw at YAW_RATIO · tilt, position at
/// tilt / POSITION_RATIO, capped by the authority √(min(½ spare, 8) / 0.2) of a heavy vehicle.
#[test]
fn design_poles_ratios_and_authority_cap() {
    use indi_core::design::{design_poles, LoopTiming, POSITION_RATIO, YAW_RATIO};
    use indi_core::{Quadrotor, QuadrotorParams};
    let g = 9.80665;
    let vehicle = |mass: f64, tau_m: f64| {
        let mut p = QuadrotorParams::<f64>::paper_default();
        p.mass_kg = mass;
        p.motor_time_constant_s = tau_m;
        Quadrotor::new(p).unwrap()
    };
    let t = LoopTiming::typical(500.0);
    // Slower motors: a lower tilt frequency; position and yaw follow by their ratios.
    let slow = design_poles(&vehicle(0.98, 0.045), g, &t);
    assert!(slow.tilt_omega_rad_s < 13.0, "{slow:?}"); // measured 10.5
    assert!((slow.yaw_omega_rad_s - YAW_RATIO * slow.tilt_omega_rad_s).abs() < 1e-12);
    assert!((slow.position_omega_rad_s - slow.tilt_omega_rad_s / POSITION_RATIO).abs() < 1e-12);
    // 2.45 kg on the same rotors: 11.8 m/s² of specific thrust, 1.95 spare; the cap binds.
    let q = vehicle(2.45, 0.030);
    let heavy = design_poles(&q, g, &t);
    let p = q.params();
    let tau_max = 4.0 * p.k_tau_n_s2_rad2 * p.omega_max_rad_s * p.omega_max_rad_s / p.mass_kg;
    let cap = ((0.5 * (tau_max - g)).min(8.0) / 0.2).sqrt();
    // A design inequality between two computed poles (measured 2.21 < 6.0), not a tolerance.
    assert!(cap < heavy.tilt_omega_rad_s / POSITION_RATIO, "{heavy:?}");
    assert!(
        (heavy.position_omega_rad_s - cap).abs() < 1e-12,
        "{} vs {cap}",
        heavy.position_omega_rad_s
    );
}

/// The tilt frequency must pass both sensitivity bounds (at the model's τ_m and at τ_m × 1.6):
/// the design with both is the lower of the designs with one each, and the robust check is the
/// nominal check of a vehicle with 1.6 τ_m (a second route to the same numbers).
#[test]
fn design_tilt_frequency_meets_both_sensitivity_bounds() {
    use indi_core::design::{design_poles, LoopTiming};
    use indi_core::{Quadrotor, QuadrotorParams};
    let g = 9.80665;
    let with_tau = |tau: f64| {
        let mut p = QuadrotorParams::<f64>::paper_default();
        p.motor_time_constant_s = tau;
        Quadrotor::new(p).unwrap()
    };
    let q = with_tau(0.030);
    // The typical bounds both bind at 14 rad/s for this vehicle (by construction); a tighter
    // robust bound separates them.
    let t = LoopTiming {
        ms_robust: 3.3,
        ..LoopTiming::typical(500.0)
    };
    let nominal_only = LoopTiming {
        ms_robust: 1e9,
        ..t
    };
    let robust_only = LoopTiming {
        ms_nominal: 1e9,
        ..t
    };
    let (both, a, b) = (
        design_poles(&q, g, &t).tilt_omega_rad_s,
        design_poles(&q, g, &nominal_only).tilt_omega_rad_s,
        design_poles(&q, g, &robust_only).tilt_omega_rad_s,
    );
    assert_eq!(both, a.min(b), "{both} {a} {b}");
    // The robust bound as the nominal bound of the slower vehicle.
    let slow = LoopTiming {
        ms_nominal: t.ms_robust,
        ms_robust: 1e9,
        ..t
    };
    assert_eq!(
        b,
        design_poles(&with_tau(1.6 * 0.030), g, &slow).tilt_omega_rad_s
    );
    assert!(
        a != b,
        "{a} {b}: the two bounds must differ here for the min to mean anything"
    );
}

/// Eq. (14)'s τ_ref on the Hopf chart: the specific thrust of the reference, negative upward,
/// at least τ_min in magnitude.
#[test]
fn hopf_reference_thrust_is_negative_upward() {
    use indi_core::hopf::{reference, Chart, Heading};
    let hd = Heading {
        chart: Chart::North,
        psi_rad: 0.3,
        psi_dot_rad_s: 0.0,
        psi_ddot_rad_s2: 0.0,
    };
    let z = Vector3::<f64>::zeros();
    // a_ref − g i_z at hover (t_ref = −g i_z) and tilted.
    let r = reference(&Vector3::new(0.0, 0.0, -9.80665), &z, &z, &hd, 1.0);
    assert!((r.tau_ref + 9.80665).abs() < 1e-12, "{}", r.tau_ref);
    let t = Vector3::new(3.0, -4.0, -12.0);
    let r = reference(&t, &z, &z, &hd, 1.0);
    assert!((r.tau_ref + 13.0).abs() < 1e-12, "{}", r.tau_ref);
    // Free fall: clamped to −τ_min.
    assert_eq!(reference(&z, &z, &z, &hd, 1.0).tau_ref, -1.0);
}

/// Eqs. (28)–(30) of the Euler (CDC) law against the rotation itself, not against S and Ṡ: a
/// rotation R(t) = R₀ exp([Ω t + ½ Ω̇_c t²]×) has body rate Ω and body angular acceleration Ω̇_c
/// at t = 0, so the ZYX angles of R(t) (nalgebra's `euler_angles`, built as R_z R_y R_x), by
/// central differences, must give ξ̇ = ξ̇_f and ξ̈ = ξ̈_c; and ξ̈_c must be
/// K_ξ wrap(ξ_c − ξ) + K_ξ̇ (ξ̇_ref − ξ̇) + ξ̈_ref with that ξ̇ (the heading error wraps across ±π).
#[test]
fn euler_law_commands_the_angular_acceleration_that_gives_xi_ddot_c() {
    use indi_core::attitude::angular_accel_command;
    use nalgebra::Rotation3;
    let xi = Vector3::new(0.4, -0.3, -3.0);
    let omega = Vector3::new(0.7, -1.1, 0.9);
    let xi_c = Vector3::new(0.35, -0.2, 3.0);
    let (xi_ref_dot, xi_ref_ddot) = (Vector3::new(0.2, 0.5, -0.4), Vector3::new(1.5, -2.0, 0.8));
    let (k_xi, k_xi_dot) = (
        Vector3::new(196.0, 180.0, 49.0),
        Vector3::new(28.0, 26.0, 14.0),
    );
    let cmd = angular_accel_command(
        &k_xi,
        &k_xi_dot,
        &xi_c,
        &xi_ref_dot,
        &xi_ref_ddot,
        &xi,
        &omega,
    );
    let r0 = Rotation3::from_euler_angles(xi.x, xi.y, xi.z);
    let angles = |t: f64| {
        let r = r0 * Rotation3::new(omega * t + cmd.omega_dot_c * (0.5 * t * t));
        let (a, b, c) = r.euler_angles();
        Vector3::new(a, b, c)
    };
    let h = 1e-4;
    let (before, now, after) = (angles(-h), angles(0.0), angles(h));
    assert!((now - xi).norm() < 1e-12);
    let xi_dot = (after - before) / (2.0 * h);
    let xi_ddot = (after - 2.0 * now + before) / (h * h);
    assert!(
        (cmd.xi_dot_f - xi_dot).norm() < 1e-6,
        "{} vs {xi_dot}",
        cmd.xi_dot_f
    );
    assert!(
        (cmd.xi_ddot_c - xi_ddot).norm() < 1e-3,
        "{} vs {xi_ddot}",
        cmd.xi_ddot_c
    );
    let err = Vector3::new(-0.05, 0.1, 6.0 - 2.0 * core::f64::consts::PI);
    assert!((cmd.error - err).norm() < 1e-12, "{}", cmd.error);
    let u = k_xi.component_mul(&err) + k_xi_dot.component_mul(&(xi_ref_dot - xi_dot));
    assert!((cmd.u - u).norm() < 1e-3, "{} vs {u}", cmd.u);
    assert!((cmd.xi_ddot_c - (u + xi_ref_ddot)).norm() < 1e-3);
}

/// Eq. (13) with a yaw acceleration: ξ̈_ref (and Ω̇_ref) are the time derivatives of ξ̇_ref (and
/// Ω_ref) along a reference whose heading accelerates, ψ = 0.2 + 0.4 sin 1.3t, and whose
/// acceleration varies (central differences of `reference` at t ± h). Eq. (36)'s constant yaw
/// rate leaves ψ̈ = 0, so this is the case that sees the w ψ̈ term.
#[test]
fn flatness_feedforward_includes_the_yaw_acceleration() {
    use indi_core::flatness::{reference, FlatOutput};
    let at = |t: f64| {
        let mut r = FlatOutput::hover(Vector3::new(0.0, 0.0, -1.0), 0.2 + 0.4 * (1.3 * t).sin());
        r.yaw_rate_rad_s = 0.4 * 1.3 * (1.3 * t).cos();
        r.yaw_acc_rad_s2 = -0.4 * 1.69 * (1.3 * t).sin();
        r.acceleration_m_s2 = Vector3::new(t.sin(), 0.5 * (2.0 * t).cos(), 0.3 * (3.0 * t).sin());
        r.jerk_m_s3 = Vector3::new(t.cos(), -(2.0 * t).sin(), 0.9 * (3.0 * t).cos());
        r.snap_m_s4 = Vector3::new(-t.sin(), -2.0 * (2.0 * t).cos(), -2.7 * (3.0 * t).sin());
        reference(&r, 9.80665, 1.0, true, true)
    };
    let (t, h) = (0.7, 1e-5);
    let (now, before, after) = (at(t), at(t - h), at(t + h));
    assert!(now.xi_ref_ddot[2].abs() > 0.5, "{}", now.xi_ref_ddot);
    let xi_ddot = (after.xi_ref_dot - before.xi_ref_dot) / (2.0 * h);
    let omega_dot = (after.omega_ref - before.omega_ref) / (2.0 * h);
    assert!(
        (now.xi_ref_ddot - xi_ddot).norm() < 1e-6,
        "{} vs {xi_ddot}",
        now.xi_ref_ddot
    );
    assert!(
        (now.omega_ref_dot - omega_dot).norm() < 1e-6,
        "{} vs {omega_dot}",
        now.omega_ref_dot
    );
}

/// The `degenerate` flag of eqs. (10)–(15): raised at a roll of ±90° (cos φ = 0, where the
/// ZYX chart of the Euler law is singular), not at hover nor at a 60° roll.
#[test]
fn flatness_flags_a_ninety_degree_roll_as_degenerate() {
    use indi_core::flatness::{reference_at, FlatOutput};
    let r = FlatOutput::hover(Vector3::zeros(), 0.0);
    let g = 9.80665;
    let flag = |t: Vector3<f64>| reference_at(&t, &r, 1.0, true, true).degenerate;
    assert!(!flag(Vector3::new(0.0, 0.0, -g)));
    let s60 = 60f64.to_radians().sin_cos();
    assert!(!flag(Vector3::new(0.0, g * s60.0, -g * s60.1)));
    assert!(flag(Vector3::new(0.0, g, 0.0)));
    assert!(flag(Vector3::new(0.0, -g, 0.0)));
}

/// The heading chart across a switch, against the attitude it commands: b_ref sweeps its tilt
/// through 120° (north → south) while its azimuth turns, so the two charts' twist rates differ.
/// The commanded attitude R_c = `attitude(chart, b, ψ_c)` must turn continuously (its body rate
/// from consecutive R_c has no step at the switch: the offset rate jumps by the difference of
/// the twist rates), and the returned ψ̇_c, ψ̈_c must be the derivatives of the returned ψ_c.
#[test]
fn heading_chart_keeps_the_commanded_body_rate_continuous_through_a_switch() {
    use indi_core::hopf::{attitude, Chart, HeadingChart};
    use nalgebra::Matrix3;
    let dt = 1e-3;
    let mut h = HeadingChart::<f64>::default();
    let b_at = |t: f64| {
        let (a, ad) = ((100.0 + 40.0 * t).to_radians(), 40f64.to_radians());
        let (b, bd) = (0.5 + 2.0 * t, 2.0);
        let v = Vector3::new(a.sin() * b.cos(), a.sin() * b.sin(), a.cos());
        let v_dot = Vector3::new(
            ad * a.cos() * b.cos() - bd * a.sin() * b.sin(),
            ad * a.cos() * b.sin() + bd * a.sin() * b.cos(),
            -ad * a.sin(),
        );
        (v, v_dot)
    };
    let (mut rots, mut heads, mut charts) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=1000 {
        let t = k as f64 * dt;
        let (b, b_dot) = b_at(t);
        let hd = h.step(&b, &b_dot, 0.3 * t + 0.2 * t * t, 0.3 + 0.4 * t, 0.4, dt);
        let (sp, cp) = hd.psi_rad.sin_cos();
        rots.push(attitude(hd.chart, &b, sp, cp).0);
        heads.push(hd);
        charts.push(hd.chart);
    }
    let switch = charts
        .iter()
        .position(|&c| c == Chart::South)
        .expect("no switch");
    assert!(switch > 400 && switch < 600, "switch at step {switch}");
    // Body rates of R_c between consecutive steps, and their largest step-to-step change.
    let rate = |a: &Matrix3<f64>, b: &Matrix3<f64>| {
        let m = a.transpose() * b;
        Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        ) / (2.0 * dt)
    };
    let w: Vec<_> = rots.windows(2).map(|p| rate(&p[0], &p[1])).collect();
    let jump = |k: usize| (w[k] - w[k - 1]).norm();
    // The offset rate enters ψ_c one step later: the two rates after the switch.
    let across = jump(switch).max(jump(switch + 1));
    let elsewhere = (2..w.len())
        .filter(|&k| k != switch && k != switch + 1)
        .map(jump)
        .fold(0.0, f64::max);
    eprintln!("body-rate steps: {across} at the switch, {elsewhere} elsewhere");
    assert!(
        across < 3.0 * elsewhere + 1e-3,
        "{across} at the switch, {elsewhere} elsewhere"
    );
    // ψ̇_c and ψ̈_c are the derivatives of ψ_c, in the differences that the chart's
    // semi-implicit Euler makes exact (o_k − o_{k−1} = Δt o'_k, o'_{k+1} − o'_k = Δt o''_k; the
    // input ψ = 0.3t + 0.2t² adds 0.2Δt to the backward difference), away from the switch, where
    // ψ_c jumps by the chart change δ.
    for k in (1..1000_usize).filter(|&k| k.abs_diff(switch) > 1) {
        let psi_dot = (heads[k].psi_rad - heads[k - 1].psi_rad) / dt;
        let psi_ddot = (heads[k + 1].psi_dot_rad_s - heads[k].psi_dot_rad_s) / dt;
        assert!(
            (heads[k].psi_dot_rad_s - psi_dot).abs() < 1e-3,
            "step {k}: {} vs {psi_dot}",
            heads[k].psi_dot_rad_s
        );
        assert!(
            (heads[k].psi_ddot_rad_s2 - psi_ddot).abs() < 1e-3,
            "step {k}: {} vs {psi_ddot}",
            heads[k].psi_ddot_rad_s2
        );
    }
}

/// Eq. (18) in closed form: a vehicle of mass m at rest (a_f = 0) whose filtered thrust balances
/// gravity and an external force F, τ_f b_z = −g i_z − F/m, measures f̂_ext = F (in newtons: m
/// ≠ 1 here, so a missing or inverted mass shows).
#[test]
fn eq18_external_force_of_a_vehicle_held_against_a_force() {
    use indi_core::linear_accel::external_force;
    let (m, g): (f64, f64) = (1.3, 9.80665);
    let force = Vector3::new(0.5, -0.2, 0.3);
    let thrust_vector = -Vector3::z() * g - force / m;
    let tau_f = -thrust_vector.norm();
    let b_z = thrust_vector / tau_f;
    let f = external_force(m, &Vector3::zeros(), tau_f, &b_z, g);
    assert!((f - force).norm() < 1e-12, "{f}");
}

/// The swing part of the tilt-prioritised error is the rotation vector that swings the body z
/// axis onto d = Rᵀ b_c: here d is made by turning i_z by `tilt` about a horizontal axis, so
/// the error must be `tilt · axis` (x, y; no twist when x_c is the swung body x axis), for a
/// tilt of 0.4 rad and of 5·10⁻⁸ rad (the small-angle branch, where α/‖d_xy‖ is replaced by 1).
#[test]
fn swing_error_is_the_rotation_vector_onto_the_commanded_axis() {
    use indi_core::quaternion::tilt_twist_error;
    use nalgebra::Rotation3;
    let rot = Rotation3::from_euler_angles(0.2, -0.1, 0.6);
    let axis = nalgebra::Unit::new_normalize(Vector3::new(0.6, -0.8, 0.0));
    for tilt in [0.4f64, 5e-8] {
        let swing = Rotation3::from_axis_angle(&axis, tilt);
        let b_c = rot * swing * Vector3::z();
        let x_c = rot * swing * Vector3::x();
        let e = tilt_twist_error(rot.matrix(), &b_c, &x_c, true);
        let want = axis.into_inner() * tilt;
        // Relative 1e-8: R Rᵀ rounds d_xy by ~1e-16 absolute, 2e-9 of the small tilt.
        assert!((e - want).norm() < 1e-8 * tilt, "{tilt}: {e} vs {want}");
    }
}
