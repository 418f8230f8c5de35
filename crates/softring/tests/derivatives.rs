//! Must show 1: every term's gradient and Hessian match central finite
//! differences (relative error < 1e-6) at random, non-symmetric
//! configurations; damping's velocity Jacobian likewise.

use nalgebra::{DMatrix, DVector};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use softring::linalg::{BlockBand, LowRank, MatrixSink};
use softring::terms::{bend, damping, gravity, pressure, ring, stretch};
use softring::{Damping, Gas, Material, Rod, Vec2};

const H: f64 = 1e-6;
const TOL: f64 = 1e-6;

/// A wobbly star-shaped polygon (never self-crossing) or an open zig-zag.
fn random_shape(rng: &mut SmallRng, n: usize, closed: bool) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            if closed {
                let a = std::f64::consts::TAU * (i as f64 + rng.random_range(-0.3..0.3)) / n as f64;
                let r = 0.15 * (1.0 + rng.random_range(-0.25..0.25));
                Vec2::new(0.3 + r * a.cos(), -0.1 + r * a.sin())
            } else {
                Vec2::new(
                    0.05 * i as f64 + rng.random_range(-0.01..0.01),
                    rng.random_range(-0.02..0.02),
                )
            }
        })
        .collect()
}

fn flat(x: &[Vec2]) -> DVector<f64> {
    DVector::from_iterator(2 * x.len(), x.iter().flat_map(|p| [p.x, p.y]))
}

fn unflat(v: &DVector<f64>) -> Vec<Vec2> {
    (0..v.len() / 2)
        .map(|i| Vec2::new(v[2 * i], v[2 * i + 1]))
        .collect()
}

fn rel_err_vec(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

fn rel_err_mat(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

/// A term's gradient (added to the slice) and, if asked, Hessian.
type Derivatives<'a> = dyn Fn(&[Vec2], &mut [Vec2], Option<&mut MatrixSink>) + 'a;

/// Checks an energy term given as (energy, gradient+Hessian) closures.
fn check_term(
    name: &str,
    x0: &[Vec2],
    closed: bool,
    energy: &dyn Fn(&[Vec2]) -> f64,
    deriv: &Derivatives<'_>,
) {
    let n = x0.len();
    let grad_of = |x: &[Vec2]| {
        let mut g = vec![Vec2::zeros(); n];
        deriv(x, &mut g, None);
        flat(&g)
    };
    let (g, hess) = derivatives_at(x0, closed, deriv);
    let x = flat(x0);
    let mut g_fd = DVector::zeros(2 * n);
    let mut h_fd = DMatrix::zeros(2 * n, 2 * n);
    for k in 0..2 * n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += H;
        xm[k] -= H;
        g_fd[k] = (energy(&unflat(&xp)) - energy(&unflat(&xm))) / (2.0 * H);
        h_fd.set_column(k, &((grad_of(&unflat(&xp)) - grad_of(&unflat(&xm))) / (2.0 * H)));
    }
    let eg = rel_err_vec(&g, &g_fd);
    let eh = rel_err_mat(&hess, &h_fd);
    assert!(eg < TOL, "{name}: gradient relative error {eg:e}");
    assert!(eh < TOL, "{name}: Hessian relative error {eh:e}");
    assert!(
        (&hess - hess.transpose()).amax() <= 1e-12 * hess.amax(),
        "{name}: Hessian not symmetric"
    );
}

fn rods(rng: &mut SmallRng) -> Vec<(Rod, Vec<Vec2>)> {
    let mut out = Vec::new();
    for (n, closed) in [
        (3, true),
        (4, true),
        (7, true),
        (12, true),
        (5, false),
        (9, false),
    ] {
        let rest = random_shape(rng, n, closed);
        let rod = if closed {
            Rod::ring(&rest, Material::SEED)
        } else {
            Rod::open(&rest, Material::SEED)
        }
        .unwrap();
        let x = random_shape(rng, n, closed);
        out.push((rod, x));
    }
    out
}

#[test]
fn stretch_derivatives_match_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(1);
    for (rod, x) in rods(&mut rng) {
        check_term(
            "stretch",
            &x,
            rod.is_closed(),
            &|x| stretch::energy(&rod, x),
            &|x, g, h| stretch::accumulate(&rod, x, g, h).unwrap(),
        );
        // A node's own block, as the contact rules take it, is the
        // diagonal block of the (finite-difference-checked) Hessian.
        let stretch = |x: &[Vec2], g: &mut [Vec2], h: Option<&mut MatrixSink>| {
            stretch::accumulate(&rod, x, g, h).unwrap();
        };
        let (_, h) = derivatives_at(&x, rod.is_closed(), &stretch);
        for i in 0..x.len() {
            let k = stretch::node_stiffness(&rod, &x, i);
            let block = h.view((2 * i, 2 * i), (2, 2));
            let err = (block - DMatrix::from_iterator(2, 2, k.iter().copied())).amax();
            assert!(err <= 1e-12 * h.amax(), "node {i} of {}: {err:e}", x.len());
        }
    }
}

/// The midpoint discrete gradient of the stretch (θ = ½): its work over a
/// step is exactly the energy change, it is the plain gradient when the
/// edge only turns, and its Jacobian matches finite differences.
#[test]
fn stretch_midpoint_gradient_is_exact_over_the_step_and_its_jacobian_matches() {
    let mut rng = SmallRng::seed_from_u64(11);
    let ea = Material::SEED.stretch_stiffness();
    for _ in 0..200 {
        let rest: f64 = rng.random_range(0.005..0.1);
        let random_edge = |rng: &mut SmallRng| {
            let (angle, stretch) = (
                rng.random_range(0.0..std::f64::consts::TAU),
                rng.random_range(0.7..1.3),
            );
            Vec2::new(angle.cos(), angle.sin()) * rest * stretch
        };
        let (e0, e1) = (random_edge(&mut rng), random_edge(&mut rng));
        let e = 0.5 * (e0 + e1);
        let g = stretch::midpoint_gradient(e0, e, 1.0 / rest, ea);
        // Work (g·Δe over the step, Δe = e1 − e0) against the energy change.
        let change = stretch::edge_energy(e1, rest, ea) - stretch::edge_energy(e0, rest, ea);
        let work = g.dot(&(e1 - e0));
        let scale = stretch::edge_energy(e0, rest, ea) + stretch::edge_energy(e1, rest, ea);
        assert!(
            (work - change).abs() <= 1e-12 * scale.max(1e-300),
            "{work} vs {change}"
        );
        // Along e (a central force: angular momentum kept).
        assert!(g.perp(&e).abs() <= 1e-12 * g.norm() * e.norm());
        // Jacobian with respect to e (e0 held) by central differences.
        let k = stretch::midpoint_jacobian(e0, e, 1.0 / rest, ea);
        let h = 1e-7 * rest;
        for c in 0..2 {
            let mut d = Vec2::zeros();
            d[c] = h;
            let fd = (stretch::midpoint_gradient(e0, e + d, 1.0 / rest, ea)
                - stretch::midpoint_gradient(e0, e - d, 1.0 / rest, ea))
                / (2.0 * h);
            let err = (fd - k.column(c)).norm();
            assert!(err <= 1e-6 * k.norm(), "column {c}: {err:e} of {:e}", k.norm());
        }
        // An edge that only turns (the same length at both ends) feels the
        // tension of its length, not of its shorter chord.
        let turned = Vec2::new(-e0.y, e0.x) * (0.3f64).sin() + e0 * (0.3f64).cos();
        let mid = 0.5 * (e0 + turned);
        let g = stretch::midpoint_gradient(e0, mid, 1.0 / rest, ea);
        let tension = ea * (e0.norm() / rest - 1.0);
        assert!(
            (g.norm() - tension.abs() * mid.norm() / e0.norm()).abs() <= 1e-9 * (tension.abs() + ea * 1e-12),
            "turning edge: |g| = {} for tension {tension}",
            g.norm()
        );
    }
}

#[test]
fn bend_derivatives_match_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(2);
    for (rod, x) in rods(&mut rng) {
        check_term(
            "bend",
            &x,
            rod.is_closed(),
            &|x| bend::energy(&rod, x).unwrap(),
            &|x, g, h| bend::accumulate(&rod, x, g, h).unwrap(),
        );
    }
}

#[test]
fn bend_handles_sharp_turns_and_rejects_fold_back() {
    // Turning angles up to ±170°: still exact.
    let mut rng = SmallRng::seed_from_u64(3);
    let rod = Rod::open(
        &[Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0), Vec2::new(0.2, 0.01)],
        Material::SEED,
    )
    .unwrap();
    for _ in 0..20 {
        let phi: f64 = rng.random_range(-170f64..170.0).to_radians();
        let x = [
            Vec2::new(-0.1, 0.02),
            Vec2::new(0.0, 0.0),
            0.13 * Vec2::new(phi.cos(), phi.sin()),
        ];
        check_term(
            "bend sharp",
            &x,
            false,
            &|x| bend::energy(&rod, x).unwrap(),
            &|x, g, h| bend::accumulate(&rod, x, g, h).unwrap(),
        );
    }
    let folded = [
        Vec2::new(0.0, 0.0),
        Vec2::new(0.1, 0.0),
        Vec2::new(0.0, 0.0) + Vec2::new(0.02, 0.0),
    ];
    let mut g = vec![Vec2::zeros(); 3];
    assert_eq!(
        bend::accumulate(&rod, &folded, &mut g, None),
        Err(softring::StepError::FoldedHinge { node: 1 })
    );
}

#[test]
fn pressure_derivatives_match_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(4);
    for (rod, x) in rods(&mut rng).into_iter().filter(|(r, _)| r.is_closed()) {
        for gas in [
            Gas::Constant { pressure: 7.5 },
            Gas::IdealGas {
                pv: 10.0 * rod.rest_area(),
            },
        ] {
            check_term(
                "pressure",
                &x,
                true,
                &|x| pressure::energy(&gas, x).unwrap(),
                &|x, g, h| {
                    pressure::accumulate(&gas, x, g, h).unwrap();
                },
            );
        }
    }
}

/// The gradient and dense Hessian (band + low rank) `deriv` gives at `x`.
fn derivatives_at(x: &[Vec2], closed: bool, deriv: &Derivatives<'_>) -> (DVector<f64>, DMatrix<f64>) {
    let n = x.len();
    derivatives_into(x, BlockBand::new(n, closed), deriv)
}

/// [`derivatives_at`] into `band` as it is (not cleared first).
fn derivatives_into(
    x: &[Vec2],
    mut band: BlockBand,
    deriv: &Derivatives<'_>,
) -> (DVector<f64>, DMatrix<f64>) {
    let n = x.len();
    let mut low = LowRank::new(n);
    let mut g = vec![Vec2::zeros(); n];
    deriv(
        x,
        &mut g,
        Some(&mut MatrixSink {
            band: &mut band,
            low_rank: &mut low,
            scale: 1.0,
        }),
    );
    let mut h = band.to_dense();
    low.add_to_dense(&mut h);
    (flat(&g), h)
}

/// The one-pass evaluation of a closed ring: its derivatives match finite
/// differences of stretch + bend + pressure, and equal the three terms'
/// own sum to rounding (1e-12 relative), with and without a gas.
#[test]
fn ring_pass_matches_the_terms_and_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(7);
    for (rod, x) in rods(&mut rng).into_iter().filter(|(r, _)| r.is_closed()) {
        for gas in [
            Gas::None,
            Gas::Constant { pressure: 7.5 },
            Gas::IdealGas {
                pv: 10.0 * rod.rest_area(),
            },
        ] {
            let energy = |x: &[Vec2]| {
                stretch::energy(&rod, x) + bend::energy(&rod, x).unwrap() + pressure::energy(&gas, x).unwrap()
            };
            let ring = |x: &[Vec2], g: &mut [Vec2], h: Option<&mut MatrixSink>| {
                ring::accumulate(&rod, &gas, x, g, h).unwrap();
            };
            check_term("ring", &x, true, &energy, &ring);
            let terms = |x: &[Vec2], g: &mut [Vec2], mut h: Option<&mut MatrixSink>| {
                stretch::accumulate(&rod, x, g, h.as_deref_mut()).unwrap();
                bend::accumulate(&rod, x, g, h.as_deref_mut()).unwrap();
                pressure::accumulate(&gas, x, g, h).unwrap();
            };
            let ((g1, h1), (g2, h2)) = (derivatives_at(&x, true, &ring), derivatives_at(&x, true, &terms));
            let (eg, eh) = (rel_err_vec(&g1, &g2), rel_err_mat(&h1, &h2));
            assert!(
                eg < 1e-12 && eh < 1e-12,
                "{gas:?}: ring vs terms: gradient {eg:e}, Hessian {eh:e}"
            );
            // The pass sets every block of the band (the force evaluation
            // does not clear it for a ring): a band full of an earlier
            // matrix gives the same one.
            let mut band = BlockBand::new(x.len(), true);
            for i in 0..x.len() {
                for d in -2..=2 {
                    band.add(i, d, softring::math::Mat2::new(1e3, -2.0, 3.0, f64::NAN));
                }
            }
            let (_, h) = derivatives_into(&x, band, &ring);
            assert_eq!(h, h1, "{gas:?}: an earlier band's blocks left in the Hessian");
        }
    }
}

#[test]
fn gravity_and_loads_gradient_matches_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(5);
    for (rod, x) in rods(&mut rng) {
        let loads: Vec<Vec2> = (0..rod.nodes())
            .map(|_| Vec2::new(rng.random(), rng.random()))
            .collect();
        let gvec = Vec2::new(0.3, -9.81);
        let energy = |x: &[Vec2]| gravity::energy(rod.masses(), gvec, &loads, x);
        let mut g = vec![Vec2::zeros(); rod.nodes()];
        gravity::accumulate(rod.masses(), gvec, &loads, &mut g);
        let x0 = flat(&x);
        for k in 0..x0.len() {
            let (mut xp, mut xm) = (x0.clone(), x0.clone());
            xp[k] += H;
            xm[k] -= H;
            let fd = (energy(&unflat(&xp)) - energy(&unflat(&xm))) / (2.0 * H);
            let an = if k % 2 == 0 { g[k / 2].x } else { g[k / 2].y };
            assert!(
                (fd - an).abs() <= TOL * an.abs().max(1e-3),
                "gravity gradient {k}: {fd} vs {an}"
            );
        }
    }
}

#[test]
fn damping_velocity_jacobians_match_finite_differences() {
    let mut rng = SmallRng::seed_from_u64(6);
    for (rod, x) in rods(&mut rng) {
        let n = rod.nodes();
        let v: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)))
            .collect();
        for model in [
            Damping::Absolute(3.0),
            Damping::CenterOfMass(3.0),
            Damping::Deformation(3.0),
        ] {
            let rod = rod.clone().with_damping(model).unwrap();
            let force = |v: &[Vec2]| {
                let mut f = vec![Vec2::zeros(); n];
                damping::accumulate(&rod, &x, v, &mut f, None);
                flat(&f)
            };
            // The force and its velocity Jacobian, assembled as a term's
            // gradient and Hessian are (over v instead of x).
            let (f, jac) = derivatives_at(&v, rod.is_closed(), &|v, f, h| {
                damping::accumulate(&rod, &x, v, f, h);
            });
            let f = unflat(&f);
            let v0 = flat(&v);
            let mut fd = DMatrix::zeros(2 * n, 2 * n);
            for k in 0..2 * n {
                let (mut vp, mut vm) = (v0.clone(), v0.clone());
                vp[k] += H;
                vm[k] -= H;
                fd.set_column(k, &((force(&unflat(&vp)) - force(&unflat(&vm))) / (2.0 * H)));
            }
            let e = rel_err_mat(&jac, &fd);
            assert!(e < TOL, "{model:?}: Jacobian relative error {e:e}");
            // Internal: no net force; Deformation: no net torque about x_cm either.
            let fsum: Vec2 = f.iter().sum();
            let fscale = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
            if !matches!(model, Damping::Absolute(_)) {
                assert!(
                    fsum.norm() <= 1e-12 * fscale * n as f64,
                    "{model:?}: net force {fsum:?}"
                );
            }
            if matches!(model, Damping::Deformation(_)) {
                let c = softring::math::weighted_mean(rod.masses(), &x);
                let torque: f64 = x
                    .iter()
                    .zip(&f)
                    .map(|(xi, fi)| softring::math::cross(xi - c, *fi))
                    .sum();
                assert!(
                    torque.abs() <= 1e-12 * fscale * n as f64,
                    "Deformation torque {torque:e}"
                );
            }
        }
    }
}

/// The self-contact barrier of one node–edge pair (DESIGN §11): the
/// distance's and the energy's gradients and Hessians against central
/// differences, on each closest feature (an end, the other end, the
/// interior), at gaps from a fifth to nine tenths of the reach.
#[test]
fn barrier_gradient_and_hessian_match_finite_differences() {
    use softring::terms::barrier::{Barrier, Feature, closest_feature, distance, distance_derivatives};
    let mut rng = SmallRng::seed_from_u64(21);
    let barrier = Barrier {
        thickness: 6.5e-3,
        reach: 1.6e-3,
        stiffness: 250.0,
    };
    let mut seen = [0usize; 3];
    for case in 0..60 {
        // An edge, and a node beside it at a chosen gap, past an end or
        // over the interior.
        let a = Vec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
        let angle = rng.random_range(0.0..std::f64::consts::TAU);
        let length = rng.random_range(0.01..0.05);
        let along = Vec2::new(angle.cos(), angle.sin());
        let b = a + length * along;
        let gap = barrier.reach * rng.random_range(0.2..0.9);
        let side = Vec2::new(-along.y, along.x) * if case % 2 == 0 { 1.0 } else { -1.0 };
        let p = match case % 3 {
            0 => {
                let dir = (side - 0.7 * along).normalize();
                a + (barrier.thickness + gap) * dir
            }
            1 => {
                let dir = (side + 0.5 * along).normalize();
                b + (barrier.thickness + gap) * dir
            }
            _ => a + rng.random_range(0.2..0.8) * length * along + (barrier.thickness + gap) * side,
        };
        let feature = closest_feature(p, a, b);
        seen[match feature {
            Feature::A => 0,
            Feature::B => 1,
            Feature::Interior => 2,
        }] += 1;
        let x0 = [p, a, b];
        let at = |v: &DVector<f64>| {
            [
                Vec2::new(v[0], v[1]),
                Vec2::new(v[2], v[3]),
                Vec2::new(v[4], v[5]),
            ]
        };
        let x = flat(&x0);
        let (d, gd, hd) = distance_derivatives(p, a, b);
        assert!((d - distance(p, a, b)).abs() < 1e-15);
        let (_, g, h) = barrier.derivatives(p, a, b).expect("within reach");
        let (g, h) = (
            DVector::from_column_slice(g.as_slice()),
            DMatrix::from_column_slice(6, 6, h.as_slice()),
        );
        let (gd, hd) = (
            DVector::from_column_slice(gd.as_slice()),
            DMatrix::from_column_slice(6, 6, hd.as_slice()),
        );
        let grad = |v: &DVector<f64>| {
            let [p, a, b] = at(v);
            let (_, g, _) = barrier.derivatives(p, a, b).expect("within reach");
            DVector::from_column_slice(g.as_slice())
        };
        let dist_grad = |v: &DVector<f64>| {
            let [p, a, b] = at(v);
            DVector::from_column_slice(distance_derivatives(p, a, b).1.as_slice())
        };
        let h_step = 1e-8;
        let (mut g_fd, mut h_fd) = (DVector::zeros(6), DMatrix::zeros(6, 6));
        let (mut gd_fd, mut hd_fd) = (DVector::zeros(6), DMatrix::zeros(6, 6));
        for k in 0..6 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h_step;
            xm[k] -= h_step;
            let ([pp, ap, bp], [pm, am, bm]) = (at(&xp), at(&xm));
            g_fd[k] = (barrier.energy(pp, ap, bp) - barrier.energy(pm, am, bm)) / (2.0 * h_step);
            gd_fd[k] = (distance(pp, ap, bp) - distance(pm, am, bm)) / (2.0 * h_step);
            h_fd.set_column(k, &((grad(&xp) - grad(&xm)) / (2.0 * h_step)));
            hd_fd.set_column(k, &((dist_grad(&xp) - dist_grad(&xm)) / (2.0 * h_step)));
        }
        for (name, an, fd) in [("distance gradient", &gd, &gd_fd), ("energy gradient", &g, &g_fd)] {
            let e = rel_err_vec(an, fd);
            assert!(e < 1e-6, "case {case} ({feature:?}): {name} relative error {e:e}");
        }
        for (name, an, fd) in [("distance Hessian", &hd, &hd_fd), ("energy Hessian", &h, &h_fd)] {
            let e = rel_err_mat(an, fd);
            assert!(e < 1e-5, "case {case} ({feature:?}): {name} relative error {e:e}");
        }
        assert!(
            (&h - h.transpose()).amax() <= 1e-12 * h.amax(),
            "case {case}: Hessian not symmetric"
        );
        // Ring–ring contact's normal form: `κ b' (w ⊗ n)` is the gradient
        // (against the differences) and `κ b'' (w ⊗ n)(w ⊗ n)ᵀ` the Hessian
        // less exactly its curvature part `κ b' ∇²d`.
        let normal = barrier.normal_derivatives(x0).expect("within reach");
        let t = normal.along;
        let v = DVector::from_column_slice(&[
            normal.normal.x,
            normal.normal.y,
            (t - 1.0) * normal.normal.x,
            (t - 1.0) * normal.normal.y,
            -t * normal.normal.x,
            -t * normal.normal.y,
        ]);
        let e = rel_err_vec(&(normal.first * &v), &g_fd);
        assert!(
            e < 1e-6,
            "case {case} ({feature:?}): normal-form gradient relative error {e:e}"
        );
        let curvature = &h - normal.second * &v * v.transpose();
        let e = rel_err_mat(&curvature, &(normal.first * &hd));
        assert!(
            e < 1e-9,
            "case {case} ({feature:?}): the Gauss–Newton part misses by {e:e}"
        );
        // Its curvature part, as the rank-one parts ring–ring contact adds.
        let mut parts = DMatrix::zeros(6, 6);
        for (lambda, v) in normal.curvature_terms(b - a) {
            let v = DVector::from_iterator(6, v.iter().flat_map(|e| [e.x, e.y]));
            parts += lambda * &v * v.transpose();
        }
        let e = rel_err_mat(&parts, &(normal.first * &hd));
        assert!(
            e < 1e-9,
            "case {case} ({feature:?}): the curvature parts miss by {e:e}"
        );
        // The repulsion: the energy falls as the node moves away.
        let away = (p - a - (p - a).dot(&along).clamp(0.0, length) * along).normalize();
        assert!(
            g[0] * away.x + g[1] * away.y < 0.0,
            "case {case}: the barrier pulls"
        );
    }
    assert!(seen.iter().all(|&s| s >= 15), "features covered: {seen:?}");
}

/// The barrier's Newton matrix part is the positive part of its Hessian:
/// positive semi-definite, and it exceeds the Hessian by a positive
/// semi-definite matrix (the projection onto that cone).
#[test]
fn barrier_hessian_positive_part_is_the_projection() {
    use softring::terms::barrier::{Barrier, PairVector, positive_part};
    let barrier = Barrier {
        thickness: 6.5e-3,
        reach: 1.6e-3,
        stiffness: 250.0,
    };
    let (a, b) = (Vec2::new(0.0, 0.0), Vec2::new(0.03, 0.0));
    for (k, p) in [
        Vec2::new(0.012, 7.2e-3),
        Vec2::new(-4e-3, 5.8e-3),
        Vec2::new(0.031, -7.9e-3),
    ]
    .into_iter()
    .enumerate()
    {
        let (_, _, h) = barrier.derivatives(p, a, b).expect("within reach");
        let mut parts = [(0.0, PairVector::zeros()); 6];
        let count = positive_part(&h, &mut parts);
        assert!(count >= 1, "case {k}: no positive part");
        let mut projected = softring::terms::barrier::PairMatrix::zeros();
        for (lambda, v) in &parts[..count] {
            assert!(*lambda > 0.0);
            projected += *lambda * v * v.transpose();
        }
        let scale = h.abs().max();
        for (name, m) in [
            ("positive part", projected),
            ("positive part − Hessian", projected - h),
        ] {
            let smallest = nalgebra::SymmetricEigen::new(m).eigenvalues.min();
            assert!(
                smallest >= -1e-10 * scale,
                "case {k}: {name} has eigenvalue {smallest:e}"
            );
        }
    }
}

/// The separation of entangled rods (`terms::separation`): the signed
/// line distance's gradient and Hessian against central differences; the
/// penalty's `E'` and `E''` against differences of `E` in each of its
/// ranges (quadratic, saturated, fading, gone); and each node's frame
/// (δ and ∇δ at the step's start) against differences of the signed
/// distance to the edge it is taken on: the line's over the interior, an
/// end's in a corner's wedge (outside a convex corner, inside a reflex
/// one), equal where the two meet.
#[test]
fn separation_gradient_and_hessian_match_finite_differences() {
    use softring::terms::barrier::{Feature, closest_feature};
    use softring::terms::separation::{Separation, line_distance_derivatives};
    let mut rng = SmallRng::seed_from_u64(22);
    let separation = Separation {
        thickness: 6.5e-3,
        target: 8e-4,
        stiffness: 1100.0,
        viscosity: 1.8,
        fade: 0.03,
    };
    let at = |v: &DVector<f64>| [0, 1, 2].map(|k| Vec2::new(v[2 * k], v[2 * k + 1]));
    let h_step = 1e-7;
    for case in 0..40 {
        let a = Vec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
        let angle = rng.random_range(0.0..std::f64::consts::TAU);
        let e = Vec2::new(angle.cos(), angle.sin()) * rng.random_range(0.01..0.05);
        let b = a + e;
        let p = a + rng.random_range(-0.5..1.5) * e + Vec2::new(-e.y, e.x) * rng.random_range(-1.0..1.0);
        let x = flat(&[p, a, b]);
        let (s, g, h) = line_distance_derivatives(p, a, b);
        let signed = |v: &DVector<f64>| {
            let [p, a, b] = at(v);
            line_distance_derivatives(p, a, b)
        };
        let (mut g_fd, mut h_fd) = (DVector::zeros(6), DMatrix::zeros(6, 6));
        for k in 0..6 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h_step;
            xm[k] -= h_step;
            g_fd[k] = (signed(&xp).0 - signed(&xm).0) / (2.0 * h_step);
            let column = (signed(&xp).1 - signed(&xm).1) / (2.0 * h_step);
            h_fd.set_column(k, &DVector::from_column_slice(column.as_slice()));
        }
        let g = DVector::from_column_slice(g.as_slice());
        let h = DMatrix::from_column_slice(6, 6, h.as_slice());
        assert!(rel_err_vec(&g, &g_fd) < 1e-6, "case {case}: line gradient off");
        assert!(rel_err_mat(&h, &h_fd) < 1e-5, "case {case}: line Hessian off");
        // Positive on the right of a → b.
        let right = (p - a).perp(&e) > 0.0;
        assert_eq!(s > 0.0, right, "case {case}: the sign of s");
    }
    // E', E'' in every range of δ, and E continuous at each boundary.
    let (g, f) = (separation.target, separation.fade);
    for delta in [
        -1e-3,
        0.3 * g,
        0.9 * g,
        2.0 * g,
        0.7 * f,
        1.2 * f,
        1.9 * f,
        2.5 * f,
    ] {
        let (_, first, second) = separation.scalar(delta);
        let d = 1e-9;
        let (ep, em) = (separation.scalar(delta + d), separation.scalar(delta - d));
        assert!(
            (first - (ep.0 - em.0) / (2.0 * d)).abs() <= 1e-6 * (1.0 + first.abs()),
            "E' at δ = {delta}"
        );
        assert!(
            (second - (ep.1 - em.1) / (2.0 * d)).abs() <= 1e-5 * (1.0 + second.abs()),
            "E'' at δ = {delta}"
        );
    }
    for boundary in [0.0, g, f, 2.0 * f] {
        let (below, above) = (
            separation.scalar(boundary - 1e-12),
            separation.scalar(boundary + 1e-12),
        );
        assert!(
            (below.0 - above.0).abs() < 1e-9 && (below.1 - above.1).abs() < 1e-6,
            "E not C¹ at {boundary}"
        );
    }
    assert!(
        (separation.scalar(0.5 * f).1 - separation.stiffness * g).abs() < 1e-12,
        "the push saturates"
    );
    // Frames: δ = ξ + g − s_signed with ∇δ against differences of it.
    let square = [
        Vec2::new(0.0, 0.0),
        Vec2::new(0.04, 0.0),
        Vec2::new(0.04, 0.04),
        Vec2::new(0.0, 0.04),
    ];
    let mut seen = [0usize; 3];
    for case in 0..60 {
        // An anticlockwise square's edge 0 (a → b along +x; inside above),
        // and a node near it: inside over the interior, outside it, or in
        // a corner's wedge outside.
        let (a, b) = (square[0], square[1]);
        let p = match case % 3 {
            0 => Vec2::new(rng.random_range(0.005..0.035), rng.random_range(-0.01..0.01)),
            1 => Vec2::new(rng.random_range(-0.02..-0.001), rng.random_range(-0.02..-0.001)),
            _ => Vec2::new(rng.random_range(0.041..0.06), rng.random_range(-0.02..-0.001)),
        };
        let inside = p.y > 0.0 && p.x > 0.0 && p.x < 0.04;
        let feature = closest_feature(p, a, b);
        seen[match feature {
            Feature::A => 0,
            Feature::B => 1,
            Feature::Interior => 2,
        }] += 1;
        let depth_of = |p: Vec2, a: Vec2, b: Vec2| {
            let d = softring::terms::barrier::distance(p, a, b);
            separation.thickness + separation.target - if inside { -d } else { d }
        };
        let (depth, gradient) = separation.frame(p, a, b, 1.0, inside);
        assert!((depth - depth_of(p, a, b)).abs() < 1e-15, "case {case}: δ₀");
        let x = flat(&[p, a, b]);
        let mut g_fd = DVector::zeros(6);
        for k in 0..6 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h_step;
            xm[k] -= h_step;
            let ([pp, ap, bp], [pm, am, bm]) = (at(&xp), at(&xm));
            g_fd[k] = (depth_of(pp, ap, bp) - depth_of(pm, am, bm)) / (2.0 * h_step);
        }
        let g = flat(&gradient);
        assert!(rel_err_vec(&g, &g_fd) < 1e-6, "case {case} ({feature:?}): ∇δ off");
    }
    assert!(seen.iter().all(|&s| s >= 15), "features covered: {seen:?}");
}
