//! The sparse-part solvers and the Woodbury correction against a dense
//! solve, on random non-symmetric block-banded matrices that need pivoting.

use nalgebra::{DMatrix, DVector};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use softring::Mat2;
use softring::linalg::banded::BandedLu;
use softring::linalg::dense::DenseLu;
use softring::linalg::sparse::FaerSparseLu;
use softring::linalg::woodbury::Woodbury;
use softring::linalg::{BlockBand, SparseSolver};

fn random_band(rng: &mut SmallRng, nodes: usize, closed: bool) -> BlockBand {
    random_band_with_diagonal(rng, nodes, closed, 0.05)
}

/// Diagonal blocks scaled by `diag` (small: row interchanges needed).
fn random_band_with_diagonal(rng: &mut SmallRng, nodes: usize, closed: bool, diag: f64) -> BlockBand {
    let mut band = BlockBand::new(nodes, closed);
    for i in 0..nodes {
        for d in -2isize..=2 {
            if band.column(i, d).is_some() {
                // Small diagonal blocks force row interchanges.
                let s = if d == 0 { diag } else { 1.0 };
                band.add(i, d, s * Mat2::from_fn(|_, _| rng.random_range(-1.0..1.0)));
            }
        }
    }
    band
}

fn check(solver: &mut dyn SparseSolver, band: &BlockBand, rng: &mut SmallRng, name: &str) {
    let n = 2 * band.nodes();
    let dense = band.to_dense();
    solver.factor(band).unwrap();
    let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut x = b.clone();
    solver.solve_in_place(&mut x);
    let r = &dense * DVector::from_column_slice(&x) - DVector::from_column_slice(&b);
    let rel = r.amax() / (dense.amax() * DVector::from_column_slice(&x).amax());
    assert!(
        rel < 1e-12,
        "{name}, N = {}: relative residual {rel:e}",
        band.nodes()
    );
}

#[test]
fn sparse_solvers_match_the_dense_product() {
    let mut rng = SmallRng::seed_from_u64(7);
    for nodes in [3, 4, 5, 6, 7, 16, 33, 100] {
        for closed in [true, false] {
            let band = random_band(&mut rng, nodes, closed);
            check(&mut BandedLu::new(nodes, closed), &band, &mut rng, "banded");
            check(&mut FaerSparseLu::new(&band), &band, &mut rng, "faer");
            check(&mut DenseLu::new(nodes), &band, &mut rng, "dense");
        }
    }
}

#[test]
fn banded_lu_keeps_heavy_diagonals_and_pivots_light_ones() {
    let mut rng = SmallRng::seed_from_u64(9);
    for closed in [true, false] {
        let mut heavy = random_band_with_diagonal(&mut rng, 50, closed, 1.0);
        for i in 0..50 {
            heavy.add(i, 0, 10.0 * Mat2::identity());
        }
        let mut lu = BandedLu::new(50, closed);
        check(&mut lu, &heavy, &mut rng, "banded, heavy diagonal");
        assert!(
            !lu.pivoted(),
            "a diagonally dominant matrix needs no interchanges"
        );
        let light = random_band(&mut rng, 50, closed);
        check(&mut lu, &light, &mut rng, "banded, light diagonal");
        assert!(lu.pivoted(), "small diagonal pivots must be swapped");
    }
}

/// A symmetric block band: B + Bᵀ of a random band, plus `shift` on the
/// diagonal.
fn symmetric_band(rng: &mut SmallRng, nodes: usize, closed: bool, shift: f64) -> BlockBand {
    let raw = random_band_with_diagonal(rng, nodes, closed, 1.0);
    let mut band = BlockBand::new(nodes, closed);
    for i in 0..nodes {
        for d in -2isize..=2 {
            if let Some(j) = band.column(i, d) {
                // Slot (j, −d) holds the block of row j, column i.
                let mirrored = raw.get(j, -d).transpose();
                band.add(i, d, raw.get(i, d) + mirrored);
            }
        }
        band.add(i, 0, shift * Mat2::identity());
    }
    band
}

#[test]
fn banded_ldlt_factors_positive_definite_matrices_and_falls_back_otherwise() {
    let mut rng = SmallRng::seed_from_u64(10);
    for (nodes, closed) in [(5, true), (6, true), (40, true), (41, true), (30, false)] {
        let n = 2 * nodes;
        for (shift, positive_definite) in [(30.0, true), (0.0, false)] {
            let band = symmetric_band(&mut rng, nodes, closed, shift);
            let dense = band.to_dense();
            assert!((&dense - dense.transpose()).amax() < 1e-12);
            let mut lu = BandedLu::new(nodes, closed);
            lu.factor_symmetric(&band).unwrap();
            assert_eq!(lu.was_ldlt(), positive_definite, "N = {nodes}, shift {shift}");
            let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut x = b.clone();
            lu.solve_in_place(&mut x);
            let r = &dense * DVector::from_column_slice(&x) - DVector::from_column_slice(&b);
            assert!(
                r.amax() < 1e-10 * dense.amax() * DVector::from_column_slice(&x).amax(),
                "N = {nodes}: residual {r}"
            );
            // The portable path (where the CPU has AVX2 + FMA, the factors
            // above came from the four-lane kernel) gives the same solution
            // to rounding, and the same decision.
            let mut portable = BandedLu::new(nodes, closed).without_simd();
            portable.factor_symmetric(&band).unwrap();
            assert_eq!(portable.was_ldlt(), positive_definite);
            let mut z = b.clone();
            portable.solve_in_place(&mut z);
            let xmax = x.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let diff = z.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(diff < 1e-12 * xmax, "N = {nodes}: portable vs SIMD {diff:e}");
            // Two right-hand sides at once (the Newton update with an
            // ideal gas), on both paths.
            for solver in [&mut lu, &mut portable] {
                let (mut y, mut more) = (b.clone(), vec![b.iter().map(|v| -3.0 * v).collect::<Vec<f64>>()]);
                solver.solve_many_in_place(&mut y, &mut more);
                let diff = (0..n)
                    .map(|i| (y[i] - x[i]).abs().max((more[0][i] + 3.0 * x[i]).abs() / 3.0))
                    .fold(0.0, f64::max);
                assert!(diff < 1e-12 * xmax, "N = {nodes}: two right-hand sides {diff:e}");
            }
            // The fused multi-right-hand-side solve agrees.
            let mut y = b.clone();
            let mut more = vec![b.clone(), b.iter().map(|v| 2.0 * v).collect::<Vec<f64>>()];
            lu.solve_many_in_place(&mut y, &mut more);
            for (k, v) in std::iter::once(&y).chain(&more).enumerate() {
                let scale = if k == 2 { 2.0 } else { 1.0 };
                let diff = v
                    .iter()
                    .zip(&x)
                    .map(|(a, b)| (a - scale * b).abs())
                    .fold(0.0, f64::max);
                assert!(
                    diff < 1e-10 * x.iter().map(|v| v.abs()).fold(0.0, f64::max),
                    "fused solve {k}: {diff:e}"
                );
            }
        }
    }
    // The general variant never takes the symmetric path.
    let band = symmetric_band(&mut rng, 20, true, 30.0);
    let mut general = BandedLu::general(20, true);
    general.factor_symmetric(&band).unwrap();
    assert!(!general.was_ldlt());
}

#[test]
fn banded_reordering_keeps_the_ring_band_narrow() {
    assert_eq!(BandedLu::new(1000, true).bandwidth(), (9, 9));
    assert_eq!(BandedLu::new(1000, false).bandwidth(), (5, 5));
}

#[test]
fn woodbury_matches_the_dense_low_rank_solve() {
    let mut rng = SmallRng::seed_from_u64(8);
    // Up to MAX_RANK in one fused solve; contact pairs add more, solved in
    // batches (11 = 4 + 5 + 2).
    for rank in (0..=5).chain([11]) {
        let nodes = 20;
        let n = 2 * nodes;
        let band = random_band(&mut rng, nodes, true);
        let left: Vec<Vec<f64>> = (0..rank)
            .map(|_| (0..n).map(|_| rng.random_range(-0.3..0.3)).collect())
            .collect();
        let right: Vec<Vec<f64>> = (0..rank)
            .map(|_| (0..n).map(|_| rng.random_range(-0.3..0.3)).collect())
            .collect();
        let mut full: DMatrix<f64> = band.to_dense();
        for (l, r) in left.iter().zip(&right) {
            full += DVector::from_column_slice(l) * DVector::from_column_slice(r).transpose();
        }
        let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let expected = full.clone().lu().solve(&DVector::from_column_slice(&b)).unwrap();
        let mut solver = BandedLu::new(nodes, true);
        solver.factor(&band).unwrap();
        let mut x = b.clone();
        let mut r = softring::linalg::LowRank::new(nodes);
        for v in &right {
            r.push(1.0).copy_from_slice(v);
        }
        let mut woodbury = Woodbury::new(n);
        woodbury.solve(&mut solver, &left, &r, &mut x).unwrap();
        let err = (DVector::from_column_slice(&x) - &expected).amax() / expected.amax();
        assert!(err < 1e-10, "rank {rank}: relative error {err:e}");
        // A second right-hand side against the kept Z and capacitance.
        let b2: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let expected = full.lu().solve(&DVector::from_column_slice(&b2)).unwrap();
        let mut x = b2;
        woodbury.solve_again(&mut solver, &r, &mut x).unwrap();
        let err = (DVector::from_column_slice(&x) - &expected).amax() / expected.amax();
        assert!(err < 1e-10, "rank {rank}, solved again: relative error {err:e}");
    }
}

/// The block LDLᵀ on a real Newton matrix `M − dt² ∂F/∂x` of a fine ring:
/// stiff (the stretch stiffness exceeds the node mass 10⁴-fold) and
/// nearly singular along the rigid motions. Rounding makes the updated
/// pivot blocks slightly unsymmetric; if the factorisation used both halves
/// of them, that asymmetry would grow along the band until a pivot turned
/// negative (it did at N = 512) and the solver fell back to LU.
#[test]
fn block_ldlt_stays_on_the_symmetric_path_for_stiff_ring_matrices() {
    use softring::{Environment, Material, Pressure, Rod, RodState, Vec2};
    for nodes in [64, 512] {
        let rod = Rod::circle(Vec2::new(0.3, 1.0), 0.15, nodes, Material::SEED)
            .unwrap()
            .with_pressure(Pressure::IdealGas(10.0))
            .unwrap();
        let state = RodState::at_rest(&rod);
        let x: Vec<Vec2> = state
            .positions
            .iter()
            .map(|p| Vec2::new(0.3 + 1.01 * (p.x - 0.3), 1.0 + 1.03 * (p.y - 1.0)))
            .collect();
        let v = vec![Vec2::zeros(); nodes];
        let mut forces = vec![Vec2::zeros(); nodes];
        let mut band = BlockBand::new(nodes, true);
        let mut low_rank = softring::linalg::LowRank::new(nodes);
        let dt = 5e-3;
        softring::rod_newton::evaluate_forces(
            &rod,
            &state,
            &Environment::default(),
            &x,
            &v,
            &mut forces,
            None,
            Some((&mut band, &mut low_rank, dt * dt, dt)),
        )
        .unwrap();
        for i in 0..nodes {
            for (slot, block) in band.row_mut(i).iter_mut().enumerate() {
                *block = -*block;
                if slot == softring::linalg::HALF_BAND {
                    *block += rod.masses()[i] * Mat2::identity();
                }
            }
        }
        let dense = band.to_dense();
        // Stretched everywhere, so positive definite, but barely: the rigid
        // motions only have the mass.
        let eigen = dense.clone().symmetric_eigen().eigenvalues;
        assert!(
            eigen.min() > 0.0 && eigen.max() / eigen.min() > 1e3,
            "N = {nodes}: {} .. {}",
            eigen.min(),
            eigen.max()
        );
        let mut solver = BandedLu::new(nodes, true);
        solver.factor_symmetric(&band).unwrap();
        assert!(solver.was_ldlt(), "N = {nodes}: fell back to LU");
        let mut rng = SmallRng::seed_from_u64(11);
        let b: Vec<f64> = (0..2 * nodes).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut sol = b.clone();
        solver.solve_in_place(&mut sol);
        let xs = DVector::from_column_slice(&sol);
        let r = &dense * &xs - DVector::from_column_slice(&b);
        let rel = r.amax() / (dense.amax() * xs.amax());
        assert!(rel < 1e-12, "N = {nodes}: relative residual {rel:e}");
    }
}
