//! A kinematic rollout of the arm along a hand trajectory: where the links go when the hand
//! follows a candidate path, fast enough for a planner to check hundreds of candidates.
//!
//! At every pose of the path the posture takes damped-least-squares steps on the pose error,
//! the hand position before its orientation (as the controller orders them); the redundancy (the null space of the hand's Jacobian) is moved towards the rest
//! posture and away from obstacles: every capsule's closest point to every obstacle within
//! the influence distance ρ is pushed along the obstacle's outward direction with a gain
//! `(1 − d/ρ)²` that vanishes smoothly at ρ (Khatib 1986's control points, with Flacco et
//! al. 2012's distance-scaled gains). The joints are clamped to their limits. It is the
//! controller's redundancy resolution at velocity level, without dynamics: it predicts the
//! posture the torque controller reaches (the elbow's swivel) to a few centimetres, which is
//! what the link clearance a planner keeps must cover.
//!
//! Clearance is checked continuously under the assumption that each capsule's ends move
//! straight between two poses: the distance from a segment to a convex set is 1-Lipschitz in
//! the segment's ends, so between poses with clearances d₀ and d₁ whose ends moved at most Δ
//! the clearance is at least (d₀ + d₁ − Δ) / 2. Against an obstacle that moves
//! ([`ArmRollout::set_motions`]) the distances are taken where it is at each pose, and Δ
//! grows by how far it moved between them (its chord, and its path's distance from the
//! chord where a knot lies between): in the obstacle's frame that is how far the ends moved.

use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::{Isometry3, Matrix3, Matrix6xX, Vector3, Vector6};
use humotion_model::{Chain, Frame, Workspace, pose_error};
use humotion_sdk::ObstacleMotion;

use crate::{ArmSpec, SimError};

/// How the rollout resolves the arm's redundancy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSettings {
    /// Damping λ of the least-squares step (m or rad).
    pub damping: f64,
    /// Fraction of the distance to the rest posture closed per pose in the null space.
    pub rest_gain: f64,
    /// Joint step per pose (rad) of a link point at distance 0 from an obstacle, along the
    /// obstacle's outward direction mapped through the point's Jacobian transpose.
    pub repulsion_gain: f64,
    /// Influence distance ρ (m): obstacles farther from a link surface do not push it.
    pub influence: f64,
    /// Least-squares steps per pose, at least.
    pub iterations: usize,
    /// Least-squares steps per pose, at most.
    pub max_iterations: usize,
}

impl Default for RolloutSettings {
    fn default() -> Self {
        Self {
            damping: 1e-3,
            rest_gain: 0.02,
            repulsion_gain: 0.15,
            influence: 0.15,
            iterations: 2,
            max_iterations: 10,
        }
    }
}

/// Where an arm rollout went closest to an obstacle, or could not follow the hand.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutReport {
    /// Smallest clearance of any capsule from any obstacle surface, continuous between
    /// poses (m; +inf without obstacles).
    pub min_clearance: f64,
    /// That capsule's index, the obstacle's index and the time of the pose after it (s).
    pub closest: Option<(usize, usize, f64)>,
    /// Largest hand position error after the steps at a pose (m): how far the joint limits
    /// kept the arm from the path.
    pub max_hand_error: f64,
    /// When the largest hand error occurred (s).
    pub max_hand_error_time: f64,
}

/// The rate (poses per second) at which planners and the host roll an arm out along a hand
/// path by default (the fPC planner's `arm_check_rate_hz`).
pub const ROLLOUT_RATE_HZ: f64 = 50.0;

/// Joint postures over time (a rollout's, for a controller to follow), interpolated between
/// their instants by cubic Hermite segments with Catmull-Rom tangents: continuous in
/// velocity, so that a controller tracking the posture and its rate is not jerked at every
/// instant (linear interpolation made the rate a staircase and tripled the arm's joint jerk).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PostureTrack {
    dof: usize,
    times: Vec<f64>,
    postures: Vec<f64>,
}

impl PostureTrack {
    /// An empty track of postures of `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self { dof, times: Vec::new(), postures: Vec::new() }
    }

    /// Joints per posture.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Postures held.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether it holds no posture.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Appends `posture` at `time` (s; after the last one).
    pub fn push(&mut self, time: f64, posture: &[f64]) {
        assert_eq!(
            posture.len(),
            self.dof,
            "a posture of {} joints on a track of {}",
            posture.len(),
            self.dof
        );
        debug_assert!(self.times.last().is_none_or(|&last| time >= last));
        self.times.push(time);
        self.postures.extend_from_slice(posture);
    }

    /// The track with every posture replaced by the mean of those within `half_width`
    /// instants of it (fewer at the ends, the first and last kept): a rollout's postures
    /// change where a joint meets its limit or another link comes into an obstacle's reach,
    /// and a controller tracking them stiffly passes those corners on as jerk.
    pub fn smoothed(&self, half_width: usize) -> Self {
        let (n, count) = (self.dof, self.times.len());
        let mut postures = self.postures.clone();
        for k in 1..count.saturating_sub(1) {
            // Symmetric about k, so that a straight run stays straight.
            let w = half_width.min(k).min(count - 1 - k);
            for j in 0..n {
                let sum: f64 = (k - w..=k + w).map(|i| self.postures[i * n + j]).sum();
                postures[k * n + j] = sum / (2 * w + 1) as f64;
            }
        }
        Self { dof: n, times: self.times.clone(), postures }
    }

    /// The posture at `time` into `out`: interpolated, held before the first and after the
    /// last instant. Returns false (and leaves `out`) when the track is empty.
    pub fn at(&self, time: f64, out: &mut [f64]) -> bool {
        let n = self.dof;
        let Some(&last) = self.times.last() else { return false };
        let posture = |k: usize| &self.postures[k * n..(k + 1) * n];
        if time <= self.times[0] {
            out.copy_from_slice(posture(0));
        } else if time >= last {
            out.copy_from_slice(posture(self.times.len() - 1));
        } else {
            let k = self.times.partition_point(|&t| t <= time) - 1;
            let (t0, t1) = (self.times[k], self.times[k + 1]);
            let h = t1 - t0;
            if h <= 0.0 {
                out.copy_from_slice(posture(k + 1));
                return true;
            }
            let u = (time - t0) / h;
            let (u2, u3) = (u * u, u * u * u);
            let (h00, h10, h01, h11) =
                (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
            // Tangents from the neighbours (one-sided at the ends).
            let (before, after) = (k.saturating_sub(1), (k + 2).min(self.times.len() - 1));
            let span = |a: usize, b: usize| (self.times[b] - self.times[a]).max(f64::MIN_POSITIVE);
            let (s0, s1) = (span(before, k + 1), span(k, after));
            for j in 0..n {
                let (p0, p1) = (posture(k)[j], posture(k + 1)[j]);
                let m0 = (p1 - posture(before)[j]) / s0;
                let m1 = (posture(after)[j] - p0) / s1;
                out[j] = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1;
            }
        }
        true
    }
}

/// A reusable kinematic rollout of one arm (allocates nothing per run once built).
#[derive(Debug)]
pub struct ArmRollout {
    chain: Chain,
    ws: Workspace,
    tip: Frame,
    capsules: Vec<(String, Frame, Frame, f64)>,
    rest: Vec<f64>,
    q: Vec<f64>,
    null: Vec<f64>,
    dq: Vec<f64>,
    locked: Vec<bool>,
    free: Matrix6xX<f64>,
    projected: Matrix6xX<f64>,
    ends: Vec<[[f64; 3]; 2]>,
    clearances: Vec<f64>,
    jacobian: Matrix6xX<f64>,
    point_a: Matrix6xX<f64>,
    point_b: Matrix6xX<f64>,
    settings: RolloutSettings,
    /// How the obstacles of the runs move: empty when they stand still, else one per
    /// obstacle (time from the start of the motion).
    motions: Vec<ObstacleMotion>,
    /// The time of the last pose measured, for how far the obstacles moved since.
    previous_time: f64,
}

impl ArmRollout {
    /// The rollout of the arm in `spec`.
    pub fn new(spec: &ArmSpec, settings: RolloutSettings) -> Result<Self, SimError> {
        let chain = Chain::from_urdf_str(&spec.urdf, Some(&spec.base_link), Some(&spec.tip_link))
            .map_err(|e| SimError::Arm(e.to_string()))?;
        if spec.rest_posture.len() != chain.dof() || spec.rest_posture.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Arm(format!(
                "rest posture has {} values; the chain has {} joints",
                spec.rest_posture.len(),
                chain.dof()
            )));
        }
        let capsules = crate::resolve_capsules(&chain, &spec.capsules)?;
        let n = chain.dof();
        Ok(Self {
            ws: Workspace::new(&chain),
            tip: chain.tip(),
            rest: spec.rest_posture.clone(),
            q: vec![0.0; n],
            null: vec![0.0; n],
            dq: vec![0.0; n],
            locked: vec![false; n],
            free: Matrix6xX::zeros(n),
            projected: Matrix6xX::zeros(n),
            ends: vec![[[0.0; 3]; 2]; capsules.len()],
            clearances: Vec::new(),
            jacobian: Matrix6xX::zeros(n),
            point_a: Matrix6xX::zeros(n),
            point_b: Matrix6xX::zeros(n),
            capsules,
            chain,
            settings,
            motions: Vec::new(),
            previous_time: 0.0,
        })
    }

    /// The obstacles of the runs that follow move as `motions` say (one per obstacle, in
    /// the order of the runs' obstacle set; empty: they stand still), the poses' times
    /// counted from the start of the motion.
    pub fn set_motions(&mut self, motions: &[ObstacleMotion]) {
        self.motions.clear();
        self.motions.extend_from_slice(motions);
    }

    /// Where obstacle `o` is displaced at `time`.
    fn shift(&self, o: usize, time: f64) -> Vector3<f64> {
        self.motions.get(o).map_or(Vector3::zeros(), |m| m.offset_at(time).into())
    }

    /// The arm model.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Capsule names, in index order.
    pub fn capsule_name(&self, index: usize) -> &str {
        &self.capsules[index].0
    }

    /// The hand's orientation at posture `q`.
    pub fn hand_rotation(
        &mut self,
        q: &[f64],
    ) -> Result<humotion_model::nalgebra::UnitQuaternion<f64>, SimError> {
        if q.len() != self.chain.dof() || q.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Arm(format!(
                "posture: expected {} finite joint positions",
                self.chain.dof()
            )));
        }
        self.chain.update_at_rest_unchecked(&mut self.ws, q);
        Ok(self.chain.frame_pose(&self.ws, &self.tip).rotation)
    }

    /// The posture the last run ended in.
    pub fn posture(&self) -> &[f64] {
        &self.q
    }

    /// Rolls the arm out from posture `start` (the executing arm's posture at the first
    /// pose) through `poses` (time, hand pose), measuring the links' clearance from
    /// `obstacles`. Stops early, returning what it measured so far, once the clearance falls
    /// below `stop_below` (a planner rejecting a candidate needs no more).
    pub fn run(
        &mut self,
        start: &[f64],
        obstacles: &ObstacleSet,
        poses: impl IntoIterator<Item = (f64, Isometry3<f64>)>,
        stop_below: f64,
    ) -> Result<RolloutReport, SimError> {
        self.run_recording(start, obstacles, poses, stop_below, None)
    }

    /// The links' clearance along the postures of `track` at its instants (continuous between
    /// them, as in [`ArmRollout::run`]): what a controller following the track would keep.
    /// The hand error fields are zero (there is no hand path here).
    pub fn track_clearance(
        &mut self,
        track: &PostureTrack,
        obstacles: &ObstacleSet,
    ) -> Result<RolloutReport, SimError> {
        let n = self.chain.dof();
        self.check_track(track)?;
        let mut report = self.begin_measurement(obstacles);
        for (k, &time) in track.times.iter().enumerate() {
            self.q.copy_from_slice(&track.postures[k * n..(k + 1) * n]);
            self.chain.update_at_rest_unchecked(&mut self.ws, &self.q);
            self.measure(obstacles, k == 0, time, &mut report);
        }
        Ok(report)
    }

    /// [`ArmRollout::run`], appending the posture at every pose to `track` (a reference
    /// for the controller: [`crate::Simulator::follow_postures`]).
    pub fn run_recording(
        &mut self,
        start: &[f64],
        obstacles: &ObstacleSet,
        poses: impl IntoIterator<Item = (f64, Isometry3<f64>)>,
        stop_below: f64,
        mut track: Option<&mut PostureTrack>,
    ) -> Result<RolloutReport, SimError> {
        let n = self.chain.dof();
        if let Some(track) = &track {
            self.check_track(track)?;
        }
        if start.len() != n || start.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Arm(format!("start posture: expected {n} finite joint positions")));
        }
        self.q.copy_from_slice(start);
        let mut report = self.begin_measurement(obstacles);
        let mut first = true;
        for (time, target) in poses {
            // At least `iterations` steps; more, up to `max_iterations`, while the hand is
            // off the pose by more than 0.1 mm (where limits bind, one step closes little).
            for i in 0..self.settings.max_iterations.max(self.settings.iterations) {
                let off = self.step(obstacles, &target, time);
                if i + 1 >= self.settings.iterations && off < 1e-4 {
                    break;
                }
            }
            self.chain.update_at_rest_unchecked(&mut self.ws, &self.q);
            let pose = self.chain.frame_pose(&self.ws, &self.tip);
            let hand_error = (target.translation.vector - pose.translation.vector).norm();
            if hand_error > report.max_hand_error {
                report.max_hand_error = hand_error;
                report.max_hand_error_time = time;
            }
            self.measure(obstacles, first, time, &mut report);
            if let Some(track) = track.as_deref_mut() {
                track.push(time, &self.q);
            }
            first = false;
            if report.min_clearance < stop_below {
                break;
            }
        }
        Ok(report)
    }

    /// One damped least-squares step towards `target` with the null-space motion. A joint
    /// at a limit that the step would push further is taken out of the step (its column of
    /// the Jacobian and its null-space motion zeroed) and the step is solved again, so the
    /// other joints take over the hand's task, as the controller's limit handling does.
    /// Returns the hand's position error before the step (m).
    fn step(&mut self, obstacles: &ObstacleSet, target: &Isometry3<f64>, time: f64) -> f64 {
        let n = self.chain.dof();
        let s = self.settings;
        self.chain.update_at_rest_unchecked(&mut self.ws, &self.q);
        let pose = self.chain.frame_pose(&self.ws, &self.tip);
        let error = pose_error(&pose, target);
        let off = error.fixed_rows::<3>(0).norm();
        self.chain.frame_jacobian(&self.ws, &self.tip, &mut self.jacobian);
        for j in 0..n {
            self.null[j] = s.rest_gain * (self.rest[j] - self.q[j]);
        }
        if s.repulsion_gain > 0.0 {
            self.add_repulsion(obstacles, time);
        }
        self.locked.fill(false);
        for _ in 0..3 {
            if !self.solve_step(&error) {
                return off;
            }
            let mut changed = false;
            for k in 0..n {
                let joint = &self.chain.joints()[k];
                let next = self.q[k] + self.dq[k];
                if !self.locked[k] && (next > joint.upper || next < joint.lower) {
                    self.locked[k] = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        for k in 0..n {
            self.q[k] += self.dq[k];
        }
        self.chain.clamp_to_limits(&mut self.q);
        off
    }

    /// The step by priority over the joints not locked, as the controller orders its tasks:
    /// from the null-space motion z, the hand position first (x += J_P⁺ (e_P − J_P x)), then
    /// the orientation in the position's null space (Ĵ_O = J_O N_P, damped more as it loses
    /// rank: Chiaverini's variable damping), then the position once more for what rounding
    /// took. When too few joints remain free for the whole pose, the orientation gives
    /// before the position does.
    fn solve_step(&mut self, error: &Vector6<f64>) -> bool {
        let n = self.chain.dof();
        let damping = self.settings.damping;
        for k in 0..n {
            self.dq[k] = if self.locked[k] { 0.0 } else { self.null[k] };
            for r in 0..6 {
                self.free[(r, k)] = if self.locked[k] { 0.0 } else { self.jacobian[(r, k)] };
            }
        }
        let j = &self.free;
        let gram = |a: usize, b: usize, m: &Matrix6xX<f64>, w: &Matrix6xX<f64>| -> Matrix3<f64> {
            Matrix3::from_fn(|p, q| (0..n).map(|k| m[(a + p, k)] * w[(b + q, k)]).sum())
        };
        let residual = |x: &[f64], rows: usize| -> Vector3<f64> {
            Vector3::from_fn(|p, _| error[rows + p] - (0..n).map(|k| j[(rows + p, k)] * x[k]).sum::<f64>())
        };
        let Some(position_inverse) =
            (gram(0, 0, j, j) + Matrix3::identity() * damping * damping).try_inverse()
        else {
            return false;
        };
        let weights = position_inverse * residual(&self.dq, 0);
        for k in 0..n {
            self.dq[k] += (0..3).map(|p| j[(p, k)] * weights[p]).sum::<f64>();
        }
        // Ĵ_O = J_O − (J_O J_Pᵀ) A⁻¹ J_P, in rows 3..6 of `projected`.
        let mix = gram(3, 0, j, j) * position_inverse;
        for k in 0..n {
            for p in 0..3 {
                self.projected[(3 + p, k)] =
                    j[(3 + p, k)] - (0..3).map(|l| mix[(p, l)] * j[(l, k)]).sum::<f64>();
            }
        }
        let orientation = gram(3, 3, &self.projected, &self.projected);
        let eigenvalues = orientation.symmetric_eigenvalues();
        let (smallest, largest) = (eigenvalues.min(), eigenvalues.max().max(0.0));
        let threshold = 1e-3 * largest;
        let variable =
            if smallest < threshold { 1e-2 * largest * (1.0 - smallest.max(0.0) / threshold) } else { 0.0 };
        let regularised = orientation + Matrix3::identity() * (damping * damping).max(variable);
        let Some(orientation_inverse) = regularised.try_inverse() else { return false };
        let weights = orientation_inverse * residual(&self.dq, 3);
        for k in 0..n {
            self.dq[k] += (0..3).map(|p| self.projected[(3 + p, k)] * weights[p]).sum::<f64>();
        }
        let correction = position_inverse * residual(&self.dq, 0);
        for k in 0..n {
            self.dq[k] += (0..3).map(|p| j[(p, k)] * correction[p]).sum::<f64>();
        }
        true
    }

    /// Adds to `null` the push of every obstacle (where it is at `time`) within the
    /// influence distance on every capsule's closest point.
    fn add_repulsion(&mut self, obstacles: &ObstacleSet, time: f64) {
        let n = self.chain.dof();
        let (rho, gain) = (self.settings.influence, self.settings.repulsion_gain);
        let zero = Vector3::zeros();
        for c in 0..self.capsules.len() {
            let (_, from, to, radius) = &self.capsules[c];
            let a = self.chain.point_position(&self.ws, from, &zero);
            let b = self.chain.point_position(&self.ws, to, &zero);
            let mut jacobians_ready = false;
            for o in 0..obstacles.len() {
                // In the obstacle's frame (the directions are the same there).
                let shift = self.shift(o, time);
                let (a_rel, b_rel) = (a - shift, b - shift);
                let (centre_distance, s) =
                    obstacles.segment_signed_distance_to(o, a_rel.into(), b_rel.into());
                let d = centre_distance - radius;
                if d >= rho {
                    continue;
                }
                let x = a_rel + (b_rel - a_rel) * s;
                let Some(outward) = obstacles.outward_direction(o, x.into()).map(Vector3::from) else {
                    continue;
                };
                if !jacobians_ready {
                    self.chain.point_jacobian(&self.ws, from.body, &a, &mut self.point_a);
                    self.chain.point_jacobian(&self.ws, to.body, &b, &mut self.point_b);
                    jacobians_ready = true;
                }
                let weight = gain * (1.0 - d.max(0.0) / rho).powi(2);
                for k in 0..n {
                    let column = self.point_a.fixed_view::<3, 1>(0, k) * (1.0 - s)
                        + self.point_b.fixed_view::<3, 1>(0, k) * s;
                    self.null[k] += weight * column.dot(&outward);
                }
            }
        }
    }

    fn check_track(&self, track: &PostureTrack) -> Result<(), SimError> {
        let n = self.chain.dof();
        if track.dof() != n {
            return Err(SimError::Arm(format!(
                "a posture track of {} joints for an arm of {n}",
                track.dof()
            )));
        }
        Ok(())
    }

    /// Clears the clearances kept between poses; an empty report.
    fn begin_measurement(&mut self, obstacles: &ObstacleSet) -> RolloutReport {
        self.clearances.clear();
        self.clearances.resize(self.capsules.len() * obstacles.len(), f64::INFINITY);
        RolloutReport {
            min_clearance: f64::INFINITY,
            closest: None,
            max_hand_error: 0.0,
            max_hand_error_time: 0.0,
        }
    }

    /// Clearances at the current posture; the continuous bound against the previous pose.
    fn measure(&mut self, obstacles: &ObstacleSet, first: bool, time: f64, report: &mut RolloutReport) {
        let zero = Vector3::zeros();
        for c in 0..self.capsules.len() {
            let (_, from, to, radius) = &self.capsules[c];
            let a: [f64; 3] = self.chain.point_position(&self.ws, from, &zero).into();
            let b: [f64; 3] = self.chain.point_position(&self.ws, to, &zero).into();
            let [pa, pb] = self.ends[c];
            let moved = if first { 0.0 } else { distance(a, pa).max(distance(b, pb)) };
            self.ends[c] = [a, b];
            for o in 0..obstacles.len() {
                let (shift, obstacle_moved) = match self.motions.get(o) {
                    Some(motion) if !first => {
                        let (before, now) = (motion.offset_at(self.previous_time), motion.offset_at(time));
                        (now, distance(now, before) + motion.deviation_from_chord(self.previous_time, time))
                    }
                    Some(motion) => (motion.offset_at(time), 0.0),
                    None => ([0.0; 3], 0.0),
                };
                let relative = |p: [f64; 3]| std::array::from_fn(|d| p[d] - shift[d]);
                let d = obstacles.segment_signed_distance_to(o, relative(a), relative(b)).0 - radius;
                let slot = &mut self.clearances[c * obstacles.len() + o];
                let between = if first { d } else { 0.5 * (d + *slot - moved - obstacle_moved) };
                *slot = d;
                let worst = d.min(between);
                if worst < report.min_clearance {
                    report.min_clearance = worst;
                    report.closest = Some((c, o, time));
                }
            }
        }
        self.previous_time = time;
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_posture_track_interpolates_between_its_instants_and_holds_its_ends() {
        let mut track = PostureTrack::new(2);
        let mut out = [9.0, 9.0];
        assert!(track.is_empty() && !track.at(0.0, &mut out) && out == [9.0, 9.0]);
        track.push(0.0, &[0.0, 1.0]);
        track.push(0.02, &[0.2, 1.0]);
        track.push(0.04, &[0.2, 0.0]);
        assert_eq!(track.len(), 3);
        // Through its postures, held beyond its ends.
        for (t, expected) in [(-1.0, [0.0, 1.0]), (0.02, [0.2, 1.0]), (0.04, [0.2, 0.0]), (5.0, [0.2, 0.0])] {
            assert!(track.at(t, &mut out));
            assert!(
                (out[0] - expected[0]).abs() < 1e-12 && (out[1] - expected[1]).abs() < 1e-12,
                "t = {t}: {out:?}"
            );
        }
        // A straight run of postures stays straight (Catmull-Rom reproduces lines).
        let mut line = PostureTrack::new(1);
        for k in 0..5 {
            line.push(k as f64 * 0.02, &[0.3 * k as f64]);
        }
        let mut value = [0.0];
        for t in [0.005, 0.013, 0.031, 0.066] {
            line.at(t, &mut value);
            assert!((value[0] - 15.0 * t).abs() < 1e-12, "t = {t}: {value:?}");
        }
        // The rate is continuous across a posture: equal one-sided differences there.
        let rate = |t: f64, dt: f64| {
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            track.at(t, &mut a);
            track.at(t + dt, &mut b);
            (b[1] - a[1]) / dt
        };
        let (left, right) = (rate(0.02 - 1e-7, 1e-7), rate(0.02, 1e-7));
        assert!((left - right).abs() < 1e-3 * left.abs().max(1.0), "{left} vs {right}");
    }
    #[test]
    fn smoothing_keeps_lines_and_ends_and_rounds_corners() {
        let mut track = PostureTrack::new(1);
        for k in 0..11 {
            // A ramp up to k = 5, flat after: one corner.
            track.push(k as f64 * 0.02, &[0.1 * (k.min(5)) as f64]);
        }
        let smooth = track.smoothed(2);
        let mut value = [0.0];
        for (k, expected) in [(0, 0.0), (2, 0.2), (5, 0.44), (10, 0.5)] {
            smooth.at(k as f64 * 0.02, &mut value);
            assert!((value[0] - expected).abs() < 1e-12, "k = {k}: {value:?}");
        }
    }
}
