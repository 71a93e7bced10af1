//! `humotion batch FILE --out DIR`: plan many scenarios with one planner.

use std::path::{Path, PathBuf};

use humotion_host::config::BatchConfig;
use humotion_host::output::{BatchSummaryCsv, BatchTrajectoriesCsv, OutputFile, SummaryRow};
use humotion_host::{OutputBuffer, PlanResult, plan_as, plan_pieces_into};
use humotion_sdk::{PlanError, Planner};
use humotion_transport::{TrajectoryInfo, TrajectoryStatus};

use super::{AnyPublisher, Failure, FormFlag, WireFlag, create, open_publisher, say};

/// Plan many scenarios with one planner and write summary.csv and trajectories.csv (or the
/// summary alone, `--no-trajectories`).
///
/// The file has the [planner] section of a plan configuration and an array of
/// [[scenario]] tables, each with an `id`, the fields of [task] and its own
/// [[scenario.obstacles]]. A bad scenario is reported in its summary row (status
/// `error`) and the batch goes on; `failed` means no acceptable trajectory was found;
/// `unsafe` means the host's check found the plan entering an obstacle or its clearance
/// (its measurements are in the row; it is neither written to trajectories.csv nor
/// published).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Batch file ([planner], [[scenario]]).
    scenarios: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Publish each trajectory on this iceoryx2 service as it is planned.
    #[arg(long, value_name = "SERVICE")]
    publish: Option<String>,
    /// With --publish: keep serving the last trajectory for this long (s, default 1).
    #[arg(long, value_name = "SECONDS")]
    serve: Option<f64>,
    /// Record every acceptable plan as ROS 2 messages in this MCAP file, each scenario under
    /// `/humotion/<id>` (the trajectory, its path, the reference poses, the obstacles).
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// How the planner returns each trajectory (see `plan --form`): `plan_us` is the
    /// planner's time either way, `sample_us` the host's time to write the samples from the
    /// pieces.
    #[arg(long, value_enum, default_value_t)]
    form: FormFlag,
    /// With --publish: send dense `samples` or cubic `pieces` (see `plan --wire`).
    #[arg(long, value_enum)]
    wire: Option<WireFlag>,
    /// Write summary.csv only, not trajectories.csv (1000 five-second trajectories at
    /// 1 kHz are about 1 GB of CSV, and formatting each one between plans leaves the next
    /// plan with cold caches). A trajectories.csv left in the directory by an earlier batch
    /// is removed. Publishing and --mcap are unaffected.
    #[arg(long)]
    no_trajectories: bool,
}

/// Counts and distributions over a batch, for the closing line.
#[derive(Debug, Default)]
struct Tally {
    ok: usize,
    failed: usize,
    errors: usize,
    plan_us: Vec<f64>,
    mean_jerks: Vec<f64>,
    worst_final_error_m: f64,
    unsafe_plans: usize,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs `humotion batch`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let config = BatchConfig::load(&args.scenarios)?;
    let (mut publisher, serve) = open_publisher(
        args.publish.as_deref(),
        args.serve,
        args.wire.map(Into::into),
        config.transport.as_ref(),
    )?;
    let form = args.form.into();
    let mut planner = super::planner(&config.planner)?;
    super::require_pieces(&planner, args.form, publisher.as_ref())?;
    let planner_name = planner.describe().name;
    let safety = config.planner.safety_for(&planner_name)?;
    let out_dir = &args.out;
    std::fs::create_dir_all(out_dir).map_err(|e| Failure::io(out_dir, e))?;
    let summary_path = out_dir.join("summary.csv");
    let trajectories_path = out_dir.join("trajectories.csv");
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e| Failure::io(&path, e)
    };
    let mut summary = BatchSummaryCsv::new(create(&summary_path)?).map_err(io(&summary_path))?;
    let mut trajectories = if args.no_trajectories {
        match std::fs::remove_file(&trajectories_path) {
            Ok(()) => eprintln!("humotion: removed {} of an earlier batch", trajectories_path.display()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Failure::io(&trajectories_path, e)),
        }
        None
    } else {
        Some(BatchTrajectoriesCsv::new(create(&trajectories_path)?).map_err(io(&trajectories_path))?)
    };

    let progress = indicatif::ProgressBar::new(config.scenarios.len() as u64);
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} scenarios, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut recorder = match &args.mcap {
        Some(path) => Some(
            humotion_host::output::mcap::McapRecorder::new(
                create(path)?,
                humotion_host::output::mcap::PLAN_FRAME,
            )
            .map_err(io(path))?,
        ),
        None => None,
    };
    // Topic prefixes taken, so that two ids that read the same as ROS names stay apart.
    let mut prefixes = std::collections::BTreeSet::new();
    let mut tally = Tally::default();
    // One buffer each for samples and pieces, reused across scenarios.
    let mut buffer: Vec<humotion_sdk::Sample> = Vec::new();
    let mut pieces: Vec<humotion_sdk::Piece> = Vec::new();
    for scenario in &config.scenarios {
        progress.inc(1);
        let checked = scenario
            .request
            .as_ref()
            .map_err(ToString::to_string)
            .and_then(|r| super::budget().check_plan(r).map(|()| r).map_err(|e| e.to_string()));
        let request = match checked {
            Ok(r) => r,
            Err(message) => {
                tally.errors += 1;
                let row = SummaryRow::NotPlanned { status: "error", plan_us: None, message: &message };
                summary.row(&scenario.id, row).map_err(io(&summary_path))?;
                continue;
            }
        };
        // Published, the planner (or the host, from the pieces) writes straight into a loan of
        // shared memory; otherwise into the reused buffers.
        let info = TrajectoryInfo {
            planner: &planner_name,
            dof_count: request.dof_count,
            sample_period: 1.0 / request.rate_hz,
            status: TrajectoryStatus::Planned,
        };
        let mut sample_loan = None;
        let mut piece_loan = None;
        let planned: Result<PlanResult, _> = match publisher.as_mut() {
            None => plan_as(&mut planner, request, safety, form, &mut pieces, &mut buffer),
            Some(AnyPublisher::Samples(publisher)) => {
                let loan = sample_loan.insert(publisher.loan());
                plan_as(&mut planner, request, safety, form, &mut pieces, loan)
            }
            Some(AnyPublisher::Pieces(publisher)) => {
                let loan = piece_loan.insert(publisher.loan());
                plan_pieces_into(&mut planner, request, safety, loan, &mut buffer)
            }
        };
        let output: &dyn OutputBuffer = match sample_loan.as_ref() {
            Some(loan) => loan,
            None => &buffer,
        };
        match planned {
            Ok(result) if !result.verdict.is_ok() => {
                tally.unsafe_plans += 1;
                summary.row(&scenario.id, SummaryRow::Planned(&result)).map_err(io(&summary_path))?;
            }
            Ok(result) => {
                tally.ok += 1;
                tally.plan_us.push(result.planning_time.as_secs_f64() * 1e6);
                tally.mean_jerks.push(result.metrics.mean_jerk_m_s3);
                tally.worst_final_error_m = tally.worst_final_error_m.max(result.metrics.final_error_m);
                summary.row(&scenario.id, SummaryRow::Planned(&result)).map_err(io(&summary_path))?;
                if let Some(trajectories) = trajectories.as_mut() {
                    trajectories
                        .trajectory(&scenario.id, output.samples(), request.dof_count)
                        .map_err(io(&trajectories_path))?;
                }
                if let (Some(recorder), Some(path)) = (recorder.as_mut(), &args.mcap) {
                    let base = humotion_host::output::mcap::scenario_prefix(&scenario.id);
                    let mut prefix = base.clone();
                    for n in 2.. {
                        if prefixes.insert(prefix.clone()) {
                            break;
                        }
                        prefix = format!("{base}_{n}");
                    }
                    recorder
                        .trajectory(
                            &prefix,
                            output.samples(),
                            request.dof_count,
                            (&request.obstacles, &request.obstacle_motions),
                            0,
                        )
                        .map_err(io(path))?;
                }
                if let Some(loan) = sample_loan {
                    loan.seal(&info).and_then(|sealed| sealed.send()).map_err(Failure::transport)?;
                }
                if let Some(loan) = piece_loan {
                    let sealed = loan.seal(&info, request.duration);
                    sealed.and_then(|sealed| sealed.send()).map_err(Failure::transport)?;
                }
            }
            Err((error, time)) => {
                let status = if matches!(error, PlanError::NoSolution(_)) { "failed" } else { "error" };
                if status == "failed" {
                    tally.failed += 1;
                } else {
                    tally.errors += 1;
                }
                let message = error.to_string();
                let row = SummaryRow::NotPlanned {
                    status,
                    plan_us: Some(time.as_secs_f64() * 1e6),
                    message: &message,
                };
                summary.row(&scenario.id, row).map_err(io(&summary_path))?;
            }
        }
    }
    progress.finish_and_clear();
    summary.finish().and_then(OutputFile::commit).map_err(io(&summary_path))?;
    if let Some(trajectories) = trajectories {
        trajectories.finish().and_then(OutputFile::commit).map_err(io(&trajectories_path))?;
    }
    if let (Some(recorder), Some(path)) = (recorder, &args.mcap) {
        recorder.finish().and_then(OutputFile::commit).map_err(io(path))?;
        eprintln!("humotion: recorded {} plans in {}", prefixes.len(), path.display());
    }
    if let Some(publisher) = publisher.as_mut() {
        eprintln!(
            "humotion: published {} trajectories on `{}`; serving for {} s",
            publisher.sequence(),
            publisher.service(),
            serve.as_secs_f64()
        );
        publisher.serve(serve).map_err(Failure::transport)?;
    }
    let counts = format!(
        "{} scenarios: {} ok, {} unsafe, {} failed, {} error",
        config.scenarios.len(),
        tally.ok,
        tally.unsafe_plans,
        tally.failed,
        tally.errors
    );
    let files = if args.no_trajectories {
        format!("wrote {}", summary_path.display())
    } else {
        format!("wrote {} and {}", summary_path.display(), trajectories_path.display())
    };
    if tally.plan_us.is_empty() {
        return say!("{counts}; no successful plans; {files}");
    }
    let mean_us = tally.plan_us.iter().sum::<f64>() / tally.plan_us.len() as f64;
    say!(
        "{counts}; planning time median {:.1} µs, mean {mean_us:.1} µs (successful plans); median mean jerk {:.4} m/s³; largest final error {:.3e} m; {files}",
        median(&mut tally.plan_us),
        median(&mut tally.mean_jerks),
        tally.worst_final_error_m,
    )
}
