//! Never hang, never report an inside-out ring as success (issue 13): the
//! scenes that used to hang or fail, fixed 1/60 s steps as a game runs
//! them, and a seeded set of random scenes, each with a bounded step count.

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use softring::scene::{Scene, SceneError};
use softring::{AdvanceError, AdvanceStats, Simulation, Vec2, step_budget};

/// What one run of a scene did: its stats (also of a failed advance), the
/// failure, and the invariants watched after every accepted step.
struct Outcome {
    stats: AdvanceStats,
    failure: Option<AdvanceError>,
    /// Deepest any node went into a surface, m.
    deepest: f64,
    /// Smallest enclosed area over rest area of a closed ring.
    min_area_ratio: f64,
    /// Whether every position and velocity stayed finite.
    finite: bool,
    /// Largest budget the advances had.
    budget: usize,
}

impl Outcome {
    fn new() -> Outcome {
        Outcome {
            stats: AdvanceStats::new(),
            failure: None,
            deepest: 0.0,
            min_area_ratio: f64::INFINITY,
            finite: true,
            budget: 0,
        }
    }

    /// Advances every ring to `target` seconds, watching the invariants;
    /// stops at the first failure (kept in `failure`).
    fn advance_all(&mut self, sims: &mut [Simulation], target: f64) {
        for sim in sims.iter_mut() {
            let duration = target - sim.state.time;
            if duration <= 0.0 {
                continue;
            }
            let surfaces = sim.env.surfaces.clone();
            let skin = sim.rod.material().rod_radius;
            self.budget = self.budget.max(step_budget(duration, sim.settings().dt_min));
            let (mut deepest, mut min_ratio, mut finite) = (0.0f64, f64::INFINITY, true);
            let result = sim.advance_observing(duration, |rod, state, report| {
                for s in &surfaces {
                    let at = s.placement(state.time);
                    for x in &state.positions {
                        deepest = deepest.max(-s.probe(&at, *x, skin).distance);
                    }
                }
                finite &= state
                    .positions
                    .iter()
                    .chain(&state.velocities)
                    .all(|p| p.x.is_finite() && p.y.is_finite());
                if rod.is_closed() {
                    min_ratio = min_ratio.min(report.area / rod.rest_area());
                }
            });
            self.deepest = self.deepest.max(deepest);
            self.min_area_ratio = self.min_area_ratio.min(min_ratio);
            self.finite &= finite;
            match result {
                Ok(s) => self.stats.merge(&s),
                Err(e) => {
                    self.stats.merge(&e.stats);
                    self.failure = Some(e);
                    return;
                }
            }
        }
    }
}

/// Runs every ring over `duration` in one advance each.
fn run(mut sims: Vec<Simulation>, duration: f64) -> Outcome {
    let mut out = Outcome::new();
    out.advance_all(&mut sims, duration);
    out
}

fn scene(text: &str) -> Scene {
    Scene::from_ron(text, "<test>").unwrap()
}

/// Runs a scene the way the `softring` command does: every ring advanced
/// to each output frame in turn.
fn run_scene(text: &str) -> Outcome {
    let scene = scene(text);
    let mut sims = scene.build().unwrap();
    let frames = (scene.duration / scene.output_interval - 1e-9).ceil().max(1.0) as usize;
    let mut out = Outcome::new();
    for k in 1..=frames {
        out.advance_all(&mut sims, (k as f64 * scene.output_interval).min(scene.duration));
        if out.failure.is_some() {
            break;
        }
    }
    out
}

/// The scenes: a ring resting at fixed 1/60 s steps used to loop
/// forever (a rounding sliver above dt_min, the impulse check rejecting
/// it again and again); a constant pressure above what the rod holds is
/// refused at build with the number; a soft ring hitting the ground at
/// 25 m/s used to fail on a folded trial iterate; a failed run counts its
/// steps.
#[test]
fn the_scenes_that_hung_or_failed_finish_in_bounded_time() {
    let resting = run_scene(
        "Scene(duration: 0.05, output_interval: 0.016666666666666666, solver: (dt_max: 0.016666666666666666, dt_min: 0.016666666666666666), surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.6, dynamic_friction: 0.6)], rings: [Ring(center: (0.0, 0.151), radius: 0.15, nodes: 32, pressure: 10.0)])",
    );
    assert!(resting.failure.is_none(), "{:?}", resting.failure);
    assert_eq!(resting.stats.accepted, 3, "three fixed steps of 1/60 s");
    assert_eq!(resting.stats.rejected, 0, "fixed-step mode never retries");
    assert!(
        resting.stats.over_impulse_limit >= 1,
        "the landing's impulse over the limit is reported"
    );

    let inflating = Scene::from_ron(
        "Scene(duration: 0.3, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0))], rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, youngs_modulus: 1e5, pressure: 30.0, pressure_law: Constant)])",
        "<test>",
    )
    .unwrap();
    match inflating.build() {
        Err(SceneError::Invalid { path, message }) => {
            assert_eq!(path, "rings[0].pressure");
            assert_eq!(
                message,
                "30 N/m has no equilibrium with constant pressure: the rod holds at most 22.2 N/m (use IdealGas or a stiffer rod)"
            );
        }
        other => panic!("expected a refusal, got {:?}", other.map(|s| s.len())),
    }

    let soft_impact = run_scene(
        "Scene(duration: 0.3, solver: (dt_min: 1e-5), surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.5, dynamic_friction: 0.5)], rings: [Ring(center: (0.0, 0.17), radius: 0.15, nodes: 32, youngs_modulus: 1e5, velocity: (0.0, -25.0))])",
    );
    assert!(soft_impact.failure.is_none(), "{:?}", soft_impact.failure);
    assert!(
        soft_impact.min_area_ratio > 0.0,
        "A/A0 {}",
        soft_impact.min_area_ratio
    );
    assert!(soft_impact.deepest <= 1e-6, "{:e} m deep", soft_impact.deepest);

    // Without gas a 20 m/s hit on a 60° slope crushes the ring flat: it
    // used to pass through itself and turn inside out; self contact now
    // holds its two layers apart, and the run succeeds.
    let crushed = run_scene(
        "Scene(duration: 0.3, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (-0.8660254038, 0.5), static_friction: 0.5, dynamic_friction: 0.5)], rings: [Ring(center: (0.0, 0.32), radius: 0.15, nodes: 32, youngs_modulus: 1e6, velocity: (0.0, -20.0))])",
    );
    assert!(crushed.failure.is_none(), "{:?}", crushed.failure);
    assert!(crushed.min_area_ratio > 0.0, "A/A0 {}", crushed.min_area_ratio);
    assert!(crushed.deepest <= 1e-6, "{:e} m deep", crushed.deepest);
    assert!(
        crushed.stats.min_self_gap >= 0.0 && crushed.stats.min_self_gap.is_finite(),
        "the ring's layers touched (smallest gap {:e} m)",
        crushed.stats.min_self_gap
    );
    println!(
        "crushed: {} steps accepted, {} rejected, A/A0 ≥ {:.3}, smallest self gap {:.2e} m",
        crushed.stats.accepted, crushed.stats.rejected, crushed.min_area_ratio, crushed.stats.min_self_gap
    );
    // A failed run reports its real step counts (the budget below bounds
    // every run).
    let failed = run_scene(
        "Scene(duration: 0.3, solver: (dt_min: 2e-3, newton_max_iter: 2), surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0))], rings: [Ring(center: (0.0, 0.6), radius: 0.15, nodes: 32, youngs_modulus: 1e5, velocity: (0.0, -25.0))])",
    );
    let e = failed
        .failure
        .as_ref()
        .expect("two Newton iterations cannot take a 25 m/s landing");
    assert!(e.stats.accepted > 0, "a failed run reports its real step counts");
    assert!(failed.stats.accepted >= e.stats.accepted);
    assert!(failed.stats.rejected >= 1);
    assert!(!e.to_string().is_empty());
    assert!(crushed.stats.accepted + crushed.stats.rejected <= crushed.budget);
}

/// A fixed 1/60 s step, the impulse limit on and off: the seed's ring
/// comes to rest on the ground with the normal forces summing to its
/// weight, and the seed's bouncing scene and a 20 m/s impact run through
/// with no node below the ground.
#[test]
fn fixed_sixtieth_steps_rest_bounce_and_take_a_20_m_s_impact() {
    let dt = 1.0 / 60.0;
    for limit in ["1e-3", "None"] {
        let solver = format!("solver: (dt_max: {dt}, dt_min: {dt}, impulse_limit: {limit})");
        let scene_text = format!(
            "Scene(duration: 2.0, {solver}, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.6, dynamic_friction: 0.6)], rings: [Ring(center: (0.0, 0.151), radius: 0.15, nodes: 32, pressure: 10.0)])"
        );
        let mut sims = scene(&scene_text).build().unwrap();
        let sim = &mut sims[0];
        let stats = sim.advance(2.0).unwrap_or_else(|e| panic!("limit {limit}: {e}"));
        assert_eq!(stats.accepted, 120, "limit {limit}");
        let weight = sim.rod.total_mass() * 9.81;
        let normal: f64 = sim.state.normal_forces.iter().sum();
        assert!(
            (normal - weight).abs() < 1e-3 * weight,
            "limit {limit}: Σλ = {normal} N, weight {weight} N"
        );
        let deepest = sim.state.positions.iter().map(|x| -x.y).fold(0.0, f64::max);
        assert!(deepest <= 1e-6, "limit {limit}: {deepest:e} m deep");

        let bouncing = run_scene(&format!(
            "Scene(duration: 2.5, output_interval: {dt}, {solver}, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.0, dynamic_friction: 0.0)], rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, pressure: 10.0, pressure_law: Constant, velocity: (-2.5, -7.5))])"
        ));
        assert!(
            bouncing.failure.is_none(),
            "limit {limit}: {:?}",
            bouncing.failure
        );
        assert_eq!(bouncing.stats.accepted, 150, "limit {limit}");
        assert!(
            bouncing.deepest <= 1e-6,
            "limit {limit}: {:e} m deep",
            bouncing.deepest
        );
        assert!(
            bouncing.min_area_ratio > 0.5,
            "limit {limit}: A/A0 {}",
            bouncing.min_area_ratio
        );

        // 20 m/s into the ground: the earliest impacts land first (the
        // landing window of `contact::refine`), so the ring is squashed and
        // bounces instead of being laid flat in one step (area 0, which
        // failed it).
        let hit = run_scene(&format!(
            "Scene(duration: 1.0, output_interval: {dt}, {solver}, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.5, dynamic_friction: 0.5)], rings: [Ring(center: (0.0, 0.5), radius: 0.15, nodes: 32, pressure: 10.0, velocity: (0.0, -20.0))])"
        ));
        assert!(hit.failure.is_none(), "limit {limit}: {:?}", hit.failure);
        assert_eq!(hit.stats.accepted, 60, "limit {limit}");
        assert!(hit.deepest <= 1e-6, "limit {limit}: {:e} m deep", hit.deepest);
        assert!(
            hit.min_area_ratio > 0.2,
            "limit {limit}: A/A0 {}",
            hit.min_area_ratio
        );
    }
}

/// The seed's ring rolling down 30° (μ = 0.6, tan 30° < 2μ: rolling) for
/// 2 s at θ = ½ in fixed steps of 1/240 s, four to each 1/60 s tick, the
/// impulse limit on and off: no failure, no node below the slope, and the
/// centre accelerating at g sin β / 2 within 5 % (least squares over
/// 0.25–2 s, past the landing). θ = ½ because every θ > ½ damps the
/// ring's rotation as a mode of frequency ω: at 1/60 s, θ = 0.6 comes out
/// 44 % slow and θ = 1 70 %. Not 1/60 s steps: a node then travels up to
/// three node spacings per step (ω dt = 0.55 at 4.9 m/s), and each node
/// that lands in a step is stopped at its end, so the rolling loses
/// 13 % more than the ring's own −4 % (docs/ACCURACY.md has the table).
#[test]
fn fixed_steps_of_a_quarter_tick_roll_the_seed_ring_at_g_sin_beta_over_2() {
    let (beta, dt) = (30f64.to_radians(), 1.0 / 240.0);
    let (n, down) = ((-beta.sin(), beta.cos()), Vec2::new(-beta.cos(), -beta.sin()));
    for limit in ["1e-3", "None"] {
        let text = format!(
            "Scene(duration: 2.0, solver: (theta: 0.5, dt_max: {dt}, dt_min: {dt}, impulse_limit: {limit}), surfaces: [HalfPlane(point: (0.0, 0.0), normal: ({}, {}), static_friction: 0.6, dynamic_friction: 0.6)], rings: [Ring(center: ({}, {}), radius: 0.15, nodes: 32, pressure: 10.0)])",
            n.0,
            n.1,
            0.151 * n.0,
            0.151 * n.1
        );
        let mut sims = scene(&text).build().unwrap();
        let mut out = Outcome::new();
        let mut samples = Vec::new();
        for tick in 1..=120 {
            let t = tick as f64 / 60.0;
            out.advance_all(&mut sims, t);
            assert!(out.failure.is_none(), "limit {limit}, t = {t}: {:?}", out.failure);
            if t >= 0.25 {
                samples.push((t, sims[0].state.center_of_mass_velocity(&sims[0].rod).dot(&down)));
            }
        }
        assert_eq!(out.stats.accepted, 480, "limit {limit}: four fixed steps a tick");
        assert!(out.deepest <= 1e-6, "limit {limit}: {:e} m deep", out.deepest);
        let count = samples.len() as f64;
        let (mean_t, mean_v) = samples
            .iter()
            .fold((0.0, 0.0), |(a, b), (t, v)| (a + t / count, b + v / count));
        let (mut covariance, mut variance) = (0.0, 0.0);
        for (t, v) in &samples {
            covariance += (t - mean_t) * (v - mean_v);
            variance += (t - mean_t) * (t - mean_t);
        }
        let a = covariance / variance;
        let expected = 9.81 * beta.sin() / 2.0;
        println!("limit {limit}: a = {a:.4} m/s² (g sin β / 2 = {expected:.4})");
        assert!(
            ((a - expected) / expected).abs() < 0.05,
            "limit {limit}: a = {a} m/s², g sin β / 2 = {expected}"
        );
    }
}

/// One random scene of the ranges, as RON (so a failure can be
/// pasted into the command).
fn random_scene(rng: &mut SmallRng) -> String {
    let log = |rng: &mut SmallRng, lo: f64, hi: f64| (rng.random_range(lo.ln()..hi.ln())).exp();
    let radius = log(rng, 0.01, 2.0);
    let nodes = [3, 4, 5, 8, 16, 32, 64, 128][rng.random_range(0..8)];
    let youngs = log(rng, 1e3, 1e11);
    let density = log(rng, 10.0, 1e4);
    let rod_radius = radius * log(rng, 0.005, 0.05);
    let pressure = if rng.random_bool(0.25) {
        0.0
    } else {
        log(rng, 0.1, 1e4)
    };
    let law = if rng.random_bool(0.5) {
        "Constant"
    } else {
        "IdealGas"
    };
    let gamma = log(rng, 0.1, 50.0);
    let damping = match rng.random_range(0..4) {
        0 => "None".to_string(),
        1 => format!("Absolute({gamma})"),
        2 => format!("CenterOfMass({gamma})"),
        _ => format!("Deformation({gamma})"),
    };
    let speed = rng.random_range(0.0..100.0f64);
    let heading = rng.random_range(0.0..std::f64::consts::TAU);
    let spin = rng.random_range(-50.0..50.0);
    let slope = rng.random_range(-70.0f64..70.0).to_radians();
    let mu = rng.random_range(0.0..1.0);
    let theta = [0.5, 0.6, 1.0][rng.random_range(0..3)];
    let solver = match rng.random_range(0..3) {
        0 => format!("(theta: {theta})"),
        1 => format!("(theta: {theta}, dt_min: 1e-4, impulse_limit: None)"),
        _ => format!("(theta: {theta}, dt_max: 0.016666666666666666, dt_min: 0.016666666666666666)"),
    };
    // The centre along the slope's normal, the ring clear of it.
    let lift = radius * rng.random_range(1.05..3.0);
    format!(
        "Scene(duration: 0.1, solver: {solver}, surfaces: [HalfPlane(point: (0.0, 0.0), normal: ({}, {}), static_friction: {mu}, dynamic_friction: {mu})], rings: [Ring(center: ({}, {}), radius: {radius}, nodes: {nodes}, rod_radius: {rod_radius}, youngs_modulus: {youngs}, density: {density}, pressure: {pressure}, pressure_law: {law}, damping: {damping}, velocity: ({}, {}), angular_velocity: {spin})])",
        -slope.sin(),
        slope.cos(),
        -slope.sin() * lift,
        slope.cos() * lift,
        speed * heading.cos(),
        speed * heading.sin(),
    )
}

/// [`random_scene`]'s ring over a random collider instead of the slope:
/// a box, disc, capsule, convex or closed polygon, open terrain or a
/// segment, 0.5–20 ring radii across, at a random angle, static or moving
/// (to 5 m/s, 5 rad/s), the ring started clear of its bounding circle.
/// θ = 1: the filter lands a node exactly only there (DESIGN §3; at
/// θ < 1 the end misses by (1 − θ) dt v·n, on a half-plane as here).
fn random_collider_scene(rng: &mut SmallRng) -> String {
    let ring = random_scene(rng)
        .replace("theta: 0.5", "theta: 1")
        .replace("theta: 0.6", "theta: 1");
    let radius: f64 = ring
        .split("radius: ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let size = radius * (rng.random_range(0.5f64.ln()..20f64.ln())).exp();
    let corner = |rng: &mut SmallRng, k: usize, n: usize| {
        let a = std::f64::consts::TAU * (k as f64 + rng.random_range(0.0..0.5)) / n as f64;
        let r = size * rng.random_range(0.5..1.0);
        format!("({}, {})", r * a.cos(), r * a.sin())
    };
    let shape = match rng.random_range(0..7) {
        0 => format!(
            "Box(half_extents: ({}, {})",
            size,
            size * rng.random_range(0.05..1.0)
        ),
        1 => format!("Circle(radius: {size}"),
        2 => format!(
            "Capsule(a: ({}, 0.0), b: ({}, 0.0), radius: {}",
            -size,
            size,
            size * rng.random_range(0.05..0.5)
        ),
        3 => {
            let n = rng.random_range(3..9);
            let pts: Vec<String> = (0..n).map(|k| corner(rng, k, n)).collect();
            format!("ConvexPolygon(points: [{}]", pts.join(", "))
        }
        4 => {
            // A star: a simple polygon, not convex.
            let n = 2 * rng.random_range(3..7);
            let pts: Vec<String> = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = if k % 2 == 0 { size } else { 0.5 * size };
                    format!("({}, {})", r * a.cos(), r * a.sin())
                })
                .collect();
            format!("Polyline(points: [{}], closed: true", pts.join(", "))
        }
        5 => {
            let n = rng.random_range(2..12);
            let pts: Vec<String> = (0..=n)
                .map(|k| {
                    format!(
                        "({}, {})",
                        -size + 2.0 * size * k as f64 / n as f64,
                        size * rng.random_range(-0.3..0.3)
                    )
                })
                .collect();
            format!("Polyline(points: [{}]", pts.join(", "))
        }
        _ => format!("Segment(a: ({}, 0.0), b: ({}, 0.0)", -size, size),
    };
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    let mu = rng.random_range(0.0..1.0);
    let (v, w) = if rng.random_bool(0.5) {
        ((0.0, 0.0), 0.0)
    } else {
        (
            (rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)),
            rng.random_range(-5.0..5.0),
        )
    };
    let surface = format!(
        "{shape}, angle: {angle}, velocity: ({}, {}), angular_velocity: {w}, static_friction: {mu}, dynamic_friction: {mu})",
        v.0, v.1
    );
    // The ring's centre clear of the collider's bounding circle (radius
    // ≤ 1.5 size), in a random direction.
    let dir = rng.random_range(0.0..std::f64::consts::TAU);
    let clear = 1.5 * size + radius * rng.random_range(1.1..2.0);
    let center = format!("center: ({}, {})", clear * dir.cos(), clear * dir.sin());
    let surfaces_start = ring.find("surfaces: [").unwrap();
    let rings_start = ring.find("], rings:").unwrap();
    let centre_start = ring.find("center: (").unwrap();
    let centre_end = centre_start + ring[centre_start..].find(')').unwrap() + 1;
    format!(
        "{}surfaces: [{surface}{}{center}{}",
        &ring[..surfaces_start],
        &ring[rings_start..centre_start],
        &ring[centre_end..]
    )
}

/// Runs `SCENES` scenes from `generate` (seeded with `seed`) and checks
/// what every random test checks: none hangs (each advance within its step
/// budget), panics, or produces a non-finite value; none inverts the ring;
/// none that succeeds sinks a node 1e-6 m into a surface; every failure has
/// a one-line reason. Prints the counts and reasons under `name`; returns
/// how many succeeded.
fn run_random(name: &str, seed: u64, generate: fn(&mut SmallRng) -> String) -> usize {
    let mut rng = SmallRng::seed_from_u64(seed);
    let (mut succeeded, mut refused, mut failed) = (0, 0, 0);
    let mut reasons: std::collections::BTreeMap<String, usize> = Default::default();
    for _ in 0..SCENES {
        let text = generate(&mut rng);
        let scene = scene(&text);
        let sims = match scene.build() {
            Ok(sims) => sims,
            Err(e) => {
                refused += 1;
                let message = e.to_string();
                let kind = message
                    .split(':')
                    .next()
                    .unwrap_or("")
                    .split(' ')
                    .next()
                    .unwrap_or("");
                *reasons.entry(format!("refused: {kind} …")).or_default() += 1;
                continue;
            }
        };
        let out = run(sims, scene.duration);
        assert!(
            out.stats.accepted + out.stats.rejected <= out.budget,
            "{text}: {} attempts, budget {}",
            out.stats.accepted + out.stats.rejected,
            out.budget
        );
        assert!(out.finite, "{text}: a non-finite position or velocity");
        assert!(out.min_area_ratio > 0.0, "{text}: A/A0 {}", out.min_area_ratio);
        match out.failure {
            None => {
                succeeded += 1;
                assert!(out.deepest <= 1e-6, "{text}: a node {:e} m deep", out.deepest);
            }
            Some(e) => {
                failed += 1;
                let reason = e.source.to_string();
                assert!(!reason.is_empty() && !reason.contains('\n'), "{text}: {reason:?}");
                // Grouped by kind: node numbers and figures left out.
                let kind: String = reason
                    .split(" (")
                    .next()
                    .unwrap_or(&reason)
                    .chars()
                    .map(|c| if c.is_ascii_digit() { 'K' } else { c })
                    .take(48)
                    .collect();
                if std::env::var_os("SOFTRING_PRINT_FAILURES").is_some() {
                    println!("{reason}\n  {text}");
                }
                *reasons.entry(kind).or_default() += 1;
            }
        }
    }
    println!("{name}: {succeeded} succeeded, {refused} refused at build, {failed} failed");
    for (reason, count) in &reasons {
        println!("  {count:4}  {reason}");
    }
    assert_eq!(succeeded + refused + failed, SCENES);
    succeeded
}

/// Scenes per random test.
const SCENES: usize = 300;

/// A fixed, seeded set of random scenes (radii 1 cm–2 m, 3–128 nodes, E
/// 1e3–1e11 Pa, ρ 10–1e4 kg/m³, pressures 0–1e4 N/m of both laws, every
/// damping, speeds to 100 m/s, spins to 50 rad/s, slopes ±70°, θ ∈
/// {½, 0.6, 1}, adaptive and fixed steps), checked by [`run_random`].
#[test]
fn random_scenes_never_hang_and_fail_only_with_a_reason() {
    let succeeded = run_random("random scenes", 13, random_scene);
    // 174 of the 300 succeed today (42 are refused: constant pressures the
    // rod cannot hold): a floor against regressions.
    assert!(
        succeeded >= 160,
        "only {succeeded} of {SCENES} random scenes succeeded"
    );
}

/// The random rings of [`random_scenes_never_hang_and_fail_only_with_a_reason`]
/// thrown at random colliders ([`random_collider_scene`]), checked by
/// [`run_random`] (a node inside a thin collider: within the rod's radius).
#[test]
fn random_rings_at_random_colliders_never_hang_or_sink_in() {
    let succeeded = run_random("random colliders", 15, random_collider_scene);
    // 207 of the 300 succeed today: a floor against regressions.
    assert!(succeeded >= 190, "only {succeeded} of {SCENES} succeeded");
}

/// A ring that starts 10 cm inside the ground (teleported or spawned
/// there) comes out at `PUSH_OUT_SPEED` (1 m/s) at most: out within
/// 0.15 s, never launched (at dt_min, v*·n = d/dt launched it at 25 km/s).
#[test]
fn a_ring_started_inside_the_ground_is_pushed_out_not_launched() {
    let scene = scene(
        "Scene(duration: 0.5, surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.5, dynamic_friction: 0.5)], rings: [Ring(center: (0.0, 0.05), radius: 0.15, nodes: 32, pressure: 10.0)])",
    );
    let mut sim = scene.build().unwrap().remove(0);
    let (mut fastest, mut deepest_late): (f64, f64) = (0.0, 0.0);
    sim.advance_observing(0.5, |rod, state, _| {
        fastest = fastest.max(state.center_of_mass_velocity(rod).norm());
        if state.time > 0.15 {
            deepest_late = deepest_late.max(state.positions.iter().map(|x| -x.y).fold(0.0, f64::max));
        }
    })
    .unwrap();
    assert!(fastest < 2.0, "centre of mass reached {fastest} m/s");
    assert!(
        deepest_late <= 1e-6,
        "a node {deepest_late:e} m deep after 0.15 s"
    );
}
