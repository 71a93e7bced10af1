//! The Cholesky factor of a small symmetric positive-definite matrix, kept for repeated
//! solves (the mass matrix: forward dynamics, and M⁻¹ Jᵀ in a controller).
//!
//! For a 7 × 7 matrix a solve is a chain of dependent steps, so its time is latency, not
//! arithmetic: the factor stores L row by row (each row and each column step of the two
//! substitutions reads contiguous memory) and the reciprocals of its diagonal, so that the
//! substitutions multiply where they would divide (a division's latency is several
//! multiplications'). [`CholeskyFactor::solve_columns`] runs several right-hand sides
//! through one pass, so their chains overlap.

use nalgebra::DMatrix;

/// L with M = L Lᵀ, for solves with M; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct CholeskyFactor {
    n: usize,
    /// The lower triangle row by row: row i (i + 1 entries, the diagonal last) starts at
    /// i (i + 1) / 2.
    lower: Vec<f64>,
    /// 1 / L[i][i].
    inverse_diagonal: Vec<f64>,
}

#[inline]
fn row_start(i: usize) -> usize {
    i * (i + 1) / 2
}

impl CholeskyFactor {
    /// A factor for n × n matrices (of the identity until [`CholeskyFactor::factor`]).
    pub fn new(n: usize) -> Self {
        let mut factor = Self { n, lower: vec![0.0; row_start(n)], inverse_diagonal: vec![1.0; n] };
        for i in 0..n {
            factor.lower[row_start(i) + i] = 1.0;
        }
        factor
    }

    /// The matrix size n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// L[i][j] for j ≤ i.
    pub fn lower(&self, i: usize, j: usize) -> f64 {
        assert!(j <= i && i < self.n, "({i}, {j}) is not in the lower triangle of {}", self.n);
        self.lower[row_start(i) + j]
    }

    /// Factors `a` (n × n; only its lower triangle is read). On a pivot that is not positive
    /// (or not finite) returns its index, and the factor is not usable until the next
    /// successful call.
    pub fn factor(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        let n = self.n;
        assert!(a.nrows() == n && a.ncols() == n, "a {}×{} matrix for a factor of {n}", a.nrows(), a.ncols());
        for i in 0..n {
            let (done, rest) = self.lower.split_at_mut(row_start(i));
            let row_i = &mut rest[..=i];
            for j in 0..i {
                let row_j = &done[row_start(j)..row_start(j) + j];
                let dot: f64 = row_i[..j].iter().zip(row_j).map(|(x, y)| x * y).sum();
                row_i[j] = (a[(i, j)] - dot) * self.inverse_diagonal[j];
            }
            let pivot = a[(i, i)] - row_i[..i].iter().map(|x| x * x).sum::<f64>();
            if !(pivot > 0.0 && pivot.is_finite()) {
                return Err(i);
            }
            let d = pivot.sqrt();
            row_i[i] = d;
            self.inverse_diagonal[i] = 1.0 / d;
        }
        Ok(())
    }

    /// Solves M x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        assert_eq!(b.len(), n, "a right-hand side of {} for a factor of {n}", b.len());
        // L y = b, row by row.
        for i in 0..n {
            let row = &self.lower[row_start(i)..row_start(i) + i];
            let dot: f64 = row.iter().zip(&b[..i]).map(|(l, y)| l * y).sum();
            b[i] = (b[i] - dot) * self.inverse_diagonal[i];
        }
        // Lᵀ x = y, column by column of Lᵀ (row i of L): each x[i] found is taken out of the
        // rows above at once.
        for i in (0..n).rev() {
            let x = b[i] * self.inverse_diagonal[i];
            b[i] = x;
            let row = &self.lower[row_start(i)..row_start(i) + i];
            for (above, l) in b[..i].iter_mut().zip(row) {
                *above -= l * x;
            }
        }
    }

    /// Solves M X = B in place for K right-hand sides at once: `b[i][c]` is row i of
    /// column c.
    pub fn solve_columns<const K: usize>(&self, b: &mut [[f64; K]]) {
        let n = self.n;
        assert_eq!(b.len(), n, "{} rows of right-hand sides for a factor of {n}", b.len());
        for i in 0..n {
            let row = &self.lower[row_start(i)..row_start(i) + i];
            let (solved, rest) = b.split_at_mut(i);
            let current = &mut rest[0];
            for (l, y) in row.iter().zip(solved.iter()) {
                for c in 0..K {
                    current[c] -= l * y[c];
                }
            }
            let r = self.inverse_diagonal[i];
            for value in current.iter_mut() {
                *value *= r;
            }
        }
        for i in (0..n).rev() {
            let r = self.inverse_diagonal[i];
            let (above, rest) = b.split_at_mut(i);
            let current = &mut rest[0];
            for value in current.iter_mut() {
                *value *= r;
            }
            let row = &self.lower[row_start(i)..row_start(i) + i];
            for (target, l) in above.iter_mut().zip(row) {
                for c in 0..K {
                    target[c] -= l * current[c];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// A well-conditioned symmetric positive-definite matrix of size n.
    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * n + j) as f64 * 0.37).sin());
        &b * b.transpose() + DMatrix::identity(n, n) * 0.5
    }

    #[test]
    fn the_factor_reproduces_the_matrix_and_solves_it() {
        for n in [1, 2, 7, 12] {
            let a = spd(n);
            let mut factor = CholeskyFactor::new(n);
            factor.factor(&a).unwrap();
            let l = DMatrix::from_fn(n, n, |i, j| if j <= i { factor.lower(i, j) } else { 0.0 });
            assert!((&l * l.transpose() - &a).abs().max() < 1e-12, "n = {n}");
            let reference = a.clone().cholesky().unwrap();
            let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
            let expected = reference.solve(&DVector::from_column_slice(&rhs));
            let mut x = rhs.clone();
            factor.solve(&mut x);
            for i in 0..n {
                assert!((x[i] - expected[i]).abs() < 1e-12, "n = {n}, row {i}: {} vs {}", x[i], expected[i]);
            }
            // Several columns at once agree with one at a time.
            let mut columns: Vec<[f64; 3]> =
                (0..n).map(|i| [rhs[i], (i as f64).sin(), 1.0 + i as f64]).collect();
            factor.solve_columns(&mut columns);
            for c in 0..3 {
                let mut single: Vec<f64> =
                    (0..n).map(|i| [rhs[i], (i as f64).sin(), 1.0 + i as f64][c]).collect();
                factor.solve(&mut single);
                for i in 0..n {
                    assert!((columns[i][c] - single[i]).abs() < 1e-13, "n = {n}, column {c}, row {i}");
                }
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_names_its_pivot() {
        let mut a = spd(5);
        a[(3, 3)] = -1.0;
        assert_eq!(CholeskyFactor::new(5).factor(&a), Err(3));
        a[(3, 3)] = f64::NAN;
        assert_eq!(CholeskyFactor::new(5).factor(&a), Err(3));
        // A semidefinite matrix (rank 1) fails at its second pivot.
        let v = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let rank_one = &v * v.transpose();
        assert!(CholeskyFactor::new(3).factor(&rank_one).is_err());
    }
}
