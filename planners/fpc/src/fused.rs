//! The six-DoF direct plan in one pass on AVX-512: position and orientation share τ when the
//! position has a single segment, so both groups' splines are combined and evaluated as one
//! 8-lane vector (`[x, y, z, a, b, c, 0, 0]`) and written with one masked store per array.
//!
//! The operations and their order are those of the portable path (`GroupModel::combine_knot`,
//! `interval_coefficients`, `evaluate_lanes`), so results are bit-identical to it.

use humotion_sdk::{PlanRequest, Sample};

use crate::model::{GroupModel, locate};

/// Both groups' knot data, lane-wise `[x, y, z, a, b, c, 0, 0]`.
#[derive(Debug, Clone)]
pub struct FusedModel {
    knot_values: [Vec<[f64; 8]>; 6],
    knot_moments: [Vec<[f64; 8]>; 6],
    intervals: usize,
}

impl FusedModel {
    /// Interleaves the position and orientation groups.
    pub fn new(position: &GroupModel, orientation: &GroupModel) -> Self {
        let fuse = |a: &[[f64; 4]], b: &[[f64; 4]]| -> Vec<[f64; 8]> {
            a.iter().zip(b).map(|(p, o)| [p[0], p[1], p[2], o[0], o[1], o[2], 0.0, 0.0]).collect()
        };
        Self {
            knot_values: std::array::from_fn(|j| fuse(position.knot_values(j), orientation.knot_values(j))),
            knot_moments: std::array::from_fn(|j| {
                fuse(position.knot_moments(j), orientation.knot_moments(j))
            }),
            intervals: position.intervals(),
        }
    }

    /// Whether this machine can run [`FusedModel::sample`].
    pub fn available() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            static AVX512: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
            *AVX512.get_or_init(|| std::arch::is_x86_feature_detected!("avx512f"))
        }
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    /// Samples a single-segment 6-DoF plan with per-group lane weights `position` and
    /// `orientation` into `out`. Returns `false` (writing nothing) when AVX-512 is missing.
    pub fn sample(
        &self,
        weights: (&[[f64; 4]; 6], &[[f64; 4]; 6]),
        request: &PlanRequest,
        out: &mut [Sample],
        knots: &mut Vec<[[f64; 8]; 2]>,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if Self::available() {
            let fused: [[f64; 8]; 6] = std::array::from_fn(|j| {
                let (p, o) = (weights.0[j], weights.1[j]);
                [p[0], p[1], p[2], o[0], o[1], o[2], 0.0, 0.0]
            });
            knots.resize(self.intervals + 1, [[0.0; 8]; 2]);
            // SAFETY: AVX-512F support was detected at run time.
            unsafe { avx512::sample(self, &fused, request, out, knots) };
            return true;
        }
        let _ = (weights, request, out, knots);
        false
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use super::*;

    #[inline(always)]
    fn load(v: &[f64; 8]) -> __m512d {
        // SAFETY: `v` is eight readable f64s; unaligned loads have no alignment needs.
        unsafe { _mm512_loadu_pd(v.as_ptr()) }
    }

    #[target_feature(enable = "avx512f")]
    pub fn sample(
        model: &FusedModel,
        weights: &[[f64; 8]; 6],
        request: &PlanRequest,
        out: &mut [Sample],
        knots: &mut [[[f64; 8]; 2]],
    ) {
        let w: [__m512d; 6] = std::array::from_fn(|j| load(&weights[j]));
        for (k, o) in knots.iter_mut().enumerate() {
            let mut y = _mm512_add_pd(load(&model.knot_values[0][k]), w[0]);
            let mut m = load(&model.knot_moments[0][k]);
            for j in 1..6 {
                y = _mm512_add_pd(y, _mm512_mul_pd(w[j], load(&model.knot_values[j][k])));
                m = _mm512_add_pd(m, _mm512_mul_pd(w[j], load(&model.knot_moments[j][k])));
            }
            // SAFETY: `o` is two arrays of eight writable f64s.
            unsafe {
                _mm512_storeu_pd(o[0].as_mut_ptr(), y);
                _mm512_storeu_pd(o[1].as_mut_ptr(), m);
            }
        }
        let intervals = model.intervals;
        let inv_h = _mm512_set1_pd(intervals as f64);
        let inverse = 1.0 / request.duration;
        let scale = _mm512_set1_pd(inverse);
        let (two, three, six) = (_mm512_set1_pd(2.0), _mm512_set1_pd(3.0), _mm512_set1_pd(6.0));
        let count = out.len();
        for (i, s) in out.iter_mut().enumerate() {
            let t = request.sample_time(i, count);
            let tau = if i + 1 == count { 1.0 } else { t * inverse };
            let (k, u) = locate(intervals, tau);
            let (left, right) = (&knots[k], &knots[k + 1]);
            let (y0, m0, y1, m1) = (load(&left[0]), load(&left[1]), load(&right[0]), load(&right[1]));
            let c0 = y0;
            let c1 = _mm512_sub_pd(_mm512_sub_pd(_mm512_sub_pd(y1, y0), _mm512_mul_pd(two, m0)), m1);
            let c2 = _mm512_mul_pd(three, m0);
            let c3 = _mm512_sub_pd(m1, m0);
            let (uu, u2) = (_mm512_set1_pd(u), _mm512_set1_pd(u * u));
            let value = _mm512_add_pd(
                _mm512_add_pd(c0, _mm512_mul_pd(c1, uu)),
                _mm512_mul_pd(_mm512_add_pd(c2, _mm512_mul_pd(c3, uu)), u2),
            );
            let d1 = _mm512_mul_pd(
                _mm512_add_pd(
                    _mm512_add_pd(c1, _mm512_mul_pd(_mm512_mul_pd(two, c2), uu)),
                    _mm512_mul_pd(_mm512_mul_pd(three, c3), u2),
                ),
                inv_h,
            );
            let d2 = _mm512_mul_pd(
                _mm512_mul_pd(
                    _mm512_add_pd(_mm512_mul_pd(two, c2), _mm512_mul_pd(_mm512_mul_pd(six, c3), uu)),
                    inv_h,
                ),
                inv_h,
            );
            let velocity = _mm512_mul_pd(d1, scale);
            let acceleration = _mm512_mul_pd(_mm512_mul_pd(d2, scale), scale);
            s.t = t;
            // SAFETY: lanes 0..6 go to the six entries of each array; lanes 6 and 7 are
            // masked off and not written.
            unsafe {
                _mm512_mask_storeu_pd(s.position.as_mut_ptr(), 0b0011_1111, value);
                _mm512_mask_storeu_pd(s.velocity.as_mut_ptr(), 0b0011_1111, velocity);
                _mm512_mask_storeu_pd(s.acceleration.as_mut_ptr(), 0b0011_1111, acceleration);
            }
        }
    }
}
