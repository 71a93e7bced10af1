//! The clearance of a sampled trajectory among obstacles that stand still, as the host
//! checks every plan before it accepts it: at 1 kHz a 5 s reach is 5000 segments.
//!
//! [`ObstacleSet::polyline_clearance`] walks segment by segment and, in each, obstacle by
//! obstacle through [`ObstacleSet::segment_signed_distance_to`]; against five spheres at
//! 1 kHz that took 0.73 ms, three times the DMP's planning and nine times the fPC's. Here
//! each obstacle's closest approach is found on its own, the spheres four at a time in
//! fixed lanes that share each segment's direction and length, with the same operations per
//! segment and sphere as the walk. The closest approaches are then combined in the walk's
//! order (the smallest distance; on a tie the earliest segment, then the lowest obstacle),
//! so the answer is the walk's, bit for bit (tested against it).
//!
//! Segments that provably stay farther from an obstacle than an upper bound of the answer
//! are not evaluated ([`SKIP_MARGIN`], [`UPPER_BOUND_STRIDE`]): at 1 kHz most are. Five
//! spheres take 27 µs instead of 112 (a group of four is skipped whole for as long as the
//! path stays beyond each of its spheres' reach); a box and a capsule, whose segments each
//! take a golden-section search of some 60 distance queries, 0.59 ms instead of 47 (one
//! query at a point clears the path for as far as its distance exceeds the bound).

use humotion_sdk::Sample;

use crate::{ObstacleSet, PathClearance, Point3, dot, sub};

/// Spheres evaluated side by side.
const LANES: usize = 4;

/// How much farther than the closest approach (m) a segment must provably stay from a
/// sphere for its exact distance to be skipped. Any point of segment a→b is within
/// L = ‖b − a‖ of a, so its distance from the centre is at least ‖c − a‖ − L. A segment
/// whose bound exceeds, by this margin, either the sphere's closest approach so far or an
/// upper bound of the whole path's ([`UPPER_BOUND_STRIDE`]) cannot give the answer (nor
/// tie with it), so the answer is the full walk's. The margin covers the bound's rounding
/// (about 1e-16 of the coordinates) many times over; at 1 kHz a segment is a fraction of a
/// millimetre and most are skipped.
const SKIP_MARGIN: f64 = 1e-6;

/// Every how many samples the hand's distance from each sphere is taken before the walk:
/// the smallest is an upper bound of the path's clearance from the spheres (the walk's
/// answer is at most a point's distance), which lets the walk skip the segments that stay
/// farther than it from a sphere, from the first segment on.
const UPPER_BOUND_STRIDE: usize = 16;

/// An upper bound of ‖v‖ without a square root (‖v‖₁ ≥ ‖v‖₂).
fn length_bound(v: Point3) -> f64 {
    v[0].abs() + v[1].abs() + v[2].abs()
}

/// The smallest of the lanes' margins (how far the path may go and stay farther from each
/// sphere than it needs to be looked at), −∞ if one is NaN: the path length along which a
/// group of spheres is skipped whole.
fn smallest(margins: [f64; LANES]) -> f64 {
    if margins.iter().any(|m| m.is_nan()) {
        return f64::NEG_INFINITY;
    }
    margins.into_iter().fold(f64::INFINITY, f64::min)
}

/// One obstacle's closest approach: its signed distance, the index of the point that ends
/// the segment (0 for the first point alone) and the fraction along it.
#[derive(Debug, Clone, Copy)]
struct Approach {
    distance: f64,
    point: usize,
    fraction: f64,
}

impl Approach {
    const NONE: Self = Self { distance: f64::INFINITY, point: usize::MAX, fraction: 0.0 };
}

fn position(sample: &Sample) -> Point3 {
    [sample.position[0], sample.position[1], sample.position[2]]
}

impl ObstacleSet {
    /// [`ObstacleSet::polyline_clearance`] of the samples' hand positions (their first three
    /// DoFs), with the same answer.
    pub(crate) fn still_trajectory_clearance(&self, samples: &[Sample]) -> Option<PathClearance> {
        let first = samples.first()?;
        if self.items.is_empty() {
            return None;
        }
        // The walk keeps its first value (point 0, obstacle 0) unless a smaller one comes:
        // a NaN there is never replaced, and elsewhere never taken.
        let (distance, _) = self.segment_signed_distance_to(0, position(first), position(first));
        let mut best = PathClearance { distance, obstacle: 0, segment: 0, fraction: 0.0 };
        // The walk's order: by point (points 0 and 1 both end segment 0), then obstacle.
        let mut best_point = 0;
        let mut offer = |obstacle: usize, approach: Approach| {
            let earlier = (approach.point, obstacle) < (best_point, best.obstacle);
            if approach.distance < best.distance || (approach.distance == best.distance && earlier) {
                let fraction = if approach.point == 0 { 0.0 } else { approach.fraction };
                let segment = approach.point.saturating_sub(1);
                best = PathClearance { distance: approach.distance, obstacle, segment, fraction };
                best_point = approach.point;
            }
        };
        let bound = spheres_bound(&self.spheres, samples).min(self.others_bound(samples));
        for (spheres, indices) in self.spheres.chunks(LANES).zip(self.sphere_indices.chunks(LANES)) {
            let approaches = spheres_closest(spheres, samples, bound);
            for (&obstacle, &approach) in indices.iter().zip(&approaches) {
                if approach.point != usize::MAX {
                    offer(obstacle, approach);
                }
            }
        }
        for &obstacle in &self.others {
            // Each segment's closest point is a golden-section search of some 60 distance
            // queries; the signed distance changes no faster than the hand moves, so from a
            // point at distance d the path stays beyond `threshold` for d − threshold of its
            // length, and those segments are skipped (one query for many of them).
            let mut closest = Approach::NONE;
            let mut a = position(first);
            let mut slack = f64::NEG_INFINITY; // path length from a still provably beyond
            for (point, sample) in samples.iter().enumerate() {
                let b = position(sample);
                let length = length_bound(sub(b, a));
                if slack <= length {
                    let threshold = closest.distance.min(bound);
                    slack = self.signed_distance_to(obstacle, a) - threshold - SKIP_MARGIN;
                }
                if slack <= length {
                    let (distance, fraction) = self.segment_signed_distance_to(obstacle, a, b);
                    if distance < closest.distance {
                        closest = Approach { distance, point, fraction };
                    }
                }
                slack -= length; // now from b
                a = b;
            }
            if closest.point != usize::MAX {
                offer(obstacle, closest);
            }
        }
        Some(best)
    }

    /// [`spheres_bound`] for the obstacles that are not spheres: the smallest signed
    /// distance from any of them of every [`UPPER_BOUND_STRIDE`]th sample and the last.
    fn others_bound(&self, samples: &[Sample]) -> f64 {
        let Some(last) = samples.last() else { return f64::INFINITY };
        let mut bound = f64::INFINITY;
        for &obstacle in &self.others {
            for sample in samples.iter().step_by(UPPER_BOUND_STRIDE).chain([last]) {
                let distance = self.signed_distance_to(obstacle, position(sample));
                if distance.is_nan() {
                    return f64::INFINITY;
                }
                bound = bound.min(distance);
            }
        }
        bound
    }
}

/// The smallest distance from any of `spheres` (`[x, y, z, r]`) of every
/// [`UPPER_BOUND_STRIDE`]th sample and the last: an upper bound of the path's clearance
/// from them. Infinite when there is none or a distance is NaN (then nothing is skipped
/// for it).
fn spheres_bound(spheres: &[[f64; 4]], samples: &[Sample]) -> f64 {
    let Some(last) = samples.last() else { return f64::INFINITY };
    let mut bound = f64::INFINITY;
    for &[x, y, z, radius] in spheres {
        // By the squared distance from the centre, one square root a sphere.
        let mut closest2 = f64::INFINITY;
        for sample in samples.iter().step_by(UPPER_BOUND_STRIDE).chain([last]) {
            let d = sub([x, y, z], position(sample));
            let d2 = dot(d, d);
            if d2.is_nan() {
                return f64::INFINITY;
            }
            closest2 = closest2.min(d2);
        }
        bound = bound.min(closest2.sqrt() - radius);
    }
    bound
}

/// The closest approach of the polyline through `samples` to each of up to [`LANES`]
/// spheres (`[x, y, z, r]`); the lanes past `spheres.len()` are padding. In AVX2 where the
/// CPU has it (the same operations: the same bits). A sphere's segments that provably stay
/// farther from it than its closest approach so far or than `bound` (an upper bound of the
/// path's clearance, [`spheres_bound`]) are skipped ([`SKIP_MARGIN`]): where its closest
/// approach is farther than `bound`, it may be that of a skipped segment's neighbour or
/// none, and it cannot be the answer.
fn spheres_closest(spheres: &[[f64; 4]], samples: &[Sample], bound: f64) -> [Approach; LANES] {
    // Padding: a point sphere far away, finite in every operation.
    let sphere = |lane: usize| spheres.get(lane).copied().unwrap_or([1e6, 1e6, 1e6, 0.0]);
    let lanes: [[f64; LANES]; 4] = std::array::from_fn(|k| std::array::from_fn(|lane| sphere(lane)[k]));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 support was detected at run time.
        return unsafe { avx2::spheres_closest(&lanes, samples, bound) };
    }
    spheres_closest_portable(&lanes, samples, bound)
}

/// [`spheres_closest`] on any CPU, for the spheres as `[x, y, z, r]` rows of lanes.
fn spheres_closest_portable(lanes: &[[f64; LANES]; 4], samples: &[Sample], bound: f64) -> [Approach; LANES] {
    let centre: [Point3; LANES] =
        std::array::from_fn(|lane| [lanes[0][lane], lanes[1][lane], lanes[2][lane]]);
    let mut closest = [Approach::NONE; LANES];
    let Some(first) = samples.first() else { return closest };
    let mut a = position(first);
    let mut slack = f64::NEG_INFINITY; // path length from a along which no lane needs a look
    for (point, sample) in samples.iter().enumerate() {
        let b = position(sample);
        // `segment_signed_distance_to`'s sphere case, its direction and length shared.
        let ab = sub(b, a);
        let length = length_bound(ab);
        if slack > length {
            slack -= length;
            a = b;
            continue;
        }
        let len2 = dot(ab, ab);
        let mut margins = [0.0; LANES];
        for lane in 0..LANES {
            let from_a = sub(centre[lane], a);
            // The AVX2 build's operations, in its order (both skip the same segments).
            let reach = (lanes[3][lane] + SKIP_MARGIN) + closest[lane].distance.min(bound);
            margins[lane] = dot(from_a, from_a).sqrt() - reach;
            if margins[lane] > length {
                continue; // farther than it needs to be looked at, all along the segment
            }
            let s = if len2 > 0.0 { (dot(from_a, ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let at = [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]];
            let d = sub(centre[lane], at);
            let distance = dot(d, d).sqrt() - lanes[3][lane];
            if distance < closest[lane].distance {
                closest[lane] = Approach { distance, point, fraction: s };
            }
        }
        slack = smallest(margins) - length;
        a = b;
    }
    closest
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use humotion_sdk::Sample;

    use super::{Approach, LANES, SKIP_MARGIN, length_bound, position, smallest};
    use crate::{dot, sub};

    /// [`super::spheres_closest_portable`] with the four spheres in one register per
    /// coordinate: each operation of the scalar lane loop, in its order (no FMA), and the
    /// clamp and the choice as the scalar ones treat NaN.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn spheres_closest(
        lanes: &[[f64; LANES]; 4],
        samples: &[Sample],
        bound: f64,
    ) -> [Approach; LANES] {
        // SAFETY: each row is four f64.
        let load = |row: &[f64; LANES]| unsafe { _mm256_loadu_pd(row.as_ptr()) };
        let (cx, cy, cz, radius) = (load(&lanes[0]), load(&lanes[1]), load(&lanes[2]), load(&lanes[3]));
        let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
        let mut distance = _mm256_set1_pd(f64::INFINITY);
        let (mut point, mut fraction) = (_mm256_set1_pd(-1.0), zero);
        let Some(first) = samples.first() else { return [Approach::NONE; LANES] };
        let mut a = position(first);
        let radius_margin = _mm256_add_pd(radius, _mm256_set1_pd(SKIP_MARGIN));
        // radius + margin + min(best, bound), lane by lane ([`SKIP_MARGIN`]); best starts
        // infinite and `bound` is never NaN, so the minimum starts as `bound`.
        let bound = _mm256_set1_pd(bound);
        let mut reach = _mm256_add_pd(radius_margin, bound);
        let mut slack = f64::NEG_INFINITY; // as in the portable loop
        for (index, sample) in samples.iter().enumerate() {
            let b = position(sample);
            let ab = sub(b, a);
            let length = length_bound(ab);
            if slack > length {
                slack -= length;
                a = b;
                continue;
            }
            let [ax, ay, az] = a.map(|x| _mm256_set1_pd(x));
            let (add, mul) = (_mm256_add_pd, _mm256_mul_pd);
            let (ex, ey, ez) = (_mm256_sub_pd(cx, ax), _mm256_sub_pd(cy, ay), _mm256_sub_pd(cz, az));
            let from_a2 = add(add(mul(ex, ex), mul(ey, ey)), mul(ez, ez));
            let margin = _mm256_sub_pd(_mm256_sqrt_pd(from_a2), reach);
            let far = _mm256_cmp_pd::<_CMP_GT_OQ>(margin, _mm256_set1_pd(length));
            let mut margins = [0.0; LANES];
            // SAFETY: four writable f64.
            unsafe { _mm256_storeu_pd(margins.as_mut_ptr(), margin) };
            slack = smallest(margins) - length;
            if _mm256_movemask_pd(far) == 0b1111 {
                a = b;
                continue; // every sphere farther than it needs to be looked at
            }
            let len2 = dot(ab, ab);
            let [abx, aby, abz] = ab.map(|x| _mm256_set1_pd(x));
            let along = add(add(mul(ex, abx), mul(ey, aby)), mul(ez, abz));
            // f64::clamp(0, 1): max and min return their second operand when either is NaN,
            // so a NaN passes through as it does there; -0 stays -0.
            let s = _mm256_min_pd(one, _mm256_max_pd(zero, _mm256_div_pd(along, _mm256_set1_pd(len2))));
            let s = if len2 > 0.0 { s } else { zero };
            let (dx, dy, dz) = (
                _mm256_sub_pd(cx, add(ax, mul(s, abx))),
                _mm256_sub_pd(cy, add(ay, mul(s, aby))),
                _mm256_sub_pd(cz, add(az, mul(s, abz))),
            );
            let d = _mm256_sub_pd(_mm256_sqrt_pd(add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz))), radius);
            // A lane that is far skips the segment, as the portable lane loop does.
            let closer = _mm256_andnot_pd(far, _mm256_cmp_pd::<_CMP_LT_OQ>(d, distance));
            distance = _mm256_blendv_pd(distance, d, closer);
            fraction = _mm256_blendv_pd(fraction, s, closer);
            point = _mm256_blendv_pd(point, _mm256_set1_pd(index as f64), closer);
            reach = _mm256_add_pd(radius_margin, _mm256_min_pd(distance, bound));
            a = b;
        }
        let mut rows = [[0.0; LANES]; 3];
        // SAFETY: each row is four writable f64.
        unsafe {
            _mm256_storeu_pd(rows[0].as_mut_ptr(), distance);
            _mm256_storeu_pd(rows[1].as_mut_ptr(), point);
            _mm256_storeu_pd(rows[2].as_mut_ptr(), fraction);
        }
        // Point indices are exact in f64 (below 2⁵³); -1 is none.
        std::array::from_fn(|lane| match rows[1][lane] {
            p if p >= 0.0 => Approach { distance: rows[0][lane], point: p as usize, fraction: rows[2][lane] },
            _ => Approach::NONE,
        })
    }
}

#[cfg(test)]
mod tests {
    use humotion_sdk::{Obstacle, Sample};

    use crate::ObstacleSet;

    /// A small deterministic generator (xorshift), uniform in [0, 1).
    struct Uniform(u64);

    impl Uniform {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }

        fn point(&mut self, scale: f64) -> [f64; 3] {
            std::array::from_fn(|_| scale * (2.0 * self.next() - 1.0))
        }
    }

    fn samples(points: &[[f64; 3]]) -> Vec<Sample> {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut sample = Sample { t: i as f64 * 1e-3, ..Sample::default() };
                sample.position[..3].copy_from_slice(p);
                sample
            })
            .collect()
    }

    /// The walk's answer ([`ObstacleSet::polyline_clearance`]) and the fast one's, which
    /// must be the same to the bit.
    fn both(
        set: &ObstacleSet,
        points: &[[f64; 3]],
    ) -> (Option<crate::PathClearance>, Option<crate::PathClearance>) {
        (set.polyline_clearance(points.iter().copied()), set.trajectory_clearance(&samples(points), 0.0, &[]))
    }

    #[test]
    fn the_lanes_find_the_walks_closest_point_for_any_mix_of_obstacles() {
        let mut random = Uniform(0x9e37_79b9_7f4a_7c15);
        let mut inside = 0;
        for case in 0..400 {
            let spheres = [1, 3, 4, 5, 8, 9][case % 6];
            let mut list: Vec<Obstacle> = (0..spheres)
                .map(|_| Obstacle::Sphere { center: random.point(0.5), radius: 0.05 + 0.2 * random.next() })
                .collect();
            if case % 3 == 0 {
                // Other shapes among the spheres, at several places in the list.
                let capsule = Obstacle::Capsule { a: random.point(0.5), b: random.point(0.5), radius: 0.05 };
                list.insert(case % list.len(), capsule);
                let half = [0.1, 0.05, 0.2];
                let rotation = [random.next(), random.next(), random.next()];
                list.push(Obstacle::Box {
                    center: random.point(0.5),
                    half_extents: half,
                    rotation_rpy: rotation,
                });
            }
            if case % 7 == 0 {
                list.push(list[0].clone()); // two obstacles at the same distance everywhere
            }
            let set = ObstacleSet::new(&list).unwrap();
            // Paths of 1 to 60 points, some standing still for a while (zero-length segments),
            // and every fifth one dense, as at 1 kHz (2000 steps of half a millimetre: most
            // segments are then skipped as provably farther than the closest approach so far).
            let (count, stride) = if case % 5 == 4 { (2000, 0.0005) } else { (1 + case % 60, 0.15) };
            let mut points = vec![random.point(0.8)];
            while points.len() < count {
                let last = points[points.len() - 1];
                let step = random.point(stride);
                let still = random.next() < 0.1;
                points.push(if still { last } else { std::array::from_fn(|d| last[d] + step[d]) });
            }
            let (walk, lanes) = both(&set, &points);
            assert_eq!(walk, lanes, "case {case}: {} obstacles, {count} points", list.len());
            // The portable lanes too, where the best build is AVX2.
            let bound = super::spheres_bound(&set.spheres, &samples(&points));
            for chunk in set.spheres.chunks(super::LANES) {
                let rows =
                    std::array::from_fn(|k| std::array::from_fn(|l| chunk.get(l).map_or(0.0, |s| s[k])));
                let (fast, portable) = (
                    super::spheres_closest(chunk, &samples(&points), bound),
                    super::spheres_closest_portable(&rows, &samples(&points), bound),
                );
                for (f, p) in fast.iter().zip(&portable).take(chunk.len()) {
                    assert_eq!(
                        (f.distance.to_bits(), f.point, f.fraction.to_bits()),
                        (p.distance.to_bits(), p.point, p.fraction.to_bits()),
                        "case {case}"
                    );
                }
            }
            inside += usize::from(walk.is_some_and(|c| c.distance < 0.0));
        }
        assert!(inside > 40, "paths that pass inside an obstacle were tested: {inside}");
    }

    #[test]
    fn ties_go_to_the_earliest_segment_then_the_lowest_obstacle() {
        // Two copies of a sphere: the lower index. A path symmetric about the sphere: its
        // first segment of closest approach. Points 0 and 1 both end segment 0.
        let sphere = Obstacle::Sphere { center: [0.0, 0.0, 0.0], radius: 0.1 };
        let far = Obstacle::Sphere { center: [5.0, 0.0, 0.0], radius: 0.1 };
        let set = ObstacleSet::new(&[far, sphere.clone(), sphere]).unwrap();
        let points = [[-1.0, 0.5, 0.0], [-0.5, 0.5, 0.0], [0.0, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.5, 0.0]];
        let (walk, lanes) = both(&set, &points);
        assert_eq!(walk, lanes);
        let closest = lanes.unwrap();
        assert_eq!((closest.obstacle, closest.segment), (1, 1), "{closest:?}");
        assert!((closest.distance - 0.4).abs() < 1e-15 && closest.fraction == 1.0, "{closest:?}");
        let points = [[0.0, 0.5, 0.0], [0.0, 0.5, 0.0]];
        assert_eq!(both(&set, &points).0, both(&set, &points).1);
        assert_eq!(both(&set, &points).1.unwrap().segment, 0);
    }

    #[test]
    fn a_nan_is_kept_where_the_walk_keeps_it_and_skipped_elsewhere() {
        let set = ObstacleSet::new(&[Obstacle::Sphere { center: [0.0; 3], radius: 0.1 }]).unwrap();
        let nan = [f64::NAN, 0.0, 0.0];
        let (walk, lanes) = both(&set, &[nan, [1.0, 0.0, 0.0]]);
        let (walk, lanes) = (walk.unwrap(), lanes.unwrap());
        assert!(walk.distance.is_nan() && lanes.distance.is_nan());
        assert_eq!((walk.obstacle, walk.segment), (lanes.obstacle, lanes.segment));
        let (walk, lanes) = both(&set, &[[1.0, 0.0, 0.0], nan, [0.5, 0.0, 0.0]]);
        assert_eq!(walk, lanes);
        assert_eq!(
            ObstacleSet::new(&[]).unwrap().trajectory_clearance(&samples(&[[0.0; 3]]), 0.0, &[]),
            None
        );
        assert_eq!(set.trajectory_clearance(&[], 0.0, &[]), None);
    }
}
