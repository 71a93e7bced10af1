//! The square-root-free Cholesky factorisation M = L D Lᵀ (L unit lower triangular, D
//! diagonal) of a small symmetric positive-definite matrix, kept for repeated solves (the
//! mass matrix: forward dynamics, and M⁻¹ Jᵀ in a controller).
//!
//! For a 7 × 7 matrix factoring and solving are chains of dependent steps, so their time is
//! latency, not arithmetic. The factor stores L row by row (each row, and each column step
//! of the back substitution, reads contiguous memory) and the reciprocals of D: no square
//! root at all, one division per pivot, and multiplications in the solves where L Lᵀ would
//! divide (a division's or a square root's latency is several multiplications').
//! [`LdltFactor::solve_columns`] runs several right-hand sides through one pass, so that
//! their chains overlap. M is positive definite exactly when every pivot D(i) is positive.

use nalgebra::DMatrix;

/// L and D with M = L D Lᵀ, for solves with M; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct LdltFactor {
    n: usize,
    /// The strictly lower triangle of L row by row (its unit diagonal is implicit): row i
    /// (i entries) starts at i (i − 1) / 2.
    lower: Vec<f64>,
    /// D(i).
    diagonal: Vec<f64>,
    /// 1 / D(i).
    inverse_diagonal: Vec<f64>,
}

#[inline]
fn row_start(i: usize) -> usize {
    i * i.saturating_sub(1) / 2
}

impl LdltFactor {
    /// A factor for n × n matrices (of the identity until [`LdltFactor::factor`]).
    pub fn new(n: usize) -> Self {
        Self { n, lower: vec![0.0; row_start(n)], diagonal: vec![1.0; n], inverse_diagonal: vec![1.0; n] }
    }

    /// The matrix size n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// L(i, j) for j ≤ i (1 on the diagonal).
    pub fn lower(&self, i: usize, j: usize) -> f64 {
        assert!(j <= i && i < self.n, "({i}, {j}) is not in the lower triangle of {}", self.n);
        if i == j { 1.0 } else { self.lower[row_start(i) + j] }
    }

    /// D(i).
    pub fn pivot(&self, i: usize) -> f64 {
        self.diagonal[i]
    }

    /// Factors `a` (n × n; only its lower triangle is read). On a pivot that is not positive
    /// (or not finite) returns its index, and the factor is not usable until the next
    /// successful call.
    pub fn factor(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        let n = self.n;
        assert!(a.nrows() == n && a.ncols() == n, "a {}×{} matrix for a factor of {n}", a.nrows(), a.ncols());
        // The arms' sizes with every loop bound a constant (unrolled, in registers).
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.factor_avx2(a) };
        }
        self.factor_sized(a)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn factor_avx2(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        self.factor_sized(a)
    }

    #[inline(always)]
    pub(crate) fn factor_sized(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        match self.n {
            6 => self.factor_fixed::<6>(a),
            7 => self.factor_fixed::<7>(a),
            _ => self.factor_any(a),
        }
    }

    #[inline(always)]
    fn factor_fixed<const N: usize>(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        // Column-major entries with the size known: no per-entry index checks.
        let a = a.as_slice();
        assert_eq!(a.len(), N * N, "an N × N matrix");
        let mut l = [[0.0; N]; N];
        let mut inverse = [0.0; N];
        for i in 0..N {
            let mut w = [0.0; N];
            for j in 0..i {
                let mut v = a[j * N + i];
                for k in 0..j {
                    v -= w[k] * l[j][k];
                }
                w[j] = v;
                l[i][j] = v * inverse[j];
            }
            let mut pivot = a[i * N + i];
            for k in 0..i {
                pivot -= w[k] * l[i][k];
            }
            if !(pivot > 0.0 && pivot.is_finite()) {
                return Err(i);
            }
            self.diagonal[i] = pivot;
            inverse[i] = 1.0 / pivot;
        }
        self.inverse_diagonal.copy_from_slice(&inverse);
        for (i, row) in l.iter().enumerate().skip(1) {
            self.lower[row_start(i)..row_start(i) + i].copy_from_slice(&row[..i]);
        }
        Ok(())
    }

    fn factor_any(&mut self, a: &DMatrix<f64>) -> Result<(), usize> {
        let n = self.n;
        // Row i of L D (w(j) = L(i, j) D(j)) as it is found.
        let mut w = [0.0; 16];
        let mut w_heap = Vec::new();
        let w: &mut [f64] = if n <= w.len() {
            &mut w[..n]
        } else {
            w_heap.resize(n, 0.0);
            &mut w_heap
        };
        for i in 0..n {
            let (done, rest) = self.lower.split_at_mut(row_start(i));
            let row_i = &mut rest[..i];
            for j in 0..i {
                let row_j = &done[row_start(j)..row_start(j) + j];
                let dot: f64 = w[..j].iter().zip(row_j).map(|(x, y)| x * y).sum();
                w[j] = a[(i, j)] - dot;
                row_i[j] = w[j] * self.inverse_diagonal[j];
            }
            let pivot = a[(i, i)] - w[..i].iter().zip(row_i.iter()).map(|(x, y)| x * y).sum::<f64>();
            if !(pivot > 0.0 && pivot.is_finite()) {
                return Err(i);
            }
            self.diagonal[i] = pivot;
            self.inverse_diagonal[i] = 1.0 / pivot;
        }
        Ok(())
    }

    /// Solves M x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        assert_eq!(b.len(), n, "a right-hand side of {} for a factor of {n}", b.len());
        // L y = b, row by row.
        for i in 1..n {
            let row = &self.lower[row_start(i)..row_start(i) + i];
            let dot: f64 = row.iter().zip(&b[..i]).map(|(l, y)| l * y).sum();
            b[i] -= dot;
        }
        // D z = y, then Lᵀ x = z column by column of Lᵀ (row i of L): each x[i] found is
        // taken out of the rows above at once.
        for (value, r) in b.iter_mut().zip(&self.inverse_diagonal) {
            *value *= r;
        }
        for i in (1..n).rev() {
            let x = b[i];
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
        for i in 1..n {
            let row = &self.lower[row_start(i)..row_start(i) + i];
            let (solved, rest) = b.split_at_mut(i);
            let current = &mut rest[0];
            for (l, y) in row.iter().zip(solved.iter()) {
                for c in 0..K {
                    current[c] -= l * y[c];
                }
            }
        }
        for (values, r) in b.iter_mut().zip(&self.inverse_diagonal) {
            for value in values.iter_mut() {
                *value *= r;
            }
        }
        for i in (1..n).rev() {
            let (above, rest) = b.split_at_mut(i);
            let current = &rest[0];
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
        for n in [1, 2, 6, 7, 12, 20] {
            let a = spd(n);
            let mut factor = LdltFactor::new(n);
            factor.factor(&a).unwrap();
            let l = DMatrix::from_fn(n, n, |i, j| if j <= i { factor.lower(i, j) } else { 0.0 });
            let d = DMatrix::from_fn(n, n, |i, j| if i == j { factor.pivot(i) } else { 0.0 });
            assert!((&l * d * l.transpose() - &a).abs().max() < 1e-12, "n = {n}");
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
        assert_eq!(LdltFactor::new(5).factor(&a), Err(3));
        a[(3, 3)] = f64::NAN;
        assert_eq!(LdltFactor::new(5).factor(&a), Err(3));
        // A semidefinite matrix (rank 1) fails at its second pivot.
        let v = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let rank_one = &v * v.transpose();
        assert_eq!(LdltFactor::new(3).factor(&rank_one), Err(1));
    }
}
