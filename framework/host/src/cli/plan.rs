//! `humotion plan CONFIG`: plan one task; print a summary, write the CSV, or publish it.

use std::path::{Path, PathBuf};

use humotion_host::config::PlanConfig;
use humotion_host::verify::{Safety, Verdict};
use humotion_host::{PlanResult, plan_as, plan_pieces_into};
use humotion_sdk::Sample;
use humotion_sdk::{PlanStage, Planner};
use humotion_transport::{TrajectoryInfo, TrajectoryStatus};

use super::{AnyPublisher, Failure, FormFlag, WireFlag, create, open_publisher, say};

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
    /// How the planner returns its trajectory: `auto` asks for its exact cubic pieces when
    /// it offers them (the host then writes the samples at the request's rate), `samples`
    /// has the planner write the samples, `pieces` refuses a planner without pieces.
    #[arg(long, value_enum, default_value_t)]
    form: FormFlag,
    /// With --publish: send dense `samples` (the default, or `[transport] message`) or the
    /// trajectory's cubic `pieces` (a planner that offers them; docs/wire-protocol.md).
    #[arg(long, value_enum)]
    wire: Option<WireFlag>,
}

/// Runs `humotion plan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if let Some(path) = &args.plot {
        humotion_plot::require_svg(path).map_err(Failure::input)?;
    }
    let config = PlanConfig::load(&args.config)?;
    super::budget().check_plan(&config.request)?;
    let (mut publisher, serve) = open_publisher(
        args.publish.as_deref(),
        args.serve,
        args.wire.map(Into::into),
        config.transport.as_ref(),
    )?;
    let mut planner = super::planner(&config.planner)?;
    super::require_pieces(&planner, args.form, publisher.as_ref())?;
    let name = planner.describe().name;
    let safety = config.planner.safety_for(&name)?;
    let request = &config.request;
    let failed = |e: &humotion_sdk::PlanError| Failure::from_plan(e, &config.source, "task");
    let form = args.form.into();
    let mut pieces: Vec<humotion_sdk::Piece> = Vec::new();
    let mut samples: Vec<Sample> = Vec::new();
    let info = TrajectoryInfo {
        planner: &name,
        dof_count: request.dof_count,
        sample_period: 1.0 / request.rate_hz,
        status: TrajectoryStatus::Planned,
    };
    let sent = match publisher.as_mut() {
        None => {
            let result = plan_as(&mut planner, request, safety, form, &mut pieces, &mut samples)
                .map_err(|(e, _)| failed(&e))?;
            let unsafe_plan = judge(&result, &config, args.write_unsafe)?;
            outputs(args, &samples, &result, &config, &name, safety)?;
            if args.out.is_none() {
                print_summary(&planner, &config, &result, samples.len())?;
            }
            return unsafe_plan.map_or(Ok(()), Err);
        }
        // Published samples: the planner (or, from its pieces, the host) writes them straight
        // into the loaned shared memory, which the host checks, writes to --out if asked,
        // seals and sends. No copy of the samples is made.
        Some(AnyPublisher::Samples(publisher)) => {
            let mut loan = publisher.loan();
            let result = match plan_as(&mut planner, request, safety, form, &mut pieces, &mut loan) {
                Ok(result) => result,
                Err((e, _)) => return Err(loan.take_error().map_or_else(|| failed(&e), Failure::transport)),
            };
            let unsafe_plan = judge(&result, &config, args.write_unsafe)?;
            outputs(args, loan.samples(), &result, &config, &name, safety)?;
            let count = loan.samples().len();
            let sequence = loan.seal(&info).and_then(|sealed| sealed.send()).map_err(Failure::transport)?;
            (format!("{count} samples"), sequence, unsafe_plan)
        }
        // Published pieces: the planner writes them straight into the loan; the host samples
        // them for its check and any file.
        Some(AnyPublisher::Pieces(publisher)) => {
            let mut loan = publisher.loan();
            let result = match plan_pieces_into(&mut planner, request, safety, &mut loan, &mut samples) {
                Ok(result) => result,
                Err((e, _)) => return Err(loan.take_error().map_or_else(|| failed(&e), Failure::transport)),
            };
            let unsafe_plan = judge(&result, &config, args.write_unsafe)?;
            outputs(args, &samples, &result, &config, &name, safety)?;
            let count = loan.pieces().len();
            let sealed = loan.seal(&info, request.duration);
            let sequence = sealed.and_then(|sealed| sealed.send()).map_err(Failure::transport)?;
            (format!("{count} cubic pieces"), sequence, unsafe_plan)
        }
    };
    let (what, sequence, unsafe_plan) = sent;
    let Some(publisher) = publisher.as_mut() else { return unsafe_plan.map_or(Ok(()), Err) };
    eprintln!(
        "humotion: published {what} on `{}` (sequence {sequence}); serving for {} s",
        publisher.service(),
        serve.as_secs_f64()
    );
    publisher.serve(serve).map_err(Failure::transport)?;
    unsafe_plan.map_or(Ok(()), Err)
}

/// --out, --plot and --mcap of one plan.
fn outputs(
    args: &Args,
    samples: &[Sample],
    result: &PlanResult,
    config: &PlanConfig,
    name: &str,
    safety: Safety,
) -> Result<(), Failure> {
    if let Some(path) = &args.out {
        written(path, samples, result, config.request.dof_count)?;
    }
    if let Some(path) = &args.plot {
        plotted(path, samples, result, config, name, safety)?;
    }
    if let Some(path) = &args.mcap {
        recorded(path, samples, &config.request)?;
    }
    Ok(())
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
            recorder.trajectory(
                "/humotion",
                samples,
                request.dof_count,
                (&request.obstacles, &request.obstacle_motions),
                0,
            )?;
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
        motions: &request.obstacle_motions,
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
    if outcome.pieces > 0 {
        say!(
            "form:          {} cubic pieces from the planner; samples written by the host in {:.1} µs",
            outcome.pieces,
            outcome.sampling_time.as_secs_f64() * 1e6
        )?;
    } else {
        say!("form:          samples written by the planner")?;
    }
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
