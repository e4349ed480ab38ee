//! Prints the host digest of the scenario (what the firmware must reproduce) and its coverage.
//!
//! `cargo run --release --manifest-path embedded/Cargo.toml -p indi-scenario --bin digest`
fn main() {
    let (d32, c32) = indi_scenario::run::<f32>().expect("controller configuration");
    let (d64, c64) = indi_scenario::run::<f64>().expect("controller configuration");
    println!("host f32 digest {:016x} {c32:?}", d32.0);
    println!("host f64 digest {:016x} {c64:?}", d64.0);
    // Newton iterations per step over the realistic part (hover + eq. (36)).
    for (name, n) in [
        ("f32", realistic_iterations::<f32>()),
        ("f64", realistic_iterations::<f64>()),
    ] {
        println!("host {name}: {n:.2} Newton iterations per step (hover + eq. (36) segments)");
    }
    if c32.non_finite != 0 || c64.non_finite != 0 {
        std::process::exit(1);
    }
}

fn realistic_iterations<T: indi_scenario::Scalar>() -> f64 {
    let mut ctrl = indi_scenario::controller::<T>().expect("controller configuration");
    let mut sc = indi_scenario::Scenario::<T>::new();
    let mut it = 0u32;
    for i in indi_scenario::REALISTIC {
        it += u32::from(
            indi_scenario::step(&mut ctrl, &sc.input(i))
                .status
                .newton_iterations,
        );
    }
    f64::from(it) / indi_scenario::REALISTIC.len() as f64
}
