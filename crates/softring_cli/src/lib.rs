//! The engine behind the `softring` command: run a scene frame by frame,
//! collecting output frames and the summary. `main.rs` is the command
//! line around it; the scene benchmark calls it directly.

pub mod output;

use softring::scene::{Scene, SceneError};
pub use softring::summary::Failure;
use softring::summary::{RingSummary, Summary};
use softring::{AdvanceStats, Simulation};
use std::time::Instant;

/// What a run produced.
pub struct Run {
    /// A frame every output interval, from t = 0 up to the end (or the
    /// last frame before a failure).
    pub frames: Vec<output::Frame>,
    /// The summary.
    pub summary: Summary,
    /// The failure that stopped the run early, if any.
    pub failure: Option<Failure>,
}

/// Runs `scene` for its duration, calling `progress(done, total)` after
/// each output frame.
pub fn simulate(scene: &Scene, mut progress: impl FnMut(u64, u64)) -> Result<Run, SceneError> {
    let mut sims = scene.build()?;
    let wall = Instant::now();
    let mut trackers = vec![RingSummary::default(); sims.len()];
    let mut stats = AdvanceStats::new();
    let mut frames = vec![output::frame(0.0, &sims)];
    let frame_count = (scene.duration / scene.output_interval - 1e-9).ceil().max(1.0) as u64;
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
        progress(k, frame_count);
    }
    let simulated = frames.last().map_or(0.0, |f| f.time);
    let summary = Summary::new(simulated, wall.elapsed().as_secs_f64(), &stats, trackers);
    Ok(Run {
        frames,
        summary,
        failure,
    })
}

fn advance_to(
    sim: &mut Simulation,
    tracker: &mut RingSummary,
    stats: &mut AdvanceStats,
    target: f64,
) -> Result<(), softring::AdvanceError> {
    let step = target - sim.state.time;
    if step <= 0.0 {
        return Ok(());
    }
    let result = sim.advance_observing(step, |rod, state, report| tracker.observe(rod, state, report));
    // A failed advance still counts the steps it took.
    stats.merge(match &result {
        Ok(s) => s,
        Err(e) => &e.stats,
    });
    result.map(|_| ())
}
