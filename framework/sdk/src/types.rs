//! Plain-data request and trajectory types shared by host and plugins.
//!
//! Everything here is in SI units: metres, radians, seconds. A request carries up to six
//! degrees of freedom (DoFs): indices 0..3 are the hand position, 3..6 three orientation
//! angles. `dof_count` says how many are planned (3 or 6).

use crate::motion::ObstacleMotion;

/// Maximum number of degrees of freedom a request or trajectory can carry.
pub const MAX_DOFS: usize = 6;

/// The physical ranges a valid request lies in ([`PlanRequest::validate`]). They are far
/// beyond any arm or avatar (a reach of kilometres, a day-long motion) and exist so that no
/// number a user types can overflow the arithmetic or the memory of a planner: squared
/// distances of coordinates up to 1e3 m stay exact to 1e-10 m.
pub mod limits {
    /// Largest |position| of any DoF and |coordinate| of any via point or obstacle (m or rad).
    pub const POSITION: f64 = 1e3;
    /// Largest |velocity| of any DoF at the start or goal (m/s or rad/s).
    pub const VELOCITY: f64 = 1e3;
    /// Largest |acceleration| of any DoF at the start or goal (m/s² or rad/s²).
    pub const ACCELERATION: f64 = 1e5;
    /// Longest motion (s): one day.
    pub const DURATION: f64 = 86_400.0;
    /// Highest output rate (Hz). The lowest is one sample interval over the duration.
    pub const RATE_HZ: f64 = 1e5;
    /// Largest obstacle size: radius or half extent (m).
    pub const OBSTACLE_SIZE: f64 = 1e3;
    /// Most obstacles in one request.
    pub const OBSTACLES: usize = 10_000;
    /// Most points of one convex hull.
    pub const HULL_POINTS: usize = 10_000;
    /// Most via points in one request.
    pub const VIA_POINTS: usize = 1_000;
    /// Most knots of one moving obstacle's path.
    pub const MOTION_KNOTS: usize = 100_000;

    /// `x` as a user would write it in a message: `-3e284`, not three hundred digits.
    pub fn shown(x: f64) -> String {
        if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) { format!("{x:e}") } else { format!("{x}") }
    }
}

/// Position, velocity and acceleration of every DoF at one instant.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundaryState {
    /// Positions (m) and, from index 3, angles (rad).
    pub position: [f64; MAX_DOFS],
    /// First time derivatives (m/s, rad/s).
    pub velocity: [f64; MAX_DOFS],
    /// Second time derivatives (m/s², rad/s²).
    pub acceleration: [f64; MAX_DOFS],
}

impl BoundaryState {
    /// A state at rest at `position`.
    pub fn at_rest(position: [f64; MAX_DOFS]) -> Self {
        Self { position, ..Self::default() }
    }
}

/// One output sample of a trajectory. `#[repr(C)]`: this is also the ABI and wire layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time since the start of the trajectory (s).
    pub t: f64,
    /// Positions (m) then angles (rad); entries past `dof_count` are zero.
    pub position: [f64; MAX_DOFS],
    /// Velocities (m/s, rad/s).
    pub velocity: [f64; MAX_DOFS],
    /// Accelerations (m/s², rad/s²).
    pub acceleration: [f64; MAX_DOFS],
}

/// A point the hand must pass through at a given time.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViaPoint {
    /// Hand position (m).
    pub position: [f64; 3],
    /// Time since the start (s), strictly inside (0, duration).
    pub time: f64,
}

/// An obstacle the hand must keep clear of. Shapes are those parry can model.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Obstacle {
    /// A ball.
    Sphere {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m), > 0.
        radius: f64,
    },
    /// An oriented box.
    Box {
        /// Centre (m).
        center: [f64; 3],
        /// Half side lengths along the box axes (m), each > 0.
        half_extents: [f64; 3],
        /// Orientation as roll, pitch, yaw about fixed x, y, z (rad), applied in that order.
        rotation_rpy: [f64; 3],
    },
    /// A capsule: all points within `radius` of the segment `a`–`b`.
    Capsule {
        /// First end of the axis (m).
        a: [f64; 3],
        /// Second end of the axis (m).
        b: [f64; 3],
        /// Radius (m), > 0.
        radius: f64,
    },
    /// The convex hull of a point set (at least four points, not coplanar).
    ConvexHull {
        /// Points (m).
        points: Vec<[f64; 3]>,
    },
}

impl Obstacle {
    /// Short name of the shape, as written in configuration files.
    pub fn shape_name(&self) -> &'static str {
        match self {
            Obstacle::Sphere { .. } => "sphere",
            Obstacle::Box { .. } => "box",
            Obstacle::Capsule { .. } => "capsule",
            Obstacle::ConvexHull { .. } => "convex_hull",
        }
    }

    /// The point that stands for where the shape is: a sphere's or box's centre, the middle
    /// of a capsule's axis, the mean of a hull's points. A path's `center` places it, and a
    /// moving obstacle's path is this point's.
    pub fn reference_point(&self) -> [f64; 3] {
        match self {
            Obstacle::Sphere { center, .. } | Obstacle::Box { center, .. } => *center,
            Obstacle::Capsule { a, b, .. } => std::array::from_fn(|d| 0.5 * (a[d] + b[d])),
            Obstacle::ConvexHull { points } => {
                let n = points.len().max(1) as f64;
                std::array::from_fn(|d| points.iter().map(|p| p[d]).sum::<f64>() / n)
            }
        }
    }

    /// The same shape translated by `offset` (m): where a moving obstacle is at an instant
    /// ([`crate::ObstacleMotion::offset_at`]).
    pub fn translated(&self, offset: [f64; 3]) -> Obstacle {
        let moved = |p: &[f64; 3]| -> [f64; 3] { std::array::from_fn(|d| p[d] + offset[d]) };
        match self {
            Obstacle::Sphere { center, radius } => {
                Obstacle::Sphere { center: moved(center), radius: *radius }
            }
            Obstacle::Box { center, half_extents, rotation_rpy } => Obstacle::Box {
                center: moved(center),
                half_extents: *half_extents,
                rotation_rpy: *rotation_rpy,
            },
            Obstacle::Capsule { a, b, radius } => {
                Obstacle::Capsule { a: moved(a), b: moved(b), radius: *radius }
            }
            Obstacle::ConvexHull { points } => {
                Obstacle::ConvexHull { points: points.iter().map(moved).collect() }
            }
        }
    }

    /// Checks that every number is finite and every size positive. The error's field is
    /// relative to the obstacle (`radius`, `center[1]`, `half_extents[2]`, `points[4][0]`).
    pub fn validate(&self) -> Result<(), RequestError> {
        fn coordinates(v: &[f64; 3], field: &str) -> Result<(), RequestError> {
            match v.iter().position(|x| !x.is_finite()) {
                Some(i) => Err(RequestError::new(format!("{field}[{i}]"), not_finite(v[i]))),
                None => match v.iter().position(|x| x.abs() > limits::POSITION) {
                    Some(i) => Err(RequestError::new(
                        format!("{field}[{i}]"),
                        out_of_range(v[i], limits::POSITION, "m"),
                    )),
                    None => Ok(()),
                },
            }
        }
        // The field's name is only built for an error: validating allocates nothing.
        fn size(x: f64, field: impl FnOnce() -> String) -> Result<(), RequestError> {
            if x.is_finite() && x > 0.0 && x <= limits::OBSTACLE_SIZE {
                Ok(())
            } else {
                Err(RequestError::new(
                    field(),
                    format!(
                        "{} is not accepted: expected a length in metres > 0 and <= {:e}",
                        shown(x),
                        limits::OBSTACLE_SIZE
                    ),
                ))
            }
        }
        match self {
            Obstacle::Sphere { center, radius } => {
                coordinates(center, "center")?;
                size(*radius, || "radius".into())
            }
            Obstacle::Box { center, half_extents, rotation_rpy } => {
                coordinates(center, "center")?;
                coordinates(rotation_rpy, "rotation_rpy")?;
                for (i, h) in half_extents.iter().enumerate() {
                    size(*h, || format!("half_extents[{i}]"))?;
                }
                Ok(())
            }
            Obstacle::Capsule { a, b, radius } => {
                coordinates(a, "a")?;
                coordinates(b, "b")?;
                size(*radius, || "radius".into())
            }
            Obstacle::ConvexHull { points } => {
                if points.len() < 4 || points.len() > limits::HULL_POINTS {
                    return Err(RequestError::new(
                        "points",
                        format!(
                            "a convex hull needs at least 4 and at most {} points, got {}",
                            limits::HULL_POINTS,
                            points.len()
                        ),
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    coordinates(p, "points").map_err(|e| {
                        RequestError::new(format!("points[{i}]{}", &e.field["points".len()..]), e.message)
                    })?;
                }
                Ok(())
            }
        }
    }
}

fn out_of_range(x: f64, limit: f64, unit: &str) -> String {
    format!("{} is not accepted: expected a value within ±{limit:e} {unit}", shown(x))
}

use limits::shown;

fn not_finite(x: f64) -> String {
    format!("{x} is not accepted: expected a finite number")
}

/// Why a [`PlanRequest`] is invalid: the offending field, as a path into the request
/// (`duration`, `start.position[1]`, `goal.velocity[4]`, `via_points[0].time`,
/// `obstacles[2].radius`), and what is wrong with it. Hosts map the field back to where the
/// user wrote it (a configuration file's line).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct RequestError {
    /// Path of the offending field inside the request.
    pub field: String,
    /// What is wrong and what would be accepted.
    pub message: String,
}

impl RequestError {
    /// An error at `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self { field: field.into(), message: message.into() }
    }

    /// The same error with `prefix.` put before its field (e.g. `obstacles[2]`).
    pub fn within(mut self, prefix: &str) -> Self {
        self.field = format!("{prefix}.{}", self.field);
        self
    }
}

/// Everything a planner needs to plan one motion.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// Number of planned DoFs: 3 (position) or 6 (position and orientation).
    pub dof_count: usize,
    /// State at t = 0. Velocity and acceleration may be non-zero (replanning from motion).
    pub start: BoundaryState,
    /// State required at t = `duration`.
    pub goal: BoundaryState,
    /// Movement duration (s), > 0.
    pub duration: f64,
    /// Output sampling rate (Hz), > 0.
    pub rate_hz: f64,
    /// Points the hand must pass through, in increasing time order.
    pub via_points: Vec<ViaPoint>,
    /// Obstacles to keep clear of, each where it is at t = 0.
    pub obstacles: Vec<Obstacle>,
    /// How the obstacles move: empty when none moves, else one entry per obstacle, in the
    /// same order ([`ObstacleMotion`]). A planner that does not claim
    /// [`crate::Capabilities::moving_obstacles`] is not given a request in which one moves.
    pub obstacle_motions: Vec<ObstacleMotion>,
    /// The arm that will execute the plan, for planners that keep its links clear too
    /// ([`crate::Capabilities::arm`]); `None` plans for the hand alone. Shared, not copied,
    /// when a request is cloned.
    pub arm: Option<std::sync::Arc<crate::arm::ArmDescription>>,
}

impl PlanRequest {
    /// A rest-to-rest position-only request without obstacles.
    pub fn point_to_point(start: [f64; 3], goal: [f64; 3], duration: f64, rate_hz: f64) -> Self {
        let pad = |p: [f64; 3]| [p[0], p[1], p[2], 0.0, 0.0, 0.0];
        Self {
            dof_count: 3,
            start: BoundaryState::at_rest(pad(start)),
            goal: BoundaryState::at_rest(pad(goal)),
            duration,
            rate_hz,
            via_points: Vec::new(),
            obstacles: Vec::new(),
            obstacle_motions: Vec::new(),
            arm: None,
        }
    }

    /// Whether any obstacle moves.
    pub fn has_moving_obstacles(&self) -> bool {
        self.obstacle_motions.iter().any(|m| !m.is_fixed())
    }

    /// How obstacle `index` moves (fixed when the request gives no motions).
    pub fn obstacle_motion(&self, index: usize) -> &ObstacleMotion {
        static FIXED: ObstacleMotion = ObstacleMotion::Fixed;
        self.obstacle_motions.get(index).unwrap_or(&FIXED)
    }

    /// The obstacles where they are at time `t` (s).
    pub fn obstacles_at(&self, t: f64) -> Vec<Obstacle> {
        self.obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| o.translated(self.obstacle_motion(i).offset_at(t)))
            .collect()
    }

    /// Number of output samples at `rate_hz` over `[0, duration]`, both ends included.
    ///
    /// The last sample is always at exactly `duration`, so the count is
    /// `ceil(duration * rate_hz) + 1`, with a tolerance for rounding.
    pub fn sample_count(&self) -> usize {
        let steps = self.duration * self.rate_hz;
        let rounded = steps.round();
        let steps = if (steps - rounded).abs() < 1e-9 * steps.max(1.0) { rounded } else { steps.ceil() };
        steps as usize + 1
    }

    /// Output sample times: `i / rate_hz`, with the last one exactly `duration`.
    pub fn sample_time(&self, index: usize, count: usize) -> f64 {
        if index + 1 >= count { self.duration } else { index as f64 / self.rate_hz }
    }

    /// Most samples a request may ask for: beyond this the output alone would take
    /// gigabytes (10 h at 1 kHz is 36 million). A guard, not a physical limit.
    pub const MAX_SAMPLES: f64 = 50_000_000.0;

    /// The one definition of a valid request: finite numbers within the physical ranges of
    /// [`limits`] everywhere, at least one sample interval and a sample count within
    /// [`PlanRequest::MAX_SAMPLES`], via points in
    /// time order strictly inside the motion, well-formed obstacles. The error names the
    /// offending field (see [`RequestError`]); whether a planner can serve a valid request
    /// (orientation, via points, a start inside an obstacle) is its own `can_service`.
    pub fn validate(&self) -> Result<(), RequestError> {
        if self.dof_count != 3 && self.dof_count != MAX_DOFS {
            return Err(RequestError::new("dof_count", format!("must be 3 or 6, got {}", self.dof_count)));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= limits::DURATION) {
            return Err(RequestError::new(
                "duration",
                format!(
                    "{} is not accepted: expected a number of seconds > 0 and <= {}",
                    shown(self.duration),
                    limits::DURATION
                ),
            ));
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= limits::RATE_HZ) {
            return Err(RequestError::new(
                "rate_hz",
                format!(
                    "{} is not accepted: expected a number of hertz > 0 and <= {:e}",
                    shown(self.rate_hz),
                    limits::RATE_HZ
                ),
            ));
        }
        if self.duration * self.rate_hz < 1.0 {
            return Err(RequestError::new(
                "rate_hz",
                format!(
                    "{} Hz over {} s is less than one sample interval: a trajectory needs at least a start and an end sample",
                    shown(self.rate_hz),
                    shown(self.duration)
                ),
            ));
        }
        if self.duration * self.rate_hz > Self::MAX_SAMPLES {
            return Err(RequestError::new(
                "rate_hz",
                format!(
                    "{} Hz over {} s is {:.3e} samples, more than the limit of {:.0e}",
                    self.rate_hz,
                    self.duration,
                    self.duration * self.rate_hz,
                    Self::MAX_SAMPLES
                ),
            ));
        }
        for (name, state) in [("start", &self.start), ("goal", &self.goal)] {
            for (field, values, limit, unit) in [
                ("position", &state.position, limits::POSITION, "m or rad"),
                ("velocity", &state.velocity, limits::VELOCITY, "m/s or rad/s"),
                ("acceleration", &state.acceleration, limits::ACCELERATION, "m/s² or rad/s²"),
            ] {
                if let Some(i) = values[..self.dof_count].iter().position(|x| !x.is_finite()) {
                    return Err(RequestError::new(format!("{name}.{field}[{i}]"), not_finite(values[i])));
                }
                if let Some(i) = values[..self.dof_count].iter().position(|x| x.abs() > limit) {
                    return Err(RequestError::new(
                        format!("{name}.{field}[{i}]"),
                        out_of_range(values[i], limit, unit),
                    ));
                }
            }
        }
        if self.via_points.len() > limits::VIA_POINTS {
            return Err(RequestError::new(
                "via_points",
                format!(
                    "{} via points are more than the limit of {}",
                    self.via_points.len(),
                    limits::VIA_POINTS
                ),
            ));
        }
        if self.obstacles.len() > limits::OBSTACLES {
            return Err(RequestError::new(
                "obstacles",
                format!(
                    "{} obstacles are more than the limit of {}",
                    self.obstacles.len(),
                    limits::OBSTACLES
                ),
            ));
        }
        let mut previous = 0.0;
        for (i, via) in self.via_points.iter().enumerate() {
            if let Some(k) = via.position.iter().position(|x| !x.is_finite() || x.abs() > limits::POSITION) {
                let message = if via.position[k].is_finite() {
                    out_of_range(via.position[k], limits::POSITION, "m")
                } else {
                    not_finite(via.position[k])
                };
                return Err(RequestError::new(format!("via_points[{i}].position[{k}]"), message));
            }
            if !(via.time.is_finite() && via.time > previous && via.time < self.duration) {
                return Err(RequestError::new(
                    format!("via_points[{i}].time"),
                    format!(
                        "{} s is not accepted: expected a time after the previous via point ({previous} s) and before the end ({} s)",
                        via.time, self.duration
                    ),
                ));
            }
            previous = via.time;
        }
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            obstacle.validate().map_err(|e| e.within(&format!("obstacles[{i}]")))?;
        }
        if !self.obstacle_motions.is_empty() && self.obstacle_motions.len() != self.obstacles.len() {
            return Err(RequestError::new(
                "obstacle_motions",
                format!(
                    "{} motions for {} obstacles: give none or one per obstacle",
                    self.obstacle_motions.len(),
                    self.obstacles.len()
                ),
            ));
        }
        for (i, motion) in self.obstacle_motions.iter().enumerate() {
            motion.validate().map_err(|e| e.within(&format!("obstacles[{i}]")))?;
        }
        if let Some(arm) = &self.arm {
            arm.validate().map_err(|e| e.within("arm"))?;
        }
        Ok(())
    }
}

/// A sampled trajectory. Samples are equally spaced at the request's rate, except that the
/// last one is at exactly the request's duration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Number of meaningful DoFs in every sample (3 or 6).
    pub dof_count: usize,
    /// The samples, in time order.
    pub samples: Vec<Sample>,
}

/// How a plan was obtained: the paper's direct plan, or with one or two sampled via points.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlanStage {
    /// Start to goal (through forced via points only), no search needed.
    #[default]
    Direct = 0,
    /// One sampled via point per colliding leg (the paper's method).
    OneViaPoint = 1,
    /// The second stage: two sampled via points in at least one leg.
    TwoViaPoints = 2,
    /// The planner does not use via points (e.g. a dynamical-system planner).
    NotApplicable = 3,
}

impl PlanStage {
    /// Decodes the ABI value; unknown values map to `None`.
    pub fn from_u32(value: u32) -> Option<Self> {
        Some(match value {
            0 => Self::Direct,
            1 => Self::OneViaPoint,
            2 => Self::TwoViaPoints,
            3 => Self::NotApplicable,
            _ => return None,
        })
    }

    /// Lower-case name used in summaries and CSV files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Direct => "direct",
            Self::OneViaPoint => "one_via",
            Self::TwoViaPoints => "two_via",
            Self::NotApplicable => "n/a",
        }
    }
}

/// What a planner says about a successful plan, besides the samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanReport {
    /// How the plan was obtained.
    pub stage: PlanStage,
    /// Every via point of the final trajectory (forced and sampled), in time order.
    pub via_points: Vec<ViaPoint>,
    /// Candidate trajectories the planner evaluated for collisions.
    pub candidates_evaluated: u64,
}
