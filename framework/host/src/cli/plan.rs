//! `humotion plan CONFIG`: plan one task; print a summary, write the CSV, or publish it.

use std::path::{Path, PathBuf};

use humotion_host::config::PlanConfig;
use humotion_host::verify::Verdict;
use humotion_host::{PlanOutcome, plan_once};
use humotion_sdk::{PlanStage, Planner};

use super::{Failure, create, open_publisher, publish_outcome, say};

/// Plan one task from a configuration file.
///
/// Without --out, prints a summary (status, planning time, path length, clearance, via
/// points). With --out, writes the trajectory as CSV: t,x,y,z,vx,vy,vz,ax,ay,az and, when
/// orientation is planned, roll,pitch,yaw,vroll,vpitch,vyaw,aroll,apitch,ayaw.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Plan configuration ([planner], [task], [[obstacles]]).
    config: PathBuf,
    /// Write the trajectory to this CSV file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Publish the trajectory on this iceoryx2 service (see `humotion listen`).
    #[arg(long, value_name = "SERVICE")]
    publish: Option<String>,
    /// With --publish: keep serving for this long (s, default 1) so that listeners that
    /// join late still get the trajectory (it lives in this process's shared memory).
    #[arg(long, value_name = "SECONDS")]
    serve: Option<f64>,
    /// Write (or publish) the trajectory even when the host's check finds that it enters an
    /// obstacle or its clearance. The command still exits 1: an unsafe plan is never ok.
    #[arg(long)]
    write_unsafe: bool,
}

/// Runs `humotion plan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let config = PlanConfig::load(&args.config)?;
    super::budget().check_plan(&config.request)?;
    let (mut publisher, serve) =
        open_publisher(args.publish.as_deref(), args.serve, config.transport.as_ref())?;
    let mut planner = super::planner(&config.planner)?;
    let safety = config.planner.safety_for(&planner.describe().name)?;
    let outcome = plan_once(&mut planner, &config.request, safety)
        .map_err(|(e, _)| Failure::from_plan(&e, &config.source, "task"))?;
    let unsafe_plan = match outcome.verdict {
        Verdict::Ok => None,
        Verdict::Unsafe(violation) => {
            let failure = Failure::unsafe_plan(&config.source.file, &violation);
            if !args.write_unsafe {
                return Err(failure);
            }
            Some(failure)
        }
    };
    match &args.out {
        Some(path) => {
            write_csv(path, &outcome, config.request.dof_count)?;
            eprintln!(
                "humotion: wrote {} samples to {} ({}, planned in {:.1} µs)",
                outcome.samples.len(),
                path.display(),
                outcome.report.stage.name(),
                outcome.planning_time.as_secs_f64() * 1e6
            );
        }
        None if publisher.is_none() => print_summary(&planner, &config, &outcome)?,
        None => {}
    }
    if let Some(publisher) = publisher.as_mut() {
        let sequence =
            publish_outcome(publisher, &planner.describe().name, &config.request, &outcome.samples)?;
        eprintln!(
            "humotion: published {} samples on `{}` (sequence {sequence}); serving for {} s",
            outcome.samples.len(),
            publisher.service(),
            serve.as_secs_f64()
        );
        publisher.serve(serve).map_err(Failure::transport)?;
    }
    unsafe_plan.map_or(Ok(()), Err)
}

fn write_csv(path: &Path, outcome: &PlanOutcome, dof_count: usize) -> Result<(), Failure> {
    let mut file = create(path)?;
    humotion_host::output::write_trajectory(&mut file, &outcome.samples, dof_count)
        .and_then(|()| file.commit())
        .map_err(|e| Failure::io(path, e))
}

fn print_summary(planner: &dyn Planner, config: &PlanConfig, outcome: &PlanOutcome) -> Result<(), Failure> {
    let info = planner.describe();
    let request = &config.request;
    let m = &outcome.metrics;
    let stage = match outcome.report.stage {
        PlanStage::Direct => "direct plan, no via-point search needed",
        PlanStage::OneViaPoint => "one sampled via point per colliding leg",
        PlanStage::TwoViaPoints => "second stage: two sampled via points in a leg",
        other => other.name(),
    };
    say!("status:        {} ({stage})", outcome.verdict.status())?;
    say!("planner:       {} {} ({})", info.name, info.version, info.description)?;
    say!("planning time: {:.1} µs", outcome.planning_time.as_secs_f64() * 1e6)?;
    say!(
        "samples:       {} ({} s at {} Hz, {} DoFs)",
        outcome.samples.len(),
        request.duration,
        request.rate_hz,
        request.dof_count
    )?;
    say!("path length:   {:.4} m", m.path_length_m)?;
    say!("final error:   {:.3e} m", m.final_error_m)?;
    match m.closest_obstacle {
        Some(i) => say!(
            "min clearance: {:.4} m (from obstacles[{i}], {}; negative is inside it)",
            m.min_clearance_m,
            request.obstacles[i].shape_name()
        )?,
        None => say!("min clearance: no obstacles")?,
    }
    say!(
        "speed profile: peak at {:.1} % of the duration, peak/mean {:.3}",
        100.0 * m.peak_speed_time_fraction,
        m.peak_to_mean_speed_ratio
    )?;
    say!("mean jerk:     {:.4} m/s³", m.mean_jerk_m_s3)?;
    if outcome.report.via_points.is_empty() {
        say!("via points:    none")?;
    }
    for (i, v) in outcome.report.via_points.iter().enumerate() {
        let label = if i == 0 { "via points:   " } else { "              " };
        say!(
            "{label} [{:.4}, {:.4}, {:.4}] m at {:.4} s",
            v.position[0],
            v.position[1],
            v.position[2],
            v.time
        )?;
    }
    say!("candidates:    {} trajectories checked", outcome.report.candidates_evaluated)
}
