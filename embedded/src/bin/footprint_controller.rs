//! Flash of the controller: builds `Controller<f32>` (paper vehicle and gains) and runs one
//! step on black-boxed inputs, so every path of `Controller::new` and `step` is kept.
//! Compare with `footprint-empty`.
#![no_std]
#![no_main]

use core::hint::black_box;

use cortex_m_rt::entry;
use indi_core::{Controller, FlatOutput, Measurement};
use indi_firmware::exit;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Every output is black-boxed, so that no part of the step is dropped as unused (a flight
/// computer logs them).
#[inline(never)]
fn step(ctrl: &mut Controller<f32>, m: &Measurement<f32>, r: &FlatOutput<f32>, dt_s: f32) -> f32 {
    let out = black_box(ctrl.step_dt(m, r, dt_s));
    out.pwm.sum()
}

#[entry]
fn main() -> ! {
    let Ok(ctrl) = indi_scenario::controller::<f32>() else {
        exit(false)
    };
    let mut ctrl = black_box(ctrl);
    let m = black_box(Measurement {
        position_m: Vector3::zeros(),
        velocity_m_s: Vector3::zeros(),
        rotation: Matrix3::identity(),
        gyro_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::new(0.0, 0.0, -9.80665),
        motor_speeds_rad_s: Vector4::repeat(1000.0),
        mocap_age_s: 0.0,
    });
    let r = black_box(FlatOutput::hover(Vector3::zeros(), 0.0));
    let s = step(&mut ctrl, &m, &r, black_box(0.002));
    exit(black_box(s).is_finite())
}
