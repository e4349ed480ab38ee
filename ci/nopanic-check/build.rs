//! Links the binary without the C runtime's start files: `src/main.rs` provides `_start`.
fn main() {
    println!("cargo:rustc-link-arg-bins=-nostartfiles");
    // core lowers large copies to memcpy/memset; no_std links no libc by default.
    println!("cargo:rustc-link-arg-bins=-lc");
    println!("cargo:rerun-if-changed=build.rs");
}
