//! `humotion plan CONFIG`: plan one task; print a summary, write the CSV, or publish it.

use std::path::{Path, PathBuf};

use humotion_host::config::PlanConfig;
use humotion_host::verify::{Safety, Verdict};
use humotion_host::{PlanResult, plan_into};
use humotion_sdk::Sample;
use humotion_sdk::{PlanStage, Planner};
use humotion_transport::{TrajectoryInfo, TrajectoryStatus};

use super::{Failure, create, open_publisher, say};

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
    /// Draw the plan to this SVG file: the path from above, the side and the front with the
    /// obstacles and the clearance, speed, acceleration and clearance against time, the via
    /// points marked (and the orientation for 6 DoFs).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Record the plan as ROS 2 messages in this MCAP file (Foxglove, ros2 bag): the
    /// trajectory, its path, the reference pose at every sample, the obstacles.
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// Write (or publish) the trajectory even when the host's check finds that it enters an
    /// obstacle or its clearance. The command still exits 1: an unsafe plan is never ok.
    #[arg(long)]
    write_unsafe: bool,
}

/// Runs `humotion plan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if let Some(path) = &args.plot {
        humotion_plot::require_svg(path).map_err(Failure::input)?;
    }
    let config = PlanConfig::load(&args.config)?;
    super::budget().check_plan(&config.request)?;
    let (mut publisher, serve) =
        open_publisher(args.publish.as_deref(), args.serve, config.transport.as_ref())?;
    let mut planner = super::planner(&config.planner)?;
    let name = planner.describe().name;
    let safety = config.planner.safety_for(&name)?;
    let request = &config.request;
    let failed = |e: &humotion_sdk::PlanError| Failure::from_plan(e, &config.source, "task");
    let Some(publisher) = publisher.as_mut() else {
        let mut samples = Vec::new();
        let result = plan_into(&mut planner, request, safety, &mut samples).map_err(|(e, _)| failed(&e))?;
        let unsafe_plan = judge(&result, &config, args.write_unsafe)?;
        if let Some(path) = &args.plot {
            plotted(path, &samples, &result, &config, &name, safety)?;
        }
        if let Some(path) = &args.mcap {
            recorded(path, &samples, request)?;
        }
        match &args.out {
            Some(path) => written(path, &samples, &result, request.dof_count)?,
            None => print_summary(&planner, &config, &result, samples.len())?,
        }
        return unsafe_plan.map_or(Ok(()), Err);
    };
    // Published: the planner writes straight into the loaned shared memory, which the host
    // checks, writes to --out if asked, seals and sends. No copy of the samples is made.
    let mut loan = publisher.loan();
    let result = match plan_into(&mut planner, request, safety, &mut loan) {
        Ok(result) => result,
        Err((e, _)) => return Err(loan.take_error().map_or_else(|| failed(&e), Failure::transport)),
    };
    let unsafe_plan = judge(&result, &config, args.write_unsafe)?;
    if let Some(path) = &args.out {
        written(path, loan.samples(), &result, request.dof_count)?;
    }
    if let Some(path) = &args.plot {
        plotted(path, loan.samples(), &result, &config, &name, safety)?;
    }
    if let Some(path) = &args.mcap {
        recorded(path, loan.samples(), request)?;
    }
    let count = loan.samples().len();
    let info = TrajectoryInfo {
        planner: &name,
        dof_count: request.dof_count,
        sample_period: 1.0 / request.rate_hz,
        status: TrajectoryStatus::Planned,
    };
    let sequence = loan.seal(&info).and_then(|sealed| sealed.send()).map_err(Failure::transport)?;
    eprintln!(
        "humotion: published {count} samples on `{}` (sequence {sequence}); serving for {} s",
        publisher.service(),
        serve.as_secs_f64()
    );
    publisher.serve(serve).map_err(Failure::transport)?;
    unsafe_plan.map_or(Ok(()), Err)
}

/// The host's verdict: an unsafe plan ends the command (exit 1) unless --write-unsafe, and
/// then still fails it once the trajectory is out.
fn judge(result: &PlanResult, config: &PlanConfig, write_unsafe: bool) -> Result<Option<Failure>, Failure> {
    match result.verdict {
        Verdict::Ok => Ok(None),
        Verdict::Unsafe(violation) => {
            let failure = Failure::unsafe_plan(&config.source.file, &violation);
            if write_unsafe { Ok(Some(failure)) } else { Err(failure) }
        }
    }
}

/// Writes the samples to `path` as CSV and says so.
fn written(path: &Path, samples: &[Sample], result: &PlanResult, dof_count: usize) -> Result<(), Failure> {
    let mut file = create(path)?;
    humotion_host::output::write_trajectory(&mut file, samples, dof_count)
        .and_then(|()| file.commit())
        .map_err(|e| Failure::io(path, e))?;
    eprintln!(
        "humotion: wrote {} samples to {} ({}, planned in {:.1} µs)",
        samples.len(),
        path.display(),
        result.report.stage.name(),
        result.planning_time.as_secs_f64() * 1e6
    );
    Ok(())
}

/// Records the plan in the MCAP file `path` and says so.
fn recorded(path: &Path, samples: &[Sample], request: &humotion_sdk::PlanRequest) -> Result<(), Failure> {
    use humotion_host::output::mcap::{McapRecorder, PLAN_FRAME};
    let bytes = McapRecorder::in_memory(PLAN_FRAME)
        .and_then(|mut recorder| {
            recorder.trajectory("/humotion", samples, request.dof_count, &request.obstacles, 0)?;
            recorder.into_bytes()
        })
        .map_err(|e| Failure::io(path, e))?;
    super::write_file(path, &bytes)?;
    eprintln!("humotion: recorded the plan in {}", path.display());
    Ok(())
}

/// Draws the plan to `path` (SVG) and says so.
fn plotted(
    path: &Path,
    samples: &[Sample],
    result: &PlanResult,
    config: &PlanConfig,
    planner: &str,
    safety: Safety,
) -> Result<(), Failure> {
    let request = &config.request;
    let title = format!(
        "{planner}: {} ({}, {})",
        config.source.file.display(),
        result.report.stage.name(),
        result.verdict.status()
    );
    let figure = humotion_plot::PlanFigure {
        title: &title,
        samples,
        dof_count: request.dof_count,
        obstacles: &request.obstacles,
        clearance: safety.clearance_m,
        via_points: &result.report.via_points,
    };
    let svg =
        humotion_plot::plan_svg(&figure).map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    super::write_file(path, svg.as_bytes())?;
    eprintln!("humotion: drew the plan to {}", path.display());
    Ok(())
}

fn print_summary(
    planner: &humotion_host::plugin::PluginPlanner,
    config: &PlanConfig,
    outcome: &PlanResult,
    sample_count: usize,
) -> Result<(), Failure> {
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
    let library = planner.library();
    say!("planner:       {} {} ({})", info.name, library.version(), info.description)?;
    say!("library:       {}", library.path().display())?;
    say!("planning time: {:.1} µs", outcome.planning_time.as_secs_f64() * 1e6)?;
    say!(
        "samples:       {} ({} s at {} Hz, {} DoFs)",
        sample_count,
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
