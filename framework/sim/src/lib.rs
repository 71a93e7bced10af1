//! # humotion-sim
//!
//! The arm simulator: a [`Chain`] driven by any [`Controller`] along a planned hand
//! trajectory, integrated at a fixed step, with every arm link checked against the
//! obstacles as a capsule.
//!
//! - [`ArmSpec`]: the robot (URDF), its base and hand links, rest posture and link
//!   capsules; [`ArmSpec::human`] is humotion's default arm.
//! - [`Simulator::run`]: finds the initial posture by inverse kinematics (the hand at the
//!   trajectory's start, the redundancy towards rest), activates the controller, and steps
//!   the dynamics; each step is handed to a callback as an [`ArmRow`] and summarised in a
//!   [`SimSummary`].
//! - The reference between trajectory samples is the quintic Hermite interpolant of their
//!   positions, velocities and accelerations (C², so the controller sees no steps at the
//!   planner's sample rate).
//! - Integrators: RK4 with the torque held over the step (the default: energy kept to about
//!   1e-7 of the motion's kinetic energy over 5 s at 1 kHz for a freely swinging arm), and
//!   semi-implicit Euler (one dynamics evaluation per step; first order: about 2 % energy
//!   error on the same swing, growing slowly, because with a configuration-dependent mass
//!   matrix it is not symplectic in (q, q̇)).
//!
//! ```
//! use humotion_computed_torque::{ComputedTorque, Params};
//! use humotion_sim::{ArmSpec, SimSettings, Simulator};
//! use humotion_sdk::Sample;
//! let spec = ArmSpec::human();
//! let mut sim = Simulator::new(spec.clone(), SimSettings::default()).unwrap();
//! let chain = humotion_model::human_arm();
//! let mut controller = ComputedTorque::new(chain, Params::default(), &spec.rest_posture, &[]).unwrap();
//! // Hold the rest posture's hand position for half a second.
//! let (hand, _) = controller.hand_pose(&spec.rest_posture);
//! let mut hold = Sample::default();
//! hold.position[..3].copy_from_slice(&hand);
//! let summary = sim.run(&mut controller, &[hold], 3, &[], 0.5, |_| {}).unwrap();
//! assert!(summary.final_position_error < 1e-4);
//! ```
#![deny(missing_docs)]

mod arm;
pub mod rollout;
pub mod scenes;

pub(crate) use arm::resolve_capsules;
pub use arm::{ArmSpec, Capsule, HUMAN_REST_POSTURE};
use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::{Isometry3, Translation3, Vector3};
use humotion_model::{Chain, Frame, IkOptions, Workspace, pose_error, pose_from_rpy, rpy_of};
use humotion_sdk::{ControlInput, Controller, JointState, Obstacle, ObstacleMotion, ObstacleState, Sample};

/// Fixed-step integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// q̇ += h q̈(q, q̇); q += h q̇ — one dynamics evaluation per step, first-order energy error.
    SemiImplicitEuler,
    /// Classical Runge-Kutta on (q, q̇) with the torque held over the step (zero-order hold,
    /// as a real torque interface applies it).
    #[default]
    Rk4,
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Control and integration rate (Hz), default 1000.
    pub rate_hz: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Clamp torques to the URDF effort limits (default yes).
    pub torque_limits: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self { rate_hz: 1000.0, integrator: Integrator::Rk4, torque_limits: true }
    }
}

/// Why a simulation could not run or stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The arm specification is unusable.
    #[error("arm: {0}")]
    Arm(String),
    /// The trajectory is unusable (empty, NaN, unreachable start).
    #[error("trajectory: {0}")]
    Trajectory(String),
    /// The controller refused.
    #[error("controller at t = {time:.3} s: {message}")]
    Controller {
        /// Simulation time (s).
        time: f64,
        /// Its message.
        message: String,
    },
    /// The state stopped being finite.
    #[error("simulation diverged at t = {time:.3} s (joint `{joint}` not finite)")]
    Diverged {
        /// Simulation time (s).
        time: f64,
        /// The joint.
        joint: String,
    },
}

/// One simulated control step.
#[derive(Debug, Clone, Copy)]
pub struct ArmRow<'a> {
    /// Time (s).
    pub t: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub qd: &'a [f64],
    /// Applied torques.
    pub tau: &'a [f64],
    /// Hand position and roll, pitch, yaw.
    pub hand: [f64; 6],
    /// Reference position and roll, pitch, yaw (held orientation for 3-DoF references).
    pub reference: [f64; 6],
    /// Signed distance of each capsule from each obstacle surface (m), capsule-major.
    pub distances: &'a [f64],
}

/// The figures of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSummary {
    /// Control steps simulated.
    pub steps: usize,
    /// Hand position error at the trajectory's final time (m).
    pub final_position_error: f64,
    /// Hand orientation error at the trajectory's final time (rad).
    pub final_orientation_error: f64,
    /// Hand position error at the end of the run, after settling (m).
    pub settled_position_error: f64,
    /// RMS hand position error over the trajectory (m).
    pub tracking_rms_position: f64,
    /// RMS hand orientation error over the trajectory (rad).
    pub tracking_rms_orientation: f64,
    /// Largest hand position error over the trajectory (m).
    pub max_position_error: f64,
    /// Mean norm of the hand's translational jerk over the trajectory (m/s³).
    pub mean_jerk_translation: f64,
    /// Mean norm of the hand's angular jerk, d²ω/dt² (rad/s³).
    pub mean_jerk_orientation: f64,
    /// Mean absolute joint jerk, averaged over joints (rad/s³).
    pub mean_jerk_joints: f64,
    /// The same translational measure on the reference the controller was given (m/s³).
    pub reference_jerk_translation: f64,
    /// The same angular measure on the reference (rad/s³; its angular velocity is taken from
    /// consecutive reference orientations).
    pub reference_jerk_orientation: f64,
    /// Smallest capsule clearance from any obstacle surface (m; +inf without obstacles).
    pub min_clearance: f64,
    /// The capsule and obstacle of the smallest clearance.
    pub closest: Option<(String, usize)>,
    /// When the smallest clearance occurred (s).
    pub min_clearance_time: f64,
    /// First contact of any link with any obstacle: (time, capsule, obstacle index).
    pub first_collision: Option<(f64, String, usize)>,
    /// Steps at which a torque hit its effort limit.
    pub saturated_steps: usize,
    /// Largest joint-limit excursion over the run (rad or m; 0 when within limits).
    pub max_limit_excursion: f64,
    /// The joint of the largest excursion and when it happened (s), if any joint left its
    /// limits.
    pub worst_limit: Option<(String, f64)>,
}

/// Quintic Hermite interpolation of the reference at `t` (clamped to the trajectory).
pub fn reference_at(trajectory: &[Sample], dofs: usize, t: f64) -> Sample {
    let Some(first) = trajectory.first() else { return Sample::default() };
    let last = trajectory[trajectory.len() - 1];
    if trajectory.len() == 1 || t < first.t {
        // Before the start (or a single pose): hold it.
        return Sample { t, velocity: [0.0; 6], acceleration: [0.0; 6], ..*first };
    }
    if t >= last.t {
        let mut s = last;
        s.t = t;
        s.velocity = [0.0; 6];
        s.acceleration = [0.0; 6];
        return s;
    }
    // Samples are evenly spaced in practice; fall back to a search when they are not.
    let period = (last.t - first.t) / (trajectory.len() - 1) as f64;
    let mut i = (((t - first.t) / period) as usize).min(trajectory.len() - 2);
    while i > 0 && trajectory[i].t > t {
        i -= 1;
    }
    while i + 2 < trajectory.len() && trajectory[i + 1].t <= t {
        i += 1;
    }
    let (a, b) = (&trajectory[i], &trajectory[i + 1]);
    let h = b.t - a.t;
    let mut out = Sample { t, ..Sample::default() };
    if h <= 0.0 {
        out.position = a.position;
        return out;
    }
    let s = (t - a.t) / h;
    let (s2, s3) = (s * s, s * s * s);
    let (s4, s5) = (s3 * s, s3 * s2);
    // Quintic Hermite basis and its derivatives in s.
    let h0 = [
        1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
        -30.0 * s2 + 60.0 * s3 - 30.0 * s4,
        -60.0 * s + 180.0 * s2 - 120.0 * s3,
    ];
    let h1 = [
        s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
        1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
        -36.0 * s + 96.0 * s2 - 60.0 * s3,
    ];
    let h2 = [
        0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
        s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4,
        1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3,
    ];
    let h5 = [
        10.0 * s3 - 15.0 * s4 + 6.0 * s5,
        30.0 * s2 - 60.0 * s3 + 30.0 * s4,
        60.0 * s - 180.0 * s2 + 120.0 * s3,
    ];
    let h4 = [
        -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
        -12.0 * s2 + 28.0 * s3 - 15.0 * s4,
        -24.0 * s + 84.0 * s2 - 60.0 * s3,
    ];
    let h3 = [0.5 * s3 - s4 + 0.5 * s5, 1.5 * s2 - 4.0 * s3 + 2.5 * s4, 3.0 * s - 12.0 * s2 + 10.0 * s3];
    let scale = [1.0, 1.0 / h, 1.0 / (h * h)];
    for d in 0..dofs.min(6) {
        let (p0, v0, a0) = (a.position[d], a.velocity[d] * h, a.acceleration[d] * h * h);
        let (p1, v1, a1) = (b.position[d], b.velocity[d] * h, b.acceleration[d] * h * h);
        let value = |k: usize| {
            (h0[k] * p0 + h1[k] * v0 + h2[k] * a0 + h5[k] * p1 + h4[k] * v1 + h3[k] * a1) * scale[k]
        };
        out.position[d] = value(0);
        out.velocity[d] = value(1);
        out.acceleration[d] = value(2);
    }
    out
}

/// Where the hand is to be at each control step: a planned trajectory, or one that changes
/// while the arm moves (an online replanner's reference). Asked once per step, in
/// increasing time.
pub trait Reference {
    /// The reference at the start (t = 0): where the initial posture puts the hand.
    fn start(&self) -> Sample;
    /// The motion's duration (s); a run lasts this plus its settle time, and the hand is
    /// measured against the goal at its end.
    fn duration(&self) -> f64;
    /// The reference at `t` (s since the start of the motion, possibly past its end), with
    /// `t` as its time; an error ends the run, named.
    fn at(&mut self, t: f64) -> Result<Sample, String>;
}

/// A planned trajectory as a [`Reference`]: the quintic Hermite interpolant of its samples
/// ([`reference_at`]), from its first sample's time.
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    samples: &'a [Sample],
    dofs: usize,
}

impl<'a> Trajectory<'a> {
    /// The samples (at least one, all finite) of a `dofs`-DoF trajectory.
    pub fn new(samples: &'a [Sample], dofs: usize) -> Result<Self, SimError> {
        if samples.is_empty() {
            return Err(SimError::Trajectory("no samples".into()));
        }
        if let Some(s) = samples.iter().find(|s| {
            s.position[..dofs.min(6)]
                .iter()
                .chain(&s.velocity[..dofs.min(6)])
                .chain(&s.acceleration[..dofs.min(6)])
                .any(|v| !v.is_finite())
                || !s.t.is_finite()
        }) {
            return Err(SimError::Trajectory(format!("sample at t = {} s is not finite", s.t)));
        }
        Ok(Self { samples, dofs })
    }
}

impl Reference for Trajectory<'_> {
    fn start(&self) -> Sample {
        self.samples[0]
    }

    fn duration(&self) -> f64 {
        self.samples[self.samples.len() - 1].t - self.samples[0].t
    }

    fn at(&mut self, t: f64) -> Result<Sample, String> {
        let t0 = self.samples[0].t;
        Ok(Sample { t, ..reference_at(self.samples, self.dofs, t0 + t) })
    }
}

/// The obstacles of a run: where they are at t = 0 and how they move from there (`motions`
/// empty when none moves, else one per obstacle).
#[derive(Debug, Clone, Copy, Default)]
pub struct Scene<'a> {
    /// The obstacles at t = 0.
    pub obstacles: &'a [Obstacle],
    /// Their motions.
    pub motions: &'a [ObstacleMotion],
}

impl<'a> Scene<'a> {
    /// Obstacles that stand still.
    pub fn fixed(obstacles: &'a [Obstacle]) -> Self {
        Self { obstacles, motions: &[] }
    }

    /// Whether any obstacle moves.
    pub fn moves(&self) -> bool {
        !self.motions.iter().all(ObstacleMotion::is_fixed)
    }

    fn validate(&self) -> Result<(), SimError> {
        if !self.motions.is_empty() && self.motions.len() != self.obstacles.len() {
            return Err(SimError::Trajectory(format!(
                "{} obstacle motions for {} obstacles",
                self.motions.len(),
                self.obstacles.len()
            )));
        }
        for (i, motion) in self.motions.iter().enumerate() {
            motion.validate().map_err(|e| SimError::Trajectory(format!("obstacles[{i}]: {e}")))?;
        }
        Ok(())
    }
}

/// The simulator: one arm, reusable across runs.
#[derive(Debug)]
pub struct Simulator {
    spec: ArmSpec,
    chain: Chain,
    ws: Workspace,
    settings: SimSettings,
    capsules: Vec<(String, Frame, Frame, f64)>,
    /// Postures for the controller's redundancy to follow, by trajectory time.
    postures: Option<rollout::PostureTrack>,
}

impl Simulator {
    /// Loads the arm and checks its capsules and rest posture.
    pub fn new(spec: ArmSpec, settings: SimSettings) -> Result<Self, SimError> {
        let chain = Chain::from_urdf_str(&spec.urdf, Some(&spec.base_link), Some(&spec.tip_link))
            .map_err(|e| SimError::Arm(e.to_string()))?;
        if !(settings.rate_hz.is_finite() && settings.rate_hz >= 10.0) {
            return Err(SimError::Arm(format!("rate {} Hz: expected at least 10 Hz", settings.rate_hz)));
        }
        if spec.rest_posture.len() != chain.dof() || spec.rest_posture.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Arm(format!(
                "rest posture has {} values; the chain `{}` has {} joints",
                spec.rest_posture.len(),
                chain.name(),
                chain.dof()
            )));
        }
        if let Some((i, joint)) = chain.limit_violation(&spec.rest_posture, 1e-9) {
            return Err(SimError::Arm(format!(
                "rest posture is outside the limits of joint {i} (`{joint}`)"
            )));
        }
        let capsules = resolve_capsules(&chain, &spec.capsules)?;
        Ok(Self { ws: Workspace::new(&chain), chain, spec, settings, capsules, postures: None })
    }

    /// The arm model.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Hands the controller `track`'s posture at each step's trajectory time as
    /// [`ControlInput::posture_reference`] in the runs that follow (None: no reference,
    /// the controller's own rest posture).
    pub fn follow_postures(&mut self, track: Option<rollout::PostureTrack>) -> Result<(), SimError> {
        if let Some(track) = &track
            && (track.dof() != self.chain.dof() || track.is_empty())
        {
            return Err(SimError::Arm(format!(
                "a posture track of {} postures of {} joints for an arm of {}",
                track.len(),
                track.dof(),
                self.chain.dof()
            )));
        }
        self.postures = track;
        Ok(())
    }

    /// The arm specification.
    pub fn spec(&self) -> &ArmSpec {
        &self.spec
    }

    /// Capsule names, in the order of [`ArmRow::distances`].
    pub fn capsule_names(&self) -> impl Iterator<Item = &str> {
        self.capsules.iter().map(|c| c.0.as_str())
    }

    /// Hand pose at posture `q`.
    pub fn hand_pose(&mut self, q: &[f64]) -> Result<Isometry3<f64>, SimError> {
        let zeros = vec![0.0; self.chain.dof()];
        self.chain.update(&mut self.ws, q, &zeros).map_err(|e| SimError::Arm(e.to_string()))?;
        Ok(self.chain.frame_pose(&self.ws, &self.chain.tip()))
    }

    /// The posture that puts the hand at the trajectory's first sample, nearest rest. A
    /// 3-DoF trajectory leaves the orientation to the rest posture's.
    pub fn initial_posture(&mut self, start: &Sample, dofs: usize) -> Result<Vec<f64>, SimError> {
        let rest = self.spec.rest_posture.clone();
        let rest_pose = self.hand_pose(&rest)?;
        let rpy = if dofs == 6 {
            [start.position[3], start.position[4], start.position[5]]
        } else {
            rpy_of(&rest_pose.rotation)
        };
        let target = pose_from_rpy([start.position[0], start.position[1], start.position[2]], rpy);
        let options = IkOptions { position_only: dofs != 6, ..IkOptions::default() };
        self.chain
            .inverse_kinematics(&self.chain.tip(), &target, &rest, &options)
            .map_err(|e| SimError::Trajectory(format!("start pose: {e}")))
    }

    /// Each capsule's clearance from each obstacle, displaced by `moved` (empty: where they
    /// are written), into `out` (capsule-major).
    fn capsule_distances(
        &self,
        ws: &Workspace,
        obstacles: &ObstacleSet,
        moved: &[ObstacleState],
        out: &mut [f64],
    ) {
        let zero = Vector3::zeros();
        for (c, (_, from, to, radius)) in self.capsules.iter().enumerate() {
            let a: [f64; 3] = self.chain.point_position(ws, from, &zero).into();
            let b: [f64; 3] = self.chain.point_position(ws, to, &zero).into();
            for o in 0..obstacles.len() {
                // In the obstacle's frame: the capsule less the obstacle's displacement.
                let shift = moved.get(o).map_or([0.0; 3], |m| m.offset);
                let (a, b) =
                    (std::array::from_fn(|d| a[d] - shift[d]), std::array::from_fn(|d| b[d] - shift[d]));
                out[c * obstacles.len() + o] = obstacles.segment_distance_to(o, a, b) - radius;
            }
        }
    }

    /// Executes `trajectory` (`dofs` = 3 or 6) under `controller`, from the initial posture
    /// of [`Simulator::initial_posture`], for the trajectory's duration plus `settle` seconds,
    /// among `obstacles` standing still. Every step goes to `on_step`.
    pub fn run(
        &mut self,
        controller: &mut dyn Controller,
        trajectory: &[Sample],
        dofs: usize,
        obstacles: &[Obstacle],
        settle: f64,
        on_step: impl FnMut(&ArmRow<'_>),
    ) -> Result<SimSummary, SimError> {
        let mut reference = Trajectory::new(trajectory, dofs)?;
        self.run_following(controller, &mut reference, dofs, Scene::fixed(obstacles), settle, on_step)
    }

    /// Executes `reference` (`dofs` = 3 or 6) under `controller` among the obstacles of
    /// `scene`, moving as it says, for the reference's duration plus `settle` seconds. The
    /// controller is told where each obstacle is at every step
    /// ([`ControlInput::obstacles`]); a scene that moves needs a controller that claims to
    /// follow it ([`humotion_sdk::ControllerInfo::moving_obstacles`]). Every step goes to
    /// `on_step`; link clearances are measured at every step against the obstacles where
    /// they are then.
    pub fn run_following(
        &mut self,
        controller: &mut dyn Controller,
        reference: &mut dyn Reference,
        dofs: usize,
        scene: Scene<'_>,
        settle: f64,
        mut on_step: impl FnMut(&ArmRow<'_>),
    ) -> Result<SimSummary, SimError> {
        let n = self.chain.dof();
        if dofs != 3 && dofs != 6 {
            return Err(SimError::Trajectory(format!("{dofs} DoFs; expected 3 or 6")));
        }
        let first = &reference.start();
        let duration = reference.duration();
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(SimError::Trajectory(format!("duration {duration} s is not ≥ 0")));
        }
        if !(settle.is_finite() && settle >= 0.0) {
            return Err(SimError::Trajectory(format!("settle time {settle} s is not ≥ 0")));
        }
        scene.validate()?;
        let moving = scene.moves();
        if moving && !controller.describe().moving_obstacles {
            return Err(SimError::Controller {
                time: 0.0,
                message: format!(
                    "controller `{}` does not follow moving obstacles (it does not claim \
                     `moving_obstacles`): it would keep the arm clear of them only where they start",
                    controller.describe().name
                ),
            });
        }
        let obstacles = scene.obstacles;
        let mut moved = vec![ObstacleState::default(); if moving { obstacles.len() } else { 0 }];
        let obstacle_set = ObstacleSet::new(obstacles).map_err(SimError::Trajectory)?;
        let mut q = self.initial_posture(first, dofs)?;
        let mut qd = vec![0.0; n];
        let hold_rpy = {
            let pose = self.hand_pose(&q)?;
            rpy_of(&pose.rotation)
        };
        let hold_rotation = pose_from_rpy([0.0; 3], hold_rpy).rotation;
        controller
            .activate(&JointState { position: &q, velocity: &qd })
            .map_err(|e| SimError::Controller { time: 0.0, message: e.to_string() })?;

        let dt = 1.0 / self.settings.rate_hz;
        let steps = ((duration + settle) / dt).round() as usize + 1;
        let track_steps = (duration / dt).round() as usize + 1;
        let mut tau = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        let mut distances = vec![0.0; self.capsules.len() * obstacle_set.len()];
        // Velocity histories for jerk (second differences of velocity).
        let mut hand_velocity: Vec<[f64; 6]> = Vec::with_capacity(track_steps);
        let mut joint_velocity: Vec<f64> = Vec::with_capacity(track_steps * n);
        let mut reference_velocity: Vec<[f64; 6]> = Vec::with_capacity(track_steps);
        let mut previous_target: Option<humotion_model::nalgebra::UnitQuaternion<f64>> = None;
        let mut rk = RkScratch::new(n);
        let mut posture = vec![0.0; n];
        let mut summary = SimSummary {
            steps,
            final_position_error: f64::NAN,
            final_orientation_error: f64::NAN,
            settled_position_error: f64::NAN,
            tracking_rms_position: 0.0,
            tracking_rms_orientation: 0.0,
            max_position_error: 0.0,
            mean_jerk_translation: 0.0,
            mean_jerk_orientation: 0.0,
            mean_jerk_joints: 0.0,
            reference_jerk_translation: 0.0,
            reference_jerk_orientation: 0.0,
            min_clearance: f64::INFINITY,
            closest: None,
            min_clearance_time: 0.0,
            first_collision: None,
            saturated_steps: 0,
            max_limit_excursion: 0.0,
            worst_limit: None,
        };
        let (mut sum_p, mut sum_o) = (0.0, 0.0);
        let tip = self.chain.tip();
        for k in 0..steps {
            let t = k as f64 * dt;
            // What the poses, the hand's twist and the first RK4 stage need: the bias
            // accelerations of a full update are the controller's business, not the arm's.
            self.chain.update_for_dynamics_unchecked(&mut self.ws, &q, &qd);
            let pose = self.chain.frame_pose(&self.ws, &tip);
            let reference =
                reference.at(t).map_err(|e| SimError::Trajectory(format!("at t = {t:.3} s: {e}")))?;
            if let Some(d) = (0..dofs).find(|&d| {
                !(reference.position[d].is_finite()
                    && reference.velocity[d].is_finite()
                    && reference.acceleration[d].is_finite())
            }) {
                return Err(SimError::Trajectory(format!(
                    "the reference at t = {t:.3} s is not finite in DoF {d}"
                )));
            }
            for (state, motion) in moved.iter_mut().zip(scene.motions) {
                *state = motion.state_at(t);
            }
            let reference_rpy = if dofs == 6 {
                [reference.position[3], reference.position[4], reference.position[5]]
            } else {
                hold_rpy
            };
            let reference_point = [reference.position[0], reference.position[1], reference.position[2]];
            // A 3-DoF reference holds the start orientation: one rotation for the whole run.
            let target = if dofs == 6 {
                pose_from_rpy(reference_point, reference_rpy)
            } else {
                Isometry3::from_parts(Translation3::from(reference_point), hold_rotation)
            };
            let error = pose_error(&pose, &target);
            let (ep, eo) = (error.fixed_rows::<3>(0).norm(), error.fixed_rows::<3>(3).norm());
            if k < track_steps {
                let twist = self.chain.frame_velocity_from_axes(&self.ws, &tip);
                sum_p += ep * ep;
                sum_o += eo * eo;
                summary.max_position_error = summary.max_position_error.max(ep);
                hand_velocity.push([twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]]);
                joint_velocity.extend_from_slice(&qd);
                // A 3-DoF reference holds its orientation: no angular velocity to difference.
                let omega = match previous_target {
                    Some(p) if dofs == 6 => (target.rotation * p.inverse()).scaled_axis() / dt,
                    _ => Vector3::zeros(),
                };
                previous_target = Some(target.rotation);
                let v = &reference.velocity;
                reference_velocity.push([v[0], v[1], v[2], omega.x, omega.y, omega.z]);
            }
            if k + 1 == track_steps {
                summary.final_position_error = ep;
                summary.final_orientation_error = eo;
            }
            summary.settled_position_error = ep;
            self.capsule_distances(&self.ws, &obstacle_set, &moved, &mut distances);
            for (i, d) in distances.iter().enumerate() {
                let (capsule, obstacle) = (i / obstacle_set.len().max(1), i % obstacle_set.len().max(1));
                if *d < summary.min_clearance {
                    summary.min_clearance = *d;
                    summary.closest = Some((self.capsules[capsule].0.clone(), obstacle));
                    summary.min_clearance_time = t;
                }
                if *d < 0.0 && summary.first_collision.is_none() {
                    summary.first_collision = Some((t, self.capsules[capsule].0.clone(), obstacle));
                }
            }
            for (value, joint) in q.iter().zip(self.chain.joints()) {
                if !value.is_finite() {
                    return Err(SimError::Diverged { time: t, joint: joint.name.clone() });
                }
                let excursion = (joint.lower - value).max(value - joint.upper).max(0.0);
                if excursion > summary.max_limit_excursion {
                    summary.max_limit_excursion = excursion;
                    summary.worst_limit = Some((joint.name.clone(), t));
                }
            }
            let posture_reference = match &self.postures {
                Some(track) => {
                    track.at(first.t + t, &mut posture);
                    Some(posture.as_slice())
                }
                None => None,
            };
            let input = ControlInput {
                time: t,
                period: dt,
                state: JointState { position: &q, velocity: &qd },
                reference: &reference,
                reference_dofs: dofs,
                posture_reference,
                obstacles: &moved,
            };
            controller
                .update(&input, &mut tau)
                .map_err(|e| SimError::Controller { time: t, message: e.to_string() })?;
            let mut saturated = false;
            for (i, joint) in self.chain.joints().iter().enumerate() {
                if !tau[i].is_finite() {
                    return Err(SimError::Controller {
                        time: t,
                        message: format!("torque of joint `{}` is {}", joint.name, tau[i]),
                    });
                }
                if self.settings.torque_limits && tau[i].abs() > joint.effort_limit {
                    tau[i] = tau[i].clamp(-joint.effort_limit, joint.effort_limit);
                    saturated = true;
                }
            }
            summary.saturated_steps += usize::from(saturated);
            let mut hand = [0.0; 6];
            hand[..3].copy_from_slice(pose.translation.vector.as_slice());
            hand[3..].copy_from_slice(&rpy_of(&pose.rotation));
            let mut reference_pose = [0.0; 6];
            reference_pose[..3].copy_from_slice(&reference.position[..3]);
            reference_pose[3..].copy_from_slice(&reference_rpy);
            on_step(&ArmRow {
                t,
                q: &q,
                qd: &qd,
                tau: &tau,
                hand,
                reference: reference_pose,
                distances: &distances,
            });
            if k + 1 == steps {
                break;
            }
            // Integrate to the next step; `ws` holds the current state.
            let failed = |e: humotion_model::ModelError| SimError::Diverged { time: t, joint: e.to_string() };
            match self.settings.integrator {
                Integrator::SemiImplicitEuler => {
                    self.chain.forward_dynamics(&mut self.ws, &tau, &mut qdd).map_err(failed)?;
                    for i in 0..n {
                        qd[i] += dt * qdd[i];
                        q[i] += dt * qd[i];
                    }
                }
                Integrator::Rk4 => {
                    rk.step(&self.chain, &mut self.ws, &mut q, &mut qd, &tau, dt).map_err(failed)?
                }
            }
            if let Some(i) = q.iter().chain(&qd).position(|v| !v.is_finite()) {
                return Err(SimError::Diverged {
                    time: t + dt,
                    joint: self.chain.joints()[i % n].name.clone(),
                });
            }
        }
        controller.deactivate();
        let samples = hand_velocity.len();
        summary.tracking_rms_position = (sum_p / samples as f64).sqrt();
        summary.tracking_rms_orientation = (sum_o / samples as f64).sqrt();
        if samples >= 3 {
            let inv = 1.0 / (dt * dt);
            let (mut jt, mut jo, mut jj) = (0.0, 0.0, 0.0);
            for k in 1..samples - 1 {
                let (a, b, c) = (&hand_velocity[k - 1], &hand_velocity[k], &hand_velocity[k + 1]);
                let second = |i: usize| (c[i] - 2.0 * b[i] + a[i]) * inv;
                jt += (second(0).powi(2) + second(1).powi(2) + second(2).powi(2)).sqrt();
                jo += (second(3).powi(2) + second(4).powi(2) + second(5).powi(2)).sqrt();
                for j in 0..n {
                    let v = |m: usize| joint_velocity[m * n + j];
                    jj += ((v(k + 1) - 2.0 * v(k) + v(k - 1)) * inv).abs();
                }
            }
            let (mut rt, mut ro) = (0.0, 0.0);
            // The reference's angular velocity starts at its second step (a difference).
            for k in 2..samples - 1 {
                let (a, b, c) =
                    (&reference_velocity[k - 1], &reference_velocity[k], &reference_velocity[k + 1]);
                let second = |i: usize| (c[i] - 2.0 * b[i] + a[i]) * inv;
                rt += (second(0).powi(2) + second(1).powi(2) + second(2).powi(2)).sqrt();
                ro += (second(3).powi(2) + second(4).powi(2) + second(5).powi(2)).sqrt();
            }
            let count = (samples - 2) as f64;
            summary.reference_jerk_translation = rt / (count - 1.0).max(1.0);
            summary.reference_jerk_orientation = ro / (count - 1.0).max(1.0);
            summary.mean_jerk_translation = jt / count;
            summary.mean_jerk_orientation = jo / count;
            summary.mean_jerk_joints = jj / (count * n as f64);
        }
        Ok(summary)
    }
}

/// RK4 buffers.
#[derive(Debug)]
struct RkScratch {
    k: [Vec<f64>; 4],
    kq: [Vec<f64>; 4],
    q: Vec<f64>,
    qd: Vec<f64>,
}

impl RkScratch {
    fn new(n: usize) -> Self {
        let v = vec![0.0; n];
        Self {
            k: std::array::from_fn(|_| v.clone()),
            kq: std::array::from_fn(|_| v.clone()),
            q: v.clone(),
            qd: v,
        }
    }

    /// One step from (q, q̇), which `ws` must hold (after [`Chain::update_for_dynamics_unchecked`]).
    fn step(
        &mut self,
        chain: &Chain,
        ws: &mut Workspace,
        q: &mut [f64],
        qd: &mut [f64],
        tau: &[f64],
        dt: f64,
    ) -> Result<(), humotion_model::ModelError> {
        let n = q.len();
        let weights = [0.0, 0.5, 0.5, 1.0];
        for stage in 0..4 {
            for i in 0..n {
                let w = weights[stage] * dt;
                let (dq, dv) =
                    if stage == 0 { (0.0, 0.0) } else { (self.kq[stage - 1][i], self.k[stage - 1][i]) };
                self.q[i] = q[i] + w * dq;
                self.qd[i] = qd[i] + w * dv;
            }
            // Stage 0 is the state the caller's `ws` already holds.
            if stage > 0 {
                chain.update_for_dynamics_unchecked(ws, &self.q, &self.qd);
            }
            chain.forward_dynamics(ws, tau, &mut self.k[stage])?;
            self.kq[stage].copy_from_slice(&self.qd);
        }
        for i in 0..n {
            q[i] += dt / 6.0 * (self.kq[0][i] + 2.0 * self.kq[1][i] + 2.0 * self.kq[2][i] + self.kq[3][i]);
            qd[i] += dt / 6.0 * (self.k[0][i] + 2.0 * self.k[1][i] + 2.0 * self.k[2][i] + self.k[3][i]);
        }
        Ok(())
    }
}
