//! `humotion`: plan human-like motion from a TOML configuration with a planner plugin.
// The clap doc comments below are CLI help text, where `[planner]` means a TOML section.
#![allow(rustdoc::broken_intra_doc_links)]

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};

mod simulate;
use humotion_basis::synthetic::{DEFAULT_COUNT, DEFAULT_SEED, ReachModel};
use humotion_basis::{DOF_NAMES, Recording, fpca};
use humotion_host::config::{BatchConfig, PlanConfig, TransportConfig};
use humotion_host::output::{csv_field, trajectory_header, write_sample, write_trajectory};
use humotion_host::plugin::load_planner;
use humotion_host::{PlanOutcome, plan_once};
use humotion_sdk::{PlanError, PlanRequest, Planner, Sample};
use humotion_transport::{
    TrajectoryInfo, TrajectoryPublisher, TrajectoryStatus, TrajectorySubscriber, TransportError,
};

/// Exit status: the plan could not be found (e.g. no collision-free trajectory).
const EXIT_PLAN_FAILED: u8 = 1;
/// Exit status: invalid input (configuration, request, files).
const EXIT_INVALID_INPUT: u8 = 2;
/// Exit status: the plugin could not be loaded or failed internally.
const EXIT_PLUGIN: u8 = 3;

#[derive(Parser)]
#[command(
    name = "humotion",
    version,
    about = "Human-like motion for robot arms and avatars, from functional principal components of human hand motion.",
    long_about = "Human-like motion for robot arms and avatars.\n\nA TOML configuration names a planner plugin ([planner] plugin = \"fpc\") and a task (start, goal, duration, rate, obstacles); humotion loads the plugin from its dynamic library, plans, and writes the trajectory (SI units: metres, radians, seconds).\n\nPlugins are found by name next to this executable or in the directories of HUMOTION_PLUGIN_PATH; a value containing '/' is a path.\n\nExit status: 0 success, 1 planning failed (no acceptable trajectory), 2 invalid input, 3 plugin failure."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan one task from a configuration file.
    ///
    /// Without --out, prints a summary (status, planning time, path length, clearance, via
    /// points). With --out, writes the trajectory as CSV: t,x,y,z,vx,vy,vz,ax,ay,az and, when
    /// orientation is planned, rx,ry,rz,vrx,vry,vrz,arx,ary,arz.
    Plan {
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
    },
    /// Receive trajectories published on an iceoryx2 service and print or write them.
    ///
    /// Waits (woken by the publisher, no polling) for each trajectory; prints a line per
    /// trajectory, or with --out writes it as `plan --out` does (the same bytes for the same
    /// trajectory). Reports trajectories it missed.
    Listen {
        /// Service name, as given to `plan --publish`.
        service: String,
        /// Write each trajectory to this CSV file (the last one received stays).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Stop after this many trajectories (default: run until interrupted).
        #[arg(long)]
        count: Option<u64>,
        /// Give up when nothing arrives for this long (s).
        #[arg(long, value_name = "SECONDS")]
        timeout: Option<f64>,
    },
    /// Plan many scenarios with one planner and write summary.csv and trajectories.csv.
    ///
    /// The file has the [planner] section of a plan configuration and an array of
    /// [[scenario]] tables, each with an `id`, the fields of [task] and its own
    /// [[scenario.obstacles]]. A bad scenario is reported in its summary row (status
    /// `error`) and the batch goes on; `failed` means no acceptable trajectory was found.
    Batch {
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
    },
    /// Simulate the arm executing a plan under a controller plugin.
    ///
    /// Plans with the configured planner, finds the arm's initial posture by inverse
    /// kinematics, and integrates the arm's dynamics at [arm] rate_hz (default 1 kHz) under the
    /// [controller] plugin. Prints the summary; with --out writes DIR/arm.csv (time, joint
    /// positions, velocities and torques, hand and reference pose, link-obstacle distances)
    /// and DIR/summary.toml. With --subscribe, runs as a long-lived process instead: executes
    /// every trajectory published on SERVICE and publishes the arm state on
    /// SERVICE/arm_state (or --state-service).
    Sim {
        /// Simulation configuration ([planner], [task], [[obstacles]], [controller], [arm]).
        config: PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Execute trajectories from this iceoryx2 service instead of planning.
        #[arg(long, value_name = "SERVICE")]
        subscribe: Option<String>,
        /// With --subscribe: publish the arm state here (default SERVICE/arm_state).
        #[arg(long, value_name = "SERVICE", requires = "subscribe")]
        state_service: Option<String>,
        /// With --subscribe: stop after this many trajectories.
        #[arg(long, requires = "subscribe")]
        count: Option<u64>,
        /// With --subscribe: give up when nothing arrives for this long (s).
        #[arg(long, value_name = "SECONDS", requires = "subscribe")]
        timeout: Option<f64>,
    },
    /// Extract a functional basis (S0 and k components per DoF) from recorded trajectories.
    ///
    /// Recordings are CSV files with t,x,y,z and optionally rx,ry,rz (all recordings must
    /// have the same columns); a directory stands for all *.csv files in it. Each is
    /// time-normalised onto a common grid, offset by its mean pose; S0 is the mean of the
    /// centred curves, S1..Sk the leading eigenfunctions of their covariance.
    Fpca {
        /// Recording files or directories.
        #[arg(required = true)]
        recordings: Vec<PathBuf>,
        /// Output basis file (humotion text format).
        #[arg(long)]
        out: PathBuf,
        /// Number of components per DoF.
        #[arg(long, default_value_t = 5)]
        components: usize,
        /// Grid points over normalised time.
        #[arg(long, default_value_t = 256)]
        samples: usize,
        /// Roughness penalty μ of smoothed fPCA (0 = plain fPCA).
        #[arg(long, default_value_t = 0.0)]
        smoothing: f64,
    },
    /// Write a batch file of random scenes from one of the paper's four obstacle classes.
    ///
    /// Classes: 1 = 5 spheres r = 0.1 m, 2 = 1 sphere r = 0.2 m, 3 = 3 spheres r = 0.1 m,
    /// 4 = 3 spheres r = 0.2 m. Start and goal uniform in [-0.5, 0.5]³ m at least 0.4 m
    /// apart; obstacle centres near the straight reach; 5 s reaches.
    Scenes {
        /// Scene class (1-4).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4))]
        class: u32,
        /// Number of scenes.
        #[arg(long, default_value_t = 1000)]
        count: usize,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Planner plugin written into [planner].
        #[arg(long, default_value = "fpc")]
        plugin: String,
        /// Via-point candidates (fPC `samples`).
        #[arg(long, default_value_t = 1000)]
        samples: usize,
        /// Clearance kept from obstacle surfaces (m); start and goal are drawn outside it.
        #[arg(long, default_value_t = 0.2)]
        clearance: f64,
        /// Output sampling rate (Hz).
        #[arg(long, default_value_t = 100.0)]
        rate_hz: f64,
        /// Output batch file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Generate the seeded synthetic human-reach recordings behind the embedded default basis.
    ///
    /// Rebuild the default with:
    ///   humotion synth-reaches --out /tmp/reaches &&
    ///   humotion fpca /tmp/reaches --out framework/basis/data/default_basis.txt
    SynthReaches {
        /// Output directory (created if missing); files reach_0000.csv, reach_0001.csv, ...
        #[arg(long)]
        out: PathBuf,
        /// Number of reaches.
        #[arg(long, default_value_t = DEFAULT_COUNT)]
        count: usize,
        /// Random seed.
        #[arg(long, default_value_t = DEFAULT_SEED)]
        seed: u64,
    },
}

/// An error for the CLI: message and exit status.
struct Failure {
    status: u8,
    message: String,
}

impl Failure {
    fn input(message: impl std::fmt::Display) -> Self {
        Self { status: EXIT_INVALID_INPUT, message: message.to_string() }
    }

    fn plugin(message: impl std::fmt::Display) -> Self {
        Self { status: EXIT_PLUGIN, message: message.to_string() }
    }

    fn io(path: &Path, error: std::io::Error) -> Self {
        Self::input(format!("{}: {error}", path.display()))
    }

    fn transport(error: TransportError) -> Self {
        Self { status: EXIT_PLUGIN, message: error.to_string() }
    }

    fn from_plan(error: &PlanError) -> Self {
        match error {
            PlanError::NoSolution(m) => {
                Self { status: EXIT_PLAN_FAILED, message: format!("planning failed: {m}") }
            }
            PlanError::InvalidRequest(m) => Self::input(format!("invalid request: {m}")),
            other => Self::plugin(other),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan { config, out, publish, serve } => {
            plan(&config, out.as_deref(), publish.as_deref(), serve)
        }
        Command::Listen { service, out, count, timeout } => listen(&service, out.as_deref(), count, timeout),
        Command::Batch { scenarios, out, publish, serve } => {
            batch(&scenarios, &out, publish.as_deref(), serve)
        }
        Command::Fpca { recordings, out, components, samples, smoothing } => {
            extract(&recordings, &out, components, samples, smoothing)
        }
        Command::SynthReaches { out, count, seed } => synth_reaches(&out, count, seed),
        Command::Sim { config, out, subscribe, state_service, count, timeout } => match subscribe {
            Some(service) => {
                simulate::serve(&config, &service, state_service.as_deref(), out.as_deref(), count, timeout)
            }
            None => simulate::simulate(&config, out.as_deref()),
        },
        Command::Scenes { class, count, seed, plugin, samples, clearance, rate_hz, out } => {
            write_scenes(class, count, seed, &plugin, samples, clearance, rate_hz, &out)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("humotion: {}", failure.message);
            ExitCode::from(failure.status)
        }
    }
}

fn plan(
    config_path: &Path,
    out: Option<&Path>,
    publish: Option<&str>,
    serve: Option<f64>,
) -> Result<(), Failure> {
    let config = PlanConfig::load(config_path).map_err(Failure::input)?;
    let (mut publisher, serve) = open_publisher(publish, serve, config.transport.as_ref())?;
    let mut planner =
        load_planner(&config.planner.plugin, &config.planner.params_toml, &config.planner.base_dir)
            .map_err(|e| Failure::plugin(format!("{}: [planner]: {e}", config_path.display())))?;
    let outcome = plan_once(&mut planner, &config.request).map_err(|(e, _)| Failure::from_plan(&e))?;
    let dofs = config.request.dof_count;
    match out {
        Some(path) => {
            let mut file = BufWriter::new(File::create(path).map_err(|e| Failure::io(path, e))?);
            write_trajectory(&mut file, &outcome.samples, dofs)
                .and_then(|()| file.flush())
                .map_err(|e| Failure::io(path, e))?;
            eprintln!(
                "humotion: wrote {} samples to {} ({}, planned in {:.1} µs)",
                outcome.samples.len(),
                path.display(),
                outcome.report.stage.name(),
                outcome.planning_time.as_secs_f64() * 1e6
            );
        }
        None if publisher.is_none() => print_summary(&planner, &config, &outcome),
        None => {}
    }
    if let Some(publisher) = publisher.as_mut() {
        let sequence =
            publish_outcome(publisher, &planner.describe().name, &config.request, &outcome.samples)?;
        eprintln!(
            "humotion: published {} samples on `{}` (sequence {sequence}); serving for {serve} s",
            outcome.samples.len(),
            publisher.service()
        );
        publisher.serve(Duration::from_secs_f64(serve)).map_err(Failure::transport)?;
    }
    Ok(())
}

/// The publisher `--publish` or `[transport]` asks for (the flags win), opened before any
/// planning so that a bad service name fails first, and the seconds to serve after.
fn open_publisher(
    publish: Option<&str>,
    serve: Option<f64>,
    transport: Option<&TransportConfig>,
) -> Result<(Option<TrajectoryPublisher>, f64), Failure> {
    let service = publish.or(transport.map(|t| t.service.as_str()));
    let serve = serve.or(transport.map(|t| t.serve)).unwrap_or(1.0);
    if !(serve.is_finite() && serve >= 0.0) {
        return Err(Failure::input(format!("--serve must be a number of seconds ≥ 0, got {serve}")));
    }
    let publisher = service.map(TrajectoryPublisher::open).transpose().map_err(Failure::transport)?;
    Ok((publisher, serve))
}

/// Publishes one planned trajectory of `request`; returns its sequence number.
fn publish_outcome(
    publisher: &mut TrajectoryPublisher,
    planner: &str,
    request: &PlanRequest,
    samples: &[Sample],
) -> Result<u64, Failure> {
    let info = TrajectoryInfo {
        planner,
        dof_count: request.dof_count,
        sample_period: 1.0 / request.rate_hz,
        status: TrajectoryStatus::Planned,
    };
    publisher.publish(&info, samples).map_err(Failure::transport)
}

fn listen(
    service: &str,
    out: Option<&Path>,
    count: Option<u64>,
    timeout: Option<f64>,
) -> Result<(), Failure> {
    let timeout = timeout_flag(timeout)?;
    let mut subscriber = TrajectorySubscriber::open(service).map_err(Failure::transport)?;
    // Subscribed from here on: scripts (and the tests) wait for this line before publishing.
    eprintln!("humotion: listening on `{service}`");
    let mut received = 0;
    while count.is_none_or(|count| received < count) {
        let Some(trajectory) = subscriber.next(timeout).map_err(Failure::transport)? else {
            return Err(Failure::input(format!(
                "service `{service}`: nothing arrived for {:.1} s ({received} trajectories received)",
                timeout.map_or(0.0, |t| t.as_secs_f64())
            )));
        };
        received += 1;
        let header = trajectory.header();
        let dofs = header.dof_count as usize;
        if trajectory.missed() > 0 {
            eprintln!(
                "humotion: missed {} trajectories before sequence {}",
                trajectory.missed(),
                header.sequence
            );
        }
        if let Some(path) = out {
            let mut file = BufWriter::new(File::create(path).map_err(|e| Failure::io(path, e))?);
            write_trajectory(&mut file, trajectory.samples(), dofs)
                .and_then(|()| file.flush())
                .map_err(|e| Failure::io(path, e))?;
        }
        println!(
            "sequence {}: {} samples of {} DoFs from {}{}",
            header.sequence,
            header.sample_count,
            dofs,
            header.planner(),
            if trajectory.publisher_restarted() { " (publisher restarted)" } else { "" }
        );
    }
    Ok(())
}

/// `--timeout SECONDS` of the commands that wait on a service.
fn timeout_flag(seconds: Option<f64>) -> Result<Option<Duration>, Failure> {
    match seconds {
        Some(t) if t.is_finite() && t > 0.0 => Ok(Some(Duration::from_secs_f64(t))),
        Some(t) => Err(Failure::input(format!("--timeout must be a number of seconds > 0, got {t}"))),
        None => Ok(None),
    }
}

fn print_summary(planner: &dyn Planner, config: &PlanConfig, outcome: &PlanOutcome) {
    let info = planner.describe();
    let request = &config.request;
    let m = &outcome.metrics;
    let stage = match outcome.report.stage {
        humotion_sdk::PlanStage::Direct => "direct plan, no via-point search needed".to_owned(),
        humotion_sdk::PlanStage::OneViaPoint => "one sampled via point per colliding leg".to_owned(),
        humotion_sdk::PlanStage::TwoViaPoints => "second stage: two sampled via points in a leg".to_owned(),
        other => other.name().to_owned(),
    };
    println!("status:        ok ({stage})");
    println!("planner:       {} {} ({})", info.name, info.version, info.description);
    println!("planning time: {:.1} µs", outcome.planning_time.as_secs_f64() * 1e6);
    println!(
        "samples:       {} ({} s at {} Hz, {} DoFs)",
        outcome.samples.len(),
        request.duration,
        request.rate_hz,
        request.dof_count
    );
    println!("path length:   {:.4} m", m.path_length_m);
    println!("final error:   {:.3e} m", m.final_error_m);
    match m.closest_obstacle {
        Some(i) => println!(
            "min clearance: {:.4} m (from obstacles[{i}], {})",
            m.min_clearance_m,
            request.obstacles[i].shape_name()
        ),
        None => println!("min clearance: no obstacles"),
    }
    println!(
        "speed profile: peak at {:.1} % of the duration, peak/mean {:.3}",
        100.0 * m.peak_speed_time,
        m.peak_to_mean_speed
    );
    println!("mean jerk:     {:.4} m/s³", m.mean_jerk);
    if outcome.report.via_points.is_empty() {
        println!("via points:    none");
    } else {
        for (i, v) in outcome.report.via_points.iter().enumerate() {
            let label = if i == 0 { "via points:   " } else { "              " };
            println!(
                "{label} [{:.4}, {:.4}, {:.4}] m at {:.4} s",
                v.position[0], v.position[1], v.position[2], v.time
            );
        }
    }
    println!("candidates:    {} trajectories checked", outcome.report.candidates_evaluated);
}

fn batch(path: &Path, out_dir: &Path, publish: Option<&str>, serve: Option<f64>) -> Result<(), Failure> {
    let config = BatchConfig::load(path).map_err(Failure::input)?;
    let (mut publisher, serve) = open_publisher(publish, serve, config.transport.as_ref())?;
    let mut planner =
        load_planner(&config.planner.plugin, &config.planner.params_toml, &config.planner.base_dir)
            .map_err(|e| Failure::plugin(format!("{}: [planner]: {e}", path.display())))?;
    let planner_name = planner.describe().name;
    std::fs::create_dir_all(out_dir).map_err(|e| Failure::io(out_dir, e))?;
    let summary_path = out_dir.join("summary.csv");
    let trajectories_path = out_dir.join("trajectories.csv");
    let mut summary = BufWriter::new(File::create(&summary_path).map_err(|e| Failure::io(&summary_path, e))?);
    let mut trajectories =
        BufWriter::new(File::create(&trajectories_path).map_err(|e| Failure::io(&trajectories_path, e))?);
    writeln!(
        summary,
        "id,status,plan_us,final_error_m,path_length_m,min_clearance_m,mean_jerk_m_s3,peak_speed_time,peak_to_mean_speed,stage,via_points,candidates,message"
    )
    .map_err(io(&summary_path))?;
    // Six-DoF columns throughout; position-only scenarios leave the orientation columns empty.
    writeln!(trajectories, "id,{}", trajectory_header(6)).map_err(io(&trajectories_path))?;

    let progress = indicatif::ProgressBar::new(config.scenarios.len() as u64);
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} scenarios, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let (mut ok, mut failed, mut errors) = (0, 0, 0);
    let (mut times, mut jerks, mut final_errors) = (Vec::new(), Vec::new(), Vec::new());
    for scenario in &config.scenarios {
        progress.inc(1);
        let id = csv_field(&scenario.id);
        let request = match &scenario.request {
            Ok(r) => r,
            Err(e) => {
                errors += 1;
                writeln!(summary, "{id},error,,,,,,,,,,,{}", csv_field(&e.to_string()))
                    .map_err(io(&summary_path))?;
                continue;
            }
        };
        match plan_once(&mut planner, request) {
            Ok(outcome) => {
                ok += 1;
                let plan_us = outcome.planning_time.as_secs_f64() * 1e6;
                times.push(plan_us);
                let m = &outcome.metrics;
                jerks.push(m.mean_jerk);
                final_errors.push(m.final_error_m);
                writeln!(
                    summary,
                    "{id},ok,{plan_us:.3},{:e},{},{},{},{},{},{},{},{},",
                    m.final_error_m,
                    m.path_length_m,
                    m.min_clearance_m,
                    m.mean_jerk,
                    m.peak_speed_time,
                    m.peak_to_mean_speed,
                    outcome.report.stage.name(),
                    outcome.report.via_points.len(),
                    outcome.report.candidates_evaluated
                )
                .map_err(io(&summary_path))?;
                for s in &outcome.samples {
                    write!(trajectories, "{id},").map_err(io(&trajectories_path))?;
                    write_sample(&mut trajectories, s, request.dof_count).map_err(io(&trajectories_path))?;
                    if request.dof_count == 3 {
                        write!(trajectories, ",,,,,,,,,").map_err(io(&trajectories_path))?;
                    }
                    writeln!(trajectories).map_err(io(&trajectories_path))?;
                }
                if let Some(publisher) = publisher.as_mut() {
                    publish_outcome(publisher, &planner_name, request, &outcome.samples)?;
                }
            }
            Err((error, time)) => {
                let status = if matches!(error, PlanError::NoSolution(_)) { "failed" } else { "error" };
                if status == "failed" {
                    failed += 1
                } else {
                    errors += 1
                }
                writeln!(
                    summary,
                    "{id},{status},{:.3},,,,,,,,,,{}",
                    time.as_secs_f64() * 1e6,
                    csv_field(&error.to_string())
                )
                .map_err(io(&summary_path))?;
            }
        }
    }
    progress.finish_and_clear();
    summary.flush().map_err(io(&summary_path))?;
    trajectories.flush().map_err(io(&trajectories_path))?;
    if let Some(publisher) = publisher.as_mut() {
        eprintln!(
            "humotion: published {} trajectories on `{}`; serving for {serve} s",
            publisher.sequence(),
            publisher.service()
        );
        publisher.serve(Duration::from_secs_f64(serve)).map_err(Failure::transport)?;
    }
    let median = |values: &mut Vec<f64>| {
        values.sort_by(f64::total_cmp);
        values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let mean_time = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let median_time = median(&mut times);
    let median_jerk = median(&mut jerks);
    let worst_error = final_errors.iter().copied().fold(0.0, f64::max);
    println!(
        "{} scenarios: {ok} ok, {failed} failed, {errors} error; planning time median {median_time:.1} µs, mean {mean_time:.1} µs (successful plans); median mean jerk {median_jerk:.4} m/s³; largest final error {worst_error:.3e} m; wrote {} and {}",
        config.scenarios.len(),
        summary_path.display(),
        trajectories_path.display()
    );
    Ok(())
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Failure + '_ {
    move |e| Failure::io(path, e)
}

fn collect_recordings(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| Failure::io(input, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "csv"))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(Failure::input(format!(
                    "{}: no .csv recordings in this directory",
                    input.display()
                )));
            }
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

fn extract(
    inputs: &[PathBuf],
    out: &Path,
    components: usize,
    samples: usize,
    smoothing: f64,
) -> Result<(), Failure> {
    let files = collect_recordings(inputs)?;
    let recordings = files
        .iter()
        .map(|f| Recording::read_csv(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::input)?;
    let extraction = fpca::extract(&recordings, components, samples, smoothing).map_err(Failure::input)?;
    let comment = format!(
        "fPCA of {} recordings: {components} components on {samples} points, smoothing {smoothing}\nproduced by: humotion fpca (humotion {})",
        recordings.len(),
        env!("CARGO_PKG_VERSION")
    );
    extraction.basis.save(out, &comment).map_err(Failure::input)?;
    println!(
        "extracted {components} components per DoF from {} recordings into {}",
        recordings.len(),
        out.display()
    );
    println!("explained variance per component (fraction of each DoF's total):");
    for (d, fractions) in extraction.explained.iter().enumerate() {
        let listed: Vec<String> = fractions.iter().map(|f| format!("{:.4}", f)).collect();
        let total: f64 = fractions.iter().sum();
        println!("  {:>2}: {}  (total {:.4})", DOF_NAMES[d], listed.join(" "), total);
    }
    Ok(())
}

fn synth_reaches(out: &Path, count: usize, seed: u64) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| Failure::io(out, e))?;
    let reaches = ReachModel::default().generate(count, seed);
    for (i, reach) in reaches.iter().enumerate() {
        let path = out.join(format!("reach_{i:04}.csv"));
        std::fs::write(&path, reach.to_csv()).map_err(|e| Failure::io(&path, e))?;
    }
    println!("wrote {count} synthetic reaches (seed {seed}) to {}", out.display());
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn write_scenes(
    class: u32,
    count: usize,
    seed: u64,
    plugin: &str,
    samples: usize,
    clearance: f64,
    rate_hz: f64,
    out: &Path,
) -> Result<(), Failure> {
    use humotion_conformance::scenes::{SceneClass, generate};
    use std::fmt::Write as _;
    let class = SceneClass::from_number(class)
        .ok_or_else(|| Failure::input(format!("unknown scene class {class}")))?;
    let mut text = format!(
        "# The paper's {}: {count} random scenes, seed {seed}.\n# Generated by: humotion scenes --class {} --count {count} --seed {seed} --clearance {clearance}\n[planner]\nplugin = {plugin:?}\n\n[planner.params]\n",
        class.label(),
        class as u32
    );
    if plugin == "fpc" {
        let _ = writeln!(text, "samples = {samples}\nclearance = {clearance}\nseed = {seed}");
    }
    let fmt = |p: &[f64]| format!("[{:.4}, {:.4}, {:.4}]", p[0], p[1], p[2]);
    for (i, scene) in generate(class, count, seed, clearance, rate_hz).iter().enumerate() {
        let _ = writeln!(
            text,
            "\n[[scenario]]\nid = \"c{}-{i:04}\"\nstart = {}\ngoal = {}\nduration = {}\nrate_hz = {}",
            class as u32,
            fmt(&scene.start.position),
            fmt(&scene.goal.position),
            scene.duration,
            scene.rate_hz
        );
        for obstacle in &scene.obstacles {
            if let humotion_sdk::Obstacle::Sphere { center, radius } = obstacle {
                let _ = writeln!(
                    text,
                    "[[scenario.obstacles]]\nshape = \"sphere\"\ncenter = {}\nradius = {radius}",
                    fmt(center)
                );
            }
        }
    }
    std::fs::write(out, text).map_err(|e| Failure::io(out, e))?;
    println!("wrote {count} scenes of the paper's {} to {}", class.label(), out.display());
    Ok(())
}
