//! Sines and cosines of all of a chain's joint angles at once.
//!
//! libm's `sin_cos` is a call per angle with branches on the argument's size; seven of them
//! were 7 % of an arm simulation step. Joint angles are small, so here every angle takes
//! the same branch-free path — Cody–Waite reduction by π/2 and fdlibm's minimax kernels on
//! [−π/4, π/4] — four angles at a time on x86-64 with AVX2 (the same operations in the same
//! order without fused multiply-adds, so bit-identical to the portable path; tested).
//! Angles beyond [`REDUCED_RANGE`] (and non-finite ones) go to libm. Accuracy: within one
//! unit in the last place of libm's result (tested).

// The constants are fdlibm's published decimal expansions, digit for digit.
#![allow(clippy::excessive_precision)]

/// Largest |angle| (rad) reduced here; the reduction is exact while |angle| · 2/π < 2²⁰.
pub(crate) const REDUCED_RANGE: f64 = 1.0e5;

// π/2 in three parts of 33, 33 and 53 bits (fdlibm's pio2_1, pio2_2, pio2_2t): k · part is
// exact for |k| < 2²⁰, so the reduced angle carries no rounding but the last part's.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_6e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
// fdlibm's k_sin.c and k_cos.c coefficients.
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;
/// 1.5 · 2⁵²: adding it rounds to an integer held in the low mantissa bits.
const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// (sin x, cos x) for |x| ≤ [`REDUCED_RANGE`]; inlined into the lane loop.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUNDING;
    let k = shifted - ROUNDING;
    let quadrant = shifted.to_bits() & 3;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_2T;
    let z = r * r;
    let sin = {
        let tail = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        // Below 2⁻³⁰ the cubic term is under half an ulp; returning r also keeps sin(−0) = −0.
        if r.abs() < 9.3e-10 { r } else { r + z * r * (S1 + z * tail) }
    };
    let cos = {
        let w = z * z;
        let tail = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
        let half = 0.5 * z;
        let one_minus = 1.0 - half;
        one_minus + (((1.0 - one_minus) - half) + z * tail)
    };
    // Quadrant q: (sin, cos) of x are (s, c), (c, −s), (−s, −c), (−c, s).
    let (s, c) = if quadrant & 1 == 0 { (sin, cos) } else { (cos, sin) };
    let sin_sign = (quadrant & 2) << 62;
    let cos_sign = ((quadrant + 1) & 2) << 62;
    (f64::from_bits(s.to_bits() ^ sin_sign), f64::from_bits(c.to_bits() ^ cos_sign))
}

/// `out[i] = angles[i].sin_cos()` to within one ulp; `out` must be as long as `angles`.
pub(crate) fn sin_cos_into(angles: &[f64], out: &mut [(f64, f64)]) {
    assert_eq!(angles.len(), out.len(), "one (sin, cos) per angle");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 support was detected at run time.
        unsafe { avx2::sin_cos_into(angles, out) };
        return fix_up_large(angles, out);
    }
    sin_cos_into_portable(angles, out);
}

/// [`sin_cos_into`] for any CPU, angle by angle (the reference of the AVX2 path).
fn sin_cos_into_portable(angles: &[f64], out: &mut [(f64, f64)]) {
    for (o, &x) in out.iter_mut().zip(angles) {
        *o = sin_cos_reduced(x);
    }
    fix_up_large(angles, out);
}

/// libm's values where the reduction does not hold (also NaN and infinities).
fn fix_up_large(angles: &[f64], out: &mut [(f64, f64)]) {
    for (o, &x) in out.iter_mut().zip(angles) {
        if x.is_nan() || x.abs() > REDUCED_RANGE {
            *o = x.sin_cos();
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::*;

    /// [`sin_cos_reduced`] on four lanes, operation for operation.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lanes(x: __m256d) -> (__m256d, __m256d) {
        let splat = |v: f64| _mm256_set1_pd(v);
        let (add, sub, mul) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);
        let shifted = add(mul(x, splat(std::f64::consts::FRAC_2_PI)), splat(ROUNDING));
        let k = sub(shifted, splat(ROUNDING));
        let quadrant = _mm256_and_si256(_mm256_castpd_si256(shifted), _mm256_set1_epi64x(3));
        let r = sub(sub(sub(x, mul(k, splat(PIO2_1))), mul(k, splat(PIO2_2))), mul(k, splat(PIO2_2T)));
        let z = mul(r, r);
        let sin = {
            let inner = add(splat(S5), mul(z, splat(S6)));
            let tail = add(splat(S2), mul(z, add(splat(S3), mul(z, add(splat(S4), mul(z, inner))))));
            let full = add(r, mul(mul(z, r), add(splat(S1), mul(z, tail))));
            let magnitude = _mm256_andnot_pd(splat(-0.0), r);
            let tiny = _mm256_cmp_pd::<_CMP_LT_OQ>(magnitude, splat(9.3e-10));
            _mm256_blendv_pd(full, r, tiny)
        };
        let cos = {
            let w = mul(z, z);
            let low = mul(z, add(splat(C1), mul(z, add(splat(C2), mul(z, splat(C3))))));
            let high = mul(mul(w, w), add(splat(C4), mul(z, add(splat(C5), mul(z, splat(C6))))));
            let tail = add(low, high);
            let half = mul(splat(0.5), z);
            let one_minus = sub(splat(1.0), half);
            add(one_minus, add(sub(sub(splat(1.0), one_minus), half), mul(z, tail)))
        };
        let one = _mm256_set1_epi64x(1);
        let two = _mm256_set1_epi64x(2);
        let swap = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(quadrant, one), one));
        let (s, c) = (_mm256_blendv_pd(sin, cos, swap), _mm256_blendv_pd(cos, sin, swap));
        let sin_sign = _mm256_slli_epi64::<62>(_mm256_and_si256(quadrant, two));
        let cos_sign = _mm256_slli_epi64::<62>(_mm256_and_si256(_mm256_add_epi64(quadrant, one), two));
        (_mm256_xor_pd(s, _mm256_castsi256_pd(sin_sign)), _mm256_xor_pd(c, _mm256_castsi256_pd(cos_sign)))
    }

    /// Four angles at a time, the remainder padded; large angles are left to the caller.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sin_cos_into(angles: &[f64], out: &mut [(f64, f64)]) {
        for (x, o) in angles.chunks(4).zip(out.chunks_mut(4)) {
            let at = |lane: usize| x.get(lane).copied().unwrap_or(0.0);
            // SAFETY: AVX2 is enabled here; a full chunk is four readable elements. The
            // padded remainder is built in registers (a store then a wider load of it would
            // stall store forwarding).
            let input = unsafe {
                if x.len() == 4 {
                    _mm256_loadu_pd(x.as_ptr())
                } else {
                    _mm256_set_pd(at(3), at(2), at(1), at(0))
                }
            };
            // SAFETY: AVX2 is enabled here.
            let (s, c) = unsafe { lanes(input) };
            // (s0, c0, s1, c1) and (s2, c2, s3, c3): the tuples' layout.
            let (low, high) = (_mm256_unpacklo_pd(s, c), _mm256_unpackhi_pd(s, c));
            let first = _mm256_permute2f128_pd::<0x20>(low, high);
            let second = _mm256_permute2f128_pd::<0x31>(low, high);
            let mut pairs = [0.0; 8];
            // SAFETY: two four-element stores into an eight-element array.
            unsafe {
                _mm256_storeu_pd(pairs.as_mut_ptr(), first);
                _mm256_storeu_pd(pairs.as_mut_ptr().add(4), second);
            }
            for (lane, o) in o.iter_mut().enumerate() {
                *o = (pairs[2 * lane], pairs[2 * lane + 1]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (same-sign neighbours; 0 for equal values).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 { i64::MIN - bits } else { bits }
        };
        key(a).abs_diff(key(b))
    }

    fn worst_ulps(angles: &[f64]) -> u64 {
        let mut out = vec![(0.0, 0.0); angles.len()];
        sin_cos_into(angles, &mut out);
        angles
            .iter()
            .zip(&out)
            .map(|(x, (s, c))| {
                let (ls, lc) = x.sin_cos();
                ulps(*s, ls).max(ulps(*c, lc))
            })
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn within_one_ulp_of_libm_over_joint_ranges() {
        // A fixed-seed xorshift: one million angles in [−4π, 4π], every lane and remainder.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let angles: Vec<f64> = (0..1_000_003)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 * 8.0 * std::f64::consts::PI
                    - 4.0 * std::f64::consts::PI
            })
            .collect();
        assert!(worst_ulps(&angles) <= 1, "worst {} ulps", worst_ulps(&angles));
    }

    #[test]
    fn the_vector_path_is_the_portable_path_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut angles: Vec<f64> = (0..100_003)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                f64::from_bits(state) % 50.0
            })
            .filter(|x| x.is_finite())
            .collect();
        angles.extend([0.0, -0.0, 1e-12, -1e-12, 2e5, f64::NAN]);
        let mut fast = vec![(0.0, 0.0); angles.len()];
        let mut portable = fast.clone();
        sin_cos_into(&angles, &mut fast);
        sin_cos_into_portable(&angles, &mut portable);
        for ((x, a), b) in angles.iter().zip(&fast).zip(&portable) {
            let bits = |(s, c): &(f64, f64)| (s.to_bits(), c.to_bits());
            assert_eq!(bits(a), bits(b), "{x}");
        }
    }

    #[test]
    fn quadrant_boundaries_zeros_and_tiny_angles() {
        let mut angles = vec![0.0, -0.0, 1e-300, -1e-300, f64::MIN_POSITIVE, 1e-8, -1e-8];
        for k in -16..=16 {
            let edge = k as f64 * std::f64::consts::FRAC_PI_4;
            angles.extend([edge, edge.next_up(), edge.next_down()]);
        }
        assert!(worst_ulps(&angles) <= 1, "worst {} ulps", worst_ulps(&angles));
        let mut out = vec![(1.0, 1.0); 2];
        sin_cos_into(&[0.0, -0.0], &mut out);
        assert_eq!(out[1].0.to_bits(), (-0.0f64).to_bits(), "sin(−0) is −0");
        assert_eq!(out[0], (0.0, 1.0));
    }

    #[test]
    fn large_and_non_finite_angles_are_libm_s() {
        let angles = [1e5, 1e5_f64.next_up(), -3e7, 1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        let mut out = vec![(0.0, 0.0); angles.len()];
        sin_cos_into(&angles, &mut out);
        for (x, (s, c)) in angles.iter().zip(&out) {
            let (ls, lc) = x.sin_cos();
            if x.is_finite() {
                assert!(ulps(*s, ls) <= 1 && ulps(*c, lc) <= 1, "{x}: ({s}, {c}) against ({ls}, {lc})");
            } else {
                assert!(s.is_nan() && c.is_nan(), "{x}: ({s}, {c})");
            }
        }
    }
}
