//! The pipeline's wiring, tested in Rust on its own (not only through Python): hold-last-valid
//! at values that differ from the construction defaults, the reference channel's validation,
//! the failsafe command and its frozen integrator, and the feedback limit of eq. (17).
use indi_core::pipeline::channel;
use indi_core::{
    ControlOutput, Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor,
};
use nalgebra::{Matrix3, Rotation3, Vector3, Vector4};

const G: f64 = 9.80665;

fn controller(cfg: ControllerConfig<f64>) -> Controller<f64> {
    Controller::new(Quadrotor::paper_default(), Gains::paper_default(), cfg).unwrap()
}

/// A measurement away from hover and from every construction default (tilted, turning,
/// accelerating, motors uneven), so that holding a channel differs from resetting it.
fn busy_measurement(q: &Quadrotor<f64>, k: usize) -> Measurement<f64> {
    let s = k as f64 * 0.01;
    let w = q.hover_speed_rad_s(G);
    Measurement {
        position_m: Vector3::new(0.3 + s, -0.2, -1.1),
        velocity_m_s: Vector3::new(1.2, -0.4 + s, 0.1),
        rotation: Rotation3::from_euler_angles(0.2, -0.15 + s, 0.7).into_inner(),
        gyro_rad_s: Vector3::new(0.4, -0.3, 0.2 + s),
        accel_m_s2: Vector3::new(1.5, -0.8, -G - 0.5 + s),
        motor_speeds_rad_s: Vector4::new(w * 1.05, w * 0.97, w * 1.02, w * (0.99 + s)),
        mocap_age_s: 0.0,
    }
}

fn moving_reference(k: usize) -> FlatOutput<f64> {
    let t = k as f64 * 0.002;
    let mut r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.6 + 0.5 * t);
    r.velocity_m_s = Vector3::new(1.0, -0.5, 0.0);
    r.acceleration_m_s2 = Vector3::new(2.0, 1.0, -0.5);
    r.jerk_m_s3 = Vector3::new(-3.0, 2.0, 0.5);
    r.snap_m_s4 = Vector3::new(10.0, -5.0, 1.0);
    r.yaw_rate_rad_s = 0.5;
    r
}

/// Every output but the validity status, bit for bit.
fn same_command(a: &ControlOutput<f64>, b: &ControlOutput<f64>) -> bool {
    let mut a = *a;
    a.status.invalid_inputs = b.status.invalid_inputs;
    a.status.invalid_count = b.status.invalid_count;
    a == *b
}

/// The status bits are an interface (the Python bindings and the flight log read them): one bit
/// per channel, in the documented order.
#[test]
fn channel_bits_are_the_documented_layout() {
    use channel::*;
    let bits = [POSITION, VELOCITY, ROTATION, GYRO, ACCEL, MOTORS, REFERENCE];
    assert_eq!(bits, [1, 2, 4, 8, 16, 32, 64]);
}

/// Latency compensation is wired with the held sample's whole age, calibrated latency plus
/// `mocap_age_s`: at constant velocity the estimate leads the sample by v (latency + age).
#[test]
fn latency_row_propagates_over_latency_plus_sample_age() {
    let mut cfg = ControllerConfig::default_for_rate(500.0);
    cfg.mocap_latency_s = 0.010;
    cfg.mocap_velocity_lag_s = 0.0;
    let mut c = controller(cfg);
    let v = Vector3::new(1.0, -0.5, 0.2);
    let mut m = Measurement {
        position_m: Vector3::new(0.0, 0.0, -1.0),
        velocity_m_s: v,
        rotation: Matrix3::identity(),
        gyro_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::new(0.0, 0.0, -G),
        motor_speeds_rad_s: Vector4::repeat(Quadrotor::paper_default().hover_speed_rad_s(G)),
        mocap_age_s: 0.0,
    };
    let r = FlatOutput::hover(Vector3::new(0.0, 0.0, -1.0), 0.0);
    for _ in 0..20 {
        c.step(&m, &r);
    }
    m.mocap_age_s = 0.004;
    let out = c.step(&m, &r);
    assert!(!out.status.latency_uncompensated);
    let want = m.position_m + v * 0.014;
    assert!(
        (out.position_est_m - want).norm() < 1e-12,
        "{} vs {want}",
        out.position_est_m
    );
}

#[test]
fn each_invalid_channel_holds_its_last_valid_value() {
    let q = Quadrotor::paper_default();
    type Corrupt = fn(&mut Measurement<f64>);
    let bad_measurements: [(u8, Corrupt); 6] = [
        (channel::POSITION, |m| m.position_m[1] = f64::NAN),
        (channel::VELOCITY, |m| m.velocity_m_s[2] = f64::INFINITY),
        (channel::ROTATION, |m| {
            m.rotation = Matrix3::identity() * 2.0
        }),
        (channel::GYRO, |m| m.gyro_rad_s[0] = 1e3),
        (channel::ACCEL, |m| m.accel_m_s2[0] = f64::NAN),
        (channel::MOTORS, |m| {
            m.motor_speeds_rad_s[3] = -f64::INFINITY
        }),
    ];
    for (bit, corrupt) in bad_measurements {
        let mut held = controller(ControllerConfig::default_for_rate(500.0));
        let mut twin = controller(ControllerConfig::default_for_rate(500.0));
        for k in 0..40 {
            held.step(&busy_measurement(&q, k), &moving_reference(k));
            twin.step(&busy_measurement(&q, k), &moving_reference(k));
        }
        // The twin sees the held value itself; the other one sees the corrupted channel (the
        // remaining channels move on in both).
        let last = busy_measurement(&q, 39);
        let mut m = busy_measurement(&q, 40);
        let mut m_twin = m;
        corrupt(&mut m);
        match bit {
            channel::POSITION => m_twin.position_m = last.position_m,
            channel::VELOCITY => m_twin.velocity_m_s = last.velocity_m_s,
            channel::ROTATION => m_twin.rotation = last.rotation,
            channel::GYRO => m_twin.gyro_rad_s = last.gyro_rad_s,
            channel::ACCEL => m_twin.accel_m_s2 = last.accel_m_s2,
            _ => m_twin.motor_speeds_rad_s = last.motor_speeds_rad_s,
        }
        let mut defaulted = twin.clone();
        let a = held.step(&m, &moving_reference(40));
        let b = twin.step(&m_twin, &moving_reference(40));
        assert_eq!(a.status.invalid_inputs, bit);
        assert_eq!(b.status.invalid_inputs, 0);
        assert!(same_command(&a, &b), "channel {bit:#b} is not held");
        // ...and holding is not resetting: the construction default gives another command.
        let mut fresh = busy_measurement(&q, 40);
        match bit {
            channel::POSITION => fresh.position_m = Vector3::zeros(),
            channel::VELOCITY => fresh.velocity_m_s = Vector3::zeros(),
            channel::ROTATION => fresh.rotation = Matrix3::identity(),
            channel::GYRO => fresh.gyro_rad_s = Vector3::zeros(),
            channel::ACCEL => fresh.accel_m_s2 = Vector3::new(0.0, 0.0, -G),
            _ => fresh.motor_speeds_rad_s = Vector4::repeat(q.hover_speed_rad_s(G)),
        }
        let c = defaulted.step(&fresh, &moving_reference(40));
        assert!(
            !same_command(&a, &c),
            "channel {bit:#b}: held and construction default give the same command"
        );
    }
}

#[test]
fn an_invalid_reference_is_flagged_and_held() {
    let q = Quadrotor::paper_default();
    for field in 0..8 {
        let mut held = controller(ControllerConfig::default_for_rate(500.0));
        let mut twin = controller(ControllerConfig::default_for_rate(500.0));
        for k in 0..20 {
            held.step(&busy_measurement(&q, k), &moving_reference(k));
            twin.step(&busy_measurement(&q, k), &moving_reference(k));
        }
        let mut r = moving_reference(20);
        match field {
            0 => r.position_m[0] = f64::NAN,
            1 => r.velocity_m_s[1] = f64::NAN,
            2 => r.acceleration_m_s2[2] = f64::INFINITY,
            3 => r.jerk_m_s3[0] = f64::NAN,
            4 => r.snap_m_s4[1] = f64::NAN,
            5 => r.yaw_rad = f64::NAN,
            6 => r.yaw_rate_rad_s = f64::NAN,
            _ => r.yaw_acc_rad_s2 = f64::NEG_INFINITY,
        }
        let m = busy_measurement(&q, 20);
        let a = held.step(&m, &r);
        let b = twin.step(&m, &moving_reference(19));
        assert_eq!(a.status.invalid_inputs, channel::REFERENCE, "field {field}");
        assert!(
            same_command(&a, &b),
            "field {field}: the reference is not held"
        );
        assert!(a.pwm.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn failsafe_applies_the_hover_command_and_freezes_the_integrator() {
    let q = Quadrotor::paper_default();
    let cfg = ControllerConfig::default_for_rate(500.0);
    let mut c = controller(cfg);
    // Motors slower than commanded: the eq. (35) integrator winds up.
    for k in 0..100 {
        let mut m = busy_measurement(&q, 0);
        m.motor_speeds_rad_s *= 0.9;
        c.step(&m, &moving_reference(k));
    }
    let wound = *c.motor_integrals();
    assert!(wound.norm() > 0.2, "{wound}"); // measured 0.347 (was > 1e-3)
    let w_h = q.hover_speed_rad_s(G);
    let mut bad = busy_measurement(&q, 0);
    bad.gyro_rad_s[1] = f64::NAN;
    let mut failsafe_steps = 0;
    let mut wound = wound;
    for k in 0..cfg.max_invalid_steps as usize + 10 {
        let out = c.step(&bad, &moving_reference(100 + k));
        if !out.status.failsafe {
            wound = *c.motor_integrals(); // still integrating while invalid, before the failsafe
        }
        if out.status.failsafe {
            failsafe_steps += 1;
            assert_eq!(out.motor_speed_cmd_rad_s, Vector4::repeat(w_h));
            assert_eq!(
                *c.motor_integrals(),
                wound,
                "the integrator moved in failsafe"
            );
            for i in 0..4 {
                let expect =
                    (q.pwm_of_speed(w_h) + wound[i]).clamp(q.params().pwm_min, q.params().pwm_max);
                assert!(
                    (out.pwm[i] - expect).abs() < 1e-12,
                    "{} vs {expect}",
                    out.pwm[i]
                );
            }
        } else {
            assert!(k < cfg.max_invalid_steps as usize);
        }
    }
    assert_eq!(failsafe_steps, 11);
    // One valid step ends it.
    let out = c.step(&busy_measurement(&q, 0), &moving_reference(200));
    assert!(!out.status.failsafe && out.status.invalid_count == 0);
}

#[test]
fn the_feedback_limit_of_eq17_is_wired() {
    let q = Quadrotor::paper_default();
    let r = FlatOutput::hover(Vector3::new(0.0, 0.0, -1.0), 0.0);
    let mut m = busy_measurement(&q, 0);
    m.position_m = Vector3::new(3.0, -2.0, -1.0); // 3.6 m off: K_x alone asks for far more
    for (limit, expect_limited) in [(8.0, true), (2.5, true), (f64::INFINITY, false)] {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.max_feedback_accel_m_s2 = limit;
        let out = controller(cfg).step(&m, &r);
        let fb = (out.accel_cmd_m_s2 - r.acceleration_m_s2).norm();
        if expect_limited {
            assert!((fb - limit).abs() < 1e-14, "limit {limit}: feedback {fb}");
        // measured 4.4e-16
        } else {
            assert!(fb > 80.0, "no limit: feedback {fb}"); // measured 146
        }
    }
}

/// On the hover reference at (0.3, −0.2, −1) m, heading 0.7 rad, level and at rest, but with the
/// motors, gyro and accelerometer moving: what the estimators learn from without saturating.
#[cfg(feature = "adaptive")]
fn exciting_measurement(q: &Quadrotor<f64>, k: usize) -> Measurement<f64> {
    let t = k as f64 * 0.3;
    let w = q.hover_speed_rad_s(G);
    Measurement {
        position_m: Vector3::new(0.3, -0.2, -1.0),
        velocity_m_s: Vector3::zeros(),
        rotation: Rotation3::from_euler_angles(0.0, 0.0, 0.7).into_inner(),
        gyro_rad_s: Vector3::new(0.1 * (1.1 * t).sin(), 0.1 * (0.7 * t).cos(), 0.0),
        accel_m_s2: Vector3::new(0.0, 0.0, -G + 0.5 * (0.9 * t).sin()),
        motor_speeds_rad_s: Vector4::from_fn(|i, _| w * (1.0 + 0.05 * (t + i as f64 * 1.7).sin())),
        mocap_age_s: 0.0,
    }
}

/// Adaptive INDI freezes after a step in which the motors saturated (the previous step's
/// saturation bits), and learns otherwise: the same exciting measurements, with a reference the
/// motors can follow and with one they cannot (10 g up).
#[cfg(feature = "adaptive")]
#[test]
fn adaptation_learns_unless_the_motors_saturate() {
    use indi_core::adaptive::AdaptiveConfig;
    let q = Quadrotor::paper_default();
    let cfg = ControllerConfig {
        adapt_effectiveness: true,
        adaptive: AdaptiveConfig {
            settle_steps: 0,
            window_steps: 2,
            ..AdaptiveConfig::default_settings()
        },
        ..ControllerConfig::default_for_rate(500.0)
    };
    let exciting = |k: usize| exciting_measurement(&q, k);
    // An invalid input channel (held at its last value) freezes the estimator for that step.
    {
        let mut c = controller(cfg);
        let r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.7);
        let mut prev = c.step(&exciting(0), &r);
        let mut moved_on_valid = false;
        for k in 1..400 {
            let mut m = exciting(k);
            let invalid = k % 7 == 0;
            if invalid {
                m.gyro_rad_s[1] = f64::NAN;
            }
            let out = c.step(&m, &r);
            if invalid {
                assert_eq!(out.status.invalid_inputs, channel::GYRO);
                assert_eq!(out.effectiveness_est, prev.effectiveness_est, "step {k}");
            } else {
                moved_on_valid |= out.effectiveness_est != prev.effectiveness_est;
            }
            prev = out;
        }
        assert!(moved_on_valid, "the estimator never learnt");
    }
    for up_m_s2 in [0.0, 100.0] {
        let mut c = controller(cfg);
        let mut r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.7);
        r.acceleration_m_s2.z = -up_m_s2;
        let mut prev = c.step(&exciting(0), &r);
        let (mut frozen_steps, mut saturated_steps) = (0, 0);
        for k in 1..400 {
            let out = c.step(&exciting(k), &r);
            if prev.status.saturated_motors != 0 || prev.status.pwm_saturated != 0 {
                assert_eq!(out.effectiveness_est, prev.effectiveness_est, "step {k}");
                frozen_steps += 1;
            }
            saturated_steps += usize::from(out.status.saturated_motors != 0);
            prev = out;
        }
        let moved = (prev.effectiveness_est - Vector4::repeat(1.0)).abs().max();
        if up_m_s2 == 0.0 {
            assert_eq!(saturated_steps, 0);
            assert!(moved > 1e-3, "did not learn: {:?}", prev.effectiveness_est);
        } else {
            assert!(frozen_steps > 200, "{frozen_steps} frozen steps");
        }
    }
}

/// The motor time constants are reported, not used: with their estimate switched off every other
/// output is bit for bit the same, and the estimate stays at the model's τ_m.
#[cfg(feature = "adaptive")]
#[test]
fn the_motor_time_constant_estimate_does_not_feed_back() {
    use indi_core::adaptive::AdaptiveConfig;
    let q = Quadrotor::paper_default();
    let with = |estimate_motor_lag: bool| ControllerConfig {
        adapt_effectiveness: true,
        adaptive: AdaptiveConfig {
            estimate_motor_lag,
            ..AdaptiveConfig::default_settings()
        },
        ..ControllerConfig::default_for_rate(500.0)
    };
    let (mut on, mut off) = (controller(with(true)), controller(with(false)));
    let tau_m = q.params().motor_time_constant_s;
    let r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.7);
    let mut moved = false;
    for k in 0..1500 {
        let m = exciting_measurement(&q, k);
        let (a, mut b) = (on.step(&m, &r), off.step(&m, &r));
        assert_eq!(b.motor_time_constant_est_s, Vector4::repeat(tau_m));
        moved |= a.motor_time_constant_est_s != b.motor_time_constant_est_s;
        b.motor_time_constant_est_s = a.motor_time_constant_est_s;
        assert_eq!(a, b, "step {k}");
    }
    assert!(
        moved,
        "the estimate never moved: the comparison was of constants"
    );
}

/// The motor time constants are frozen while the effectiveness estimator settles after
/// construction: with 1400 settling steps of exciting measurements the estimate stays at the
/// model's τ_m throughout (it moves within 1500 steps when settling takes the default 250), and
/// it moves once settling is over.
#[cfg(feature = "adaptive")]
#[test]
fn the_motor_time_constants_are_frozen_while_settling() {
    use indi_core::adaptive::AdaptiveConfig;
    let q = Quadrotor::paper_default();
    let mut c = controller(ControllerConfig {
        adapt_effectiveness: true,
        adaptive: AdaptiveConfig {
            settle_steps: 1400,
            ..AdaptiveConfig::default_settings()
        },
        ..ControllerConfig::default_for_rate(500.0)
    });
    let tau_m = Vector4::repeat(q.params().motor_time_constant_s);
    let r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.7);
    for k in 0..1400 {
        let out = c.step(&exciting_measurement(&q, k), &r);
        assert_eq!(out.motor_time_constant_est_s, tau_m, "step {k}");
    }
    let moved = (1400..3000).any(|k| {
        c.step(&exciting_measurement(&q, k), &r)
            .motor_time_constant_est_s
            != tau_m
    });
    assert!(moved, "the estimate never moved after settling");
}

/// An invalid input channel freezes the motor time constants as it freezes the effectiveness,
/// also when the failsafe is far off: with the gyro NaN on every step (held, so the motor row
/// stays exciting) and 10⁶ invalid steps allowed before the failsafe, the estimate stays at the
/// model's τ_m for the 1500 steps in which it moves with a valid gyro.
#[cfg(feature = "adaptive")]
#[test]
fn an_invalid_channel_freezes_the_motor_time_constants() {
    use indi_core::adaptive::AdaptiveConfig;
    let q = Quadrotor::paper_default();
    let mut c = controller(ControllerConfig {
        adapt_effectiveness: true,
        max_invalid_steps: 1_000_000,
        adaptive: AdaptiveConfig::default_settings(),
        ..ControllerConfig::default_for_rate(500.0)
    });
    let tau_m = Vector4::repeat(q.params().motor_time_constant_s);
    let r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.7);
    for k in 0..1500 {
        let mut m = exciting_measurement(&q, k);
        m.gyro_rad_s.y = f64::NAN;
        let out = c.step(&m, &r);
        assert_eq!(out.status.invalid_inputs, channel::GYRO, "step {k}");
        assert!(!out.status.failsafe, "step {k}");
        assert_eq!(out.motor_time_constant_est_s, tau_m, "step {k}");
    }
}

/// Eq. (31) at steady state, through the whole LPF row (alignment delay lines and filters):
/// with constant gyro, accelerometer and motor speeds, Ω̇_f → 0 and
/// μ_ext = −μ_f + Ω × JΩ with μ_f the moment rows of G1 ω² (closed form from the model). Each
/// gyro axis reaches its own filter channel, with and without an alignment delay.
#[test]
fn eq31_at_steady_state_sees_each_gyro_axis() {
    let q = Quadrotor::paper_default();
    let w = Vector4::new(1300.0, 1420.0, 1380.0, 1450.0);
    let gyro = Vector3::new(0.4, -0.3, 0.2);
    let j = q.inertia();
    let mu_f = (q.g1() * w.component_mul(&w))
        .fixed_rows::<3>(0)
        .into_owned();
    let want = -mu_f + gyro.cross(&(j * gyro));
    for (imu_delay_s, encoder_delay_s) in [(0.0, 0.0), (0.0, 0.004), (0.003, 0.0)] {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.imu_delay_s = imu_delay_s;
        cfg.encoder_delay_s = encoder_delay_s;
        let mut c = controller(cfg);
        let m = Measurement {
            position_m: Vector3::new(0.0, 0.0, -1.0),
            velocity_m_s: Vector3::zeros(),
            rotation: Matrix3::identity(),
            gyro_rad_s: gyro,
            accel_m_s2: Vector3::new(0.0, 0.0, -G),
            motor_speeds_rad_s: w,
            mocap_age_s: 0.0,
        };
        let r = FlatOutput::hover(Vector3::new(0.0, 0.0, -1.0), 0.0);
        let mut out = c.step(&m, &r);
        for _ in 0..400 {
            out = c.step(&m, &r);
        }
        let e = (out.mu_ext_est_nm - want).norm();
        assert!(
            e < 1e-9 * want.norm(),
            "delays {imu_delay_s} {encoder_delay_s}: {} vs {want}",
            out.mu_ext_est_nm
        );
    }
}

/// The motor-speed channel's plausibility limit is 10 ω_max: a reading above ω_max (an
/// encoder glitch, or a motor briefly over speed) is still a measurement; ten times it is not.
#[test]
fn motor_speeds_are_refused_only_beyond_ten_times_the_maximum() {
    let q = Quadrotor::paper_default();
    let w_max = q.omega_bounds().1;
    let mut c = controller(ControllerConfig::default_for_rate(500.0));
    let mut m = busy_measurement(&q, 0);
    m.motor_speeds_rad_s[2] = 3.0 * w_max;
    assert_eq!(c.step(&m, &moving_reference(0)).status.invalid_inputs, 0);
    m.motor_speeds_rad_s[2] = 10.5 * w_max;
    assert_eq!(
        c.step(&m, &moving_reference(1)).status.invalid_inputs,
        channel::MOTORS
    );
}

/// With linear INDI off the thrust direction is the model's (eq. 20 as `a_c − g i_z`), also
/// when `measured_thrust_direction` is on (it refines the incremental law only): a different
/// accelerometer reading then changes neither the thrust vector nor the attitude command (the
/// f̂_ext feed-forward, which reads the accelerometer, is off here).
#[test]
fn without_linear_indi_the_accelerometer_does_not_steer_the_attitude() {
    let q = Quadrotor::paper_default();
    let mut cfg = ControllerConfig::default_for_rate(500.0);
    cfg.features.linear_indi = false;
    cfg.features.flatness_with_f_ext = false;
    assert!(cfg.features.measured_thrust_direction);
    let (mut a, mut b) = (controller(cfg), controller(cfg));
    for k in 0..50 {
        let m = busy_measurement(&q, k);
        let mut m_off = m;
        m_off.accel_m_s2 += Vector3::new(2.0, -1.0, 0.5);
        let (oa, ob) = (
            a.step(&m, &moving_reference(k)),
            b.step(&m_off, &moving_reference(k)),
        );
        assert_eq!(
            oa.thrust_vector_cmd_m_s2, ob.thrust_vector_cmd_m_s2,
            "step {k}"
        );
        assert_eq!(oa.attitude_cmd, ob.attitude_cmd, "step {k}");
    }
}

/// The heading chart follows the reference's own thrust vector a_ref − g i_z: a reference
/// accelerating at (5, 0, 15) m/s² (down, faster than gravity) points the body z axis 136°
/// from down, beyond the 120° switch, so the quaternion law's chart is the south one.
#[test]
fn the_heading_chart_follows_the_reference_thrust_vector() {
    use indi_core::hopf::Chart;
    let q = Quadrotor::paper_default();
    let mut c = controller(ControllerConfig::default_for_rate(500.0));
    let mut r = FlatOutput::hover(Vector3::new(0.0, 0.0, -1.0), 0.0);
    r.acceleration_m_s2 = Vector3::new(5.0, 0.0, 15.0);
    c.step(&busy_measurement(&q, 0), &r);
    assert_eq!(c.heading().chart(), Chart::South);
}
