//! Obstacles seen along a coordinate axis: the outline of an obstacle's projection onto a
//! coordinate plane, optionally grown by a clearance.
//!
//! The projection of a convex body is the convex hull of its projected support points, and
//! the projection of the body grown by a ball of radius c (the region a path must keep out
//! of) is the projection grown by a disk of radius c. Round parts (spheres, capsule ends) are
//! sampled at [`CIRCLE_POINTS`] points, so the outline is exact at the vertices and within
//! r (1 − cos(π/64)) ≈ 0.12 % of the radius between them.

use humotion_sdk::Obstacle;

/// Points per circle in an outline.
pub const CIRCLE_POINTS: usize = 64;

/// The outline (counter-clockwise, not closed) of `obstacle` projected onto the plane of
/// coordinates `axes` (0 = x, 1 = y, 2 = z), grown by `grow` metres.
pub fn outline(obstacle: &Obstacle, axes: (usize, usize), grow: f64) -> Vec<(f64, f64)> {
    let project = |p: [f64; 3]| (p[axes.0], p[axes.1]);
    let mut points = Vec::new();
    let mut add_disk = |centre: (f64, f64), radius: f64| {
        if radius <= 0.0 {
            points.push(centre);
            return;
        }
        for k in 0..CIRCLE_POINTS {
            let angle = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
            points.push((centre.0 + radius * angle.cos(), centre.1 + radius * angle.sin()));
        }
    };
    match obstacle {
        Obstacle::Sphere { center, radius } => add_disk(project(*center), radius + grow),
        Obstacle::Capsule { a, b, radius } => {
            add_disk(project(*a), radius + grow);
            add_disk(project(*b), radius + grow);
        }
        Obstacle::Box { center, half_extents, rotation_rpy } => {
            let r = rotation(*rotation_rpy);
            for corner in 0..8 {
                let local =
                    [0, 1, 2].map(|i| if corner >> i & 1 == 1 { half_extents[i] } else { -half_extents[i] });
                let world = [0, 1, 2].map(|i| center[i] + (0..3).map(|j| r[i][j] * local[j]).sum::<f64>());
                add_disk(project(world), grow);
            }
        }
        Obstacle::ConvexHull { points: hull } => {
            for p in hull {
                add_disk(project(*p), grow);
            }
        }
        // A shape added to the SDK later: its outline is unknown here, and none is drawn.
        _ => {}
    }
    convex_hull(points)
}

/// R = R_z(yaw) R_y(pitch) R_x(roll), as the SDK defines a box's orientation.
fn rotation([roll, pitch, yaw]: [f64; 3]) -> [[f64; 3]; 3] {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.retain(|p| p.0.is_finite() && p.1.is_finite());
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross =
        |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in ordered {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(polygon: &[(f64, f64)]) -> f64 {
        let n = polygon.len();
        (0..n)
            .map(|i| {
                let (a, b) = (polygon[i], polygon[(i + 1) % n]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f64>()
            / 2.0
    }

    #[test]
    fn a_sphere_projects_to_its_disk_and_grows_by_the_clearance() {
        let sphere = Obstacle::Sphere { center: [0.1, 0.2, 0.3], radius: 0.05 };
        for axes in [(0, 1), (0, 2), (1, 2)] {
            let ring = outline(&sphere, axes, 0.02);
            assert_eq!(ring.len(), CIRCLE_POINTS);
            let centre = ([0.1, 0.2, 0.3][axes.0], [0.1, 0.2, 0.3][axes.1]);
            for p in &ring {
                let r = ((p.0 - centre.0).powi(2) + (p.1 - centre.1).powi(2)).sqrt();
                assert!((r - 0.07).abs() < 1e-12, "{r}");
            }
            // The polygon's area is the disk's within the sampling's 0.16 %.
            let disk = std::f64::consts::PI * 0.07 * 0.07;
            assert!(area(&ring) > 0.0 && (area(&ring) / disk - 1.0).abs() < 2e-3);
        }
    }

    #[test]
    fn a_rotated_box_projects_to_its_rotated_rectangle() {
        // 0.2 × 0.1 × 0.06 turned 90° about z: seen from above, 0.1 wide in x and 0.2 in y.
        let shape = Obstacle::Box {
            center: [1.0, 2.0, 3.0],
            half_extents: [0.1, 0.05, 0.03],
            rotation_rpy: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        };
        let top = outline(&shape, (0, 1), 0.0);
        assert_eq!(top.len(), 4, "{top:?}");
        let (xs, ys): (Vec<f64>, Vec<f64>) = top.iter().copied().unzip();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        assert!((span(&xs) - 0.1).abs() < 1e-12 && (span(&ys) - 0.2).abs() < 1e-12, "{top:?}");
        assert!((area(&top) - 0.02).abs() < 1e-12);
        // Grown by 0.01: the rectangle with rounded corners, area + perimeter·c + π c².
        let grown = outline(&shape, (0, 1), 0.01);
        let expected = 0.02 + 0.6 * 0.01 + std::f64::consts::PI * 1e-4;
        assert!((area(&grown) / expected - 1.0).abs() < 1e-3, "{}", area(&grown));
    }

    #[test]
    fn a_capsule_and_a_hull_project_to_their_hulls() {
        let capsule = Obstacle::Capsule { a: [0.0, 0.0, 0.0], b: [0.3, 0.0, 0.0], radius: 0.1 };
        let side = outline(&capsule, (0, 1), 0.0);
        let expected = 0.3 * 0.2 + std::f64::consts::PI * 0.01;
        assert!((area(&side) / expected - 1.0).abs() < 2e-3);
        // Seen along its axis, a disk.
        let end = outline(&capsule, (1, 2), 0.0);
        assert!((area(&end) / (std::f64::consts::PI * 0.01) - 1.0).abs() < 2e-3);
        let tetrahedron = Obstacle::ConvexHull {
            points: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.2, 0.2, 1.0]],
        };
        let top = outline(&tetrahedron, (0, 1), 0.0);
        assert_eq!(top.len(), 3, "the apex projects inside: {top:?}");
        assert!((area(&top) - 0.5).abs() < 1e-12);
    }
}
