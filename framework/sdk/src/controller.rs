//! The safe controller trait: the lifecycle of a ros2_control-style controller, reduced to
//! what a torque controller of a simulated or real arm needs.
//!
//! `configure` (a [`ControllerPlugin`] constructor: parameters and robot model) → `activate`
//! with the initial joint state → `update` once per control period, writing torques into a
//! caller-owned buffer without allocating → `deactivate`.

use crate::motion::ObstacleState;
use crate::types::{Obstacle, Sample};

/// What a controller is built from.
#[derive(Debug, Clone, Copy)]
pub struct ControllerSetup<'a> {
    /// The `[controller.params]` table as TOML text.
    pub params_toml: &'a str,
    /// Directory against which relative paths in the parameters are resolved.
    pub base_dir: &'a str,
    /// The robot model as URDF text.
    pub urdf: &'a str,
    /// Base link of the controlled chain (the frame references are expressed in).
    pub base_link: &'a str,
    /// Tip link: the frame that follows the reference.
    pub tip_link: &'a str,
    /// The arm's rest posture (rad or m per joint), for posture and redundancy control.
    pub rest_posture: &'a [f64],
    /// Obstacles of the scene, in the base frame.
    pub obstacles: &'a [Obstacle],
}

/// Measured joint positions and velocities.
#[derive(Debug, Clone, Copy)]
pub struct JointState<'a> {
    /// rad or m.
    pub position: &'a [f64],
    /// rad/s or m/s.
    pub velocity: &'a [f64],
}

/// Everything one control period hands a controller.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Seconds since activation.
    pub time: f64,
    /// Control period (s).
    pub period: f64,
    /// The measured state.
    pub state: JointState<'a>,
    /// The reference hand state at `time`: a trajectory sample (positions in m, then angles
    /// as roll, pitch, yaw in rad; their first and second derivatives).
    pub reference: &'a Sample,
    /// How many DoFs of `reference` are meaningful: 3 (position only; the controller holds
    /// the orientation it was activated with) or 6.
    pub reference_dofs: usize,
    /// A joint posture at `time` for the arm's redundancy to follow (rad, one per joint), or
    /// `None`: the controller's own rest posture. `humotion sim` passes the posture of its
    /// kinematic rollout along a plan made for the arm, the motion whose link clearance the
    /// planner verified; the hand's task keeps priority over it.
    pub posture_reference: Option<&'a [f64]>,
    /// Where the obstacles of [`ControllerSetup::obstacles`] are now: empty while they stand
    /// where they were configured, else one state per configured obstacle, in order (its
    /// displacement from there and its velocity). Sent only to a controller that claims
    /// [`ControllerInfo::moving_obstacles`]; a host does not run a moving scene with one
    /// that does not.
    pub obstacles: &'a [ObstacleState],
}

/// A controller's self-description.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ControllerInfo {
    /// Short name, e.g. `computed_torque`. For a plugin the host takes it from the plugin's
    /// table ([`ControllerPlugin::NAME`]); the version is [`ControllerPlugin::VERSION`] alone.
    pub name: String,
    /// One line for humans.
    pub description: String,
    /// Whether it reads [`ControlInput::obstacles`]: it keeps the arm clear of obstacles
    /// where they are at each period, not only where they were configured.
    pub moving_obstacles: bool,
}

/// Why a controller refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The model (URDF, links, rest posture) rejected at configure time.
    #[error("invalid controller configuration: {0}")]
    InvalidConfig(String),
    /// A parameter rejected at configure time, with the key it is about.
    #[error("invalid controller parameter: {0}")]
    InvalidParams(crate::params::ParamError),
    /// A state or reference it cannot use (wrong size, NaN).
    #[error("invalid controller input: {0}")]
    InvalidInput(String),
    /// `update` before `activate`.
    #[error("controller not active: {0}")]
    NotActive(String),
    /// The controller panicked (caught at the plugin boundary).
    #[error("controller panicked: {0}")]
    Panicked(String),
    /// Any other failure (e.g. a singular mass matrix).
    #[error("controller failed: {0}")]
    Failed(String),
}

/// A torque controller. `update` runs in the control loop: it must not allocate or block.
pub trait Controller {
    /// Name, version, one line of description.
    fn describe(&self) -> ControllerInfo {
        ControllerInfo::default()
    }

    /// Starts control from `state` (e.g. latches the posture to hold).
    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError>;

    /// Computes joint torques (N·m or N) for one control period into `torques`.
    fn update(&mut self, input: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError>;

    /// Stops control; `activate` may be called again.
    fn deactivate(&mut self) {}
}

/// A [`Controller`] that can live in a plugin: a static name and version and a constructor.
pub trait ControllerPlugin: Controller + Sized + 'static {
    /// Plugin name (also the library's name: `libhumotion_<NAME>.so`).
    const NAME: &'static str;
    /// Plugin version.
    const VERSION: &'static str;
    /// Builds the controller; parameter errors are [`ControlError::InvalidParams`] (naming the
    /// key, see [`crate::params::parse`]), model errors [`ControlError::InvalidConfig`].
    fn configure(setup: &ControllerSetup<'_>) -> Result<Self, ControlError>;
}
