//! Collider benchmark: time per step of a ring rolling on the ground when
//! the ground is a half-plane, a box, or flat polyline terrain of 10 to
//! 100 000 segments, and when it lies among 1 to 10 000 boxes scattered
//! over a wide field (the broad phase). Run with
//! `cargo bench -p softring --bench colliders`; prints a Markdown table
//! for docs/PERFORMANCE.md (medians of individually timed steps).
//!
//! Scene: the seed's ring (32 nodes, ideal gas 10 N/m) resting on the
//! ground and rolling at 1 m/s, θ = 1, fixed dt = 2 ms, μ = 0.5.
//!
//! Second table: listing the ring pairs within contact reach of a packed
//! pile (`islands::Touching`, what the plugin does after each tick)
//! beside testing every node of every pair against every edge.
//!
//! Third table: rings under boxes whose motion the rings' step solves for
//! (DESIGN §12) against the same boxes held still.

mod common;

use softring::collider::{Pose, Shape};
use softring::{
    BodyLink, Material, Pressure, RigidBody, RodState, Simulation, SolverSettings, Surface, Vec2, World,
};
use std::time::Instant;

const DT: f64 = 2e-3;

/// A game's fixed tick, s.
const TICK: f64 = 1.0 / 64.0;

fn ring_on(surfaces: Vec<Surface>) -> Simulation {
    common::rolling_ring(surfaces, SolverSettings::default())
}

fn median_step_us(mut sim: Simulation, samples: usize) -> f64 {
    for _ in 0..20 {
        sim.step(DT).unwrap();
    }
    let mut times: Vec<f64> = (0..samples)
        .map(|_| {
            let t = Instant::now();
            sim.step(DT).unwrap();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let samples = if quick { 5 } else { 2000 };
    let v = Vec2::new;
    let mut rows: Vec<(String, Vec<Surface>)> = vec![
        (
            "half-plane".into(),
            vec![Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap()],
        ),
        (
            "box 200 m wide".into(),
            vec![
                Surface::new(
                    Shape::cuboid(v(100.0, 0.5)).unwrap(),
                    Pose {
                        position: v(0.0, -0.5),
                        angle: 0.0,
                    },
                    0.5,
                    0.5,
                )
                .unwrap(),
            ],
        ),
    ];
    let skin = Material::SEED.rod_radius;
    for n in [10usize, 100, 1000, 10_000, 100_000] {
        // Flat terrain 200 m wide, the rod's radius below the ground line.
        let points: Vec<Vec2> = (0..=n)
            .map(|k| v(-100.0 + 200.0 * k as f64 / n as f64, -skin))
            .collect();
        let terrain = Surface::new(
            Shape::polyline(&points, false).unwrap(),
            Pose::default(),
            0.5,
            0.5,
        )
        .unwrap();
        rows.push((format!("polyline, {n} segments"), vec![terrain]));
    }
    for n in [1usize, 100, 10_000] {
        // The ground box, and n − 1 small boxes scattered over 2 km, none near.
        let mut surfaces = vec![
            Surface::new(
                Shape::cuboid(v(5.0, 0.5)).unwrap(),
                Pose {
                    position: v(0.0, -0.5),
                    angle: 0.0,
                },
                0.5,
                0.5,
            )
            .unwrap(),
        ];
        for k in 1..n {
            let x = 20.0 + 2000.0 * ((k as f64 * 0.618_034) % 1.0);
            let y = 50.0 * ((k as f64 * 0.414_214) % 1.0);
            surfaces.push(
                Surface::new(
                    Shape::cuboid(v(0.2, 0.1)).unwrap(),
                    Pose {
                        position: v(x, y),
                        angle: 0.3,
                    },
                    0.5,
                    0.5,
                )
                .unwrap(),
            );
        }
        rows.push((format!("ground box among {n} boxes"), surfaces));
    }
    println!("| ground | step (µs, median) | vs half-plane |");
    println!("|---|---:|---:|");
    let mut base = None;
    for (name, surfaces) in rows {
        let us = median_step_us(ring_on(surfaces), samples);
        let base = *base.get_or_insert(us);
        println!("| {name} | {us:.1} | {:.2} |", us / base);
    }
    touching_table(if quick { 3 } else { 51 });
    coupling_table(if quick { 4 } else { 64 });
}

/// `count` seed rings packed in rows 16 wide, neighbours 4 mm apart.
fn pile(count: usize) -> Vec<Simulation> {
    (0..count)
        .map(|k| {
            let (row, col) = ((k / 16) as f64, (k % 16) as f64);
            let x = col * 0.304 + 0.152 * (row as usize % 2) as f64;
            let state_at = Vec2::new(x, row * 0.264);
            let mut sim = common::rolling_ring(Vec::new(), SolverSettings::default());
            let shift =
                state_at - sim.state.positions.iter().sum::<Vec2>() / sim.state.positions.len() as f64;
            sim.state.positions.iter_mut().for_each(|p| *p += shift);
            sim
        })
        .collect()
}

/// Every node of each pair against every edge of the other: the plugin's
/// list before the sweep.
fn touching_by_every_pair(sims: &[Simulation], out: &mut Vec<(usize, usize)>) {
    out.clear();
    let range = 2.5 * Material::SEED.rod_radius;
    let near = |x: &[Vec2], y: &[Vec2]| {
        x.iter().any(|&p| {
            (0..y.len()).any(|e| softring::terms::barrier::distance(p, y[e], y[(e + 1) % y.len()]) < range)
        })
    };
    for a in 0..sims.len() {
        for b in a + 1..sims.len() {
            let (x, y) = (&sims[a].state.positions, &sims[b].state.positions);
            if near(x, y) || near(y, x) {
                out.push((a, b));
            }
        }
    }
}

fn touching_table(samples: usize) {
    println!();
    println!(
        "| rings in a packed pile | pairs touching | sweep (ms, median) | every pair (ms, median) | ratio |"
    );
    println!("|---:|---:|---:|---:|---:|");
    let median = |f: &mut dyn FnMut()| {
        let mut t: Vec<f64> = (0..samples)
            .map(|_| {
                let s = Instant::now();
                f();
                s.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    for count in [64usize, 256] {
        let sims = pile(count);
        let mut touching = softring::islands::Touching::new();
        let (mut fast, mut slow) = (Vec::new(), Vec::new());
        let swept = median(&mut || touching.pairs(sims.len(), |i| &sims[i], &mut fast));
        let every = median(&mut || touching_by_every_pair(&sims, &mut slow));
        assert_eq!(fast, slow, "both list the same pairs");
        println!(
            "| {count} | {} | {swept:.3} | {every:.1} | {:.0}× |",
            fast.len(),
            every / swept
        );
    }
}

/// `count` seed rings (32 nodes, 150 N/m) on the ground 0.5 m apart, each
/// with a 0.3 m × 0.06 m box of its own mass resting on it: each box a
/// rigid body whose motion the rings' step solves for, settled for 2 s.
fn boxed_rings(count: usize) -> World {
    let half = Vec2::new(0.15, 0.03);
    let mut sims = Vec::new();
    let mut bodies = Vec::new();
    for i in 0..count {
        let x = 0.5 * i as f64;
        let ground = Surface::ground(Vec2::zeros(), 0.0, 0.6, 0.6).unwrap();
        let mut sim = common::rolling_ring(vec![ground], SolverSettings::default());
        let rod = sim.rod.clone().with_pressure(Pressure::IdealGas(150.0)).unwrap();
        let state = RodState::at_pose(&rod, Vec2::new(x, common::R + 1e-3), 0.0).unwrap();
        sim = Simulation::new(rod, state, sim.env.clone(), SolverSettings::default()).unwrap();
        let top = sim.state.positions.iter().map(|p| p.y).fold(f64::MIN, f64::max);
        let mass = sim.rod.total_mass();
        let center = Vec2::new(x, top + half.y + 1e-3);
        let mut body = RigidBody::new(center, mass, mass * half.norm_squared() / 3.0).unwrap();
        body.acceleration = Vec2::new(0.0, -9.81);
        (body.linear_damping, body.angular_damping) = (4.0, 4.0);
        let mut surface = Surface::new(
            Shape::cuboid(half).unwrap(),
            Pose {
                position: center,
                angle: 0.0,
            },
            0.6,
            0.6,
        )
        .unwrap();
        surface.body = Some(BodyLink {
            body: i,
            local: Pose::default(),
        });
        sim.env.surfaces.push(surface);
        sims.push(sim);
        bodies.push(body);
    }
    let mut world = World::new(sims);
    world.bodies = bodies;
    for _ in 0..128 {
        world.advance(TICK, |_, _, _, _| {}).unwrap();
    }
    world
}

/// The same world with every box turned into a still surface where it is.
fn frozen(world: &World) -> World {
    let sims = world
        .sims
        .iter()
        .map(|sim| {
            let mut sim = Simulation::new(
                sim.rod.clone(),
                sim.state.clone(),
                sim.env.clone(),
                SolverSettings::default(),
            )
            .unwrap();
            for s in &mut sim.env.surfaces {
                if let Some(link) = s.body.take() {
                    let body = &world.bodies[link.body];
                    *s = Surface::new(s.shape.clone(), body.pose_of(link.local), 0.6, 0.6).unwrap();
                }
            }
            sim
        })
        .collect();
    World::new(sims)
}

/// Median ms per tick of `world` over `ticks` ticks, and Newton
/// iterations per step.
fn per_tick(world: &mut World, ticks: usize) -> (f64, f64) {
    let mut times = Vec::with_capacity(ticks);
    let (mut steps, mut iterations) = (0usize, 0usize);
    for _ in 0..ticks {
        let t = Instant::now();
        world
            .advance(TICK, |_, _, _, r| {
                steps += 1;
                iterations += r.iterations;
            })
            .unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], iterations as f64 / steps.max(1) as f64)
}

/// Third table: rings under boxes of their own mass, the boxes' motion
/// solved with the rings' step (`softring::border`) against the same
/// boxes held still where they rest.
fn coupling_table(ticks: usize) {
    println!();
    println!(
        "| rings, each under a box | boxes | ms per 1/64 s tick (median) | Newton iterations per step | vs still boxes |"
    );
    println!("|---:|---|---:|---:|---:|");
    for count in [1usize, 8] {
        let mut dynamic = boxed_rings(count);
        let mut still = frozen(&dynamic);
        // Alternating, so both see the machine alike.
        let (mut d, mut s) = (Vec::new(), Vec::new());
        let (mut di, mut si) = (0.0, 0.0);
        for _ in 0..4 {
            let (t, i) = per_tick(&mut dynamic, ticks);
            d.push(t);
            di = i;
            let (t, i) = per_tick(&mut still, ticks);
            s.push(t);
            si = i;
        }
        d.sort_by(f64::total_cmp);
        s.sort_by(f64::total_cmp);
        let (d, s) = (d[d.len() / 2], s[s.len() / 2]);
        println!(
            "| {count} | dynamic (solved with the rings) | {d:.3} | {di:.2} | {:.2} |",
            d / s
        );
        println!("| {count} | still (surfaces) | {s:.3} | {si:.2} | 1.00 |");
    }
}
