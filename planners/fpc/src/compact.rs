//! The plan as its exact cubic pieces ([`humotion_sdk::PiecewiseCubic`]): the same
//! polynomials [`crate::plan::sample`] evaluates, written out instead of sampled.

use humotion_sdk::PlanRequest;

use crate::model::GroupModel;
use crate::plan::{PlannedPath, orientation_rhs};

/// The pieces of one group (three DoFs) of `path`'s spline over the legs `legs` (start
/// time, duration, τ-domain right-hand sides): one cubic per basis interval per leg, in
/// seconds from the interval's start. Returns (break, coefficients of the three DoFs).
fn group_pieces(
    group: &GroupModel,
    legs: impl Iterator<Item = (f64, f64, [[f64; 6]; 3])>,
    end: f64,
    knots: &mut Vec<[[f64; 4]; 2]>,
    out: &mut Vec<(f64, [[f64; 4]; 3])>,
) {
    out.clear();
    let intervals = group.intervals();
    for (start, duration, rhs) in legs {
        group.combine_knots(&group.lane_weights(&rhs), knots);
        // u in [0, 1] on an interval of duration / intervals seconds: u = s · a.
        let a = intervals as f64 / duration;
        for k in 0..intervals {
            let c = crate::model::interval_coefficients(&knots[k], &knots[k + 1]);
            let coefficients =
                std::array::from_fn(|d| [c[0][d], c[1][d] * a, c[2][d] * a * a, c[3][d] * a * a * a]);
            out.push((start + k as f64 * duration / intervals as f64, coefficients));
        }
    }
    out.push((end, [[0.0; 4]; 3]));
}

/// `c` (in s = t − from) re-expanded about `to`: the same cubic, exact up to rounding.
fn shifted(c: [f64; 4], by: f64) -> [f64; 4] {
    let value = c[0] + by * (c[1] + by * (c[2] + by * c[3]));
    let slope = c[1] + by * (2.0 * c[2] + by * 3.0 * c[3]);
    let half_curvature = c[2] + by * 3.0 * c[3];
    [value, slope, half_curvature, c[3]]
}

/// Reusable buffers for [`compact`].
#[derive(Debug, Default)]
pub struct CompactScratch {
    knots: Vec<[[f64; 4]; 2]>,
    position: Vec<(f64, [[f64; 4]; 3])>,
    orientation: Vec<(f64, [[f64; 4]; 3])>,
}

/// `path` as cubic pieces: the position's per leg and interval and, for 6 DoFs, the
/// orientation's (one leg over the whole duration); where their breaks differ (several
/// legs) each piece is re-expanded about the merged breaks. The same polynomials
/// [`crate::plan::sample`] evaluates: the two agree to rounding.
pub fn compact(
    groups: &[GroupModel],
    request: &PlanRequest,
    path: &PlannedPath,
    out: &mut humotion_sdk::PiecewiseCubic,
    scratch: &mut CompactScratch,
) -> Result<(), humotion_sdk::PiecewiseError> {
    let legs = path.segments.iter().map(|leg| (leg.start_time, leg.duration, leg.tau_rhs()));
    group_pieces(&groups[0], legs, request.duration, &mut scratch.knots, &mut scratch.position);
    out.reset(request.dof_count)?;
    if request.dof_count == 3 {
        for w in scratch.position.windows(2) {
            out.push(w[0].0, w[1].0, &w[0].1)?;
        }
        return Ok(());
    }
    let orientation = std::iter::once((0.0, request.duration, orientation_rhs(request)));
    group_pieces(&groups[1], orientation, request.duration, &mut scratch.knots, &mut scratch.orientation);
    let (position, orientation) = (&scratch.position, &scratch.orientation);
    let (mut i, mut j) = (0, 0);
    let mut from = 0.0;
    while i + 1 < position.len() && j + 1 < orientation.len() {
        let to = position[i + 1].0.min(orientation[j + 1].0);
        let mut piece = [[0.0; 4]; 6];
        for d in 0..3 {
            piece[d] = shifted(position[i].1[d], from - position[i].0);
            piece[3 + d] = shifted(orientation[j].1[d], from - orientation[j].0);
        }
        if to > from {
            out.push(from, to, &piece)?;
        }
        from = to;
        if position[i + 1].0 <= to {
            i += 1;
        }
        if orientation[j + 1].0 <= to {
            j += 1;
        }
    }
    Ok(())
}
