//! The trajectory file in the seed viewer's format (DESIGN §8):
//! `{"meta": {...}, "frames": [{"time": t, "data": [[x0, y0, …], …]}], "stats": {...}}`.
//! Written to a temporary file beside the target and renamed into place,
//! so the target is never left truncated.

use serde::Serialize;
use softring::Simulation;
use softring::scene::Scene;
use softring::summary::Summary;
use std::path::{Path, PathBuf};

/// One output frame: every body's node coordinates.
#[derive(Serialize)]
pub struct Frame {
    /// Simulated time, s.
    pub time: f64,
    /// Per body, `[x0, y0, x1, y1, …]`, m.
    pub data: Vec<Vec<f64>>,
}

/// The frame of all bodies at `time`.
pub fn frame(time: f64, sims: &[Box<Simulation>]) -> Frame {
    Frame {
        time,
        data: sims
            .iter()
            .map(|s| s.state.positions.iter().flat_map(|p| [p.x, p.y]).collect())
            .collect(),
    }
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Meta {
    radius: f64,
    closed: bool,
    ground: bool,
    ground_angle: f64,
    number_of_structure: usize,
}

#[derive(Serialize)]
struct Stats<'a> {
    accepted: usize,
    rejected: usize,
    newton_iterations_mean: f64,
    wall_seconds: f64,
    simulated_seconds: f64,
    min_ring_gap: Option<f64>,
    ring_contacts_max: usize,
    failure: Option<FailureOut<'a>>,
}

#[derive(Serialize)]
struct FailureOut<'a> {
    ring: usize,
    time: f64,
    reason: &'a str,
}

#[derive(Serialize)]
struct Trajectory<'a> {
    meta: Meta,
    frames: &'a [Frame],
    stats: Stats<'a>,
}

/// A trajectory file to be written at the end of the run.
pub struct Output {
    path: PathBuf,
    temp: PathBuf,
}

impl Output {
    /// Checks now that `path` can be written (creating its temporary
    /// sibling), so a bad path fails before the run.
    pub fn create(path: &Path) -> Result<Output, String> {
        let name = path
            .file_name()
            .ok_or_else(|| format!("{}: not a file path", path.display()))?;
        let temp = path.with_file_name(format!(".{}.partial", name.to_string_lossy()));
        std::fs::File::create(&temp).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(Output {
            path: path.to_path_buf(),
            temp,
        })
    }

    /// Writes the whole file.
    pub fn write(
        self,
        scene: &Scene,
        frames: &[Frame],
        summary: &Summary,
        failure: Option<(usize, f64, &str)>,
    ) -> Result<(), String> {
        let radius = scene
            .rings
            .first()
            .map(|r| r.rod_radius)
            .or(scene.rods.first().map(|r| r.rod_radius));
        let trajectory = Trajectory {
            meta: Meta {
                radius: radius.unwrap_or(0.0),
                closed: scene.rods.is_empty(),
                ground: !scene.surfaces.is_empty(),
                ground_angle: scene.ground_angle_degrees(),
                number_of_structure: scene.rings.len() + scene.rods.len(),
            },
            frames,
            stats: Stats {
                accepted: summary.steps_accepted,
                rejected: summary.steps_rejected,
                newton_iterations_mean: summary.newton_iterations_mean,
                wall_seconds: summary.wall_seconds,
                simulated_seconds: summary.simulated_seconds,
                min_ring_gap: summary.min_ring_gap,
                ring_contacts_max: summary.ring_contacts_max,
                failure: failure.map(|(ring, time, reason)| FailureOut { ring, time, reason }),
            },
        };
        let fail = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", self.path.display());
        let file = std::fs::File::create(&self.temp).map_err(|e| fail(&e))?;
        let mut writer = std::io::BufWriter::new(file);
        serde_json::to_writer(&mut writer, &trajectory).map_err(|e| fail(&e))?;
        std::io::Write::flush(&mut writer).map_err(|e| fail(&e))?;
        drop(writer);
        std::fs::rename(&self.temp, &self.path).map_err(|e| fail(&e))
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.temp);
    }
}
