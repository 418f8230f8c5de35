//! Bad input gets a typed error at construction; a failing step reports why
//! and leaves the state at its last good value.

use softring::{
    BuildError, Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings,
    StepError, Vec2,
};

fn square() -> Vec<Vec2> {
    vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ]
}

#[test]
fn construction_rejects_bad_input_with_typed_errors() {
    let m = Material::SEED;
    let two = [Vec2::zeros(), Vec2::new(1.0, 0.0)];
    assert_eq!(Rod::ring(&two, m), Err(BuildError::TooFewNodes { nodes: 2 }));
    assert_eq!(Rod::open(&two, m), Err(BuildError::TooFewNodes { nodes: 2 }));
    assert_eq!(
        Rod::circle(Vec2::zeros(), 1.0, 2, m),
        Err(BuildError::TooFewNodes { nodes: 2 })
    );
    for (field, bad) in [
        (
            "youngs_modulus",
            Material {
                youngs_modulus: 0.0,
                ..m
            },
        ),
        ("density", Material { density: -1.0, ..m }),
        ("rod_radius", Material { rod_radius: 0.0, ..m }),
    ] {
        assert!(
            matches!(Rod::ring(&square(), bad), Err(BuildError::NotPositive { field: f, .. }) if f == field)
        );
    }
    let nan = Material {
        youngs_modulus: f64::NAN,
        ..m
    };
    assert!(matches!(
        Rod::ring(&square(), nan),
        Err(BuildError::NonFinite {
            field: "youngs_modulus",
            ..
        })
    ));
    assert!(matches!(
        Rod::circle(Vec2::zeros(), -0.1, 8, m),
        Err(BuildError::NotPositive { field: "radius", .. })
    ));
    assert!(matches!(
        Rod::circle(Vec2::zeros(), f64::INFINITY, 8, m),
        Err(BuildError::NonFinite { .. })
    ));
    let mut repeated = square();
    repeated.insert(2, Vec2::new(1.0, 0.0));
    assert!(matches!(
        Rod::ring(&repeated, m),
        Err(BuildError::DegenerateEdge { edge: 1, .. })
    ));
    let bow_tie = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    assert!(matches!(
        Rod::ring(&bow_tie, m),
        Err(BuildError::SelfCrossing { .. })
    ));
    let folded = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.5, 0.0)];
    assert_eq!(Rod::open(&folded, m), Err(BuildError::FoldedHinge { node: 1 }));
    let mut nan_point = square();
    nan_point[3].y = f64::NAN;
    assert_eq!(
        Rod::ring(&nan_point, m),
        Err(BuildError::NonFinitePosition { node: 3 })
    );
    let ring = Rod::ring(&square(), m).unwrap();
    assert!(matches!(
        ring.clone().with_pressure(Pressure::IdealGas(0.0)),
        Err(BuildError::NotPositive { .. })
    ));
    assert!(matches!(
        ring.clone().with_pressure(Pressure::Constant(-1.0)),
        Err(BuildError::Negative { .. })
    ));
    assert!(matches!(
        ring.clone().with_damping(Damping::Deformation(-1.0)),
        Err(BuildError::Negative { .. })
    ));
    let rod = Rod::open(&square(), m).unwrap();
    assert_eq!(
        rod.with_pressure(Pressure::Constant(1.0)),
        Err(BuildError::PressureOnOpenRod)
    );
    let inverted = SolverSettings {
        dt_min: 1e-2,
        dt_max: 1e-3,
        ..Default::default()
    };
    assert!(matches!(
        inverted.validate(),
        Err(BuildError::InvertedDtLimits { .. })
    ));
    let theta = SolverSettings {
        theta: 0.3,
        ..Default::default()
    };
    assert!(matches!(
        theta.validate(),
        Err(BuildError::OutOfRange { field: "theta", .. })
    ));
    let state = RodState::at_rest(&ring);
    let mut short = state.clone();
    short.velocities.pop();
    assert!(matches!(
        Simulation::new(
            ring.clone(),
            short,
            Environment::default(),
            SolverSettings::default()
        ),
        Err(BuildError::WrongLength {
            field: "velocities",
            ..
        })
    ));
    let mut s = state;
    assert_eq!(s.clamp(9), Err(BuildError::NodeOutOfRange { node: 9, nodes: 4 }));
}

#[test]
fn clockwise_rings_are_reoriented_keeping_node_zero() {
    let cw: Vec<Vec2> = square().into_iter().rev().collect();
    let rod = Rod::ring(&cw, Material::SEED).unwrap();
    assert!(rod.was_reoriented());
    assert!(rod.rest_area() > 0.0);
    assert_eq!(rod.rest_positions()[0], cw[0]);
    assert_eq!(rod.rest_positions()[1], cw[3]);
    assert!(!Rod::ring(&square(), Material::SEED).unwrap().was_reoriented());
}

#[test]
fn a_failing_step_reports_why_and_keeps_the_last_good_state() {
    let rod = Rod::circle(Vec2::zeros(), 0.15, 16, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(5.0))
        .unwrap();
    let mut sim = Simulation::at_rest(
        rod,
        SolverSettings {
            newton_max_iter: 2,
            ..Default::default()
        },
    )
    .unwrap();
    sim.advance(0.02).unwrap();
    let good = sim.state.clone();
    // A wild kick the solve cannot follow in two iterations.
    sim.state.velocities[3] = Vec2::new(5e3, -4e3);
    let kicked = sim.state.clone();
    let err = sim.step(5e-3).unwrap_err();
    assert!(
        matches!(
            err,
            StepError::NotConverged { iterations: 2, .. }
                | StepError::FoldedHinge { .. }
                | StepError::InvertedArea { .. }
        ),
        "{err:?}"
    );
    assert_eq!(sim.state, kicked, "a failed step must not touch the state");
    // Non-finite input: reported, not a panic.
    sim.state = good.clone();
    sim.state.velocities[0].x = f64::NAN;
    let err = sim.step(5e-3).unwrap_err();
    assert_eq!(err, StepError::NonFinite);
    // advance at dt_min gives up with the time of the last good state.
    sim.state = kicked;
    let err = sim.advance(0.01).unwrap_err();
    assert_eq!(
        err.time, sim.state.time,
        "the error names the time of the last good state"
    );
    assert!(err.time >= good.time && err.time < good.time + 0.01);
    assert!(
        sim.state
            .positions
            .iter()
            .all(|x| x.x.is_finite() && x.y.is_finite())
    );
    assert!(err.dt <= sim.settings().dt_min);
    assert!(matches!(
        sim.step(f64::NAN),
        Err(StepError::InvalidTimeStep { .. })
    ));
}
