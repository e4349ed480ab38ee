//! Support code shared by the firmware binaries: exit and panic through semihosting, the
//! SysTick instruction counter, stack painting, and [`flight_loop`], the HAL-agnostic
//! example of the controller loop on a real flight computer.
#![no_std]

pub mod flight_loop;

use core::arch::asm;
use core::panic::PanicInfo;

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_semihosting::debug;

/// Ends the QEMU run with status 0 (`true`) or 1 (`false`), through semihosting.
pub fn exit(success: bool) -> ! {
    debug::exit(if success {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Not reached under QEMU; on hardware without a debugger, park.
    loop {
        cortex_m::asm::wfi();
    }
}

#[cfg(not(feature = "link-time-nopanic"))]
#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    cortex_m_semihosting::hprintln!("PANIC: {}", info);
    exit(false)
}

#[cfg(feature = "link-time-nopanic")]
extern "C" {
    /// Defined nowhere on purpose (like ci/nopanic-check): any reference that survives LTO
    /// fails the link.
    fn indi_firmware_reachable_panic() -> !;
}

/// With `--features link-time-nopanic` the link fails if any panic path is reachable.
#[cfg(feature = "link-time-nopanic")]
#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    // SAFETY: never executes if the link succeeds (the symbol does not exist).
    unsafe { indi_firmware_reachable_panic() }
}

/// Starts SysTick as a free-running 24-bit down-counter on the core clock (no interrupt).
///
/// QEMU has no DWT cycle counter; under `-icount shift=0` one instruction is one nanosecond
/// of virtual time and SysTick ticks at the board's SYSCLK, so ticks × instructions-per-tick
/// ([`calibrate`]) counts instructions.
pub fn start_systick(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00ff_ffff);
    syst.clear_current();
    syst.enable_counter();
}

/// Current SysTick value (counts down).
#[inline(always)]
pub fn systick_now() -> u32 {
    SYST::get_current()
}

/// Ticks elapsed from `t0` to `t1` (modulo the 24-bit wrap).
#[inline(always)]
pub fn ticks_between(t0: u32, t1: u32) -> u32 {
    t0.wrapping_sub(t1) & 0x00ff_ffff
}

/// Instructions per SysTick tick, measured: a loop of exactly 2·N instructions
/// (`subs`, `bne`) is timed. Returns (instructions, ticks).
pub fn calibrate() -> (u32, u32) {
    const N: u32 = 200_000;
    let t0 = systick_now();
    // SAFETY: a register-only countdown loop; no memory, no stack.
    unsafe {
        asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) N => _,
            options(nomem, nostack),
        );
    }
    let t1 = systick_now();
    (2 * N, ticks_between(t0, t1))
}

/// Byte pattern of painted stack.
pub const STACK_PATTERN: u32 = 0xdead_beef;
/// Bytes painted below the stack pointer before each measured step.
pub const STACK_WINDOW: usize = 4096;

/// Paints the `STACK_WINDOW` bytes below the current stack pointer with `STACK_PATTERN`,
/// without itself using the stack, and returns that stack pointer. Inline, so the caller's
/// stack pointer is the one painted below.
#[inline(always)]
pub fn paint_stack() -> usize {
    let sp: usize;
    // SAFETY: writes only below the stack pointer, which is free stack (no interrupt uses
    // it: none is enabled); the RAM region is ≥ 64 KiB, far more than the window.
    unsafe {
        asm!(
            "mov {sp}, sp",
            "sub {p}, {sp}, #{w}",
            "2:",
            "str {pat}, [{p}], #4",
            "cmp {p}, {sp}",
            "blo 2b",
            sp = out(reg) sp,
            p = out(reg) _,
            pat = in(reg) STACK_PATTERN,
            w = const STACK_WINDOW,
            options(nostack),
        );
    }
    sp
}

/// Bytes of the window below `sp` that were written since [`paint_stack`] (the deepest
/// non-pattern word). `STACK_WINDOW` means the window overflowed.
#[inline(always)]
pub fn stack_used(sp: usize) -> usize {
    let mut a = sp - STACK_WINDOW;
    while a < sp {
        // SAFETY: reads of the painted window, word aligned (sp is 8-byte aligned).
        if unsafe { core::ptr::read_volatile(a as *const u32) } != STACK_PATTERN {
            break;
        }
        a += 4;
    }
    sp - a
}

/// The core's name from CPUID.PARTNO.
pub fn core_name() -> &'static str {
    // SAFETY: read-only access to the always-present SCB CPUID register.
    let cpuid = unsafe { (*cortex_m::peripheral::CPUID::PTR).base.read() };
    match (cpuid >> 4) & 0xfff {
        0xc23 => "Cortex-M3",
        0xc24 => "Cortex-M4",
        0xc27 => "Cortex-M7",
        0xd21 => "Cortex-M33",
        _ => "unknown",
    }
}

/// Integer min/mean/max accumulator (no float formatting in the image).
#[derive(Debug, Clone, Copy)]
pub struct Stats {
    /// Smallest sample.
    pub min: u32,
    /// Largest sample.
    pub max: u32,
    /// Sum of samples.
    pub sum: u64,
    /// Number of samples.
    pub n: u32,
}

impl Default for Stats {
    fn default() -> Self {
        Stats {
            min: u32::MAX,
            max: 0,
            sum: 0,
            n: 0,
        }
    }
}

impl Stats {
    /// Adds a sample.
    pub fn add(&mut self, x: u32) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        self.sum += u64::from(x);
        self.n += 1;
    }
    /// Rounded mean (0 if empty).
    pub fn mean(&self) -> u32 {
        if self.n == 0 {
            0
        } else {
            ((self.sum + u64::from(self.n) / 2) / u64::from(self.n)) as u32
        }
    }
}
