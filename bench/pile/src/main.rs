//! The pile benchmark (issue 15): N rings of 32 nodes (R = 0.15 m, the
//! seed's material, ideal gas 10 N/m) dropped in staggered rows into a
//! 2 m wide box, ticks of 1/64 s, and rapier2d 0.36's soft disks
//! (`SoftBodyBuilder::disk`, 32 particles) in the same box and layout, one
//! after the other in one run, each on one thread.
//!
//! Per engine and N: ms per tick, medians over the first ticks (the rows
//! falling onto the floor and each other: "pouring") and over ticks after
//! the pile has come to rest ("resting": no node faster than 5 cm/s,
//! checked every quarter second, or the settling time's cap reached),
//! with the largest node speed at the end as the check that it still is.

use clap::{Parser, ValueEnum};
use std::time::Instant;

const TICK: f64 = 1.0 / 64.0;
const RADIUS: f64 = 0.15;
const HALF_WIDTH: f64 = 1.0;
const COLUMN: f64 = 0.32;
const ROW: f64 = 0.30;
/// A body whose fastest node is faster than this, m/s, is still moving.
const MOVING: f64 = 0.05;
/// Settling checks for rest every this many ticks (a quarter second).
const CHECK_EVERY: usize = 16;

#[derive(Parser, Debug)]
#[command(about = "Rings poured into a 2 m box: softring against rapier2d's soft disks")]
struct Args {
    /// Ring counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "64,128,256,512")]
    rings: Vec<usize>,
    /// Ring counts above this are measured with rapier only.
    #[arg(long, default_value_t = 128)]
    softring_max: usize,
    /// Ticks timed while the rows fall in.
    #[arg(long, default_value_t = 16)]
    pour_ticks: usize,
    /// Simulated time before the resting ticks at most, s: settling ends
    /// earlier once no node moves faster than 5 cm/s (with sleeping, once
    /// every ring sleeps).
    #[arg(long, default_value_t = 10.0)]
    settle: f64,
    /// Ticks timed at rest.
    #[arg(long, default_value_t = 16)]
    rest_ticks: usize,
    /// softring's solver settings.
    #[arg(long, value_enum, default_value_t = Settings::Seed)]
    settings: Settings,
    /// Which engines to run.
    #[arg(long, value_enum, default_value_t = Engine::Both)]
    engine: Engine,
    /// How softring solves an island's coupled linear system.
    #[arg(long, value_enum, default_value_t = Island::Auto)]
    island_solver: Island,
    /// Whether softring's still rings sleep (its default thresholds:
    /// every node below 5 cm/s for 0.5 s); `both` runs each pile twice.
    #[arg(long, value_enum, default_value_t = Sleep::Off)]
    sleep: Sleep,
}

/// Which softring piles sleep.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum Sleep {
    Off,
    On,
    Both,
}

/// softring's `IslandSolver`s.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum Island {
    /// Its default.
    Auto,
    /// Conjugate gradients at any size.
    Cg,
    /// The whole island's matrix in one sparse factorisation.
    Direct,
}

impl Island {
    fn solver(self) -> softring::IslandSolver {
        match self {
            Island::Auto => softring::IslandSolver::Auto,
            Island::Cg => softring::IslandSolver::ConjugateGradients,
            Island::Direct => softring::IslandSolver::Direct,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum Settings {
    /// The seed's: dt ≤ 5 ms, impulse limit 1 mN·s.
    Seed,
    /// A game's: dt ≤ one tick, no impulse limit (adaptive below it on
    /// failure only).
    Game,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum Engine {
    Both,
    Softring,
    Rapier,
}

/// The rings' centres: staggered rows of 6 and 5 from the floor up.
fn layout(n: usize) -> Vec<(f64, f64)> {
    let mut centres = Vec::with_capacity(n);
    let mut row = 0;
    while centres.len() < n {
        let (count, offset) = if row % 2 == 0 { (6, 0.0) } else { (5, COLUMN / 2.0) };
        for c in 0..count {
            if centres.len() == n {
                break;
            }
            let x = -HALF_WIDTH + 0.2 + offset + COLUMN * c as f64;
            centres.push((x, RADIUS + 0.02 + ROW * row as f64));
        }
        row += 1;
    }
    centres
}

fn box_height(n: usize) -> f64 {
    layout(n).last().map_or(1.0, |c| c.1 + 1.0)
}

/// One engine's pile.
trait Pile {
    /// One tick; returns (steps per body, Newton iterations per step) where
    /// the engine reports them.
    fn tick(&mut self) -> Option<(f64, f64)>;
    /// Per body, its fastest node's speed, m/s.
    fn speeds(&self) -> Vec<f64>;
    /// How many bodies sleep (where the engine puts them to sleep).
    fn asleep(&self) -> Option<usize> {
        None
    }
}

/// softring's world, and whether its rings sleep.
struct Softring(softring::World, bool);

impl Softring {
    fn new(n: usize, settings: Settings, island: Island, sleep: bool) -> Softring {
        let h = box_height(n);
        let sleeping = if sleep { "sleeping: Some(())," } else { "" };
        let solver = match settings {
            Settings::Seed => format!("solver: ({sleeping}),"),
            Settings::Game => format!("solver: (dt_max: {TICK}, impulse_limit: None, {sleeping}),"),
        };
        let rings: String = layout(n)
            .iter()
            .map(|(x, y)| {
                format!(
                    "Ring(center: ({x}, {y}), radius: {RADIUS}, nodes: 32, pressure: 10.0, \
                     damping: Deformation(2.0)),\n"
                )
            })
            .collect();
        let text = format!(
            "Scene(duration: 1.0, {solver} surfaces: [Polyline(points: [(-1.0, {h}), (-1.0, 0.0), \
             (1.0, 0.0), (1.0, {h})], static_friction: 0.6, dynamic_friction: 0.5)], rings: [{rings}])"
        );
        let scene = softring::scene::Scene::from_ron(&text, "pile").expect("a valid scene");
        let mut world = scene.build_world().expect("a valid world");
        world.island_solver = island.solver();
        Softring(world, sleep)
    }
}

impl Pile for Softring {
    fn tick(&mut self) -> Option<(f64, f64)> {
        match self.0.advance(TICK, |_, _, _, _| {}) {
            Ok(stats) => Some((
                stats.accepted as f64 / self.0.sims.len() as f64,
                stats.newton_iterations as f64 / stats.accepted.max(1) as f64,
            )),
            Err(e) => panic!("softring: {e}"),
        }
    }
    fn speeds(&self) -> Vec<f64> {
        self.0
            .sims
            .iter()
            .map(|s| s.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max))
            .collect()
    }
    fn asleep(&self) -> Option<usize> {
        self.1
            .then(|| self.0.sims.iter().filter(|s| s.is_sleeping()).count())
    }
}

struct Rapier(rapier2d::prelude::PhysicsWorld);

impl Rapier {
    fn new(n: usize) -> Rapier {
        use rapier2d::prelude::*;
        let mut world = PhysicsWorld::new();
        world.integration_parameters.dt = TICK as Real;
        let h = box_height(n) as Real;
        let t = 0.1;
        world.insert(
            RigidBodyBuilder::fixed(),
            ColliderBuilder::cuboid(HALF_WIDTH as Real + t, t)
                .translation(Vector::new(0.0, -t))
                .friction(0.6),
        );
        for side in [-1.0, 1.0] {
            world.insert(
                RigidBodyBuilder::fixed(),
                ColliderBuilder::cuboid(t, h / 2.0)
                    .translation(Vector::new(side * (HALF_WIDTH as Real + t), h / 2.0))
                    .friction(0.6),
            );
        }
        for (x, y) in layout(n) {
            world.insert_soft_body(SoftBodyBuilder::disk(
                Vector::new(x as Real, y as Real),
                RADIUS as Real,
                32,
            ));
        }
        Rapier(world)
    }
}

impl Pile for Rapier {
    fn tick(&mut self) -> Option<(f64, f64)> {
        self.0.step();
        None
    }
    fn speeds(&self) -> Vec<f64> {
        self.0
            .soft_bodies
            .iter()
            .map(|(_, sb)| {
                sb.particle_velocities()
                    .map(|v| v.length() as f64)
                    .fold(0.0, f64::max)
            })
            .collect()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Times `ticks` ticks: the median ms per tick, and the mean steps per
/// body and Newton iterations per step where reported.
fn timed(pile: &mut dyn Pile, ticks: usize) -> (f64, Option<(f64, f64)>) {
    let mut times = Vec::with_capacity(ticks);
    let mut counts: Option<(f64, f64)> = None;
    for _ in 0..ticks {
        let start = Instant::now();
        let c = pile.tick();
        times.push(start.elapsed().as_secs_f64() * 1e3);
        if let Some((steps, iterations)) = c {
            let sum = counts.get_or_insert((0.0, 0.0));
            sum.0 += steps / ticks as f64;
            sum.1 += iterations / ticks as f64;
        }
    }
    (median(times), counts)
}

fn counts(c: Option<(f64, f64)>) -> String {
    c.map_or("—".into(), |(s, i)| format!("{s:.1} / {i:.1}"))
}

fn measure(name: &str, n: usize, pile: &mut dyn Pile, args: &Args) {
    let wall = Instant::now();
    let (pour, pour_counts) = timed(pile, args.pour_ticks);
    let settle_ticks = ((args.settle / TICK).round() as usize).saturating_sub(args.pour_ticks);
    let mut at_rest = None;
    for k in 1..=settle_ticks {
        pile.tick();
        if k % CHECK_EVERY != 0 {
            continue;
        }
        // A sleeping pile rests once every body sleeps.
        let still = match pile.asleep() {
            Some(a) => a == n,
            None => pile.speeds().iter().all(|&s| s <= MOVING),
        };
        if still {
            at_rest = Some((args.pour_ticks + k) as f64 * TICK);
            break;
        }
    }
    let (rest, rest_counts) = timed(pile, args.rest_ticks);
    let tick_ms = TICK * 1e3;
    let speeds = pile.speeds();
    let fastest = speeds.iter().copied().fold(0.0, f64::max);
    let moving = speeds.iter().filter(|&&s| s > MOVING).count();
    println!(
        "| {name} | {n} | {pour:.2} | {} | {} | {rest:.2} | {} | {:.2} | {fastest:.3} | {moving} | {} | {:.0} s |",
        counts(pour_counts),
        at_rest.map_or("not by the cap".into(), |t| format!("{t:.2} s")),
        counts(rest_counts),
        tick_ms / rest,
        pile.asleep().map_or("—".into(), |a| a.to_string()),
        wall.elapsed().as_secs_f64()
    );
}

fn main() {
    let args = Args::parse();
    println!(
        "pile: {} ticks pouring, settle until at rest (at most {} s), {} ticks resting; softring settings {:?}",
        args.pour_ticks, args.settle, args.rest_ticks, args.settings
    );
    println!(
        "| engine | rings | ms/tick pouring | steps/ring, iterations/step | at rest from | ms/tick resting | \
         steps/ring, iterations/step | × real time resting | fastest node at the end, m/s | \
         bodies moving > 5 cm/s | asleep at the end | wall |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for &n in &args.rings {
        if args.engine != Engine::Softring {
            measure("rapier2d", n, &mut Rapier::new(n), &args);
        }
        if args.engine != Engine::Rapier && n <= args.softring_max {
            for sleep in [false, true] {
                if args.sleep == (if sleep { Sleep::Off } else { Sleep::On }) {
                    continue;
                }
                let name = if sleep { "softring, sleeping" } else { "softring" };
                let mut pile = Softring::new(n, args.settings, args.island_solver, sleep);
                measure(name, n, &mut pile, &args);
            }
        }
    }
}
