//! `humotion replan CONFIG`: execute a task online, replanning around its moving obstacles
//! (the obstacles played back from the configuration, or read from an obstacle-state
//! service by `Tracker`).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use humotion_host::config::PlanConfig;
use humotion_online::{Adoption, CycleOutcome, OnlineSettings, Pace, Prediction};
use humotion_sdk::{MotionKnot, Obstacle, ObstacleMotion, PlanRequest, Planner, Sample};
use humotion_transport::obstacles::{ObstacleState, ObstacleSubscriber};
use humotion_transport::{TrajectoryInfo, TrajectoryPublisher, TrajectoryStatus};

use super::{EXIT_PLAN_FAILED, Failure, create, say};

/// Execute a task online: replan around its moving obstacles every cycle.
///
/// Every cycle (--rate-hz) checks the plan in force against the obstacles as now predicted
/// and, when it no longer keeps the planner's clearance, replans from the current reference
/// state (position, velocity, acceleration: the reference stays C²) to the goal at the
/// original arrival time. A plan that fails or does not pass the host's checks is not
/// adopted: the last valid plan stays. Prints a summary (cycles, latencies, deadline misses,
/// clearance from the obstacles where they truly were, final error, jerk); exits 1 when the
/// executed reference came within the clearance or missed the goal.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Plan configuration ([planner], [task], [[obstacles]] with `velocity` or `path`).
    config: PathBuf,
    /// Cycles per second.
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// What a cycle knows of the obstacles' future: `velocity` (where each is and how fast
    /// it moves now, held: what a tracker tells) or `exact` (the configuration's motions).
    #[arg(long, value_enum, default_value_t)]
    prediction: PredictionFlag,
    /// When a new plan replaces the one in force.
    #[arg(long, value_enum, default_value_t)]
    adoption: AdoptionFlag,
    /// No replanning in the last this many seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.05)]
    final_hold: f64,
    /// Pace the cycles on the wall clock (the default with --obstacles or --publish);
    /// otherwise they run back to back, each at its scene time, latencies measured.
    #[arg(long)]
    realtime: bool,
    /// Read the obstacles' states from this obstacle-state service (docs/wire-protocol.md)
    /// instead of playing the configuration's motions back; the motion starts with the
    /// first state received.
    #[arg(long, value_name = "SERVICE")]
    obstacles: Option<String>,
    /// With --obstacles: seconds to wait for the first state (default 5).
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
    /// With --obstacles: end with an error when no state has arrived for this long (the
    /// tracker stopped): the obstacles' prediction would be going stale.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.2)]
    stale_after: f64,
    /// Publish every adopted plan (dense samples from its start time, at the cycle rate) on
    /// this trajectory service.
    #[arg(long, value_name = "SERVICE")]
    publish: Option<String>,
    /// Write the executed (stitched) reference as CSV (the columns of `plan --out`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write every cycle as CSV: t, outcome, latency_us, message.
    #[arg(long, value_name = "FILE.csv")]
    cycles: Option<PathBuf>,
}

/// `--prediction`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PredictionFlag {
    /// Where each obstacle is and its velocity now, held from then on.
    #[default]
    Velocity,
    /// The configuration's motions (the future known).
    Exact,
}

impl PredictionFlag {
    /// As written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Velocity => "velocity",
            Self::Exact => "exact",
        }
    }
}

/// `--adoption`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum AdoptionFlag {
    /// Replan and switch when the plan in force no longer keeps the clearance.
    #[default]
    WhenInvalid,
    /// Replan and switch every cycle.
    EveryCycle,
}

/// Runs `humotion replan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let config = PlanConfig::load(&args.config)?;
    super::budget().check_plan(&config.request)?;
    let task = &config.request;
    let mut planner = super::planner(&config.planner)?;
    let name = planner.describe().name;
    let safety = config.planner.safety_for(&name)?;
    if args.obstacles.is_some() && args.prediction == PredictionFlag::Exact {
        return Err(Failure::input(
            "--prediction exact needs the configuration's motions; with --obstacles only the states a tracker sends are known",
        ));
    }
    let settings = OnlineSettings {
        rate_hz: args.rate_hz,
        clearance_m: safety.clearance_m,
        final_hold_s: args.final_hold,
        prediction: match args.prediction {
            PredictionFlag::Velocity => Prediction::ConstantVelocity,
            PredictionFlag::Exact => Prediction::Exact,
        },
        adoption: match args.adoption {
            AdoptionFlag::WhenInvalid => Adoption::WhenInvalid,
            AdoptionFlag::EveryCycle => Adoption::EveryCycle,
        },
    };
    let claims = planner.describe().capabilities;
    if !claims.moving_start && claims.moving_obstacles {
        return reacting(args, &config, &mut planner, settings);
    }
    let realtime = args.realtime || args.obstacles.is_some() || args.publish.is_some();
    let pace = if realtime { Pace::RealTime } else { Pace::AsFastAsPossible };
    let mut publisher =
        args.publish.as_deref().map(TrajectoryPublisher::open).transpose().map_err(Failure::transport)?;
    let mut publish_failure = None;
    let mut published = 0u64;
    let period = 1.0 / args.rate_hz;
    let mut on_cycle = |record: &humotion_online::CycleRecord, replanner: &humotion_online::Replanner| {
        let Some(publisher) = publisher.as_mut() else { return };
        if record.outcome != CycleOutcome::Replanned || publish_failure.is_some() {
            return;
        }
        let (start, samples) = replanner.plan_samples();
        let info = TrajectoryInfo {
            planner: replanner.planner_name(),
            dof_count: task.dof_count,
            sample_period: period,
            status: TrajectoryStatus::Planned,
        };
        let service = publisher.service().to_owned();
        let mut loan = publisher.loan();
        let written = match humotion_sdk::SampleBuffer::allocate(&mut loan, samples.len()) {
            Ok(buffer) => {
                // On the motion's clock: the plan's samples from its start time.
                for (out, s) in buffer.iter_mut().zip(samples) {
                    *out = Sample { t: s.t + start, ..*s };
                }
                Ok(())
            }
            Err(e) => Err(loan
                .take_error()
                .unwrap_or(humotion_transport::TransportError::Invalid { service, message: e.to_string() })),
        };
        let sent = written.and_then(|()| loan.seal(&info)).and_then(|sealed| sealed.send());
        match sent {
            Ok(_) => published += 1,
            Err(e) => publish_failure = Some(e),
        }
    };
    let (online, truth, observed_from) = match &args.obstacles {
        None => {
            let online = humotion_online::run(&mut planner, task, settings, pace, &mut on_cycle)
                .map_err(|e| online_failure(&config.source.file, e))?;
            (online, None, None)
        }
        Some(service) => {
            if !(args.stale_after.is_finite() && args.stale_after > 0.0) {
                return Err(Failure::input(format!(
                    "--stale-after must be a positive number of seconds, got {}",
                    args.stale_after
                )));
            }
            let mut tracker = Tracker::open(service, &task.obstacles, super::timeout_flag(args.timeout)?)?;
            tracker.stale_after = args.stale_after;
            let mut observe = |t: f64, obstacles: &mut Vec<Obstacle>, motions: &mut Vec<ObstacleMotion>| {
                tracker.observe(t, obstacles, motions)
            };
            let online =
                humotion_online::run_with(&mut planner, task, settings, pace, &mut observe, &mut on_cycle)
                    .map_err(|e| online_failure(&config.source.file, e))?;
            let truth = tracker.truth(task, online.executed.last().map_or(task.duration, |s| s.t));
            (online, Some((truth, tracker.stalest)), Some(service.clone()))
        }
    };
    if let Some(e) = publish_failure {
        return Err(Failure::transport(e));
    }
    let mut summary = online.summary.clone();
    if let Some((truth, _)) = &truth {
        // Measured against the obstacles where the tracker said they were.
        let late = summary.late_cycles;
        summary = humotion_online::summarize(truth, settings, &online.executed, &online.cycles);
        summary.late_cycles = late;
    }
    if let Some(path) = &args.out {
        let mut file = create(path)?;
        humotion_host::output::write_trajectory(&mut file, &online.executed, task.dof_count)
            .and_then(|()| file.commit())
            .map_err(|e| Failure::io(path, e))?;
        eprintln!(
            "humotion: wrote the executed reference ({} samples) to {}",
            online.executed.len(),
            path.display()
        );
    }
    if let Some(path) = &args.cycles {
        write_cycles(path, &online.cycles)?;
    }
    let clear = summary.min_clearance_m >= safety.clearance_m - 1e-9;
    // A planner that does not claim an exact goal is told its final error, not failed on it.
    let arrived = !claims.exact_goal || summary.final_error_m <= 1e-6;
    let diverged = summary.diverged();
    let status = match (diverged, clear, arrived) {
        (true, _, _) => "diverged",
        (false, false, _) => "unsafe",
        (false, true, false) => "missed the goal",
        (false, true, true) => "ok",
    };
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    say!("status:        {status}")?;
    say!("planner:       {name} (clearance {} m)", safety.clearance_m)?;
    match &observed_from {
        Some(service) => say!(
            "obstacles:     from `{service}` (the configuration's velocity/path are not used); stalest state {:.1} ms",
            truth.as_ref().map_or(0.0, |t| t.1 * 1e3)
        )?,
        None => say!(
            "obstacles:     the configuration's motions, {}",
            match args.prediction {
                PredictionFlag::Velocity =>
                    "known to each cycle by where they are and how fast they move then",
                PredictionFlag::Exact => "known to each cycle exactly",
            }
        )?,
    }
    say!(
        "cycles:        {} at {} Hz ({}): {} replanned, {} kept valid, {} failed, {} refused, {} in the final hold",
        summary.cycles,
        args.rate_hz,
        if realtime { "real time" } else { "back to back" },
        summary.replanned,
        summary.valid,
        summary.failed,
        summary.rejected,
        summary.held
    )?;
    if let Some((t, why)) = &summary.first_refusal {
        say!("first refusal: at {t:.3} s: {why}")?;
    }
    say!(
        "latency:       p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; {} over the {:.0} µs period{}",
        us(summary.latency[0]),
        us(summary.latency[1]),
        us(summary.latency[2]),
        summary.deadline_misses,
        period * 1e6,
        if realtime { format!(", {} cycles ended late", summary.late_cycles) } else { String::new() }
    )?;
    say_measures(&summary, claims.exact_goal)?;
    if publisher.is_some() {
        say!("published:     {published} plans on `{}`", args.publish.as_deref().unwrap_or_default())?;
    }
    let problem = if diverged {
        format!(
            "reaches {:.3e} m/s and {:.3e} m/s²: it diverged (switching every cycle compounds for the fPC family; see --adoption)",
            summary.peak_speed_m_s, summary.peak_acceleration_m_s2
        )
    } else if !clear {
        format!(
            "comes within {:.4} m of an obstacle, inside the clearance of {} m",
            summary.min_clearance_m, safety.clearance_m
        )
    } else if !arrived {
        format!("ends {:.3e} m from the goal", summary.final_error_m)
    } else {
        return Ok(());
    };
    Err(Failure {
        status: EXIT_PLAN_FAILED,
        message: format!("{}: the executed reference {problem}", args.config.display()),
    })
}

/// `humotion replan` with a planner that reacts to moving obstacles but cannot be replanned
/// from a moving start (the DMP): its online mode is its coupling, which sees each obstacle
/// where it is, with the relative velocity, at every integration step and nothing of its
/// future. On a scene played back that is one rollout with the true motions.
fn reacting(
    args: &Args,
    config: &PlanConfig,
    planner: &mut humotion_host::plugin::PluginPlanner,
    settings: OnlineSettings,
) -> Result<(), Failure> {
    let name = planner.describe().name;
    for (given, flag) in [
        (args.obstacles.is_some(), "--obstacles"),
        (args.publish.is_some(), "--publish"),
        (args.cycles.is_some(), "--cycles"),
    ] {
        if given {
            return Err(Failure::input(format!(
                "{flag}: planner `{name}` is not replanned (it does not accept a moving start): it reacts through its coupling in one rollout of the scene played back, which has no cycles to stream or record; stepping it on a live obstacle service is not supported"
            )));
        }
    }
    let task = PlanRequest { rate_hz: settings.rate_hz, ..config.request.clone() };
    let mut samples: Vec<Sample> = Vec::new();
    let began = Instant::now();
    planner.plan(&task, &mut samples).map_err(|e| Failure::from_plan(&e, &config.source, "task"))?;
    let rollout = began.elapsed();
    let summary = humotion_online::summarize(&task, settings, &samples, &[]);
    if let Some(path) = &args.out {
        let mut file = create(path)?;
        humotion_host::output::write_trajectory(&mut file, &samples, task.dof_count)
            .and_then(|()| file.commit())
            .map_err(|e| Failure::io(path, e))?;
        eprintln!("humotion: wrote the executed reference ({} samples) to {}", samples.len(), path.display());
    }
    let clear = summary.min_clearance_m >= settings.clearance_m - 1e-9;
    let status = if summary.diverged() {
        "diverged"
    } else if clear {
        "ok"
    } else {
        "unsafe"
    };
    say!("status:        {status}")?;
    say!("planner:       {name} (clearance {} m)", settings.clearance_m)?;
    say!(
        "mode:          reacting, not replanned: its coupling sees each obstacle where it is, with the relative velocity, at every step (the configuration's motions)"
    )?;
    say!(
        "rollout:       {} steps at {} Hz in {:.1} µs ({:.3} µs a step)",
        samples.len().saturating_sub(1),
        settings.rate_hz,
        rollout.as_secs_f64() * 1e6,
        rollout.as_secs_f64() * 1e6 / samples.len().saturating_sub(1).max(1) as f64
    )?;
    say_measures(&summary, planner.describe().capabilities.exact_goal)?;
    if status == "ok" {
        return Ok(());
    }
    Err(Failure {
        status: EXIT_PLAN_FAILED,
        message: format!(
            "{}: the executed reference {}",
            args.config.display(),
            if clear {
                format!("reaches {:.3e} m/s² and diverged", summary.peak_acceleration_m_s2)
            } else {
                format!(
                    "comes within {:.4} m of an obstacle, inside the clearance of {} m",
                    summary.min_clearance_m, settings.clearance_m
                )
            }
        ),
    })
}

/// The measures of an executed reference, as both modes print them.
pub(super) fn say_measures(
    summary: &humotion_online::OnlineSummary,
    exact_goal: bool,
) -> Result<(), Failure> {
    match summary.closest {
        Some((i, t)) => say!(
            "min clearance: {:.4} m from obstacles[{i}] at {t:.3} s (where it was then; negative is inside it)",
            summary.min_clearance_m
        )?,
        None => say!("min clearance: no obstacles")?,
    }
    let note = if exact_goal { "" } else { " (it does not claim an exact goal)" };
    say!("final error:   {:.3e} m{note}", summary.final_error_m)?;
    say!(
        "peaks:         speed {:.4} m/s, acceleration {:.4} m/s²",
        summary.peak_speed_m_s,
        summary.peak_acceleration_m_s2
    )?;
    say!("mean jerk:     {:.4} m/s³", summary.mean_jerk_m_s3)
}

/// Why online replanning could not start, for the configuration file `file`.
pub(super) fn online_failure(file: &std::path::Path, error: humotion_online::OnlineError) -> Failure {
    use humotion_online::OnlineError;
    let file = file.display();
    match error {
        OnlineError::FirstPlan(m) => {
            Failure { status: EXIT_PLAN_FAILED, message: format!("{file}: the first plan failed: {m}") }
        }
        OnlineError::Settings(..) => Failure::input(error),
        // A planner that cannot be replanned is the configuration's choice.
        OnlineError::Planner(m) => Failure::input(format!("{file}: {m}")),
        OnlineError::Task(e) => Failure::input(format!("{file}: {e}")),
        OnlineError::Observer(m) => Failure::plugin(format!("{file}: obstacles: {m}")),
        other => Failure::plugin(format!("{file}: {other}")),
    }
}

pub(super) fn write_cycles(
    path: &std::path::Path,
    cycles: &[humotion_online::CycleRecord],
) -> Result<(), Failure> {
    let mut file = create(path)?;
    let written = (|| -> std::io::Result<()> {
        let mut csv = csv::Writer::from_writer(&mut file);
        csv.write_record(["t", "outcome", "latency_us", "message"])?;
        for c in cycles {
            let (outcome, message) = match &c.outcome {
                CycleOutcome::Replanned => ("replanned", String::new()),
                CycleOutcome::Valid => ("valid", String::new()),
                CycleOutcome::Held => ("held", String::new()),
                CycleOutcome::Failed(e) => ("failed", e.to_string()),
                CycleOutcome::Rejected(why) => ("refused", why.clone()),
            };
            csv.write_record([
                format!("{}", c.time),
                outcome.to_owned(),
                format!("{:.3}", c.latency.as_secs_f64() * 1e6),
                message,
            ])?;
        }
        csv.flush()
    })();
    written.and_then(|()| file.commit()).map_err(|e| Failure::io(path, e))?;
    eprintln!("humotion: wrote {} cycles to {}", cycles.len(), path.display());
    Ok(())
}

/// The obstacles as an obstacle-state service tells them: the latest state, extrapolated
/// at its velocity to each cycle's time, and what was seen (for the measures).
struct Tracker {
    subscriber: ObstacleSubscriber,
    written: Vec<Obstacle>,
    /// The latest state and the cycle time it arrived by.
    latest: (f64, Vec<ObstacleState>),
    /// Each cycle's time and the offsets the cycle used.
    seen: Vec<(f64, Vec<[f64; 3]>)>,
    /// The largest age of the state a cycle used (s).
    stalest: f64,
    /// The age (s) past which a state is refused.
    stale_after: f64,
}

impl Tracker {
    fn open(service: &str, written: &[Obstacle], timeout: Option<Duration>) -> Result<Self, Failure> {
        let mut subscriber = ObstacleSubscriber::open(service).map_err(Failure::transport)?;
        let timeout = timeout.unwrap_or(Duration::from_secs(5));
        eprintln!("humotion: waiting for obstacle states on `{service}`");
        let began = Instant::now();
        let first = subscriber.wait(timeout).map_err(Failure::transport)?.ok_or_else(|| {
            Failure::timeout(format!(
                "no obstacle state arrived on `{service}` within {:.1} s",
                began.elapsed().as_secs_f64()
            ))
        })?;
        if first.states.len() != written.len() {
            return Err(Failure::input(format!(
                "`{service}` carries {} obstacle states; the configuration has {} [[obstacles]]",
                first.states.len(),
                written.len()
            )));
        }
        Ok(Self {
            subscriber,
            written: written.to_vec(),
            latest: (0.0, first.states),
            seen: Vec::new(),
            stalest: 0.0,
            stale_after: f64::INFINITY,
        })
    }

    fn observe(
        &mut self,
        t: f64,
        obstacles: &mut Vec<Obstacle>,
        motions: &mut Vec<ObstacleMotion>,
    ) -> Result<(), String> {
        if let Some(states) = self.subscriber.latest().map_err(|e| e.to_string())? {
            if states.states.len() != self.written.len() {
                return Err(format!(
                    "a state of {} obstacles arrived; the configuration has {}",
                    states.states.len(),
                    self.written.len()
                ));
            }
            self.latest = (t, states.states);
        }
        let (since, states) = &self.latest;
        self.stalest = self.stalest.max(t - since);
        if t - since > self.stale_after {
            return Err(format!(
                "no state from `{}` for {:.3} s at t = {t:.3} s (--stale-after {} s): its publisher stopped or fell behind",
                self.subscriber.service(),
                t - since,
                self.stale_after
            ));
        }
        obstacles.clear();
        motions.clear();
        let mut offsets = Vec::with_capacity(states.len());
        for (obstacle, state) in self.written.iter().zip(states) {
            let offset: [f64; 3] = std::array::from_fn(|d| state.offset[d] + state.velocity[d] * (t - since));
            obstacles.push(obstacle.translated(offset));
            motions.push(if state.velocity == [0.0; 3] {
                ObstacleMotion::Fixed
            } else {
                ObstacleMotion::Velocity(state.velocity)
            });
            offsets.push(offset);
        }
        if motions.iter().all(ObstacleMotion::is_fixed) {
            motions.clear();
        }
        self.seen.push((t, offsets));
        Ok(())
    }

    /// The task with its obstacles moving as the cycles saw them (linear between cycles,
    /// held after the last until `end`).
    fn truth(&self, task: &humotion_sdk::PlanRequest, end: f64) -> humotion_sdk::PlanRequest {
        let mut truth = task.clone();
        truth.obstacle_motions = (0..task.obstacles.len())
            .map(|i| {
                let mut knots: Vec<MotionKnot> = self
                    .seen
                    .iter()
                    .map(|(t, offsets)| MotionKnot { time: *t, offset: offsets[i] })
                    .collect();
                if knots.last().is_some_and(|k| k.time < end)
                    && let Some(last) = knots.last().copied()
                {
                    knots.push(MotionKnot { time: end, offset: last.offset });
                }
                ObstacleMotion::Path(knots)
            })
            .collect();
        truth
    }
}
