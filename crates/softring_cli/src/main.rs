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

mod output;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use softring::scene::Scene;
use softring::summary::{RingSummary, Summary};
use softring::{AdvanceStats, Simulation};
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

/// A ring whose step failed at `time`.
struct Failure {
    ring: usize,
    time: f64,
    reason: String,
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
    let mut sims = scene.build().map_err(|e| e.to_string())?;
    let out = args.out.as_ref().map(|p| output::Output::create(p)).transpose()?;
    let wall = Instant::now();
    let mut trackers = vec![RingSummary::default(); sims.len()];
    let mut stats = AdvanceStats::default();
    let mut frames = vec![output::frame(0.0, &sims)];
    let frame_count = (scene.duration / scene.output_interval - 1e-9).ceil().max(1.0) as u64;
    let bar = progress_bar(frame_count);
    let mut failure = None;
    'frames: for k in 1..=frame_count {
        let target = (k as f64 * scene.output_interval).min(scene.duration);
        for (i, (sim, tracker)) in sims.iter_mut().zip(&mut trackers).enumerate() {
            if let Err(e) = advance_to(sim, tracker, &mut stats, target) {
                failure = Some(Failure {
                    ring: i,
                    time: e.time,
                    reason: e.source.to_string(),
                });
                break 'frames;
            }
        }
        frames.push(output::frame(target, &sims));
        if bar.is_hidden() && wall.elapsed() > Duration::from_secs(1) && std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(k);
    }
    bar.finish_and_clear();
    let simulated = frames.last().map_or(0.0, |f| f.time);
    let summary = Summary::new(simulated, wall.elapsed().as_secs_f64(), &stats, trackers);
    if let Some(out) = out {
        out.write(
            &scene,
            &frames,
            &summary,
            failure.as_ref().map(|f| (f.ring, f.time, f.reason.as_str())),
        )?;
    }
    if args.summary_json {
        println!("{}", serde_json::to_string(&summary).map_err(|e| e.to_string())?);
    } else {
        print_table(&summary);
    }
    match failure {
        Some(f) => Err(format!(
            "ring {} failed at t = {} s: {}",
            f.ring, f.time, f.reason
        )),
        None => Ok(()),
    }
}

fn advance_to(
    sim: &mut Simulation,
    tracker: &mut RingSummary,
    stats: &mut AdvanceStats,
    target: f64,
) -> Result<(), softring::AdvanceError> {
    let rod = sim.rod.clone();
    let step = target - sim.state.time;
    if step <= 0.0 {
        return Ok(());
    }
    let result = sim.advance_with(step, |state, report| tracker.observe(&rod, state, report));
    stats.merge(&result?);
    Ok(())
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

fn print_table(s: &Summary) {
    let opt = |v: Option<f64>, digits: usize| v.map_or("—".to_string(), |x| format!("{x:.digits$}"));
    println!(
        "{:>4}  {:>17}  {:>26}  {:>9}  {:>18}",
        "ring", "first contact (s)", "max CoM y after contact (m)", "min A/A0", "max impulse (mN·s)"
    );
    for (i, r) in s.rings.iter().enumerate() {
        println!(
            "{:>4}  {:>17}  {:>26}  {:>9}  {:>18.3}",
            i,
            opt(r.first_contact_time, 4),
            opt(r.max_com_height_after_contact, 4),
            opt(r.min_area_ratio, 4),
            1e3 * r.max_impulse
        );
    }
    println!(
        "simulated {:.3} s in {:.3} s of wall time ({:.0}× real time); steps: {} accepted, {} rejected; {:.2} Newton iterations per solve",
        s.simulated_seconds,
        s.wall_seconds,
        s.realtime_factor,
        s.steps_accepted,
        s.steps_rejected,
        s.newton_iterations_mean
    );
}
