//! `humotion eval --out DIR`: the paper's evaluation end to end. Each piece of work is a
//! `humotion batch` or `humotion sim` run of this executable in a child process (a crash
//! fails its piece, not the evaluation), `--jobs` at a time; the results are gathered into
//! `DIR/report.md` with its tables, statistics and figures (see [`report`]).

mod report;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

use humotion_scenes::{SceneClass, generate};
use humotion_sdk::PlanRequest;

use super::Failure;

/// Run the paper's evaluation and write a report with tables, statistics and figures.
///
/// (a) Sampling density: failure rate and planning time of the fPC planner against the
/// number of via-point samples on the paper's four obstacle classes. (b) The fPC planner
/// (1000 samples) against the DMP on the same scenes: final error, mean jerk, clearance,
/// planning time, with Wilcoxon signed-rank tests per class. (c) The simulated arm on the
/// daily-living tasks, planned by each (the paper's Tables 5 and 6). Writes DIR/report.md,
/// the raw results as CSV (density.csv, comparison.csv, arm.csv) and figures as SVG and
/// PNG in DIR/figures. The run's estimated duration is printed before it starts.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// A reduced set (20 scenes per class, up to 1000 samples, five arm tasks): about a
    /// minute on two cores.
    #[arg(long)]
    quick: bool,
    /// The fPC planner's basis file (default: its embedded basis).
    #[arg(long, value_name = "FILE")]
    basis: Option<PathBuf>,
    /// Pieces of work run at once (default: the machine's cores). Planning times are
    /// measured with this many running side by side.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// The daily-living task files.
    #[arg(long, value_name = "DIR", default_value = "scenarios/daily_living")]
    tasks: PathBuf,
}

/// What is run.
#[derive(Debug, Clone)]
struct Design {
    /// Scenes per obstacle class.
    scenes: usize,
    /// Via-point samples of the density experiment.
    samples: Vec<usize>,
    /// Samples of the fPC planner compared with the DMP.
    compare_samples: usize,
    /// Scenes per child process.
    chunk: usize,
    /// Daily-living task files, each planned by both planners.
    tasks: Vec<PathBuf>,
}

/// Clearance the planners keep in the obstacle scenes (m), as in `scenarios/class*.toml`.
pub(super) const CLEARANCE: f64 = 0.2;
/// Seed of the scenes and of the fPC planner's sampling.
const SEED: u64 = 1;

/// One piece of work.
#[derive(Debug, Clone)]
enum Unit {
    /// Scenes `first..first + count` of `class` planned by `planner` (`samples` for fPC).
    Batch { class: SceneClass, planner: &'static str, samples: usize, first: usize, count: usize },
    /// A daily-living task executed by the arm, planned by `planner`.
    Sim { task: PathBuf, planner: &'static str },
}

impl Unit {
    fn name(&self) -> String {
        match self {
            Unit::Batch { class, planner, samples, first, .. } => {
                format!("c{}-{planner}-{samples}-{first}", *class as u32)
            }
            Unit::Sim { task, planner } => {
                format!(
                    "arm-{}-{planner}",
                    task.file_stem().map_or(String::new(), |s| s.to_string_lossy().into())
                )
            }
        }
    }
}

/// A finished unit's output directory, with the unit.
#[derive(Debug)]
pub(super) struct Done {
    unit: Unit,
    dir: PathBuf,
}

/// The text of a batch file planning `scenes` (the first of which is scene `first`).
fn batch_text(
    class: SceneClass,
    planner: &str,
    samples: usize,
    basis: Option<&Path>,
    first: usize,
    scenes: &[PlanRequest],
) -> String {
    let basis = basis.map_or(String::new(), |b| format!("basis = {:?}\n", b.display().to_string()));
    let mut text = format!(
        "[planner]\nplugin = {planner:?}\n\n[planner.params]\nclearance = {CLEARANCE}\n\n[planner.fpc]\nsamples = {samples}\nseed = {SEED}\n{basis}"
    );
    text.push_str(&super::scenes::scenario_tables(class, first, scenes));
    text
}

/// A daily-living task file planned by `planner` (and the fPC planner on `basis`).
fn task_text(task: &Path, planner: &str, basis: Option<&Path>) -> Result<String, Failure> {
    let text = std::fs::read_to_string(task).map_err(|e| Failure::io(task, e))?;
    let mut table: toml::Table =
        text.parse().map_err(|e| Failure::input(format!("{}: {e}", task.display())))?;
    let Some(toml::Value::Table(section)) = table.get_mut("planner") else {
        return Err(Failure::input(format!("{}: no [planner] section", task.display())));
    };
    section.insert("plugin".into(), toml::Value::String(planner.into()));
    if let Some(basis) = basis {
        let fpc = section.entry("fpc").or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(fpc) = fpc else {
            return Err(Failure::input(format!("{}: planner.fpc: expected a table", task.display())));
        };
        fpc.insert("basis".into(), toml::Value::String(basis.display().to_string()));
    }
    toml::to_string(&table).map_err(|e| Failure::input(format!("{}: {e}", task.display())))
}

/// Runs `unit` in a child process, in `work`; its output directory on success.
fn run_unit(
    unit: &Unit,
    scenes: &[Vec<PlanRequest>],
    basis: Option<&Path>,
    work: &Path,
) -> Result<PathBuf, Failure> {
    let name = unit.name();
    let config = work.join(format!("{name}.toml"));
    let dir = work.join(&name);
    let (command, text) = match unit {
        Unit::Batch { class, planner, samples, first, count } => {
            let class_scenes = &scenes[*class as usize - 1][*first..first + count];
            ("batch", batch_text(*class, planner, *samples, basis, *first, class_scenes))
        }
        Unit::Sim { task, planner } => ("sim", task_text(task, planner, basis)?),
    };
    std::fs::write(&config, text).map_err(|e| Failure::io(&config, e))?;
    let exe = std::env::current_exe().map_err(|e| Failure::input(format!("this executable: {e}")))?;
    let mut child = Command::new(exe);
    child.arg(command).arg(&config).arg("--out").arg(&dir);
    if command == "batch" {
        // Planning times compared like for like: each planner writes its own samples (the
        // fPC planner's pieces, sampled by the host, would leave its output untimed).
        child.args(["--form", "samples"]);
    }
    let output = child.output().map_err(|e| Failure::input(format!("running {command} for {name}: {e}")))?;
    // A batch succeeds even when scenes fail (they are rows); a simulation that did not
    // do what was asked exits 1 with its summary written. Anything else is a failure here.
    let written = dir.join(if command == "batch" { "summary.csv" } else { "summary.toml" });
    if !(output.status.success() || (command == "sim" && output.status.code() == Some(1)))
        || !written.exists()
    {
        return Err(Failure::plugin(format!(
            "eval: `humotion {command} {}` failed ({}): {}",
            config.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    Ok(dir)
}

/// Runs `units` on `jobs` threads with a progress bar whose length is the estimated work
/// (`cost` seconds each), so that its remaining-time estimate holds for uneven units.
fn run_all(
    units: Vec<Unit>,
    cost: &(dyn Fn(&Unit) -> f64 + Sync),
    scenes: &[Vec<PlanRequest>],
    basis: Option<&Path>,
    work: &Path,
    jobs: usize,
) -> Result<Vec<Done>, Failure> {
    let total: f64 = units.iter().map(cost).sum();
    let progress = indicatif::ProgressBar::new((total * 1000.0).ceil() as u64);
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% of the evaluation, {elapsed} elapsed, about {eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let queue = Mutex::new(units.into_iter().enumerate().collect::<Vec<_>>());
    let results = Mutex::new(Vec::new());
    let first_error = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let next = queue.lock().map(|mut q| q.pop()).unwrap_or(None);
                    let Some((index, unit)) = next else { break };
                    if first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                        break;
                    }
                    match run_unit(&unit, scenes, basis, work) {
                        Ok(dir) => {
                            progress.inc((cost(&unit) * 1000.0).round() as u64);
                            if let Ok(mut r) = results.lock() {
                                r.push((index, Done { unit, dir }));
                            }
                        }
                        Err(e) => {
                            if let Ok(mut first) = first_error.lock() {
                                first.get_or_insert(e);
                            }
                        }
                    }
                }
            });
        }
    });
    progress.finish_and_clear();
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut results = results.into_inner().map_err(|_| Failure::plugin("eval: a worker thread panicked"))?;
    results.sort_by_key(|(i, _)| *i);
    Ok(results.into_iter().map(|(_, d)| d).collect())
}

/// Runs `humotion eval`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let jobs = match args.jobs {
        Some(n) if (1..=256).contains(&n) => n,
        Some(n) => return Err(Failure::input(format!("--jobs {n} is not accepted: expected 1 to 256"))),
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let basis = match &args.basis {
        Some(path) => Some(std::fs::canonicalize(path).map_err(|e| Failure::io(path, e))?),
        None => None,
    };
    let mut tasks: Vec<PathBuf> = std::fs::read_dir(&args.tasks)
        .map_err(|e| {
            Failure::input(format!(
                "{}: the daily-living tasks: {e} (run from the repository, or give --tasks DIR)",
                args.tasks.display()
            ))
        })?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    tasks.sort();
    if args.quick {
        tasks.retain(|t| t.file_stem().is_some_and(|s| s.to_string_lossy().ends_with("_elbow")));
    }
    if tasks.is_empty() {
        return Err(Failure::input(format!("{}: no task files (*.toml) for the arm", args.tasks.display())));
    }
    let design = if args.quick {
        Design { scenes: 20, samples: vec![10, 100, 1000], compare_samples: 1000, chunk: 20, tasks }
    } else {
        Design {
            scenes: 1000,
            samples: vec![10, 100, 1000, 10_000],
            compare_samples: 1000,
            chunk: 100,
            tasks,
        }
    };
    let out = &args.out;
    let work = out.join("work");
    std::fs::create_dir_all(&work).map_err(|e| Failure::io(&work, e))?;
    std::fs::create_dir_all(out.join("figures")).map_err(|e| Failure::io(out, e))?;
    let scenes: Vec<Vec<PlanRequest>> = SceneClass::ALL
        .iter()
        .map(|class| generate(*class, design.scenes, SEED, CLEARANCE, 100.0))
        .collect::<Result<_, _>>()
        .map_err(Failure::input)?;

    // Calibration: each setting on one and on six scenes of the hardest class (a child
    // process's start and a plan's cost apart), and one arm run, timed.
    let started = Instant::now();
    let mut settings: Vec<(&'static str, usize)> = design.samples.iter().map(|n| ("fpc", *n)).collect();
    settings.push(("dmp", design.compare_samples));
    let timed = |unit: &Unit| -> Result<f64, Failure> {
        let t = Instant::now();
        let dir = run_unit(unit, &scenes, basis.as_deref(), &work)?;
        let seconds = t.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(dir);
        Ok(seconds)
    };
    let mut calibrated = Vec::new();
    for (planner, samples) in &settings {
        let batch = |count: usize| Unit::Batch {
            class: SceneClass::ThreeLarge,
            planner,
            samples: *samples,
            first: 0,
            count,
        };
        let (one, six) = (timed(&batch(1))?, timed(&batch(6.min(design.scenes)))?);
        let per_scene = ((six - one) / (6.min(design.scenes) - 1).max(1) as f64).max(0.0);
        calibrated.push(((*planner, *samples), (one - per_scene).max(0.0), per_scene));
    }
    let per_sim = timed(&Unit::Sim { task: design.tasks[0].clone(), planner: "fpc" })?;
    let cost = |unit: &Unit| match unit {
        Unit::Batch { planner, samples, count, .. } => calibrated
            .iter()
            .find(|(k, _, _)| k.0 == *planner && (k.0 == "dmp" || k.1 == *samples))
            .map_or(0.01, |(_, start, each)| start + each * *count as f64),
        Unit::Sim { .. } => per_sim,
    };

    let mut units = Vec::new();
    for class in SceneClass::ALL {
        for samples in &design.samples {
            for first in (0..design.scenes).step_by(design.chunk) {
                let count = design.chunk.min(design.scenes - first);
                units.push(Unit::Batch { class, planner: "fpc", samples: *samples, first, count });
            }
        }
        for first in (0..design.scenes).step_by(design.chunk) {
            let count = design.chunk.min(design.scenes - first);
            units.push(Unit::Batch { class, planner: "dmp", samples: design.compare_samples, first, count });
        }
    }
    for task in &design.tasks {
        for planner in ["fpc", "dmp"] {
            units.push(Unit::Sim { task: task.clone(), planner });
        }
    }
    // The longest first, so that the last ones to finish are short.
    units.sort_by(|a, b| cost(b).total_cmp(&cost(a)));
    let plans = design.scenes * SceneClass::ALL.len() * (design.samples.len() + 1);
    let runs = design.tasks.len() * 2;
    let estimate: f64 = units.iter().map(&cost).sum::<f64>() / jobs as f64;
    eprintln!(
        "humotion: eval{}: {plans} plans and {runs} arm runs on {jobs} job{}; estimated {} (from a calibration of {:.1} s)",
        if args.quick { " --quick" } else { "" },
        if jobs == 1 { "" } else { "s" },
        report::duration(estimate),
        started.elapsed().as_secs_f64()
    );
    let done = run_all(units, &cost, &scenes, basis.as_deref(), &work, jobs)?;
    let planned = started.elapsed().as_secs_f64();
    let written = report::write(out, &design, &scenes, &done, basis.as_deref(), jobs, planned)?;
    let _ = std::fs::remove_dir_all(&work);
    super::say!(
        "evaluated in {} (the report in {}); wrote {written}",
        report::duration(started.elapsed().as_secs_f64()),
        report::duration(started.elapsed().as_secs_f64() - planned)
    )
}
