//! The sphere group in AVX2 intrinsics: the portable lane loop operation for operation (no
//! FMA), so the two agree bit for bit. Written out because LLVM stops vectorising the lane
//! loop once it is inlined into the integrator.

use std::arch::x86_64::*;

use super::{MIN_DISTANCE, SphereLanes};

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
        if !approach.pushes() {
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
/// adding +0 to a sum that started at +0 changes no bit.
#[target_feature(enable = "avx2")]
#[inline]
fn accumulate_pair<const N: u32>(
    groups: &[SphereLanes],
    (yy_a, vv_a): ([__m256d; 3], [__m256d; 3]),
    (yy_b, vv_b): ([__m256d; 3], [__m256d; 3]),
    beta: f64,
) -> (Option<[__m256d; 3]>, Option<[__m256d; 3]>) {
    let (mut accumulated_a, mut accumulated_b) = ([_mm256_setzero_pd(); 3], [_mm256_setzero_pd(); 3]);
    let (mut pushed_a, mut pushed_b) = (false, false);
    for group in groups {
        let (a, b) = (Approach::new(group, &yy_a, &vv_a), Approach::new(group, &yy_b, &vv_b));
        let (pushes_a, pushes_b) = (a.pushes(), b.pushes());
        if !(pushes_a || pushes_b) {
            continue;
        }
        pushed_a |= pushes_a;
        pushed_b |= pushes_b;
        a.add_terms::<N>(group, &vv_a, beta, &mut accumulated_a);
        b.add_terms::<N>(group, &vv_b, beta, &mut accumulated_b);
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
        let r: [__m256d; 3] = std::array::from_fn(|d| _mm256_sub_pd(yy[d], load(&group.centre[d])));
        let along = dot(vv, &r);
        let towards = _mm256_cmp_pd::<_CMP_LT_OQ>(along, _mm256_setzero_pd());
        Self { r, along, towards, weight: load(&group.weight) }
    }

    /// Whether some real sphere (weight ≠ 0, not padding) of the group is approached.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn pushes(&self) -> bool {
        let real = _mm256_cmp_pd::<_CMP_NEQ_OQ>(self.weight, _mm256_setzero_pd());
        _mm256_movemask_pd(_mm256_and_pd(self.towards, real)) != 0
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
        for d in 0..3 {
            let an = _mm256_mul_pd(_mm256_mul_pd(a, r[d]), u);
            let bracket =
                _mm256_add_pd(_mm256_mul_pd(_mm256_add_pd(vv[d], an), radial), _mm256_mul_pd(an, push));
            let term = _mm256_mul_pd(power, bracket);
            accumulated[d] = _mm256_add_pd(accumulated[d], _mm256_and_pd(active, term));
        }
    }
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
    a: ([__m256d; 3], [__m256d; 3]),
    b: ([__m256d; 3], [__m256d; 3]),
    beta: f64,
) -> (Option<__m256d>, Option<__m256d>) {
    let (a, b) = accumulate_pair::<N>(groups, a, b, beta);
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
