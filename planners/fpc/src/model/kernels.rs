//! The hot loops, compiled twice on x86-64: once for the baseline and once with AVX2,
//! chosen at run time. Both use the same operations in the same order (no fused
//! multiply-add), so their results are bit-identical and plans stay deterministic across
//! machines.

/// The right-hand-side entries that are not zero in every lane, in order, and how
/// many: a zero entry adds exactly nothing (its gains are finite), so the affine maps
/// skip it. A reach from rest has zero start velocity and acceleration: two of six.
#[inline(always)]
pub(crate) fn active_terms(rhs: &[[f64; 4]; 6]) -> ([usize; 6], usize) {
    let mut active = [0; 6];
    let mut count = 0;
    for (j, r) in rhs.iter().enumerate() {
        if r.iter().any(|v| *v != 0.0) {
            active[count] = j;
            count += 1;
        }
    }
    (active, count)
}

#[inline(always)]
fn affine_body(constant: &[[f64; 4]], gain: &[Vec<[f64; 4]>; 6], rhs: &[[f64; 4]; 6], out: &mut [[f64; 4]]) {
    let (active, count) = active_terms(rhs);
    let active = &active[..count];
    for (k, o) in out.iter_mut().enumerate() {
        let mut acc = constant[k];
        for &j in active {
            let g = gain[j][k];
            for l in 0..4 {
                acc[l] += g[l] * rhs[j][l];
            }
        }
        *o = acc;
    }
}

/// Two affine maps of the same right-hand side in one pass, the second scaled: knot
/// values and moments (`curvature · scale`) of a segment's spline.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn affine_pair_body(
    constant: &[[f64; 4]],
    gain: &[Vec<[f64; 4]>; 6],
    second_constant: &[[f64; 4]],
    second_gain: &[Vec<[f64; 4]>; 6],
    second_scale: f64,
    rhs: &[[f64; 4]; 6],
    out: &mut [[[f64; 4]; 2]],
) {
    let (active, count) = active_terms(rhs);
    let active = &active[..count];
    for (k, o) in out.iter_mut().enumerate() {
        let (mut a, mut b) = (constant[k], second_constant[k]);
        for &j in active {
            let (g, h) = (gain[j][k], second_gain[j][k]);
            for l in 0..4 {
                a[l] += g[l] * rhs[j][l];
                b[l] += h[l] * rhs[j][l];
            }
        }
        for v in &mut b {
            *v *= second_scale;
        }
        *o = [a, b];
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn affine_pair_avx2(
    constant: &[[f64; 4]],
    gain: &[Vec<[f64; 4]>; 6],
    second_constant: &[[f64; 4]],
    second_gain: &[Vec<[f64; 4]>; 6],
    second_scale: f64,
    rhs: &[[f64; 4]; 6],
    out: &mut [[[f64; 4]; 2]],
) {
    affine_pair_body(constant, gain, second_constant, second_gain, second_scale, rhs, out)
}

/// See [`affine_pair_body`].
#[allow(clippy::too_many_arguments)]
pub fn affine_pair(
    constant: &[[f64; 4]],
    gain: &[Vec<[f64; 4]>; 6],
    second_constant: &[[f64; 4]],
    second_gain: &[Vec<[f64; 4]>; 6],
    second_scale: f64,
    rhs: &[[f64; 4]; 6],
    out: &mut [[[f64; 4]; 2]],
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: AVX2 support was detected at run time.
        return unsafe {
            affine_pair_avx2(constant, gain, second_constant, second_gain, second_scale, rhs, out)
        };
    }
    affine_pair_body(constant, gain, second_constant, second_gain, second_scale, rhs, out)
}

#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| std::arch::is_x86_feature_detected!("avx2"))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn affine_avx2(constant: &[[f64; 4]], gain: &[Vec<[f64; 4]>; 6], rhs: &[[f64; 4]; 6], out: &mut [[f64; 4]]) {
    affine_body(constant, gain, rhs, out)
}

/// Explicit AVX2 versions of the lane-wise kernels. LLVM does not reliably vectorise
/// the `[f64; 4]` loops, so these spell out the same operations, in the same order, so
/// that results are bit-identical to the portable versions.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use std::arch::x86_64::*;

    #[inline(always)]
    fn load(v: &[f64; 4]) -> __m256d {
        // SAFETY: `v` is four readable f64s; the unaligned load has no alignment needs.
        unsafe { _mm256_loadu_pd(v.as_ptr()) }
    }

    #[inline(always)]
    fn store(v: __m256d) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `out` is four writable f64s.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    /// See `GroupModel::combine_knots`.
    #[target_feature(enable = "avx2")]
    pub fn combine_knots(
        values: &[Vec<[f64; 4]>; 6],
        moments: &[Vec<[f64; 4]>; 6],
        weights: &[[f64; 4]; 6],
        out: &mut [[[f64; 4]; 2]],
    ) {
        let w: [__m256d; 6] = std::array::from_fn(|j| load(&weights[j]));
        for (k, o) in out.iter_mut().enumerate() {
            let mut y = _mm256_add_pd(load(&values[0][k]), w[0]);
            let mut m = load(&moments[0][k]);
            for j in 1..6 {
                y = _mm256_add_pd(y, _mm256_mul_pd(w[j], load(&values[j][k])));
                m = _mm256_add_pd(m, _mm256_mul_pd(w[j], load(&moments[j][k])));
            }
            *o = [store(y), store(m)];
        }
    }

    /// See `super::super::write_between`.
    #[target_feature(enable = "avx2")]
    pub fn write_between(
        sample: &mut humotion_sdk::Sample,
        offset: usize,
        (left, right): (&[[f64; 4]; 2], &[[f64; 4]; 2]),
        u: f64,
        inv_h: f64,
        inv_t: f64,
    ) {
        debug_assert!(offset <= 3);
        let [value, d1, d2] = derivatives(left, right, u, inv_h);
        let scale = _mm256_set1_pd(inv_t);
        let velocity = _mm256_mul_pd(d1, scale);
        let acceleration = _mm256_mul_pd(_mm256_mul_pd(d2, scale), scale);
        let offset = offset.min(3);
        // Lanes 0..3 as a two-lane and a one-lane store: masked stores (vmaskmovpd) are
        // microcoded on AMD Zen and made the direct plan 40 % slower there.
        let store3 = |to: *mut f64, v: __m256d| {
            // SAFETY: the caller passes a pointer with three writable f64s after it.
            unsafe {
                _mm_storeu_pd(to, _mm256_castpd256_pd128(v));
                _mm_store_sd(to.add(2), _mm256_extractf128_pd::<1>(v));
            }
        };
        // SAFETY: `offset` ≤ 3, so each pointer has three writable elements of its
        // 6-element array after it.
        unsafe {
            store3(sample.position.as_mut_ptr().add(offset), value);
            store3(sample.velocity.as_mut_ptr().add(offset), velocity);
            store3(sample.acceleration.as_mut_ptr().add(offset), acceleration);
        }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn derivatives(left: &[[f64; 4]; 2], right: &[[f64; 4]; 2], u: f64, inv_h: f64) -> [__m256d; 3] {
        let (y0, m0, y1, m1) = (load(&left[0]), load(&left[1]), load(&right[0]), load(&right[1]));
        let two = _mm256_set1_pd(2.0);
        let c0 = y0;
        let c1 = _mm256_sub_pd(_mm256_sub_pd(_mm256_sub_pd(y1, y0), _mm256_mul_pd(two, m0)), m1);
        let c2 = _mm256_mul_pd(_mm256_set1_pd(3.0), m0);
        let c3 = _mm256_sub_pd(m1, m0);
        // Same operations, same order as the portable `evaluate_lanes` (Estrin's scheme).
        let uu = _mm256_set1_pd(u);
        let u2 = _mm256_set1_pd(u * u);
        let value = _mm256_add_pd(
            _mm256_add_pd(c0, _mm256_mul_pd(c1, uu)),
            _mm256_mul_pd(_mm256_add_pd(c2, _mm256_mul_pd(c3, uu)), u2),
        );
        let inverse = _mm256_set1_pd(inv_h);
        let (three, six) = (_mm256_set1_pd(3.0), _mm256_set1_pd(6.0));
        let d1 = _mm256_mul_pd(
            _mm256_add_pd(
                _mm256_add_pd(c1, _mm256_mul_pd(_mm256_mul_pd(two, c2), uu)),
                _mm256_mul_pd(_mm256_mul_pd(three, c3), u2),
            ),
            inverse,
        );
        let d2 = _mm256_mul_pd(
            _mm256_mul_pd(
                _mm256_add_pd(_mm256_mul_pd(two, c2), _mm256_mul_pd(_mm256_mul_pd(six, c3), uu)),
                inverse,
            ),
            inverse,
        );
        [value, d1, d2]
    }
}

/// `out[k] = constant[k] + Σ_j gain[j][k] · rhs[j]`, lane-wise.
pub fn affine(constant: &[[f64; 4]], gain: &[Vec<[f64; 4]>; 6], rhs: &[[f64; 4]; 6], out: &mut [[f64; 4]]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: AVX2 support was detected at run time.
        return unsafe { affine_avx2(constant, gain, rhs, out) };
    }
    affine_body(constant, gain, rhs, out)
}
