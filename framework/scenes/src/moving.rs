//! Moving-obstacle scenes for online replanning (issue 17's benchmark).
//!
//! A 3 s reach between two points of the [−0.5, 0.5]³ m cube at least 0.4 m apart, and
//! balls of radius 0.08 m that move into its way: each is timed to be, at a random instant
//! between 30 % and 70 % of the reach, within 3 cm of where the straight minimum-jerk reach
//! is then. The classes differ in how the balls move:
//!
//! - **crossing**: one ball crossing the reach at a constant 0.2–1.0 m/s, perpendicular to it;
//! - **head-on**: one ball coming along the reach from beyond the goal towards the hand at
//!   0.2–0.6 m/s, which stops 0.4 s after the meeting;
//! - **sweep**: one ball sweeping to and fro across the reach at 0.3–0.8 m/s, turning every
//!   0.35–0.6 s (a constant-velocity prediction is wrong at each turn);
//! - **several**: three balls, each crossing at 0.2–1.0 m/s at its own instant.
//!
//! Every ball is at least `clearance` + 1 cm from the start at t = 0 and from the goal at
//! the end. Deterministic for a seed.

use humotion_sdk::{MotionKnot, Obstacle, ObstacleMotion, PlanRequest};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{distance, uniform3};

/// Radius of the moving balls (m).
pub const BALL_RADIUS: f64 = 0.08;
/// Duration of the reach (s).
pub const REACH_DURATION: f64 = 3.0;

/// A class of moving-obstacle scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MovingClass {
    /// One ball crossing at 0.2–1.0 m/s.
    Crossing,
    /// One ball approaching head-on at 0.2–0.6 m/s.
    HeadOn,
    /// One ball sweeping to and fro.
    Sweep,
    /// Three crossing balls.
    Several,
}

impl MovingClass {
    /// All four.
    pub const ALL: [MovingClass; 4] = [Self::Crossing, Self::HeadOn, Self::Sweep, Self::Several];

    /// The name used on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Crossing => "crossing",
            Self::HeadOn => "head-on",
            Self::Sweep => "sweep",
            Self::Several => "several",
        }
    }

    /// The class of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|d| a[d] - b[d])
}

fn add_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    std::array::from_fn(|d| a[d] + s * b[d])
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = distance(v, [0.0; 3]);
    v.map(|x| x / n)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Where the straight minimum-jerk reach from `start` to `goal` is at fraction `s` of it.
fn reach_at(start: [f64; 3], goal: [f64; 3], s: f64) -> [f64; 3] {
    let p = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    add_scaled(start, sub(goal, start), p)
}

/// A random unit vector perpendicular to `axis` (a unit vector).
fn perpendicular(rng: &mut ChaCha8Rng, axis: [f64; 3]) -> [f64; 3] {
    loop {
        let v = uniform3(rng, 1.0);
        let c = cross(axis, v);
        if distance(c, [0.0; 3]) > 0.1 {
            return unit(c);
        }
    }
}

/// One ball that is at `meet` at time `t_meet`, moving as `class` says; written where it is
/// at t = 0.
fn ball(
    rng: &mut ChaCha8Rng,
    class: MovingClass,
    axis: [f64; 3],
    meet: [f64; 3],
    t_meet: f64,
) -> (Obstacle, ObstacleMotion) {
    let (position, motion) = match class {
        MovingClass::Crossing | MovingClass::Several => {
            let speed = rng.random_range(0.2..1.0);
            let v = perpendicular(rng, axis).map(|x| x * speed);
            (add_scaled(meet, v, -t_meet), ObstacleMotion::Velocity(v))
        }
        MovingClass::HeadOn => {
            let speed = rng.random_range(0.2..0.6);
            // Towards the start, along the reach; it stops 0.4 s after the meeting.
            let v = axis.map(|x| -x * speed);
            let stop = (t_meet + 0.4).min(REACH_DURATION);
            let written = add_scaled(meet, v, -t_meet);
            let knots = vec![
                MotionKnot { time: 0.0, offset: [0.0; 3] },
                MotionKnot { time: stop, offset: v.map(|x| x * stop) },
            ];
            (written, ObstacleMotion::Path(knots))
        }
        MovingClass::Sweep => {
            let speed = rng.random_range(0.3..0.8);
            let direction = perpendicular(rng, axis);
            // To and fro along `direction`, through `meet` at t_meet, turning every 0.35-0.6 s.
            let mut knots = vec![MotionKnot { time: t_meet, offset: [0.0; 3] }];
            let first = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let mut sign = first;
            // Forward from the meeting…
            let (mut t, mut at) = (t_meet, [0.0; 3]);
            while t < REACH_DURATION + 0.5 {
                let leg = rng.random_range(0.35..0.6);
                at = add_scaled(at, direction, sign * speed * leg);
                t += leg;
                knots.push(MotionKnot { time: t, offset: at });
                sign = -sign;
            }
            // …and backward to t = 0: it came through the meeting point in the same direction,
            // so earlier it was behind it.
            let (mut t, mut at) = (t_meet, [0.0; 3]);
            let mut sign = -first;
            let mut earlier = Vec::new();
            while t > 0.0 {
                let leg = rng.random_range(0.35_f64..0.6).min(t);
                at = add_scaled(at, direction, sign * speed * leg);
                t -= leg;
                earlier.push(MotionKnot { time: t, offset: at });
                sign = -sign;
            }
            earlier.reverse();
            // The meeting is inside a leg (no turn there): its knot is not needed.
            earlier.extend(knots.into_iter().skip(1));
            // Displacements from where it is at t = 0.
            let origin = earlier[0].offset;
            let knots = earlier
                .into_iter()
                .map(|k| MotionKnot { time: k.time, offset: sub(k.offset, origin) })
                .collect();
            (add_scaled(meet, origin, 1.0), ObstacleMotion::Path(knots))
        }
    };
    (Obstacle::Sphere { center: position, radius: BALL_RADIUS }, motion)
}

/// Generates `count` scenes of `class` for a planner keeping `clearance` (0 to
/// [`crate::MAX_CLEARANCE`] m), sampled at `rate_hz`.
pub fn generate_moving(
    class: MovingClass,
    count: usize,
    seed: u64,
    clearance: f64,
    rate_hz: f64,
) -> Result<Vec<PlanRequest>, String> {
    crate::check_ranges(clearance, rate_hz)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x6d6f_7669_6e67 + class as u64));
    let balls = if class == MovingClass::Several { 3 } else { 1 };
    let keep_out = BALL_RADIUS + clearance + 0.01;
    let mut scenes = Vec::with_capacity(count);
    let mut draws = 0usize;
    while scenes.len() < count {
        draws += 1;
        if draws > 10_000 * count.max(1) {
            return Err(format!("no {} scene found in {draws} draws", class.name()));
        }
        let (start, goal) = (uniform3(&mut rng, 0.5), uniform3(&mut rng, 0.5));
        if distance(start, goal) < 0.4 {
            continue;
        }
        let axis = unit(sub(goal, start));
        let mut request = PlanRequest::point_to_point(start, goal, REACH_DURATION, rate_hz);
        for _ in 0..balls {
            let s = rng.random_range(0.3..0.7);
            let meet = add_scaled(reach_at(start, goal, s), uniform3(&mut rng, 0.03), 1.0);
            let (obstacle, motion) = ball(&mut rng, class, axis, meet, s * REACH_DURATION);
            request.obstacles.push(obstacle);
            request.obstacle_motions.push(motion);
        }
        let clear_at = |t: f64, p: [f64; 3]| {
            request.obstacles_at(t).iter().all(|o| match o {
                Obstacle::Sphere { center, .. } => distance(*center, p) > keep_out,
                _ => true,
            })
        };
        if clear_at(0.0, start) && clear_at(REACH_DURATION, goal) && request.validate().is_ok() {
            scenes.push(request);
        }
    }
    Ok(scenes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_ball_meets_the_straight_reach_and_keeps_off_its_ends() {
        for class in MovingClass::ALL {
            let scenes = generate_moving(class, 40, 3, 0.05, 100.0).unwrap();
            assert_eq!(scenes, generate_moving(class, 40, 3, 0.05, 100.0).unwrap(), "deterministic");
            for scene in &scenes {
                let (start, goal) = (
                    [scene.start.position[0], scene.start.position[1], scene.start.position[2]],
                    [scene.goal.position[0], scene.goal.position[1], scene.goal.position[2]],
                );
                assert!(scene.has_moving_obstacles());
                // Each ball comes within 3 cm (√3 · 3 cm) of the straight reach at some instant.
                for i in 0..scene.obstacles.len() {
                    let Obstacle::Sphere { center, .. } = scene.obstacles[i] else { panic!() };
                    let motion = scene.obstacle_motion(i);
                    let closest = (0..=3000)
                        .map(|k| {
                            let t = k as f64 * REACH_DURATION / 3000.0;
                            let o = motion.offset_at(t);
                            distance(add_scaled(center, o, 1.0), reach_at(start, goal, t / REACH_DURATION))
                        })
                        .fold(f64::INFINITY, f64::min);
                    assert!(closest < 0.053, "{}: ball {i} comes only within {closest} m", class.name());
                }
            }
        }
        assert!(generate_moving(MovingClass::Sweep, 2, 1, 1.0, 100.0).is_err());
    }
}
