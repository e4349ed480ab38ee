//! Flash baseline: the same runtime, semihosting and exit as `footprint-controller`, with
//! black-boxed inputs but no controller. `size(controller) − size(empty)` is the flash the
//! controller (construction, validation, one step) adds to a firmware.
#![no_std]
#![no_main]

use core::hint::black_box;

use cortex_m_rt::entry;
use indi_firmware::exit;

#[entry]
fn main() -> ! {
    let input = black_box([0.0f32; 64]);
    let out = black_box(input[3] + input[5]);
    exit(black_box(out) == 0.0)
}
