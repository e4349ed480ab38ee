//! Criterion benchmarks of the simulator: one plant step at 1 kHz (alone and with the sensor
//! suite) and one simulated second of the closed loop in the realistic plant.
//!
//! `cargo bench -p indiquad-benches --bench simulator` (add `-- --quick` for a fast pass).
use std::hint::black_box;

use criterion::{Criterion, Throughput};
use indi_sim::SensorSuite;
use indiquad_benches::{record_flight, trajectory, SEED};

fn main() {
    let rec = record_flight(5.0);
    let mut c = Criterion::default().configure_from_args();

    let mut g = c.benchmark_group("plant");
    g.throughput(Throughput::Elements(1));
    // The recorded PWM is replayed into a clone of the flight's initial plant, so the plant
    // follows the recorded flight; at the end of the recording it starts over (one clone per
    // 5000 steps, amortised).
    g.bench_function("plant_step_1khz", |b| {
        let mut p = rec.plant0.clone();
        let mut i = 0usize;
        b.iter(|| {
            p.step(black_box(&rec.pwm[i]));
            i += 1;
            if i == rec.pwm.len() {
                i = 0;
                p = rec.plant0.clone();
            }
            black_box(p.state());
        });
    });
    g.bench_function("plant_step_1khz_with_sensors", |b| {
        let o = &rec.scenario.plant;
        let mut p = rec.plant0.clone();
        let fresh = |p: &indi_sim::Plant| {
            SensorSuite::new(o, SEED, p).unwrap_or_else(|e| panic!("sensors: {e}"))
        };
        let mut s = fresh(&p);
        let mut i = 0usize;
        b.iter(|| {
            p.step(black_box(&rec.pwm[i]));
            s.update(&p);
            i += 1;
            if i == rec.pwm.len() {
                i = 0;
                p = rec.plant0.clone();
                s = fresh(&p);
            }
            black_box(s.measurement());
        });
    });
    g.finish();

    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(20);
    // What `indi_sim::Scenario::simulate` costs per simulated second, set-up, feasibility check and
    // logging included: 500 controller steps, 1000 plant steps, all sensors.
    g.bench_function("simulate_1s_realistic", |b| {
        let traj = trajectory();
        b.iter(|| {
            rec.scenario
                .simulate(black_box(&traj), Some(1.0), SEED)
                .unwrap_or_else(|e| panic!("simulate: {e}"))
        });
    });
    g.finish();
    c.final_summary();
}
