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
use humotion_sdk::{PlanError, PlanReport, PlanRequest, Planner, Sample, SampleBuffer};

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

/// A plan written into an [`OutputBuffer`], with the host's check and measurements.
#[derive(Debug, Clone)]
pub struct PlanResult {
    /// What the planner reported.
    pub report: PlanReport,
    /// Wall-clock time of the planner call.
    pub planning_time: Duration,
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
    let PlanResult { report, planning_time, metrics, verdict } = result;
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
    let samples = output.samples();
    let closest = verify::path_clearance(samples, &obstacles);
    let verdict = verify::verify(request, samples, &info.name, info.capabilities, closest, safety)
        .map_err(|e| (e, planning_time))?;
    let metrics = Metrics::measure(request, samples, closest);
    Ok(PlanResult { report, planning_time, metrics, verdict })
}
