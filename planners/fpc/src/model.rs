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

use humotion_basis::CubicSpline;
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
}

/// Three DoFs planned together (the position x, y, z, or the three angles), with their
/// basis data interleaved lane-wise (`[x, y, z, 0]`) so that combining and evaluating the
/// three splines is one 4-wide operation per coefficient.
#[derive(Debug, Clone)]
pub struct GroupModel {
    dofs: [DofModel; 3],
    /// `knot_values[j][k]` = S_j at knot k for the three DoFs, and `knot_moments[j][k]` =
    /// m_k = S_j''(τ_k) h²/6: a cubic spline is fixed by these two per knot, half the data
    /// of per-interval polynomial coefficients.
    knot_values: [Vec<[f64; 4]>; 6],
    knot_moments: [Vec<[f64; 4]>; 6],
    knot_constant: Vec<[f64; 4]>,
    knot_gain: [Vec<[f64; 4]>; 6],
    knot_curvature_constant: Vec<[f64; 4]>,
    knot_curvature_gain: [Vec<[f64; 4]>; 6],
    /// The knot tables restricted to every fourth knot.
    coarse_constant: Vec<[f64; 4]>,
    coarse_gain: [Vec<[f64; 4]>; 6],
    intervals: usize,
}

/// Stride of the coarse knot table used for quick rejection.
pub const COARSE_STRIDE: usize = 4;

fn every_fourth(values: &[[f64; 4]]) -> Vec<[f64; 4]> {
    values.iter().step_by(COARSE_STRIDE).copied().collect()
}

/// Knot values y_k and moments m_k of a spline from its interval coefficients
/// (c0 = y_k, c2 = 3 m_k, c3 = m_{k+1} − m_k).
fn knot_data(coefficients: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let intervals = coefficients.len() / 4;
    let mut y: Vec<f64> = (0..intervals).map(|k| coefficients[4 * k]).collect();
    let mut m: Vec<f64> = (0..intervals).map(|k| coefficients[4 * k + 2] / 3.0).collect();
    let last = &coefficients[4 * (intervals - 1)..];
    y.push(last[0] + last[1] + last[2] + last[3]);
    m.push(last[2] / 3.0 + last[3]);
    (y, m)
}

fn interleave(a: &[f64], b: &[f64], c: &[f64]) -> Vec<[f64; 4]> {
    a.iter().zip(b).zip(c).map(|((x, y), z)| [*x, *y, *z, 0.0]).collect()
}

impl GroupModel {
    /// Groups three DoF models (same grid).
    pub fn new(dofs: [DofModel; 3]) -> Self {
        let [a, b, c] = &dofs;
        let data = |j: usize| {
            let (ya, ma) = knot_data(&a.splines[j]);
            let (yb, mb) = knot_data(&b.splines[j]);
            let (yc, mc) = knot_data(&c.splines[j]);
            (interleave(&ya, &yb, &yc), interleave(&ma, &mb, &mc))
        };
        let knot_values = std::array::from_fn(|j| data(j).0);
        let knot_moments = std::array::from_fn(|j| data(j).1);
        let knot_gain =
            std::array::from_fn(|j| interleave(&a.knot_gain[j], &b.knot_gain[j], &c.knot_gain[j]));
        let knot_curvature_gain = std::array::from_fn(|j| {
            interleave(&a.knot_curvature_gain[j], &b.knot_curvature_gain[j], &c.knot_curvature_gain[j])
        });
        let knot_constant = interleave(&a.knot_constant, &b.knot_constant, &c.knot_constant);
        let coarse_constant = every_fourth(&knot_constant);
        let coarse_gain = std::array::from_fn(|j| every_fourth(&knot_gain[j]));
        Self {
            knot_values,
            knot_moments,
            knot_constant,
            knot_gain,
            coarse_constant,
            coarse_gain,
            knot_curvature_constant: interleave(
                &a.knot_curvature_constant,
                &b.knot_curvature_constant,
                &c.knot_curvature_constant,
            ),
            knot_curvature_gain,
            intervals: a.intervals,
            dofs,
        }
    }

    /// Number of grid intervals.
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// Knot values of S_j, lane-wise.
    pub fn knot_values(&self, j: usize) -> &[[f64; 4]] {
        &self.knot_values[j]
    }

    /// Knot moments of S_j, lane-wise.
    pub fn knot_moments(&self, j: usize) -> &[[f64; 4]] {
        &self.knot_moments[j]
    }

    /// Weights of the three DoFs, lane-wise: `out[j]` = weight j of (x, y, z, 0).
    #[inline]
    pub fn lane_weights(&self, rhs: &[[f64; 6]; 3]) -> [[f64; 4]; 6] {
        let w: [[f64; 6]; 3] = std::array::from_fn(|d| self.dofs[d].weights(&rhs[d]));
        std::array::from_fn(|j| [w[0][j], w[1][j], w[2][j], 0.0])
    }

    /// Combines every knot (see [`GroupModel::combine_knot`]) into `out`.
    pub fn combine_knots(&self, weights: &[[f64; 4]; 6], out: &mut Vec<[[f64; 4]; 2]>) {
        out.resize(self.intervals + 1, [[0.0; 4]; 2]);
        #[cfg(target_arch = "x86_64")]
        if kernels::has_avx2() {
            // SAFETY: AVX2 support was detected at run time.
            return unsafe {
                kernels::avx2::combine_knots(&self.knot_values, &self.knot_moments, weights, out)
            };
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.combine_knot(weights, k);
        }
    }

    /// The segment spline's value and moment at knot `k` for the three DoFs: the same
    /// linear combination S0 + x̄ + Σ αᵢ Sᵢ applied to the basis' knot data.
    #[inline(always)]
    pub fn combine_knot(&self, weights: &[[f64; 4]; 6], k: usize) -> [[f64; 4]; 2] {
        let (mut y, mut m) = (self.knot_values[0][k], self.knot_moments[0][k]);
        for l in 0..4 {
            y[l] += weights[0][l];
        }
        for j in 1..6 {
            let (yj, mj) = (self.knot_values[j][k], self.knot_moments[j][k]);
            for l in 0..4 {
                y[l] += weights[j][l] * yj[l];
                m[l] += weights[j][l] * mj[l];
            }
        }
        [y, m]
    }

    /// Knot positions of the three DoFs for τ-domain boundary values `rhs`.
    #[inline]
    pub fn knot_positions(&self, rhs: &[[f64; 6]; 3], out: &mut Vec<[f64; 4]>) {
        out.resize(self.intervals + 1, [0.0; 4]);
        kernels::affine(&self.knot_constant, &self.knot_gain, &lanes(rhs), out);
    }

    /// Positions at every [`COARSE_STRIDE`]-th knot (from knot 0).
    #[inline]
    pub fn coarse_knot_positions(&self, rhs: &[[f64; 6]; 3], out: &mut Vec<[f64; 4]>) {
        out.resize(self.coarse_constant.len(), [0.0; 4]);
        kernels::affine(&self.coarse_constant, &self.coarse_gain, &lanes(rhs), out);
    }

    /// Knot values and moments (as [`GroupModel::combine_knots`] gives them) from the affine
    /// tables, for τ-domain boundary values `rhs`: the same spline, with the right-hand
    /// side's zero entries skipped (half the work for a reach from rest).
    #[inline]
    pub fn combine_knots_affine(&self, rhs: &[[f64; 6]; 3], out: &mut Vec<[[f64; 4]; 2]>) {
        out.resize(self.intervals + 1, [[0.0; 4]; 2]);
        // The moment m = S'' h² / 6 with h = 1 / intervals (the τ-domain spacing).
        let scale = 1.0 / (6.0 * (self.intervals * self.intervals) as f64);
        kernels::affine_pair(
            &self.knot_constant,
            &self.knot_gain,
            &self.knot_curvature_constant,
            &self.knot_curvature_gain,
            scale,
            &lanes(rhs),
            out,
        );
    }

    /// Knot values of d²x/dτ² of the three DoFs.
    #[inline]
    pub fn knot_curvatures(&self, rhs: &[[f64; 6]; 3], out: &mut Vec<[f64; 4]>) {
        out.resize(self.intervals + 1, [0.0; 4]);
        kernels::affine(&self.knot_curvature_constant, &self.knot_curvature_gain, &lanes(rhs), out);
    }
}

fn lanes(rhs: &[[f64; 6]; 3]) -> [[f64; 4]; 6] {
    std::array::from_fn(|j| [rhs[0][j], rhs[1][j], rhs[2][j], 0.0])
}

/// Interval index and local coordinate of τ on a grid of `intervals` intervals.
#[inline(always)]
pub fn locate(intervals: usize, tau: f64) -> (usize, f64) {
    let x = tau.clamp(0.0, 1.0) * intervals as f64;
    let k = (x as usize).min(intervals - 1);
    (k, x - k as f64)
}

/// Interval coefficients (c0..c3 in u, lane-wise) from the knot data at both ends.
#[inline(always)]
pub fn interval_coefficients(left: &[[f64; 4]; 2], right: &[[f64; 4]; 2]) -> [[f64; 4]; 4] {
    let ([y0, m0], [y1, m1]) = (left, right);
    let mut c = [[0.0; 4]; 4];
    for l in 0..4 {
        c[0][l] = y0[l];
        c[1][l] = y1[l] - y0[l] - 2.0 * m0[l] - m1[l];
        c[2][l] = 3.0 * m0[l];
        c[3][l] = m1[l] - m0[l];
    }
    c
}

/// Writes position, velocity and acceleration of three DoFs (starting at `offset` in each
/// array of `sample`) from the interval between two combined knots at `u`; `inv_h` =
/// intervals and `inv_t` = 1 / segment duration convert τ-derivatives to time derivatives.
#[inline(always)]
pub fn write_between(
    sample: &mut humotion_sdk::Sample,
    offset: usize,
    knots: (&[[f64; 4]; 2], &[[f64; 4]; 2]),
    u: f64,
    inv_h: f64,
    inv_t: f64,
) {
    #[cfg(target_arch = "x86_64")]
    if kernels::has_avx2() {
        // SAFETY: AVX2 support was detected at run time.
        return unsafe { kernels::avx2::write_between(sample, offset, knots, u, inv_h, inv_t) };
    }
    let [x, dx, ddx] = evaluate_lanes(&interval_coefficients(knots.0, knots.1), u, inv_h);
    for d in 0..3 {
        sample.position[offset + d] = x[d];
        sample.velocity[offset + d] = dx[d] * inv_t;
        sample.acceleration[offset + d] = ddx[d] * inv_t * inv_t;
    }
}

/// Value, d/dτ, d²/dτ² at local coordinate `u` of one interval's coefficients (three DoFs
/// lane-wise), with `inv_h` = intervals.
#[inline(always)]
pub fn evaluate_lanes(c: &[[f64; 4]; 4], u: f64, inv_h: f64) -> [[f64; 4]; 3] {
    let mut value = [0.0; 4];
    let mut d1 = [0.0; 4];
    let mut d2 = [0.0; 4];
    // Estrin's scheme: shallow dependency chains (the sample loop is latency-bound).
    let u2 = u * u;
    for l in 0..4 {
        value[l] = (c[0][l] + c[1][l] * u) + (c[2][l] + c[3][l] * u) * u2;
        d1[l] = ((c[1][l] + 2.0 * c[2][l] * u) + 3.0 * c[3][l] * u2) * inv_h;
        d2[l] = (2.0 * c[2][l] + 6.0 * c[3][l] * u) * inv_h * inv_h;
    }
    [value, d1, d2]
}

/// The hot loops, in portable and AVX2 builds (`model/kernels.rs`).
pub(crate) mod kernels;
