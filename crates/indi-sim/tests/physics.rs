//! Conservation laws and equilibria of the plant (no controller).
use indi_core::Quadrotor;
use indi_sim::math::{quaternion_of_rotation, rotation_of_vector, rotation_zyx};
use indi_sim::{Disturbance, Perturbation, Plant, PlantOptions, PlantParams, PlantState};
use nalgebra::{Vector3, Vector4};

fn plant(opts: &PlantOptions, x0: PlantState) -> Plant {
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    Plant::new(p, opts, q.params(), x0, 1).unwrap()
}

#[test]
fn torque_free_rotation_conserves_angular_momentum_and_energy() {
    let mut x0 = PlantState::at_rest();
    x0.attitude = quaternion_of_rotation(&rotation_zyx(0.3, -0.2, 1.0));
    // A tumbling motion with all three axes excited (J = diag(6, 6.5, 11)·10⁻³, asymmetric).
    x0.body_rate_rad_s = Vector3::new(3.0, -2.0, 4.0);
    let mut p = plant(&PlantOptions::ideal(), x0);
    let j = p.dynamics().params.inertia_kg_m2;
    let momentum = |s: &PlantState| s.rotation() * (j * s.body_rate_rad_s);
    let energy = |s: &PlantState| 0.5 * s.body_rate_rad_s.dot(&(j * s.body_rate_rad_s));
    let (l0, e0) = (momentum(p.state()), energy(p.state()));
    let pwm = Vector4::zeros(); // below the ESC dead band: motors stay stopped
    for _ in 0..5000 {
        p.step(&pwm);
    }
    let s = p.state();
    assert_eq!(s.motor_speed_rad_s, Vector4::zeros());
    let dl = (momentum(s) - l0).norm() / l0.norm();
    let de = (energy(s) - e0).abs() / e0;
    // Measured (RK4, deterministic): 1.77e-12 and 5.5e-14.
    assert!(dl < 3.5e-12, "angular momentum drift {dl:e}");
    assert!(de < 1e-13, "energy drift {de:e}");
    assert!((s.attitude.norm() - 1.0).abs() < 1e-14);
    // The motion really is a tumble, not a spin about a principal axis.
    assert!((s.body_rate_rad_s - x0.body_rate_rad_s).norm() > 4.0); // measured 6.92 rad/s
}

#[test]
fn spin_about_a_principal_axis_matches_the_exponential_map() {
    let mut x0 = PlantState::at_rest();
    let r0 = rotation_zyx(0.1, 0.2, -0.3);
    x0.attitude = quaternion_of_rotation(&r0);
    let w = Vector3::new(0.0, 0.0, 5.0);
    x0.body_rate_rad_s = w;
    let mut p = plant(&PlantOptions::ideal(), x0);
    for _ in 0..3000 {
        p.step(&Vector4::zeros());
    }
    let expect = r0 * rotation_of_vector(&(w * 3.0));
    let err = (p.state().rotation() - expect).norm();
    assert!(err < 1.2e-11, "{err:e}"); // measured 6.9e-12
}

#[test]
fn free_fall_is_g() {
    let mut x0 = PlantState::at_rest();
    x0.velocity_m_s = Vector3::new(1.0, -2.0, 0.5);
    let mut p = plant(&PlantOptions::ideal(), x0);
    let g = 9.80665;
    for _ in 0..2000 {
        p.step(&Vector4::zeros());
        let a = p.derivative().acceleration_m_s2;
        assert!((a - Vector3::new(0.0, 0.0, g)).norm() < 1e-12);
    }
    let t = p.time_s();
    assert!((t - 2.0).abs() < 1e-12);
    let x = x0.velocity_m_s * t + Vector3::new(0.0, 0.0, 0.5 * g * t * t);
    assert!(
        (p.state().position_m - x).norm() < 1e-9,
        "{}",
        p.state().position_m
    );
    // An ideal accelerometer in free fall reads zero.
    assert!(p.specific_force_body_m_s2().norm() < 1e-12);
}

#[test]
fn hover_equilibrium_holds() {
    let q = Quadrotor::paper_default();
    let w_h = q.hover_speed_rad_s(9.80665);
    let mut x0 = PlantState::at_rest();
    x0.motor_speed_rad_s = Vector4::repeat(w_h);
    let mut p = plant(&PlantOptions::ideal(), x0);
    let pwm = Vector4::repeat(q.pwm_of_speed(w_h));
    for _ in 0..2000 {
        p.step(&pwm);
    }
    let s = p.state();
    // Measured exactly 0 (an exact equilibrium); the bounds are rounding margins.
    assert!(s.position_m.norm() < 1e-12, "drift {}", s.position_m.norm());
    assert!(s.body_rate_rad_s.norm() < 1e-12);
    assert!((s.motor_speed_rad_s - Vector4::repeat(w_h)).norm() < 1e-9);
    // Accelerometer at hover: −g along b_z.
    assert!((p.specific_force_body_m_s2() - Vector3::new(0.0, 0.0, -9.80665)).norm() < 1e-12);
}

#[test]
fn rotor_spin_up_reacts_on_yaw_as_row_3_of_g2() {
    // Motors 1 and 3 (clockwise from above) accelerate: the body yaws negatively (−J_rz ω̇).
    let q = Quadrotor::paper_default();
    let w_h = q.hover_speed_rad_s(9.80665);
    let mut x0 = PlantState::at_rest();
    x0.motor_speed_rad_s = Vector4::repeat(w_h);
    let mut p = plant(&PlantOptions::ideal(), x0);
    let z_h = q.pwm_of_speed(w_h);
    let z_up = q.pwm_of_speed(w_h + 300.0);
    p.step(&Vector4::new(z_up, z_h, z_up, z_h));
    let d = p.derivative();
    let params = &p.dynamics().params;
    // Drag torque grows negative too; at the first step the reaction dominates.
    let w = p.state().motor_speed_rad_s;
    let drag =
        params.k_mu_z_nm_s2_rad2[0] * (-w[0] * w[0] + w[1] * w[1] - w[2] * w[2] + w[3] * w[3]);
    let reaction = -params.j_rz_kg_m2
        * (d.motor_acceleration_rad_s2[0] - d.motor_acceleration_rad_s2[1]
            + d.motor_acceleration_rad_s2[2]
            - d.motor_acceleration_rad_s2[3]);
    assert!(reaction < 0.0 && reaction.abs() > drag.abs());
    let expect = (drag + reaction) / params.inertia_kg_m2[(2, 2)];
    assert!((d.angular_acceleration_rad_s2.z - expect).abs() < 1e-9 * expect.abs());
}

#[test]
fn rope_pull_is_felt_by_the_accelerometer() {
    let q = Quadrotor::paper_default();
    let w_h = q.hover_speed_rad_s(9.80665);
    let mut x0 = PlantState::at_rest();
    x0.motor_speed_rad_s = Vector4::repeat(w_h);
    let mut o = PlantOptions::ideal();
    o.disturbances.push(Disturbance::rope_pull(
        0.5,
        1.0,
        Vector3::new(2.0, 0.0, 0.0),
    ));
    let mut p = plant(&o, x0);
    let pwm = Vector4::repeat(q.pwm_of_speed(w_h));
    for _ in 0..600 {
        p.step(&pwm);
    }
    let m = p.dynamics().params.mass_kg;
    let f = p.specific_force_body_m_s2();
    assert!((f.x - 2.0 / m).abs() < 1e-12, "{f}"); // measured 0; rounding margin
    for _ in 0..600 {
        p.step(&pwm);
    }
    assert!(p.specific_force_body_m_s2().x.abs() < 1e-12); // measured 0; rounding margin
}

/// The RK4 tableau in time: the stages sit at t, t + h/2 (twice) and t + h with weights 1, 2, 2,
/// 1 (/6). A force switched on only over a window that contains one set of stages adds exactly
/// those stages' share of h·F/m to the velocity of one step: (2 + 2)/6 for a window around the
/// midpoint, 1/6 for one around t + h, 1/6 for one around t (motors off, ideal plant; the
/// difference to the same step without the force).
#[test]
fn rk4_stages_sample_a_force_at_t_the_midpoint_and_t_plus_h() {
    use indi_sim::dynamics::HeldInputs;
    let (h, f) = (0.01, Vector3::new(3.0, -1.0, 2.0));
    let x0 = PlantState::at_rest();
    let u = HeldInputs {
        omega_ss_rad_s: Vector4::zeros(),
        wind_m_s: Vector3::zeros(),
    };
    let step = |window: Option<(f64, f64)>| {
        let mut o = PlantOptions::ideal();
        if let Some((a, b)) = window {
            o.disturbances.push(Disturbance::rope_pull(a, b, f));
        }
        let p = plant(&o, x0);
        (
            p.dynamics().rk4_step(0.0, &x0, &u, h).velocity_m_s,
            p.dynamics().params.mass_kg,
        )
    };
    let (v0, m) = step(None);
    for (window, share) in [
        ((0.3 * h, 0.7 * h), 4.0 / 6.0),
        ((0.9 * h, 2.0 * h), 1.0 / 6.0),
        ((-1.0, 0.1 * h), 1.0 / 6.0),
    ] {
        let (v, _) = step(Some(window));
        let want = f * (share * h / m);
        assert!(
            (v - v0 - want).norm() < 1e-15,
            "{window:?}: {} vs {want}",
            v - v0
        );
    }
}

/// The aerodynamic coefficients are checked when a plant is built: a negative or non-finite one
/// is refused by its name (each field of `AeroOptions` in turn).
#[test]
fn bad_aero_coefficients_are_refused_by_name() {
    use indi_sim::SimError;
    type Set = fn(&mut PlantOptions);
    let cases: [(Set, &str); 5] = [
        (
            |o| o.aero.rotor_drag_per_s.y = -0.1,
            "aero.rotor_drag_per_s",
        ),
        (|o| o.aero.body_cd_a_m2 = f64::NAN, "aero.body_cd_a_m2"),
        (
            |o| o.aero.drag_plate_cd_a_m2 = -1.0,
            "aero.drag_plate_cd_a_m2",
        ),
        (
            |o| o.aero.air_density_kg_m3 = -1.2,
            "aero.air_density_kg_m3",
        ),
        (
            |o| o.aero.moment_damping_nm_s_rad.z = f64::INFINITY,
            "aero.moment_damping_nm_s_rad",
        ),
    ];
    for (set, name) in cases {
        let mut o = PlantOptions::default();
        set(&mut o);
        let q = Quadrotor::paper_default();
        let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
        match Plant::new(p, &o, q.params(), PlantState::at_rest(), 1) {
            Err(SimError::InvalidArgument { name: got, .. }) => assert_eq!(got, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// `set_state` replaces the state (the time stays); the battery draws more current while the
/// motors hold hover than at rest (battery sag on).
#[test]
fn set_state_replaces_the_state_and_the_battery_draws_current_in_hover() {
    let q = Quadrotor::paper_default();
    let w_h = q.hover_speed_rad_s(9.80665);
    let mut o = PlantOptions::ideal();
    o.battery_sag = true;
    let mut p = plant(&o, PlantState::at_rest());
    let mut s = PlantState::at_rest();
    s.position_m = Vector3::new(1.0, 2.0, -3.0);
    s.motor_speed_rad_s = Vector4::repeat(w_h);
    p.set_state(s);
    assert_eq!(p.state().position_m, s.position_m);
    let pwm = Vector4::repeat(q.pwm_of_speed(w_h));
    for _ in 0..100 {
        p.step(&pwm);
    }
    let mut rest = plant(&o, PlantState::at_rest());
    rest.step(&Vector4::zeros());
    let (hover, idle) = (p.battery_current_a(), rest.battery_current_a());
    assert!(hover > idle + 1.0, "hover {hover} A, at rest {idle} A");
}

/// A state is finite only if every field is: a NaN in any one of them makes it non-finite.
#[test]
fn a_nan_in_any_field_makes_the_state_non_finite() {
    let ok = PlantState::at_rest();
    assert!(ok.is_finite());
    let cases: [fn(&mut PlantState); 6] = [
        |s| s.position_m.x = f64::NAN,
        |s| s.velocity_m_s.y = f64::NAN,
        |s| s.attitude.w = f64::NAN,
        |s| s.body_rate_rad_s.z = f64::INFINITY,
        |s| s.motor_speed_rad_s[2] = f64::NAN,
        |s| s.rotor_angle_rad[3] = f64::NAN,
    ];
    for (i, set) in cases.iter().enumerate() {
        let mut s = ok;
        set(&mut s);
        assert!(!s.is_finite(), "field {i}");
    }
}
