//! Prints the host digest of the scenario (what the firmware must reproduce) and its coverage.
//!
//! `cargo run --release --manifest-path embedded/Cargo.toml -p indi-scenario --bin digest`
fn main() {
    let (d32, c32) = indi_scenario::run::<f32>().expect("controller configuration");
    let (d64, c64) = indi_scenario::run::<f64>().expect("controller configuration");
    println!("host f32 digest {:016x} {c32:?}", d32.0);
    println!("host f64 digest {:016x} {c64:?}", d64.0);
    if c32.non_finite != 0 || c64.non_finite != 0 {
        std::process::exit(1);
    }
}
