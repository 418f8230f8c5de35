//! The seed's soft ring with constant pressure (left) beside the isothermal ideal gas (right).
//!
//! `cargo run --release --example pressure` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use softring_examples::{Example, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "pressure: constant and ideal gas",
        scene: "pressure_side_by_side.ron",
        labels: &["constant pressure", "ideal gas"],
        follow: false,
        replay: true,
        framing: None,
        setup: |_| {},
    })
}
