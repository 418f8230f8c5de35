//! `softring`: run a scene file headless.
//!
//! `softring run SCENE.ron [--out TRAJ.json] [--duration SECONDS] [--summary-json]`
//!
//! Steps every ring of the scene for its duration, shows a progress bar on
//! a terminal for runs longer than a second, prints a summary table (or,
//! with `--summary-json`, one JSON object) and writes the trajectory in the
//! seed viewer's format. Bad input and failed runs exit non-zero with a
//! one-line reason; a failed run still writes every frame computed before
//! the failure.

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use softring::scene::Scene;
use softring_cli::output::Output;
use softring_cli::simulate;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "softring",
    version,
    about = "Soft inflatable rings: run a scene file headless"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene file and report on it.
    Run(RunArgs),
}

#[derive(Args)]
struct RunArgs {
    /// The scene file (RON).
    scene: PathBuf,
    /// Write the trajectory (seed viewer JSON) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated seconds, overriding the scene's duration.
    #[arg(long)]
    duration: Option<f64>,
    /// Print the summary as one JSON object on stdout instead of the table.
    #[arg(long)]
    summary_json: bool,
}

fn main() -> ExitCode {
    let Command::Run(args) = Cli::parse().command;
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(reason) => {
            eprintln!("softring: {reason}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &RunArgs) -> Result<(), String> {
    let mut scene = Scene::load(&args.scene).map_err(|e| e.to_string())?;
    if let Some(d) = args.duration {
        if !(d > 0.0 && d.is_finite()) {
            return Err(format!(
                "--duration must be a positive number of seconds, got {d}"
            ));
        }
        scene.duration = d;
    }
    scene.build().map_err(|e| e.to_string())?;
    let out = args.out.as_ref().map(|p| Output::create(p)).transpose()?;
    let bar = progress_bar(1);
    let started = Instant::now();
    let run = simulate(&scene, |done, total| {
        if bar.is_hidden() && started.elapsed() > Duration::from_secs(1) && std::io::stderr().is_terminal() {
            bar.set_length(total);
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(done);
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let failure = run.failure.as_ref().map(|f| (f.ring, f.time, f.reason.as_str()));
    if let Some(out) = out {
        out.write(&scene, &run.frames, &run.summary, failure)?;
    }
    if args.summary_json {
        println!(
            "{}",
            serde_json::to_string(&run.summary).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", run.summary);
    }
    match run.failure {
        Some(f) => Err(format!(
            "ring {} failed at t = {} s: {}",
            f.ring, f.time, f.reason
        )),
        None => Ok(()),
    }
}

fn progress_bar(frames: u64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(frames), ProgressDrawTarget::hidden());
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {percent:>3}% simulated, {elapsed} elapsed, ETA {eta}")
    {
        bar.set_style(style);
    }
    bar
}
