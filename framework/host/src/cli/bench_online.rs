//! `humotion bench-online`: the moving-obstacle benchmark. fPC replanned online against the
//! DMP online and the fPC planned once, on random scenes of balls that move into a reach.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use humotion_host::plugin::{PluginPlanner, load_planner};
use humotion_online::{OnlineSettings, OnlineSummary, Pace, Prediction};
use humotion_scenes::{MovingClass, generate_moving};
use humotion_sdk::{PlanRequest, Planner, Sample};

use super::{Failure, create, say};

/// The moving-obstacle benchmark.
///
/// For each class (crossing, head-on, sweep, several) draws --scenes random scenes of balls
/// that move into a 3 s reach, and runs: the fPC replanned online at --rate-hz (knowing each
/// ball's position and velocity now, held: a tracker's view), the fPC planned once at the
/// start with the same knowledge, the fPC planned once knowing the motions exactly (whether
/// a collision-free motion exists at all, as far as the planner can find one), and the DMP
/// online (its coupling reacts to each ball where it is at every step). Writes scenes.csv
/// (one row per scene and method) and summary.md to --out, and prints the summary.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where to write scenes.csv and summary.md.
    #[arg(long, default_value = "bench-online")]
    out: PathBuf,
    /// Scenes per class.
    #[arg(long, default_value_t = 250)]
    scenes: usize,
    /// Classes, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "crossing,head-on,sweep,several")]
    classes: Vec<String>,
    /// Cycles per second of the online replanner (and output rate of every method).
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// Clearance every planner keeps (m).
    #[arg(long, default_value_t = 0.05)]
    clearance: f64,
    /// Via-point candidates of the fPC planner per plan.
    #[arg(long, default_value_t = 300)]
    samples: usize,
    /// Seed of the scenes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// fPC basis file (default: the embedded basis).
    #[arg(long)]
    basis: Option<PathBuf>,
}

/// What one method did in one scene.
#[derive(Debug, Clone)]
struct Outcome {
    planned: bool,
    summary: Option<OnlineSummary>,
    /// Planning time of a single plan (the DMP, or a plan made once).
    plan_time: Duration,
}

/// Runs `humotion bench-online`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let classes: Vec<MovingClass> = args
        .classes
        .iter()
        .map(|name| {
            MovingClass::from_name(name).ok_or_else(|| {
                Failure::input(format!(
                    "--classes: unknown class `{name}`; the classes are crossing, head-on, sweep, several"
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    if args.scenes == 0 || args.scenes > 100_000 {
        return Err(Failure::input(format!("--scenes must be 1 to 100000, got {}", args.scenes)));
    }
    let basis = match &args.basis {
        Some(path) => {
            let path = path.canonicalize().map_err(|e| Failure::io(path, e))?;
            format!("basis = {:?}\n", path.display().to_string())
        }
        None => String::new(),
    };
    let fpc_params = format!("{basis}clearance = {}\nsamples = {}\n", args.clearance, args.samples);
    let here = std::path::Path::new(".");
    let mut fpc = load_planner("fpc", &fpc_params, here).map_err(Failure::plugin)?;
    let mut dmp =
        load_planner("dmp", &format!("clearance = {}\n", args.clearance), here).map_err(Failure::plugin)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Failure::io(&args.out, e))?;
    let csv_path = args.out.join("scenes.csv");
    let mut csv = create(&csv_path)?;
    writeln!(
        csv,
        "class,scene,method,planned,collided,min_clearance_m,final_error_m,mean_jerk_m_s3,latency_p50_us,latency_p99_us,latency_max_us,deadline_misses,replanned,failed,plan_us"
    )
    .map_err(|e| Failure::io(&csv_path, e))?;
    let online = OnlineSettings {
        rate_hz: args.rate_hz,
        clearance_m: args.clearance,
        prediction: Prediction::ConstantVelocity,
        ..OnlineSettings::default()
    };
    let mut table = Vec::new();
    let began = Instant::now();
    for class in &classes {
        let scenes = generate_moving(*class, args.scenes, args.seed, args.clearance, args.rate_hz)
            .map_err(Failure::input)?;
        let mut rows: Vec<[Outcome; 4]> = Vec::with_capacity(scenes.len());
        let mut latencies = Latencies::default();
        for (index, scene) in scenes.iter().enumerate() {
            let replanned = online_run(&mut fpc, scene, online, &mut latencies);
            let once = online_run(
                &mut fpc,
                scene,
                OnlineSettings { final_hold_s: scene.duration, ..online },
                &mut Latencies::default(),
            );
            let exact = online_run(
                &mut fpc,
                scene,
                OnlineSettings { final_hold_s: scene.duration, prediction: Prediction::Exact, ..online },
                &mut Latencies::default(),
            );
            let reacting = dmp_run(&mut dmp, scene, online);
            let methods = [
                ("fpc-online", &replanned),
                ("fpc-once", &once),
                ("fpc-once-exact", &exact),
                ("dmp-online", &reacting),
            ];
            for (method, outcome) in methods {
                write_row(&mut csv, class.name(), index, method, outcome)
                    .map_err(|e| Failure::io(&csv_path, e))?;
            }
            rows.push([replanned, once, exact, reacting]);
        }
        latencies.all.sort();
        latencies.replanning.sort();
        table.push((*class, rows, latencies));
    }
    csv.commit().map_err(|e| Failure::io(&csv_path, e))?;
    let summary = summary_markdown(&table, args, began.elapsed());
    let md = args.out.join("summary.md");
    super::write_file(&md, summary.as_bytes())?;
    for line in summary.lines() {
        say!("{line}")?;
    }
    eprintln!("humotion: wrote {} and {}", csv_path.display(), md.display());
    Ok(())
}

/// Latencies of every cycle and of the cycles that replanned.
#[derive(Debug, Default)]
struct Latencies {
    all: Vec<Duration>,
    replanning: Vec<Duration>,
}

fn online_run(
    fpc: &mut PluginPlanner,
    scene: &PlanRequest,
    settings: OnlineSettings,
    latencies: &mut Latencies,
) -> Outcome {
    match humotion_online::run(fpc, scene, settings, Pace::AsFastAsPossible, |_, _| {}) {
        Ok(run) => {
            let plan_time = run.cycles.first().map_or(Duration::ZERO, |c| c.latency);
            // The first plan is made before the motion starts: not a control cycle.
            use humotion_online::CycleOutcome;
            for c in run.cycles.iter().skip(1).filter(|c| c.outcome != CycleOutcome::Held) {
                latencies.all.push(c.latency);
                if matches!(
                    c.outcome,
                    CycleOutcome::Replanned | CycleOutcome::Failed(_) | CycleOutcome::Rejected(_)
                ) {
                    latencies.replanning.push(c.latency);
                }
            }
            Outcome { planned: true, summary: Some(run.summary), plan_time }
        }
        Err(_) => Outcome { planned: false, summary: None, plan_time: Duration::ZERO },
    }
}

/// The DMP rollout with the balls' true motions: its coupling uses each ball where it is at
/// every integration step, and nothing of its future, which is what the DMP would do
/// online. Measured like the online runs.
fn dmp_run(dmp: &mut PluginPlanner, scene: &PlanRequest, settings: OnlineSettings) -> Outcome {
    let request = PlanRequest { rate_hz: settings.rate_hz, ..scene.clone() };
    let mut samples: Vec<Sample> = Vec::new();
    let began = Instant::now();
    if dmp.plan(&request, &mut samples).is_err() {
        return Outcome { planned: false, summary: None, plan_time: began.elapsed() };
    }
    let plan_time = began.elapsed();
    let summary = humotion_online::summarize(&request, settings, &samples, &[]);
    // One integration step per cycle: the rollout's time over its steps.
    let per_step = plan_time / (samples.len().max(2) - 1) as u32;
    Outcome { planned: true, summary: Some(OnlineSummary { latency: [per_step; 3], ..summary }), plan_time }
}

fn write_row(
    out: &mut impl Write,
    class: &str,
    index: usize,
    method: &str,
    o: &Outcome,
) -> std::io::Result<()> {
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    match &o.summary {
        Some(s) => writeln!(
            out,
            "{class},{index},{method},1,{},{},{},{},{:.3},{:.3},{:.3},{},{},{},{:.3}",
            u8::from(s.min_clearance_m < 0.0),
            s.min_clearance_m,
            s.final_error_m,
            s.mean_jerk_m_s3,
            us(s.latency[0]),
            us(s.latency[1]),
            us(s.latency[2]),
            s.deadline_misses,
            s.replanned,
            s.failed,
            us(o.plan_time)
        ),
        None => writeln!(out, "{class},{index},{method},0,,,,,,,,,,,"),
    }
}

fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

fn summary_markdown(
    table: &[(MovingClass, Vec<[Outcome; 4]>, Latencies)],
    args: &Args,
    took: Duration,
) -> String {
    let mut md = String::new();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    md.push_str(&format!(
        "Moving-obstacle benchmark: {} scenes per class, 3 s reaches, balls r = 0.08 m, clearance {} m, {} Hz, fPC with {} candidates (`humotion bench-online`, {:.1} s).\n\n",
        args.scenes, args.clearance, args.rate_hz, args.samples, took.as_secs_f64()
    ));
    md.push_str("| class | method | planned | diverged | collisions | collisions where solvable | inside the clearance | median final error (m) | median mean jerk (m/s³) | median peak acceleration (m/s²) | cycle latency p50 / p99 / max (µs) | deadline misses |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let names = ["fPC online", "fPC once", "fPC once, exact motions", "DMP online"];
    for (class, rows, latencies) in table {
        let solvable: Vec<bool> = rows
            .iter()
            .map(|r| r[2].summary.as_ref().is_some_and(|s| s.min_clearance_m >= args.clearance - 1e-9))
            .collect();
        for (m, name) in names.iter().enumerate() {
            let done: Vec<(&OnlineSummary, bool)> = rows
                .iter()
                .zip(&solvable)
                .filter_map(|(r, ok)| r[m].summary.as_ref().map(|s| (s, *ok)))
                .collect();
            let collided = done.iter().filter(|(s, _)| s.min_clearance_m < 0.0).count();
            let collided_solvable = done.iter().filter(|(s, ok)| *ok && s.min_clearance_m < 0.0).count();
            let inside = done.iter().filter(|(s, _)| s.min_clearance_m < args.clearance - 1e-9).count();
            let final_error = median(done.iter().map(|(s, _)| s.final_error_m).collect());
            let jerk = median(done.iter().map(|(s, _)| s.mean_jerk_m_s3).collect());
            let peak = median(done.iter().map(|(s, _)| s.peak_acceleration_m_s2).collect());
            let diverged = done.iter().filter(|(s, _)| s.diverged()).count();
            let latency = match m {
                0 => {
                    let quantiles = |values: &[Duration]| {
                        let q = |f: f64| {
                            values
                                .get(((values.len().max(1) - 1) as f64 * f).round() as usize)
                                .copied()
                                .unwrap_or_default()
                        };
                        format!(
                            "{:.1} / {:.1} / {:.1}",
                            us(q(0.5)),
                            us(q(0.99)),
                            us(values.last().copied().unwrap_or_default())
                        )
                    };
                    format!(
                        "all {} cycles: {}; the {} that replanned: {}",
                        latencies.all.len(),
                        quantiles(&latencies.all),
                        latencies.replanning.len(),
                        quantiles(&latencies.replanning)
                    )
                }
                3 => format!(
                    "{:.3} per step (rollout {:.0})",
                    median(done.iter().map(|(s, _)| us(s.latency[0])).collect()),
                    median(rows.iter().map(|r| us(r[3].plan_time)).collect())
                ),
                _ => format!(
                    "one plan: {:.1} median",
                    median(rows.iter().filter(|r| r[m].planned).map(|r| us(r[m].plan_time)).collect())
                ),
            };
            let misses: usize = done.iter().map(|(s, _)| s.deadline_misses).sum();
            md.push_str(&format!(
                "| {} | {name} | {}/{} | {diverged} | {collided} | {collided_solvable} of {} | {inside} | {final_error:.2e} | {jerk:.2} | {peak:.2} | {latency} | {} |\n",
                class.name(),
                done.len(),
                rows.len(),
                solvable.iter().filter(|s| **s).count(),
                if m == 0 { misses.to_string() } else { "—".into() }
            ));
        }
    }
    md
}
