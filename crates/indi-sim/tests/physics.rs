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

/// The aerodynamic and wind coefficients, the motor and actuator settings and the scheduled
/// disturbances are checked when a plant is built: a negative, non-finite or out-of-range
/// value is refused by its name (each field of `AeroOptions`, `WindOptions` and `Disturbance`
/// in turn; a disturbance must also end after it starts).
#[test]
fn bad_plant_options_are_refused_by_name() {
    use indi_sim::SimError;
    type Set = fn(&mut PlantOptions);
    fn pull() -> Disturbance {
        Disturbance::rope_pull(1.0, 2.0, Vector3::new(1.0, 0.0, 0.0))
    }
    let cases: [(Set, &str); 14] = [
        (
            |o| {
                o.disturbances.push(Disturbance {
                    t_start_s: f64::NAN,
                    ..pull()
                })
            },
            "disturbance.t_start_s",
        ),
        (
            |o| {
                o.disturbances.push(Disturbance {
                    t_end_s: 0.5,
                    ..pull()
                })
            },
            "disturbance.t_end_s",
        ),
        (
            |o| {
                o.disturbances.push(Disturbance {
                    force_inertial_n: Vector3::new(0.0, f64::INFINITY, 0.0),
                    ..pull()
                })
            },
            "disturbance.force_inertial_n",
        ),
        (
            |o| {
                o.disturbances.push(Disturbance {
                    moment_body_nm: Vector3::new(0.0, 0.0, f64::NAN),
                    ..pull()
                })
            },
            "disturbance.moment_body_nm",
        ),
        (
            |o| o.motor_tau_speed_exponent = 3.0,
            "motor_tau_speed_exponent",
        ),
        (|o| o.wind.mean_m_s.x = f64::NAN, "wind.mean_m_s"),
        (|o| o.wind.gust_sigma_m_s.z = -0.1, "wind.gust_sigma_m_s"),
        (
            |o| o.wind.gust_correlation_time_s = 0.0,
            "wind.gust_correlation_time_s",
        ),
        (|o| o.actuator_delay_s = 1.0 + 1e-9, "actuator_delay_s"),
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
            Err(
                SimError::InvalidArgument { name: got, .. }
                | SimError::OutOfRange { name: got, .. },
            ) => {
                assert_eq!(got, name)
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // The error's Debug form is its message (a Diverged error would otherwise print its log).
    let e = SimError::InvalidArgument {
        name: "actuator_delay_s",
        value: 2.0,
    };
    assert_eq!(
        format!("{e:?}"),
        "SimError(invalid argument actuator_delay_s = 2)"
    );
    // The ranges' closed ends are accepted: an actuator delay of exactly 1 s, a speed exponent
    // of exactly 2.
    let o = PlantOptions {
        actuator_delay_s: 1.0,
        motor_tau_speed_exponent: 2.0,
        ..PlantOptions::default()
    };
    o.validate().unwrap();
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
    // A 4S pack near 90 % charge: its terminal voltage lies between 3.3 and 4.2 V per cell, lower
    // under the hover's current.
    let (v_hover, v_idle) = (p.battery_voltage_v(), rest.battery_voltage_v());
    assert!(
        v_hover > 13.2 && v_hover < v_idle && v_idle < 16.8,
        "{v_hover} {v_idle}"
    );
    // The state of charge starts at the default 0.90 and the hover drains it faster.
    let (soc_hover, soc_idle) = (p.battery_soc(), rest.battery_soc());
    assert!(
        soc_idle <= 0.9 && soc_idle > 0.9 - 1e-6 && soc_hover < soc_idle && soc_hover > 0.89,
        "{soc_hover} {soc_idle}"
    );
}

/// `Plant::derivative` uses the wind of the coming step, as `acceleration_m_s2` does (what the
/// accelerometer reads is the plant's own v̇): with gusts and body drag the two agree at every
/// step.
#[test]
fn the_derivative_sees_the_current_wind() {
    let q = Quadrotor::paper_default();
    let mut o = PlantOptions::ideal();
    o.gusts = true;
    o.constant_wind = true;
    o.body_drag = true;
    let mut p = plant(&o, PlantState::at_rest());
    assert_eq!(p.dt_s(), 1.0 / o.plant_rate_hz);
    // The ideal plant's motors are the constant first-order model, the default's are shaped.
    assert!(p.dynamics().motor_shape().is_none());
    let shaped = plant(&PlantOptions::default(), PlantState::at_rest());
    let m = shaped
        .dynamics()
        .motor_shape()
        .expect("the default plant shapes its motors");
    assert!(m.tau_s(1000.0, false) > m.tau_s(1000.0, true));
    let pwm = Vector4::repeat(q.pwm_of_speed(q.hover_speed_rad_s(9.80665)));
    let mut moved = 0.0;
    let mut w_prev = p.wind_m_s();
    for _ in 0..200 {
        p.step(&pwm);
        moved += (p.wind_m_s() - w_prev).norm();
        w_prev = p.wind_m_s();
        let (d, a) = (p.derivative().acceleration_m_s2, p.acceleration_m_s2());
        assert!((d - a).norm() <= 1e-12 * a.norm().max(1.0), "{d} vs {a}");
    }
    assert!(moved > 1e-3, "the gusts must move the wind: {moved}");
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

/// RK4 renormalises the attitude quaternion after each step, and leaves a zero quaternion (a
/// degenerate state, no rotation to recover) as it is instead of dividing by its zero norm, and
/// a non-finite one non-finite.
#[test]
fn rk4_renormalises_the_attitude_and_leaves_a_zero_one_finite() {
    use indi_sim::dynamics::HeldInputs;
    let p = plant(&PlantOptions::ideal(), PlantState::at_rest());
    let u = HeldInputs {
        omega_ss_rad_s: Vector4::repeat(1000.0),
        wind_m_s: Vector3::zeros(),
    };
    let mut x = PlantState::at_rest();
    x.body_rate_rad_s = Vector3::new(3.0, -2.0, 1.0);
    let next = p.dynamics().rk4_step(0.0, &x, &u, 0.01);
    assert!(
        (next.attitude.norm() - 1.0).abs() < 1e-15,
        "{}",
        next.attitude.norm()
    );
    x.attitude = nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0);
    let next = p.dynamics().rk4_step(0.0, &x, &u, 0.01);
    assert!(next.is_finite(), "{next:?}");
    assert_eq!(next.attitude.norm(), 0.0);
    // A non-finite attitude stays non-finite (dividing by an infinite norm would hide it).
    x.attitude = nalgebra::Quaternion::new(f64::INFINITY, 0.0, 0.0, 0.0);
    let next = p.dynamics().rk4_step(0.0, &x, &u, 0.01);
    assert!(!next.attitude.norm().is_finite(), "{:?}", next.attitude);
}

/// A scheduled body moment enters Euler's equation with its sign: at rest (no rate, no
/// gyroscopic or aerodynamic moment, motors off) one RK4 step adds h·J⁻¹μ to the body rate.
#[test]
fn a_scheduled_moment_accelerates_the_body_by_j_inverse_mu() {
    use indi_sim::dynamics::HeldInputs;
    let mu = Vector3::new(0.02, -0.01, 0.005);
    let mut o = PlantOptions::ideal();
    o.disturbances.push(Disturbance {
        moment_body_nm: mu,
        ..Disturbance::rope_pull(-1.0, 1.0, Vector3::zeros())
    });
    let p = plant(&o, PlantState::at_rest());
    let u = HeldInputs {
        omega_ss_rad_s: Vector4::zeros(),
        wind_m_s: Vector3::zeros(),
    };
    let h = 1e-3;
    let next = p.dynamics().rk4_step(0.0, &PlantState::at_rest(), &u, h);
    let want = p.dynamics().params.inertia_inv * mu * h;
    assert!(
        (next.body_rate_rad_s - want).norm() < 1e-6 * want.norm(),
        "{} vs {want}",
        next.body_rate_rad_s
    );
}

/// A disturbance acts on [t_start, t_end); an empty window (t_start = t_end) is valid and
/// never acts. Active disturbances add up.
#[test]
fn a_disturbance_acts_on_its_window() {
    use indi_sim::disturbance::total_at;
    let d = Disturbance::rope_pull(1.0, 2.0, Vector3::new(1.0, 0.0, 0.0));
    assert_eq!(
        [d.active(0.99), d.active(1.0), d.active(1.99), d.active(2.0)],
        [false, true, true, false]
    );
    let empty = Disturbance::rope_pull(1.0, 1.0, Vector3::new(1.0, 0.0, 0.0));
    empty.validate().unwrap();
    assert!(!empty.active(1.0));
    let twist = Disturbance {
        moment_body_nm: Vector3::new(0.0, 0.0, 0.2),
        ..Disturbance::rope_pull(1.5, 3.0, Vector3::new(0.0, -3.0, 0.0))
    };
    let (f, m) = total_at(&[d, twist, empty], 1.7);
    assert_eq!(
        (f, m),
        (Vector3::new(1.0, -3.0, 0.0), Vector3::new(0.0, 0.0, 0.2))
    );
}

/// `quaternion_of_rotation` gives the unit quaternion of R with w ≥ 0 (its documented sign):
/// over rotations by 0.1–3.1 rad about several axes it reproduces R and keeps w ≥ 0, also where
/// the matrix-to-quaternion conversion picks the other sign.
#[test]
fn quaternion_of_rotation_has_a_non_negative_w_and_reproduces_r() {
    use indi_sim::math::rotation_of_quaternion;
    let axes = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.0, -2.0, 0.5),
        Vector3::new(-0.3, 0.2, -1.0),
    ];
    for a in axes {
        for k in 1..=31 {
            let angle = 0.1 * k as f64;
            let r = *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), angle)
                .matrix();
            let q = quaternion_of_rotation(&r);
            assert!(q.w >= 0.0, "axis {a}, angle {angle}: w = {}", q.w);
            assert!(
                (rotation_of_quaternion(&q) - r).norm() < 1e-12,
                "axis {a}, angle {angle}"
            );
        }
    }
}
