//! Rings poured into a box through a funnel: the seed's ring, eight at
//! first and one more every half second up to `POURED`, tumbling over
//! each other and coming to rest in a heap, every ring touching its
//! neighbours (ring–ring contact: never crossing, with friction). Still,
//! the heap sleeps (the scene sets `sleeping`) until a new ring lands on
//! it. The HUD adds the ring count, how many sleep, the touching pairs
//! and the smallest gap between two rings.
//!
//! `cargo run --release --example pile` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring_examples::{Controls, Example, PALETTE, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "pile: rings poured into a box",
        scene: "pile.ron",
        labels: &[],
        follow: false,
        replay: false,
        framing: None,
        setup: |app| {
            app.add_systems(FixedUpdate, pour.in_set(SoftRingSystems::First))
                .add_systems(Update, pile_hud);
        },
    })
}

/// Rings poured in all (the scene's own included).
const POURED: usize = 16;

/// Seconds between two poured rings.
const EVERY: f64 = 0.5;

/// A new ring above the funnel every [`EVERY`] seconds from 1 s on (the
/// scene's own rings have left the spawn place by then), its place
/// swinging from side to side, until [`POURED`] are in.
fn pour(mut commands: Commands, time: Res<Time>, rings: Query<(), With<SoftRing>>, mut next: Local<f64>) {
    let count = rings.iter().count();
    let now = time.elapsed_secs_f64();
    *next = next.max(1.0);
    if count == 0 || count >= POURED || now < *next {
        return;
    }
    *next = now + EVERY;
    let x = 0.3 * ((count as f64) * 2.4).sin();
    commands.spawn((
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingDamping(Damping::Deformation(2.0)),
        Transform::from_xyz(x as f32, 3.0, 0.0),
        RingMesh::colored(PALETTE[count % PALETTE.len()]),
    ));
}

/// The pile's line under the HUD: rings, sleeping rings, touching pairs,
/// smallest gap.
fn pile_hud(
    rings: Query<&RingBody>,
    stats: Query<&RingStats>,
    contacts: Res<RingContacts>,
    mut controls: ResMut<Controls>,
) {
    let sims: Vec<_> = rings.iter().filter_map(|b| b.simulation()).collect();
    let asleep = stats.iter().filter(|s| s.sleeping).count();
    let mut gap = f64::INFINITY;
    for &(a, b) in contacts.touching() {
        let (Ok(a), Ok(b)) = (rings.get(a), rings.get(b)) else {
            continue;
        };
        let (Some(a), Some(b)) = (a.simulation(), b.simulation()) else {
            continue;
        };
        gap = gap.min(smallest_gap(a, b));
    }
    let gap = if gap.is_finite() {
        format!("{:.2} mm", 1e3 * gap)
    } else {
        "—".to_string()
    };
    controls.help = format!(
        "{} rings ({asleep} asleep), {} pairs touching, smallest gap between two rings {gap}",
        sims.len(),
        contacts.touching().len()
    );
}

/// The smallest gap between the surfaces of two rings (centre-line
/// distance less both rod radii), m.
fn smallest_gap(a: &softring::Simulation, b: &softring::Simulation) -> f64 {
    let thickness = a.rod.material().rod_radius + b.rod.material().rod_radius;
    let (x, y) = (&a.state.positions, &b.state.positions);
    let mut closest = f64::INFINITY;
    for (u, w) in [(x, y), (y, x)] {
        for e in 0..w.len() {
            for &p in u.iter() {
                closest = closest.min(softring::terms::barrier::distance(p, w[e], w[(e + 1) % w.len()]));
            }
        }
    }
    closest - thickness
}
