//! Random reaches of the human arm with an obstacle beside the upper arm or the forearm,
//! away from the hand's path: scenes that only whole-arm avoidance gets through.
//!
//! A scene starts at the rest posture's hand pose and ends at the hand pose of a random
//! posture well inside the joint limits (6 DoFs). The reach is planned without obstacles by
//! the caller's planner and executed by the caller's controller (without repulsion); at a
//! random instant in the middle of the motion a sphere is put against a random point of the
//! upper arm or forearm, overlapping the link's capsule by 0.5–2 cm (so the arm collides
//! unless it moves differently), and kept only if it is at least `hand_clearance` from the
//! whole hand path and clear of the arm at the start and at the goal by 1 cm. A reach is
//! used only if, without obstacles, the arm ends in the posture it was drawn from (within
//! 0.25 rad per joint): a hand pose is reachable on several inverse-kinematics branches,
//! and a reach that swings from one to another on the way is not the one drawn; and only if
//! the arm follows it without obstacles with the hand within 5 mm of the path.

use humotion_model::nalgebra::Vector3;
use humotion_model::{Workspace, rpy_of};
use humotion_sdk::{BoundaryState, Controller, Obstacle, PlanRequest, Sample};

use crate::{ArmSpec, SimError, SimSettings, Simulator};

/// Shoulder, elbow, forearm origin and wrist positions at a posture.
type ArmPoints = Result<[Vector3<f64>; 4], SimError>;

/// One scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ElbowSideScene {
    /// The reach (6 DoFs, 3 s), with the obstacle in it.
    pub request: PlanRequest,
    /// Which link the obstacle was placed against (`upper_arm` or `forearm`).
    pub link: &'static str,
    /// The goal posture the reach was made from.
    pub goal_posture: Vec<f64>,
}

/// A small seeded generator (SplitMix64): scenes are the same on every machine.
#[derive(Debug)]
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// The scene of `seed`, or `None` when the drawn reach admits no such obstacle (the caller
/// draws another seed). `plan` plans a request for the hand; `controller` executes it.
pub fn elbow_side_scene(
    seed: u64,
    hand_clearance: f64,
    plan: &mut dyn FnMut(&PlanRequest) -> Option<Vec<Sample>>,
    controller: &mut dyn Controller,
) -> Result<Option<ElbowSideScene>, SimError> {
    let spec = ArmSpec::human();
    let mut sim = Simulator::new(spec.clone(), SimSettings::default())?;
    let chain = sim.chain().clone();
    let mut ws = Workspace::new(&chain);
    let mut draw = Draw(seed.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ 0x5EED);
    let goal_posture: Vec<f64> = chain
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.lower, j.upper);
            let inset = 0.15 * (hi - lo);
            draw.between(lo + inset, hi - inset)
        })
        .collect();
    let zeros = vec![0.0; chain.dof()];
    let mut points = |q: &[f64]| -> ArmPoints {
        chain.update(&mut ws, q, &zeros).map_err(|e| SimError::Arm(e.to_string()))?;
        let at = |link: &str| -> Result<Vector3<f64>, SimError> {
            let frame = chain.frame(link).map_err(|e| SimError::Arm(e.to_string()))?;
            Ok(chain.point_position(&ws, &frame, &Vector3::zeros()))
        };
        Ok([at("upper_arm")?, at("elbow_link")?, at("forearm")?, at("wrist_link")?])
    };
    let start_pose = sim.hand_pose(&spec.rest_posture)?;
    let goal_pose = sim.hand_pose(&goal_posture)?;
    let (start, goal) = (start_pose.translation.vector, goal_pose.translation.vector);
    if (goal - start).norm() < 0.2 {
        return Ok(None);
    }
    let state = |p: Vector3<f64>, r: [f64; 3]| BoundaryState::at_rest([p.x, p.y, p.z, r[0], r[1], r[2]]);
    let start_rpy = rpy_of(&start_pose.rotation);
    let goal_rpy = nearest_branch(rpy_of(&goal_pose.rotation), start_rpy);
    let mut request = PlanRequest {
        dof_count: 6,
        start: state(start, start_rpy),
        goal: state(goal, goal_rpy),
        duration: 3.0,
        rate_hz: 100.0,
        via_points: Vec::new(),
        obstacles: Vec::new(),
        obstacle_motions: Vec::new(),
        arm: None,
    };
    let Some(samples) = plan(&request) else { return Ok(None) };
    let instant = draw.between(0.35, 0.65) * request.duration;
    let mut posture = Vec::new();
    let (mut first, mut last) = (Vec::new(), Vec::new());
    let summary = match sim.run(controller, &samples, 6, &[], 0.0, |row| {
        if first.is_empty() {
            first = row.q.to_vec();
        }
        if posture.is_empty() && row.t >= instant {
            posture = row.q.to_vec();
        }
        last = row.q.to_vec();
    }) {
        Ok(summary) => summary,
        Err(SimError::Trajectory(_)) => return Ok(None),
        Err(e) => return Err(e),
    };
    // The reach must be the one drawn: without obstacles the arm arrives at the goal in the
    // goal posture (within 0.25 rad per joint), not on another inverse-kinematics branch
    // after swinging through it (a 7-DoF arm can reach most hand poses in several ways,
    // and a reach that flips between them is not a human one).
    let arrived_as_drawn = last.iter().zip(&goal_posture).all(|(q, g)| (q - g).abs() < 0.25);
    // And the arm must follow it: without obstacles its hand stays within 5 mm of the path
    // (a reach it can only follow by swinging through distant postures, the hand centimetres
    // off the path, tests its joint limits, not its avoidance).
    if summary.final_position_error > 1e-3
        || summary.max_position_error > 5e-3
        || summary.max_limit_excursion > 0.0
        || posture.is_empty()
        || !arrived_as_drawn
    {
        return Ok(None);
    }
    let [shoulder, elbow, forearm_origin, wrist] = points(&posture)?;
    let (link, a, b, link_radius) = if draw.next() < 0.5 {
        ("upper_arm", shoulder, elbow, spec.capsules[0].radius)
    } else {
        ("forearm", forearm_origin, wrist, spec.capsules[1].radius)
    };
    let axis = (b - a).normalize();
    let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let (u, v) = (axis.cross(&helper).normalize(), axis.cross(&axis.cross(&helper)).normalize());
    let radius = draw.between(0.03, 0.05);
    let overlap = draw.between(0.005, 0.02);
    let angle = draw.between(0.0, 2.0 * std::f64::consts::PI);
    let direction = u * angle.cos() + v * angle.sin();
    let centre = a + (b - a) * draw.between(0.3, 0.7) + direction * (link_radius + radius - overlap);
    let obstacle = Obstacle::Sphere { center: centre.into(), radius };
    let set =
        humotion_geometry::ObstacleSet::new(std::slice::from_ref(&obstacle)).map_err(SimError::Trajectory)?;
    let away_from_hand = samples
        .iter()
        .all(|s| set.point_is_clear([s.position[0], s.position[1], s.position[2]], hand_clearance));
    let clear_of_arm = |q: &[f64], points: &mut dyn FnMut(&[f64]) -> ArmPoints| {
        let [s, e, f, w] = points(q)?;
        let upper = set.segment_distance_to(0, s.into(), e.into()) - spec.capsules[0].radius;
        let fore = set.segment_distance_to(0, f.into(), w.into()) - spec.capsules[1].radius;
        Ok::<bool, SimError>(upper > 0.01 && fore > 0.01)
    };
    if !away_from_hand || !clear_of_arm(&first, &mut points)? || !clear_of_arm(&last, &mut points)? {
        return Ok(None);
    }
    request.obstacles = vec![obstacle];
    Ok(Some(ElbowSideScene { request, link, goal_posture }))
}

/// The roll-pitch-yaw triple of the same rotation nearest `reference` (of the two equivalent
/// triples, each shifted by multiples of 2π): a planner interpolating from `reference`
/// turns the hand the short way.
pub fn nearest_branch(rpy: [f64; 3], reference: [f64; 3]) -> [f64; 3] {
    use std::f64::consts::PI;
    let shift = |a: f64, r: f64| a + 2.0 * PI * ((r - a) / (2.0 * PI)).round();
    let candidates = [rpy, [rpy[0] + PI, PI - rpy[1], rpy[2] + PI]];
    let mut best = rpy;
    let mut best_distance = f64::INFINITY;
    for c in candidates {
        let shifted = [shift(c[0], reference[0]), shift(c[1], reference[1]), shift(c[2], reference[2])];
        let distance: f64 = shifted.iter().zip(reference).map(|(a, b)| (a - b).powi(2)).sum();
        if distance < best_distance {
            best = shifted;
            best_distance = distance;
        }
    }
    best
}
