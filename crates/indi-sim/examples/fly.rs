//! Prints the Table II metrics for the paper's four flights (one lap 6π/k each) in the
//! realistic plant ([`Scenario::default`]), beside the paper's numbers, and the simulation speed.
//!
//! `cargo run --release -p indi-sim --example fly [-- [--seed S] [--jrz0] [--ideal]]`
//!
//! `--jrz0` flies a vehicle with zero rotor inertia (model and plant), which removes the G2
//! terms of eqs. (5), (7), (34) — a diagnostic for the controller's yaw allocation.
//! `--ideal` flies the ideal plant ([`Scenario::ideal`]).
use std::f64::consts::PI;
use std::time::Instant;

use indi_core::{Quadrotor, QuadrotorParams};
use indi_sim::{Lissajous, Scenario, SimError};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args
        .iter()
        .position(|a| a == "--seed")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let mut scenario = if args.iter().any(|a| a == "--ideal") {
        Scenario::ideal()
    } else {
        Scenario::default()
    };
    if args.iter().any(|a| a == "--jrz0") {
        let mut p = QuadrotorParams::paper_default();
        p.j_rz_kg_m2 = 0.0;
        match Quadrotor::new(p) {
            Ok(q) => scenario.quad = q,
            Err(e) => {
                eprintln!("{e}");
                return;
            }
        }
    }
    // (k, ψ̇_ref, label, paper RMS cm, max cm, RMS yaw deg, max yaw deg, v_max, max |a − g|)
    let cases = [
        (1.125, 0.0, "1.125; 0", 4.0, 9.4, 15.0, 36.0, 8.2, 19.0),
        (0.9, 0.0, "0.9; 0", 1.8, 4.1, 6.7, 14.0, 6.6, 15.0),
        (0.9, PI / 2.0, "0.9; pi/2", 2.0, 4.8, 6.7, 21.0, 6.6, 15.0),
        (0.9, PI, "0.9; pi", 2.8, 6.5, 5.0, 16.0, 6.6, 15.0),
    ];
    println!("Table II, simulated (paper in parentheses), seed {seed}, one lap 6 pi / k each");
    println!(
        "{:<10} {:>14} {:>14} {:>14} {:>14} {:>9} {:>13} {:>9} {:>14}",
        "k; yaw",
        "RMS pos cm",
        "max pos cm",
        "RMS yaw deg",
        "max yaw deg",
        "RMS v",
        "max v m/s",
        "RMS |a-g|",
        "max |a-g|"
    );
    let mut sim_s = 0.0;
    let t0 = Instant::now();
    for (k, yaw_rate, name, p_rms, p_max, p_yaw, p_yaw_max, p_v, p_a) in cases {
        let traj = match Lissajous::paper(k, yaw_rate) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("{name}: {e}");
                continue;
            }
        };
        match scenario.simulate(&traj, None, seed) {
            Ok(f) => {
                let m = f.metrics;
                sim_s += f.duration_s;
                println!(
                    "{:<10} {:>6.2} ({:>4.1}) {:>6.2} ({:>4.1}) {:>6.2} ({:>4.1}) {:>6.2} ({:>4.1}) {:>9.2} {:>5.2} ({:>3.1}) {:>9.2} {:>6.2} ({:>2.0})",
                    name,
                    100.0 * m.rms_pos_err_m,
                    p_rms,
                    100.0 * m.max_pos_err_m,
                    p_max,
                    m.rms_yaw_err_deg,
                    p_yaw,
                    m.max_yaw_err_deg,
                    p_yaw_max,
                    m.rms_speed_m_s,
                    m.max_speed_m_s,
                    p_v,
                    m.rms_thrust_acc_m_s2,
                    m.max_thrust_acc_m_s2,
                    p_a
                );
            }
            Err(SimError::Diverged {
                t_s,
                position_error_m,
                flight,
            }) => {
                sim_s += t_s;
                println!(
                    "{name:<10} diverged at t = {t_s:.2} s (error {position_error_m:.2} m); up to then RMS {:.2} cm, max yaw error {:.1} deg",
                    100.0 * flight.metrics.rms_pos_err_m,
                    flight.metrics.max_yaw_err_deg
                );
            }
            Err(e) => println!("{name}: {e}"),
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "simulated {sim_s:.1} s in {wall:.3} s wall: {:.0}x real time",
        sim_s / wall.max(1e-9)
    );
}
