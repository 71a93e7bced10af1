//! The sphere group in AVX2 intrinsics: the portable lane loop operation for operation (no
//! FMA), so the two agree bit for bit. Written out because LLVM stops vectorising the lane
//! loop once it is inlined into the integrator.

use std::arch::x86_64::*;

use super::{MIN_DISTANCE, PairTail, SphereLanes};

#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn groups<const N: u32>(
    groups: &[SphereLanes],
    y: [f64; 3],
    v: [f64; 3],
    beta: f64,
) -> Option<[f64; 3]> {
    let accumulated =
        accumulate::<N>(groups, y.map(|x| _mm256_set1_pd(x)), v.map(|x| _mm256_set1_pd(x)), beta)?;
    let (xy, zz) = reduce(&accumulated);
    Some([_mm_cvtsd_f64(xy), _mm_cvtsd_f64(_mm_unpackhi_pd(xy, xy)), _mm_cvtsd_f64(zz)])
}

/// [`groups`] from and to registers: `yy` and `vv` hold each axis in every lane, and the
/// sums come back as `[x, y, z, 0]`.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn groups_in_lanes<const N: u32>(
    groups: &[SphereLanes],
    yy: [__m256d; 3],
    vv: [__m256d; 3],
    beta: f64,
) -> Option<__m256d> {
    Some(in_lanes(&accumulate::<N>(groups, yy, vv, beta)?))
}

/// The lane-wise sums reduced ([`reduce`]) into `[x, y, z, 0]`.
#[target_feature(enable = "avx2")]
#[inline]
fn in_lanes(accumulated: &[__m256d; 3]) -> __m256d {
    let (xy, zz) = reduce(accumulated);
    _mm256_blend_pd::<0b1000>(_mm256_set_m128d(zz, xy), _mm256_setzero_pd())
}

/// The lane-wise sums of the pushing terms over the groups (`None` when no sphere
/// pushes).
#[target_feature(enable = "avx2")]
#[inline]
fn accumulate<const N: u32>(
    groups: &[SphereLanes],
    yy: [__m256d; 3],
    vv: [__m256d; 3],
    beta: f64,
) -> Option<[__m256d; 3]> {
    let mut accumulated = [_mm256_setzero_pd(); 3];
    let mut pushed = false;
    for group in groups {
        let approach = Approach::new(group, &yy, &vv);
        if approach.pushing() == 0 {
            continue; // moving away from all four: no push, no square root or division
        }
        pushed = true;
        approach.add_terms::<N>(group, &vv, beta, &mut accumulated);
    }
    pushed.then_some(accumulated)
}

/// [`accumulate`] for two states at once, group by group, so that their square roots
/// and divisions overlap (the integrator's two interleaved chains). A group is skipped
/// only when it pushes neither; the other state's terms are then masked to +0, and
/// adding +0 to a sum that started at +0 changes no bit. A last group of one or two
/// spheres is evaluated for both states in one register ([`PairTail`]).
#[target_feature(enable = "avx2")]
#[inline]
fn accumulate_pair<const N: u32>(
    groups: &[SphereLanes],
    tail: Option<&PairTail>,
    (yy_a, vv_a): ([__m256d; 3], [__m256d; 3]),
    (yy_b, vv_b): ([__m256d; 3], [__m256d; 3]),
    beta: f64,
) -> (Option<[__m256d; 3]>, Option<[__m256d; 3]>) {
    let (mut accumulated_a, mut accumulated_b) = ([_mm256_setzero_pd(); 3], [_mm256_setzero_pd(); 3]);
    let (mut pushed_a, mut pushed_b) = (false, false);
    let full = match tail {
        Some(_) => &groups[..groups.len() - 1],
        None => groups,
    };
    for group in full {
        let (a, b) = (Approach::new(group, &yy_a, &vv_a), Approach::new(group, &yy_b, &vv_b));
        let (pushes_a, pushes_b) = (a.pushing() != 0, b.pushing() != 0);
        if !(pushes_a || pushes_b) {
            continue;
        }
        pushed_a |= pushes_a;
        pushed_b |= pushes_b;
        a.add_terms::<N>(group, &vv_a, beta, &mut accumulated_a);
        b.add_terms::<N>(group, &vv_b, beta, &mut accumulated_b);
    }
    if let Some(tail) = tail {
        // Lanes [a's spheres, b's spheres]: each lane's inputs are its state's, each term
        // is computed as in the state's own group, and goes back to the lane it has there.
        let one = tail.count == 1;
        let mix = |a: &[__m256d; 3], b: &[__m256d; 3]| -> [__m256d; 3] {
            std::array::from_fn(|d| {
                if one {
                    _mm256_blend_pd::<0b1110>(a[d], b[d])
                } else {
                    _mm256_blend_pd::<0b1100>(a[d], b[d])
                }
            })
        };
        let vv = mix(&vv_a, &vv_b);
        let approach = Approach::new(&tail.lanes, &mix(&yy_a, &yy_b), &vv);
        let (own_a, own_b) = if one { (0b0001, 0b0010) } else { (0b0011, 0b1100) };
        let pushing = approach.pushing();
        let (pushes_a, pushes_b) = (pushing & own_a != 0, pushing & own_b != 0);
        if pushes_a || pushes_b {
            pushed_a |= pushes_a;
            pushed_b |= pushes_b;
            let terms = approach.terms::<N>(&tail.lanes, &vv, beta);
            let keep = _mm256_castsi256_pd(if one {
                _mm256_set_epi64x(0, 0, 0, -1)
            } else {
                _mm256_set_epi64x(0, 0, -1, -1)
            });
            for d in 0..3 {
                let b_in_place = if one {
                    _mm256_permute_pd::<0b0101>(terms[d])
                } else {
                    _mm256_permute2f128_pd::<0x01>(terms[d], terms[d])
                };
                accumulated_a[d] = _mm256_add_pd(accumulated_a[d], _mm256_and_pd(terms[d], keep));
                accumulated_b[d] = _mm256_add_pd(accumulated_b[d], _mm256_and_pd(b_in_place, keep));
            }
        }
    }
    (pushed_a.then_some(accumulated_a), pushed_b.then_some(accumulated_b))
}

/// One state against one group of four spheres: the offsets from the centres, the
/// velocity along them, and which lanes the hand moves towards.
struct Approach {
    r: [__m256d; 3],
    along: __m256d,
    towards: __m256d,
    weight: __m256d,
}

impl Approach {
    #[target_feature(enable = "avx2")]
    #[inline]
    fn new(group: &SphereLanes, yy: &[__m256d; 3], vv: &[__m256d; 3]) -> Self {
        let r: [__m256d; 3] = std::array::from_fn(|d| _mm256_sub_pd(fetch(&yy[d]), load(&group.centre[d])));
        let along = dot(&[fetch(&vv[0]), fetch(&vv[1]), fetch(&vv[2])], &r);
        let towards = _mm256_cmp_pd::<_CMP_LT_OQ>(along, _mm256_setzero_pd());
        Self { r, along, towards, weight: load(&group.weight) }
    }

    /// The lanes (a bit each) whose real sphere (weight ≠ 0, not padding) is approached.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn pushing(&self) -> i32 {
        let real = _mm256_cmp_pd::<_CMP_NEQ_OQ>(self.weight, _mm256_setzero_pd());
        _mm256_movemask_pd(_mm256_and_pd(self.towards, real))
    }

    /// Adds the group's pushing terms, lane-wise, to `accumulated`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn add_terms<const N: u32>(
        &self,
        group: &SphereLanes,
        vv: &[__m256d; 3],
        beta: f64,
        accumulated: &mut [__m256d; 3],
    ) {
        let terms = self.terms::<N>(group, vv, beta);
        for d in 0..3 {
            accumulated[d] = _mm256_add_pd(accumulated[d], terms[d]);
        }
    }

    /// The group's terms per axis and lane, +0 where the sphere does not push.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn terms<const N: u32>(&self, group: &SphereLanes, vv: &[__m256d; 3], beta: f64) -> [__m256d; 3] {
        let Self { r, along, towards, weight } = *self;
        let zero = _mm256_setzero_pd();
        let minimum = _mm256_set1_pd(MIN_DISTANCE);
        let rho = _mm256_sqrt_pd(dot(&r, &r));
        let p = _mm256_max_pd(_mm256_sub_pd(rho, load(&group.grown)), minimum);
        let q = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_mul_pd(rho, p));
        let (u, w) = (_mm256_mul_pd(p, q), _mm256_mul_pd(rho, q));
        let a = _mm256_mul_pd(_mm256_sub_pd(zero, along), u);
        let mut power = weight;
        for _ in 0..N {
            power = _mm256_mul_pd(power, a);
        }
        let radial = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(beta), u), w);
        let push = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(p, minimum), _mm256_mul_pd(w, w));
        let active = _mm256_and_pd(towards, _mm256_cmp_pd::<_CMP_GT_OQ>(rho, zero));
        std::array::from_fn(|d| {
            let an = _mm256_mul_pd(_mm256_mul_pd(a, r[d]), u);
            let bracket = _mm256_add_pd(
                _mm256_mul_pd(_mm256_add_pd(fetch(&vv[d]), an), radial),
                _mm256_mul_pd(an, push),
            );
            _mm256_and_pd(active, _mm256_mul_pd(power, bracket))
        })
    }
}

/// A state's broadcast axis (position or velocity), read from memory at every use. A pair
/// of states holds twelve of them, and with all twelve in registers across a group's
/// evaluation the register allocator spilled the chain's own temporaries instead (the
/// squared distance stored and reloaded before its square root, in `perf annotate`). A
/// volatile read is a plain load that the compiler may not keep in a register: the same
/// value, so the same bits. DMP class-1 batch at 1 kHz 186.7–192.8 → 182.5–185.0 µs, and
/// criterion's five spheres 183.6–185.0 → 178.7–179.2 µs, in alternating runs.
#[inline(always)]
fn fetch(v: &__m256d) -> __m256d {
    // SAFETY: `v` is a reference to an initialised, aligned `__m256d`.
    unsafe { std::ptr::read_volatile(v) }
}

#[target_feature(enable = "avx2")]
#[inline]
fn load(lanes: &[f64; 4]) -> __m256d {
    // SAFETY: each load reads the 4 elements of one lane array.
    unsafe { _mm256_loadu_pd(lanes.as_ptr()) }
}

/// (a0 b0 + a1 b1) + a2 b2, lane-wise: the scalar dot's order.
#[target_feature(enable = "avx2")]
#[inline]
fn dot(a: &[__m256d; 3], b: &[__m256d; 3]) -> __m256d {
    let xy = _mm256_add_pd(_mm256_mul_pd(a[0], b[0]), _mm256_mul_pd(a[1], b[1]));
    _mm256_add_pd(xy, _mm256_mul_pd(a[2], b[2]))
}

/// [`groups_in_lanes`] for two states at once ([`accumulate_pair`]).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn groups_in_lanes_pair<const N: u32>(
    groups: &[SphereLanes],
    tail: Option<&PairTail>,
    a: ([__m256d; 3], [__m256d; 3]),
    b: ([__m256d; 3], [__m256d; 3]),
    beta: f64,
) -> (Option<__m256d>, Option<__m256d>) {
    let (a, b) = accumulate_pair::<N>(groups, tail, a, b, beta);
    (a.map(|a| in_lanes(&a)), b.map(|b| in_lanes(&b)))
}

/// (l0 + l1) + (l2 + l3) per axis, as the portable sum, with two hadds: `[x, y]` and
/// `[z, z]`.
#[target_feature(enable = "avx2")]
#[inline]
fn reduce(accumulated: &[__m256d; 3]) -> (__m128d, __m128d) {
    let xy = _mm256_hadd_pd(accumulated[0], accumulated[1]);
    let zz = _mm256_hadd_pd(accumulated[2], accumulated[2]);
    let xy = _mm_add_pd(_mm256_castpd256_pd128(xy), _mm256_extractf128_pd::<1>(xy));
    let zz = _mm_add_pd(_mm256_castpd256_pd128(zz), _mm256_extractf128_pd::<1>(zz));
    (xy, zz)
}
