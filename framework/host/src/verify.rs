//! The host's own check of every plan, independent of the plugin that made it.
//!
//! A plugin's word is not taken for anything a user relies on. After every plan the host
//! checks, from the samples alone:
//!
//! - **the shape of the output**: finite values, times from 0 to the duration in order,
//!   as many samples as the request asks for, the first at the start state;
//! - **the promises the planner makes** ([`humotion_sdk::Capabilities`]): a planner that
//!   claims an exact goal ends within [`GOAL_TOLERANCE`] of it in every planned DoF;
//!
//! A plugin that breaks either gets [`PlanError::Internal`] naming what it broke (exit 3).
//!
//! A simulated run is judged by [`arm_problems`] against [`ArmChecks`].
//!
//! - **safety**: the signed clearance from every obstacle, continuously between samples
//!   (straight segments). A path that comes closer to an obstacle than the required
//!   clearance, or enters it, is [`Verdict::Unsafe`], whoever planned it and whatever the
//!   planner claims. Penetration is reported as a negative clearance, never clamped.

use std::fmt;

use humotion_geometry::{ObstacleSet, PathClearance};
use humotion_sdk::{Capabilities, PlanError, PlanRequest, Sample};

/// How close the last sample must be to the goal (m, or rad for orientation DoFs) when the
/// planner claims [`Capabilities::exact_goal`].
pub const GOAL_TOLERANCE: f64 = 1e-9;

/// What the host requires of a plan beyond its request.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Safety {
    /// The distance (m) the path must keep from every obstacle surface: the `clearance` the
    /// planner was configured with, 0 when it has none.
    pub clearance_m: f64,
}

/// The host's judgement of a plan that had the right shape and kept its promises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Clear of every obstacle by at least the required clearance.
    Ok,
    /// The path comes within the clearance of an obstacle or enters it.
    Unsafe(Violation),
}

impl Verdict {
    /// Whether the plan is safe to use.
    pub fn is_ok(&self) -> bool {
        matches!(self, Verdict::Ok)
    }

    /// The status word for summaries: `ok` or `unsafe`.
    pub fn status(&self) -> &'static str {
        match self {
            Verdict::Ok => "ok",
            Verdict::Unsafe(_) => "unsafe",
        }
    }
}

/// Where a path breaks the clearance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Index into the request's obstacles.
    pub obstacle: usize,
    /// The obstacle's shape (`sphere`, `box`, …).
    pub shape: &'static str,
    /// Signed distance of the path from the obstacle's surface at its closest (m): negative
    /// is the penetration depth.
    pub distance_m: f64,
    /// The clearance required (m).
    pub clearance_m: f64,
    /// When the path is closest (or deepest), s from the start.
    pub time_s: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Violation { obstacle, shape, distance_m, clearance_m, time_s } = self;
        if *distance_m < 0.0 {
            write!(
                f,
                "the path enters obstacles[{obstacle}] ({shape}) {:.4} m deep at t = {time_s:.4} s",
                -distance_m
            )
        } else {
            write!(
                f,
                "the path comes within {distance_m:.4} m of obstacles[{obstacle}] ({shape}) at t = {time_s:.4} s, \
                 inside the clearance of {clearance_m} m"
            )
        }
    }
}

/// Refuses a request the planner has not said it can honour: obstacles for a planner that
/// does not take them into account (it would plan straight through them).
pub fn admit(request: &PlanRequest, name: &str, capabilities: Capabilities) -> Result<(), PlanError> {
    if !request.obstacles.is_empty() && !capabilities.obstacles {
        return Err(PlanError::InvalidRequest(format!(
            "planner `{name}` does not take obstacles into account (it does not claim the `obstacles` \
             capability), but the task has {}; remove them or choose a planner that avoids them",
            request.obstacles.len()
        )));
    }
    if request.has_moving_obstacles() && !capabilities.moving_obstacles {
        let moving = request.obstacle_motions.iter().position(|m| !m.is_fixed()).unwrap_or(0);
        return Err(PlanError::InvalidRequest(format!(
            "planner `{name}` does not plan around moving obstacles (it does not claim the \
             `moving_obstacles` capability), but obstacles[{moving}] moves; fix the obstacles or \
             choose a planner that claims it"
        )));
    }
    Ok(())
}

/// Where the path through `samples` comes closest to (or goes deepest into) `obstacles`
/// (the request's, where they are at t = 0), moving as `request` says: continuously in time
/// ([`ObstacleSet::timed_polyline_clearance`]). Computed once per plan, for [`verify`] and
/// the metrics.
pub fn path_clearance(
    request: &PlanRequest,
    samples: &[Sample],
    obstacles: &ObstacleSet,
) -> Option<PathClearance> {
    obstacles.trajectory_clearance(samples, 0.0, &request.obstacle_motions)
}

/// Checks `samples` planned by `name` for `request` (see the module docs), with `closest`
/// from [`path_clearance`]: `Err` when the plugin broke the output contract or a promise,
/// otherwise the safety verdict.
pub fn verify(
    request: &PlanRequest,
    samples: &[Sample],
    name: &str,
    capabilities: Capabilities,
    closest: Option<PathClearance>,
    safety: Safety,
) -> Result<Verdict, PlanError> {
    let broken = |what: String| Err(PlanError::Internal(format!("planner `{name}` {what}")));
    if let Err(what) = check_shape(request, samples) {
        return broken(what);
    }
    let (first, last) = (&samples[0], &samples[samples.len() - 1]);
    let dofs = request.dof_count;
    if let Some(k) =
        (0..dofs).find(|&k| (first.position[k] - request.start.position[k]).abs() > GOAL_TOLERANCE)
    {
        return broken(format!(
            "returned a first sample that is not the start: DoF {k} is {} instead of {}",
            first.position[k], request.start.position[k]
        ));
    }
    if capabilities.exact_goal
        && let Some(k) =
            (0..dofs).find(|&k| (last.position[k] - request.goal.position[k]).abs() > GOAL_TOLERANCE)
    {
        return broken(format!(
            "claims an exact goal but its last sample misses it by {:.3e} in DoF {k} (tolerance {GOAL_TOLERANCE:e})",
            (last.position[k] - request.goal.position[k]).abs()
        ));
    }
    let Some(closest) = closest else {
        return Ok(Verdict::Ok);
    };
    if closest.distance >= safety.clearance_m {
        return Ok(Verdict::Ok);
    }
    let a = &samples[closest.segment];
    let b = samples.get(closest.segment + 1).unwrap_or(a);
    Ok(Verdict::Unsafe(Violation {
        obstacle: closest.obstacle,
        shape: request.obstacles[closest.obstacle].shape_name(),
        distance_m: closest.distance,
        clearance_m: safety.clearance_m,
        time_s: a.t + closest.fraction * (b.t - a.t),
    }))
}

/// The output contract every planner has: finite values, the request's sample count, times
/// in order from 0 to the duration.
fn check_shape(request: &PlanRequest, samples: &[Sample]) -> Result<(), String> {
    let expected = request.sample_count();
    if samples.len() != expected {
        return Err(format!(
            "returned {} samples; {} s at {} Hz is {expected}",
            samples.len(),
            request.duration,
            request.rate_hz
        ));
    }
    let mut previous = f64::NEG_INFINITY;
    for (i, s) in samples.iter().enumerate() {
        let finite = s.t.is_finite()
            && s.position.iter().chain(&s.velocity).chain(&s.acceleration).all(|x| x.is_finite());
        if !finite {
            return Err(format!("returned a non-finite value in sample {i} (t = {})", s.t));
        }
        if s.t <= previous {
            return Err(format!(
                "returned sample {i} at t = {} not after sample {} at t = {previous}",
                s.t,
                i - 1
            ));
        }
        previous = s.t;
    }
    let time_tolerance = 1e-9 * request.duration.max(1.0);
    let (t0, t_end) = (samples[0].t, samples[expected - 1].t);
    if t0.abs() > time_tolerance || (t_end - request.duration).abs() > time_tolerance {
        return Err(format!(
            "returned samples from t = {t0} s to t = {t_end} s; the request runs from 0 to {} s",
            request.duration
        ));
    }
    Ok(())
}

/// What a simulated run must achieve to be ok (`[arm]` keys in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmChecks {
    /// Largest hand position error at the trajectory's final time (m) [`goal_tolerance`,
    /// default 0.01].
    pub goal_tolerance_m: f64,
    /// Largest hand orientation error then, for 6-DoF references (rad)
    /// [`orientation_tolerance`, default 0.05].
    pub orientation_tolerance_rad: f64,
    /// Largest excursion of any joint past its limits (rad, or m for prismatic joints)
    /// [`limit_tolerance`, default 0.01].
    pub limit_tolerance: f64,
    /// Largest share of steps with a torque at its effort limit [`max_saturated_fraction`,
    /// default 0.05].
    pub max_saturated_fraction: f64,
}

impl Default for ArmChecks {
    fn default() -> Self {
        Self {
            goal_tolerance_m: 0.01,
            orientation_tolerance_rad: 0.05,
            limit_tolerance: 0.01,
            max_saturated_fraction: 0.05,
        }
    }
}

/// Everything that makes a simulated run not ok, in words: the hand missed the goal, a
/// joint left its limits, torques saturated too often, a link hit an obstacle. Empty when
/// the run is ok. `dofs` is the reference's DoF count (orientation is checked for 6).
pub fn arm_problems(summary: &humotion_sim::SimSummary, dofs: usize, checks: &ArmChecks) -> Vec<String> {
    let mut problems = Vec::new();
    let beyond = |value: f64, tolerance: f64| value.is_nan() || value > tolerance;
    if beyond(summary.final_position_error, checks.goal_tolerance_m) {
        problems.push(format!(
            "the hand missed the goal by {:.4} m (tolerance {} m)",
            summary.final_position_error, checks.goal_tolerance_m
        ));
    }
    if dofs == 6 && beyond(summary.final_orientation_error, checks.orientation_tolerance_rad) {
        problems.push(format!(
            "the hand's orientation missed the goal by {:.4} rad (tolerance {} rad)",
            summary.final_orientation_error, checks.orientation_tolerance_rad
        ));
    }
    if summary.max_limit_excursion > checks.limit_tolerance {
        let (joint, time) = summary.worst_limit.clone().unwrap_or_default();
        problems.push(format!(
            "joint `{joint}` went {:.4} rad past its limit at t = {time:.3} s (tolerance {} rad)",
            summary.max_limit_excursion, checks.limit_tolerance
        ));
    }
    let saturated = summary.saturated_steps as f64 / summary.steps.max(1) as f64;
    if saturated > checks.max_saturated_fraction {
        problems.push(format!(
            "torques saturated in {} of {} steps ({:.1} %, tolerance {:.1} %)",
            summary.saturated_steps,
            summary.steps,
            100.0 * saturated,
            100.0 * checks.max_saturated_fraction
        ));
    }
    if let Some((time, link, obstacle)) = &summary.first_collision {
        problems.push(format!(
            "link `{link}` entered obstacles[{obstacle}] at t = {time:.3} s ({:.4} m deep at most)",
            -summary.min_clearance
        ));
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;
    use humotion_sdk::{Obstacle, ObstacleMotion};

    fn straight(request: &PlanRequest) -> Vec<Sample> {
        let n = request.sample_count();
        (0..n)
            .map(|i| {
                let t = request.sample_time(i, n);
                let s = t / request.duration;
                let mut position = [0.0; 6];
                for k in 0..3 {
                    position[k] = request.start.position[k]
                        + s * (request.goal.position[k] - request.start.position[k]);
                }
                Sample { t, position, velocity: [0.0; 6], acceleration: [0.0; 6] }
            })
            .collect()
    }

    const EVERYTHING: Capabilities = Capabilities {
        orientation: false,
        obstacles: true,
        via_points: false,
        exact_goal: true,
        moving_start: false,
        collision_free: false,
        arm: false,
        moving_obstacles: false,
    };

    #[test]
    fn a_path_through_a_sphere_is_unsafe_with_its_depth_and_time() {
        let mut request = PlanRequest::point_to_point([0.0; 3], [1.0, 0.0, 0.0], 1.0, 100.0);
        request.obstacles = vec![Obstacle::Sphere { center: [0.5, 0.03, 0.0], radius: 0.3 }];
        let set = ObstacleSet::new(&request.obstacles).unwrap();
        let samples = straight(&request);
        let Verdict::Unsafe(v) = verify(
            &request,
            &samples,
            "test",
            EVERYTHING,
            path_clearance(&request, &samples, &set),
            Safety::default(),
        )
        .unwrap() else {
            panic!("a path through the sphere passed");
        };
        assert!((v.distance_m + 0.27).abs() < 1e-9, "{v:?}");
        assert!((v.time_s - 0.5).abs() < 1e-9, "{v:?}");
        assert_eq!(v.to_string(), "the path enters obstacles[0] (sphere) 0.2700 m deep at t = 0.5000 s");
    }

    #[test]
    fn a_moving_obstacle_is_checked_where_it_is_at_each_instant() {
        // The hand goes along x in 1 s; a ball written off the path crosses it at t = 0.505,
        // between two samples (10 ms apart), where the hand is.
        let mut request = PlanRequest::point_to_point([0.0; 3], [1.0, 0.0, 0.0], 1.0, 100.0);
        request.obstacles = vec![Obstacle::Sphere { center: [0.505, -0.505, 0.0], radius: 0.05 }];
        request.obstacle_motions = vec![ObstacleMotion::Velocity([0.0, 1.0, 0.0])];
        let set = ObstacleSet::new(&request.obstacles).unwrap();
        let samples = straight(&request);
        let Verdict::Unsafe(v) = verify(
            &request,
            &samples,
            "test",
            EVERYTHING,
            path_clearance(&request, &samples, &set),
            Safety::default(),
        )
        .unwrap() else {
            panic!("a path through the moving ball passed");
        };
        assert!(v.distance_m < -0.03, "{v:?}");
        assert!((v.time_s - 0.505).abs() < 0.005, "{v:?}");
        // The same ball standing where it is written is 0.455 m clear.
        request.obstacle_motions.clear();
        let clear = path_clearance(&request, &samples, &set).unwrap();
        assert!((clear.distance - 0.455).abs() < 1e-9, "{clear:?}");
        // A planner that does not claim moving obstacles is not given the moving scene.
        request.obstacle_motions = vec![ObstacleMotion::Velocity([0.0, 1.0, 0.0])];
        let error = admit(&request, "p", EVERYTHING).unwrap_err();
        assert!(error.to_string().contains("obstacles[0] moves"), "{error}");
        admit(&request, "p", Capabilities { moving_obstacles: true, ..EVERYTHING }).unwrap();
    }

    #[test]
    fn a_path_inside_the_clearance_is_unsafe_and_one_outside_is_ok() {
        let mut request = PlanRequest::point_to_point([0.0; 3], [1.0, 0.0, 0.0], 1.0, 100.0);
        request.obstacles = vec![Obstacle::Sphere { center: [0.5, 0.2, 0.0], radius: 0.1 }];
        let set = ObstacleSet::new(&request.obstacles).unwrap();
        let samples = straight(&request);
        let verdict = |clearance_m| {
            verify(
                &request,
                &samples,
                "t",
                EVERYTHING,
                path_clearance(&request, &samples, &set),
                Safety { clearance_m },
            )
            .unwrap()
        };
        assert!(verdict(0.09).is_ok());
        let Verdict::Unsafe(v) = verdict(0.11) else {
            panic!("0.1 m from the surface passed a clearance of 0.11 m")
        };
        assert!(
            (v.distance_m - 0.1).abs() < 1e-9 && v.to_string().contains("inside the clearance of 0.11 m")
        );
    }

    #[test]
    fn broken_promises_and_malformed_output_are_plugin_errors() {
        let request = PlanRequest::point_to_point([0.0; 3], [1.0, 0.0, 0.0], 1.0, 100.0);
        let set = ObstacleSet::default();
        let check = |samples: &[Sample]| {
            verify(
                &request,
                samples,
                "p",
                EVERYTHING,
                path_clearance(&request, samples, &set),
                Safety::default(),
            )
        };
        let good = straight(&request);
        assert!(check(&good).unwrap().is_ok());
        let mut short = good.clone();
        short.pop();
        assert!(check(&short).unwrap_err().to_string().contains("returned 100 samples"));
        let mut missed = good.clone();
        missed.last_mut().unwrap().position[1] = 1e-6;
        assert!(check(&missed).unwrap_err().to_string().contains("claims an exact goal"));
        let mut nan = good.clone();
        nan[3].velocity[2] = f64::NAN;
        assert!(check(&nan).unwrap_err().to_string().contains("non-finite value in sample 3"));
        let mut late = good.clone();
        late[0].position[0] = 0.1;
        assert!(check(&late).unwrap_err().to_string().contains("not the start"));
        let inexact = Capabilities { exact_goal: false, ..EVERYTHING };
        assert!(
            verify(
                &request,
                &missed,
                "p",
                inexact,
                path_clearance(&request, &missed, &set),
                Safety::default()
            )
            .unwrap()
            .is_ok()
        );
    }

    #[test]
    fn obstacles_are_refused_to_a_planner_that_ignores_them() {
        let mut request = PlanRequest::point_to_point([0.0; 3], [1.0, 0.0, 0.0], 1.0, 100.0);
        assert!(admit(&request, "blind", Capabilities::default()).is_ok());
        request.obstacles = vec![Obstacle::Sphere { center: [0.5, 0.2, 0.0], radius: 0.1 }];
        let e = admit(&request, "blind", Capabilities::default()).unwrap_err();
        assert!(e.to_string().contains("planner `blind` does not take obstacles"), "{e}");
    }
}
