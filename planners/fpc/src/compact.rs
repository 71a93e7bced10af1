//! The plan as its exact cubic pieces ([`humotion_sdk::Piece`]): per leg and basis
//! interval, the segment spline's cubic in seconds from the interval's start. The planner's
//! dense samples are these pieces sampled (`FpcPlanner::plan`).

use humotion_sdk::{Piece, PieceBuffer, PlanError, PlanRequest};

use crate::model::GroupModel;
use crate::plan::{PlannedPath, orientation_rhs};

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
    knots: Vec<[[f64; 4]; 2]>,
    orientation_knots: Vec<[[f64; 4]; 2]>,
    position: Vec<GroupPiece>,
    orientation: Vec<GroupPiece>,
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
    if let ([leg], 6) = (path.segments.as_slice(), request.dof_count)
        && groups[0].intervals() == groups[1].intervals()
    {
        // One leg over the whole motion: both groups' pieces share their breaks, and each
        // piece is written once, straight from the two groups' knots.
        groups[0].combine_knots_affine(&leg.tau_rhs(), &mut scratch.knots);
        groups[1].combine_knots_affine(&orientation_rhs(request), &mut scratch.orientation_knots);
        let intervals = groups[0].intervals();
        let (a, b) = (intervals as f64 / leg.duration, intervals as f64 / request.duration);
        let step = leg.duration / intervals as f64;
        let pieces = out.allocate(intervals)?;
        let one_leg = OneLeg {
            start: leg.start_time,
            step,
            scale: (a, b),
            position: &scratch.knots,
            orientation: &scratch.orientation_knots,
        };
        one_leg.write(pieces);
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
