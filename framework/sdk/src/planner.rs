//! The safe planner trait, implemented by plugin authors and by the host's plugin proxy.

use crate::params::ParamError;
use crate::piecewise::Piece;
use crate::types::{PlanReport, PlanRequest, RequestError, Sample};

/// What a planner promises. The conformance suite checks each promised property.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Capabilities {
    /// Plans orientation DoFs (`dof_count = 6`).
    pub orientation: bool,
    /// Takes obstacles into account.
    pub obstacles: bool,
    /// Passes through forced via points.
    pub via_points: bool,
    /// Meets the goal state exactly at the final time (to floating-point precision).
    pub exact_goal: bool,
    /// Accepts non-zero start velocity and acceleration.
    pub moving_start: bool,
    /// Guarantees the clearance from every obstacle. A planner that only reacts to obstacles
    /// (a potential field) claims `obstacles` but not this; its collisions are measured and
    /// reported by the host, never hidden.
    pub collision_free: bool,
    /// Keeps the links of the arm described in [`PlanRequest::arm`] clear of obstacles by
    /// its `link_clearance` (checked on the planner's own rollout of the arm), not only the
    /// hand. A request without an arm is planned for the hand alone.
    pub arm: bool,
    /// Takes the obstacles' motion into account ([`PlanRequest::obstacle_motions`]); with
    /// `collision_free`, keeps the clearance from each obstacle where it is at every instant.
    /// A planner without it is refused a request in which an obstacle moves, rather than
    /// given a frozen scene.
    pub moving_obstacles: bool,
}

impl Capabilities {
    /// Encodes as ABI bit flags.
    pub fn to_bits(self) -> u64 {
        u64::from(self.orientation)
            | u64::from(self.obstacles) << 1
            | u64::from(self.via_points) << 2
            | u64::from(self.exact_goal) << 3
            | u64::from(self.moving_start) << 4
            | u64::from(self.collision_free) << 5
            | u64::from(self.arm) << 6
            | u64::from(self.moving_obstacles) << 8
    }

    /// Decodes ABI bit flags; unknown bits are ignored. (Bit 7 is
    /// [`crate::abi::CAPABILITY_PIECES`], outside these promises.)
    pub fn from_bits(bits: u64) -> Self {
        Self {
            orientation: bits & 1 != 0,
            obstacles: bits & 2 != 0,
            via_points: bits & 4 != 0,
            exact_goal: bits & 8 != 0,
            moving_start: bits & 16 != 0,
            collision_free: bits & 32 != 0,
            arm: bits & 64 != 0,
            moving_obstacles: bits & 256 != 0,
        }
    }
}

/// A planner's self-description.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PlannerInfo {
    /// Short name, e.g. `fpc`. For a plugin the host takes it from the plugin's table
    /// ([`PlannerPlugin::NAME`]); what `describe` returns here does not cross the ABI. The
    /// version likewise is [`PlannerPlugin::VERSION`] alone.
    pub name: String,
    /// One line for humans, e.g. which basis it was configured with.
    pub description: String,
    /// What it promises.
    pub capabilities: Capabilities,
}

/// Why a plan was not produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The request is malformed or outside what this planner can do.
    #[error("invalid request: {0}")]
    InvalidRequest(String),
    /// The request is valid but no acceptable trajectory was found (e.g. every candidate collides).
    #[error("no solution: {0}")]
    NoSolution(String),
    /// The output buffer could not be provided.
    #[error("output buffer of {requested} samples could not be allocated")]
    OutputAllocation {
        /// Samples asked for.
        requested: usize,
    },
    /// The planner panicked; the panic was caught at the plugin boundary.
    #[error("planner panicked: {0}")]
    Panicked(String),
    /// Anything else that went wrong inside the planner.
    #[error("internal planner error: {0}")]
    Internal(String),
}

impl From<RequestError> for PlanError {
    fn from(error: RequestError) -> Self {
        PlanError::InvalidRequest(error.to_string())
    }
}

/// Where a planner writes its samples. The host owns the memory; the planner asks for
/// exactly as many samples as it will write and fills every one of them.
pub trait SampleBuffer {
    /// Returns a buffer of exactly `count` samples (contents unspecified).
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], PlanError>;
}

impl SampleBuffer for Vec<Sample> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], PlanError> {
        // Contents are unspecified: a buffer reused at the same length is not cleared.
        if self.len() != count {
            self.clear();
            self.try_reserve_exact(count).map_err(|_| PlanError::OutputAllocation { requested: count })?;
            self.resize(count, Sample::default());
        }
        Ok(self.as_mut_slice())
    }
}

/// Where a planner writes its trajectory as cubic pieces ([`Planner::plan_pieces`]). The
/// host owns the memory, as for [`SampleBuffer`].
pub trait PieceBuffer {
    /// Returns a buffer of exactly `count` pieces (contents unspecified).
    fn allocate(&mut self, count: usize) -> Result<&mut [Piece], PlanError>;
}

impl PieceBuffer for Vec<Piece> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Piece], PlanError> {
        if self.len() != count {
            self.clear();
            self.try_reserve_exact(count).map_err(|_| PlanError::OutputAllocation { requested: count })?;
            self.resize(count, Piece::default());
        }
        Ok(self.as_mut_slice())
    }
}

/// A motion planner: turns a [`PlanRequest`] into samples.
///
/// The shape follows established planner interfaces (MoveIt's `PlanningContext`):
/// describe yourself, say whether you can serve a request, then solve it with a status.
pub trait Planner {
    /// Name, version and capabilities.
    fn describe(&self) -> PlannerInfo;

    /// What it promises. The default takes them from [`Planner::describe`]; planners override
    /// it when describing costs more than the flags (it is checked on every plan).
    fn capabilities(&self) -> Capabilities {
        self.describe().capabilities
    }

    /// Whether this planner can serve `request`, without planning. The default checks the
    /// request's own validity and the DoF count against [`Capabilities::orientation`].
    fn can_service(&self, request: &PlanRequest) -> Result<(), PlanError> {
        request.validate()?;
        let caps = self.capabilities();
        if request.dof_count == 6 && !caps.orientation {
            return Err(PlanError::InvalidRequest("this planner plans position only (3 DoFs)".into()));
        }
        if !request.via_points.is_empty() && !caps.via_points {
            return Err(PlanError::InvalidRequest("this planner does not support via points".into()));
        }
        if request.arm.is_some() && !caps.arm {
            return Err(PlanError::InvalidRequest(
                "this planner does not check an arm's links (the request describes an arm)".into(),
            ));
        }
        Ok(())
    }

    /// Plans `request`, writing the samples into `output`.
    fn plan(&mut self, request: &PlanRequest, output: &mut dyn SampleBuffer)
    -> Result<PlanReport, PlanError>;

    /// Whether [`Planner::plan_pieces`] is implemented: the planner can return its
    /// trajectory as exact cubic pieces. Fixed for an instance's life (the host asks once).
    /// The default is `false`.
    fn offers_pieces(&self) -> bool {
        false
    }

    /// Plans `request` as [`Planner::plan`] does, but writes the trajectory as its cubic
    /// pieces ([`crate::Piece`]) into `output` instead of samples, so that a consumer samples
    /// it at its own rate ([`crate::Pieces::at`], [`crate::Pieces::sample_into`]).
    ///
    /// The pieces cover the motion exactly: the first starts at 0, start times increase,
    /// and the last piece ends at `request.duration`; they must be the same trajectory that
    /// [`Planner::plan`] samples (the host samples them at `request.rate_hz` when it needs
    /// samples, and `rate_hz` is otherwise unused). A planner that offers them returns
    /// `true` from [`Planner::offers_pieces`]; the default refuses the request.
    fn plan_pieces(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn PieceBuffer,
    ) -> Result<PlanReport, PlanError> {
        let _ = (request, output);
        Err(PlanError::InvalidRequest("this planner returns samples only, not cubic pieces".into()))
    }
}

/// A planner that can be built from its `[planner.params]` TOML text: what a plugin exports.
pub trait PlannerPlugin: Planner + Sized + 'static {
    /// Short plugin name (the `plugin = "..."` value that finds it).
    const NAME: &'static str;
    /// Plugin version.
    const VERSION: &'static str;

    /// Parses and validates the plugin's parameters (the TOML text of its parameter table).
    /// `base_dir` is the directory of the configuration file, against which relative paths
    /// in the parameters are resolved. Unknown keys must be rejected; an error names the
    /// key it is about ([`ParamError::at`]; [`crate::params::parse`] does both), so that the
    /// host can point at the line where the user wrote it.
    fn from_config(params_toml: &str, base_dir: &std::path::Path) -> Result<Self, ParamError>;
}
