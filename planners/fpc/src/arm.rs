//! Arm-aware planning: when the request describes the executing arm, a candidate hand
//! trajectory is kept only if the arm can follow it with every link clear.
//!
//! The check is a kinematic rollout of the arm ([`humotion_sim::rollout`]) from the arm's
//! start posture along the candidate, at `arm_check_rate_hz` poses per second (continuous
//! between poses as that module bounds it), with the capsules the request names. It runs
//! after the hand's own collision check passes, in the search's order (shortest first), so
//! the kept trajectory is the shortest one that both the hand and the arm clear. A leg's
//! rollout starts at t = 0 and covers the legs already fixed, since the arm's posture at a
//! leg's start depends on them. When obstacles move, the rollout takes every obstacle of
//! the request where it is at each pose (the hand's own check takes the still and the
//! moving ones apart).

use std::sync::Arc;

use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::UnitQuaternion;
use humotion_model::pose_from_rpy;
use humotion_sdk::{ArmDescription, PlanError, PlanRequest};
use humotion_sim::ArmSpec;
use humotion_sim::rollout::{ArmRollout, RolloutReport, RolloutSettings};

use crate::model::{GroupModel, locate, write_between};
use crate::plan::Segment;

/// The rollout of the last arm seen, rebuilt only when a request describes another arm
/// (parsing a URDF takes far longer than a plan).
#[derive(Debug, Default)]
pub struct ArmCache {
    built: Option<(Arc<ArmDescription>, ArmRollout)>,
    knots: Vec<[[f64; 4]; 2]>,
    orientation_knots: Vec<[[f64; 4]; 2]>,
    /// Every obstacle of a request whose obstacles move, for the rollout (which takes each
    /// where it is at each pose).
    scene: ObstacleSet,
}

fn same_arm(a: &ArmDescription, b: &ArmDescription) -> bool {
    a.urdf == b.urdf
        && a.base_link == b.base_link
        && a.tip_link == b.tip_link
        && a.rest_posture == b.rest_posture
        && a.capsules == b.capsules
}

/// The rollout for `arm`, built when `built` holds none or another arm's.
fn rollout_for<'c>(
    built: &'c mut Option<(Arc<ArmDescription>, ArmRollout)>,
    arm: &Arc<ArmDescription>,
) -> Result<&'c mut ArmRollout, PlanError> {
    let reusable = built.as_ref().is_some_and(|(seen, _)| Arc::ptr_eq(seen, arm) || same_arm(seen, arm));
    if !reusable {
        let spec = ArmSpec::from_description(arm);
        let rollout = ArmRollout::new(&spec, RolloutSettings::default())
            .map_err(|e| PlanError::InvalidRequest(format!("arm: {e}")))?;
        if rollout.chain().dof() != arm.start_posture.len() {
            return Err(PlanError::InvalidRequest(format!(
                "arm.start_posture: {} values; the arm from `{}` to `{}` has {} joints",
                arm.start_posture.len(),
                arm.base_link,
                arm.tip_link,
                rollout.chain().dof()
            )));
        }
        *built = Some((Arc::clone(arm), rollout));
    }
    match built {
        Some((_, rollout)) => Ok(rollout),
        None => Err(PlanError::Internal("the arm rollout was not built".into())),
    }
}

/// Largest distance (m) of the rolled-out hand from a candidate path: beyond it the joint
/// limits keep the arm from following the candidate.
pub const FOLLOW_TOLERANCE: f64 = 0.005;

/// One plan's arm gate: the rollout, the request's arm and what the search learnt.
#[derive(Debug)]
pub struct ArmGate<'a> {
    rollout: &'a mut ArmRollout,
    knots: &'a mut Vec<[[f64; 4]; 2]>,
    arm: &'a ArmDescription,
    /// With moving obstacles: all of the request's, which the rollout checks instead of the
    /// still ones the search hands it.
    scene: Option<&'a ObstacleSet>,
    /// Orientation knots (6-DoF requests), combined once per plan.
    orientation: Option<&'a [[[f64; 4]; 2]]>,
    /// The hand orientation a 3-DoF request holds (the start posture's).
    held: UnitQuaternion<f64>,
    duration: f64,
    intervals: usize,
    step: f64,
    /// Rollouts per leg.
    candidates: usize,
    /// Rollouts still allowed in the current search stage.
    budget: usize,
    /// Rollouts of the current leg's earlier stages.
    leg_rollouts: usize,
    /// The candidate of the current leg that came closest to being accepted: its report.
    best_rejected: Option<RolloutReport>,
}

/// Settings of the arm check (plugin parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSettings {
    /// Poses per second of the rollout.
    pub rate_hz: f64,
    /// Rollouts per leg and search stage before the search gives up.
    pub candidates: usize,
}

impl<'a> ArmGate<'a> {
    /// The gate for `request` (which has an arm), or the request's error.
    pub fn new(
        cache: &'a mut ArmCache,
        groups: &[GroupModel],
        request: &'a PlanRequest,
        settings: ArmSettings,
    ) -> Result<Option<Self>, PlanError> {
        let Some(arm) = &request.arm else { return Ok(None) };
        let ArmCache { built, knots, orientation_knots, scene } = cache;
        let rollout = rollout_for(built, arm)?;
        let scene = if request.has_moving_obstacles() {
            scene.rebuild(&request.obstacles).map_err(PlanError::InvalidRequest)?;
            rollout.set_motions(&request.obstacle_motions);
            Some(&*scene)
        } else {
            rollout.set_motions(&[]);
            None
        };
        let held = rollout
            .hand_rotation(&arm.start_posture)
            .map_err(|e| PlanError::InvalidRequest(format!("arm: {e}")))?;
        let orientation = if request.dof_count == 6 {
            let group = &groups[1];
            let rhs = crate::plan::orientation_rhs(request);
            group.combine_knots(&group.lane_weights(&rhs), orientation_knots);
            Some(orientation_knots.as_slice())
        } else {
            None
        };
        Ok(Some(Self {
            rollout,
            knots,
            arm,
            scene,
            orientation,
            held,
            duration: request.duration,
            intervals: groups[0].intervals(),
            step: 1.0 / settings.rate_hz,
            candidates: settings.candidates,
            budget: settings.candidates,
            leg_rollouts: 0,
            best_rejected: None,
        }))
    }

    /// Starts a leg: no rejection seen yet, a fresh rollout budget.
    pub fn begin_leg(&mut self) {
        self.budget = self.candidates;
        self.leg_rollouts = 0;
        self.best_rejected = None;
    }

    /// Starts a search stage (one or two via points): a fresh rollout budget.
    pub fn begin_stage(&mut self) {
        self.leg_rollouts += self.candidates - self.budget;
        self.budget = self.candidates;
    }

    /// Whether the leg's rollout budget is spent.
    pub fn exhausted(&self) -> bool {
        self.budget == 0
    }

    /// Rollouts run in the current leg.
    pub fn leg_rollouts(&self) -> usize {
        self.leg_rollouts + self.candidates - self.budget
    }

    /// Whether the arm rejected any candidate in this plan.
    pub fn rejected_any(&self) -> bool {
        self.best_rejected.is_some()
    }

    /// Whether the arm follows `segments` (from t = 0, in time order) with every link at
    /// least the arm's `link_clearance` from every obstacle. Counts against the budget.
    pub fn accepts(&mut self, position: &GroupModel, obstacles: &ObstacleSet, segments: &[&Segment]) -> bool {
        self.budget = self.budget.saturating_sub(1);
        let Some(last) = segments.last() else { return true };
        let end = last.start_time + last.duration;
        let count = (end / self.step).ceil() as usize + 1;
        let mut current = usize::MAX;
        let mut inverse = 0.0;
        let knots = &mut *self.knots;
        let (orientation, held, duration, intervals, step) =
            (self.orientation, self.held, self.duration, self.intervals, self.step);
        let poses = (0..count).map(|i| {
            let t = (i as f64 * step).min(end);
            let segment = segments.iter().rposition(|s| t >= s.start_time).unwrap_or(0);
            if segment != current {
                current = segment;
                position.combine_knots(&position.lane_weights(&segments[segment].tau_rhs()), knots);
                inverse = 1.0 / segments[segment].duration;
            }
            let mut sample = humotion_sdk::Sample::default();
            let (k, u) = locate(intervals, (t - segments[segment].start_time) * inverse);
            write_between(&mut sample, 0, (&knots[k], &knots[k + 1]), u, intervals as f64, inverse);
            let p = [sample.position[0], sample.position[1], sample.position[2]];
            let pose = match orientation {
                Some(o) => {
                    let (k, u) = locate(intervals, t / duration);
                    write_between(&mut sample, 3, (&o[k], &o[k + 1]), u, intervals as f64, 1.0 / duration);
                    pose_from_rpy(p, [sample.position[3], sample.position[4], sample.position[5]])
                }
                None => {
                    let mut pose = pose_from_rpy(p, [0.0; 3]);
                    pose.rotation = held;
                    pose
                }
            };
            (t, pose)
        });
        let clearance = self.arm.link_clearance;
        let obstacles = self.scene.unwrap_or(obstacles);
        let Ok(report) = self.rollout.run(&self.arm.start_posture, obstacles, poses, clearance) else {
            return false;
        };
        if report.min_clearance >= clearance && report.max_hand_error <= FOLLOW_TOLERANCE {
            return true;
        }
        let score = |r: &RolloutReport| r.min_clearance.min(clearance) - r.max_hand_error;
        if self.best_rejected.as_ref().is_none_or(|best| score(&report) > score(best)) {
            self.best_rejected = Some(report);
        }
        false
    }

    /// Why the arm rejected every candidate of a leg, for the error message.
    pub fn explain(&self) -> String {
        match &self.best_rejected {
            Some(report) if report.max_hand_error > FOLLOW_TOLERANCE => format!(
                "the arm cannot follow the best of them within its joint limits: its hand ends up {:.4} m from the path at t ≈ {:.2} s, where {FOLLOW_TOLERANCE} m is allowed",
                report.max_hand_error, report.max_hand_error_time
            ),
            Some(report) => match report.closest {
                Some((capsule, _, _)) if report.min_clearance >= self.arm.link_clearance => format!(
                    "the arm's link `{}` keeps its clearance on the best of them but the hand ends up {:.4} m from the path",
                    self.rollout.capsule_name(capsule),
                    report.max_hand_error
                ),
                Some((capsule, obstacle, time)) => format!(
                    "on every one the arm's link `{}` comes closer than the {} m kept to an obstacle (on the best, obstacles[{obstacle}] at t ≈ {time:.2} s)",
                    self.rollout.capsule_name(capsule),
                    self.arm.link_clearance
                ),
                None => "the arm could not follow them".into(),
            },
            None => "no candidate reached the arm check".into(),
        }
    }
}
