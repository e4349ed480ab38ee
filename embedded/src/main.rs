//! The measured firmware: runs the shared scenario (`indi-scenario`) through
//! `Controller<f32>`, counts instructions per step with SysTick under `qemu -icount shift=0`,
//! measures the stack used by each step (painted window), hashes every output, and exits
//! non-zero if the digest differs from the host's (embedded by build.rs).
//!
//! Output (parsed by run.sh): one `segment` line per scenario segment and a final
//! `RESULT key=value ...` line.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::sync::atomic::{compiler_fence, Ordering};

use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;
use indi_core::{ControlOutput, Controller};
use indi_firmware::{
    calibrate, core_name, exit, flight_loop, paint_stack, stack_used, start_systick, systick_now,
    ticks_between, Stats, STACK_WINDOW,
};
use indi_scenario::{Coverage, Digest, Input, Scenario, REALISTIC, SEGMENTS, STEPS};

include!(concat!(env!("OUT_DIR"), "/expected.rs"));

/// The measured step. `inline(never)` and `black_box`ed arguments keep LLVM from moving
/// controller work across the SysTick reads (it did, by 22 %, without them).
#[inline(never)]
fn measured_step(ctrl: &mut Controller<f32>, input: &Input<f32>) -> ControlOutput<f32> {
    indi_scenario::step(ctrl, input)
}

#[entry]
fn main() -> ! {
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        exit(false)
    };
    start_systick(&mut cp.SYST);
    let (cal_instr, cal_ticks) = calibrate();
    // Instructions per tick, rounded (40 at the mps2 boards' 25 MHz SYSCLK).
    let ipt = (cal_instr + cal_ticks / 2) / cal_ticks.max(1);
    hprintln!(
        "indi-firmware on {}: calibration {} instructions = {} SysTick ticks -> {} instructions/tick",
        core_name(),
        cal_instr,
        cal_ticks,
        ipt
    );

    let Ok(mut ctrl) = indi_scenario::controller::<f32>() else {
        hprintln!("controller configuration rejected");
        exit(false)
    };
    let mut sc = Scenario::<f32>::new();
    let mut seg = [Stats::default(); SEGMENTS.len()];
    let (mut all, mut realistic, mut stack) = (Stats::default(), Stats::default(), 0usize);
    let (mut dig, mut cov) = (Digest::default(), Coverage::default());
    for i in 0..STEPS {
        let input = sc.input(i);
        let sp = paint_stack();
        compiler_fence(Ordering::SeqCst);
        let t0 = systick_now();
        let out = measured_step(black_box(&mut ctrl), black_box(&input));
        let t1 = systick_now();
        compiler_fence(Ordering::SeqCst);
        let out = black_box(out);
        stack = stack.max(stack_used(sp));
        let instr = ticks_between(t0, t1) * ipt;
        all.add(instr);
        if REALISTIC.contains(&i) {
            realistic.add(instr);
        }
        for (s, (_, range)) in seg.iter_mut().zip(SEGMENTS.iter()) {
            if range.contains(&i) {
                s.add(instr);
            }
        }
        dig.update(&out);
        cov.update(&out);
    }
    for (s, (name, _)) in seg.iter().zip(SEGMENTS.iter()) {
        hprintln!(
            "segment {:<10} steps {:>4}  instructions/step min {:>6} mean {:>6} max {:>6}",
            name,
            s.n,
            s.min,
            s.mean(),
            s.max
        );
    }
    hprintln!("coverage {:?}", cov);
    let loop_ok = flight_loop::demo();
    let matches = dig.0 == EXPECTED_DIGEST;
    hprintln!(
        "RESULT core={} ipt={} realistic_min={} realistic_mean={} realistic_max={} all_min={} all_mean={} all_max={} stack_bytes={} stack_window={} controller_bytes={} digest={:016x} expected={:016x} match={} nonfinite={} flight_loop_ok={}",
        core_name(),
        ipt,
        realistic.min,
        realistic.mean(),
        realistic.max,
        all.min,
        all.mean(),
        all.max,
        stack,
        STACK_WINDOW,
        core::mem::size_of::<Controller<f32>>(),
        dig.0,
        EXPECTED_DIGEST,
        u8::from(matches),
        cov.non_finite,
        u8::from(loop_ok)
    );
    exit(matches && cov.non_finite == 0 && stack < STACK_WINDOW && loop_ok)
}
