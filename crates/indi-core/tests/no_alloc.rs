//! The controller never touches the heap: a counting global allocator (this test binary is
//! `std`) sees zero allocations, reallocations and frees over construction and many steps of
//! `Controller<f32>` and `Controller<f64>`, through flight-like, saturating and invalid input
//! (the validation, saturation-priority and failsafe paths included).
//!
//! `cargo test -p indi-core --test no_alloc -- --nocapture` also prints `size_of` of the
//! controller state.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use indi_core::gains::PoleDesign;
use indi_core::kinematics::rotation_from_euler;
use indi_core::{
    c, flatness, Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor,
    QuadrotorParams, Real,
};
use nalgebra::{Vector3, Vector4};

/// Counts heap operations of the current thread while counting is switched on. Per-thread
/// state, so the test harness's other threads cannot disturb a measurement.
struct CountingAllocator;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static OPERATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: never panic inside the allocator (e.g. during thread teardown).
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = OPERATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Heap operations performed by `f` on this thread, and its result.
fn heap_operations<R>(f: impl FnOnce() -> R) -> (u64, R) {
    OPERATIONS.with(|n| n.set(0));
    COUNTING.with(|on| on.set(true));
    let r = f();
    COUNTING.with(|on| on.set(false));
    (OPERATIONS.with(Cell::get), r)
}

const G: f64 = 9.80665;
const RATE_HZ: f64 = 500.0;
/// Steps per precision: 40 s of flight at 500 Hz.
const STEPS: usize = 20_000;

/// Deterministic noise in [−1, 1) (xorshift64*), no heap.
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        x as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn v3(&mut self, s: f64) -> Vector3<f64> {
        Vector3::new(self.next() * s, self.next() * s, self.next() * s)
    }
}

/// Eq. (36) with k = 0.9 and a constant yaw rate: flat outputs up to snap at t.
fn eq36(t: f64) -> FlatOutput<f64> {
    let (k, r_xy, r_z, yaw_rate) = (0.9_f64, 1.5, 0.5, 1.0);
    // n-th derivative of sin(w t) and cos(w t).
    let d = |w: f64, n: i32| {
        let ph = w * t + f64::from(n) * core::f64::consts::FRAC_PI_2;
        (w.powi(n) * ph.sin(), w.powi(n) * ph.cos())
    };
    let at = |n: i32| {
        let (s1, c1) = d(k, n);
        let (_, c2) = d(2.0 * k, n);
        let (_, c23) = d(2.0 * k / 3.0, n);
        let one = if n == 0 { 1.0 } else { 0.0 };
        Vector3::new(
            r_xy * (s1 + c1 - c2),
            r_xy * (c1 - c2 + c23 - one),
            r_z * (c2 + s1 - one),
        )
    };
    FlatOutput {
        position_m: at(0),
        velocity_m_s: at(1),
        acceleration_m_s2: at(2),
        jerk_m_s3: at(3),
        snap_m_s4: at(4),
        yaw_rad: yaw_rate * t,
        yaw_rate_rad_s: yaw_rate,
        yaw_acc_rad_s2: 0.0,
    }
}

/// Step k's input: near the reference state (attitude and rates from flatness, noisy
/// sensors), with stretches of large position error (saturating commands) and of NaN
/// channels (validation, then failsafe after 25 steps).
fn input(k: usize, noise: &mut Noise, w_hover: f64) -> (Measurement<f64>, FlatOutput<f64>) {
    let t = k as f64 / RATE_HZ;
    let r = eq36(t);
    let ff = flatness::reference(&r, G, 1.0, true, true);
    let xi = ff.xi_ref + noise.v3(0.03);
    let rot = rotation_from_euler(&xi);
    let offset = if (k / 500) % 7 == 3 {
        Vector3::new(4.0, -3.0, 2.0) // far off the reference: saturated thrust and moments
    } else {
        noise.v3(0.02)
    };
    let w_trim = w_hover * (-ff.tau_ref / G).sqrt();
    let mut m = Measurement {
        position_m: r.position_m + offset,
        velocity_m_s: r.velocity_m_s + noise.v3(0.05),
        rotation: rot,
        gyro_rad_s: ff.omega_ref + noise.v3(0.05),
        accel_m_s2: rot.transpose() * (r.acceleration_m_s2 - Vector3::new(0.0, 0.0, G))
            + noise.v3(0.3),
        motor_speeds_rad_s: Vector4::repeat(w_trim) + Vector4::from_fn(|_, _| 20.0 * noise.next()),
        mocap_age_s: 0.0,
    };
    let phase = k % 2000;
    if (1000..1040).contains(&phase) {
        m.gyro_rad_s[1] = f64::NAN; // 40 invalid steps: failsafe from the 25th
    } else if phase == 1500 {
        m.rotation[(0, 0)] = f64::INFINITY;
    }
    (m, r)
}

fn cast3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(c::<T>)
}

fn cast_input<T: Real>(
    m: &Measurement<f64>,
    r: &FlatOutput<f64>,
) -> (Measurement<T>, FlatOutput<T>) {
    (
        Measurement {
            position_m: cast3(&m.position_m),
            velocity_m_s: cast3(&m.velocity_m_s),
            rotation: m.rotation.map(c::<T>),
            gyro_rad_s: cast3(&m.gyro_rad_s),
            accel_m_s2: cast3(&m.accel_m_s2),
            motor_speeds_rad_s: m.motor_speeds_rad_s.map(c::<T>),
            mocap_age_s: c::<T>(m.mocap_age_s),
        },
        FlatOutput {
            position_m: cast3(&r.position_m),
            velocity_m_s: cast3(&r.velocity_m_s),
            acceleration_m_s2: cast3(&r.acceleration_m_s2),
            jerk_m_s3: cast3(&r.jerk_m_s3),
            snap_m_s4: cast3(&r.snap_m_s4),
            yaw_rad: c::<T>(r.yaw_rad),
            yaw_rate_rad_s: c::<T>(r.yaw_rate_rad_s),
            yaw_acc_rad_s2: c::<T>(r.yaw_acc_rad_s2),
        },
    )
}

/// What the run went through, so the test can check that every path was exercised.
#[derive(Debug, Default)]
struct Coverage {
    saturated: usize,
    prioritised: usize,
    invalid: usize,
    failsafe: usize,
    pwm_sum: f64,
}

/// Constructs a `Controller<T>` (vehicle, gains, configuration, filter design) and steps it
/// `STEPS` times, all inside the counted region. Inputs are generated inside it as well (on
/// the stack), so any heap use anywhere in the loop would be caught.
fn run<T: Real>() -> (u64, Coverage) {
    let (ops, cov) = heap_operations(|| {
        let quad = Quadrotor::new(QuadrotorParams::paper_default().cast::<T>())
            .unwrap_or_else(|_| panic!("quad"));
        // Stiff gains (tilt 15, position 6 rad/s: the default before the timing model) so that
        // the synthetic inputs below drive the motors into their bounds and the saturation
        // priority runs: the test is about covering every path without the heap.
        let stiff = PoleDesign {
            position_omega_rad_s: 6.0,
            tilt_omega_rad_s: 15.0,
            ..PoleDesign::paper_default()
        };
        let gains = Gains::from_poles(&stiff, &Quadrotor::paper_default(), G)
            .unwrap_or_else(|_| panic!("gains"))
            .cast::<T>();
        let cfg = ControllerConfig::default_for_rate(c::<T>(RATE_HZ));
        let mut ctrl = Controller::new(quad, gains, cfg).unwrap_or_else(|_| panic!("controller"));
        let w_hover = QuadrotorParams::paper_default().mass_kg * G
            / (4.0 * QuadrotorParams::paper_default().k_tau_n_s2_rad2);
        let w_hover = w_hover.sqrt();
        let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
        let mut cov = Coverage::default();
        for k in 0..STEPS {
            let (m, r) = input(k, &mut noise, w_hover);
            let (m, r) = cast_input::<T>(&m, &r);
            let out = ctrl.step(black_box(&m), black_box(&r));
            let s = black_box(out).status;
            cov.saturated += usize::from(s.saturated_motors != 0);
            cov.prioritised += usize::from(s.allocation_priority != 0);
            cov.invalid += usize::from(s.invalid_inputs != 0);
            cov.failsafe += usize::from(s.failsafe);
            cov.pwm_sum += nalgebra::try_convert::<T, f64>(out.pwm.sum()).unwrap_or(f64::NAN);
            if k == STEPS / 2 {
                ctrl.reset();
            }
        }
        cov
    });
    (ops, cov)
}

fn check<T: Real>(name: &str) {
    let (ops, cov) = run::<T>();
    println!(
        "Controller<{name}>: {STEPS} steps + construction + reset: {ops} heap operations; {cov:?}"
    );
    assert_eq!(ops, 0, "Controller<{name}> used the heap {ops} times");
    assert!(cov.saturated > 0 && cov.prioritised > 0, "{cov:?}");
    assert!(cov.invalid > 0 && cov.failsafe > 0, "{cov:?}");
    assert!(cov.pwm_sum.is_finite());
}

#[test]
fn counting_allocator_counts() {
    let (ops, v) = heap_operations(|| black_box(vec![1u8; 64]));
    drop(v);
    assert!(ops >= 1, "the counting allocator saw nothing");
}

#[test]
fn controller_f32_never_allocates() {
    check::<f32>("f32");
}

#[test]
fn controller_f64_never_allocates() {
    check::<f64>("f64");
}

#[test]
fn controller_state_size() {
    let s32 = core::mem::size_of::<Controller<f32>>();
    let s64 = core::mem::size_of::<Controller<f64>>();
    println!("size_of::<Controller<f32>>() = {s32} bytes");
    println!("size_of::<Controller<f64>>() = {s64} bytes");
    // The whole state (vehicle model, gains, configuration, filters, integrators, held inputs,
    // the 64-interval IMU history of the latency compensation and the two alignment delay
    // lines) fits in 4 KiB in f32: a few percent of a flight computer's RAM. The history alone
    // is 64 × 8 scalars = 2 KiB; the state without it was 824 bytes. Measured 3640 bytes on a
    // 64-bit host (3612 on the 32-bit Cortex-M).
    // With the `adaptive` feature (not the firmware's configuration) the estimators add the
    // RLS state and, for the motor time constants, a filter bank and a delay line: 4360 bytes
    // measured on the host, held to 4.5 KiB.
    let budget = if cfg!(feature = "adaptive") {
        4608
    } else {
        4096
    };
    assert!(
        s32 <= budget,
        "Controller<f32> grew to {s32} bytes (budget {budget})"
    );
}
