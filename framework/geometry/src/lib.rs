//! # humotion-geometry
//!
//! [`ObstacleSet`] turns the SDK's plain-data [`Obstacle`]s into parry shapes and answers the
//! questions planners and the host ask: how far is a point, or a straight segment, from the
//! nearest obstacle surface? Distances are to the obstacle surface (0 on contact);
//! [`ObstacleSet::signed_distance`] is negative inside. Clearance semantics (keeping a
//! margin from every surface) are the caller's: compare distances against the margin.
//!
//! Spheres take an analytic fast path (they are the paper's obstacles and dominate the
//! planners' inner loops); every other shape goes through parry's distance queries.
//!
//! ```
//! use humotion_geometry::ObstacleSet;
//! use humotion_sdk::{Obstacle, ObstacleMotion, Sample};
//! let set = ObstacleSet::new(&[Obstacle::Sphere { center: [0.0; 3], radius: 0.1 }]).unwrap();
//! let (d, index) = set.segment_distance([-1.0, 0.3, 0.0], [1.0, 0.3, 0.0]);
//! assert!((d - 0.2).abs() < 1e-12 && index == Some(0));
//! ```
#![deny(missing_docs)]

use humotion_sdk::{Obstacle, ObstacleMotion, Sample};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::{Segment, SharedShape};

mod clearance;

type Point3 = [f64; 3];

#[derive(Debug, Clone)]
enum Geometry {
    Ball { center: Point3, radius: f64 },
    Shape { shape: SharedShape, pose: Pose },
}

/// A set of obstacles ready for distance queries.
#[derive(Debug, Clone, Default)]
pub struct ObstacleSet {
    items: Vec<(Geometry, Aabb)>,
    /// Spheres as compact `[x, y, z, r]` for the planners' inner loops.
    spheres: Vec<[f64; 4]>,
    /// The obstacle index of each of `spheres`.
    sphere_indices: Vec<usize>,
    /// Indices of the obstacles that are not spheres.
    others: Vec<usize>,
}

fn vector(p: Point3) -> Vector {
    Vector::new(p[0], p[1], p[2])
}

fn sub(a: Point3, b: Point3) -> Point3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: Point3, b: Point3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance from `p` to the segment `a`–`b`.
#[inline]
pub fn point_segment_distance(p: Point3, a: Point3, b: Point3) -> f64 {
    let ab = sub(b, a);
    let ap = sub(p, a);
    let len2 = dot(ab, ab);
    let s = if len2 > 0.0 { (dot(ap, ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let closest = [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]];
    let d = sub(p, closest);
    dot(d, d).sqrt()
}

fn cross(a: Point3, b: Point3) -> Point3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Whether `points` contain four that are not coplanar (relative tolerance 1e-9).
fn spans_volume(points: &[Point3]) -> bool {
    let Some(&origin) = points.first() else { return false };
    let scale = points.iter().map(|p| dot(sub(*p, origin), sub(*p, origin)).sqrt()).fold(0.0, f64::max);
    if scale == 0.0 {
        return false;
    }
    let tolerance = 1e-9 * scale;
    let Some(&far) = points.iter().max_by(|a, b| {
        dot(sub(**a, origin), sub(**a, origin)).total_cmp(&dot(sub(**b, origin), sub(**b, origin)))
    }) else {
        return false;
    };
    let axis = sub(far, origin);
    let normal = points
        .iter()
        .map(|p| cross(axis, sub(*p, origin)))
        .max_by(|a, b| dot(*a, *a).total_cmp(&dot(*b, *b)))
        .unwrap_or([0.0; 3]);
    let normal_length = dot(normal, normal).sqrt();
    if normal_length <= tolerance * scale {
        return false;
    }
    points.iter().any(|p| (dot(normal, sub(*p, origin)) / normal_length).abs() > tolerance)
}

impl ObstacleSet {
    /// Builds parry shapes for `obstacles`. Fails (naming the obstacle) on invalid numbers or
    /// a degenerate convex hull.
    pub fn new(obstacles: &[Obstacle]) -> Result<Self, String> {
        let mut set = Self::default();
        set.rebuild(obstacles)?;
        Ok(set)
    }

    /// Builds the set again for `obstacles` in place, reusing its memory: a planner that
    /// keeps one set allocates nothing for spheres once warm. On error the set is empty.
    pub fn rebuild(&mut self, obstacles: &[Obstacle]) -> Result<(), String> {
        self.clear();
        let result = self.fill(obstacles);
        if result.is_err() {
            self.clear();
        }
        result
    }

    fn clear(&mut self) {
        self.items.clear();
        self.spheres.clear();
        self.sphere_indices.clear();
        self.others.clear();
    }

    fn fill(&mut self, obstacles: &[Obstacle]) -> Result<(), String> {
        let Self { items, spheres, sphere_indices, others } = self;
        items.reserve(obstacles.len());
        for (i, obstacle) in obstacles.iter().enumerate() {
            obstacle.validate().map_err(|e| e.within(&format!("obstacles[{i}]")).to_string())?;
            let geometry = match obstacle {
                Obstacle::Sphere { center, radius } => Geometry::Ball { center: *center, radius: *radius },
                Obstacle::Box { center, half_extents, rotation_rpy: [roll, pitch, yaw] } => {
                    use parry3d_f64::glamx::glam::DQuat;
                    let rotation = DQuat::from_rotation_z(*yaw)
                        * DQuat::from_rotation_y(*pitch)
                        * DQuat::from_rotation_x(*roll);
                    Geometry::Shape {
                        shape: SharedShape::cuboid(half_extents[0], half_extents[1], half_extents[2]),
                        pose: Pose::from_parts(vector(*center), rotation),
                    }
                }
                Obstacle::Capsule { a, b, radius } => Geometry::Shape {
                    shape: SharedShape::capsule(vector(*a), vector(*b), *radius),
                    pose: Pose::IDENTITY,
                },
                Obstacle::ConvexHull { points } => {
                    if !spans_volume(points) {
                        return Err(format!(
                            "obstacles[{i}] (convex_hull): the points are coplanar and do not span a volume"
                        ));
                    }
                    let points: Vec<Vector> = points.iter().copied().map(vector).collect();
                    let shape = SharedShape::convex_hull(&points).ok_or_else(|| {
                        format!("obstacles[{i}] (convex_hull): the points do not span a volume")
                    })?;
                    Geometry::Shape { shape, pose: Pose::IDENTITY }
                }
                other => return Err(format!("obstacles[{i}]: unsupported shape {}", other.shape_name())),
            };
            let aabb = match &geometry {
                Geometry::Ball { center, radius } => Aabb::new(
                    vector(*center) - Vector::splat(*radius),
                    vector(*center) + Vector::splat(*radius),
                ),
                Geometry::Shape { shape, pose } => shape.compute_aabb(pose),
            };
            match &geometry {
                Geometry::Ball { center, radius } => {
                    spheres.push([center[0], center[1], center[2], *radius]);
                    sphere_indices.push(i);
                }
                Geometry::Shape { .. } => others.push(i),
            }
            items.push((geometry, aabb));
        }
        Ok(())
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Centre and radius of obstacle `index` when it is a sphere.
    pub fn sphere(&self, index: usize) -> Option<(Point3, f64)> {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => Some((*center, *radius)),
            Geometry::Shape { .. } => None,
        }
    }

    /// The surface of obstacle `index` as triangles (outward by the right-hand rule) when it
    /// is a convex hull; empty for the other shapes, which have closed forms.
    pub fn hull_triangles(&self, index: usize) -> Vec<[Point3; 3]> {
        let Geometry::Shape { shape, .. } = &self.items[index].0 else { return Vec::new() };
        let Some(hull) = shape.as_convex_polyhedron() else { return Vec::new() };
        let (points, triangles) = hull.to_trimesh();
        triangles.iter().map(|t| t.map(|i| points[i as usize].to_array())).collect()
    }

    /// Axis-aligned bounds of obstacle `index` grown by `margin`: `(min, max)`.
    pub fn bounds(&self, index: usize, margin: f64) -> (Point3, Point3) {
        let aabb = self.items[index].1.loosened(margin);
        (aabb.mins.to_array(), aabb.maxs.to_array())
    }

    /// Signed distance from `p` to the surface of obstacle `index`: negative inside.
    pub fn signed_distance_to(&self, index: usize, p: Point3) -> f64 {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => dot(sub(p, *center), sub(p, *center)).sqrt() - radius,
            Geometry::Shape { shape, pose } => {
                let projection = shape.project_point(pose, vector(p), false);
                let d = (projection.point - vector(p)).length();
                if projection.is_inside { -d } else { d }
            }
        }
    }

    /// Why point `p` (called `name` in the message) cannot be a start, goal or via point
    /// with `clearance`: inside an obstacle, or within the clearance of one; `None` if fine.
    pub fn violation(&self, name: &str, p: Point3, clearance: f64) -> Option<String> {
        let (d, index) = self.signed_distance(p);
        let index = index?;
        if d < 0.0 {
            Some(format!("{name} {p:?} lies inside obstacles[{index}] ({:.4} m deep)", -d))
        } else if d < clearance {
            Some(format!(
                "{name} {p:?} is {d:.4} m from obstacles[{index}], inside the clearance of {clearance} m"
            ))
        } else {
            None
        }
    }

    /// The unit direction in which `p` leaves obstacle `index` fastest: away from a
    /// sphere's centre, else away from the closest surface point (towards it from inside).
    /// `None` where it is undefined (at a sphere's centre, on another shape's surface).
    pub fn outward_direction(&self, index: usize, p: Point3) -> Option<Point3> {
        let (from, inside) = match self.sphere(index) {
            Some((centre, _)) => (centre, false),
            None => self.closest_point(index, p),
        };
        let away = sub(p, from);
        let norm = dot(away, away).sqrt();
        if norm < 1e-12 {
            return None;
        }
        let sign = if inside { -1.0 } else { 1.0 } / norm;
        Some(away.map(|x| x * sign))
    }

    /// The point of obstacle `index`'s surface closest to `p`, and whether `p` is inside.
    pub fn closest_point(&self, index: usize, p: Point3) -> (Point3, bool) {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => {
                let d = sub(p, *center);
                let norm = dot(d, d).sqrt();
                if norm == 0.0 {
                    return ([center[0] + radius, center[1], center[2]], true);
                }
                let s = radius / norm;
                ([center[0] + s * d[0], center[1] + s * d[1], center[2] + s * d[2]], norm < *radius)
            }
            Geometry::Shape { shape, pose } => {
                let projection = shape.project_point(pose, vector(p), false);
                (projection.point.to_array(), projection.is_inside)
            }
        }
    }

    /// Smallest signed distance from `p` to any obstacle surface, and that obstacle's index
    /// (`f64::INFINITY` and `None` without obstacles).
    pub fn signed_distance(&self, p: Point3) -> (f64, Option<usize>) {
        (0..self.items.len())
            .map(|i| (self.signed_distance_to(i, p), Some(i)))
            .fold((f64::INFINITY, None), |best, x| if x.0 < best.0 { x } else { best })
    }

    /// Distance from the segment `a`–`b` to the surface of obstacle `index` (0 when touching
    /// or penetrating).
    pub fn segment_distance_to(&self, index: usize, a: Point3, b: Point3) -> f64 {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => (point_segment_distance(*center, a, b) - radius).max(0.0),
            Geometry::Shape { shape, pose } => {
                let segment = Segment::new(vector(a), vector(b));
                // Every shape built in `new` is convex and supported by parry's dispatcher.
                parry3d_f64::query::distance(&Pose::IDENTITY, &segment, pose, shape.as_ref())
                    .map(|d| d.distance)
                    .unwrap_or(0.0)
            }
        }
    }

    /// Smallest distance from the segment `a`–`b` to any obstacle, and that obstacle.
    pub fn segment_distance(&self, a: Point3, b: Point3) -> (f64, Option<usize>) {
        (0..self.items.len())
            .map(|i| (self.segment_distance_to(i, a, b), Some(i)))
            .fold((f64::INFINITY, None), |best, x| if x.0 < best.0 { x } else { best })
    }

    /// Whether the segment `a`–`b` stays at least `margin` from every obstacle surface.
    /// Obstacles whose bounds (grown by `margin`) miss the segment's bounds are skipped.
    #[inline]
    pub fn segment_is_clear(&self, a: Point3, b: Point3, margin: f64) -> bool {
        let segment_box = Aabb::new(vector(a).min(vector(b)), vector(a).max(vector(b)));
        self.items.iter().enumerate().all(|(i, (_, aabb))| {
            !aabb.loosened(margin).intersects(&segment_box) || self.segment_is_clear_of(i, a, b, margin)
        })
    }

    /// Whether the segment `a`–`b` stays at least `margin` from the surface of obstacle
    /// `index` (narrow phase only; combine with [`ObstacleSet::bounds`] for pruning).
    #[inline]
    pub fn segment_is_clear_of(&self, index: usize, a: Point3, b: Point3, margin: f64) -> bool {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => point_segment_distance(*center, a, b) >= radius + margin,
            Geometry::Shape { .. } => self.segment_distance_to(index, a, b) >= margin,
        }
    }

    /// Whether point `p` is at least `margin` from the surface of obstacle `index`.
    #[inline]
    pub fn point_is_clear_of(&self, index: usize, p: Point3, margin: f64) -> bool {
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => {
                let d = sub(p, *center);
                let limit = radius + margin;
                dot(d, d) >= limit * limit
            }
            Geometry::Shape { .. } => self.signed_distance_to(index, p) >= margin,
        }
    }

    /// Whether point `p` is at least `margin` from every obstacle surface.
    #[inline]
    pub fn point_is_clear(&self, p: Point3, margin: f64) -> bool {
        self.spheres.iter().all(|s| {
            let (dx, dy, dz, limit) = (p[0] - s[0], p[1] - s[1], p[2] - s[2], s[3] + margin);
            dx * dx + dy * dy + dz * dz >= limit * limit
        }) && self.others.iter().all(|&i| self.signed_distance_to(i, p) >= margin)
    }

    /// Signed distance from the segment `a`–`b` to obstacle `index`: the smallest signed
    /// distance of any point of the segment, so negative by the depth of the deepest point
    /// when the segment passes inside. Also returns where along the segment (0 at `a`, 1 at
    /// `b`) that point lies.
    pub fn segment_signed_distance_to(&self, index: usize, a: Point3, b: Point3) -> (f64, f64) {
        let ab = sub(b, a);
        let at = |s: f64| [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]];
        match &self.items[index].0 {
            Geometry::Ball { center, radius } => {
                let len2 = dot(ab, ab);
                let s = if len2 > 0.0 { (dot(sub(*center, a), ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let d = sub(*center, at(s));
                (dot(d, d).sqrt() - radius, s)
            }
            Geometry::Shape { .. } => {
                // The signed distance to a convex set is convex along a line, so a golden-section
                // search finds the segment's deepest (or closest) point.
                let f = |s: f64| self.signed_distance_to(index, at(s));
                let ratio = (5.0_f64.sqrt() - 1.0) / 2.0;
                let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
                let mut x1 = hi - ratio * (hi - lo);
                let mut x2 = lo + ratio * (hi - lo);
                let (mut f1, mut f2) = (f(x1), f(x2));
                for _ in 0..60 {
                    if f1 <= f2 {
                        hi = x2;
                        (x2, f2) = (x1, f1);
                        x1 = hi - ratio * (hi - lo);
                        f1 = f(x1);
                    } else {
                        lo = x1;
                        (x1, f1) = (x2, f2);
                        x2 = lo + ratio * (hi - lo);
                        f2 = f(x2);
                    }
                }
                [(f(0.0), 0.0), (f(1.0), 1.0), (f1, x1), (f2, x2)]
                    .into_iter()
                    .fold((f64::INFINITY, 0.0), |best, x| if x.0 < best.0 { x } else { best })
            }
        }
    }

    /// The signed clearance of the polyline through `points` (a sampled path, taken as straight
    /// segments between samples): the smallest signed distance to any obstacle surface and
    /// where it is reached. Negative values are penetration depths; nothing is clamped. `None`
    /// without obstacles or points.
    pub fn polyline_clearance(&self, points: impl IntoIterator<Item = Point3>) -> Option<PathClearance> {
        let mut best: Option<PathClearance> = None;
        let mut previous: Option<Point3> = None;
        for (segment, p) in points.into_iter().enumerate() {
            let a = previous.unwrap_or(p);
            for obstacle in 0..self.items.len() {
                let (distance, fraction) = self.segment_signed_distance_to(obstacle, a, p);
                if best.is_none_or(|b| distance < b.distance) {
                    // Segment k runs from point k-1 to point k; the first "segment" is point 0.
                    let start = segment.saturating_sub(1);
                    let fraction = if segment == 0 { 0.0 } else { fraction };
                    best = Some(PathClearance { distance, obstacle, segment: start, fraction });
                }
            }
            previous = Some(p);
        }
        best
    }

    /// [`ObstacleSet::polyline_clearance`] for obstacles that move: `points` are timed
    /// (seconds, increasing) and `motions` gives one motion per obstacle (empty: none moves;
    /// see [`humotion_sdk::ObstacleMotion`]). The hand moves straight and at constant speed
    /// between samples, and an obstacle linearly between its path's knots, so each sample
    /// interval split at the knots is a straight segment in the obstacle's frame: the
    /// clearance is exact, continuously in time. The obstacles of `self` are where they are
    /// at t = 0.
    pub fn timed_polyline_clearance(
        &self,
        points: impl IntoIterator<Item = (f64, Point3)>,
        motions: &[ObstacleMotion],
    ) -> Option<PathClearance> {
        if motions.iter().all(ObstacleMotion::is_fixed) {
            return self.polyline_clearance(points.into_iter().map(|(_, p)| p));
        }
        let fixed = ObstacleMotion::Fixed;
        let mut best: Option<PathClearance> = None;
        let mut previous: Option<(f64, Point3)> = None;
        for (segment, (t, p)) in points.into_iter().enumerate() {
            let (ta, a) = previous.unwrap_or((t, p));
            let span = t - ta;
            // Where the hand is at time s of this interval (its start for a degenerate one).
            let hand = |s: f64| -> Point3 {
                if span > 0.0 {
                    let u = (s - ta) / span;
                    std::array::from_fn(|d| a[d] + u * (p[d] - a[d]))
                } else {
                    a
                }
            };
            for obstacle in 0..self.items.len() {
                let motion = motions.get(obstacle).unwrap_or(&fixed);
                let relative = |s: f64| -> Point3 {
                    let (h, o) = (hand(s), motion.offset_at(s));
                    std::array::from_fn(|d| h[d] - o[d])
                };
                let mut from = ta;
                let breaks = motion.breaks_between(ta, t).chain(std::iter::once(t));
                for to in breaks {
                    let (distance, fraction) =
                        self.segment_signed_distance_to(obstacle, relative(from), relative(to));
                    if best.is_none_or(|b| distance < b.distance) {
                        let at = from + fraction * (to - from);
                        let start = segment.saturating_sub(1);
                        let fraction = if span > 0.0 { ((at - ta) / span).clamp(0.0, 1.0) } else { 0.0 };
                        best = Some(PathClearance { distance, obstacle, segment: start, fraction });
                    }
                    from = to;
                }
            }
            previous = Some((t, p));
        }
        best
    }

    /// [`ObstacleSet::timed_polyline_clearance`] of a sampled trajectory's hand positions
    /// (its first three DoFs), at the samples' times minus `since` (the motions' time 0).
    pub fn trajectory_clearance(
        &self,
        samples: &[Sample],
        since: f64,
        motions: &[ObstacleMotion],
    ) -> Option<PathClearance> {
        if motions.iter().all(ObstacleMotion::is_fixed) {
            return self.still_trajectory_clearance(samples);
        }
        self.timed_polyline_clearance(
            samples.iter().map(|s| (s.t - since, [s.position[0], s.position[1], s.position[2]])),
            motions,
        )
    }

    /// Smallest signed distance from the polyline through `points` to any obstacle surface,
    /// with the obstacle index (see [`ObstacleSet::polyline_clearance`]; infinite and `None`
    /// without obstacles).
    pub fn polyline_distance(&self, points: impl IntoIterator<Item = Point3>) -> (f64, Option<usize>) {
        self.polyline_clearance(points).map_or((f64::INFINITY, None), |c| (c.distance, Some(c.obstacle)))
    }
}

/// Where a path comes closest to (or goes deepest into) an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathClearance {
    /// Signed distance to the obstacle's surface (m): negative is the penetration depth.
    pub distance: f64,
    /// Index of the obstacle.
    pub obstacle: usize,
    /// The path's segment from point `segment` to point `segment + 1`.
    pub segment: usize,
    /// Position along that segment, 0 at its first point, 1 at its last.
    pub fraction: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(o: Obstacle) -> ObstacleSet {
        ObstacleSet::new(&[o]).unwrap()
    }

    #[test]
    fn a_rebuilt_set_answers_for_its_new_obstacles_and_a_failed_rebuild_leaves_it_empty() {
        let mut s = set(Obstacle::Sphere { center: [0.0; 3], radius: 0.1 });
        s.rebuild(&[
            Obstacle::Sphere { center: [1.0, 0.0, 0.0], radius: 0.2 },
            Obstacle::Capsule { a: [0.0, 0.0, -1.0], b: [0.0, 0.0, 1.0], radius: 0.1 },
        ])
        .unwrap();
        assert_eq!(s.len(), 2);
        assert!((s.signed_distance_to(0, [0.0; 3]) - 0.8).abs() < 1e-12);
        assert!((s.signed_distance_to(1, [0.5, 0.0, 0.0]) - 0.4).abs() < 1e-12);
        let error = s
            .rebuild(&[
                Obstacle::Sphere { center: [1.0, 0.0, 0.0], radius: 0.2 },
                Obstacle::Sphere { center: [0.0; 3], radius: -1.0 },
            ])
            .unwrap_err();
        assert!(error.contains("obstacles[1].radius"), "{error}");
        assert!(s.is_empty());
    }

    #[test]
    fn box_distances_follow_its_rotation() {
        let b = set(Obstacle::Box {
            center: [1.0, 0.0, 0.0],
            half_extents: [0.5, 0.1, 0.1],
            rotation_rpy: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        });
        // Rotated 90° about z: long axis along y.
        assert!((b.signed_distance([1.0, 0.8, 0.0]).0 - 0.3).abs() < 1e-9);
        assert!((b.signed_distance([1.3, 0.0, 0.0]).0 - 0.2).abs() < 1e-9);
        assert!((b.signed_distance([1.0, 0.0, 0.0]).0 + 0.1).abs() < 1e-9, "inside is negative");
    }

    #[test]
    fn capsule_and_hull_segment_distances() {
        let c = set(Obstacle::Capsule { a: [0.0, 0.0, -1.0], b: [0.0, 0.0, 1.0], radius: 0.1 });
        assert!((c.segment_distance([-1.0, 0.5, 0.0], [1.0, 0.5, 0.0]).0 - 0.4).abs() < 1e-9);
        let cube: Vec<Point3> =
            (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
        let h = set(Obstacle::ConvexHull { points: cube });
        assert!((h.segment_distance([-1.0, 0.5, 1.5], [2.0, 0.5, 1.5]).0 - 0.5).abs() < 1e-9);
        assert!(h.segment_is_clear([-1.0, 0.5, 1.5], [2.0, 0.5, 1.5], 0.49));
        assert!(!h.segment_is_clear([-1.0, 0.5, 1.5], [2.0, 0.5, 1.5], 0.51));
    }

    #[test]
    fn a_segment_passing_through_a_sphere_is_caught_even_with_clear_ends() {
        let s = set(Obstacle::Sphere { center: [0.0; 3], radius: 0.1 });
        assert!(s.point_is_clear([-0.5, 0.0, 0.0], 0.2) && s.point_is_clear([0.5, 0.0, 0.0], 0.2));
        assert!(!s.segment_is_clear([-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], 0.2));
        let c = s.polyline_clearance([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]).unwrap();
        assert!((c.distance + 0.1).abs() < 1e-12, "the depth of the centre, not clamped: {c:?}");
        assert_eq!((c.obstacle, c.segment), (0, 0));
        assert!((c.fraction - 0.5).abs() < 1e-12);
    }

    #[test]
    fn penetration_depth_into_a_box_is_that_of_the_deepest_point_of_the_segment() {
        let b =
            set(Obstacle::Box { center: [0.0; 3], half_extents: [0.5, 0.2, 0.3], rotation_rpy: [0.0; 3] });
        let c = b.polyline_clearance([[-1.0, -1.0, 0.1], [-1.0, 0.0, 0.1], [1.0, 0.0, 0.1]]).unwrap();
        assert!((c.distance + 0.2).abs() < 1e-9, "{c:?}");
        assert_eq!(c.segment, 1);
        let (d, s) = b.segment_signed_distance_to(0, [-1.0, 0.5, 0.0], [1.0, 0.5, 0.0]);
        assert!((d - 0.3).abs() < 1e-9 && (0.25 - 1e-6..=0.75 + 1e-6).contains(&s), "{d} {s}");
    }

    #[test]
    fn a_hulls_triangles_close_its_surface_and_face_outwards() {
        let points =
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.1, 0.1, 0.1]];
        let set = ObstacleSet::new(&[
            Obstacle::ConvexHull { points },
            Obstacle::Sphere { center: [0.0; 3], radius: 1.0 },
        ])
        .unwrap();
        let triangles = set.hull_triangles(0);
        assert_eq!(triangles.len(), 4, "a tetrahedron; the inner point is no vertex");
        // Outward: each face's normal points away from the centroid; the normals' area-weighted
        // sum vanishes for a closed surface.
        let centroid = [0.25; 3];
        let mut total = [0.0; 3];
        for [a, b, c] in &triangles {
            let n = cross(sub(*b, *a), sub(*c, *a));
            assert!(dot(n, sub(*a, centroid)) > 0.0, "{a:?} {b:?} {c:?}");
            total = [total[0] + n[0], total[1] + n[1], total[2] + n[2]];
        }
        assert!(dot(total, total) < 1e-24, "{total:?}");
        assert!(set.hull_triangles(1).is_empty());
    }

    #[test]
    fn degenerate_hull_is_an_error_naming_the_obstacle() {
        let flat = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let e = ObstacleSet::new(&[
            Obstacle::Sphere { center: [0.0; 3], radius: 1.0 },
            Obstacle::ConvexHull { points: flat },
        ])
        .unwrap_err();
        assert!(e.contains("obstacles[1]"), "{e}");
    }

    #[test]
    fn an_obstacle_that_crosses_between_two_samples_is_caught() {
        // The hand goes along x in 2 s; a ball crosses its path along y and meets it at t = 1.
        let ball = set(Obstacle::Sphere { center: [0.0, -1.0, 0.0], radius: 0.1 });
        let motion = [ObstacleMotion::Velocity([0.0, 1.0, 0.0])];
        let path = [(0.0, [-1.0, 0.0, 0.0]), (2.0, [1.0, 0.0, 0.0])];
        let c = ball.timed_polyline_clearance(path, &motion).unwrap();
        assert!((c.distance + 0.1).abs() < 1e-12, "{c:?}");
        assert!((c.fraction - 0.5).abs() < 1e-12 && c.segment == 0, "{c:?}");
        // Frozen where they are written, or where they are at either sample, it is missed.
        assert!(ball.polyline_clearance(path.map(|(_, p)| p)).unwrap().distance > 0.8);
        // Without motions the timed form is the untimed one.
        assert_eq!(ball.timed_polyline_clearance(path, &[]), ball.polyline_clearance(path.map(|(_, p)| p)));
    }

    #[test]
    fn timed_clearance_is_the_minimum_over_time_of_every_shape() {
        use humotion_sdk::MotionKnot;
        let obstacles = [
            Obstacle::Sphere { center: [0.3, 0.2, 0.0], radius: 0.1 },
            Obstacle::Box {
                center: [-0.2, 0.3, 0.1],
                half_extents: [0.05, 0.1, 0.08],
                rotation_rpy: [0.3, 0.1, -0.4],
            },
            Obstacle::Capsule { a: [0.0, -0.3, 0.0], b: [0.1, -0.3, 0.2], radius: 0.04 },
        ];
        let motions = [
            ObstacleMotion::Path(vec![
                MotionKnot { time: 0.3, offset: [0.0; 3] },
                MotionKnot { time: 0.55, offset: [-0.2, -0.25, 0.05] },
                MotionKnot { time: 0.9, offset: [0.1, -0.1, 0.0] },
            ]),
            ObstacleMotion::Velocity([0.2, -0.35, -0.1]),
            ObstacleMotion::Path(vec![
                MotionKnot { time: 0.0, offset: [0.0; 3] },
                MotionKnot { time: 0.5, offset: [0.0, 0.3, 0.0] },
            ]),
        ];
        let set = ObstacleSet::new(&obstacles).unwrap();
        // A curved hand path sampled at 20 Hz over 1 s.
        let hand = |t: f64| [0.4 * (3.0 * t).cos() - 0.1, 0.3 * (2.0 * t).sin(), 0.05 * t];
        let points: Vec<(f64, Point3)> = (0..=20).map(|i| i as f64 / 20.0).map(|t| (t, hand(t))).collect();
        let c = set.timed_polyline_clearance(points.iter().copied(), &motions).unwrap();
        // Brute force: the same straight-between-samples hand, at 20 000 instants.
        let mut brute = (f64::INFINITY, 0);
        for k in 0..=20_000 {
            let t = k as f64 / 20_000.0;
            let i = ((t * 20.0) as usize).min(19);
            let (ta, a) = points[i];
            let (tb, b) = points[i + 1];
            let u = (t - ta) / (tb - ta);
            let p: Point3 = std::array::from_fn(|d| a[d] + u * (b[d] - a[d]));
            for (j, motion) in motions.iter().enumerate() {
                let o = motion.offset_at(t);
                let d = set.signed_distance_to(j, [p[0] - o[0], p[1] - o[1], p[2] - o[2]]);
                if d < brute.0 {
                    brute = (d, j);
                }
            }
        }
        assert_eq!(c.obstacle, brute.1, "{c:?} against {brute:?}");
        assert!(c.distance <= brute.0 + 1e-9 && c.distance > brute.0 - 1e-4, "{c:?} against {brute:?}");
    }
}
