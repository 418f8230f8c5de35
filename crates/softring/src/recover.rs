//! Recovery of a rod whose step cannot be taken (DESIGN §10): its rest
//! shape, turned to its best-fit rotation, placed at its centre of mass
//! with its linear and angular momentum, pushed out of the surfaces. What
//! a game does with a ring that would otherwise freeze.

use crate::collider::{Contact, Surface};
use crate::math::{Vec2, all_finite, cross, perp, rotate, weighted_mean};
use crate::rod::Rod;
use crate::state::RodState;

/// Passes of pushing the recovered shape out of the surfaces it lies in
/// (each moves it out of the surface it lies deepest in).
const PUSH_OUT_PASSES: usize = 8;

/// Puts `state` back into the rod's rest shape, rigidly placed where the
/// ring was: the rest shape rotated by its best-fit angle, its centre of
/// mass where the ring's was, moving with the ring's centre-of-mass
/// velocity and spinning at `ω = L/I` (linear and angular momentum kept),
/// then translated out of every surface it lies in. Non-finite positions
/// or velocities are replaced first: positions by `fallback` (the last
/// known good ones; the rest shape if that is unusable), velocities by
/// zero; non-finite loads and normal forces become zero. Contacts end and
/// the step history (accelerations, reactions) is cleared. Returns the
/// distance the push-out moved it, m.
pub fn recover_rigid(
    rod: &Rod,
    state: &mut RodState,
    surfaces: &[Surface],
    fallback: Option<&[Vec2]>,
) -> f64 {
    if !all_finite(&state.positions) {
        let good = fallback.filter(|f| f.len() == rod.nodes() && all_finite(f));
        state
            .positions
            .copy_from_slice(good.unwrap_or(rod.rest_positions()));
    }
    if !all_finite(&state.velocities) {
        state.velocities.fill(Vec2::zeros());
    }
    for f in &mut state.external_forces {
        if !(f.x.is_finite() && f.y.is_finite()) {
            *f = Vec2::zeros();
        }
    }
    let masses = rod.masses();
    let c = weighted_mean(masses, &state.positions);
    let v = weighted_mean(masses, &state.velocities);
    let rest_c = weighted_mean(masses, rod.rest_positions());
    let angle = rod.rotation_of(&state.positions, c);
    // Angular momentum about the centre of mass.
    let momentum: f64 = masses
        .iter()
        .zip(state.positions.iter().zip(&state.velocities))
        .map(|(m, (x, u))| m * cross(x - c, u - v))
        .sum();
    let (sin, cos) = angle.sin_cos();
    let mut inertia = 0.0;
    for ((x, r0), m) in state.positions.iter_mut().zip(rod.rest_positions()).zip(masses) {
        let a = r0 - rest_c;
        let r = rotate(a, sin, cos);
        *x = c + r;
        inertia += m * r.norm_squared();
    }
    let omega = if inertia > 0.0 { momentum / inertia } else { 0.0 };
    for (u, x) in state.velocities.iter_mut().zip(&state.positions) {
        *u = v + omega * perp(x - c);
    }
    let mut moved = 0.0;
    for _ in 0..PUSH_OUT_PASSES {
        let skin = rod.material().rod_radius;
        let deepest = surfaces
            .iter()
            .filter_map(|surface| {
                let at = surface.placement(state.time);
                let probe = state
                    .positions
                    .iter()
                    .map(|&x| surface.probe(&at, x, skin))
                    .min_by(|a, b| a.distance.total_cmp(&b.distance))?;
                (probe.distance < 0.0).then_some((probe.distance, probe.normal))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let Some((depth, n)) = deepest else { break };
        let shift = -depth * n;
        state.positions.iter_mut().for_each(|x| *x += shift);
        moved += shift.norm();
    }
    state.contacts.fill(Contact::Free);
    state.normal_forces.fill(0.0);
    state.accelerations.fill(Vec2::zeros());
    state.reactions.fill(Vec2::zeros());
    state.friction_forces.fill(Vec2::zeros());
    moved
}
