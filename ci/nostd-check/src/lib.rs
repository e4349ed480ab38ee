//! A `#![no_std]` static library exposing one f32 controller step over the C ABI, as a flight
//! computer would link it.
//!
//! Why this proves no_std and no-alloc: this crate defines the `#[panic_handler]`; if anything
//! in the dependency graph linked `std`, the build would fail with a duplicate `panic_impl`
//! lang item. It defines no `#[global_allocator]`; if anything linked `alloc`, building the
//! staticlib would fail with "no global memory allocator found".
#![no_std]

use core::panic::PanicInfo;
use indi_core::{Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor, QuadrotorParams};
use nalgebra::{Matrix3, Vector3, Vector4};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// Size of the f32 controller state in bytes (what a flight computer must reserve).
#[no_mangle]
pub extern "C" fn indi_controller_f32_size() -> usize {
    core::mem::size_of::<Controller<f32>>()
}

/// Builds a default f32 controller in caller-provided storage and runs one hover step,
/// writing the four PWM commands. Returns 0 on success, 1 on configuration error.
///
#[no_mangle]
pub extern "C" fn indi_hover_step_f32(pwm_out: &mut [f32; 4]) -> i32 {
    let quad = match Quadrotor::<f32>::new(QuadrotorParams::paper_default().cast()) {
        Ok(q) => q,
        Err(_) => return 1,
    };
    #[allow(unused_mut)]
    let mut config = ControllerConfig::default_for_rate(500.0);
    // Feature `adaptive`: the estimator compiled in and switched on.
    #[cfg(feature = "adaptive")]
    {
        config.adapt_effectiveness = true;
    }
    let mut ctrl = match Controller::new(quad, Gains::paper_default().cast(), config) {
        Ok(c) => c,
        Err(_) => return 1,
    };
    let w = quad.hover_speed_rad_s(9.80665);
    let m = Measurement {
        position_m: Vector3::zeros(),
        velocity_m_s: Vector3::zeros(),
        rotation: Matrix3::identity(),
        gyro_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::new(0.0, 0.0, -9.80665),
        motor_speeds_rad_s: Vector4::repeat(w),
        mocap_age_s: 0.0,
    };
    let out = ctrl.step(&m, &FlatOutput::hover(Vector3::zeros(), 0.0));
    pwm_out.copy_from_slice(out.pwm.as_slice());
    0
}
