//! Diagnostics (ignored; run with `--ignored --nocapture`): each hardware-timing effect alone
//! on top of the realistic plant as it was before, and all together, on hover and eq. (36).
use indi_sim::{Hover, Lissajous, PlantOptions, Scenario};
use nalgebra::Vector3;
use std::f64::consts::PI;

fn before() -> PlantOptions {
    let mut o = PlantOptions::default();
    o.mocap.latency_s = 0.003;
    o.mocap.velocity_noise_m_s = 0.01;
    o.mocap.latency_jitter_s = 0.0;
    o.mocap_velocity_from_positions = false;
    o.imu.delay_s = 0.0;
    o.imu.vibration_accel_m_s2 = 0.0;
    o.imu.vibration_gyro_rad_s = 0.0;
    o.encoder.delay_s = 0.0;
    o.actuator_delay_s = 0.0;
    o.motor_spin_down_ratio = 1.0;
    o.motor_tau_speed_exponent = 0.0;
    o
}

type Edit = Box<dyn Fn(&mut PlantOptions)>;

#[test]
#[ignore]
fn each_timing_effect_alone() {
    let d = PlantOptions::default();
    let cases: Vec<(&str, Edit)> = vec![
        ("before", Box::new(|_| {})),
        ("latency 18 ms", Box::new(|o| o.mocap.latency_s = 0.018)),
        (
            "jitter 1 ms",
            Box::new(|o| o.mocap.latency_jitter_s = 0.001),
        ),
        (
            "velocity from positions",
            Box::new(|o| {
                o.mocap_velocity_from_positions = true;
                o.mocap.velocity_noise_m_s = 0.0
            }),
        ),
        ("imu delay 2 ms", Box::new(|o| o.imu.delay_s = 0.002)),
        (
            "vibration accel",
            Box::new(move |o| o.imu.vibration_accel_m_s2 = d.imu.vibration_accel_m_s2),
        ),
        (
            "vibration gyro",
            Box::new(move |o| o.imu.vibration_gyro_rad_s = d.imu.vibration_gyro_rad_s),
        ),
        ("encoder delay", Box::new(|o| o.encoder.delay_s = 0.0005)),
        ("actuator delay", Box::new(|o| o.actuator_delay_s = 0.001)),
        (
            "spin-down ratio",
            Box::new(|o| o.motor_spin_down_ratio = 1.3),
        ),
        (
            "tau exponent",
            Box::new(|o| o.motor_tau_speed_exponent = 0.5),
        ),
        ("all (default)", Box::new(|o| *o = PlantOptions::default())),
        (
            "all but vibration",
            Box::new(move |o| {
                *o = PlantOptions::default();
                o.imu.vibration_accel_m_s2 = 0.0;
                o.imu.vibration_gyro_rad_s = 0.0;
            }),
        ),
        (
            "all, accel vibration 0.5",
            Box::new(move |o| {
                *o = PlantOptions::default();
                o.imu.vibration_accel_m_s2 = 0.5;
            }),
        ),
    ];
    let compensate = std::env::var("COMPENSATE").is_ok();
    println!("controller told the nominal timing: {compensate}");
    for (name, f) in cases {
        let mut o = before();
        f(&mut o);
        let mut s = Scenario {
            plant: o,
            ..Scenario::default()
        };
        s = if compensate {
            s.with_nominal_timing()
        } else {
            s.controller.mocap_latency_s = 0.0;
            s.controller.mocap_velocity_lag_s = 0.0;
            s.controller.imu_delay_s = 0.0;
            s.controller.encoder_delay_s = 0.0;
            s
        };
        let h = s.simulate_metrics(&Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.5), Some(5.0), 3);
        let l = s.simulate_metrics(&Lissajous::paper(0.9, 0.0).unwrap(), Some(3.0), 0);
        let l2 = s.simulate_metrics(&Lissajous::paper(1.125, 0.0).unwrap(), None, 0);
        let fmt = |r: &Result<indi_sim::Metrics, indi_sim::SimError>| match r {
            Ok(m) => format!(
                "rms {:6.2} cm max {:6.2} cm yaw max {:5.2} deg",
                100.0 * m.rms_pos_err_m,
                100.0 * m.max_pos_err_m,
                m.max_yaw_err_deg
            ),
            Err(e) => format!("{e}"),
        };
        println!(
            "{name:26} | hover {} | k=0.9 3 s {} | k=1.125 lap {}",
            fmt(&h),
            fmt(&l),
            fmt(&l2)
        );
    }
}

#[test]
#[ignore]
fn speed_of_the_realistic_plant() {
    let l = Lissajous::paper(0.9, 0.0).unwrap();
    let d = PlantOptions::default();
    let cases: Vec<(&str, Edit)> = vec![
        ("before", Box::new(|_| {})),
        (
            "latency 18 ms + jitter",
            Box::new(|o| {
                o.mocap.latency_s = 0.018;
                o.mocap.latency_jitter_s = 0.001
            }),
        ),
        (
            "velocity from positions",
            Box::new(|o| o.mocap_velocity_from_positions = true),
        ),
        ("imu delay", Box::new(|o| o.imu.delay_s = 0.002)),
        ("vibration", Box::new(move |o| o.imu = d.imu)),
        ("encoder delay", Box::new(|o| o.encoder.delay_s = 0.0005)),
        ("actuator delay", Box::new(|o| o.actuator_delay_s = 0.001)),
        (
            "motor shape",
            Box::new(|o| {
                o.motor_spin_down_ratio = 1.3;
                o.motor_tau_speed_exponent = 0.5
            }),
        ),
        ("all (default)", Box::new(|o| *o = PlantOptions::default())),
    ];
    for (name, f) in cases {
        let mut o = before();
        f(&mut o);
        // uncalibrated controller: the plant's cost alone
        let s = Scenario {
            plant: o,
            ..Scenario::ideal()
        }
        .with_perturbation();
        let t0 = std::time::Instant::now();
        let n = 5;
        for seed in 0..n {
            let _ = s.simulate_metrics(&l, Some(5.0), seed);
        }
        let wall = t0.elapsed().as_secs_f64() / n as f64;
        println!("{name:26}: {:.0}x real time", 5.0 / wall);
    }
}

trait WithPerturbation {
    fn with_perturbation(self) -> Self;
}

impl WithPerturbation for Scenario {
    fn with_perturbation(mut self) -> Self {
        self.perturbation = indi_sim::Perturbation::typical();
        self
    }
}

/// The four Table II columns, one lap each, seed 0–2, calibrated controller: the default plant,
/// without vibration, and with the accelerometer vibration at 0.5 m/s².
#[test]
#[ignore]
fn table2_columns_with_the_timing() {
    let cols = [(1.125, 0.0), (0.9, 0.0), (0.9, PI / 2.0), (0.9, PI)];
    type Variant = (&'static str, fn(&mut PlantOptions));
    let variants: [Variant; 4] = [
        ("default", |_| {}),
        ("no vibration", |o| {
            o.imu.vibration_accel_m_s2 = 0.0;
            o.imu.vibration_gyro_rad_s = 0.0
        }),
        ("accel vibration 0.5", |o| o.imu.vibration_accel_m_s2 = 0.5),
        ("before the timing model", |o| *o = before()),
    ];
    for (name, edit) in variants {
        let mut row = String::new();
        for (k, yr) in cols {
            let mut s = Scenario::default();
            edit(&mut s.plant);
            let s = s.with_nominal_timing();
            let l = Lissajous::paper(k, yr).unwrap();
            let r: Vec<String> = (0..3)
                .map(|seed| match s.simulate_metrics(&l, None, seed) {
                    Ok(m) => format!("{:.2}", 100.0 * m.rms_pos_err_m),
                    Err(_) => "div".into(),
                })
                .collect();
            row += &format!(" | k={k} ψ̇={yr:.2}: {}", r.join("/"));
        }
        println!("{name:20}{row}");
    }
}

/// ψ̇ = π (the most delay-sensitive column), each timing effect alone, calibrated controller.
#[test]
#[ignore]
fn yaw_rate_column_per_effect() {
    let d = PlantOptions::default();
    let cases: Vec<(&str, Edit)> = vec![
        ("before", Box::new(|_| {})),
        (
            "latency 18 ms + jitter",
            Box::new(|o| {
                o.mocap.latency_s = 0.018;
                o.mocap.latency_jitter_s = 0.001
            }),
        ),
        (
            "velocity from positions",
            Box::new(|o| {
                o.mocap_velocity_from_positions = true;
                o.mocap.velocity_noise_m_s = 0.0
            }),
        ),
        ("imu delay", Box::new(|o| o.imu.delay_s = 0.002)),
        (
            "gyro vibration",
            Box::new(move |o| o.imu.vibration_gyro_rad_s = d.imu.vibration_gyro_rad_s),
        ),
        ("encoder delay", Box::new(|o| o.encoder.delay_s = 0.0005)),
        ("actuator delay", Box::new(|o| o.actuator_delay_s = 0.001)),
        (
            "spin-down ratio",
            Box::new(|o| o.motor_spin_down_ratio = 1.3),
        ),
        (
            "tau exponent",
            Box::new(|o| o.motor_tau_speed_exponent = 0.5),
        ),
    ];
    let l = Lissajous::paper(0.9, PI).unwrap();
    for (name, f) in cases {
        let mut o = before();
        f(&mut o);
        let s = Scenario {
            plant: o,
            ..Scenario::default()
        }
        .with_nominal_timing();
        let r: Vec<String> = (0..3)
            .map(|seed| match s.simulate_metrics(&l, None, seed) {
                Ok(m) => format!("{:.2}", 100.0 * m.rms_pos_err_m),
                Err(_) => "div".into(),
            })
            .collect();
        println!("{name:26} | k=0.9 ψ̇=π rms cm, seeds 0-2: {}", r.join("/"));
    }
}

/// ψ̇ = π, the default plant without vibration, leaving one more effect out at a time.
#[test]
#[ignore]
fn yaw_rate_column_leave_one_out() {
    let b = before();
    let cases: Vec<(&str, Edit)> = vec![
        ("none left out", Box::new(|_| {})),
        (
            "latency 3 ms, no jitter",
            Box::new(move |o| {
                o.mocap.latency_s = b.mocap.latency_s;
                o.mocap.latency_jitter_s = 0.0
            }),
        ),
        (
            "velocity truth + noise",
            Box::new(move |o| {
                o.mocap_velocity_from_positions = false;
                o.mocap.velocity_noise_m_s = b.mocap.velocity_noise_m_s
            }),
        ),
        ("imu delay", Box::new(|o| o.imu.delay_s = 0.0)),
        ("encoder delay", Box::new(|o| o.encoder.delay_s = 0.0)),
        ("actuator delay", Box::new(|o| o.actuator_delay_s = 0.0)),
        (
            "motor shape",
            Box::new(|o| {
                o.motor_spin_down_ratio = 1.0;
                o.motor_tau_speed_exponent = 0.0
            }),
        ),
    ];
    let l = Lissajous::paper(0.9, PI).unwrap();
    for (name, f) in cases {
        let mut o = PlantOptions::default();
        o.imu.vibration_accel_m_s2 = 0.0;
        o.imu.vibration_gyro_rad_s = 0.0;
        f(&mut o);
        let s = Scenario {
            plant: o,
            ..Scenario::default()
        }
        .with_nominal_timing();
        let r: Vec<String> = (0..3)
            .map(|seed| match s.simulate_metrics(&l, None, seed) {
                Ok(m) => format!("{:.2}", 100.0 * m.rms_pos_err_m),
                Err(_) => "div".into(),
            })
            .collect();
        println!("{name:26} | k=0.9 ψ̇=π rms cm, seeds 0-2: {}", r.join("/"));
    }
}
