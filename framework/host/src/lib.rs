//! # humotion (host)
//!
//! The host side of humotion, in the order data flows through it: configuration files
//! ([`config`]: TOML → [`humotion_sdk::PlanRequest`] and plugin sections, errors at their
//! line), plugins from dynamic libraries behind the safe SDK traits ([`plugin`]), planning
//! with the host's own check and measurements of the result ([`plan_once`], [`metrics`]),
//! and every file the host writes ([`output`]). The `humotion` binary is a thin CLI over
//! this library.
//!
//! ```no_run
//! use humotion_host::{config::PlanConfig, plan_once, plugin::configure_planner};
//! let config = PlanConfig::load("scenarios/demo.toml".as_ref()).unwrap();
//! let mut planner = configure_planner(&config.planner).unwrap();
//! let outcome = plan_once(&mut planner, &config.request).unwrap();
//! println!("{} samples in {:?}", outcome.samples.len(), outcome.planning_time);
//! ```
#![deny(missing_docs)]

pub mod config;
pub mod metrics;
pub mod output;
pub mod plugin;

use std::time::{Duration, Instant};

use humotion_geometry::ObstacleSet;
use humotion_sdk::{PlanError, PlanReport, PlanRequest, Planner, Sample};

use crate::metrics::Metrics;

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
}

/// Plans `request` once, times it, checks the output and measures it.
///
/// On failure the planning time is returned with the error, for batch statistics.
pub fn plan_once(
    planner: &mut dyn Planner,
    request: &PlanRequest,
) -> Result<PlanOutcome, (PlanError, Duration)> {
    let obstacles =
        ObstacleSet::new(&request.obstacles).map_err(|e| (PlanError::InvalidRequest(e), Duration::ZERO))?;
    let mut samples = Vec::new();
    let started = Instant::now();
    let result = planner.plan(request, &mut samples);
    let planning_time = started.elapsed();
    let report = result.map_err(|e| (e, planning_time))?;
    plugin::check_output(&samples).map_err(|e| (e, planning_time))?;
    if samples.is_empty() {
        return Err((PlanError::Internal("planner returned no samples".into()), planning_time));
    }
    let metrics = Metrics::measure(request, &samples, &obstacles);
    Ok(PlanOutcome { samples, report, planning_time, metrics })
}
