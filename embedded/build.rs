//! Writes the target's `memory.x` (QEMU mps2 memory map) to OUT_DIR and embeds the expected
//! scenario digest, computed by running the shared scenario on the host.
use std::{env, fs, path::PathBuf};

/// mps2-an385/an386/an500 (Cortex-M3/M4/M7): ZBT SSRAM1 at 0 (code), SSRAM2/3 at 0x2000_0000.
const MPS2: &str = "MEMORY\n{\n  FLASH : ORIGIN = 0x00000000, LENGTH = 1M\n  RAM : ORIGIN = 0x20000000, LENGTH = 256K\n}\n";
/// mps2-an505 (Cortex-M33, boots secure): SSRAM1 secure alias at 0x1000_0000 (the secure
/// vector table address), SSRAM2/3 secure alias at 0x3800_0000.
const MPS2_TZ: &str = "MEMORY\n{\n  FLASH : ORIGIN = 0x10000000, LENGTH = 1M\n  RAM : ORIGIN = 0x38000000, LENGTH = 256K\n}\n";

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    let target = env::var("TARGET").unwrap_or_default();
    let memory = if target.starts_with("thumbv8m") {
        MPS2_TZ
    } else {
        MPS2
    };
    fs::write(out.join("memory.x"), memory).expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());

    let (digest, cov) = indi_scenario::run::<f32>().expect("scenario controller configuration");
    assert_eq!(
        cov.non_finite, 0,
        "host scenario produced non-finite commands"
    );
    fs::write(
        out.join("expected.rs"),
        format!(
            "/// FNV-1a digest of the f32 scenario outputs, computed on the host ({}).\n\
             pub const EXPECTED_DIGEST: u64 = 0x{:016x};\n",
            env::var("HOST").unwrap_or_default(),
            digest.0
        ),
    )
    .expect("write expected.rs");
    println!("cargo:rerun-if-changed=build.rs");
}
