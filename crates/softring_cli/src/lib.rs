//! The engine behind the `softring` command: run a scene frame by frame,
//! collecting output frames and the summary. `main.rs` is the command
//! line around it; the scene benchmark calls it directly.

pub mod output;

use softring::AdvanceStats;
use softring::scene::{Scene, SceneError};
pub use softring::summary::Failure;
use softring::summary::{RingSummary, Summary};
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
    let mut world = scene.build_world()?;
    let wall = Instant::now();
    let count = world.sims.len();
    let mut trackers = vec![RingSummary::default(); count];
    let mut touching = vec![0usize; count];
    let mut ring_contacts_max = 0;
    let mut stats = AdvanceStats::new();
    let mut frames = vec![output::frame(0.0, &world.sims)];
    let frame_count = (scene.duration / scene.output_interval - 1e-9).ceil().max(1.0) as u64;
    let mut failure = None;
    for k in 1..=frame_count {
        let target = (k as f64 * scene.output_interval).min(scene.duration);
        let step = target - world.sims.first().map_or(target, |s| s.state.time);
        let result = world.advance(step.max(0.0), |i, rod, state, report| {
            trackers[i].observe(rod, state, report);
            touching[i] = report.ring_contacts;
        });
        match result {
            Ok(s) => stats.merge(&s),
            Err(e) => {
                // A failed advance still counts the steps it took.
                stats.merge(&e.stats);
                failure = Some(Failure {
                    ring: e.ring,
                    time: e.source.time,
                    reason: e.source.source.to_string(),
                });
                break;
            }
        }
        // Each touching pair is counted by both of its rings.
        ring_contacts_max = ring_contacts_max.max(touching.iter().sum::<usize>() / 2);
        frames.push(output::frame(target, &world.sims));
        progress(k, frame_count);
    }
    let simulated = frames.last().map_or(0.0, |f| f.time);
    let mut summary = Summary::new(simulated, wall.elapsed().as_secs_f64(), &stats, trackers);
    summary.ring_contacts_max = ring_contacts_max;
    summary.rings_asleep_at_end = world.sims.iter().filter(|s| s.is_sleeping()).count();
    Ok(Run {
        frames,
        summary,
        failure,
    })
}
