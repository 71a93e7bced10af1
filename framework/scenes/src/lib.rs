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

mod moving;

use humotion_sdk::{Obstacle, PlanRequest};
pub use moving::{BALL_RADIUS, MovingClass, REACH_DURATION, generate_moving};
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

/// Largest clearance scenes can be drawn for (m): start, goal and obstacles must fit in the
/// 1 m cube with the clearance between them.
pub const MAX_CLEARANCE: f64 = 0.25;

/// Refuses a clearance or an output rate that no scene can be drawn for.
fn check_ranges(clearance: f64, rate_hz: f64) -> Result<(), String> {
    if !(clearance.is_finite() && (0.0..=MAX_CLEARANCE).contains(&clearance)) {
        return Err(format!(
            "a clearance of {} m is not accepted: expected 0 to {MAX_CLEARANCE} m",
            humotion_sdk::limits::shown(clearance)
        ));
    }
    if !(rate_hz.is_finite() && (1.0..=humotion_sdk::limits::RATE_HZ).contains(&rate_hz)) {
        return Err(format!(
            "a rate of {} Hz is not accepted: expected 1 to {:e} Hz",
            humotion_sdk::limits::shown(rate_hz),
            humotion_sdk::limits::RATE_HZ
        ));
    }
    Ok(())
}

/// Draws before a scene is given up as impossible (a scene takes a few hundred at most).
const MAX_DRAWS: usize = 1_000_000;

/// Generates `count` scenes of `class` (5 s reaches sampled at `rate_hz`) for a planner
/// keeping `clearance` (0 to [`MAX_CLEARANCE`] m) from obstacles. Deterministic for a seed.
/// Refuses a clearance or rate out of range, and gives up (rather than search for ever) on
/// a scene it cannot draw.
pub fn generate(
    class: SceneClass,
    count: usize,
    seed: u64,
    clearance: f64,
    rate_hz: f64,
) -> Result<Vec<PlanRequest>, String> {
    check_ranges(clearance, rate_hz)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((class as u64) << 32));
    let (spheres, radius) = class.obstacles();
    let keep_out = radius + clearance + 0.01;
    let mut draws = 0;
    (0..count)
        .map(|_| {
            loop {
                draws += 1;
                if draws > MAX_DRAWS * count.max(1) {
                    return Err(format!("no scene of this class found in {MAX_DRAWS} draws"));
                }
                let (start, goal) = loop {
                    let (s, g) = (uniform3(&mut rng, 0.5), uniform3(&mut rng, 0.5));
                    if distance(s, g) >= 0.4 {
                        break (s, g);
                    }
                };
                let centers: Vec<[f64; 3]> = (0..spheres)
                    .map(|_| {
                        (0..MAX_DRAWS)
                            .map(|_| uniform3(&mut rng, 0.5))
                            .find(|c| distance(*c, start) > keep_out && distance(*c, goal) > keep_out)
                            .unwrap_or([f64::NAN; 3])
                    })
                    .collect();
                let blocks = |c: &[f64; 3]| {
                    humotion_geometry::point_segment_distance(*c, start, goal) < radius + clearance
                };
                if centers.iter().all(|c| c[0].is_finite()) && centers.iter().any(blocks) {
                    let obstacles =
                        centers.into_iter().map(|center| Obstacle::Sphere { center, radius }).collect();
                    break Ok(PlanRequest {
                        obstacles,
                        ..PlanRequest::point_to_point(start, goal, 5.0, rate_hz)
                    });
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
        let a = generate(SceneClass::ThreeLarge, 50, 1, 0.2, 100.0).unwrap();
        assert_eq!(a, generate(SceneClass::ThreeLarge, 50, 1, 0.2, 100.0).unwrap());
        assert!(generate(SceneClass::ThreeLarge, 5, 1, 1e300, 100.0).unwrap_err().contains("clearance"));
        assert!(generate(SceneClass::ThreeLarge, 5, 1, 0.2, 1e300).unwrap_err().contains("rate"));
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
