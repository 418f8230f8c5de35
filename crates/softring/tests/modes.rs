//! Must show 4: free-ring flexural modes n = 2, 3 and the breathing mode
//! against DESIGN §7.3, run at θ = ½ (no numerical damping).

mod common;

use common::{hoop_radius, measure_frequency};
use softring::{Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Vec2};
use std::f64::consts::TAU;

const N: usize = 64;
const R: f64 = 0.15;

fn midpoint() -> SolverSettings {
    SolverSettings {
        theta: 0.5,
        newton_tol: 1e-10,
        ..SolverSettings::default()
    }
}

/// Centre-relative polar coordinates of node i.
fn polar(sim: &Simulation, i: usize) -> (f64, f64) {
    let d = sim.state.positions[i] - sim.center_of_mass();
    (d.norm(), d.y.atan2(d.x))
}

#[test]
fn flexural_modes_match_the_inextensible_ring_formula() {
    let rod0 = Rod::circle(Vec2::zeros(), R, N, Material::SEED).unwrap();
    let ei = rod0.bend_stiffness();
    let mu = rod0.material().linear_density();
    for pr3_over_ei in [0.0, 1.0] {
        let p = pr3_over_ei * ei / (R * R * R);
        let rod = rod0.clone().with_pressure(Pressure::Constant(p)).unwrap();
        for n in [2u32, 3] {
            let nf = n as f64;
            let n2 = nf * nf;
            let omega =
                (n2 * (n2 - 1.0) / (n2 + 1.0) * ((n2 - 1.0) * ei + p * R * R * R) / (mu * R.powi(4))).sqrt();
            // Inextensible mode shape: u_r = ε R cos nθ, u_θ = −ε R sin(nθ)/n.
            let mut state = RodState::at_rest(&rod);
            let eps = 2e-3;
            for (i, x) in state.positions.iter_mut().enumerate() {
                let th = TAU * i as f64 / N as f64;
                let (er, et) = (Vec2::new(th.cos(), th.sin()), Vec2::new(-th.sin(), th.cos()));
                *x += eps * R * ((nf * th).cos() * er - (nf * th).sin() / nf * et);
            }
            let mut sim =
                Simulation::new(rod.clone(), state, Environment::zero_gravity(), midpoint()).unwrap();
            let period = TAU / omega;
            let dt = period / 200.0;
            let measured = measure_frequency(&mut sim, dt, 5.0 * period, |s| {
                (0..N)
                    .map(|i| polar(s, i))
                    .map(|(r, th)| r * (nf * th).cos())
                    .sum::<f64>()
            });
            let err = (measured - omega).abs() / omega;
            println!(
                "n = {n}, pR³/EI = {pr3_over_ei}: ω = {measured:.4}, formula {omega:.4}, error {err:.2e}"
            );
            assert!(
                err < 0.02,
                "mode n = {n}, pR³/EI = {pr3_over_ei}: ω = {measured:.4} rad/s, formula {omega:.4} (error {err:.2e})"
            );
        }
    }
}

/// Breathing (n = 0). For a ring of rest radius R̄ and rest line density μ̄,
/// uniform radius R has U(R) = πR̄ EA (R/R̄ − 1)² − W_gas(R) and kinetic
/// energy ½ M Ṙ², so ω₀² = (EA ∓ pR̄)/(μ̄R̄²) (constant: −, ideal gas: +)
/// exactly in the continuum; DESIGN §7.3's formula at small strain, where
/// R ≈ R̄ and μ ≈ μ̄. The N-gon version puts cos(π/N) on p. pR̄/EA = 0.04
/// makes the two laws differ by 4 % in ω, more than the 3 % tolerance.
#[test]
fn breathing_mode_matches_its_formula_for_both_laws() {
    let probe = Rod::circle(Vec2::zeros(), R, N, Material::SEED).unwrap();
    let ea = probe.stretch_stiffness();
    let mu = probe.material().linear_density();
    let p0 = 0.04 * ea / R;
    let cos = (std::f64::consts::PI / N as f64).cos();
    for (law, sign) in [(Pressure::Constant(p0), -1.0), (Pressure::IdealGas(p0), 1.0)] {
        let rod = probe.clone().with_pressure(law).unwrap();
        let mut state = RodState::at_rest(&rod);
        let r_eq = hoop_radius(&rod, state.gas, R);
        let p = state.gas.pressure_at(common::ngon_area(N as f64, r_eq));
        for x in &mut state.positions {
            *x *= r_eq / R * (1.0 + 1e-4);
        }
        let omega_design = ((ea + sign * p * R) / (mu * R * R)).sqrt();
        let omega_ngon = ((ea + sign * p * R * cos) / (mu * R * R)).sqrt();
        let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), midpoint()).unwrap();
        let period = TAU / omega_design;
        let measured = measure_frequency(&mut sim, period / 200.0, 5.0 * period, |s| {
            (0..N).map(|i| polar(s, i).0).sum::<f64>() / N as f64
        });
        let err = (measured - omega_design).abs() / omega_design;
        let err_ngon = (measured - omega_ngon).abs() / omega_ngon;
        println!(
            "{law:?}: ω₀ = {measured:.3}, DESIGN {omega_design:.3} ({err:.2e}), N-gon {omega_ngon:.3} ({err_ngon:.2e})"
        );
        assert!(
            err < 0.03,
            "{law:?}: ω₀ = {measured:.3}, DESIGN formula {omega_design:.3} (error {err:.2e})"
        );
        assert!(
            err_ngon < 2e-3,
            "{law:?}: ω₀ = {measured:.3}, N-gon formula {omega_ngon:.3} (error {err_ngon:.2e})"
        );
    }
}
