//! The seed's damping models side by side on μ = 0.2 ground: None, Deformation, CenterOfMass, Absolute (γ = 2/s).
//!
//! `cargo run --release --example damping` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use softring_examples::{Example, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "damping: None, Deformation, CenterOfMass, Absolute",
        scene: "damping_side_by_side.ron",
        labels: &["no damping", "Deformation", "CenterOfMass", "Absolute"],
        follow: false,
        replay: true,
        framing: None,
        setup: |_| {},
    })
}
