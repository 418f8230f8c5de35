//! The seed's bouncing ring twice, side by side: frictionless ground on the
//! left, μ = 0.2 on the right (`assets/scenes/bouncing_pair.ron`).
//!
//! `cargo run --release --example bouncing` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use softring_examples::{Example, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "bouncing: frictionless and μ = 0.2",
        scene: "bouncing_pair.ron",
        labels: &["frictionless", "mu = 0.2"],
        follow: false,
        replay: true,
        framing: None,
        setup: |_| {},
    })
}
