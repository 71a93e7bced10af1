//! # humotion (host)
//!
//! The host side of humotion, in the order data flows through it: configuration files
//! ([`config`]: TOML → [`humotion_sdk::PlanRequest`] and plugin sections, errors at their
//! line), plugins from dynamic libraries behind the safe SDK traits ([`plugin`]), planning
//! with the host's own check and measurements of the result ([`plan_once`], [`verify`],
//! [`metrics`]),
//! and every file the host writes ([`output`]). The `humotion` binary is a thin CLI over
//! this library.
//!
//! ```no_run
//! use humotion_host::{config::PlanConfig, plan_once, plugin::configure_planner};
//! use humotion_sdk::Planner;
//! let config = PlanConfig::load("scenarios/demo.toml".as_ref()).unwrap();
//! let mut planner = configure_planner(&config.planner).unwrap();
//! let safety = config.planner.safety_for(&planner.describe().name).unwrap();
//! let outcome = plan_once(&mut planner, &config.request, safety).unwrap();
//! assert!(outcome.verdict.is_ok(), "{:?}", outcome.verdict);
//! println!("{} samples in {:?}", outcome.samples.len(), outcome.planning_time);
//! ```
#![deny(missing_docs)]

pub mod budget;
pub mod check;
pub mod config;
pub mod eval;
pub mod metrics;
pub mod output;
pub mod plugin;
pub mod verify;

use std::time::{Duration, Instant};

use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    Piece, PieceBuffer, Pieces, PlanError, PlanReport, PlanRequest, Planner, Sample, SampleBuffer,
};

use crate::metrics::Metrics;
use crate::verify::{Safety, Verdict};

/// A successful plan with the host's own measurements.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    /// The samples.
    pub samples: Vec<Sample>,
    /// What the planner reported.
    pub report: PlanReport,
    /// Wall-clock time of the planner call.
    pub planning_time: Duration,
    /// Measures computed by the host from the samples.
    pub metrics: Metrics,
    /// The host's safety check: only [`Verdict::Ok`] may be used as a plan.
    pub verdict: Verdict,
}

/// Where a plan's samples go: a [`SampleBuffer`] the planner writes into, read back by the
/// host's check. A `Vec` for files; a loan of shared memory for publishing, so that the
/// planner writes straight into what subscribers read.
pub trait OutputBuffer: SampleBuffer {
    /// The samples the planner wrote.
    fn samples(&self) -> &[Sample];
}

impl OutputBuffer for Vec<Sample> {
    fn samples(&self) -> &[Sample] {
        self
    }
}

impl OutputBuffer for humotion_transport::TrajectoryLoan<'_> {
    fn samples(&self) -> &[Sample] {
        humotion_transport::TrajectoryLoan::samples(self)
    }
}

/// Where a plan's cubic pieces go ([`Planner::plan_pieces`]): a `Vec`, or a loan of shared
/// memory for publishing them.
pub trait PieceOutput: PieceBuffer {
    /// The pieces the planner wrote.
    fn pieces(&self) -> &[Piece];
}

impl PieceOutput for Vec<Piece> {
    fn pieces(&self) -> &[Piece] {
        self
    }
}

impl PieceOutput for humotion_transport::PiecesLoan<'_> {
    fn pieces(&self) -> &[Piece] {
        humotion_transport::PiecesLoan::pieces(self)
    }
}

/// How the host asks a planner for its trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputForm {
    /// As cubic pieces when the planner offers them ([`Planner::offers_pieces`]), else samples.
    #[default]
    Auto,
    /// As cubic pieces; a planner that does not offer them is an error.
    Pieces,
    /// As samples, written by the planner.
    Samples,
}

impl OutputForm {
    /// The form `planner` is asked for: `true` for pieces. [`OutputForm::Pieces`] with a
    /// planner that does not offer them is an invalid request naming the planner.
    pub fn pieces_for(self, planner: &dyn Planner) -> Result<bool, PlanError> {
        match self {
            Self::Samples => Ok(false),
            Self::Auto => Ok(planner.offers_pieces()),
            Self::Pieces if planner.offers_pieces() => Ok(true),
            Self::Pieces => Err(PlanError::InvalidRequest(format!(
                "the planner `{}` returns samples only, not cubic pieces",
                planner.describe().name
            ))),
        }
    }
}

/// Most pieces the host hands a planner (4 Mi, 800 MiB): a fPC plan through the 1000 via
/// points a request may force has under a million. More is refused, not allocated.
pub const MAX_PIECES: usize = 1 << 22;

/// `output`, refusing more than [`MAX_PIECES`] pieces.
struct CappedPieces<'a>(&'a mut dyn PieceOutput);

impl PieceBuffer for CappedPieces<'_> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Piece], PlanError> {
        if count > MAX_PIECES {
            return Err(PlanError::Internal(format!(
                "the planner asked for {count} pieces, more than the host hands out ({MAX_PIECES})"
            )));
        }
        self.0.allocate(count)
    }
}

/// Largest jump of position (m or rad) between consecutive pieces the host accepts: the
/// pieces must join, to rounding, into one continuous trajectory.
pub const PIECE_POSITION_JUMP: f64 = 1e-9;
/// Largest jump of velocity (m/s or rad/s) between consecutive pieces the host accepts.
/// Accelerations may jump (a trapezoidal velocity profile's do).
pub const PIECE_VELOCITY_JUMP: f64 = 1e-6;

/// A plan written into an [`OutputBuffer`], with the host's check and measurements.
#[derive(Debug, Clone)]
pub struct PlanResult {
    /// What the planner reported.
    pub report: PlanReport,
    /// Wall-clock time of the planner call.
    pub planning_time: Duration,
    /// Pieces the planner returned (0 when it wrote samples).
    pub pieces: usize,
    /// Wall-clock time the host took to write the samples from the pieces (zero when the
    /// planner wrote samples).
    pub sampling_time: Duration,
    /// Measures computed by the host from the samples.
    pub metrics: Metrics,
    /// The host's safety check: only [`Verdict::Ok`] may be used as a plan.
    pub verdict: Verdict,
}

/// Plans `request` once, times it, and checks and measures the result (see [`verify`]).
///
/// Obstacles are refused to a planner that does not claim to handle them. Output that
/// breaks the contract or the planner's promises is an error; a path that breaks the
/// clearance in `safety` comes back with [`Verdict::Unsafe`]. On failure the planning time
/// is returned with the error, for batch statistics.
pub fn plan_once(
    planner: &mut dyn Planner,
    request: &PlanRequest,
    safety: Safety,
) -> Result<PlanOutcome, (PlanError, Duration)> {
    let mut samples = Vec::new();
    let result = plan_into(planner, request, safety, &mut samples)?;
    let PlanResult { report, planning_time, metrics, verdict, .. } = result;
    Ok(PlanOutcome { samples, report, planning_time, metrics, verdict })
}

/// [`plan_once`] into `output`: the planner writes its samples there, and the host checks
/// them there.
pub fn plan_into(
    planner: &mut dyn Planner,
    request: &PlanRequest,
    safety: Safety,
    output: &mut dyn OutputBuffer,
) -> Result<PlanResult, (PlanError, Duration)> {
    let info = planner.describe();
    verify::admit(request, &info.name, info.capabilities).map_err(|e| (e, Duration::ZERO))?;
    let obstacles =
        ObstacleSet::new(&request.obstacles).map_err(|e| (PlanError::InvalidRequest(e), Duration::ZERO))?;
    let started = Instant::now();
    let result = planner.plan(request, output);
    let planning_time = started.elapsed();
    let report = result.map_err(|e| (e, planning_time))?;
    checked(request, &info, &obstacles, safety, report, planning_time, 0, Duration::ZERO, output.samples())
}

/// [`plan_into`] through the planner's cubic pieces ([`Planner::plan_pieces`]): the planner
/// writes its pieces into `pieces` (timed: the planning time), the host checks that they
/// form one continuous trajectory over the request's span ([`PIECE_POSITION_JUMP`],
/// [`PIECE_VELOCITY_JUMP`]), writes the samples at `request.rate_hz` from them into
/// `samples` (timed apart: [`PlanResult::sampling_time`]), and checks and measures those as
/// [`plan_into`] does. Malformed pieces are a plugin error.
pub fn plan_pieces_into(
    planner: &mut dyn Planner,
    request: &PlanRequest,
    safety: Safety,
    pieces: &mut dyn PieceOutput,
    samples: &mut dyn OutputBuffer,
) -> Result<PlanResult, (PlanError, Duration)> {
    let info = planner.describe();
    verify::admit(request, &info.name, info.capabilities).map_err(|e| (e, Duration::ZERO))?;
    let obstacles =
        ObstacleSet::new(&request.obstacles).map_err(|e| (PlanError::InvalidRequest(e), Duration::ZERO))?;
    let started = Instant::now();
    let result = planner.plan_pieces(request, &mut CappedPieces(&mut *pieces));
    let planning_time = started.elapsed();
    let report = result.map_err(|e| (e, planning_time))?;
    let malformed = |m: String| (PlanError::Internal(format!("the planner's pieces: {m}")), planning_time);
    let view =
        Pieces::new(request.dof_count, pieces.pieces(), request.duration).map_err(|e| malformed(e.0))?;
    if view.span().0 != 0.0 {
        return Err(malformed(format!("the first piece starts at {} s, not at 0", view.span().0)));
    }
    let [position, velocity, _] = view.largest_jumps();
    if position > PIECE_POSITION_JUMP || velocity > PIECE_VELOCITY_JUMP {
        return Err(malformed(format!(
            "they do not join: position jumps by up to {position:.3e} and velocity by up to {velocity:.3e} at a break (at most {PIECE_POSITION_JUMP:e} and {PIECE_VELOCITY_JUMP:e})"
        )));
    }
    let started = Instant::now();
    let dense = samples.allocate(request.sample_count()).map_err(|e| (e, planning_time))?;
    view.sample_into(request.rate_hz, dense);
    let sampling_time = started.elapsed();
    let count = view.pieces().len();
    checked(
        request,
        &info,
        &obstacles,
        safety,
        report,
        planning_time,
        count,
        sampling_time,
        samples.samples(),
    )
}

/// Plans `request` in the form `form` picks for `planner`: [`plan_pieces_into`] (pieces in
/// `pieces`) or [`plan_into`].
pub fn plan_as(
    planner: &mut dyn Planner,
    request: &PlanRequest,
    safety: Safety,
    form: OutputForm,
    pieces: &mut dyn PieceOutput,
    samples: &mut dyn OutputBuffer,
) -> Result<PlanResult, (PlanError, Duration)> {
    if form.pieces_for(planner).map_err(|e| (e, Duration::ZERO))? {
        plan_pieces_into(planner, request, safety, pieces, samples)
    } else {
        plan_into(planner, request, safety, samples)
    }
}

/// The host's check and measurements of the samples of a plan.
#[allow(clippy::too_many_arguments)]
fn checked(
    request: &PlanRequest,
    info: &humotion_sdk::PlannerInfo,
    obstacles: &ObstacleSet,
    safety: Safety,
    report: PlanReport,
    planning_time: Duration,
    pieces: usize,
    sampling_time: Duration,
    samples: &[Sample],
) -> Result<PlanResult, (PlanError, Duration)> {
    let closest = verify::path_clearance(request, samples, obstacles);
    let verdict = verify::verify(request, samples, &info.name, info.capabilities, closest, safety)
        .map_err(|e| (e, planning_time))?;
    let metrics = Metrics::measure(request, samples, closest);
    Ok(PlanResult { report, planning_time, pieces, sampling_time, metrics, verdict })
}
