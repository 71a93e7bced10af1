//! # humotion-scenes
//!
//! The paper's random obstacle scene classes (section 3.2).
//!
//! The paper draws start points, goals and obstacle centres at random but does not give the
//! distributions; humotion's are: start, goal and obstacle centres uniform in the cube
//! [−0.5, 0.5]³ m (chest frame), start and goal at least 0.4 m apart, every obstacle redrawn
//! until start and goal are more than `radius + clearance` (+1 cm) from its surface, and the
//! whole scene redrawn until the straight start–goal segment passes within
//! `radius + clearance` of at least one obstacle. The last rule keeps scenes where avoidance
//! is needed: the paper's planning time grows with the number of samples, so its via-point
//! search ran in most scenes.

use humotion_sdk::{Obstacle, PlanRequest};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One of the paper's four classes of random scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneClass {
    /// 5 spheres, r = 0.1 m.
    FiveSmall = 1,
    /// 1 sphere, r = 0.2 m.
    OneLarge = 2,
    /// 3 spheres, r = 0.1 m.
    ThreeSmall = 3,
    /// 3 spheres, r = 0.2 m.
    ThreeLarge = 4,
}

impl SceneClass {
    /// All four, in the paper's order.
    pub const ALL: [SceneClass; 4] = [Self::FiveSmall, Self::OneLarge, Self::ThreeSmall, Self::ThreeLarge];

    /// The class with the paper's number (1-4).
    pub fn from_number(n: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|c| *c as u32 == n)
    }

    /// Number of spheres and their radius (m).
    pub fn obstacles(self) -> (usize, f64) {
        match self {
            Self::FiveSmall => (5, 0.1),
            Self::OneLarge => (1, 0.2),
            Self::ThreeSmall => (3, 0.1),
            Self::ThreeLarge => (3, 0.2),
        }
    }

    /// A label such as `class 1 (5 spheres r = 0.1 m)`.
    pub fn label(self) -> String {
        let (n, r) = self.obstacles();
        format!("class {} ({n} sphere{} r = {r} m)", self as u32, if n == 1 { "" } else { "s" })
    }
}

fn uniform3(rng: &mut ChaCha8Rng, half: f64) -> [f64; 3] {
    std::array::from_fn(|_| rng.random_range(-half..half))
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Generates `count` scenes of `class` (5 s reaches sampled at `rate_hz`) for a planner
/// keeping `clearance` from obstacles. Deterministic for a seed.
pub fn generate(
    class: SceneClass,
    count: usize,
    seed: u64,
    clearance: f64,
    rate_hz: f64,
) -> Vec<PlanRequest> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((class as u64) << 32));
    let (spheres, radius) = class.obstacles();
    let keep_out = radius + clearance + 0.01;
    (0..count)
        .map(|_| {
            loop {
                let (start, goal) = loop {
                    let (s, g) = (uniform3(&mut rng, 0.5), uniform3(&mut rng, 0.5));
                    if distance(s, g) >= 0.4 {
                        break (s, g);
                    }
                };
                let centers: Vec<[f64; 3]> = (0..spheres)
                    .map(|_| {
                        loop {
                            let center = uniform3(&mut rng, 0.5);
                            if distance(center, start) > keep_out && distance(center, goal) > keep_out {
                                break center;
                            }
                        }
                    })
                    .collect();
                let blocks = |c: &[f64; 3]| {
                    humotion_geometry::point_segment_distance(*c, start, goal) < radius + clearance
                };
                if centers.iter().any(blocks) {
                    let obstacles =
                        centers.into_iter().map(|center| Obstacle::Sphere { center, radius }).collect();
                    break PlanRequest {
                        obstacles,
                        ..PlanRequest::point_to_point(start, goal, 5.0, rate_hz)
                    };
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_deterministic_and_keep_start_and_goal_outside_the_clearance() {
        let a = generate(SceneClass::ThreeLarge, 50, 1, 0.2, 100.0);
        assert_eq!(a, generate(SceneClass::ThreeLarge, 50, 1, 0.2, 100.0));
        for scene in &a {
            assert_eq!(scene.obstacles.len(), 3);
            for o in &scene.obstacles {
                let Obstacle::Sphere { center, radius } = o else { panic!("spheres only") };
                assert_eq!(*radius, 0.2);
                assert!(
                    distance(
                        *center,
                        [scene.start.position[0], scene.start.position[1], scene.start.position[2]]
                    ) > 0.4
                );
                assert!(
                    distance(
                        *center,
                        [scene.goal.position[0], scene.goal.position[1], scene.goal.position[2]]
                    ) > 0.4
                );
            }
        }
    }
}
