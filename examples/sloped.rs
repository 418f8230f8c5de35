//! The seed's sloped scene: the ring thrown up the 5° slope (μ = 0.4) rolls back down; the camera tracks it (T toggles).
//!
//! `cargo run --release --example sloped` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use softring_examples::{Example, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "sloped: thrown up a 5 degree slope",
        scene: "sloped.ron",
        labels: &["ideal gas, 10 N/m"],
        follow: true,
        replay: true,
        framing: None,
        setup: |_| {},
    })
}
