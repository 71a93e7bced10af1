//! Plain-data request and trajectory types shared by host and plugins.
//!
//! Everything here is in SI units: metres, radians, seconds. A request carries up to six
//! degrees of freedom (DoFs): indices 0..3 are the hand position, 3..6 three orientation
//! angles. `dof_count` says how many are planned (3 or 6).

/// Maximum number of degrees of freedom a request or trajectory can carry.
pub const MAX_DOFS: usize = 6;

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

    /// Checks that every number is finite and every size positive.
    pub fn validate(&self) -> Result<(), String> {
        let finite3 = |v: &[f64; 3], what: &str| -> Result<(), String> {
            if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(format!("{what} {v:?} is not finite")) }
        };
        let positive = |x: f64, what: &str| -> Result<(), String> {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("{what} {x} must be a finite number > 0"))
            }
        };
        match self {
            Obstacle::Sphere { center, radius } => {
                finite3(center, "center")?;
                positive(*radius, "radius")
            }
            Obstacle::Box { center, half_extents, rotation_rpy } => {
                finite3(center, "center")?;
                finite3(rotation_rpy, "rotation")?;
                for h in half_extents {
                    positive(*h, "half extent")?;
                }
                Ok(())
            }
            Obstacle::Capsule { a, b, radius } => {
                finite3(a, "a")?;
                finite3(b, "b")?;
                positive(*radius, "radius")
            }
            Obstacle::ConvexHull { points } => {
                if points.len() < 4 {
                    return Err(format!("a convex hull needs at least 4 points, got {}", points.len()));
                }
                points.iter().try_for_each(|p| finite3(p, "point"))
            }
        }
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
    /// Obstacles to keep clear of.
    pub obstacles: Vec<Obstacle>,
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
        }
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

    /// Checks the request for values no planner can accept: NaN or infinite numbers,
    /// a non-positive duration or rate, via points outside the time span or out of order,
    /// malformed obstacles. The message names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        if self.dof_count != 3 && self.dof_count != MAX_DOFS {
            return Err(format!("dof_count must be 3 or 6, got {}", self.dof_count));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(format!("duration must be a finite number of seconds > 0, got {}", self.duration));
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(format!("rate_hz must be a finite number > 0, got {}", self.rate_hz));
        }
        // Guards the host's output allocation against absurd requests (10 h at 1 MHz...).
        const MAX_SAMPLES: f64 = 50_000_000.0;
        if self.duration * self.rate_hz > MAX_SAMPLES {
            return Err(format!(
                "duration × rate_hz = {} samples exceeds the limit of {MAX_SAMPLES}",
                self.duration * self.rate_hz
            ));
        }
        for (name, state) in [("start", &self.start), ("goal", &self.goal)] {
            for (field, values) in [
                ("position", &state.position),
                ("velocity", &state.velocity),
                ("acceleration", &state.acceleration),
            ] {
                if let Some(i) = values[..self.dof_count].iter().position(|x| !x.is_finite()) {
                    return Err(format!("{name} {field}[{i}] is {}, not a finite number", values[i]));
                }
            }
        }
        let mut previous = 0.0;
        for (i, via) in self.via_points.iter().enumerate() {
            if let Some(k) = via.position.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "via_points[{i}].position[{k}] is {}, not a finite number",
                    via.position[k]
                ));
            }
            if !(via.time.is_finite() && via.time > previous && via.time < self.duration) {
                return Err(format!(
                    "via_points[{i}].time = {} must lie in ({previous}, {}) (after the previous via point, before the end)",
                    via.time, self.duration
                ));
            }
            previous = via.time;
        }
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            obstacle.validate().map_err(|e| format!("obstacles[{i}] ({}): {e}", obstacle.shape_name()))?;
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
