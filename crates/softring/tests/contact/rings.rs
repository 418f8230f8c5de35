//! Ring–ring contact (DESIGN §11, issue 15 must show 5): rods stepped
//! together in islands by [`World`], never crossing, with equal and
//! opposite forces.

use softring::{
    Damping, Environment, IslandSolver, Material, Pressure, Rod, RodState, Simulation, SolverSettings,
    Surface, Vec2, World,
};

use super::common::ring_clearance as clearance;

/// The seed's inflated ring (ideal gas 10 N/m) at `center` moving at
/// `velocity`, in `env`.
fn seed_ring(center: Vec2, velocity: Vec2, env: &Environment, settings: SolverSettings) -> Simulation {
    turned_seed_ring(center, 0.0, velocity, env, settings)
}

/// [`seed_ring`] turned by `angle` about its centre.
fn turned_seed_ring(
    center: Vec2,
    angle: f64,
    velocity: Vec2,
    env: &Environment,
    settings: SolverSettings,
) -> Simulation {
    let rod = Rod::circle(Vec2::zeros(), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap();
    let state = RodState::at_pose(&rod, center, angle)
        .unwrap()
        .with_rigid_velocity(&rod, velocity, 0.0)
        .unwrap();
    Simulation::new(rod, state, env.clone(), settings).unwrap()
}

fn momentum(sim: &Simulation) -> Vec2 {
    sim.rod
        .masses()
        .iter()
        .zip(&sim.state.velocities)
        .map(|(m, v)| *m * v)
        .sum()
}

/// Two identical rings thrown at each other head-on in free space meet,
/// squash and part: total linear momentum stays zero to 1e-8 of one
/// ring's, ring B stays ring A's mirror image to 1e-9 m, no edge of one
/// ever crosses an edge of the other and their centre lines stay two rod
/// radii apart (to 1e-6 m). They bounce: each leaves with its velocity
/// reversed (most of it: the inflated rings are nearly elastic).
#[test]
fn two_rings_meeting_head_on_conserve_momentum_and_stay_mirror_images() {
    let env = Environment {
        gravity: Vec2::zeros(),
        ..Environment::with_surfaces(vec![])
    };
    let settings = SolverSettings::default();
    let speed = 2.0;
    let a = seed_ring(Vec2::new(-0.2, 0.0), Vec2::new(speed, 0.0), &env, settings);
    let mut b = seed_ring(Vec2::new(0.2, 0.0), Vec2::new(-speed, 0.0), &env, settings);
    // B's nodes the exact mirror images of A's about x = 0: node j of B is
    // node N/2 − j of A (the circle's nodes run anticlockwise from +x).
    let n = a.rod.nodes();
    let mirror = |j: usize| (n / 2 + n - j) % n;
    let flip = |p: Vec2| Vec2::new(-p.x, p.y);
    for j in 0..n {
        b.state.positions[j] = flip(a.state.positions[mirror(j)]);
        b.state.velocities[j] = flip(a.state.velocities[mirror(j)]);
    }
    let scale = momentum(&a).norm();
    let r = a.rod.material().rod_radius;
    let mut world = World::new(vec![a, b]);
    let (mut worst_momentum, mut worst_mirror) = (0.0_f64, 0.0_f64);
    let (mut closest, mut crossed, mut touching) = (f64::INFINITY, false, 0);
    for _ in 0..20 {
        world
            .advance(0.02, |_, _, _, report| {
                touching = touching.max(report.ring_contacts)
            })
            .unwrap();
        let [a, b] = &world.sims[..] else { unreachable!() };
        worst_momentum = worst_momentum.max((momentum(a) + momentum(b)).norm() / scale);
        for j in 0..n {
            let d = (b.state.positions[j] - flip(a.state.positions[mirror(j)])).norm();
            worst_mirror = worst_mirror.max(d);
        }
        let (c, x) = clearance(&a.state.positions, &b.state.positions);
        closest = closest.min(c);
        crossed |= x;
    }
    assert!(touching >= 1, "the rings never met");
    assert!(
        worst_momentum < 1e-8,
        "momentum drifted by {worst_momentum:e} (relative)"
    );
    assert!(
        worst_mirror < 1e-9,
        "B left A's mirror image by {worst_mirror:e} m"
    );
    assert!(!crossed, "two edges crossed");
    assert!(
        closest >= 2.0 * r - 1e-6,
        "centre lines came within {closest:e} m"
    );
    let away = world.sims[0].state.center_of_mass_velocity(&world.sims[0].rod).x;
    assert!(
        away < -0.5 * speed,
        "ring A leaves at {away} m/s (came in at {speed} m/s)"
    );
}

/// Five seed rings stacked on the ground, every other one turned by half
/// an edge (so that nodes face edge middles, as in any pile; nodes facing
/// nodes are an unstable balance of the polygons), come to rest: first
/// with their shape change heavily damped (γ = 1000/s for 1.5 s: the
/// seed's rings are bouncy, and a column of them, dropped undeformed,
/// rings on for seconds), then without any damping for 0.5 s more: the
/// column is a static equilibrium, not a jitter. At rest the ground
/// carries the total weight to 0.1 %, no node moves faster than 1 mm/s, a
/// step takes at most 6 Newton iterations, and no two rings ever cross or
/// come within two rod radii of each other.
#[test]
fn a_stack_of_five_rings_rests_on_the_ground_with_its_whole_weight() {
    let ground = Surface::half_plane(Vec2::zeros(), Vec2::new(0.0, 1.0), 0.6, 0.6).unwrap();
    let env = Environment::with_surfaces(vec![ground]);
    let settings = SolverSettings::default();
    let pitch = 0.3 + 0.012;
    let sims = (0..5)
        .map(|k| {
            let turn = (k % 2) as f64 * std::f64::consts::PI / 32.0;
            let center = Vec2::new(0.0, 0.151 + pitch * k as f64);
            turned_seed_ring(center, turn, Vec2::zeros(), &env, settings)
        })
        .collect();
    let mut world = World::new(sims);
    let r = world.sims[0].rod.material().rod_radius;
    let mut most_iterations = 0;
    for frame in 0..100 {
        let resting = frame >= 75;
        let damping = if resting {
            Damping::None
        } else {
            Damping::Deformation(1000.0)
        };
        for sim in &mut world.sims {
            sim.rod = sim.rod.clone().with_damping(damping).unwrap();
        }
        world
            .advance(0.02, |_, _, _, report| {
                if resting {
                    most_iterations = most_iterations.max(report.iterations);
                }
            })
            .unwrap();
        for k in 0..4 {
            let (c, x) = clearance(&world.sims[k].state.positions, &world.sims[k + 1].state.positions);
            assert!(!x, "rings {k} and {} crossed at frame {frame}", k + 1);
            assert!(c >= 2.0 * r - 1e-6, "rings {k} and {} came within {c:e} m", k + 1);
        }
    }
    let weight: f64 = world.sims.iter().map(|s| s.rod.total_mass() * 9.81).sum();
    let carried: f64 = world.sims[0].state.normal_forces.iter().sum();
    let speed = world
        .sims
        .iter()
        .flat_map(|s| &s.state.velocities)
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    assert!(speed < 1e-3, "still moving at {speed:e} m/s");
    assert!(
        (carried - weight).abs() < 1e-3 * weight,
        "the ground carries {carried} N of {weight} N"
    );
    assert!(
        most_iterations <= 6,
        "{most_iterations} Newton iterations in a resting step"
    );
}

/// Every [`IslandSolver`] solves the same coupled system: six seed rings
/// dropped in two staggered rows onto the ground (many pair terms once
/// they land) take the same steps under each and end where the dense
/// Woodbury puts them to 1e-9 m. Newton converges to the same point even
/// with a poor linear solve, so the linear solve itself is checked by
/// the residual after each step's first update, `r₁ ≈ C r₀² + ε r₀` with ε
/// the solve's relative error: it agrees with the dense solve's to 1e-3
/// (a capacitance off by 1 % moves it by far more).
#[test]
fn every_island_solver_takes_the_same_steps_to_the_same_pile() {
    let ground = Surface::half_plane(Vec2::zeros(), Vec2::new(0.0, 1.0), 0.6, 0.6).unwrap();
    let env = Environment::with_surfaces(vec![ground]);
    let settings = SolverSettings::default();
    let run = |solver: IslandSolver| {
        let sims = (0..6)
            .map(|k| {
                let (row, col) = (k / 3, k % 3);
                let x = -0.32 + 0.32 * col as f64 + 0.16 * row as f64;
                let center = Vec2::new(x, 0.151 + 0.29 * row as f64);
                seed_ring(center, Vec2::new(0.0, -0.5), &env, settings)
            })
            .collect();
        let mut world = World::new(sims);
        world.island_solver = solver;
        let mut steps = 0;
        let mut most_terms = 0;
        let mut first_updates = Vec::new();
        for _ in 0..24 {
            world
                .advance(1.0 / 64.0, |_, _, _, report| {
                    steps += 1;
                    most_terms = most_terms.max(report.ring_contacts);
                })
                .unwrap();
            for sim in &world.sims {
                first_updates.push(sim.workspace().residual_history().get(1).copied());
            }
        }
        let positions: Vec<Vec2> = world
            .sims
            .iter()
            .flat_map(|s| s.state.positions.clone())
            .collect();
        (steps, most_terms, positions, first_updates)
    };
    let (steps, contacts, dense, dense_r1) = run(IslandSolver::Dense);
    assert!(
        contacts >= 2,
        "the rings barely touched: {contacts} members in reach"
    );
    for solver in [
        IslandSolver::Sparse,
        IslandSolver::ConjugateGradients,
        IslandSolver::Direct,
        IslandSolver::Auto,
    ] {
        let (s, _, x, r1) = run(solver);
        assert_eq!(s, steps, "{solver:?} took {s} ring steps, dense {steps}");
        let far = x
            .iter()
            .zip(&dense)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(far < 1e-9, "{solver:?} ends {far:e} m from the dense solve");
        let mut compared = 0;
        for (k, (a, b)) in r1.iter().zip(&dense_r1).enumerate() {
            if let (Some(a), Some(b)) = (a, b) {
                assert!(
                    (a - b).abs() <= 1e-3 * b + 1e-12,
                    "{solver:?}: residual after the first update {a:e} N, dense {b:e} N (ring-tick {k})"
                );
                compared += 1;
            }
        }
        assert!(compared > 24, "only {compared} first updates compared");
    }
}

/// The plugin's (and any host's) list of touching rods: `Touching::pairs`
/// finds exactly the pairs within the barrier's reach (two rod radii plus
/// half a radius between a node and an edge), which a brute-force test of
/// every node against every edge decides, for rings in two rows at gaps
/// on both sides of the reach, some turned, one pair crossed; and it
/// leaves out a pair within reach whose layers do not interact.
#[test]
fn touching_pairs_are_the_rods_within_reach() {
    let env = Environment::default();
    let settings = SolverSettings::default();
    let range = 2.5 * Material::SEED.rod_radius;
    // Gaps between neighbours' circles, m: crossed, well within, just
    // inside and just outside the reach, well beyond.
    let gaps = [-0.05, 0.002, 0.006, 0.99 * range, 1.01 * range, 0.012, 0.05];
    let mut sims = Vec::new();
    for (row, y) in [0.0, 0.3 + 0.004].into_iter().enumerate() {
        let mut x = 0.0;
        for (k, gap) in gaps.iter().enumerate() {
            let angle = 0.05 * (k + row) as f64;
            sims.push(turned_seed_ring(
                Vec2::new(x, y),
                angle,
                Vec2::zeros(),
                &env,
                settings,
            ));
            x += 0.3 + gap + 0.01 * row as f64;
        }
    }
    // A ring within reach of the first but touching no other rod.
    let mut apart = seed_ring(Vec2::new(-0.302, 0.0), Vec2::zeros(), &env, settings);
    apart.rod = apart.rod.clone().with_layers(softring::CollisionLayers::NONE);
    sims.push(apart);
    let last = sims.len() - 1;
    let mut expected = Vec::new();
    for a in 0..sims.len() {
        for b in a + 1..sims.len() {
            let (closest, _) = clearance(&sims[a].state.positions, &sims[b].state.positions);
            if closest < range && a != last && b != last {
                expected.push((a, b));
            }
        }
    }
    assert!(
        clearance(&sims[0].state.positions, &sims[last].state.positions).0 < range,
        "the grouped-out ring is within reach"
    );
    let mut touching = softring::islands::Touching::new();
    let mut found = Vec::new();
    touching.pairs(sims.len(), |i| &sims[i], &mut found);
    assert_eq!(found, expected);
    // Both sides of the reach are present: pairs found and pairs not.
    assert!(found.len() >= 8 && found.len() <= sims.len() * 2, "{found:?}");
    assert!(!found.contains(&(3, 4)) && found.contains(&(2, 3)), "{found:?}");
}

/// Sleeping (`softring::sleep`): three rings side by side in a box
/// settle and fall asleep; asleep, a tick takes no step, moves no node
/// (bit for bit), holds every velocity at zero and keeps the surfaces'
/// reaction equal to their weight (0.1 %). A fourth ring dropped into the
/// saddle between two of them wakes those it reaches (rings left asleep
/// would carry it frozen, and the ground would not feel its weight); the
/// heap settles, never crossing, falls asleep again, and the surfaces
/// carry all four (0.1 %); taken away by `World::remove`, a supporting
/// ring lets the one it carried fall. Rings within reach of each other
/// are always both asleep or both awake (an island sleeps whole). A ring
/// asleep on ground that starts to move wakes and rolls with it; one
/// with sleeping off (the default) never sleeps.
#[test]
fn resting_rings_sleep_and_wake_when_a_ring_lands_on_them() {
    // Ground and two walls (rings on flat ground alone roll apart under a
    // ring in their saddle).
    let ground = Surface::half_plane(Vec2::zeros(), Vec2::new(0.0, 1.0), 0.6, 0.6).unwrap();
    let left = Surface::half_plane(Vec2::new(-0.465, 0.0), Vec2::new(1.0, 0.0), 0.6, 0.6).unwrap();
    let right = Surface::half_plane(Vec2::new(0.465, 0.0), Vec2::new(-1.0, 0.0), 0.6, 0.6).unwrap();
    let env = Environment::with_surfaces(vec![ground, left, right]);
    let sleeping = softring::Sleeping {
        speed: 2e-3,
        time: 0.25,
    };
    let settings = SolverSettings {
        sleeping: Some(sleeping),
        ..SolverSettings::default()
    };
    let damped = |mut sim: Simulation| {
        sim.rod = sim.rod.clone().with_damping(Damping::Deformation(300.0)).unwrap();
        sim
    };
    let row = |k: usize| {
        let center = Vec2::new(0.31 * (k as f64 - 1.0), 0.151);
        damped(seed_ring(center, Vec2::zeros(), &env, settings))
    };
    let mut world = World::new((0..3).map(row).collect());
    let r = world.sims[0].rod.material().rod_radius;
    let weight = |w: &World| w.sims.iter().map(|s| s.rod.total_mass() * 9.81).sum::<f64>();
    // The surfaces' upward push: every contact's reaction and friction.
    let carried = |w: &World| {
        w.sims
            .iter()
            .flat_map(|s| {
                let st = &s.state;
                (0..st.nodes())
                    .filter(|&i| st.contacts[i].surface().is_some())
                    .map(|i| (st.reactions[i] + st.friction_forces[i]).y)
            })
            .sum::<f64>()
    };
    let check = |w: &World, tick: usize| {
        for a in 0..w.sims.len() {
            for b in a + 1..w.sims.len() {
                let (c, x) = clearance(&w.sims[a].state.positions, &w.sims[b].state.positions);
                assert!(!x, "rings {a} and {b} crossed at tick {tick}");
                assert!(
                    c >= 2.0 * r - 1e-6,
                    "rings {a} and {b} came within {c:e} m at tick {tick}"
                );
                if softring::islands::within_reach(&w.sims[a], &w.sims[b]) {
                    assert_eq!(
                        w.sims[a].is_sleeping(),
                        w.sims[b].is_sleeping(),
                        "rings {a} and {b} touch, one asleep, at tick {tick}"
                    );
                }
            }
        }
    };
    let dt = 1.0 / 64.0;
    let mut asleep = false;
    for tick in 0..640 {
        world.advance(dt, |_, _, _, _| {}).unwrap();
        check(&world, tick);
        asleep = world.sims.iter().all(|s| s.is_sleeping());
        if asleep {
            break;
        }
    }
    assert!(asleep, "the rings never fell asleep");
    let held: Vec<Vec<Vec2>> = world.sims.iter().map(|s| s.state.positions.clone()).collect();
    let start = world.sims[0].state.time;
    for _ in 0..32 {
        let stats = world.advance(dt, |_, _, _, _| {}).unwrap();
        assert_eq!(stats.accepted, 0, "a sleeping ring took a step");
    }
    for (sim, held) in world.sims.iter().zip(&held) {
        assert!(sim.is_sleeping());
        assert_eq!(&sim.state.positions, held, "a sleeping ring moved");
        assert!(sim.state.velocities.iter().all(|v| *v == Vec2::zeros()));
        assert!((sim.state.time - (start + 32.0 * dt)).abs() < 1e-12);
    }
    let (w3, c3) = (weight(&world), carried(&world));
    assert!(
        (c3 - w3).abs() < 1e-3 * w3,
        "asleep, the ground carries {c3} N of {w3} N"
    );
    // A fourth ring dropped into the saddle between rings 1 and 2.
    let above = Vec2::new(0.155, 0.151 + 0.3 + 0.1);
    let mut newcomer = damped(seed_ring(above, Vec2::zeros(), &env, settings));
    newcomer.state.time = world.sims[0].state.time;
    world.sims.push(Box::new(newcomer));
    let (mut woke, mut again) = (false, false);
    for tick in 0..960 {
        world.advance(dt, |_, _, _, _| {}).unwrap();
        check(&world, tick);
        woke |= !world.sims[1].is_sleeping() && !world.sims[2].is_sleeping();
        again = world.sims.iter().all(|s| s.is_sleeping());
        if woke && again {
            break;
        }
    }
    assert!(woke, "the rings did not wake when a ring landed on them");
    assert!(again, "the four rings never fell asleep");
    let (w4, c4) = (weight(&world), carried(&world));
    assert!(
        (c4 - w4).abs() < 1e-3 * w4,
        "after the landing the ground carries {c4} N of {w4} N"
    );
    // Ring 2 taken away: the ring it carried wakes and falls.
    let y3 = world.sims[3].center_of_mass().y;
    assert!(world.remove(2).is_some() && world.remove(9).is_none());
    assert!(!world.sims[2].is_sleeping(), "the carried ring sleeps on");
    for tick in 0..16 {
        world.advance(dt, |_, _, _, _| {}).unwrap();
        check(&world, tick);
    }
    let fell = y3 - world.sims[2].center_of_mass().y;
    assert!(fell > 0.02, "the carried ring fell {fell} m");
    // The ground starts to move under a sleeping ring: it wakes and rides.
    let mut alone = World::new(vec![row(1)]);
    for _ in 0..640 {
        alone.advance(dt, |_, _, _, _| {}).unwrap();
        if alone.sims[0].is_sleeping() {
            break;
        }
    }
    assert!(alone.sims[0].is_sleeping(), "a ring alone never fell asleep");
    let x0 = alone.sims[0].center_of_mass().x;
    alone.sims[0].env.surfaces[0].velocity = Vec2::new(0.1, 0.0);
    alone.sims[0].env.surfaces[0].epoch = alone.sims[0].state.time;
    for _ in 0..32 {
        alone.advance(dt, |_, _, _, _| {}).unwrap();
    }
    assert!(!alone.sims[0].is_sleeping(), "asleep on moving ground");
    // Stuck to ground that jumps to V, a hoop's centre takes V/2 (its
    // angular momentum about the contact point is kept): 0.025 m in 0.5 s;
    // asleep it would not move at all.
    let moved = alone.sims[0].center_of_mass().x - x0;
    assert!(
        (moved - 0.025).abs() < 5e-3,
        "rolled {moved} m on ground that moved 0.05 m"
    );
    // Sleeping off: never asleep.
    let mut awake = World::new(vec![damped(seed_ring(
        Vec2::new(0.0, 0.151),
        Vec2::zeros(),
        &env,
        SolverSettings::default(),
    ))]);
    for _ in 0..128 {
        awake.advance(dt, |_, _, _, _| {}).unwrap();
    }
    assert!(!awake.sims[0].is_sleeping());
    assert!(awake.sims[0].state.velocities.iter().any(|v| *v != Vec2::zeros()));
}

/// Follows two entangled rings apart frame by frame: `parted` becomes the
/// first frame at which, `apart` also holding, their edges no longer
/// cross and their centre lines are two rod radii `r` apart (`clearance`
/// gives `(c, x)`); from then on they must stay so (to 1e-6 m).
fn follow_parting(parted: &mut Option<usize>, frame: usize, (c, x): (f64, bool), r: f64, apart: bool) {
    match parted {
        None if !x && c >= 2.0 * r && apart => *parted = Some(frame),
        Some(_) => {
            assert!(!x, "crossed again at frame {frame}");
            assert!(c >= 2.0 * r - 1e-6, "came within {c:e} m at frame {frame}");
        }
        None => {}
    }
}

/// Two seed rings spawned into each other in free space (centres 0.14 m
/// apart: their centre lines cross) push each other out instead of
/// staying linked, as the barrier alone would keep them: within 0.5 s no
/// edges cross and their surfaces are apart, and from then on they never cross again or come within two rod
/// radii; they part gently (each below 1 m/s), total momentum stays zero
/// to 1e-8 of one ring's mass times a metre a second, and the pair stays
/// mirror symmetric to 1e-9 m.
#[test]
fn rings_spawned_into_each_other_part_and_never_cross_again() {
    let env = Environment {
        gravity: Vec2::zeros(),
        ..Environment::with_surfaces(vec![])
    };
    let settings = SolverSettings::default();
    let a = seed_ring(Vec2::new(-0.07, 0.0), Vec2::zeros(), &env, settings);
    let mut b = seed_ring(Vec2::new(0.07, 0.0), Vec2::zeros(), &env, settings);
    let n = a.rod.nodes();
    let mirror = |j: usize| (n / 2 + n - j) % n;
    let flip = |p: Vec2| Vec2::new(-p.x, p.y);
    for j in 0..n {
        b.state.positions[j] = flip(a.state.positions[mirror(j)]);
    }
    assert!(
        clearance(&a.state.positions, &b.state.positions).1,
        "spawned crossed"
    );
    let scale = a.rod.total_mass();
    let r = a.rod.material().rod_radius;
    let mut world = World::new(vec![a, b]);
    let (mut parted, mut fastest, mut worst_momentum, mut worst_mirror) = (None, 0.0_f64, 0.0_f64, 0.0_f64);
    for frame in 0..50 {
        world.advance(0.02, |_, _, _, _| {}).unwrap();
        let [a, b] = &world.sims[..] else { unreachable!() };
        worst_momentum = worst_momentum.max((momentum(a) + momentum(b)).norm() / scale);
        for j in 0..n {
            let d = (b.state.positions[j] - flip(a.state.positions[mirror(j)])).norm();
            worst_mirror = worst_mirror.max(d);
        }
        for sim in [a, b] {
            fastest = fastest.max(sim.state.center_of_mass_velocity(&sim.rod).norm());
        }
        let (c, x) = clearance(&a.state.positions, &b.state.positions);
        follow_parting(&mut parted, frame, (c, x), r, true);
    }
    let parted = parted.expect("the rings never parted");
    assert!(parted < 25, "parted only at frame {parted}");
    assert!(fastest < 1.0, "flung apart at {fastest} m/s");
    assert!(worst_momentum < 1e-8, "momentum drifted by {worst_momentum:e}");
    assert!(worst_mirror < 1e-9, "left the mirror image by {worst_mirror:e} m");
}

/// A seed ring teleported a third of its diameter into one resting on the
/// ground in a shaft (the game's spawn point taken) climbs out on top
/// instead of staying linked: the two part within 1 s, never cross again, and come
/// to rest (every node below 2 mm/s after 5 s) as a stack whose weight
/// the ground carries to 1 %.
#[test]
fn a_ring_spawned_into_a_resting_one_climbs_out_and_rests_on_it() {
    // In a frictionless shaft (a column of rings on open ground topples).
    let ground = Surface::half_plane(Vec2::zeros(), Vec2::new(0.0, 1.0), 0.6, 0.6).unwrap();
    let wall =
        |x: f64| Surface::half_plane(Vec2::new(x, 0.0), Vec2::new(-x.signum(), 0.0), 0.0, 0.0).unwrap();
    let env = Environment::with_surfaces(vec![ground, wall(-0.16), wall(0.16)]);
    let settings = SolverSettings::default();
    let damped = |mut sim: Simulation| {
        sim.rod = sim.rod.clone().with_damping(Damping::Deformation(200.0)).unwrap();
        sim
    };
    let below = damped(seed_ring(Vec2::new(0.0, 0.151), Vec2::zeros(), &env, settings));
    let above = damped(seed_ring(
        Vec2::new(0.0, 0.151 + 0.2),
        Vec2::zeros(),
        &env,
        settings,
    ));
    assert!(
        clearance(&below.state.positions, &above.state.positions).1,
        "spawned crossed"
    );
    let r = below.rod.material().rod_radius;
    let mut world = World::new(vec![below, above]);
    let mut parted = None;
    for frame in 0..250 {
        world.advance(0.02, |_, _, _, _| {}).unwrap();
        let (c, x) = clearance(&world.sims[0].state.positions, &world.sims[1].state.positions);
        follow_parting(&mut parted, frame, (c, x), r, true);
    }
    let parted = parted.expect("the rings never parted");
    assert!(parted < 50, "parted only at frame {parted}");
    let height = |s: &Simulation| s.state.center_of_mass(&s.rod).y;
    let (low, high) = (height(&world.sims[0]), height(&world.sims[1]));
    assert!(high - low > 0.25, "not stacked: centres at {low} and {high} m");
    let weight: f64 = world.sims.iter().map(|s| s.rod.total_mass() * 9.81).sum();
    // The ground's reactions (the walls may press the heap's sides too).
    let lower = &world.sims[0].state;
    let carried: f64 = lower
        .normal_forces
        .iter()
        .zip(&lower.positions)
        .filter(|(_, x)| x.y < 0.01)
        .map(|(f, _)| f)
        .sum();
    let speed = world
        .sims
        .iter()
        .flat_map(|s| &s.state.velocities)
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    assert!(speed < 2e-3, "still moving at {speed} m/s");
    assert!(
        (carried - weight).abs() < 1e-2 * weight,
        "the ground carries {carried} N of {weight} N"
    );
}

/// A small ring inside a large one in free space (nested: nothing crosses
/// and nothing is near, so only their nesting shows they are entangled),
/// moving at 0.5 m/s, leaves through the large ring's wall instead of
/// bouncing inside it for ever; from then on they never cross, and the
/// total momentum stays what it was to 1e-8 (relative).
#[test]
fn a_ring_nested_in_another_leaves_it() {
    let env = Environment {
        gravity: Vec2::zeros(),
        ..Environment::with_surfaces(vec![])
    };
    let settings = SolverSettings::default();
    let ring = |center: Vec2, radius: f64, velocity: Vec2| {
        let rod = Rod::circle(Vec2::zeros(), radius, 32, Material::SEED)
            .unwrap()
            .with_pressure(Pressure::IdealGas(10.0))
            .unwrap();
        let state = RodState::at_pose(&rod, center, 0.0)
            .unwrap()
            .with_rigid_velocity(&rod, velocity, 0.0)
            .unwrap();
        Simulation::new(rod, state, env.clone(), settings).unwrap()
    };
    let big = ring(Vec2::zeros(), 0.3, Vec2::zeros());
    let small = ring(Vec2::new(0.0, 0.01), 0.05, Vec2::new(0.5, 0.0));
    let before = momentum(&big) + momentum(&small);
    let scale = small.rod.total_mass() * 0.5;
    let r = big.rod.material().rod_radius;
    let mut world = World::new(vec![big, small]);
    let (mut out, mut worst_momentum) = (None, 0.0_f64);
    for frame in 0..100 {
        world.advance(0.02, |_, _, _, _| {}).unwrap();
        let [big, small] = &world.sims[..] else {
            unreachable!()
        };
        worst_momentum = worst_momentum.max((momentum(big) + momentum(small) - before).norm() / scale);
        let (c, x) = clearance(&big.state.positions, &small.state.positions);
        let centre = small.state.center_of_mass(&small.rod) - big.state.center_of_mass(&big.rod);
        follow_parting(&mut out, frame, (c, x), r, centre.norm() > 0.3);
    }
    let out = out.expect("the small ring never left");
    assert!(out < 75, "left only at frame {out}");
    assert!(worst_momentum < 1e-8, "momentum drifted by {worst_momentum:e}");
}

/// Two seed rings spawned at one point (every node of one on a node of
/// the other: each node's push out of the other ring is radial, and the
/// pushes cancel) are driven apart as a whole, the later one up: they
/// part within 1 s, never cross again, and keep their total momentum to
/// 1e-8 (relative); the first is pushed down as much as the second up.
#[test]
fn rings_spawned_at_one_point_part() {
    let env = Environment {
        gravity: Vec2::zeros(),
        ..Environment::with_surfaces(vec![])
    };
    let settings = SolverSettings::default();
    let a = seed_ring(Vec2::new(0.3, 0.2), Vec2::zeros(), &env, settings);
    let b = seed_ring(Vec2::new(0.3, 0.2), Vec2::zeros(), &env, settings);
    let scale = a.rod.total_mass() * 0.5;
    let r = a.rod.material().rod_radius;
    let mut world = World::new(vec![a, b]);
    let (mut parted, mut worst_momentum) = (None, 0.0_f64);
    for frame in 0..100 {
        world.advance(0.02, |_, _, _, _| {}).unwrap();
        let [a, b] = &world.sims[..] else { unreachable!() };
        worst_momentum = worst_momentum.max((momentum(a) + momentum(b)).norm() / scale);
        let (c, x) = clearance(&a.state.positions, &b.state.positions);
        follow_parting(&mut parted, frame, (c, x), r, true);
    }
    let parted = parted.expect("the rings never parted");
    assert!(parted < 50, "parted only at frame {parted}");
    assert!(worst_momentum < 1e-8, "momentum drifted by {worst_momentum:e}");
    let [a, b] = &world.sims[..] else { unreachable!() };
    let (ya, yb) = (a.state.center_of_mass(&a.rod).y, b.state.center_of_mass(&b.rod).y);
    assert!(yb - 0.2 > 0.1 && 0.2 - ya > 0.1, "centres at {ya} and {yb} m");
    assert!(
        ((yb - 0.2) - (0.2 - ya)).abs() < 1e-6,
        "not pushed alike: {ya}, {yb}"
    );
}
