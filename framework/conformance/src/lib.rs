//! # humotion-conformance
//!
//! The checks every planner plugin must pass, generic over the [`Planner`] trait, so the same
//! suite runs on a planner in-process and on the same planner loaded from its `cdylib`. Each
//! check is tied to a promise in [`Capabilities`]; a property a planner does not claim is
//! skipped, and the report says so. Third-party plugin authors run it from their own tests:
//!
//! ```no_run
//! # fn planner() -> Box<dyn humotion_sdk::Planner> { unimplemented!() }
//! let mut planner = planner();
//! let report = humotion_conformance::run(planner.as_mut(), &humotion_conformance::Options::default());
//! assert!(report.failures.is_empty(), "{report}");
//! ```
//!
//! The paper's random obstacle scenes are in the `humotion-scenes` crate.
#![deny(missing_docs)]

use std::fmt;

use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    BoundaryState, Capabilities, MotionKnot, Obstacle, ObstacleMotion, PlanError, PlanRequest, Planner,
    Sample, ViaPoint,
};

/// Settings of the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The clearance the planner was configured with (m); obstacle checks require the
    /// sampled path to keep it (minus `clearance_tolerance`).
    pub clearance: f64,
    /// Allowance for the difference between the continuous path and its sampled polyline.
    pub clearance_tolerance: f64,
    /// Tolerance on boundary conditions the planner claims to meet exactly.
    pub exact_tolerance: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self { clearance: 0.2, clearance_tolerance: 1e-4, exact_tolerance: 1e-9 }
    }
}

/// Outcome of one check.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The property holds.
    Passed,
    /// The planner does not claim the property.
    Skipped(&'static str),
    /// The property does not hold.
    Failed(String),
}

/// What the suite found.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Every check with its outcome, in order.
    pub checks: Vec<(&'static str, Outcome)>,
    /// The failed checks' names and messages.
    pub failures: Vec<(&'static str, String)>,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (name, outcome) in &self.checks {
            match outcome {
                Outcome::Passed => writeln!(f, "  pass  {name}")?,
                Outcome::Skipped(why) => writeln!(f, "  skip  {name}: {why}")?,
                Outcome::Failed(why) => writeln!(f, "  FAIL  {name}: {why}")?,
            }
        }
        Ok(())
    }
}

type Check = fn(&mut dyn Planner, &Capabilities, &Options) -> Outcome;

const CHECKS: &[(&str, Check)] = &[
    ("samples are timed at the requested rate, ending exactly at the duration", check_timing),
    ("start position and velocity are met (and acceleration, with moving_start)", check_start),
    ("goal state is met exactly", check_goal),
    ("a moving start (non-zero velocity and acceleration) is honoured", check_moving_start),
    ("orientation DoFs meet their boundary conditions", check_orientation),
    ("forced via points are passed through at their times", check_via_points),
    ("the path keeps the clearance from every obstacle (collision_free)", check_obstacles),
    (
        "the path keeps the clearance from obstacles where they move (moving_obstacles)",
        check_moving_obstacles,
    ),
    ("a goal inside an obstacle is rejected", check_goal_inside_obstacle),
    ("malformed requests are rejected, not planned", check_bad_requests),
    ("planning is deterministic", check_determinism),
];

/// The checks' names, in the order [`run`] runs them ([`run_check`] takes an index here).
pub fn check_names() -> impl ExactSizeIterator<Item = &'static str> {
    CHECKS.iter().map(|(name, _)| *name)
}

/// Runs check `index` of [`check_names`] alone (for tools that isolate each check in its own
/// process); `None` past the last.
pub fn run_check(planner: &mut dyn Planner, index: usize, options: &Options) -> Option<Outcome> {
    let (_, check) = CHECKS.get(index)?;
    let capabilities = planner.describe().capabilities;
    Some(check(planner, &capabilities, options))
}

/// Runs every check on `planner`.
pub fn run(planner: &mut dyn Planner, options: &Options) -> Report {
    let capabilities = planner.describe().capabilities;
    let mut report = Report::default();
    for (name, check) in CHECKS {
        let outcome = check(planner, &capabilities, options);
        if let Outcome::Failed(why) = &outcome {
            report.failures.push((name, why.clone()));
        }
        report.checks.push((name, outcome));
    }
    report
}

fn plan(planner: &mut dyn Planner, request: &PlanRequest) -> Result<Vec<Sample>, PlanError> {
    let mut samples = Vec::new();
    planner.plan(request, &mut samples)?;
    Ok(samples)
}

fn reach() -> PlanRequest {
    PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 100.0)
}

/// Fails the check unless `$cond` holds. NaN compares false, so a NaN fails too.
macro_rules! ensure {
    ($cond:expr, $($msg:tt)*) => {
        let holds: bool = $cond;
        if !holds {
            return Outcome::Failed(format!($($msg)*));
        }
    };
}

macro_rules! planned {
    ($planner:expr, $request:expr) => {
        match plan($planner, $request) {
            Ok(samples) => samples,
            Err(e) => return Outcome::Failed(format!("plan failed: {e}")),
        }
    };
}

/// Whether `sample` meets `state` on `dofs`: position to `exact_tolerance`, velocity to
/// 1e-6, acceleration to 1e-4 (units of the DoFs); the error message says by how much not.
fn meets(
    sample: &Sample,
    state: &BoundaryState,
    dofs: std::ops::Range<usize>,
    o: &Options,
    what: &str,
) -> Outcome {
    let max = |a: &[f64; 6], b: &[f64; 6]| dofs.clone().map(|d| (a[d] - b[d]).abs()).fold(0.0, f64::max);
    let (p, v, a) = (
        max(&sample.position, &state.position),
        max(&sample.velocity, &state.velocity),
        max(&sample.acceleration, &state.acceleration),
    );
    ensure!(
        p < o.exact_tolerance && v < 1e-6 && a < 1e-4,
        "{what} error: position {p:e}, velocity {v:e}, acceleration {a:e} (per second, per second squared)"
    );
    Outcome::Passed
}

fn check_timing(planner: &mut dyn Planner, _: &Capabilities, _: &Options) -> Outcome {
    let request = PlanRequest { duration: 1.234, rate_hz: 50.0, ..reach() };
    let samples = planned!(planner, &request);
    ensure!(
        samples.len() == request.sample_count(),
        "{} samples, expected {}",
        samples.len(),
        request.sample_count()
    );
    for (i, s) in samples.iter().enumerate() {
        let expected = request.sample_time(i, samples.len());
        ensure!((s.t - expected).abs() < 1e-12, "sample {i} at t = {}, expected {expected}", s.t);
    }
    ensure!(
        samples.last().map(|s| s.t) == Some(request.duration),
        "last sample is not at exactly the duration"
    );
    Outcome::Passed
}

fn check_start(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    let request = reach();
    let samples = planned!(planner, &request);
    meets_start(&samples[0], &request.start, 0..3, c, o, "start")
}

/// The start state on `dofs`. A dynamical system (a DMP) starts where and as fast as asked,
/// but its initial acceleration is its own: only planners claiming `moving_start` set it.
fn meets_start(
    sample: &Sample,
    start: &BoundaryState,
    dofs: std::ops::Range<usize>,
    c: &Capabilities,
    o: &Options,
    what: &str,
) -> Outcome {
    if c.moving_start {
        return meets(sample, start, dofs, o, what);
    }
    let p = dofs.clone().map(|d| (sample.position[d] - start.position[d]).abs()).fold(0.0, f64::max);
    let v = dofs.map(|d| (sample.velocity[d] - start.velocity[d]).abs()).fold(0.0, f64::max);
    ensure!(p < o.exact_tolerance && v < 1e-6, "{what} error: position {p:e}, velocity {v:e}");
    Outcome::Passed
}

fn check_goal(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    if !c.exact_goal {
        return Outcome::Skipped("the planner does not claim to meet the goal exactly (exact_goal = false)");
    }
    let request = reach();
    let samples = planned!(planner, &request);
    meets(&samples[samples.len() - 1], &request.goal, 0..3, o, "goal")
}

fn check_moving_start(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    if !c.moving_start {
        return Outcome::Skipped("the planner does not claim moving starts");
    }
    let mut request = reach();
    request.start.velocity[..3].copy_from_slice(&[0.3, -0.2, 0.1]);
    request.start.acceleration[..3].copy_from_slice(&[1.0, 0.5, -0.8]);
    let samples = planned!(planner, &request);
    meets(&samples[0], &request.start, 0..3, o, "moving-start")
}

fn check_orientation(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    if !c.orientation {
        return Outcome::Skipped("the planner plans position only");
    }
    let mut request = reach();
    request.dof_count = 6;
    request.start.position[3..].copy_from_slice(&[0.1, -0.4, 0.3]);
    request.goal.position[3..].copy_from_slice(&[-0.5, 0.2, 1.0]);
    let samples = planned!(planner, &request);
    if let failed @ Outcome::Failed(_) =
        meets_start(&samples[0], &request.start, 3..6, c, o, "orientation start")
    {
        return failed;
    }
    if c.exact_goal {
        return meets(&samples[samples.len() - 1], &request.goal, 3..6, o, "orientation goal");
    }
    Outcome::Passed
}

fn check_via_points(planner: &mut dyn Planner, c: &Capabilities, _: &Options) -> Outcome {
    if !c.via_points {
        return Outcome::Skipped("the planner does not claim forced via points");
    }
    let mut request = reach();
    request.rate_hz = 200.0;
    request.via_points = vec![
        ViaPoint { position: [0.1, 0.3, 0.3], time: 0.7 },
        ViaPoint { position: [0.2, 0.0, -0.1], time: 1.25 },
    ];
    let samples = planned!(planner, &request);
    for via in &request.via_points {
        let Some(s) = samples.iter().find(|s| (s.t - via.time).abs() < 1e-9) else {
            return Outcome::Failed(format!(
                "no sample at the via point's time {} (sampled at 200 Hz)",
                via.time
            ));
        };
        let error = (0..3).map(|d| (s.position[d] - via.position[d]).abs()).fold(0.0, f64::max);
        ensure!(error < 1e-9, "via point {:?} at {} s missed by {error:e} m", via.position, via.time);
    }
    Outcome::Passed
}

fn check_obstacles(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    if !c.collision_free {
        return Outcome::Skipped(
            "the planner does not guarantee collision-free paths (collision_free = false)",
        );
    }
    let mut request = reach();
    request.obstacles = vec![
        Obstacle::Sphere { center: [0.02, 0.05, 0.0], radius: 0.1 },
        Obstacle::Box {
            center: [0.25, -0.2, 0.25],
            half_extents: [0.05, 0.05, 0.05],
            rotation_rpy: [0.3, 0.2, 0.1],
        },
    ];
    let set = match ObstacleSet::new(&request.obstacles) {
        Ok(s) => s,
        Err(e) => return Outcome::Failed(e),
    };
    let samples = planned!(planner, &request);
    let (d, index) =
        set.polyline_distance(samples.iter().map(|s| [s.position[0], s.position[1], s.position[2]]));
    ensure!(
        d >= o.clearance - o.clearance_tolerance,
        "the path comes within {d:.4} m of obstacles[{}], clearance {}",
        index.map_or_else(|| "?".to_owned(), |i| i.to_string()),
        o.clearance
    );
    Outcome::Passed
}

fn check_moving_obstacles(planner: &mut dyn Planner, c: &Capabilities, o: &Options) -> Outcome {
    if !(c.moving_obstacles && c.collision_free) {
        return Outcome::Skipped(
            "the planner does not guarantee collision-free paths around moving obstacles (moving_obstacles and collision_free)",
        );
    }
    // A ball that crosses the straight reach as the hand would pass, and a box whose path
    // crosses it later: frozen where they are written, neither is in the way.
    let mut request = reach();
    request.obstacles = vec![
        Obstacle::Sphere { center: [0.025, -0.55, -0.025], radius: 0.08 },
        Obstacle::Box { center: [0.5, 0.3, 0.3], half_extents: [0.04, 0.04, 0.04], rotation_rpy: [0.0; 3] },
    ];
    request.obstacle_motions = vec![
        ObstacleMotion::Velocity([0.0, 0.6, 0.0]),
        ObstacleMotion::Path(vec![
            MotionKnot { time: 0.5, offset: [0.0; 3] },
            MotionKnot { time: 1.6, offset: [-0.19, -0.56, -0.52] },
            MotionKnot { time: 2.6, offset: [-0.19, -1.76, -0.52] },
        ]),
    ];
    let set = match ObstacleSet::new(&request.obstacles) {
        Ok(s) => s,
        Err(e) => return Outcome::Failed(e),
    };
    let samples = planned!(planner, &request);
    let closest = set.trajectory_clearance(&samples, 0.0, &request.obstacle_motions);
    if let Some(closest) = closest {
        ensure!(
            closest.distance >= o.clearance - o.clearance_tolerance,
            "the path comes within {:.4} m of obstacles[{}] where it is at t = {:.3} s, clearance {}",
            closest.distance,
            closest.obstacle,
            samples[closest.segment].t,
            o.clearance
        );
    }
    Outcome::Passed
}

fn check_goal_inside_obstacle(planner: &mut dyn Planner, c: &Capabilities, _: &Options) -> Outcome {
    if !c.obstacles {
        return Outcome::Skipped("the planner does not take obstacles into account");
    }
    let mut request = reach();
    request.obstacles = vec![Obstacle::Sphere { center: [0.35, -0.3, -0.25], radius: 0.05 }];
    match plan(planner, &request) {
        Err(PlanError::InvalidRequest(_) | PlanError::NoSolution(_)) => Outcome::Passed,
        Err(e) => {
            Outcome::Failed(format!("rejected, but as {e} instead of an invalid request or no solution"))
        }
        Ok(_) => Outcome::Failed("planned a trajectory that ends inside an obstacle".into()),
    }
}

fn check_bad_requests(planner: &mut dyn Planner, _: &Capabilities, _: &Options) -> Outcome {
    let mut cases: Vec<(&str, PlanRequest)> = Vec::new();
    let mut r = reach();
    r.start.position[1] = f64::NAN;
    cases.push(("NaN start", r));
    let mut r = reach();
    r.goal.position[2] = f64::INFINITY;
    cases.push(("infinite goal", r));
    cases.push(("negative duration", PlanRequest { duration: -1.0, ..reach() }));
    cases.push(("zero rate", PlanRequest { rate_hz: 0.0, ..reach() }));
    cases.push((
        "via point after the end",
        PlanRequest { via_points: vec![ViaPoint { position: [0.0; 3], time: 5.0 }], ..reach() },
    ));
    cases.push(("dof_count 4", PlanRequest { dof_count: 4, ..reach() }));
    cases.push((
        "negative sphere radius",
        PlanRequest { obstacles: vec![Obstacle::Sphere { center: [0.0; 3], radius: -0.1 }], ..reach() },
    ));
    for (name, request) in cases {
        match plan(planner, &request) {
            Err(PlanError::InvalidRequest(_)) => {}
            Err(e) => {
                return Outcome::Failed(format!("{name}: rejected as `{e}` instead of an invalid request"));
            }
            Ok(_) => return Outcome::Failed(format!("{name}: planned instead of rejected")),
        }
    }
    Outcome::Passed
}

fn check_determinism(planner: &mut dyn Planner, _: &Capabilities, _: &Options) -> Outcome {
    let mut request = reach();
    request.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.05, 0.0], radius: 0.12 }];
    let first = plan(planner, &request);
    let second = plan(planner, &request);
    match (first, second) {
        (Ok(a), Ok(b)) => {
            ensure!(a == b, "two plans of the same request differ");
            Outcome::Passed
        }
        (Err(a), Err(b)) => {
            ensure!(a == b, "two plans of the same request fail differently: {a} / {b}");
            Outcome::Passed
        }
        _ => Outcome::Failed("the same request once succeeded and once failed".into()),
    }
}
