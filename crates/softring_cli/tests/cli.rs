//! The `softring` command, run as a built binary.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn softring(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softring"))
        .args(args)
        .output()
        .expect("run softring")
}

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("softring-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn every_bundled_scene_runs_to_its_duration() {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    scenes.sort();
    assert!(
        scenes.len() >= 10,
        "expected the seed's scenes, found {}",
        scenes.len()
    );
    for scene in scenes {
        let text = std::fs::read_to_string(&scene).unwrap();
        let duration: f64 = text
            .split("duration:")
            .nth(1)
            .and_then(|r| r.split(',').next())
            .and_then(|d| d.trim().parse().ok())
            .expect("scene has a duration");
        let out = softring(&["run", scene.to_str().unwrap(), "--summary-json"]);
        assert!(out.status.success(), "{}: {}", scene.display(), stderr(&out));
        let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
        let simulated = summary["simulated_seconds"].as_f64().unwrap();
        assert!(
            (simulated - duration).abs() < 1e-9,
            "{}: ran {simulated} of {duration} s",
            scene.display()
        );
        let mean = summary["newton_iterations_mean"].as_f64().unwrap();
        println!(
            "{}: {:.0}× real time, {:.2} Newton iterations per solve",
            scene.file_name().unwrap().to_string_lossy(),
            summary["realtime_factor"].as_f64().unwrap(),
            mean
        );
        // Rings touching rings take more: the bound for a pile.
        let piled = summary["ring_contacts_max"].as_u64().unwrap() > 0;
        let bound = if piled { 6.0 } else { 4.0 };
        assert!(
            mean <= bound,
            "{}: {mean} Newton iterations per solve",
            scene.display()
        );
        let gap = summary["min_ring_gap"].as_f64().unwrap_or(f64::INFINITY);
        assert!(
            gap >= -1e-6,
            "{}: two rings' gap reached {gap:e} m",
            scene.display()
        );
        if scene.ends_with("pile.ron") {
            // The poured rings rest on each other.
            assert!(
                summary["ring_contacts_max"].as_u64().unwrap() >= 3 && gap.is_finite(),
                "{}: {summary}",
                scene.display()
            );
        }
    }
}

#[test]
fn summary_json_has_the_documented_keys() {
    let scene = scenes_dir().join("bouncing.ron");
    let out = softring(&[
        "run",
        scene.to_str().unwrap(),
        "--summary-json",
        "--duration",
        "0.5",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s: Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "simulated_seconds",
        "wall_seconds",
        "realtime_factor",
        "steps_accepted",
        "steps_rejected",
        "newton_iterations_mean",
        "ring_contacts_max",
        "rings_asleep_at_end",
    ] {
        assert!(s[key].is_number(), "missing {key}: {s}");
    }
    assert_eq!(s["simulated_seconds"].as_f64(), Some(0.5));
    let ring = &s["rings"][0];
    let first = ring["first_contact_time"]
        .as_f64()
        .expect("the ring hits the ground");
    assert!(first > 0.05 && first < 0.2, "first contact at {first}");
    assert!(ring["max_com_height_after_contact"].as_f64().unwrap() > 0.15);
    let ratio = ring["min_area_ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio < 1.0);
    assert!(ring["max_impulse"].as_f64().unwrap() > 0.0);
    // Without the flag: the table.
    let table = softring(&["run", scene.to_str().unwrap(), "--duration", "0.2"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("first contact") && text.contains("real time"),
        "{text}"
    );
}

#[test]
fn out_writes_the_seed_viewer_format() {
    let dir = temp_dir("out");
    let path = dir.join("traj.json");
    let scene = scenes_dir().join("sloped.ron");
    let out = softring(&[
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "0.3",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(t["meta"]["closed"], Value::Bool(true));
    assert_eq!(t["meta"]["ground"], Value::Bool(true));
    assert_eq!(t["meta"]["numberOfStructure"].as_u64(), Some(1));
    assert!((t["meta"]["radius"].as_f64().unwrap() - 3.25e-3).abs() < 1e-12);
    assert!(
        (t["meta"]["groundAngle"].as_f64().unwrap() + 5.0).abs() < 1e-6,
        "{}",
        t["meta"]
    );
    let frames = t["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 31, "a frame every 10 ms from 0 to 0.3 s");
    for (k, f) in frames.iter().enumerate() {
        assert!((f["time"].as_f64().unwrap() - 0.01 * k as f64).abs() < 1e-9);
        assert_eq!(f["data"][0].as_array().unwrap().len(), 64, "32 nodes × (x, y)");
    }
    assert!(t["stats"]["accepted"].as_u64().unwrap() > 0);
    assert!(t["stats"]["failure"].is_null());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_input_gets_a_one_line_reason_and_a_nonzero_exit() {
    let dir = temp_dir("bad");
    // Malformed: file, line and column.
    let malformed = dir.join("malformed.ron");
    std::fs::write(
        &malformed,
        "Scene(\n  duration: 1.0,\n  rings: [ Ring(center: (0.0, 1.0), radius: 0.15 nodes: 32) ],\n)\n",
    )
    .unwrap();
    let out = softring(&["run", malformed.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains(&format!("{}:3:", malformed.display())), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // Out of range: the field path.
    let invalid = dir.join("invalid.ron");
    std::fs::write(&invalid, "Scene(duration: 1.0, rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, youngs_modulus: -1.0)])")
        .unwrap();
    let err = stderr(&softring(&["run", invalid.to_str().unwrap()]));
    assert!(err.contains("rings[0].youngs_modulus must be > 0"), "{err}");
    // Missing file.
    let out = softring(&["run", dir.join("nope.ron").to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("nope.ron"), "{}", stderr(&out));
    // Unwritable output.
    let scene = scenes_dir().join("bouncing.ron");
    let out = softring(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        "/nonexistent-dir/traj.json",
    ]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("cannot write /nonexistent-dir/traj.json"),
        "{}",
        stderr(&out)
    );
    // A bad --duration.
    let out = softring(&["run", scene.to_str().unwrap(), "--duration", "-2"]);
    assert!(!out.status.success());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_failed_run_exits_nonzero_and_still_writes_valid_json() {
    let dir = temp_dir("fail");
    // One Newton iteration, no room to shrink dt: the impact cannot be solved.
    let scene = dir.join("fails.ron");
    std::fs::write(
        &scene,
        "Scene(duration: 1.0, solver: (dt_max: 5e-3, dt_min: 5e-3, newton_max_iter: 1, impulse_limit: None),
          surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0))],
          rings: [Ring(center: (0.0, 0.5), radius: 0.15, nodes: 32, pressure: 10.0, velocity: (0.0, -8.0))])",
    )
    .unwrap();
    let path = dir.join("traj.json");
    let out = softring(&["run", scene.to_str().unwrap(), "--out", path.to_str().unwrap()]);
    assert!(!out.status.success(), "the run should fail");
    let err = stderr(&out);
    assert!(err.contains("failed at t = "), "{err}");
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).expect("complete JSON");
    let frames = t["frames"].as_array().unwrap();
    assert!(!frames.is_empty());
    let failure = &t["stats"]["failure"];
    let when = failure["time"].as_f64().unwrap();
    let last = frames.last().unwrap()["time"].as_f64().unwrap();
    assert!(last <= when + 1e-12, "frames past the failure: {last} > {when}");
    assert!(failure["reason"].as_str().unwrap().len() > 5);
    std::fs::remove_dir_all(dir).ok();
}
