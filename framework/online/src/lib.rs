//! # humotion-online
//!
//! Replanning at control rate around moving obstacles. A [`Replanner`] holds the plan in
//! force; every cycle (1 kHz by default) it takes where the obstacles are and how they are
//! expected to move, checks the plan in force against that, and when it no longer keeps the
//! clearance replans from the current *reference* state — position, velocity and
//! acceleration of the plan in force at that instant, so that the reference stays C² across
//! the switch — to the original goal at the original arrival time, checks the new plan, and
//! adopts it ([`Adoption`]: or replans and switches every cycle). A plan that fails or does
//! not pass the checks is not adopted: the last valid plan stays in force. Every cycle's
//! latency is recorded, and a cycle that takes longer than its period is a missed deadline.
//!
//! The checks on a new plan, independent of the planner that made it: the right shape
//! (samples, or cubic pieces that join), the start at the reference state (1e-9 m, 1e-6 m/s,
//! 1e-4 m/s²), the goal when the planner claims an exact one, and the clearance from every
//! obstacle where it is expected at each instant, continuously between samples
//! ([`humotion_geometry::ObstacleSet::timed_polyline_clearance`]).
//!
//! What a cycle knows of the obstacles' future is a [`Prediction`]: the scene's motions
//! ([`Prediction::Exact`], a scene played back), or only where each obstacle is and how fast
//! it moves now ([`Prediction::ConstantVelocity`], what a sensor or an obstacle service
//! gives). [`run`] plays a scene back cycle by cycle and measures the executed (stitched)
//! reference against the obstacles' true motion.
#![deny(missing_docs)]

mod run;

use std::time::{Duration, Instant};

use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    Capabilities, Obstacle, ObstacleMotion, Piece, Pieces, PlanError, PlanRequest, Planner, RequestError,
    Sample, ViaPoint, limits,
};

pub use run::{Observer, OnlineRun, OnlineSummary, Pace, run, run_with, summarize};

/// How far a new plan's first sample may be from the reference state it starts from.
pub const START_TOLERANCE: [f64; 3] = [1e-9, 1e-6, 1e-4];
/// How far the last sample may be from the goal, for a planner that claims an exact goal.
pub const GOAL_TOLERANCE: f64 = 1e-9;
/// How far cubic pieces may jump at their breaks in position and velocity.
pub const JOIN_TOLERANCE: [f64; 2] = [1e-9, 1e-6];

/// What a cycle's plan may know of the obstacles' future.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Prediction {
    /// The scene's own motions (a scene played back: the future is known).
    Exact,
    /// Where each obstacle is now and its velocity now, held from here on: what a sensor or
    /// an obstacle service tells.
    #[default]
    ConstantVelocity,
}

/// When a cycle's new plan replaces the plan in force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Adoption {
    /// Each cycle first checks the plan in force against the obstacles as now predicted; it
    /// replans (from the reference state) and switches only when that plan no longer keeps
    /// the clearance. The default: the fPC family is not closed under restarts (the
    /// remainder of a plan is not a plan of the remaining motion), so switching every cycle
    /// compounds the difference (measured: accelerations past 1e5 m/s² within 1.5 s).
    #[default]
    WhenInvalid,
    /// Every cycle replans and switches: for planners whose plans are their own
    /// continuations (a quintic is), and to measure the worst-case cycle.
    EveryCycle,
}

/// Settings of the online loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineSettings {
    /// Cycles per second (Hz); every cycle replans.
    pub rate_hz: f64,
    /// The clearance (m) a new plan must keep from every obstacle, where it is expected at
    /// each instant, to be adopted: the planner's own `clearance`.
    pub clearance_m: f64,
    /// No replanning in the last `final_hold_s` seconds: the remaining motion is too short to
    /// reshape (the boundary system of a very short motion is ill-conditioned).
    pub final_hold_s: f64,
    /// What a plan may know of the obstacles' future.
    pub prediction: Prediction,
    /// When a new plan replaces the one in force.
    pub adoption: Adoption,
}

impl Default for OnlineSettings {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            clearance_m: 0.0,
            final_hold_s: 0.05,
            prediction: Prediction::ConstantVelocity,
            adoption: Adoption::WhenInvalid,
        }
    }
}

impl OnlineSettings {
    /// The cycle period (s).
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

/// Why online replanning cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OnlineError {
    /// A setting is out of range (the setting, what is wrong).
    #[error("{0}: {1}")]
    Settings(&'static str, String),
    /// The task is not a valid request.
    #[error("the task: {0}")]
    Task(RequestError),
    /// The planner does not claim what replanning needs.
    #[error("{0}")]
    Planner(String),
    /// The first plan, from the start at t = 0, failed: there is nothing to execute.
    #[error("the first plan failed: {0}")]
    FirstPlan(String),
    /// The obstacles could not be observed (a corrupt message, say).
    #[error("the obstacles: {0}")]
    Observer(String),
}

/// What became of one cycle.
#[derive(Debug, Clone, PartialEq)]
pub enum CycleOutcome {
    /// The new plan was adopted.
    Replanned,
    /// The planner failed; the last valid plan stays in force.
    Failed(PlanError),
    /// The planner's plan did not pass a check (named); the last valid plan stays in force.
    Rejected(String),
    /// The plan in force still keeps the clearance from the obstacles as now predicted
    /// ([`Adoption::WhenInvalid`]): kept, no replan.
    Valid,
    /// Within the final hold: no replanning.
    Held,
}

/// One cycle: when, how long it took, and what became of it.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleRecord {
    /// Time of the cycle since the start of the motion (s).
    pub time: f64,
    /// From the cycle's start to the new plan adopted or refused.
    pub latency: Duration,
    /// What happened.
    pub outcome: CycleOutcome,
}

/// A plan in force: its trajectory from its own start time.
#[derive(Debug, Clone, Default)]
struct Plan {
    /// When (since the start of the motion) the plan begins.
    start: f64,
    /// Its duration (s).
    duration: f64,
    /// Its cubic pieces, when the planner offers them.
    pieces: Vec<Piece>,
    /// Its samples at the cycle rate (checked; for a planner without pieces, the plan).
    samples: Vec<Sample>,
}

/// Holds the plan in force and replans it every cycle; see the crate documentation.
#[derive(Debug)]
pub struct Replanner {
    settings: OnlineSettings,
    task: PlanRequest,
    name: String,
    capabilities: Capabilities,
    uses_pieces: bool,
    plan: Plan,
    candidate: Plan,
    request: PlanRequest,
    obstacles: ObstacleSet,
    /// When the plan in force was last found clear, and of which obstacles and motions:
    /// while the obstacles move as predicted then, it stays clear without a new check.
    checked: Option<(f64, Vec<Obstacle>, Vec<ObstacleMotion>)>,
}

/// The obstacles where they are at `t` and their motions from `t` (time counted from `t`),
/// as `prediction` lets a plan at `t` know them, into `obstacles` and `motions`.
pub fn observe(
    task: &PlanRequest,
    t: f64,
    prediction: Prediction,
    obstacles: &mut Vec<Obstacle>,
    motions: &mut Vec<ObstacleMotion>,
) {
    obstacles.clear();
    motions.clear();
    for (i, obstacle) in task.obstacles.iter().enumerate() {
        let motion = task.obstacle_motion(i);
        let (here, from_here) = motion.from_time(t);
        obstacles.push(obstacle.translated(here));
        motions.push(match prediction {
            Prediction::Exact => from_here,
            Prediction::ConstantVelocity => {
                let v = motion.velocity_at(t);
                if v == [0.0; 3] { ObstacleMotion::Fixed } else { ObstacleMotion::Velocity(v) }
            }
        });
    }
    if motions.iter().all(ObstacleMotion::is_fixed) {
        motions.clear();
    }
}

impl Replanner {
    /// Checks the settings and the planner's claims, and makes the first plan from the
    /// task's start at t = 0 (with the obstacles as `settings.prediction` knows them then).
    pub fn start(
        planner: &mut dyn Planner,
        task: PlanRequest,
        settings: OnlineSettings,
    ) -> Result<Self, OnlineError> {
        let s = &settings;
        if !(s.rate_hz.is_finite() && s.rate_hz > 0.0 && s.rate_hz <= limits::RATE_HZ) {
            return Err(OnlineError::Settings(
                "rate_hz",
                format!(
                    "{} is not accepted: expected a number of hertz > 0 and <= {:e}",
                    s.rate_hz,
                    limits::RATE_HZ
                ),
            ));
        }
        if !(s.clearance_m.is_finite() && s.clearance_m >= 0.0) {
            return Err(OnlineError::Settings(
                "clearance",
                format!("{} is not a length >= 0 m", s.clearance_m),
            ));
        }
        if !(s.final_hold_s.is_finite() && s.final_hold_s >= 0.0) {
            return Err(OnlineError::Settings(
                "final_hold",
                format!("{} is not a duration >= 0 s", s.final_hold_s),
            ));
        }
        task.validate().map_err(OnlineError::Task)?;
        if task.duration * s.rate_hz < 2.0 {
            return Err(OnlineError::Settings(
                "rate_hz",
                format!("{} Hz over {} s is less than two cycles", s.rate_hz, task.duration),
            ));
        }
        let info = planner.describe();
        let c = info.capabilities;
        let refuse = |what: &str| {
            OnlineError::Planner(format!(
                "planner `{}` cannot be replanned online: it does not {what}",
                info.name
            ))
        };
        if !c.moving_start {
            return Err(refuse(
                "accept a moving start (the `moving_start` capability), which every replan is",
            ));
        }
        if !task.obstacles.is_empty() && !c.obstacles {
            return Err(refuse("take obstacles into account (`obstacles`)"));
        }
        if task.has_moving_obstacles() && !c.moving_obstacles {
            return Err(refuse("plan around moving obstacles (`moving_obstacles`)"));
        }
        if task.arm.is_some() {
            return Err(OnlineError::Planner(
                "online replanning plans for the hand alone: the task must not describe an arm".into(),
            ));
        }
        let mut replanner = Self {
            settings,
            uses_pieces: planner.offers_pieces(),
            name: info.name,
            capabilities: c,
            plan: Plan::default(),
            candidate: Plan::default(),
            request: task.clone(),
            task,
            obstacles: ObstacleSet::default(),
            checked: None,
        };
        let start = replanner.task.start;
        match replanner.replan(planner, 0.0, start) {
            CycleOutcome::Replanned => Ok(replanner),
            CycleOutcome::Failed(e) => Err(OnlineError::FirstPlan(e.to_string())),
            CycleOutcome::Rejected(why) => Err(OnlineError::FirstPlan(why)),
            CycleOutcome::Held | CycleOutcome::Valid => {
                Err(OnlineError::FirstPlan("the first cycle made no plan".into()))
            }
        }
    }

    /// The task being executed (its start at t = 0, obstacles where they are then).
    pub fn task(&self) -> &PlanRequest {
        &self.task
    }

    /// The settings in force.
    pub fn settings(&self) -> &OnlineSettings {
        &self.settings
    }

    /// The planner's name.
    pub fn planner_name(&self) -> &str {
        &self.name
    }

    /// When the plan in force begins (s since the start of the motion), and its samples at
    /// the cycle rate from there to the end.
    pub fn plan_samples(&self) -> (f64, &[Sample]) {
        (self.plan.start, &self.plan.samples)
    }

    /// The plan in force as cubic pieces from its start, when the planner offers them.
    pub fn plan_pieces(&self) -> Option<(f64, Pieces<'_>)> {
        let view = Pieces::trusted(self.task.dof_count, &self.plan.pieces, self.plan.duration)?;
        self.uses_pieces.then_some((self.plan.start, view))
    }

    /// The reference state at time `t` (s since the start of the motion, within the plan in
    /// force), with `t` as its time.
    pub fn reference_at(&self, t: f64) -> Sample {
        let local = (t - self.plan.start).clamp(0.0, self.plan.duration);
        let mut sample = match self.plan_pieces() {
            Some((_, pieces)) => {
                let mut s = Sample::default();
                pieces.at(local, &mut s);
                s
            }
            None => {
                let last = self.plan.samples.len().saturating_sub(1);
                let index = ((local * self.settings.rate_hz).round() as usize).min(last);
                self.plan.samples.get(index).copied().unwrap_or_default()
            }
        };
        sample.t = t;
        sample
    }

    /// One cycle at time `t` (s since the start of the motion): replans from the reference
    /// state at `t` around `obstacles` (where they are at `t`) moving as `motions` say (from
    /// `t`; empty when none moves), unless `t` is within the final hold.
    pub fn cycle(
        &mut self,
        planner: &mut dyn Planner,
        t: f64,
        obstacles: &[Obstacle],
        motions: &[ObstacleMotion],
    ) -> CycleRecord {
        let began = Instant::now();
        if t >= self.task.duration - self.settings.final_hold_s {
            return CycleRecord { time: t, latency: began.elapsed(), outcome: CycleOutcome::Held };
        }
        let reference = self.reference_at(t);
        let state = humotion_sdk::BoundaryState {
            position: reference.position,
            velocity: reference.velocity,
            acceleration: reference.acceleration,
        };
        self.request.obstacles.clear();
        self.request.obstacles.extend_from_slice(obstacles);
        self.request.obstacle_motions.clear();
        self.request.obstacle_motions.extend_from_slice(motions);
        if self.settings.adoption == Adoption::WhenInvalid && (self.as_predicted(t) || self.still_clear(t)) {
            return CycleRecord { time: t, latency: began.elapsed(), outcome: CycleOutcome::Valid };
        }
        let outcome = self.replan(planner, t, state);
        CycleRecord { time: t, latency: began.elapsed(), outcome }
    }

    /// Whether the request's obstacles (set for `t`) are where the last check of the plan in
    /// force predicted them, moving alike: fixed or at the same constant velocity. Then the
    /// rest of the plan keeps the clearance it was checked for, without a new check.
    fn as_predicted(&self, t: f64) -> bool {
        let Some((since, obstacles, motions)) = &self.checked else { return false };
        let now = (&self.request.obstacles, &self.request.obstacle_motions);
        if obstacles.len() != now.0.len() || motions.len() != now.1.len() {
            return false;
        }
        let steady = |m: &ObstacleMotion| matches!(m, ObstacleMotion::Fixed | ObstacleMotion::Velocity(_));
        if !(motions.iter().all(steady) && motions == now.1) {
            return false;
        }
        obstacles.iter().zip(now.0).enumerate().all(|(i, (then, here))| {
            let moved = motions.get(i).map_or([0.0; 3], |m| m.offset_at(t - since));
            let (a, b) = (then.reference_point(), here.reference_point());
            (0..3).all(|d| (a[d] + moved[d] - b[d]).abs() <= 1e-9)
        })
    }

    /// Remembers that the plan in force is clear of the request's obstacles as set for `t`.
    fn remember_checked(&mut self, t: f64) {
        let (obstacles, motions) = (&self.request.obstacles, &self.request.obstacle_motions);
        match &mut self.checked {
            Some((since, o, m)) => {
                *since = t;
                o.clone_from(obstacles);
                m.clone_from(motions);
            }
            None => self.checked = Some((t, obstacles.clone(), motions.clone())),
        }
    }

    /// Whether the rest of the plan in force, from `t`, keeps the clearance from the
    /// request's obstacles (set for `t`: where they are then, moving from then on).
    fn still_clear(&mut self, t: f64) -> bool {
        let clear = self.check_rest(t);
        if clear {
            self.remember_checked(t);
        }
        clear
    }

    fn check_rest(&mut self, t: f64) -> bool {
        if self.request.obstacles.is_empty() {
            return true;
        }
        let first =
            (((t - self.plan.start) * self.settings.rate_hz).round() as usize).min(self.plan.samples.len());
        let rest = &self.plan.samples[first..];
        if rest.len() < 2 || self.obstacles.rebuild(&self.request.obstacles).is_err() {
            return false;
        }
        self.obstacles
            .trajectory_clearance(rest, rest[0].t, &self.request.obstacle_motions)
            .is_none_or(|c| c.distance >= self.settings.clearance_m - 1e-9)
    }

    /// Plans from `state` at `t` (the request's obstacles already set for `t`), checks the
    /// plan and adopts it.
    fn replan(
        &mut self,
        planner: &mut dyn Planner,
        t: f64,
        state: humotion_sdk::BoundaryState,
    ) -> CycleOutcome {
        let dofs = self.task.dof_count;
        let request = &mut self.request;
        request.start = state;
        request.duration = self.task.duration - t;
        request.rate_hz = self.settings.rate_hz;
        // Forced via points still ahead, on the new plan's clock.
        request.via_points.clear();
        request.via_points.extend(
            self.task
                .via_points
                .iter()
                .filter(|v| v.time - t > 0.5 / self.settings.rate_hz)
                .map(|v| ViaPoint { position: v.position, time: v.time - t }),
        );
        let candidate = &mut self.candidate;
        let count = request.sample_count();
        let planned = if self.uses_pieces {
            planner.plan_pieces(request, &mut candidate.pieces)
        } else {
            planner.plan(request, &mut candidate.samples)
        };
        if let Err(e) = planned {
            return CycleOutcome::Failed(e);
        }
        candidate.start = t;
        candidate.duration = request.duration;
        if self.uses_pieces {
            let view = match Pieces::new(dofs, &candidate.pieces, request.duration) {
                Ok(view) => view,
                Err(e) => return CycleOutcome::Rejected(format!("the planner's pieces: {e}")),
            };
            let [position, velocity, _] = view.largest_jumps();
            if position > JOIN_TOLERANCE[0] || velocity > JOIN_TOLERANCE[1] {
                return CycleOutcome::Rejected(format!(
                    "the planner's pieces do not join: position jumps by {position:.3e}, velocity by {velocity:.3e}"
                ));
            }
            candidate.samples.resize(count, Sample::default());
            view.sample_into(request.rate_hz, &mut candidate.samples);
        } else if candidate.samples.len() != count {
            return CycleOutcome::Rejected(format!(
                "{} samples returned where {count} were asked for",
                candidate.samples.len()
            ));
        }
        if let Some(why) =
            check(&mut self.obstacles, request, &candidate.samples, self.capabilities, self.settings)
        {
            return CycleOutcome::Rejected(why);
        }
        std::mem::swap(&mut self.plan, &mut self.candidate);
        self.remember_checked(t);
        CycleOutcome::Replanned
    }
}

/// The checks of a new plan's samples (crate documentation); the failed one, named.
fn check(
    obstacles: &mut ObstacleSet,
    request: &PlanRequest,
    samples: &[Sample],
    capabilities: Capabilities,
    settings: OnlineSettings,
) -> Option<String> {
    let dofs = request.dof_count;
    if let Some(i) = samples.iter().position(|s| {
        !(s.t.is_finite()
            && s.position.iter().chain(&s.velocity).chain(&s.acceleration).all(|x| x.is_finite()))
    }) {
        return Some(format!("a non-finite value in sample {i}"));
    }
    let (first, last) = (samples.first()?, samples.last()?);
    let start = &request.start;
    for (order, (have, want)) in [
        (&first.position, &start.position),
        (&first.velocity, &start.velocity),
        (&first.acceleration, &start.acceleration),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(d) = (0..dofs).find(|&d| (have[d] - want[d]).abs() > START_TOLERANCE[order]) {
            let what = ["position", "velocity", "acceleration"][order];
            return Some(format!(
                "it does not start from the reference state: {what} of DoF {d} is {} instead of {}",
                have[d], want[d]
            ));
        }
    }
    if capabilities.exact_goal
        && let Some(d) =
            (0..dofs).find(|&d| (last.position[d] - request.goal.position[d]).abs() > GOAL_TOLERANCE)
    {
        return Some(format!(
            "it claims an exact goal and misses it by {:.3e} in DoF {d}",
            (last.position[d] - request.goal.position[d]).abs()
        ));
    }
    if request.obstacles.is_empty() {
        return None;
    }
    if let Err(e) = obstacles.rebuild(&request.obstacles) {
        return Some(e);
    }
    let closest = obstacles.trajectory_clearance(samples, 0.0, &request.obstacle_motions)?;
    (closest.distance < settings.clearance_m - 1e-9).then(|| {
        let at = samples[closest.segment].t;
        format!(
            "it comes within {:.4} m of obstacles[{}] (clearance {} m) {:.3} s ahead",
            closest.distance, closest.obstacle, settings.clearance_m, at
        )
    })
}
