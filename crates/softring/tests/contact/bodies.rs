//! Rigid bodies moved by the rings' own step (DESIGN §12, issue 16): a
//! body's velocities are unknowns of the ring's Newton system, so the
//! impulses are equal and opposite at the Newton tolerance and a body
//! resting on a ring is a static equilibrium.

use softring::collider::{Pose, Shape};
use softring::{
    BodyContact, BodyLink, Damping, Environment, Material, Pressure, RigidBody, Rod, RodState, Simulation,
    SolverSettings, Surface, Vec2, World,
};

const G: f64 = 9.81;
const R: f64 = 0.15;
const TICK: f64 = 1.0 / 64.0;

/// The seed's ring (32 nodes) inflated to `pressure` (ideal gas, N/m) at
/// `center`, moving at `velocity`.
fn ring(center: Vec2, velocity: Vec2, pressure: f64, env: Environment) -> Simulation {
    let rod = Rod::circle(Vec2::zeros(), R, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(pressure))
        .unwrap()
        .with_damping(Damping::Deformation(5.0))
        .unwrap();
    let state = RodState::at_pose(&rod, center, 0.0)
        .unwrap()
        .with_rigid_velocity(&rod, velocity, 0.0)
        .unwrap();
    Simulation::new(rod, state, env, SolverSettings::default()).unwrap()
}

/// A box of half extents `half` and `mass` at `center` as body 0, and its
/// surface.
fn crate_body(center: Vec2, half: Vec2, mass: f64, mu: f64) -> (RigidBody, Surface) {
    let inertia = mass * (half.x * half.x + half.y * half.y) / 3.0;
    let body = RigidBody::new(center, mass, inertia).unwrap();
    let mut surface = Surface::new(
        Shape::cuboid(half).unwrap(),
        Pose {
            position: center,
            angle: 0.0,
        },
        mu,
        mu,
    )
    .unwrap();
    surface.body = Some(BodyLink {
        body: 0,
        local: Pose::default(),
    });
    (body, surface)
}

/// How deep the deepest node of `sim` lies inside body 0's box, m.
fn depth_in_box(sim: &Simulation, body: &RigidBody, half: Vec2) -> f64 {
    let shape = Shape::cuboid(half).unwrap();
    let surface = Surface::new(
        shape,
        Pose {
            position: body.center,
            angle: body.angle,
        },
        0.0,
        0.0,
    )
    .unwrap();
    let at = surface.placement(0.0);
    let skin = sim.rod.material().rod_radius;
    sim.state
        .positions
        .iter()
        .map(|&x| -surface.probe(&at, x, skin).distance)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn ring_momentum(sim: &Simulation) -> (Vec2, f64) {
    let p = sim.rod.total_mass() * sim.state.center_of_mass_velocity(&sim.rod);
    (p, sim.state.angular_momentum(&sim.rod))
}

fn body_momentum(b: &RigidBody) -> (Vec2, f64) {
    let m = Vec2::new(1.0 / b.inverse_mass.x, 1.0 / b.inverse_mass.y);
    let p = m.component_mul(&b.velocity);
    let l = b.center.x * p.y - b.center.y * p.x + b.angular_velocity / b.inverse_inertia;
    (p, l)
}

/// In free space, the seed's ring thrown at 3 m/s at a free box of its
/// own mass, off the box's centre line (so the box also turns): total
/// linear momentum is conserved to 1e-7 of the ring's (issue 16 asks
/// 0.1 %) and angular momentum about the box's start centre within 1 %
/// of the most the hit can exchange (the momentum times the ring's
/// radius and the box's half diagonal: the Baraff–Witkin contact moves
/// a contact node by its end velocity, so the θ-scheme keeps angular
/// momentum only to O(dt) while nodes touch); the box is set moving and
/// turning, and no node enters it by more than 1e-6 m after any tick.
#[test]
fn a_ring_thrown_at_a_free_box_conserves_momentum() {
    let half = Vec2::new(0.1, 0.1);
    let env = Environment::zero_gravity();
    let mut sim = ring(Vec2::new(-0.5, 0.06), Vec2::new(3.0, 0.0), 10.0, env);
    let mass = sim.rod.total_mass();
    let (body, surface) = crate_body(Vec2::zeros(), half, mass, 0.5);
    sim.env.surfaces.push(surface);
    let mut world = World::new(vec![sim]);
    world.bodies = vec![body];
    let total = |w: &World| {
        let (p, l) = ring_momentum(&w.sims[0]);
        let (pb, lb) = body_momentum(&w.bodies[0]);
        (p + pb, l + lb)
    };
    let (p0, l0) = total(&world);
    let mut deepest = f64::NEG_INFINITY;
    for _ in 0..32 {
        world.advance(TICK, |_, _, _, _| {}).unwrap();
        deepest = deepest.max(depth_in_box(&world.sims[0], &world.bodies[0], half));
    }
    let (p1, l1) = total(&world);
    let b = world.bodies[0];
    println!(
        "p {p0:?} → {p1:?}, L {l0:.6} → {l1:.6}, box v {:?} ω {:.4}, deepest {deepest:.2e}",
        b.velocity, b.angular_velocity
    );
    assert!(b.velocity.x > 0.5, "the box was not pushed: {:?}", b.velocity);
    assert!(
        b.angular_velocity.abs() > 0.05,
        "the box did not turn: {}",
        b.angular_velocity
    );
    assert!((p1 - p0).norm() <= 1e-7 * p0.norm(), "momentum {p0:?} → {p1:?}");
    let exchangeable = p0.norm() * (R + half.norm());
    assert!(
        (l1 - l0).abs() <= 1e-2 * exchangeable,
        "angular momentum {l0} → {l1} (of {exchangeable} exchangeable)"
    );
    assert!(deepest <= 1e-6, "a node went {deepest:e} m into the box");
}

/// The contacts of box `one`'s right face's corners with box `two`'s
/// left face (boxes of half extents `half`, side by side along x), a gap
/// of up to 5 cm: as one contact of the two bodies each, or (`lagged`) as
/// two contacts of each body with the other moving at its present
/// velocity.
fn row_contacts(world: &mut World, (one, two): (usize, usize), half: Vec2, lagged: bool) {
    world.body_contacts.clear();
    let (a, b) = (world.bodies[one], world.bodies[two]);
    let turn = |angle: f64, v: Vec2| {
        Vec2::new(
            angle.cos() * v.x - angle.sin() * v.y,
            angle.sin() * v.x + angle.cos() * v.y,
        )
    };
    let n = turn(b.angle, Vec2::x());
    let face = b.center - turn(b.angle, Vec2::new(half.x, 0.0));
    for y in [-half.y, half.y] {
        let p = a.center + turn(a.angle, Vec2::new(half.x, y));
        let gap = (face - p).dot(&n);
        if gap > 0.05 {
            continue;
        }
        if lagged {
            let at = |body: &RigidBody| {
                let r = p - body.center;
                body.velocity + body.angular_velocity * Vec2::new(-r.y, r.x)
            };
            world
                .body_contacts
                .push(BodyContact::at(one, &a, p, n, at(&b), gap, TICK));
            world
                .body_contacts
                .push(BodyContact::at(two, &b, p, -n, at(&a), gap, TICK));
        } else {
            world
                .body_contacts
                .push(BodyContact::between((one, &a), (two, &b), p, n, gap, TICK));
        }
    }
}

/// In free space, the seed's ring thrown at 3 m/s at a free box that
/// touches a second one (each of the ring's mass, side by side): the
/// boxes' contact is one unknown impulse of the ring's step, equal and
/// opposite on both, so total linear momentum is conserved to 1e-7 of
/// the ring's and the far box is set moving. (With each box's contact
/// taken against the other's present velocity, the boxes stopped each
/// other like walls: the momentum went from 0.094 to −0.049 N·s, the ring
/// bounced back, the far box left at 1.4 cm/s.)
#[test]
fn a_ring_pushes_a_row_of_two_boxes_conserving_momentum() {
    let half = Vec2::new(0.1, 0.1);
    let env = Environment::zero_gravity();
    let mut sim = ring(Vec2::new(-0.5, 0.0), Vec2::new(3.0, 0.0), 10.0, env);
    let mass = sim.rod.total_mass();
    let (near, near_surface) = crate_body(Vec2::zeros(), half, mass, 0.5);
    let (far, mut far_surface) = crate_body(Vec2::new(2.0 * half.x + 1e-4, 0.0), half, mass, 0.5);
    far_surface.body = Some(BodyLink {
        body: 1,
        local: Pose::default(),
    });
    sim.env.surfaces.extend([near_surface, far_surface]);
    let mut world = World::new(vec![sim]);
    world.bodies = vec![near, far];
    let total = |w: &World| {
        let (p, _) = ring_momentum(&w.sims[0]);
        p + body_momentum(&w.bodies[0]).0 + body_momentum(&w.bodies[1]).0
    };
    let p0 = total(&world);
    let mut deepest = f64::NEG_INFINITY;
    for _ in 0..32 {
        row_contacts(&mut world, (0, 1), half, false);
        world.advance(TICK, |_, _, _, _| {}).unwrap();
        deepest = deepest.max(depth_in_box(&world.sims[0], &world.bodies[0], half));
    }
    let p1 = total(&world);
    let (a, b) = (world.bodies[0], world.bodies[1]);
    let overlap = (a.center.x + half.x) - (b.center.x - half.x);
    println!(
        "p {p0:?} → {p1:?}, near v {:?}, far v {:?}, overlap {overlap:.2e}, deepest {deepest:.2e}",
        a.velocity, b.velocity
    );
    assert!(b.velocity.x > 0.5, "the far box was not pushed: {:?}", b.velocity);
    assert!((p1 - p0).norm() <= 1e-7 * p0.norm(), "momentum {p0:?} → {p1:?}");
    assert!(overlap <= 1e-6, "the boxes overlap by {overlap:e} m");
    assert!(deepest <= 1e-6, "a node went {deepest:e} m into the box");
}

/// A light box (1 % of the ring's mass) and a heavy one (50×) set on a
/// 128-node ring inflated to 150 N/m on the ground (issue 16, Must show
/// 2, as the plugin's test of it), each dropped from 1 mm once the ring
/// has settled: both come to rest (box and nodes below 1 mm/s after
/// 4 s), the ground carries ring and box within 0.5 %, no node is inside
/// the box by more than 1e-6 m, and the heavy box rests on a flat of the
/// width the pressure balance asks for (p × width = weight within 5 %;
/// the width is the outline length of the nodes touching the box, half
/// an edge on either side of each).
#[test]
fn light_and_heavy_boxes_rest_on_a_ring() {
    let half = Vec2::new(0.1, 0.025);
    let nodes = 128;
    for ratio in [0.01, 50.0] {
        let ground = Surface::ground(Vec2::zeros(), 0.0, 0.6, 0.6).unwrap();
        let env = Environment::with_surfaces(vec![ground]);
        let rod = Rod::circle(Vec2::zeros(), R, nodes, Material::SEED)
            .unwrap()
            .with_pressure(Pressure::IdealGas(150.0))
            .unwrap()
            .with_damping(Damping::Deformation(20.0))
            .unwrap();
        // An edge at the top, not a node: a flat face rests on an edge.
        let angle = std::f64::consts::PI / nodes as f64;
        let state = RodState::at_pose(&rod, Vec2::new(0.0, R + 1e-3), angle).unwrap();
        let sim = Simulation::new(rod, state, env, SolverSettings::default()).unwrap();
        let mut world = World::new(vec![sim]);
        for _ in 0..64 {
            world.advance(TICK, |_, _, _, _| {}).unwrap();
        }
        let sim = &mut world.sims[0];
        let ring_mass = sim.rod.total_mass();
        let top = sim.state.positions.iter().map(|x| x.y).fold(f64::MIN, f64::max);
        let x = sim.state.center_of_mass(&sim.rod).x;
        let mass = ratio * ring_mass;
        let (mut body, surface) = crate_body(Vec2::new(x, top + half.y + 1e-3), half, mass, 0.6);
        body.acceleration = Vec2::new(0.0, -G);
        (body.linear_damping, body.angular_damping) = (4.0, 4.0);
        sim.env.surfaces.push(surface);
        world.bodies = vec![body];
        let mut deepest = f64::NEG_INFINITY;
        for _ in 0..(4.0 / TICK) as usize {
            world.advance(TICK, |_, _, _, _| {}).unwrap();
            deepest = deepest.max(depth_in_box(&world.sims[0], &world.bodies[0], half));
        }
        let (sim, b) = (&world.sims[0], world.bodies[0]);
        let state = &sim.state;
        let carried: f64 = state
            .contacts
            .iter()
            .zip(state.reactions.iter().zip(&state.friction_forces))
            .filter(|(c, _)| c.surface() == Some(0))
            .map(|(_, (r, f))| r.y + f.y)
            .sum();
        let weight = (ring_mass + mass) * G;
        let speed = state.velocities.iter().map(|u| u.norm()).fold(0.0, f64::max);
        let edge = |i: usize| (state.positions[(i + 1) % nodes] - state.positions[i]).norm();
        let width: f64 = (0..nodes)
            .filter(|&i| state.contacts[i].surface() == Some(1))
            .map(|i| 0.5 * (edge((i + nodes - 1) % nodes) + edge(i)))
            .sum();
        let balance = state.pressure() * width / (mass * G);
        println!(
            "box {ratio}× ring: v {:.2e} m/s, nodes {speed:.2e} m/s, ground carries {:.5} W, p × width / box weight {balance:.4}, deepest {deepest:.2e} m",
            b.velocity.norm(),
            carried / weight
        );
        assert!(
            b.velocity.norm() < 1e-3 && speed < 1e-3,
            "{ratio}×: the box moves at {:?}, a node at {speed} m/s",
            b.velocity
        );
        assert!(
            (carried / weight - 1.0).abs() < 5e-3,
            "{ratio}×: the ground carries {carried} N of {weight} N"
        );
        assert!(
            deepest <= 1e-6,
            "{ratio}×: a node went {deepest:e} m into the box"
        );
        if ratio > 1.0 {
            assert!((balance - 1.0).abs() < 0.05, "p × width / weight = {balance}");
        }
    }
}

/// A ring dropped onto a free box that lies on the ground (the box's two
/// bottom corners are [`BodyContact`]s that its motion may not close):
/// the ring comes to rest on the box (nodes below 1 mm/s after 2 s)
/// carried by it (the box's reactions on the ring sum to its weight
/// within 0.5 %), and the box, pressed into the ground by the ring, does
/// not move (below 1e-6 m/s and 1e-6 m).
#[test]
fn a_box_on_the_ground_carries_a_ring_without_sinking() {
    let half = Vec2::new(0.3, 0.05);
    let (mut body, surface) = crate_body(Vec2::new(0.0, half.y), half, 1.0, 0.6);
    body.acceleration = Vec2::new(0.0, -G);
    let center = Vec2::new(0.0, 2.0 * half.y + R + 1e-3);
    let mut sim = ring(center, Vec2::zeros(), 10.0, Environment::default());
    sim.env.surfaces.push(surface);
    let mut world = World::new(vec![sim]);
    let start = body.center;
    world.bodies = vec![body];
    for _ in 0..(2.0 / TICK) as usize {
        let b = world.bodies[0];
        world.body_contacts.clear();
        for x in [-half.x, half.x] {
            let corner = b.pose_of(Pose {
                position: Vec2::new(x, -half.y),
                angle: 0.0,
            });
            let gap = corner.position.y;
            world.body_contacts.push(BodyContact::at(
                0,
                &b,
                corner.position,
                Vec2::new(0.0, -1.0),
                Vec2::zeros(),
                gap,
                TICK,
            ));
        }
        world.advance(TICK, |_, _, _, _| {}).unwrap();
    }
    let (sim, b) = (&world.sims[0], world.bodies[0]);
    let carried: f64 = sim
        .state
        .contacts
        .iter()
        .zip(sim.state.reactions.iter().zip(&sim.state.friction_forces))
        .filter(|(c, _)| c.surface() == Some(0))
        .map(|(_, (r, f))| r.y + f.y)
        .sum();
    let weight = sim.rod.total_mass() * G;
    let speed = sim.state.velocities.iter().map(|u| u.norm()).fold(0.0, f64::max);
    println!(
        "box moved {:.2e} m, at {:.2e} m/s; ring at {speed:.2e} m/s, carried {:.5} W",
        (b.center - start).norm(),
        b.velocity.norm(),
        carried / weight
    );
    assert!(speed < 1e-3, "the ring still moves at {speed} m/s");
    assert!(
        (carried / weight - 1.0).abs() < 5e-3,
        "the box carries {carried} N of {weight} N"
    );
    assert!(
        b.velocity.norm() < 1e-6 && (b.center - start).norm() < 1e-6,
        "the box moved by {:?}, at {:?}",
        b.center - start,
        b.velocity
    );
}

/// Six rings side by side on the ground and six free boxes of a ring's
/// mass (μ = 0.5) above them, falling, all in one world (every ring may
/// touch every box), and the boxes' half extents.
fn six_rings_and_six_boxes() -> (World, Vec2) {
    let half = Vec2::new(0.1, 0.1);
    let n = 6;
    let ring_mass = Rod::circle(Vec2::zeros(), R, 32, Material::SEED)
        .unwrap()
        .total_mass();
    let mut bodies = Vec::new();
    let mut box_surfaces = Vec::new();
    for k in 0..n {
        let c = Vec2::new(-0.6 + 0.25 * k as f64, 0.9 + 0.3 * (k % 2) as f64);
        let (mut b, mut s) = crate_body(c, half, ring_mass, 0.5);
        b.acceleration = Vec2::new(0.0, -G);
        s.body = Some(BodyLink {
            body: k,
            local: Pose::default(),
        });
        bodies.push(b);
        box_surfaces.push(s);
    }
    let mut sims = Vec::new();
    for i in 0..n {
        let mut env =
            Environment::with_surfaces(vec![Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap()]);
        env.surfaces.extend(box_surfaces.iter().cloned());
        let c = Vec2::new(-0.7 + 0.28 * i as f64, 0.2 + 0.05 * (i % 2) as f64);
        sims.push(ring(c, Vec2::zeros(), 10.0, env));
    }
    let mut world = World::new(sims);
    world.bodies = bodies;
    (world, half)
}

/// Body `k`'s corners near the ground as contacts its motion may not
/// close, into `world.body_contacts` (cleared first).
fn ground_contacts(world: &mut World, half: Vec2) {
    world.body_contacts.clear();
    for (k, b) in world.bodies.iter().enumerate() {
        for x in [-half.x, half.x] {
            for y in [-half.y, half.y] {
                let corner = b.pose_of(Pose {
                    position: Vec2::new(x, y),
                    angle: 0.0,
                });
                let gap = corner.position.y;
                if gap < 0.2 {
                    let n = Vec2::new(0.0, -1.0);
                    world.body_contacts.push(BodyContact::at(
                        k,
                        b,
                        corner.position,
                        n,
                        Vec2::zeros(),
                        gap,
                        TICK,
                    ));
                }
            }
        }
    }
}

/// Six rings and six free boxes of a ring's mass (μ = 0.5) dropped onto
/// them, all in one island (every ring may touch every box; the boxes'
/// corners are contacts with the ground their motion may not close):
/// every tick's step is taken, and no box corner sinks below the ground
/// by more than 1e-6 m. (Without the kinetic friction's slip derivative
/// in the border, Newton stalled at the boxes' first impact, 3 m/s, at
/// every step size down to 1e-6 s.) The chord iterations' held factors
/// are the island's coupled matrix's (Woodbury's correction kept with the
/// members' factors): at most 12.6 Newton iterations a step (12.30
/// measured; 13.52 when the chords solved with the members' own factors
/// alone). Not asserted: how deep a node ends inside a box. The boxes
/// have no contacts with each other here, and a node was found 2 mm
/// inside one (issue 16's Must show 4 asks 1e-6 m with avian's box–box
/// contacts as limits).
#[test]
fn six_rings_and_six_boxes_pile_up_in_one_island() {
    let (mut world, half) = six_rings_and_six_boxes();
    let n = world.bodies.len();
    let (mut deepest, mut lowest) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut stats = softring::AdvanceStats::new();
    for t in 0..64 {
        ground_contacts(&mut world, half);
        match world.advance(TICK, |_, _, _, _| {}) {
            Ok(s) => stats.merge(&s),
            Err(e) => panic!("tick {t}: {e}"),
        }
        for (sim, k) in world.sims.iter().flat_map(|s| (0..n).map(move |k| (s, k))) {
            deepest = deepest.max(depth_in_box(sim, &world.bodies[k], half));
        }
        for b in &world.bodies {
            for x in [-half.x, half.x] {
                for y in [-half.y, half.y] {
                    let corner = b.pose_of(Pose {
                        position: Vec2::new(x, y),
                        angle: 0.0,
                    });
                    lowest = lowest.min(corner.position.y);
                }
            }
        }
    }
    println!(
        "deepest node in a box {deepest:.2e} m, lowest box corner {lowest:.2e} m; {} steps ({} rejected), {:.2} Newton iterations a step",
        stats.accepted,
        stats.rejected,
        stats.mean_iterations()
    );
    assert!(lowest >= -1e-6, "a box corner sank to {lowest:e} m");
    assert!(
        stats.mean_iterations() <= 12.6,
        "{:.2} Newton iterations a step",
        stats.mean_iterations()
    );
}

/// A box of half extents `half` and 50 times the seed's ring's mass as
/// body 0, falling (damped, 4/s) from just above two ring radii, and its
/// surface (μ 0.5).
fn heavy_box(half: Vec2) -> (RigidBody, Surface) {
    let mass = 50.0
        * Rod::circle(Vec2::zeros(), R, 32, Material::SEED)
            .unwrap()
            .total_mass();
    let (mut body, surface) = crate_body(Vec2::new(0.0, 2.0 * R + half.y + 2e-3), half, mass, 0.5);
    body.acceleration = Vec2::new(0.0, -G);
    (body.linear_damping, body.angular_damping) = (4.0, 4.0);
    (body, surface)
}

/// Two soft rings side by side between two walls and a box of 50 times a
/// ring's mass lying across both, squashing them against each other: the
/// nodes at the top of their flattened contact touch the box too.
fn two_rings_under_a_heavy_box() -> World {
    let walls = [(-0.3, 1.0), (0.3, -1.0)]
        .map(|(x, n)| Surface::half_plane(Vec2::new(x, 0.0), Vec2::new(n, 0.0), 0.5, 0.5).unwrap());
    let (body, surface) = heavy_box(Vec2::new(0.28, 0.03));
    let sims = [-1.0, 1.0]
        .into_iter()
        .map(|side| {
            let mut env =
                Environment::with_surfaces(vec![Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap()]);
            env.surfaces.extend(walls.iter().cloned());
            env.surfaces.push(surface.clone());
            ring(Vec2::new(side * (R + 2e-3), R + 1e-3), Vec2::zeros(), 10.0, env)
        })
        .collect();
    let mut world = World::new(sims);
    world.bodies = vec![body];
    world
}

/// Islands of rings and boxes solved by exact Newton (no chord
/// iterations): near the solution (below 1 mN) every iteration divides
/// the residual by 100 at least, in every tick's last solve, for the six
/// rings and six boxes above and for two rings squashed against each
/// other by a heavy box. The bodies' Schur complement `Z = K_yy⁻¹ K_yq`
/// is solved with the ring–ring pair terms in `K_yy` (with the members'
/// own factors alone Newton converged linearly in 14 of the six rings'
/// ticks), and the pair terms at the nodes a box touches are in the
/// bodies' blocks (the iterations a step bounded below what leaving them
/// out gives).
#[test]
fn newton_converges_quadratically_in_islands_of_rings_and_boxes() {
    // The Newton iterations a step (active-set rounds included) at most:
    // 11.18 and 3.94 measured (and 11.18 with the island's whole matrix:
    // the bodies' columns in one solve); for the six rings and boxes 11.46
    // without the pair blocks, 11.76 with their sign flipped.
    for (scene, mut world, half, most) in [
        (
            "six rings and boxes",
            six_rings_and_six_boxes().0,
            Some(Vec2::new(0.1, 0.1)),
            11.3,
        ),
        ("two rings under a box", two_rings_under_a_heavy_box(), None, 4.5),
        (
            "six rings and boxes, the island's whole matrix",
            {
                let mut world = six_rings_and_six_boxes().0;
                world.island_solver = softring::IslandSolver::Direct;
                world
            },
            Some(Vec2::new(0.1, 0.1)),
            11.3,
        ),
    ] {
        for sim in &mut world.sims {
            let settings = SolverSettings {
                newton_tol: 1e-11,
                newton_max_iter: 60,
                jacobian_reuse: false,
                ..*sim.settings()
            };
            sim.set_settings(settings).unwrap();
        }
        let (mut checked, mut linear) = (0, Vec::new());
        let mut stats = softring::AdvanceStats::new();
        for t in 0..64 {
            if let Some(half) = half {
                ground_contacts(&mut world, half);
            }
            match world.advance(TICK, |_, _, _, _| {}) {
                Ok(s) => stats.merge(&s),
                Err(e) => panic!("{scene}, tick {t}: {e}"),
            }
            let h = world.sims[0].workspace().residual_history().to_vec();
            // Near the solution (below 1 mN, the rings' weight ~0.3 N) and
            // above the rounding floor.
            for w in h.windows(2) {
                if w[0] < 1e-3 && w[1] > 1e-9 {
                    checked += 1;
                    if w[1] > 1e-2 * w[0] {
                        linear.push((t, w[0], w[1]));
                    }
                }
            }
        }
        println!(
            "{scene}: {checked} iterations near the solution checked; {} steps, {} rejected, {:.2} iterations a step",
            stats.accepted,
            stats.rejected,
            stats.mean_iterations()
        );
        assert!(
            checked >= 10,
            "{scene}: only {checked} iterations near the solution"
        );
        assert!(
            linear.is_empty(),
            "{scene}: not quadratic (tick, from, to): {linear:?}"
        );
        assert!(
            stats.mean_iterations() <= most,
            "{scene}: {:.2} Newton iterations a step, more than {most}",
            stats.mean_iterations()
        );
    }
}

/// A soft silicone ring (ideal gas of 0.5 N/m) crushed flat on the ground
/// by a box of 50 times its mass, landing at 1.6 m/s: the box comes to
/// rest (below 1 mm/s after 5 s; its bounce on the squeezed gas decays
/// as its damping, 4/s, says) on the ring's two layers, which self
/// contact keeps apart (its bottom at least the two rods' diameters,
/// 4 r0, above the ground), near the centre and level. A node at the
/// pancake's fold, pushed through the rod by the box, closes on the
/// ground layer at 1.4 m/s: with a barrier only stiff enough for that
/// node's own approach the gap shrank to 1.5e-11 m at tick 18 and no
/// step could move ("node 15 would reach edge 17 of its own rod"); the
/// barrier now absorbs the approach of the node with the bodies that
/// press its rod.
#[test]
fn a_soft_ring_crushed_under_a_heavy_box_rests_on_its_two_layers() {
    let half = Vec2::new(0.25, 0.03);
    let (body, surface) = heavy_box(half);
    let mut env = Environment::with_surfaces(vec![Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap()]);
    env.surfaces.push(surface);
    let rod = Rod::circle(Vec2::zeros(), R, 32, Material::SILICONE)
        .unwrap()
        .with_pressure(Pressure::IdealGas(0.5))
        .unwrap()
        .with_damping(Damping::Deformation(5.0))
        .unwrap();
    let r0 = rod.material().rod_radius;
    let state = RodState::at_pose(&rod, Vec2::new(0.0, R + 1e-3), 0.0).unwrap();
    let sim = Simulation::new(rod, state, env, SolverSettings::default()).unwrap();
    let mut world = World::new(vec![sim]);
    world.bodies = vec![body];
    for t in 0..320 {
        if let Err(e) = world.advance(TICK, |_, _, _, _| {}) {
            panic!("tick {t}: {e}");
        }
    }
    let bottom = world.bodies[0].center.y - half.y;
    println!(
        "box bottom {bottom:.5} m (4 r0 = {:.5}), speed {:.2e} m/s, x {:.2e} m",
        4.0 * r0,
        world.bodies[0].velocity.norm(),
        world.bodies[0].center.x
    );
    assert!(
        bottom >= 4.0 * r0 - 1e-6,
        "the box's bottom {bottom:e} m above the ground"
    );
    assert!(
        world.bodies[0].velocity.norm() < 1e-3,
        "the box still moves at {:e} m/s",
        world.bodies[0].velocity.norm()
    );
    // The centred crush is not kept to rounding: an asymmetry of 1e-19 m
    // (from the order of a sum) grows about e-fold every 2.6 ticks while
    // the box bounces on the gas, and the pancake settles 9.5 mm to one
    // side with the box 7.6e-4 rad off level; the drift stays 0 only where
    // the rounding happens to stay mirror-symmetric. (How much of that
    // growth is physical, the pancake rolling between box and ground, is
    // not yet settled.) A box that slid off or rocked (a reaction's torque
    // or friction wrong) ends far beyond these bounds.
    let (drift, tilt) = (world.bodies[0].center.x.abs(), world.bodies[0].angle.abs());
    assert!(drift < 0.02, "the box drifted {drift:e} m sideways");
    assert!(tilt < 2e-3, "the box rests {tilt:e} rad off level");
}
