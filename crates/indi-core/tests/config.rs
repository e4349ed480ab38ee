//! Configuration refusals that the pipeline's own tests do not reach: a NaN feedback limit
//! (caught only through `Real::is_nan_value`, since `NaN <= 0` is false).
use indi_core::{ConfigError, Controller, ControllerConfig, Gains, Quadrotor};

fn try_new(cfg: ControllerConfig<f64>) -> Result<Controller<f64>, ConfigError> {
    Controller::new(Quadrotor::paper_default(), Gains::paper_default(), cfg)
}

/// Every gain vector is screened element by element: one negative entry is refused, naming it.
#[test]
fn a_negative_gain_is_refused_by_name() {
    type Set = fn(&mut Gains<f64>);
    let cases: [(&str, Set); 6] = [
        ("k_x", |g| g.k_x[1] = -1.0),
        ("k_v", |g| g.k_v[2] = -0.5),
        ("k_a", |g| g.k_a[0] = -0.1),
        ("k_xi", |g| g.k_xi[2] = -3.0),
        ("k_xi_dot", |g| g.k_xi_dot[1] = -2.0),
        ("k_i_omega", |g| g.k_i_omega = -1e-3),
    ];
    for (name, set) in cases {
        let mut g = Gains::paper_default();
        set(&mut g);
        let r = Controller::new(
            Quadrotor::paper_default(),
            g,
            ControllerConfig::default_for_rate(500.0),
        );
        match r {
            Err(ConfigError::Negative { param, .. }) => assert_eq!(param, name),
            other => panic!("{name}: {:?}", other.err()),
        }
    }
    assert!(Gains::paper_default().validate().is_ok());
}

#[test]
fn the_feedback_limit_must_be_a_positive_number() {
    for bad in [f64::NAN, 0.0, -1.0] {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.max_feedback_accel_m_s2 = bad;
        let e = try_new(cfg)
            .err()
            .unwrap_or_else(|| panic!("{bad} accepted"));
        assert!(
            matches!(
                e,
                ConfigError::NonPositive {
                    param: "max_feedback_accel_m_s2",
                    ..
                }
            ),
            "{e:?}"
        );
    }
    let mut cfg = ControllerConfig::default_for_rate(500.0);
    cfg.max_feedback_accel_m_s2 = f64::INFINITY; // no limit: allowed
    assert!(try_new(cfg).is_ok());
    cfg.max_feedback_accel_m_s2 = 1e-6;
    assert!(try_new(cfg).is_ok());
}

/// The latency history must hold the mocap latency plus the tracker's velocity lag: their sum,
/// not either alone, is refused beyond `history_span_s`.
#[test]
fn latency_plus_velocity_lag_must_fit_the_history() {
    let span = indi_core::latency::history_span_s(500.0f64);
    // 56 entries of 4 ms (two 2 ms periods each, `latency::MERGE_SPAN_S`).
    assert!((span - 0.224).abs() < 1e-12, "{span}"); // measured 0; rounding margin
    let with = |lat: f64, lag: f64| {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.mocap_latency_s = lat;
        cfg.mocap_velocity_lag_s = lag;
        try_new(cfg)
    };
    assert!(with(0.6 * span, 0.39 * span).is_ok());
    assert!(with(span, 0.0).is_ok());
    let Err(e) = with(0.6 * span, 0.6 * span) else {
        panic!("sum beyond the span accepted")
    };
    // The error reports the sum that did not fit.
    match e {
        ConfigError::OutOfRange {
            param: "mocap_latency_s",
            value,
        } => assert!((value - 1.2 * span).abs() < 1e-12, "{value}"),
        other => panic!("{other:?}"),
    }
    assert!(with(1.01 * span, 0.0).is_err() && with(0.0, 1.01 * span).is_err());
}

/// The INDI alignment delays by the difference of the IMU and encoder delays, at most
/// DELAY_LEN − 2 = 14 periods (28 ms at 500 Hz): the difference, not the ratio, is bounded.
#[test]
fn the_alignment_delay_must_fit_its_delay_line() {
    let with = |imu: f64, enc: f64| {
        let mut cfg = ControllerConfig::default_for_rate(500.0);
        cfg.imu_delay_s = imu;
        cfg.encoder_delay_s = enc;
        try_new(cfg)
    };
    assert!(with(0.030, 0.010).is_ok()); // 10 periods
    assert!(with(0.010, 0.030).is_ok());
    assert!(with(0.0279, 0.0).is_ok());
    let Err(e) = with(0.040, 0.010) else {
        panic!("15 periods accepted")
    };
    // The error reports the difference that did not fit.
    match e {
        ConfigError::OutOfRange {
            param: "imu_delay_s",
            value,
        } => assert!((value - 0.030).abs() < 1e-12, "{value}"),
        other => panic!("{other:?}"),
    }
    assert!(with(0.001, 0.031).is_err());
    // Exactly DELAY_LEN − 2 = 14 periods fit (at 256 Hz the product is exact in binary).
    let at_256 = |periods: f64| {
        let mut cfg = ControllerConfig::default_for_rate(256.0);
        cfg.imu_delay_s = periods / 256.0;
        try_new(cfg)
    };
    assert!(at_256(14.0).is_ok());
    assert!(at_256(14.0 + 1.0 / 64.0).is_err());
}

/// The Newton tolerance defaults to 1e-10 in f64 and 1e-5 in f32 (what f32 can reach on a
/// residual of order one).
#[test]
fn the_default_newton_tolerance_follows_the_precision() {
    assert_eq!(
        ControllerConfig::<f64>::default_for_rate(500.0).newton_tol,
        1e-10
    );
    assert_eq!(
        ControllerConfig::<f32>::default_for_rate(500.0).newton_tol,
        1e-5
    );
}

/// Every refusal's message names the parameter and carries the offending values (what a user
/// reads in the Python exception); the texts are fixed here, independently of `param()`.
#[test]
fn every_config_error_message_names_the_parameter_and_the_value() {
    use ConfigError as E;
    let cases: [(E, &str); 9] = [
        (
            E::NonFinite {
                param: "a",
                value: f64::NAN,
            },
            "a must be finite, got NaN",
        ),
        (
            E::NonPositive {
                param: "b",
                value: -2.0,
            },
            "b must be > 0, got -2",
        ),
        (
            E::Negative {
                param: "c",
                value: -0.5,
            },
            "c must be >= 0, got -0.5",
        ),
        (
            E::BoundsOrder {
                param: "d",
                lower: 3.0,
                upper: 1.0,
            },
            "d: lower bound 3 must be < upper bound 1",
        ),
        (
            E::NotSymmetric {
                param: "e",
                asymmetry: 0.25,
            },
            "e must be symmetric, max |J - J^T| = 0.25",
        ),
        (
            E::NotPositiveDefinite { param: "f" },
            "f must be positive definite",
        ),
        (
            E::AboveNyquist {
                param: "g",
                cutoff_rad_s: 2000.0,
                nyquist_rad_s: 1570.5,
            },
            "g = 2000 rad/s must be below the Nyquist frequency 1570.5 rad/s",
        ),
        (
            E::NotMonotonic {
                param: "h",
                at: 150.0,
            },
            "h: p(omega) must increase over the motor speed range, dp/domega <= 0 at 150 rad/s",
        ),
        (
            E::OutOfRange {
                param: "i",
                value: 1.5,
            },
            "i is out of range: 1.5",
        ),
    ];
    for (e, want) in cases {
        assert_eq!(e.to_string(), want);
    }
}
