//! Criterion benchmarks of the controller: the full `Controller::step` in f32 and f64 over a
//! recorded realistic flight, and each Table I stage alone.
//!
//! `cargo bench -p indiquad-benches --bench controller` (add `-- --quick` for a fast pass).
//!
//! Each iteration takes the next input of the recorded flight (cyclically), so the step sees
//! flight-like data; the indexing costs ~1 ns and is included in every figure.
use std::hint::black_box;

use criterion::{Criterion, Throughput};
use indi_core::allocation;
use indi_core::filter::{Butterworth2Coeffs, FilterBank};
use indi_core::motor::MotorSpeedControl;
use indi_core::{angular_accel, attitude, flatness, linear_accel, position, Real};
use indiquad_benches::{
    controller, controller_sizes, inputs, newton_settings, record_flight, saturated_command, setup,
    stage_inputs, Recording, StageInputs,
};

/// Seconds of flight recorded for the benchmark inputs (2500 controller steps).
const RECORD_S: f64 = 5.0;

/// Calls `f` on the inputs in turn, one per iteration.
fn cycle<I, O>(b: &mut criterion::Bencher<'_>, items: &[I], mut f: impl FnMut(&I) -> O) {
    let mut i = 0usize;
    b.iter(|| {
        let x = &items[i];
        i += 1;
        if i == items.len() {
            i = 0;
        }
        black_box(f(black_box(x)))
    });
}

fn full_step<T: Real>(c: &mut Criterion, rec: &Recording, name: &str) {
    let seq = inputs::<T>(rec);
    let mut g = c.benchmark_group("controller_step");
    g.throughput(Throughput::Elements(1));
    g.bench_function(name, |b| {
        let mut ctrl = controller::<T>();
        cycle(b, &seq, |(m, r)| ctrl.step(m, r));
    });
    g.bench_function(format!("{name}_construct"), |b| {
        let (q, gn, cfg) = setup::<T>();
        b.iter(|| indi_core::Controller::new(black_box(q), black_box(gn), black_box(cfg)));
    });
    g.finish();
}

fn stages<T: Real>(c: &mut Criterion, rec: &Recording, suffix: &str) {
    let st: Vec<StageInputs<T>> = stage_inputs::<T>(rec);
    let (q, gn, cfg) = setup::<T>();
    let g_m_s2 = cfg.gravity_m_s2;
    let dt34 = q.params().motor_time_constant_s;
    let settings = newton_settings(&cfg);
    let mut g = c.benchmark_group(format!("stage_{suffix}"));

    // LPF: the two filter banks of one step (6 IMU channels + 4 motor channels).
    g.bench_function("lpf_filter_bank_10ch", |b| {
        let coeffs = Butterworth2Coeffs::new(cfg.filter_cutoff_rad_s, cfg.rate_hz)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut imu = FilterBank::<T, 6>::new(coeffs);
        let mut mot = FilterBank::<T, 4>::new(coeffs);
        cycle(b, &st, |s| (imu.step(&s.imu_in), mot.step(&s.motor_in)));
    });
    // Eqs. (16), (17).
    g.bench_function("position_pd_eq16_17", |b| {
        cycle(b, &st, |s| {
            let a_f = position::accel_inertial(&s.rotation, &s.a_f_body, g_m_s2);
            let r = &s.reference;
            position::accel_command(
                &gn.k_x,
                &gn.k_v,
                &gn.k_a,
                &r.position_m,
                &r.velocity_m_s,
                &r.acceleration_m_s2,
                &s.position_m,
                &s.velocity_m_s,
                &a_f,
                cfg.max_feedback_accel_m_s2,
            )
        });
    });
    // Eqs. (18)–(23).
    g.bench_function("linear_indi_eq18_23", |b| {
        cycle(b, &st, |s| {
            let f_ext = linear_accel::external_force(q.mass_kg(), &s.a_f, s.tau_f, &s.b_z, g_m_s2);
            let t_c = linear_accel::thrust_vector_incremental(s.tau_f, &s.b_z, &s.a_c, &s.a_f);
            let thrust = linear_accel::thrust_command(q.mass_kg(), &t_c);
            let tilt = linear_accel::tilt_from_thrust_vector(&t_c, s.reference.yaw_rad, &s.b_z);
            (f_ext, thrust, tilt)
        });
    });
    // Eqs. (9)–(15): the flatness feed-forward ξ̇_ref (10), ξ̈_ref (13).
    g.bench_function("flatness_eq10_13", |b| {
        cycle(b, &st, |s| {
            flatness::reference(&s.reference, g_m_s2, cfg.tau_min_m_s2, true, true)
        });
    });
    // Eqs. (28)–(30).
    g.bench_function("ndi_attitude_eq28_30", |b| {
        cycle(b, &st, |s| {
            attitude::angular_accel_command(
                &gn.k_xi,
                &gn.k_xi_dot,
                &s.xi_c,
                &s.xi_ref_dot,
                &s.xi_ref_ddot,
                &s.xi,
                &s.gyro_f,
            )
        });
    });
    // Eqs. (31)–(33), with μ_f from eq. (5).
    g.bench_function("indi_moment_eq31_33", |b| {
        let j = q.inertia();
        cycle(b, &st, |s| {
            let (mu_f, thrust_f) = q.wrench(&s.omega_f, &s.omega_dot_f);
            let mu_ext = angular_accel::external_moment(j, &s.gyro_f, &s.gyro_dot_f, &s.mu_f);
            let mu_c = angular_accel::moment_incremental(j, &s.mu_f, &s.omega_dot_c, &s.gyro_dot_f);
            (mu_f, thrust_f, mu_ext, mu_c)
        });
    });
    // Eq. (34) on the flight's commands.
    g.bench_function("newton_eq34", |b| {
        cycle(b, &st, |s| {
            allocation::invert(&q, &s.mu_c, s.thrust_c, &s.omega_f, dt34, &settings)
        });
    });
    // Eq. (34), a command out of reach: first solve, saturation priority, second solve.
    g.bench_function("newton_eq34_saturated", |b| {
        let (mu, t, w) = saturated_command::<T>();
        b.iter(|| {
            allocation::invert(
                &q,
                black_box(&mu),
                black_box(t),
                black_box(&w),
                dt34,
                &settings,
            )
        });
    });
    // Eq. (35).
    g.bench_function("motor_speed_eq35", |b| {
        let mut m = MotorSpeedControl::<T>::default();
        let dt = T::one() / cfg.rate_hz;
        cycle(b, &st, |s| {
            m.step(&q, gn.k_i_omega, &s.omega_c, &s.omega_meas, dt, true)
        });
    });
    g.finish();
}

fn main() {
    let (s32, s64) = controller_sizes();
    println!(
        "size_of::<Controller<f32>>() = {s32} bytes, size_of::<Controller<f64>>() = {s64} bytes"
    );
    let rec = record_flight(RECORD_S);
    let mut c = Criterion::default().configure_from_args();
    full_step::<f32>(&mut c, &rec, "f32");
    full_step::<f64>(&mut c, &rec, "f64");
    stages::<f32>(&mut c, &rec, "f32");
    stages::<f64>(&mut c, &rec, "f64");
    c.final_summary();
}
