//! Link-time no-panic check of `indi_core::Controller::step` (and `reset`) for `f32` and `f64`.
//!
//! How it works: the `#[panic_handler]` below calls `indi_core_step_reachable_panic`, an
//! `extern "C"` function that no object file defines. The `#[no_mangle]` entry points run
//! `step` and `reset` on a controller, measurement and reference hidden from the optimiser by
//! `core::hint::black_box`, and `_start` calls them. With `panic = "abort"`, fat LTO and
//! opt-level 3, every panic path the optimiser cannot prove dead (an `unwrap`, an out-of-bounds
//! index, an `assert!` in a dependency, ...) keeps a call to the panic handler, so the final
//! link fails with an undefined reference to that symbol. A clean link therefore means that no
//! code reachable from `step` or `reset` can panic, whatever the inputs and controller state
//! (to the extent that `black_box` hides them, which it does for these by-reference values).
//!
//! Build: `cargo build --release --locked --manifest-path ci/nopanic-check/Cargo.toml`
//! (scripts/test.sh). Linux x86_64 only (`_start` below, `-nostartfiles` in build.rs). Running
//! it is not needed; if run, it performs one step and one reset of each type and exits 0.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::panic::PanicInfo;

use indi_core::{
    ControlOutput, Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor,
    QuadrotorParams, Real,
};
use nalgebra::{Matrix3, Vector3, Vector4};

extern "C" {
    /// Defined nowhere on purpose: any reference to it that survives LTO fails the link.
    fn indi_core_step_reachable_panic() -> !;
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    // SAFETY: never executes if the link succeeds (the symbol does not exist).
    unsafe { indi_core_step_reachable_panic() }
}

/// One f32 controller step (what a flight computer calls at 500 Hz).
#[no_mangle]
#[inline(never)]
pub extern "C" fn indi_step_f32(
    ctrl: &mut Controller<f32>,
    measurement: &Measurement<f32>,
    reference: &FlatOutput<f32>,
    out: &mut ControlOutput<f32>,
) {
    *out = ctrl.step(measurement, reference);
}

/// One f64 controller step.
#[no_mangle]
#[inline(never)]
pub extern "C" fn indi_step_f64(
    ctrl: &mut Controller<f64>,
    measurement: &Measurement<f64>,
    reference: &FlatOutput<f64>,
    out: &mut ControlOutput<f64>,
) {
    *out = ctrl.step(measurement, reference);
}

/// Controller reset (re-validates and rebuilds the state; also called in flight).
#[no_mangle]
#[inline(never)]
pub extern "C" fn indi_reset_f32(ctrl: &mut Controller<f32>) {
    ctrl.reset();
}

/// Controller reset, f64.
#[no_mangle]
#[inline(never)]
pub extern "C" fn indi_reset_f64(ctrl: &mut Controller<f64>) {
    ctrl.reset();
}

fn hover_measurement<T: Real>(w: T) -> Measurement<T> {
    Measurement {
        position_m: Vector3::zeros(),
        velocity_m_s: Vector3::zeros(),
        rotation: Matrix3::identity(),
        gyro_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::new(T::zero(), T::zero(), nalgebra::convert(-9.80665)),
        motor_speeds_rad_s: Vector4::repeat(w),
        mocap_age_s: T::zero(),
    }
}

/// Builds a default controller, then hides it (and every input) behind `black_box` so that the
/// step is compiled for arbitrary state and input, and runs one step. 0 on success.
fn run<T: Real>(
    step: extern "C" fn(&mut Controller<T>, &Measurement<T>, &FlatOutput<T>, &mut ControlOutput<T>),
    reset: extern "C" fn(&mut Controller<T>),
) -> i32 {
    let Ok(quad) = Quadrotor::<T>::new(QuadrotorParams::paper_default().cast()) else {
        return 1;
    };
    #[allow(unused_mut)]
    let mut config = ControllerConfig::default_for_rate(nalgebra::convert(500.0));
    // Feature `adaptive`: the estimator switched on (and the whole controller black-boxed
    // below, so the option is unknown to the optimiser and both paths are checked).
    #[cfg(feature = "adaptive")]
    {
        config.adapt_effectiveness = true;
    }
    let Ok(ctrl) = Controller::new(quad, Gains::paper_default().cast(), config) else {
        return 1;
    };
    let mut ctrl = black_box(ctrl);
    let m = black_box(hover_measurement(
        quad.hover_speed_rad_s(nalgebra::convert(9.80665)),
    ));
    let r = black_box(FlatOutput::hover(Vector3::zeros(), T::zero()));
    let mut out = black_box(ctrl.step(&m, &r));
    black_box(step)(black_box(&mut ctrl), &m, &r, &mut out);
    black_box(&out);
    black_box(reset)(black_box(&mut ctrl));
    black_box(&ctrl);
    0
}

// Process entry (linked with `-nostartfiles`, see build.rs): align the stack as the System V
// ABI requires at a call, then call `indi_nopanic_main`, which never returns.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
core::arch::global_asm!(
    ".globl _start",
    "_start:",
    "xor ebp, ebp",
    "and rsp, -16",
    "call {main}",
    "ud2",
    main = sym indi_nopanic_main,
);

/// One step and one reset of each type, then exit (status 0 if both controllers were built).
extern "C" fn indi_nopanic_main() -> ! {
    let code =
        run::<f32>(indi_step_f32, indi_reset_f32) | run::<f64>(indi_step_f64, indi_reset_f64);
    exit(code)
}

#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn exit(code: i32) -> ! {
    // SAFETY: the Linux `exit_group` system call (231) takes one integer and does not return.
    unsafe {
        core::arch::asm!("syscall", in("rax") 231usize, in("rdi") code as isize, options(noreturn, nostack))
    }
}
