//! Joint limits as bounds on the joint accelerations, and the prioritised solution of the
//! hand task within them (saturation in the null space, Flacco, De Luca and Khatib 2012).
//!
//! Each period the controller asks for joint accelerations q̈ that meet, in this order: the
//! hand position's task acceleration, the hand orientation's, and in what freedom is left
//! the null-space acceleration q̈₀ = M⁻¹ τ₀ (posture and repulsion). Each level is solved in
//! the dynamically consistent null space of the ones before (Khatib 1987; the recursive
//! form of Siciliano and Slotine 1991), so that without limits the result is the
//! operational-space law q̈ = J̄ a + (I − J̄ J) q̈₀, J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹, whose torque
//! M q̈ + h is the paper's eq. 14 with the consistent projector. A joint whose acceleration
//! would leave its bounds is held at the bound and removed from the problem, and the others
//! take over (at most one joint per pass, at most n passes). When too few joints remain
//! for everything, the orientation gives before the position does. The controller shifts
//! the bounds by the difference between the last period's commanded acceleration and the
//! one the arm took (`limit_feedback`), so that they bound what the arm will do.

use humotion_model::LdltFactor;
use humotion_model::nalgebra::{DMatrix, Matrix3, Matrix6xX, Vector3, Vector6};

/// Bounds on the joint accelerations (rad/s²) that keep joint positions within
/// `[lower + margin, upper − margin]`: over the horizon `horizon` (s) a joint may not run
/// past the limit at constant acceleration, nor move so fast that `max_deceleration`
/// cannot stop it there. A joint already outside (or too fast) gets the acceleration that
/// brings it back, in both bounds.
pub(crate) fn acceleration_bounds(
    q: f64,
    qd: f64,
    (lower, upper): (f64, f64),
    margin: f64,
    horizon: f64,
    max_deceleration: f64,
) -> (f64, f64) {
    let (lo, hi) = (lower + margin, upper - margin);
    if lo > hi {
        // A range narrower than the margins: hold the middle.
        let middle = 0.5 * (lower + upper);
        let a = 2.0 * (middle - q - qd * horizon) / (horizon * horizon);
        return (a, a);
    }
    let t2 = horizon * horizon;
    // Position after the horizon within the limits: q + q̇ T + ½ q̈ T² ∈ [lo, hi].
    let mut upper_bound = 2.0 * (hi - q - qd * horizon) / t2;
    let mut lower_bound = 2.0 * (lo - q - qd * horizon) / t2;
    // Velocity after the horizon small enough to stop, braking at `max_deceleration`, in the
    // room that is left then.
    let braking = |room: f64| (2.0 * max_deceleration * room.max(0.0)).sqrt();
    let ahead = q + qd * horizon;
    upper_bound = upper_bound.min((braking(hi - ahead) - qd) / horizon);
    lower_bound = lower_bound.max((-braking(ahead - lo) - qd) / horizon);
    if lower_bound > upper_bound {
        // Outside the range or too fast to stop: the acceleration that heads back inside.
        let toward = if q > hi || (q >= lo && qd > 0.0) { upper_bound } else { lower_bound };
        return (toward, toward);
    }
    (lower_bound, upper_bound)
}

/// The smallest and largest eigenvalue of a symmetric 3 × 3 matrix, in closed form (the
/// trigonometric solution of the characteristic cubic, Smith 1961): a few dozen operations
/// where an iterative decomposition takes hundreds of nanoseconds. Where two eigenvalues
/// nearly coincide the arccosine loses half the digits: the absolute error is then up to
/// about 1e-8 times the largest eigenvalue (machine epsilon times it otherwise), five orders
/// below the variable damping's threshold of a thousandth of the largest.
pub(crate) fn symmetric_eigenvalue_range(a: &Matrix3<f64>) -> (f64, f64) {
    let off = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let mean = a.trace() / 3.0;
    let spread =
        (a[(0, 0)] - mean).powi(2) + (a[(1, 1)] - mean).powi(2) + (a[(2, 2)] - mean).powi(2) + 2.0 * off;
    if spread <= f64::MIN_POSITIVE {
        return (mean, mean);
    }
    let p = (spread / 6.0).sqrt();
    let b = (a - Matrix3::identity() * mean) / p;
    let phi = (0.5 * b.determinant()).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = mean + 2.0 * p * phi.cos();
    let smallest = mean + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    (smallest, largest)
}

/// Whether a symmetric positive semi-definite 3 × 3 matrix certainly has its smallest
/// eigenvalue above a thousandth of its largest (the variable damping's threshold), from its
/// determinant and trace alone: λ_min ≥ det / λ_max² ≥ det / tr², so det ≥ 1e-3 tr³ gives
/// λ_min ≥ 1e-3 tr ≥ 1e-3 λ_max. The bound is loose by λ₂λ₃/λ_max² ≤ 1/4 at least, far
/// beyond the rounding of [`symmetric_eigenvalue_range`], so where it holds both give no
/// damping; it saves the closed form's arccosine and cosines in most control steps.
pub(crate) fn well_conditioned(a: &Matrix3<f64>) -> bool {
    let trace = a.trace();
    trace > 0.0 && a.determinant() >= 1e-3 * trace * trace * trace
}

/// The prioritised solution (see the module documentation), with its buffers: nothing is
/// allocated after [`Prioritized::new`].
#[derive(Debug, Clone)]
pub(crate) struct Prioritized {
    /// M with the rows and columns of held joints replaced by the identity, and its factor
    /// (the caller's factor of M serves while no joint is held).
    mass: DMatrix<f64>,
    held_factor: LdltFactor,
    /// The task Jacobian by columns, as given (`task`) and with the columns of held joints
    /// zeroed (`free`; its rows 3..6 become the projected orientation rows).
    task: Vec<[f64; 6]>,
    free: Vec<[f64; 6]>,
    /// M⁻¹ Jᵀ of the free joints, row i of it (one per joint; zero for held joints).
    minv_jt: Vec<[f64; 6]>,
    x: Vec<f64>,
    held: Vec<bool>,
}

impl Prioritized {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            mass: DMatrix::zeros(n, n),
            held_factor: LdltFactor::new(n),
            task: vec![[0.0; 6]; n],
            free: vec![[0.0; 6]; n],
            minv_jt: vec![[0.0; 6]; n],
            x: vec![0.0; n],
            held: vec![false; n],
        }
    }

    /// Joint accelerations for task acceleration `a` (rows 0..3 position, 3..6 orientation)
    /// with Jacobian `j`, mass matrix `m` and its factor `m_factor`, null-space acceleration
    /// `qdd0`, within `lo..hi`; `damping` regularises each level near singular postures.
    /// Returns the number of joints held at a bound, or `None` when the mass matrix is not
    /// positive definite.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        m: &DMatrix<f64>,
        m_factor: &LdltFactor,
        j: &Matrix6xX<f64>,
        a: &Vector6<f64>,
        qdd0: &[f64],
        (lo, hi): (&[f64], &[f64]),
        damping: f64,
    ) -> Option<usize> {
        let n = self.x.len();
        self.held.fill(false);
        for _ in 0..=n {
            self.solve_with_held(m, m_factor, j, a, qdd0, damping)?;
            // The free joint furthest outside its bounds is held there next.
            let mut worst: Option<(usize, f64, f64)> = None;
            for i in (0..n).filter(|&i| !self.held[i]) {
                let (below, above) = (lo[i] - self.x[i], self.x[i] - hi[i]);
                let (by, bound) = if below > above { (below, lo[i]) } else { (above, hi[i]) };
                if by > 1e-9 && worst.is_none_or(|(_, w, _)| by > w) {
                    worst = Some((i, by, bound));
                }
            }
            let Some((i, _, bound)) = worst else { break };
            self.held[i] = true;
            self.x[i] = bound;
        }
        // Every joint within its bounds, whatever the passes left.
        for i in 0..n {
            self.x[i] = self.x[i].clamp(lo[i], hi[i].max(lo[i]));
        }
        Some(self.held.iter().filter(|h| **h).count())
    }

    /// One pass: the held joints at their values in `x`, the free ones by priority.
    fn solve_with_held(
        &mut self,
        m: &DMatrix<f64>,
        m_factor: &LdltFactor,
        j: &Matrix6xX<f64>,
        a: &Vector6<f64>,
        qdd0: &[f64],
        damping: f64,
    ) -> Option<()> {
        let n = self.x.len();
        let factor = if self.held.contains(&true) {
            for r in 0..n {
                for c in 0..n {
                    self.mass[(r, c)] =
                        if self.held[r] || self.held[c] { if r == c { 1.0 } else { 0.0 } } else { m[(r, c)] };
                }
            }
            self.held_factor.factor(&self.mass).ok()?;
            &self.held_factor
        } else {
            m_factor
        };
        // Start from q̈₀ on the free joints; the task residual then accounts for everything.
        for i in 0..n {
            if !self.held[i] {
                self.x[i] = qdd0[i];
            }
        }
        // The Jacobian by columns (the loops below run over joints, six or three rows at a
        // time), and M⁻¹ Jᵀ of the free joints, all six columns in one pass.
        for i in 0..n {
            self.task[i] = std::array::from_fn(|r| j[(r, i)]);
            self.free[i] = if self.held[i] { [0.0; 6] } else { self.task[i] };
            self.minv_jt[i] = self.free[i];
        }
        factor.solve_columns(&mut self.minv_jt);
        for i in (0..n).filter(|&i| self.held[i]) {
            self.minv_jt[i] = [0.0; 6];
        }
        let (task, free, minv_jt) = (&self.task[..n], &mut self.free[..n], &mut self.minv_jt[..n]);
        // a − J x over rows `first..first + 3`, with the Jacobian as given.
        let residual = |x: &[f64], first: usize| -> Vector3<f64> {
            let mut done = [0.0; 3];
            for (column, x) in task.iter().zip(x) {
                for k in 0..3 {
                    done[k] += column[first + k] * x;
                }
            }
            Vector3::new(a[first] - done[0], a[first + 1] - done[1], a[first + 2] - done[2])
        };
        // Σᵢ free[i][rows + p] · minv_jt[i][cols + q], the 3 × 3 blocks of J M⁻¹ Jᵀ.
        let gram = |rows: usize, cols: usize, free: &[[f64; 6]], minv_jt: &[[f64; 6]]| -> Matrix3<f64> {
            let mut sum = Matrix3::zeros();
            for (column, inverse) in free.iter().zip(minv_jt) {
                for q in 0..3 {
                    for p in 0..3 {
                        sum[(p, q)] += column[rows + p] * inverse[cols + q];
                    }
                }
            }
            sum
        };
        let add_scaled = |x: &mut [f64], minv_jt: &[[f64; 6]], cols: usize, weights: &Vector3<f64>| {
            for (x, inverse) in x.iter_mut().zip(minv_jt) {
                *x += inverse[cols] * weights[0]
                    + inverse[cols + 1] * weights[1]
                    + inverse[cols + 2] * weights[2];
            }
        };
        // Level 1, position: x += Y A⁻¹ (a_P − J_P x), Y = M⁻¹ J_Pᵀ, A = J_P Y + δ I.
        let a_p = gram(0, 0, free, minv_jt) + Matrix3::identity() * damping;
        // Its inverse serves this level, the projection of the next and the final correction.
        let a_p_inverse = a_p.try_inverse()?;
        let weights = a_p_inverse * residual(&self.x, 0);
        add_scaled(&mut self.x, minv_jt, 0, &weights);
        // Level 2, orientation, in the consistent null space of level 1: Ĵ = J_O N with
        // N = I − Y A⁻¹ J_P, so Ĵ = J_O − (J_O Y) A⁻¹ J_P, and M⁻¹ Ĵᵀ = (N M⁻¹ J_Oᵀ).
        let mix = gram(3, 0, free, minv_jt) * a_p_inverse; // (J_O Y) A⁻¹
        for (column, inverse) in free.iter_mut().zip(minv_jt.iter_mut()) {
            for k in 0..3 {
                let projected = column[3 + k]
                    - (mix[(k, 0)] * column[0] + mix[(k, 1)] * column[1] + mix[(k, 2)] * column[2]);
                let projected_inverse = inverse[3 + k]
                    - (mix[(k, 0)] * inverse[0] + mix[(k, 1)] * inverse[1] + mix[(k, 2)] * inverse[2]);
                // Rows 3..6 now hold Ĵ and M⁻¹ Ĵᵀ.
                column[3 + k] = projected;
                inverse[3 + k] = projected_inverse;
            }
        }
        // When the joints left cannot turn the hand every way, Ĵ loses rank: damped least
        // squares there, with a damping that grows as the smallest eigenvalue falls below a
        // thousandth of the largest and is zero above (Chiaverini's variable damping).
        let a_o = gram(3, 3, free, minv_jt);
        let variable = if well_conditioned(&a_o) {
            0.0
        } else {
            let (smallest, largest) = symmetric_eigenvalue_range(&a_o);
            let largest = largest.max(0.0);
            let threshold = 1e-3 * largest;
            if smallest < threshold { 1e-2 * largest * (1.0 - smallest.max(0.0) / threshold) } else { 0.0 }
        };
        let a_o = a_o + Matrix3::identity() * damping.max(variable);
        let weights = a_o.cholesky()?.solve(&residual(&self.x, 3));
        add_scaled(&mut self.x, minv_jt, 3, &weights);
        // The first level once more, for what rounding in the second took from it.
        let correction = a_p_inverse * residual(&self.x, 0);
        add_scaled(&mut self.x, minv_jt, 0, &correction);
        Some(())
    }

    /// The last solution.
    pub(crate) fn x(&self) -> &[f64] {
        &self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_stop_a_joint_at_its_limit() {
        // At rest in the middle: symmetric room.
        let (lo, hi) = acceleration_bounds(0.0, 0.0, (-1.0, 1.0), 0.01, 0.05, 100.0);
        assert!(lo < 0.0 && hi > 0.0 && (lo + hi).abs() < 1e-9);
        // Racing towards the upper limit: it must decelerate.
        let (_, hi) = acceleration_bounds(0.9, 3.0, (-1.0, 1.0), 0.01, 0.05, 100.0);
        assert!(hi < 0.0, "{hi}");
        // Past the limit: both bounds bring it back.
        let (lo, hi) = acceleration_bounds(1.05, 0.0, (-1.0, 1.0), 0.01, 0.05, 100.0);
        assert!(lo <= hi && hi < 0.0, "{lo} {hi}");
        let (lo, hi) = acceleration_bounds(-1.2, -1.0, (-1.0, 1.0), 0.01, 0.05, 100.0);
        assert!(lo <= hi && lo > 0.0, "{lo} {hi}");
        // Driven at its upper bound (50 rad/s² at most, braking at no more than the assumed
        // deceleration), a joint thrown at its limit stops at the margin, not past it.
        for (deceleration, speed) in [(100.0, 1.0), (200.0, 4.0), (400.0, 8.0)] {
            let (mut q, mut qd, dt) = (0.5, speed, 1e-3);
            let mut highest: f64 = q;
            for _ in 0..3000 {
                let (_, hi) = acceleration_bounds(q, qd, (-1.0, 1.0), 0.01, 0.05, deceleration);
                qd += hi.clamp(-deceleration, 50.0) * dt;
                q += qd * dt;
                highest = highest.max(q);
            }
            assert!(highest <= 0.99 + 1e-9, "{deceleration} rad/s², {speed} rad/s: reached {highest}");
            assert!(q > 0.98, "and stays near it: {q}");
        }
    }

    #[test]
    fn the_closed_form_eigenvalues_match_the_decomposition() {
        let cases = [
            Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.0, 0.2, -0.1, 0.2, 0.5),
            Matrix3::identity() * 3.0,
            // Nearly rank 1 and rank 2, as Ĵ M⁻¹ Ĵᵀ is near a singular posture.
            Matrix3::new(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0 + 1e-9),
            Matrix3::new(4.0, 2.0, 0.0, 2.0, 1.0 + 1e-6, 0.0, 0.0, 0.0, 7.0),
            Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.5),
        ];
        for (k, m) in cases.iter().enumerate() {
            let reference = m.symmetric_eigenvalues();
            let (smallest, largest) = symmetric_eigenvalue_range(m);
            let tolerance = 1e-8 * reference.abs().max();
            assert!(
                (smallest - reference.min()).abs() <= tolerance,
                "case {k}: {smallest} vs {}",
                reference.min()
            );
            assert!(
                (largest - reference.max()).abs() <= tolerance,
                "case {k}: {largest} vs {}",
                reference.max()
            );
        }
    }

    #[test]
    fn the_conditioning_test_never_claims_what_the_eigenvalues_deny() {
        // Random symmetric positive semi-definite matrices B Bᵀ over conditioning from 1 to
        // 1e-12: where the cheap test says well conditioned, the eigenvalues must agree with
        // a wide margin; and it must say so for the well-conditioned ones it is there for.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut claimed, mut eligible) = (0, 0);
        for k in 0..20_000 {
            let scale = [1.0, 1e-3, 1e-6, 1e-12][k % 4];
            let b = Matrix3::from_fn(|_, c| (uniform() - 0.5) * if c == 2 { scale } else { 1.0 });
            let a = b * b.transpose();
            let eigen = a.symmetric_eigenvalues();
            let (smallest, largest) = (eigen.min(), eigen.max());
            let claims = well_conditioned(&a);
            if claims {
                claimed += 1;
                assert!(smallest >= 2e-3 * largest, "{a}: {smallest} against {largest}");
            }
            // λ_min ≥ λ_max / 20 gives det / tr³ ≥ 0.05² / 1.1³ > 1e-3: always recognised.
            if smallest >= 5e-2 * largest {
                eligible += 1;
                assert!(claims, "{a}: {smallest} against {largest} not recognised");
            }
        }
        assert!(eligible > 1000 && claimed > eligible, "{claimed} claimed, {eligible} eligible");
    }

    /// A 4-joint planar-ish toy: M diagonal, J of full rank.
    fn toy() -> (DMatrix<f64>, Matrix6xX<f64>) {
        let m = DMatrix::from_diagonal(&humotion_model::nalgebra::DVector::from_vec(vec![
            2.0, 1.5, 1.0, 0.5, 0.3, 0.2, 0.1,
        ]));
        let mut j = Matrix6xX::zeros(7);
        for r in 0..6 {
            for c in 0..7 {
                j[(r, c)] = ((r * 7 + c) as f64 * 0.7).sin() + if r == c { 2.0 } else { 0.0 };
            }
        }
        (m, j)
    }

    #[test]
    fn without_bounds_it_is_the_operational_space_law() {
        let (m, j) = toy();
        let a = Vector6::new(1.0, -2.0, 0.5, 0.3, -0.1, 0.2);
        let qdd0 = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2, 0.6];
        let wide = ([f64::NEG_INFINITY; 7], [f64::INFINITY; 7]);
        let mut solver = Prioritized::new(7);
        let mut factor = LdltFactor::new(7);
        factor.factor(&m).unwrap();
        assert_eq!(solver.solve(&m, &factor, &j, &a, &qdd0, (&wide.0, &wide.1), 0.0), Some(0));
        let x = solver.x().to_vec();
        // Meets the whole task...
        for r in 0..6 {
            let achieved: f64 = (0..7).map(|i| j[(r, i)] * x[i]).sum();
            assert!((achieved - a[r]).abs() < 1e-6 * a[r].abs().max(1.0), "row {r}: {achieved} vs {}", a[r]);
        }
        // ...and differs from q̈₀ only by M⁻¹ Jᵀ λ: M (x − q̈₀) is in the row space of J.
        let mj = j.clone() * m.clone().try_inverse().unwrap() * j.transpose();
        let difference = humotion_model::nalgebra::DVector::from_fn(7, |i, _| {
            (0..7).map(|k| m[(i, k)] * (x[k] - qdd0[k])).sum()
        });
        let lambda = mj.try_inverse().unwrap() * (&j * m.clone().try_inverse().unwrap() * &difference);
        let back = j.transpose() * lambda;
        assert!((&back - &difference).norm() < 1e-6 * difference.norm().max(1.0));
    }

    #[test]
    fn a_bound_holds_its_joint_and_the_position_task_is_kept() {
        let (m, j) = toy();
        let a = Vector6::new(5.0, -4.0, 3.0, 2.0, -2.0, 1.0);
        let qdd0 = [0.0; 7];
        let mut factor = LdltFactor::new(7);
        factor.factor(&m).unwrap();
        let free = |solver: &mut Prioritized, lo: [f64; 7], hi: [f64; 7]| {
            solver.solve(&m, &factor, &j, &a, &qdd0, (&lo, &hi), 1e-12).unwrap();
            solver.x().to_vec()
        };
        let mut solver = Prioritized::new(7);
        let unbounded = free(&mut solver, [f64::NEG_INFINITY; 7], [f64::INFINITY; 7]);
        // Bound the two joints that move most to a fraction of what they would do.
        let mut order: Vec<usize> = (0..7).collect();
        order.sort_by(|p, q| unbounded[*q].abs().total_cmp(&unbounded[*p].abs()));
        let (mut lo, mut hi) = ([f64::NEG_INFINITY; 7], [f64::INFINITY; 7]);
        for &i in &order[..2] {
            let limit = 0.3 * unbounded[i].abs();
            (lo[i], hi[i]) = (-limit, limit);
        }
        let x = free(&mut solver, lo, hi);
        for i in 0..7 {
            assert!(x[i] >= lo[i] - 1e-12 && x[i] <= hi[i] + 1e-12, "joint {i}: {}", x[i]);
        }
        // Five free joints: the position (first level) is still met exactly.
        for r in 0..3 {
            let achieved: f64 = (0..7).map(|i| j[(r, i)] * x[i]).sum();
            assert!((achieved - a[r]).abs() < 1e-6, "row {r}: {achieved} vs {}", a[r]);
        }
    }
}
