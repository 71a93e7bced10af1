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

/// Calls `$body::<N>` for the number of active terms `$count` (0 to 6): each count gets
/// its own loop with the term loop unrolled and every table sliced to the output's length
/// up front, so the per-knot work has no bounds checks and no indirection.
macro_rules! by_active_count {
    ($count:expr, $($body:ident)::+($($arg:expr),*)) => {
        match $count {
            0 => $($body)::+::<0>($($arg),*),
            1 => $($body)::+::<1>($($arg),*),
            2 => $($body)::+::<2>($($arg),*),
            3 => $($body)::+::<3>($($arg),*),
            4 => $($body)::+::<4>($($arg),*),
            5 => $($body)::+::<5>($($arg),*),
            _ => $($body)::+::<6>($($arg),*),
        }
    };
}

/// The active terms' tables (each sliced to `n` knots) and right-hand sides.
#[inline(always)]
fn active_tables<'a, const N: usize>(
    gain: &'a [Vec<[f64; 4]>; 6],
    rhs: &[[f64; 4]; 6],
    active: &[usize; 6],
    n: usize,
) -> ([&'a [[f64; 4]]; N], [[f64; 4]; N]) {
    (std::array::from_fn(|i| &gain[active[i]][..n]), std::array::from_fn(|i| rhs[active[i]]))
}

#[inline(always)]
fn affine_body(constant: &[[f64; 4]], gain: &[Vec<[f64; 4]>; 6], rhs: &[[f64; 4]; 6], out: &mut [[f64; 4]]) {
    let (active, count) = active_terms(rhs);
    by_active_count!(count, affine_terms(constant, gain, rhs, &active, out))
}

#[inline(always)]
fn affine_terms<const N: usize>(
    constant: &[[f64; 4]],
    gain: &[Vec<[f64; 4]>; 6],
    rhs: &[[f64; 4]; 6],
    active: &[usize; 6],
    out: &mut [[f64; 4]],
) {
    let n = out.len();
    let (g, r) = active_tables::<N>(gain, rhs, active, n);
    for (k, (o, c)) in out.iter_mut().zip(&constant[..n]).enumerate() {
        let mut acc = *c;
        for i in 0..N {
            let g = g[i][k];
            for l in 0..4 {
                acc[l] += g[l] * r[i][l];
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
    by_active_count!(
        count,
        affine_pair_terms(constant, gain, second_constant, second_gain, second_scale, rhs, &active, out)
    )
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn affine_pair_terms<const N: usize>(
    constant: &[[f64; 4]],
    gain: &[Vec<[f64; 4]>; 6],
    second_constant: &[[f64; 4]],
    second_gain: &[Vec<[f64; 4]>; 6],
    second_scale: f64,
    rhs: &[[f64; 4]; 6],
    active: &[usize; 6],
    out: &mut [[[f64; 4]; 2]],
) {
    let n = out.len();
    let (g, r) = active_tables::<N>(gain, rhs, active, n);
    let (h, _) = active_tables::<N>(second_gain, rhs, active, n);
    let constants = constant[..n].iter().zip(&second_constant[..n]);
    for (k, (o, (c, d))) in out.iter_mut().zip(constants).enumerate() {
        let (mut a, mut b) = (*c, *d);
        for i in 0..N {
            let (g, h) = (g[i][k], h[i][k]);
            for l in 0..4 {
                a[l] += g[l] * r[i][l];
                b[l] += h[l] * r[i][l];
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
    let (active, count) = active_terms(rhs);
    by_active_count!(
        count,
        avx2::affine_pair_terms(
            constant,
            gain,
            second_constant,
            second_gain,
            second_scale,
            rhs,
            &active,
            out
        )
    )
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
    let (active, count) = active_terms(rhs);
    by_active_count!(count, avx2::affine_terms(constant, gain, rhs, &active, out))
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

    /// See `super::affine_terms`: the same operations on one register per knot (LLVM
    /// otherwise transposes four knots at a time through shuffles).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub fn affine_terms<const N: usize>(
        constant: &[[f64; 4]],
        gain: &[Vec<[f64; 4]>; 6],
        rhs: &[[f64; 4]; 6],
        active: &[usize; 6],
        out: &mut [[f64; 4]],
    ) {
        let n = out.len();
        let (g, r) = super::active_tables::<N>(gain, rhs, active, n);
        let r: [__m256d; N] = std::array::from_fn(|i| load(&r[i]));
        for (k, (o, c)) in out.iter_mut().zip(&constant[..n]).enumerate() {
            let mut acc = load(c);
            for i in 0..N {
                acc = _mm256_add_pd(acc, _mm256_mul_pd(load(&g[i][k]), r[i]));
            }
            *o = store(acc);
        }
    }

    /// See `super::affine_pair_terms`, as [`affine_terms`].
    #[target_feature(enable = "avx2")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn affine_pair_terms<const N: usize>(
        constant: &[[f64; 4]],
        gain: &[Vec<[f64; 4]>; 6],
        second_constant: &[[f64; 4]],
        second_gain: &[Vec<[f64; 4]>; 6],
        second_scale: f64,
        rhs: &[[f64; 4]; 6],
        active: &[usize; 6],
        out: &mut [[[f64; 4]; 2]],
    ) {
        let n = out.len();
        let (g, r) = super::active_tables::<N>(gain, rhs, active, n);
        let (h, _) = super::active_tables::<N>(second_gain, rhs, active, n);
        let r: [__m256d; N] = std::array::from_fn(|i| load(&r[i]));
        let scale = _mm256_set1_pd(second_scale);
        let constants = constant[..n].iter().zip(&second_constant[..n]);
        for (k, (o, (c, d))) in out.iter_mut().zip(constants).enumerate() {
            let (mut a, mut b) = (load(c), load(d));
            for i in 0..N {
                a = _mm256_add_pd(a, _mm256_mul_pd(load(&g[i][k]), r[i]));
                b = _mm256_add_pd(b, _mm256_mul_pd(load(&h[i][k]), r[i]));
            }
            *o = [store(a), store(_mm256_mul_pd(b, scale))];
        }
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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    #[test]
    fn the_affine_maps_are_the_plain_sum_in_both_builds_for_every_set_of_active_terms() {
        if !has_avx2() {
            eprintln!("SKIPPED: this CPU has no AVX2, so there is no vector path to compare");
            return;
        }
        let knots = 257;
        let table = |seed: f64| -> Vec<[f64; 4]> {
            (0..knots).map(|k| std::array::from_fn(|l| ((4 * k + l) as f64 * 0.37 + seed).sin())).collect()
        };
        let (constant, second_constant) = (table(0.1), table(0.2));
        let gain: [Vec<[f64; 4]>; 6] = std::array::from_fn(|j| table(1.0 + j as f64));
        let second_gain: [Vec<[f64; 4]>; 6] = std::array::from_fn(|j| table(-1.0 - j as f64));
        let bits = |v: &[[f64; 4]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        // The map written plainly, term by term over the non-zero ones in order (what both
        // builds must compute, whatever their loop structure).
        let reference = |constant: &[[f64; 4]], gain: &[Vec<[f64; 4]>; 6], rhs: &[[f64; 4]; 6]| {
            let terms: Vec<usize> = (0..6).filter(|&j| rhs[j].iter().any(|v| *v != 0.0)).collect();
            (0..knots)
                .map(|k| {
                    let mut acc = constant[k];
                    for &j in &terms {
                        for l in 0..4 {
                            acc[l] += gain[j][k][l] * rhs[j][l];
                        }
                    }
                    acc
                })
                .collect::<Vec<_>>()
        };
        // Every subset of the six terms: each count of active terms has its own loop.
        for mask in 0..64_u32 {
            let rhs: [[f64; 4]; 6] = std::array::from_fn(|j| {
                if mask & (1 << j) != 0 {
                    [0.3 * j as f64 - 0.5, 1.7, -0.9 + j as f64, 0.0]
                } else {
                    [0.0; 4]
                }
            });
            let (mut portable, mut simd) = (vec![[0.0; 4]; knots], vec![[0.0; 4]; knots]);
            affine_body(&constant, &gain, &rhs, &mut portable);
            // SAFETY: AVX2 support was detected above.
            unsafe { affine_avx2(&constant, &gain, &rhs, &mut simd) };
            assert_eq!(bits(&portable), bits(&simd), "affine, terms {mask:06b}");
            assert_eq!(bits(&portable), bits(&reference(&constant, &gain, &rhs)), "affine, terms {mask:06b}");

            let (mut portable, mut simd) = (vec![[[0.0; 4]; 2]; knots], vec![[[0.0; 4]; 2]; knots]);
            affine_pair_body(&constant, &gain, &second_constant, &second_gain, 0.013, &rhs, &mut portable);
            // SAFETY: as above.
            unsafe {
                affine_pair_avx2(&constant, &gain, &second_constant, &second_gain, 0.013, &rhs, &mut simd)
            };
            let flat = |v: &[[[f64; 4]; 2]]| v.iter().flatten().copied().collect::<Vec<_>>();
            assert_eq!(bits(&flat(&portable)), bits(&flat(&simd)), "affine pair, terms {mask:06b}");
            let second: Vec<[f64; 4]> = reference(&second_constant, &second_gain, &rhs)
                .into_iter()
                .map(|m| m.map(|v| v * 0.013))
                .collect();
            let expected: Vec<[[f64; 4]; 2]> =
                reference(&constant, &gain, &rhs).into_iter().zip(second).map(|(a, b)| [a, b]).collect();
            assert_eq!(bits(&flat(&portable)), bits(&flat(&expected)), "affine pair, terms {mask:06b}");
        }
    }
}
