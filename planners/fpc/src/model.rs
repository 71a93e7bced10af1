//! The closed-form fPC reconstruction of one DoF (paper eqs. 7-9), precomputed for a basis.
//!
//! On a segment of duration T the DoF is x(τ) = x̄ + S0(τ) + Σ αᵢ Sᵢ(τ), τ ∈ [0, 1]. The six
//! unknowns c = (x̄, α₁..α₅) follow from position, velocity and acceleration at both ends.
//! In the τ domain the boundary matrix A_τ depends only on the basis (d/dt = (1/T) d/dτ
//! moves T into the right-hand side), so one inverse serves every plan:
//!
//! c = A_τ⁻¹ (b_τ − s₀),  b_τ = (x₀, x_f, T ẋ₀, T ẋ_f, T² ẍ₀, T² ẍ_f),
//!
//! with s₀ the same boundary values of S0. Everything downstream is affine in b_τ: the
//! position at grid knot k is `knot_constant[k] + knot_gain[k] · b_τ`, which makes
//! evaluating via-point candidates a handful of multiply-adds per knot.

use humotion_basis::{CubicSpline, evaluate_local};
use nalgebra::{Matrix6, Vector6};

/// Boundary values of one segment of one DoF, in real time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SegmentBoundary {
    /// Position, velocity, acceleration at the start.
    pub start: [f64; 3],
    /// Position, velocity, acceleration at the end.
    pub end: [f64; 3],
}

impl SegmentBoundary {
    /// The τ-domain right-hand side b_τ for a segment of `duration` seconds.
    #[inline]
    pub fn tau_rhs(&self, duration: f64) -> [f64; 6] {
        let t2 = duration * duration;
        [
            self.start[0],
            self.end[0],
            duration * self.start[1],
            duration * self.end[1],
            t2 * self.start[2],
            t2 * self.end[2],
        ]
    }
}

/// Precomputed fPC model of one DoF.
#[derive(Debug, Clone)]
pub struct DofModel {
    /// Interval coefficients of S0..S5, flattened: `splines[j][4 k + m]`.
    splines: [Vec<f64>; 6],
    intervals: usize,
    inverse: Matrix6<f64>,
    s0_boundary: Vector6<f64>,
    /// Knot positions are `knot_constant[k] + Σ_j knot_gain[j][k] b_τ[j]` (τ domain).
    knot_constant: Vec<f64>,
    knot_gain: [Vec<f64>; 6],
    /// Same for d²x/dτ² at the knots.
    knot_curvature_constant: Vec<f64>,
    knot_curvature_gain: [Vec<f64>; 6],
}

/// Condition number above which a basis' boundary system counts as singular.
const MAX_CONDITION: f64 = 1e12;

impl DofModel {
    /// Builds the model from the splines of S0..S5 (exactly five components).
    pub fn new(splines: &[CubicSpline]) -> Result<Self, String> {
        if splines.len() != 6 {
            return Err(format!(
                "the fPC planner needs S0 and exactly 5 components per DoF, the basis has {}",
                splines.len().saturating_sub(1)
            ));
        }
        let intervals = splines[0].intervals();
        // Boundary rows use the spline itself (not the raw samples), so the reconstruction
        // meets its constraints to rounding error when evaluated the same way.
        let rows = |s: &CubicSpline| -> [f64; 6] {
            let (a, b) = (s.evaluate(0.0), s.evaluate(1.0));
            [a[0], b[0], a[1], b[1], a[2], b[2]]
        };
        let mut matrix = Matrix6::zeros();
        matrix[(0, 0)] = 1.0;
        matrix[(1, 0)] = 1.0;
        for (j, s) in splines.iter().enumerate().skip(1) {
            for (r, v) in rows(s).into_iter().enumerate() {
                matrix[(r, j)] = v;
            }
        }
        let singular = matrix.singular_values();
        let condition = singular.max() / singular.min();
        if !(condition.is_finite() && condition < MAX_CONDITION) {
            return Err(format!(
                "the basis' boundary system is singular (condition number {condition:.3e}); its components cannot meet position, velocity and acceleration constraints at both ends"
            ));
        }
        let inverse = matrix.try_inverse().ok_or("the basis' boundary system is not invertible")?;
        let s0_boundary = Vector6::from(rows(&splines[0]));
        let flat: Vec<Vec<f64>> =
            splines.iter().map(|s| s.coefficients().iter().flatten().copied().collect()).collect();
        let splines_flat: [Vec<f64>; 6] = std::array::from_fn(|j| flat[j].clone());

        let knots = intervals + 1;
        let mut knot_constant = vec![0.0; knots];
        let mut knot_gain: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; knots]);
        let mut knot_curvature_constant = vec![0.0; knots];
        let mut knot_curvature_gain: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; knots]);
        for k in 0..knots {
            let tau = k as f64 / intervals as f64;
            let values: Vec<[f64; 3]> = splines.iter().map(|s| s.evaluate(tau)).collect();
            // Φ(τ) = (1, S1..S5)(τ) and Φ''(τ) = (0, S1''..S5'').
            let phi = Vector6::from_fn(|j, _| if j == 0 { 1.0 } else { values[j][0] });
            let phi2 = Vector6::from_fn(|j, _| if j == 0 { 0.0 } else { values[j][2] });
            let gain = inverse.transpose() * phi;
            let curvature_gain = inverse.transpose() * phi2;
            knot_constant[k] = values[0][0] - gain.dot(&s0_boundary);
            knot_curvature_constant[k] = values[0][2] - curvature_gain.dot(&s0_boundary);
            for j in 0..6 {
                knot_gain[j][k] = gain[j];
                knot_curvature_gain[j][k] = curvature_gain[j];
            }
        }
        Ok(Self {
            splines: splines_flat,
            intervals,
            inverse,
            s0_boundary,
            knot_constant,
            knot_gain,
            knot_curvature_constant,
            knot_curvature_gain,
        })
    }

    /// Number of grid intervals (knots − 1).
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// The weights c = (x̄, α₁..α₅) for τ-domain boundary values `rhs`.
    #[inline]
    pub fn weights(&self, rhs: &[f64; 6]) -> [f64; 6] {
        let c = self.inverse * (Vector6::from(*rhs) - self.s0_boundary);
        [c[0], c[1], c[2], c[3], c[4], c[5]]
    }

    /// Writes the combined interval coefficients of S0 + x̄ + Σ αᵢ Sᵢ into `out`
    /// (length 4 × intervals): the segment's own cubic spline in τ.
    pub fn combine(&self, weights: &[f64; 6], out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&self.splines[0]);
        for (j, w) in weights.iter().enumerate().skip(1) {
            for (o, s) in out.iter_mut().zip(&self.splines[j]) {
                *o += w * s;
            }
        }
        for k in 0..self.intervals {
            out[4 * k] += weights[0];
        }
    }

    /// Knot positions of a segment with τ-domain boundary values `rhs`, written into `out`
    /// (length knots).
    #[inline]
    pub fn knot_positions(&self, rhs: &[f64; 6], out: &mut [f64]) {
        affine(&self.knot_constant, &self.knot_gain, rhs, out);
    }

    /// Knot values of d²x/dτ² (τ domain) for boundary values `rhs`.
    #[inline]
    pub fn knot_curvatures(&self, rhs: &[f64; 6], out: &mut [f64]) {
        affine(&self.knot_curvature_constant, &self.knot_curvature_gain, rhs, out);
    }
}

#[inline]
fn affine(constant: &[f64], gain: &[Vec<f64>; 6], rhs: &[f64; 6], out: &mut [f64]) {
    out.copy_from_slice(constant);
    for (g, r) in gain.iter().zip(rhs) {
        for (o, g) in out.iter_mut().zip(g) {
            *o += g * r;
        }
    }
}

/// Evaluates combined coefficients (from [`DofModel::combine`]) at τ: value, d/dτ, d²/dτ².
#[inline]
pub fn evaluate_combined(coefficients: &[f64], intervals: usize, tau: f64) -> [f64; 3] {
    let x = tau.clamp(0.0, 1.0) * intervals as f64;
    let k = (x as usize).min(intervals - 1);
    let u = x - k as f64;
    let c = [coefficients[4 * k], coefficients[4 * k + 1], coefficients[4 * k + 2], coefficients[4 * k + 3]];
    evaluate_local(&c, u, intervals as f64)
}
