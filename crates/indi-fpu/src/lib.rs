//! # indi-fpu
//!
//! The one floating-point instruction that `indi-core` needs but cannot reach by itself:
//! the hardware single-precision square root.
//!
//! Why a separate crate: `indi-core` is `#![forbid(unsafe_code)]`, and on `no_std` Arm targets
//! stable Rust has no safe path to `vsqrt.f32` (`f32::sqrt` lives in `std`, the `core`
//! intrinsic is unstable, and `libm::sqrtf` is a bit-by-bit software routine on 32-bit Arm).
//! The only stable route is one line of inline assembly, kept here, in a crate of one
//! function, where it can be reviewed on its own.
//!
//! Results are correctly rounded (IEEE 754 `squareRoot`) on every target: `vsqrt.f32` is,
//! `libm::sqrtf` is, so host and microcontroller builds produce identical bits.
#![no_std]
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

#[cfg(test)]
extern crate std;

/// `√x` in single precision, correctly rounded; NaN for x < 0 or NaN, `+∞` for `+∞`, and
/// `−0` for `−0` (IEEE 754).
///
/// On hard-float Arm (`target_abi = "eabihf"`: Cortex-M4F, M7, M33 with FPU, Cortex-A)
/// this is the single instruction `vsqrt.f32` (14 cycles on a Cortex-M4F); elsewhere it is
/// `libm::sqrtf` (the `sqrtss` instruction on x86_64).
#[inline(always)]
pub fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let bits: u32;
        // SAFETY: `vsqrt.f32` on s0, which is declared clobbered; the value travels through
        // core registers (the `sreg` operand class needs the double-precision `vfp2`
        // feature, which single-precision FPUs such as the M4F's do not have). No memory,
        // no stack. Every eabihf target has the VFP unit.
        unsafe {
            core::arch::asm!(
                "vmov s0, {x}",
                "vsqrt.f32 s0, s0",
                "vmov {y}, s0",
                x = in(reg) x.to_bits(),
                y = lateout(reg) bits,
                out("s0") _,
                options(pure, nomem, nostack, preserves_flags),
            );
        }
        f32::from_bits(bits)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::sqrtf;

    /// Bit-identical to the correctly rounded square root over many magnitudes, including
    /// subnormals, and the IEEE special cases.
    #[test]
    fn correctly_rounded_and_special_cases() {
        let mut bits = 1u32;
        while bits < 0x7f80_0000 {
            let x = f32::from_bits(bits);
            let y = sqrtf(x);
            // The correctly rounded result r satisfies |r² − x| minimal; check against the
            // f64 square root, which is exact enough to round correctly to f32.
            let want = (f64::from(x)).sqrt() as f32;
            assert_eq!(y.to_bits(), want.to_bits(), "sqrt({x:e})");
            bits = bits.wrapping_add(0x1357) | 1;
        }
        assert!(sqrtf(-1.0).is_nan() && sqrtf(f32::NAN).is_nan());
        assert_eq!(sqrtf(f32::INFINITY), f32::INFINITY);
        assert_eq!(sqrtf(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(sqrtf(0.0).to_bits(), 0);
        assert_eq!(sqrtf(4.0), 2.0);
    }
}
