//! The plan as its exact cubic pieces ([`humotion_sdk::Piece`]): per leg and basis
//! interval, the segment spline's cubic in seconds from the interval's start. The planner's
//! dense samples are these pieces sampled ([`sample`]): by the SDK's sampler from the
//! written pieces, or, for a one-leg plan, straight from the knots with the same operations.

use humotion_sdk::{Piece, PieceBuffer, PlanError, PlanRequest, Sample};

use crate::model::GroupModel;
use crate::plan::{PlannedPath, orientation_rhs};

/// One group's combined knots (value and moment, lane-wise), as the knot maps write them.
type Knots = Vec<[[f64; 4]; 2]>;

/// One group's piece: start time (s) and the coefficients of `s^j`, lane-wise (three DoFs
/// and a zero lane).
type GroupPiece = (f64, [[f64; 4]; 4]);

/// The pieces of one group (three DoFs) of `path`'s spline over the legs `legs` (start
/// time, duration, τ-domain right-hand sides): one cubic per basis interval per leg, in
/// seconds from the interval's start.
fn group_pieces(
    group: &GroupModel,
    legs: impl Iterator<Item = (f64, f64, [[f64; 6]; 3])>,
    knots: &mut Vec<[[f64; 4]; 2]>,
    out: &mut Vec<GroupPiece>,
) {
    out.clear();
    let intervals = group.intervals();
    for (start, duration, rhs) in legs {
        group.combine_knots_affine(&rhs, knots);
        // u in [0, 1] on an interval of duration / intervals seconds: u = s · a.
        let a = intervals as f64 / duration;
        let step = duration / intervals as f64;
        out.extend(knots.windows(2).enumerate().map(|(k, w)| {
            let c = crate::model::interval_coefficients(&w[0], &w[1]);
            (start + k as f64 * step, in_seconds(c, a))
        }));
    }
}

/// Interval coefficients in u ∈ [0, 1] (`interval_coefficients`) as coefficients in
/// seconds from the interval's start, where u = s · a.
#[inline(always)]
fn in_seconds([c0, c1, c2, c3]: [[f64; 4]; 4], a: f64) -> [[f64; 4]; 4] {
    let scaled = |c: [f64; 4], f: f64| [c[0] * f, c[1] * f, c[2] * f, c[3] * f];
    [c0, scaled(c1, a), scaled(c2, a * a), scaled(c3, a * a * a)]
}

/// `c` (coefficients of `s^j`, lane-wise, about some start) re-expanded about a point `by`
/// seconds later: the same cubic, exact up to rounding (and exact for `by = 0`).
#[inline(always)]
fn shifted(c: &[[f64; 4]; 4], by: f64) -> [[f64; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for l in 0..4 {
        out[0][l] = c[0][l] + by * (c[1][l] + by * (c[2][l] + by * c[3][l]));
        out[1][l] = c[1][l] + by * (2.0 * c[2][l] + by * 3.0 * c[3][l]);
        out[2][l] = c[2][l] + by * 3.0 * c[3][l];
        out[3][l] = c[3][l];
    }
    out
}

/// Writes lanes 0..3 of `c` as DoFs `offset..offset + 3` of `piece`.
#[inline(always)]
fn write_group(piece: &mut Piece, offset: usize, c: &[[f64; 4]; 4]) {
    for (row, cj) in piece.coefficients.iter_mut().zip(c) {
        row[offset..offset + 3].copy_from_slice(&cj[..3]);
    }
}

/// A one-leg 6-DoF plan's pieces to write: the leg's start and interval (s), `scale` = the
/// position's and the orientation's intervals per second, and both groups' knots.
struct OneLeg<'a> {
    start: f64,
    step: f64,
    scale: (f64, f64),
    position: &'a [[[f64; 4]; 2]],
    orientation: &'a [[[f64; 4]; 2]],
}

/// `path`'s one leg, with both groups' knots combined into `position` and `orientation`,
/// where the plan is one leg of 6 DoFs on groups of the same intervals (every piece then
/// has the same breaks in both groups).
fn one_leg<'s>(
    groups: &[GroupModel],
    request: &PlanRequest,
    path: &PlannedPath,
    (position, orientation): (&'s mut Knots, &'s mut Knots),
) -> Option<OneLeg<'s>> {
    let ([leg], 6) = (path.segments.as_slice(), request.dof_count) else { return None };
    if groups[0].intervals() != groups[1].intervals() {
        return None;
    }
    groups[0].combine_knots_affine(&leg.tau_rhs(), position);
    groups[1].combine_knots_affine(&orientation_rhs(request), orientation);
    let intervals = groups[0].intervals();
    Some(OneLeg {
        start: leg.start_time,
        step: leg.duration / intervals as f64,
        scale: (intervals as f64 / leg.duration, intervals as f64 / request.duration),
        position,
        orientation,
    })
}

/// `path`'s dense samples at `request`'s times into `out`: bit for bit the samples of its
/// pieces ([`compact`]) by [`humotion_sdk::Pieces::sample_into`]. A one-leg 6-DoF plan on a
/// CPU with AVX2 and FMA is sampled straight from its knots, each piece's cubic in
/// registers for its samples and never written (the direct plan at 100 Hz has two samples
/// a piece, so writing the pieces and reading them back cost as much as the samples), and
/// with the sample times divided four at a time ahead of the walk: the direct 6-DoF plan
/// 6.0–6.2 → 4.7 µs (`cargo bench -p humotion-fpc --bench fpc -- direct`). Any other
/// plan's pieces are written into `pieces` first.
pub fn sample(
    groups: &[GroupModel],
    request: &PlanRequest,
    path: &PlannedPath,
    pieces: &mut Vec<Piece>,
    scratch: &mut CompactScratch,
    out: &mut [Sample],
) -> Result<(), PlanError> {
    #[cfg(target_arch = "x86_64")]
    if fused::available()
        && let Some(leg) =
            one_leg(groups, request, path, (&mut scratch.knots, &mut scratch.orientation_knots))
    {
        // SAFETY: AVX2 and FMA support was detected at run time.
        unsafe { fused::sample_into(&leg, request.duration, request.rate_hz, &mut scratch.times, out) };
        return Ok(());
    }
    compact(groups, request, path, pieces, scratch)?;
    // Valid by construction (one piece per basis interval, starts increasing, finite
    // coefficients from a checked basis): not read again (`Pieces::new` would).
    let view = humotion_sdk::Pieces::trusted(request.dof_count, pieces, request.duration)
        .ok_or_else(|| PlanError::Internal("the plan has no pieces".into()))?;
    view.sample_into(request.rate_hz, out);
    Ok(())
}

impl OneLeg<'_> {
    /// Writes the pieces, compiled for AVX2 where the CPU has it (the same operations:
    /// bit-identical).
    fn write(&self, pieces: &mut [Piece]) {
        #[cfg(target_arch = "x86_64")]
        if crate::model::kernels::has_avx2() {
            // SAFETY: AVX2 support was detected at run time.
            return unsafe { self.write_avx2(pieces) };
        }
        self.write_body(pieces)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn write_avx2(&self, pieces: &mut [Piece]) {
        self.write_body(pieces)
    }

    #[inline(always)]
    fn write_body(&self, pieces: &mut [Piece]) {
        let (a, b) = self.scale;
        let knots = self.position.windows(2).zip(self.orientation.windows(2));
        for (k, (piece, (p, o))) in pieces.iter_mut().zip(knots).enumerate() {
            piece.start = self.start + k as f64 * self.step;
            write_group(piece, 0, &in_seconds(crate::model::interval_coefficients(&p[0], &p[1]), a));
            write_group(piece, 3, &in_seconds(crate::model::interval_coefficients(&o[0], &o[1]), b));
        }
    }
}

/// Reusable buffers for [`compact`].
#[derive(Debug, Default)]
pub struct CompactScratch {
    knots: Knots,
    orientation_knots: Knots,
    position: Vec<GroupPiece>,
    orientation: Vec<GroupPiece>,
    /// The sample times of [`sample`]'s one-leg path.
    times: Vec<f64>,
}

/// Walks the merged breaks of the position's and the orientation's pieces (each ending at
/// `end`), calling `visit(start, position piece, orientation piece)` for every merged piece.
fn merged(
    position: &[GroupPiece],
    orientation: &[GroupPiece],
    end: f64,
    mut visit: impl FnMut(f64, &GroupPiece, &GroupPiece),
) {
    let start_of = |pieces: &[GroupPiece], k: usize| pieces.get(k).map_or(end, |p| p.0);
    let (mut i, mut j) = (0, 0);
    let mut from = 0.0_f64;
    while i < position.len() && j < orientation.len() {
        let to = start_of(position, i + 1).min(start_of(orientation, j + 1));
        if to > from {
            visit(from, &position[i], &orientation[j]);
        }
        from = to;
        if start_of(position, i + 1) <= to {
            i += 1;
        }
        if start_of(orientation, j + 1) <= to {
            j += 1;
        }
    }
}

/// `path` as cubic pieces into `out`: the position's per leg and interval and, for 6 DoFs,
/// the orientation's (one leg over the whole duration); where their breaks differ (several
/// legs) each piece is re-expanded about the merged breaks.
pub fn compact(
    groups: &[GroupModel],
    request: &PlanRequest,
    path: &PlannedPath,
    out: &mut dyn PieceBuffer,
    scratch: &mut CompactScratch,
) -> Result<(), PlanError> {
    if let Some(leg) = one_leg(groups, request, path, (&mut scratch.knots, &mut scratch.orientation_knots)) {
        // One leg over the whole motion: both groups' pieces share their breaks, and each
        // piece is written once, straight from the two groups' knots.
        leg.write(out.allocate(leg.position.len() - 1)?);
        return Ok(());
    }
    if request.dof_count == 3 {
        // Written straight into the output, leg by leg.
        let intervals = groups[0].intervals();
        let pieces = out.allocate(path.segments.len() * intervals)?;
        for (leg, pieces) in path.segments.iter().zip(pieces.chunks_exact_mut(intervals)) {
            groups[0].combine_knots_affine(&leg.tau_rhs(), &mut scratch.knots);
            let a = intervals as f64 / leg.duration;
            let step = leg.duration / intervals as f64;
            for (k, (piece, w)) in pieces.iter_mut().zip(scratch.knots.windows(2)).enumerate() {
                let c = in_seconds(crate::model::interval_coefficients(&w[0], &w[1]), a);
                piece.start = leg.start_time + k as f64 * step;
                for (row, cj) in piece.coefficients.iter_mut().zip(&c) {
                    *row = [cj[0], cj[1], cj[2], 0.0, 0.0, 0.0];
                }
            }
        }
        return Ok(());
    }
    let legs = path.segments.iter().map(|leg| (leg.start_time, leg.duration, leg.tau_rhs()));
    group_pieces(&groups[0], legs, &mut scratch.knots, &mut scratch.position);
    let position = &scratch.position;
    let orientation = std::iter::once((0.0, request.duration, orientation_rhs(request)));
    group_pieces(&groups[1], orientation, &mut scratch.knots, &mut scratch.orientation);
    let orientation = &scratch.orientation;
    let mut count = 0;
    merged(position, orientation, request.duration, |_, _, _| count += 1);
    let pieces = out.allocate(count)?;
    let mut next = pieces.iter_mut();
    merged(position, orientation, request.duration, |from, (p_start, p), (o_start, o)| {
        if let Some(piece) = next.next() {
            piece.start = from;
            write_group(piece, 0, &shifted(p, from - p_start));
            write_group(piece, 3, &shifted(o, from - o_start));
        }
    });
    Ok(())
}

/// [`sample`]'s one-leg path in AVX2 and FMA: [`OneLeg::write`]'s pieces and the SDK
/// sampler's walk over them, with each piece's two groups (`[x, y, z, 0]` lanes) in
/// registers. Every value comes from the same operations in the same order as the written
/// pieces sampled by the SDK (lane-wise `interval_coefficients`, `in_seconds`, the
/// sampler's 2 c₂, 3 c₃, 6 c₃ and its Horner chains in fused multiply-adds), so the samples
/// are bit-identical (tested).
#[cfg(target_arch = "x86_64")]
pub(crate) mod fused {
    use std::arch::x86_64::*;

    use humotion_sdk::Sample;

    use super::OneLeg;

    /// A sample as 19 numbers: t, then position, velocity and acceleration of six DoFs.
    const WORDS: usize = 19;
    const _: () = assert!(size_of::<Sample>() == WORDS * 8 && align_of::<Sample>() == 8);

    /// Whether this CPU runs the fused path (detected once by std, then a cached load).
    pub(crate) fn available() -> bool {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }

    /// One group's cubic on one interval, in seconds from its start, with the derived
    /// coefficients of its velocity and acceleration.
    #[derive(Clone, Copy)]
    struct Cubic {
        c: [__m256d; 4],
        twice_c2: __m256d,
        thrice_c3: __m256d,
        six_c3: __m256d,
    }

    /// The cubic between knots `left` and `right` (value, moment), scaled by `scale` =
    /// (a, a², a³) for u = s · a.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn cubic(left: &[[f64; 4]; 2], right: &[[f64; 4]; 2], scale: &[__m256d; 3]) -> Cubic {
        // SAFETY: each row has 4 elements, read unaligned.
        let load = |row: &[f64; 4]| unsafe { _mm256_loadu_pd(row.as_ptr()) };
        let (y0, m0, y1, m1) = (load(&left[0]), load(&left[1]), load(&right[0]), load(&right[1]));
        let times = |k: f64, v| _mm256_mul_pd(_mm256_set1_pd(k), v);
        let sub = |a, b| _mm256_sub_pd(a, b);
        // `interval_coefficients`: c₁ = y₁ − y₀ − 2 m₀ − m₁, c₂ = 3 m₀, c₃ = m₁ − m₀.
        let c1 = sub(sub(sub(y1, y0), times(2.0, m0)), m1);
        let (c2, c3) = (times(3.0, m0), sub(m1, m0));
        // `in_seconds`, then the sampler's preparation.
        let c = [y0, _mm256_mul_pd(c1, scale[0]), _mm256_mul_pd(c2, scale[1]), _mm256_mul_pd(c3, scale[2])];
        Cubic { c, twice_c2: times(2.0, c[2]), thrice_c3: times(3.0, c[3]), six_c3: times(6.0, c[3]) }
    }

    /// Writes the sample at `t` (`s` into both groups' pieces) to `out[0..19]`, and one
    /// number more: each group's four lanes are stored whole, the position's zero lane under
    /// the orientation's first and the orientation's under the next array's first, so the
    /// last store also writes `out[19]`.
    ///
    /// # Safety
    /// `out[0..20]` must be writable; the CPU must support AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn write(position: &Cubic, orientation: &Cubic, t: f64, s: f64, out: *mut f64) {
        let s = _mm256_set1_pd(s);
        let [p, o] = [position, orientation].map(|g| {
            let [c0, c1, c2, c3] = g.c;
            [
                _mm256_fmadd_pd(_mm256_fmadd_pd(_mm256_fmadd_pd(c3, s, c2), s, c1), s, c0),
                _mm256_fmadd_pd(_mm256_fmadd_pd(g.thrice_c3, s, g.twice_c2), s, c1),
                _mm256_fmadd_pd(g.six_c3, s, g.twice_c2),
            ]
        });
        // SAFETY: the caller provides 20 writable numbers; the stores are in this order so
        // that each overwrites the spilled lane of the one before.
        unsafe {
            *out = t;
            for (row, (p, o)) in p.into_iter().zip(o).enumerate() {
                _mm256_storeu_pd(out.add(1 + 6 * row), p);
                _mm256_storeu_pd(out.add(4 + 6 * row), o);
            }
        }
    }

    /// The samples of `leg`'s pieces at `rate_hz` over `[start, end]` into `out`, the last
    /// at `end`: the SDK sampler's walk (`sample_body` in `humotion_sdk::piecewise`).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn sample_into(
        leg: &OneLeg<'_>,
        end: f64,
        rate_hz: f64,
        times: &mut Vec<f64>,
        out: &mut [Sample],
    ) {
        let Some(last_index) = out.len().checked_sub(1) else { return };
        let last_piece = leg.position.len() - 2;
        // As `OneLeg::write` has it. Through i64 (the same value: k is far below 2⁶³), the
        // conversion is one instruction instead of five on the path to every sample's `s`.
        let piece_start = |k: usize| leg.start + k as i64 as f64 * leg.step;
        let start = piece_start(0);
        // Every time first, four divisions at a time, so that the walk's branches and
        // evaluations do not wait for a division each.
        times.resize(last_index.next_multiple_of(4), 0.0);
        let (start_v, rate_v) = (_mm256_set1_pd(start), _mm256_set1_pd(rate_hz));
        let mut index = _mm256_set_pd(3.0, 2.0, 1.0, 0.0);
        for chunk in times.chunks_exact_mut(4) {
            let t = _mm256_add_pd(start_v, _mm256_div_pd(index, rate_v));
            // SAFETY: the chunk has 4 elements.
            unsafe { _mm256_storeu_pd(chunk.as_mut_ptr(), t) };
            index = _mm256_add_pd(index, _mm256_set1_pd(4.0));
        }
        let times = &times[..last_index];
        let scales = |a: f64| [a, a * a, a * a * a].map(|v| _mm256_set1_pd(v));
        let (position_scale, orientation_scale) = (scales(leg.scale.0), scales(leg.scale.1));
        let piece = |k: usize| {
            (
                cubic(&leg.position[k], &leg.position[k + 1], &position_scale),
                cubic(&leg.orientation[k], &leg.orientation[k + 1], &orientation_scale),
            )
        };
        let base = out.as_mut_ptr().cast::<f64>();
        let mut i = 0;
        for k in 0..=last_piece {
            let next = if k == last_piece { f64::INFINITY } else { piece_start(k + 1) };
            if i == last_index || times[i] >= next {
                continue;
            }
            let (p, o) = piece(k);
            let from = piece_start(k);
            while i < last_index {
                let t = times[i];
                if t >= next {
                    break;
                }
                // SAFETY: sample i < last_index is followed by sample i + 1, whose time (the
                // spilled number) is written after; the features are enabled here.
                unsafe { write(&p, &o, t, t - from, base.add(i * WORDS)) };
                i += 1;
            }
        }
        // The last sample, at the end, through a buffer with room for the spilled number.
        let (p, o) = piece(last_piece);
        let mut last = [0.0; WORDS + 1];
        // SAFETY: `last` has the 20 numbers; the features are enabled here.
        unsafe { write(&p, &o, end, end - piece_start(last_piece), last.as_mut_ptr()) };
        let sample = &mut out[last_index];
        sample.t = last[0];
        sample.position.copy_from_slice(&last[1..7]);
        sample.velocity.copy_from_slice(&last[7..13]);
        sample.acceleration.copy_from_slice(&last[13..19]);
    }
}
