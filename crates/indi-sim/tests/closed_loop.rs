//! Closed-loop flights with the controller: determinism, bounds, error handling.
use indi_sim::{Hover, Lissajous, Scenario, SimError};
use nalgebra::Vector3;

#[test]
fn same_seed_same_log_different_seed_different_log() {
    let s = Scenario::default();
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let a = s.simulate(&l, Some(1.0), 11).unwrap();
    let b = s.simulate(&l, Some(1.0), 11).unwrap();
    let c = s.simulate(&l, Some(1.0), 12).unwrap();
    assert_eq!(a.len(), 500);
    // A logged flight (metrics-only flights are empty, tested below).
    assert!(!a.is_empty());
    // Bitwise: compare the bit patterns (PartialEq on f64 would also pass for -0.0 == 0.0).
    let bits = |f: &indi_sim::Flight| -> Vec<u64> {
        let mut v: Vec<u64> = Vec::new();
        for r in f
            .position_m
            .iter()
            .chain(&f.meas_accel_m_s2)
            .chain(&f.meas_position_m)
        {
            v.extend(r.iter().map(|x| x.to_bits()));
        }
        for r in f.cmd_pwm.iter().chain(&f.meas_motor_speed_rad_s) {
            v.extend(r.iter().map(|x| x.to_bits()));
        }
        v.extend(f.battery_voltage_v.iter().map(|x| x.to_bits()));
        v
    };
    assert_eq!(bits(&a), bits(&b));
    assert!(a == b);
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn hover_in_the_realistic_plant_stays_close() {
    let s = Scenario::default();
    let f = s
        .simulate(&Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.5), Some(5.0), 3)
        .unwrap();
    eprintln!("hover, realistic plant: {:?}", f.metrics);
    // Measured 0.641 cm RMS (1.6x under the bound).
    assert!(f.metrics.rms_pos_err_m < 0.01, "{:?}", f.metrics);
    assert!(f.status_failsafe.iter().all(|&x| !x));
    // Its Debug form is a summary (not the logged rows).
    let dbg = format!("{f:?}");
    assert!(
        dbg.starts_with("Flight {")
            && dbg.contains(&format!("rows: {}", f.len()))
            && dbg.contains("seed: 3"),
        "{dbg}"
    );
}

#[test]
fn hover_yaw_holds_with_the_default_vehicle() {
    // Regression test for eq. (34): with Δt = the 2 ms control period the G2 term dominated
    // the yaw allocation and the yaw wandered by ~20° in hover; with Δt = τ_m it holds
    // (measured 0.151° max, re-measured for issue 16; bound 1.8x).
    let s = Scenario::default();
    let f = s
        .simulate(&Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.5), Some(5.0), 3)
        .unwrap();
    assert!(f.metrics.max_yaw_err_deg < 0.27, "{:?}", f.metrics);
}

#[test]
fn short_lissajous_in_the_realistic_plant_stays_within_2x_its_measured_error() {
    let s = Scenario::default();
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let f = s.simulate(&l, Some(3.0), 0).unwrap();
    let m = f.metrics;
    eprintln!("3 s of k = 0.9: {m:?}");
    // Measured: 0.876 cm RMS, 0.259° max yaw error; bounds 2.0x and 1.7x.
    assert!(m.rms_pos_err_m < 0.0175, "{m:?}");
    assert!(m.max_yaw_err_deg < 0.45, "{m:?}");
}

#[test]
fn bad_arguments_are_typed_errors() {
    let s = Scenario::default();
    let h = Hover::new(Vector3::zeros(), 0.0);
    assert!(matches!(
        s.simulate(&h, Some(0.0), 0),
        Err(SimError::OutOfRange {
            name: "duration_s",
            ..
        })
    ));
    assert!(matches!(
        s.simulate(&h, Some(f64::NAN), 0),
        Err(SimError::OutOfRange { .. })
    ));
    assert!(matches!(
        s.simulate(&h, None, 0),
        Err(SimError::MissingDuration)
    ));
    let mut bad = Scenario::default();
    bad.plant.plant_rate_hz = 1100.0;
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::RateMismatch { .. })
    ));
    let mut bad = Scenario::default();
    bad.plant.controller_rate_hz = Some(250.0);
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::RateMismatch { .. })
    ));
    let mut bad = Scenario::default();
    bad.plant.imu_rate_hz = 2000.0;
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::RateMismatch { .. })
    ));
    // A sensor may run at the plant rate to rounding (1e-12), not faster: at the plant rate it
    // is accepted, 1e-7 above refused.
    let mut at = Scenario::default();
    at.plant.imu_rate_hz = at.plant.plant_rate_hz;
    assert!(at.simulate_metrics(&h, Some(0.1), 0).is_ok());
    let mut bad = Scenario::default();
    bad.plant.imu_rate_hz = bad.plant.plant_rate_hz * (1.0 + 1e-7);
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::RateMismatch {
            name: "plant_rate_hz/imu_rate_hz",
            ..
        })
    ));
    let mut bad = Scenario::default();
    bad.controller.rate_hz = -1.0;
    assert!(bad.simulate(&h, Some(1.0), 0).is_err());
    // A controller configuration the core refuses is wrapped, with the core's error as source.
    let mut bad = Scenario::default();
    bad.controller.filter_cutoff_rad_s = -1.0;
    match bad.simulate(&h, Some(1.0), 0) {
        Err(e @ SimError::Config(_)) => {
            let inner = std::error::Error::source(&e).expect("the core's error");
            assert!(e.to_string().ends_with(&inner.to_string()), "{e} / {inner}");
        }
        other => panic!("{other:?}"),
    }
    let mut bad = Scenario::default();
    bad.perturbation.mass_factor = f64::INFINITY;
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::OutOfRange {
            name: "mass_factor",
            ..
        })
    ));
    let mut bad = Scenario::default();
    bad.plant.mocap.latency_s = -0.1;
    assert!(bad.simulate(&h, Some(1.0), 0).is_err());
    let mut bad = Scenario::default();
    bad.plant.battery.initial_soc = 1.5;
    assert!(matches!(
        bad.simulate(&h, Some(1.0), 0),
        Err(SimError::InvalidArgument {
            name: "battery.initial_soc",
            ..
        } | SimError::OutOfRange {
            name: "battery.initial_soc",
            ..
        })
    ));
    // The error messages name the problem.
    let e = s
        .simulate(&Lissajous::paper(2.0, 0.0).unwrap(), None, 0)
        .unwrap_err();
    assert!(e.to_string().contains("specific thrust"), "{e}");
}

#[test]
fn a_diverging_flight_is_reported_with_its_log() {
    let mut s = Scenario::default();
    s.plant.abort_position_error_m = 1e-4; // any real flight exceeds this quickly
    match s.simulate(&Hover::new(Vector3::zeros(), 0.0), Some(2.0), 0) {
        Err(SimError::Diverged {
            t_s,
            position_error_m,
            flight,
        }) => {
            assert!(t_s < 2.0 && position_error_m > 1e-4);
            assert_eq!(flight.len(), (t_s * 500.0).round() as usize + 1);
        }
        other => panic!("{other:?}"),
    }
}

/// Bit patterns of every field of the metrics.
fn metric_bits(m: &indi_sim::Metrics) -> [u64; 8] {
    [
        m.rms_pos_err_m,
        m.max_pos_err_m,
        m.rms_yaw_err_deg,
        m.max_yaw_err_deg,
        m.rms_speed_m_s,
        m.max_speed_m_s,
        m.rms_thrust_acc_m_s2,
        m.max_thrust_acc_m_s2,
    ]
    .map(f64::to_bits)
}

#[test]
fn metrics_only_flight_gives_the_logged_flights_metrics_bit_for_bit() {
    let s = Scenario::default();
    for (k, yaw_rate, seed) in [
        (0.9, 0.0, 0),
        (1.125, 0.0, 5),
        (0.9, std::f64::consts::PI, 9),
    ] {
        let l = Lissajous::paper(k, yaw_rate).unwrap();
        let full = s.simulate(&l, Some(3.0), seed).unwrap();
        let only = s.simulate_metrics(&l, Some(3.0), seed).unwrap();
        assert_eq!(metric_bits(&only), metric_bits(&full.metrics), "k {k}");
        // ...and those are the metrics of the log's columns.
        let again = indi_sim::Metrics::of_flight(&full, s.plant.gravity_m_s2);
        assert_eq!(metric_bits(&again), metric_bits(&full.metrics));
    }
    // Another seed is another flight.
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let a = s.simulate_metrics(&l, Some(3.0), 1).unwrap();
    let b = s.simulate_metrics(&l, Some(3.0), 2).unwrap();
    assert_ne!(metric_bits(&a), metric_bits(&b));
}

#[test]
fn metrics_only_divergence_reports_the_metrics_up_to_the_stop() {
    let mut s = Scenario::default();
    s.plant.abort_position_error_m = 1e-4;
    let hover = Hover::new(Vector3::zeros(), 0.0);
    let Err(SimError::Diverged {
        flight: full,
        t_s: t_full,
        ..
    }) = s.simulate(&hover, Some(2.0), 0)
    else {
        panic!("expected divergence")
    };
    match s.simulate_metrics(&hover, Some(2.0), 0) {
        Err(SimError::Diverged { t_s, flight, .. }) => {
            assert_eq!(t_s, t_full);
            assert!(flight.is_empty());
            assert_eq!(flight.seed, 0);
            assert_eq!(flight.controller_rate_hz, 500.0);
            assert_eq!(metric_bits(&flight.metrics), metric_bits(&full.metrics));
            assert!(flight.metrics.max_pos_err_m > 1e-4);
        }
        other => panic!("{other:?}"),
    }
    // Errors before flight are the same as simulate's.
    let e = s
        .simulate_metrics(&Lissajous::paper(2.0, 0.0).unwrap(), None, 0)
        .unwrap_err();
    assert!(e.to_string().contains("specific thrust"), "{e}");
}

/// The yaw metrics measure the flown heading against the reference's: a hover started 0.2 rad
/// off in yaw (ideal plant) shows that offset as its largest yaw error, under both attitude
/// laws (each defines yaw its own way: ZYX, or the Hopf heading with the chart offset).
#[test]
fn a_start_off_in_yaw_shows_in_the_yaw_metrics() {
    use indi_core::AttitudeLaw;
    for law in [AttitudeLaw::Euler, AttitudeLaw::Quaternion] {
        let mut s = Scenario {
            plant: indi_sim::PlantOptions::ideal(),
            ..Scenario::default()
        };
        s.plant.initial_yaw_offset_rad = 0.2;
        s.controller.attitude = law;
        let m = s
            .simulate_metrics(&Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.0), Some(2.0), 0)
            .unwrap();
        assert!(
            (m.max_yaw_err_deg - 0.2f64.to_degrees()).abs() < 0.05,
            "{law:?}: {}",
            m.max_yaw_err_deg
        );
    }
}

/// The tilt limit (80°) guards the Euler law's singularity only: a loop (180° of tilt) is
/// refused before flight under the Euler law and flown under the quaternion law.
#[test]
fn the_tilt_limit_applies_to_the_euler_law_only() {
    use indi_core::AttitudeLaw;
    use indi_sim::{Maneuver, ManeuverKind, ManeuverParams};
    let m = Maneuver::new(
        ManeuverKind::Loop,
        ManeuverParams::default_for(ManeuverKind::Loop),
    )
    .unwrap();
    let mut s = Scenario::default();
    s.controller.attitude = AttitudeLaw::Euler;
    match s.simulate_metrics(&m, None, 0) {
        Err(SimError::Infeasible { quantity, .. }) => assert_eq!(quantity, "tilt (deg)"),
        other => panic!("{other:?}"),
    }
    s.controller.attitude = AttitudeLaw::Quaternion;
    assert!(s.simulate_metrics(&m, None, 0).is_ok());
}

/// A controller rate given in the plant options must equal the controller's to within
/// rounding (10⁻¹² relative): 10⁻¹³ off is the same rate, 10⁻⁶ off is refused.
#[test]
fn the_plant_and_controller_rates_must_agree_to_rounding() {
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let mut s = Scenario::default();
    s.plant.controller_rate_hz = Some(500.0 * (1.0 + 1e-13));
    assert!(s.simulate_metrics(&l, Some(0.1), 0).is_ok());
    s.plant.controller_rate_hz = Some(500.0 * (1.0 + 1e-6));
    assert!(matches!(
        s.simulate_metrics(&l, Some(0.1), 0),
        Err(SimError::RateMismatch { .. })
    ));
    // The plant steps per control period (1 kHz / 500 Hz = 2) must be an integer to 1e-9 of
    // the ratio: a controller at 500 (1 + 6e-10) Hz passes, at 500 (1 + 2e-9) Hz it is refused.
    let mut s = Scenario::default();
    s.controller.rate_hz = 500.0 * (1.0 + 6e-10);
    assert!(s.simulate_metrics(&l, Some(0.1), 0).is_ok());
    s.controller.rate_hz = 500.0 * (1.0 + 2e-9);
    assert!(matches!(
        s.simulate_metrics(&l, Some(0.1), 0),
        Err(SimError::RateMismatch {
            name: "plant_rate_hz/controller_rate_hz",
            ..
        })
    ));
}

/// Under the quaternion law the yaw metrics measure the heading on the controller's chart with
/// its heading offset (what the law tracks): through a split-S, whose chart switch gives the
/// offset, the yaw error stays small (seed 0, the lap alone: measured 7.69° RMS, bound 2×; with
/// the offset's sign flipped in the metric it reads 76.5°).
#[test]
fn the_yaw_metrics_follow_the_heading_offset_through_a_chart_switch() {
    use indi_sim::{Maneuver, ManeuverKind, ManeuverParams};
    let m = Maneuver::new(
        ManeuverKind::SplitS,
        ManeuverParams::default_for(ManeuverKind::SplitS),
    )
    .unwrap();
    let f = Scenario::default().simulate(&m, None, 0).unwrap();
    assert!(f.metrics.rms_yaw_err_deg < 15.4, "{:?}", f.metrics);
}

/// The start is moved by the initial position offset: the first logged true position is the
/// reference's plus the offset (before any plant step).
#[test]
fn the_start_is_moved_by_the_initial_position_offset() {
    let mut s = Scenario {
        plant: indi_sim::PlantOptions::ideal(),
        ..Scenario::default()
    };
    let off = [0.1, -0.05, 0.02];
    s.plant.initial_position_offset_m = Vector3::from(off);
    let f = s
        .simulate(&Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.0), Some(0.1), 0)
        .unwrap();
    let moved = Vector3::from(f.position_m[0]) - Vector3::from(f.ref_position_m[0]);
    assert!(
        (moved - Vector3::from(off)).norm() < 1e-12,
        "{moved} vs {off:?}"
    );
}

/// A flight longer than `MAX_STEPS` controller steps is refused before it starts.
#[test]
fn an_endless_flight_is_refused_by_its_duration() {
    let s = Scenario::default();
    let h = Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.0);
    let too_long = (indi_sim::sim::MAX_STEPS as f64 + 10.0) / s.controller.rate_hz;
    assert!(matches!(
        s.simulate_metrics(&h, Some(too_long), 0),
        Err(SimError::InvalidArgument {
            name: "duration_s",
            ..
        })
    ));
}
