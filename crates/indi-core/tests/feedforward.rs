//! Two properties of the pipeline that only a changed reference or a changed age reveals
//! (cargo-mutants survivors, issue 16): the flatness feed-forward evaluated on the state with the
//! INDI force estimate (README "Where the paper is ambiguous", 3.), and a negative mocap age
//! flagged as uncompensated.
use indi_core::{Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor};
use nalgebra::{Rotation3, Vector3, Vector4};

const G: f64 = 9.80665;

fn controller(cfg: ControllerConfig<f64>) -> Controller<f64> {
    Controller::new(Quadrotor::paper_default(), Gains::paper_default(), cfg).unwrap()
}

/// Tilted, accelerating, with uneven motors: the specific force disagrees with the motors'
/// thrust, so the INDI force estimate f̂_ext is far from 0.
fn measurement(q: &Quadrotor<f64>) -> Measurement<f64> {
    let w = q.hover_speed_rad_s(G);
    Measurement {
        position_m: Vector3::new(0.3, -0.2, -1.1),
        velocity_m_s: Vector3::new(1.2, -0.4, 0.1),
        rotation: Rotation3::from_euler_angles(0.2, -0.15, 0.7).into_inner(),
        gyro_rad_s: Vector3::new(0.4, -0.3, 0.2),
        accel_m_s2: Vector3::new(1.5, -0.8, -G - 2.5),
        motor_speeds_rad_s: Vector4::new(w * 1.05, w * 0.97, w * 1.02, w * 0.99),
        mocap_age_s: 0.0,
    }
}

fn reference(accel: Vector3<f64>) -> FlatOutput<f64> {
    let mut r = FlatOutput::hover(Vector3::new(0.3, -0.2, -1.0), 0.6);
    r.velocity_m_s = Vector3::new(1.0, -0.5, 0.0);
    r.acceleration_m_s2 = accel;
    r.jerk_m_s3 = Vector3::new(-3.0, 2.0, 0.5);
    r.snap_m_s4 = Vector3::new(10.0, -5.0, 1.0);
    r.yaw_rate_rad_s = 0.5;
    r
}

/// With `flatness_with_f_ext`, Ω_ref and Ω̇_ref are those of the disturbance-free feed-forward
/// flown on the reference acceleration a_ref − f̂_ext/m: the same numbers by another route.
#[test]
fn feedforward_with_f_ext_equals_the_shifted_reference() {
    let q = Quadrotor::paper_default();
    let m = measurement(&q);
    let a_ref = Vector3::new(2.0, 1.0, -0.5);
    let mut with = ControllerConfig::default_for_rate(500.0);
    with.features.flatness_with_f_ext = true;
    let mut without = with;
    without.features.flatness_with_f_ext = false;
    let out = controller(with).step(&m, &reference(a_ref));
    let f_ext = out.f_ext_est_n;
    assert!(f_ext.norm() > 1.5, "{f_ext}"); // measured 2.84
    let shifted = controller(without).step(&m, &reference(a_ref - f_ext / q.mass_kg()));
    assert_eq!(shifted.f_ext_est_n, f_ext);
    assert!(
        (out.omega_ref_rad_s - shifted.omega_ref_rad_s).norm() < 1e-9,
        "{} vs {}",
        out.omega_ref_rad_s,
        shifted.omega_ref_rad_s
    );
    // Measured exactly 0; 1e-12 is a rounding margin (was 1e-7).
    assert!((out.omega_ref_dot_rad_s2 - shifted.omega_ref_dot_rad_s2).norm() < 1e-12);
    // And the force estimate matters here: the unshifted reference gives another Ω_ref.
    let plain = controller(without).step(&m, &reference(a_ref));
    assert!((out.omega_ref_rad_s - plain.omega_ref_rad_s).norm() > 0.06); // measured 0.110
}

/// A negative mocap age is invalid even when the configured latency plus the age is positive:
/// the sample is used as it is and flagged, never propagated by latency + age.
#[test]
fn a_negative_mocap_age_is_flagged_not_propagated() {
    let q = Quadrotor::paper_default();
    let mut cfg = ControllerConfig::default_for_rate(500.0);
    cfg.mocap_latency_s = 0.018;
    let mut c = controller(cfg);
    let mut m = measurement(&q);
    for _ in 0..20 {
        c.step(&m, &reference(Vector3::zeros()));
    }
    // The history now holds the 18 ms: a valid age is compensated.
    assert!(
        !c.step(&m, &reference(Vector3::zeros()))
            .status
            .latency_uncompensated
    );
    m.mocap_age_s = -0.005;
    let out = c.step(&m, &reference(Vector3::zeros()));
    assert!(out.status.latency_uncompensated);
    assert_eq!(out.position_est_m, m.position_m);
    assert_eq!(out.velocity_est_m_s, m.velocity_m_s);
    // At 50 Hz the history spans more than 1 s: a negative age must still not be propagated
    // (by any stand-in horizon that would fit).
    let mut cfg = ControllerConfig::default_for_rate(50.0);
    cfg.filter_cutoff_rad_s = 100.0;
    cfg.mocap_latency_s = 0.018;
    assert!(indi_core::latency::history_span_s(50.0) > 1.0);
    let mut c = controller(cfg);
    let mut m = measurement(&q);
    for _ in 0..80 {
        c.step(&m, &reference(Vector3::zeros()));
    }
    m.mocap_age_s = -0.005;
    let out = c.step(&m, &reference(Vector3::zeros()));
    assert!(out.status.latency_uncompensated);
    assert_eq!(out.position_est_m, m.position_m);
}

/// The tilt part of Ω_ref against the thrust vector's kinematics, in closed form: the body z
/// axis of the reference is b = −t/‖t‖ with t = a_ref − f̂_ext/m − g i_z, and since ḃ = R(Ω × e₃),
/// ‖(Ω_x, Ω_y)‖ = ‖ḃ‖ = ‖j − n(n·j)‖/‖t‖ whatever the heading (n = t/‖t‖, j the jerk).
#[test]
fn reference_tilt_rate_matches_the_thrust_vector() {
    let q = Quadrotor::paper_default();
    let m = measurement(&q);
    for f_ext_on in [true, false] {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.features.flatness_with_f_ext = f_ext_on;
        let r = reference(Vector3::new(2.0, 1.0, -0.5));
        let out = controller(cfg).step(&m, &r);
        let mut t = r.acceleration_m_s2 - Vector3::new(0.0, 0.0, G);
        if f_ext_on {
            t -= out.f_ext_est_n / q.mass_kg();
        }
        let n = t / t.norm();
        let j = r.jerk_m_s3;
        let b_dot = (j - n * n.dot(&j)).norm() / t.norm();
        let om = out.omega_ref_rad_s;
        let tilt_rate = (om[0] * om[0] + om[1] * om[1]).sqrt();
        assert!(
            (tilt_rate - b_dot).abs() < 1e-9 * b_dot.max(1.0),
            "f_ext {f_ext_on}: {tilt_rate} vs {b_dot}"
        );
        assert!(b_dot > 0.2); // measured 0.335 and 0.442
    }
}
