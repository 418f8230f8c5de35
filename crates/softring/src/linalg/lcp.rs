//! Lemke's complementary pivoting for a small dense linear
//! complementarity problem: find `z ≥ 0` with `w = M z + q ≥ 0` and
//! `zᵀ w = 0`. It solves every such problem with `M` positive
//! semidefinite that has a solution (barring cycling on a degenerate
//! one, which its bound on pivots stops), also when `M` is singular (a
//! body held by more contacts than it has degrees of freedom), where
//! projected Gauss–Seidel converges only slowly along the null space.

/// The tableau and basis of one solve, reused from solve to solve (no
/// allocation once grown).
#[derive(Debug, Default, Clone)]
pub struct Lemke {
    /// Row-major `n × (2n + 2)`: columns `w`, `z`, the artificial `z₀`,
    /// the right-hand side.
    tableau: Vec<f64>,
    /// Per row, the variable in the basis (`w_i` = i, `z_i` = n + i,
    /// `z₀` = 2n).
    basis: Vec<usize>,
}

impl Lemke {
    /// An empty solver.
    pub fn new() -> Lemke {
        Lemke::default()
    }

    /// Solves the problem for `m` (row-major `n × n`) and `q` into `z`;
    /// false if it finds no solution within `10 n + 10` pivots (a ray:
    /// none exists for a positive semidefinite `m`; or cycling on a
    /// degenerate problem), `z` then unspecified.
    pub fn solve(&mut self, m: &[f64], q: &[f64], z: &mut [f64]) -> bool {
        let n = q.len();
        debug_assert!(m.len() == n * n && z.len() == n);
        z.fill(0.0);
        let Some(start) = (0..n)
            .filter(|&i| q[i] < 0.0)
            .min_by(|&a, &b| q[a].total_cmp(&q[b]))
        else {
            return true;
        };
        let width = 2 * n + 2;
        let (artificial, rhs) = (2 * n, 2 * n + 1);
        self.tableau.clear();
        self.tableau.resize(n * width, 0.0);
        self.basis.clear();
        let scale = m.iter().fold(1.0_f64, |s, v| s.max(v.abs()));
        for i in 0..n {
            let row = &mut self.tableau[i * width..(i + 1) * width];
            row[i] = 1.0;
            for j in 0..n {
                row[n + j] = -m[i * n + j];
            }
            row[artificial] = -1.0;
            row[rhs] = q[i];
            self.basis.push(i);
        }
        let tiny = 1e-12 * scale;
        let (mut row, mut entering) = (start, artificial);
        for _ in 0..10 * n + 10 {
            self.pivot(row, entering, width);
            let left = std::mem::replace(&mut self.basis[row], entering);
            if left == artificial {
                break;
            }
            // The complement of the variable that left enters.
            entering = if left < n { left + n } else { left - n };
            // The ratio test; ties go to z₀ (which ends the solve), then
            // to the lowest row.
            let mut best: Option<(usize, f64)> = None;
            for i in 0..n {
                let a = self.tableau[i * width + entering];
                if a > tiny {
                    let ratio = self.tableau[i * width + rhs] / a;
                    let better = match best {
                        None => true,
                        Some((b, r)) => {
                            ratio < r - 1e-14 * r.abs().max(1e-300)
                                || (ratio <= r && self.basis[i] == artificial && self.basis[b] != artificial)
                        }
                    };
                    if better {
                        best = Some((i, ratio));
                    }
                }
            }
            let Some((r, _)) = best else {
                return false;
            };
            row = r;
        }
        if self.basis.contains(&artificial) {
            return false;
        }
        for (i, &b) in self.basis.iter().enumerate() {
            if (n..2 * n).contains(&b) {
                z[b - n] = self.tableau[i * width + rhs].max(0.0);
            }
        }
        true
    }

    /// Gauss–Jordan pivot on `(row, col)`.
    fn pivot(&mut self, row: usize, col: usize, width: usize) {
        let n = self.basis.len();
        let p = self.tableau[row * width + col];
        for k in 0..width {
            self.tableau[row * width + k] /= p;
        }
        for i in 0..n {
            if i == row {
                continue;
            }
            let f = self.tableau[i * width + col];
            if f != 0.0 {
                for k in 0..width {
                    self.tableau[i * width + k] -= f * self.tableau[row * width + k];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `w = M z + q`, and the worst violation of `z ≥ 0`, `w ≥ 0`,
    /// `z w = 0` relative to the problem's size.
    fn violation(m: &[f64], q: &[f64], z: &[f64]) -> f64 {
        let n = q.len();
        let size = q.iter().fold(1e-300_f64, |s, v| s.max(v.abs()));
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let w = q[i] + (0..n).map(|j| m[i * n + j] * z[j]).sum::<f64>();
            worst = worst.max(-z[i]).max(-w / size).max((z[i] * w).abs() / size);
        }
        worst
    }

    /// Four contacts on a body of three degrees of freedom (a box in a
    /// corner, two on the ground and two on the wall): `M = A W Aᵀ` of
    /// rank 3, solved to rounding, also where projected Gauss–Seidel is
    /// far off after 64 sweeps.
    #[test]
    fn a_box_held_in_a_corner_by_four_contacts_is_solved_exactly() {
        let rows = [
            [0.0, -1.0, 0.1],
            [0.0, -1.0, -0.1],
            [1.0, 0.0, 0.1],
            [1.0, 0.0, -0.1],
        ];
        let inverse = [0.02, 0.02, 3.0];
        let mut m = vec![0.0; 16];
        for i in 0..4 {
            for j in 0..4 {
                m[i * 4 + j] = (0..3).map(|k| rows[i][k] * inverse[k] * rows[j][k]).sum();
            }
        }
        // Gravity and a push into the wall, slightly different at each
        // corner (the box is tilted).
        let q = [-0.153, -0.1531, -0.02, -0.0201];
        let mut z = [0.0; 4];
        assert!(Lemke::new().solve(&m, &q, &mut z));
        let exact = violation(&m, &q, &z);
        assert!(exact < 1e-12, "violation {exact:e}");
        // (λ + t (1, −1, −1, 1) is as good: M's null space.) The box is
        // pushed into the corner, so its contacts press.
        assert!(z.iter().sum::<f64>() > 0.0);
        // Projected Gauss–Seidel's 64 sweeps (the bodies' limits' before)
        // converge slowly along the spread of M's eigenvalues: here the
        // box turns 100× more easily than it moves.
        let slow = [0.001, 0.001, 10.0];
        let mut m = vec![0.0; 16];
        for i in 0..4 {
            for j in 0..4 {
                m[i * 4 + j] = (0..3).map(|k| rows[i][k] * slow[k] * rows[j][k]).sum();
            }
        }
        let mut z = [0.0; 4];
        assert!(Lemke::new().solve(&m, &q, &mut z));
        let exact = violation(&m, &q, &z);
        let mut pgs = [0.0; 4];
        for _ in 0..64 {
            for i in 0..4 {
                let w = q[i] + (0..4).map(|j| m[i * 4 + j] * pgs[j]).sum::<f64>();
                pgs[i] = (pgs[i] - w / m[i * 4 + i]).max(0.0);
            }
        }
        let sweeps = violation(&m, &q, &pgs);
        println!("Lemke {exact:e}, PGS {sweeps:e}");
        assert!(exact < 1e-11 && sweeps > 1e-6, "Lemke {exact:e}, PGS {sweeps:e}");
        // A contact nothing can open (M = 0, q < 0) has no solution.
        assert!(!Lemke::new().solve(&[0.0], &[-1.0], &mut [0.0]));
    }

    /// Random positive definite problems of up to 40 contacts, some
    /// pressing and some separating: complementarity to rounding, and
    /// `q ≥ 0` (every contact separating) gives zero.
    #[test]
    fn random_positive_definite_problems_are_solved_to_rounding() {
        let mut seed = 7_u64;
        let mut next = || crate::math::noise(&mut seed);
        let mut lemke = Lemke::new();
        for n in [1, 2, 5, 13, 40] {
            let a: Vec<f64> = (0..n * n).map(|_| next()).collect();
            let mut m = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    m[i * n + j] = (0..n).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>();
                }
                m[i * n + i] += 0.1;
            }
            let q: Vec<f64> = (0..n).map(|_| next()).collect();
            let mut z = vec![0.0; n];
            assert!(lemke.solve(&m, &q, &mut z), "n = {n}");
            let v = violation(&m, &q, &z);
            assert!(v < 1e-9, "n = {n}: violation {v:e}");
            if q.iter().any(|&x| x < 0.0) {
                assert!(z.iter().any(|&x| x > 0.0), "n = {n}: some contact pushes");
            }
            let positive: Vec<f64> = q.iter().map(|x| x.abs()).collect();
            assert!(lemke.solve(&m, &positive, &mut z) && z.iter().all(|&x| x == 0.0));
        }
    }
}
