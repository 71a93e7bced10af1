//! `humotion sim CONFIG`: plan, then drive the simulated arm along the plan with a
//! controller plugin; with `--subscribe`, execute every trajectory published on a service
//! and publish the arm state back ([`super::sim_serve`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use humotion_host::config::SimConfig;
use humotion_host::output::{ArmCsv, sim_summary_toml};
use humotion_host::plan_once;
use humotion_host::plugin::PluginController;
use humotion_host::verify::Verdict;
use humotion_sdk::{ControllerSetup, PlanRequest, Planner};
use humotion_sim::{SimSummary, Simulator};

use super::{Failure, say};

/// Simulate the arm executing a plan under a controller plugin.
///
/// Plans with the configured planner, finds the arm's initial posture by inverse
/// kinematics, and integrates the arm's dynamics at [arm] rate_hz (default 1 kHz) under the
/// [controller] plugin. Prints the summary; with --out writes DIR/arm.csv (time, joint
/// positions, velocities and torques, hand and reference pose, link-obstacle distances)
/// and DIR/summary.toml. With --subscribe, runs as a long-lived process instead: executes
/// every trajectory published on SERVICE and publishes the arm state on
/// SERVICE/arm_state (or --state-service).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulation configuration ([planner], [task], [[obstacles]], [controller], [arm]).
    pub(super) config: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Execute trajectories from this iceoryx2 service instead of planning.
    #[arg(long, value_name = "SERVICE")]
    pub(super) subscribe: Option<String>,
    /// With --subscribe: publish the arm state here (default SERVICE/arm_state).
    #[arg(long, value_name = "SERVICE", requires = "subscribe")]
    pub(super) state_service: Option<String>,
    /// With --subscribe: stop after this many trajectories.
    #[arg(long, requires = "subscribe")]
    pub(super) count: Option<u64>,
    /// With --subscribe: give up when nothing arrives for this long (s); exit status 4.
    #[arg(long, value_name = "SECONDS", requires = "subscribe")]
    pub(super) timeout: Option<f64>,
    /// Record the run as ROS 2 messages in this MCAP file (Foxglove, ros2 bag): the planned
    /// trajectory and obstacles, and at every step the joint states, every link's pose (tf)
    /// and the hand's pose.
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "subscribe")]
    pub(super) mcap: Option<PathBuf>,
    /// Draw the run to this SVG file: the hand against its reference from above, the side
    /// and the front, the joints within their limits, each link's clearance and the hand's
    /// tracking error.
    #[arg(long, value_name = "FILE.svg", conflicts_with = "subscribe")]
    pub(super) plot: Option<PathBuf>,
    /// Replan online while the arm moves (`humotion replan`'s replanner at the control
    /// rate): every period the plan in force is checked against the obstacles where they
    /// are, and replaced from the reference state when it no longer keeps the clearance; the
    /// controller follows the replanned reference. The replanner plans for the hand; the
    /// controller keeps the links clear of the obstacles where they are.
    #[arg(long, conflicts_with = "subscribe")]
    pub(super) replan: bool,
    /// With --replan: what each cycle knows of the obstacles' future, `velocity` (default:
    /// where each is and how fast it moves now) or `exact` (the configuration's motions).
    #[arg(long, value_enum, value_name = "KIND", requires = "replan")]
    pub(super) prediction: Option<super::replan::PredictionFlag>,
}

/// Runs `humotion sim`.
pub fn run(args: &Args) -> Result<(), Failure> {
    match &args.subscribe {
        Some(service) => super::sim_serve::run(args, service),
        None => {
            if let Some(path) = &args.plot {
                humotion_plot::require_svg(path).map_err(Failure::input)?;
            }
            if args.replan {
                return super::sim_online::simulate(args);
            }
            simulate(&args.config, args.out.as_deref(), args.plot.as_deref(), args.mcap.as_deref())
        }
    }
}

pub(super) fn controller_for(config: &SimConfig) -> Result<PluginController, Failure> {
    let spec = &config.arm.spec;
    let setup = ControllerSetup {
        params_toml: "",
        base_dir: "",
        urdf: &spec.urdf,
        base_link: &spec.base_link,
        tip_link: &spec.tip_link,
        rest_posture: &spec.rest_posture,
        obstacles: &config.obstacles,
    };
    super::controller(&config.controller, &setup)
}

/// The column names of `arm.csv` for this simulator and scene.
pub(super) fn arm_columns(sim: &Simulator, obstacles: usize) -> Vec<String> {
    let joints: Vec<&str> = sim.chain().joints().iter().map(|j| j.name.as_str()).collect();
    let capsules: Vec<&str> = sim.capsule_names().collect();
    humotion_host::output::arm_columns(joints.iter().copied(), capsules.iter().copied(), obstacles)
}

/// Writes DIR/arm.csv (the rows collected in memory, so a failed run leaves no half-written
/// file) and DIR/summary.toml.
pub(super) fn write_outputs(dir: &Path, arm_csv: &[u8], summary: &str) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::io(dir, e))?;
    super::write_file(&dir.join("arm.csv"), arm_csv)?;
    super::write_file(&dir.join("summary.toml"), summary.as_bytes())
}

pub(super) fn simulator(config: &SimConfig) -> Result<Simulator, Failure> {
    Simulator::new(config.arm.spec.clone(), config.arm.settings).map_err(|e| {
        let message = match e {
            humotion_sim::SimError::Arm(message) => message,
            other => other.to_string(),
        };
        Failure::input(config.source.error("arm", message))
    })
}

/// The one-line summary of a simulation.
pub(super) fn summary_line(summary: &SimSummary) -> String {
    format!(
        "final hand error {:.3e} m / {:.3e} rad, tracking RMS {:.3e} m, mean jerk {:.4} m/s³ (hand) {:.4} rad/s³ (joints), min link clearance {:.4} m{}",
        summary.final_position_error,
        summary.final_orientation_error,
        summary.tracking_rms_position,
        summary.mean_jerk_translation,
        summary.mean_jerk_joints,
        summary.min_clearance,
        match &summary.first_collision {
            Some((t, link, o)) => format!(", COLLISION of {link} with obstacle {o} at t = {t:.3} s"),
            None => String::new(),
        }
    )
}

/// `humotion sim CONFIG [--out DIR] [--plot FILE.svg] [--mcap FILE.mcap]`.
fn simulate(
    path: &Path,
    out: Option<&Path>,
    plot: Option<&Path>,
    mcap: Option<&Path>,
) -> Result<(), Failure> {
    let config = SimConfig::load(path)?;
    let (planner_section, request) = planned_task(&config)?;
    let mut sim = simulator(&config)?;
    let mut controller = controller_for(&config)?;
    let mut planner = super::planner(planner_section)?;
    let safety = planner_section.safety_for(&planner.describe().name)?;
    // Without obstacles or capsules there is nothing for the arm to clear.
    let plans_for_arm = config.arm.plan_for_arm
        && planner.capabilities().arm
        && !config.obstacles.is_empty()
        && !config.arm.spec.capsules.is_empty();
    let arm_request;
    let request = if plans_for_arm {
        arm_request = with_arm(&mut sim, &config, request)
            .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
        &arm_request
    } else {
        if config.arm.plan_for_arm && !config.obstacles.is_empty() {
            eprintln!(
                "humotion: planner `{}` keeps the hand clear, not the arm's links (it does not claim `arm`)",
                planner.describe().name
            );
        }
        request
    };
    let outcome = plan_once(&mut planner, request, safety)
        .map_err(|(e, _)| Failure::from_plan(&e, &config.source, "task"))?;
    // The arm along the plan as the planner checked it, for the controller to follow.
    let rollout_clearance = match &request.arm {
        Some(arm) if config.arm.follow_planned_postures => {
            let planned =
                planned_postures(&config, arm, &outcome.samples, request.dof_count).map_err(|e| {
                    Failure::input(format!("{}: arm rollout along the plan: {e}", path.display()))
                })?;
            sim.follow_postures(Some(planned.track)).map_err(|e| {
                Failure::input(format!("{}: arm rollout along the plan: {e}", path.display()))
            })?;
            Some((planned.clearance, planned.smoothed))
        }
        _ => None,
    };
    let mut reference = humotion_sim::Trajectory::new(&outcome.samples, request.dof_count)
        .map_err(|e| Failure::plugin(format!("{}: the plan: {e}", path.display())))?;
    let outputs = Outputs { out, plot, mcap };
    let run = execute(&mut sim, &mut controller, &mut reference, &config, request.dof_count, outputs)?;
    let mut problems =
        humotion_host::verify::arm_problems(&run.summary, request.dof_count, &config.arm.checks);
    if let Verdict::Unsafe(violation) = outcome.verdict {
        problems.insert(0, format!("the planned reference is unsafe: {violation}"));
    }
    let mut extra = vec![
        ("planning_time_us", toml::Value::Float(outcome.planning_time.as_secs_f64() * 1e6)),
        ("planned_for_arm", toml::Value::Boolean(plans_for_arm)),
        ("followed_planned_postures", toml::Value::Boolean(rollout_clearance.is_some())),
        // The plan's own distance from the goal at the final time (the paper's planner
        // error); `final_position_error_m` is the arm's distance from the plan.
        ("plan_final_error_m", toml::Value::Float(outcome.metrics.final_error_m)),
        ("hand_clearance_m", toml::Value::Float(outcome.metrics.min_clearance_m)),
    ];
    if let Some((clearance, smoothed)) = rollout_clearance {
        // The smallest link clearance along the postures the controller followed (m), and
        // whether they were smoothed.
        extra.push(("planned_link_clearance_m", toml::Value::Float(clearance)));
        extra.push(("planned_postures_smoothed", toml::Value::Boolean(smoothed)));
    }
    let link_clearance = if plans_for_arm { config.arm.link_clearance } else { 0.0 };
    let report = Report {
        path,
        planner: planner.describe().name,
        clearance: safety.clearance_m,
        link_clearance,
        reference: &outcome.samples,
        dof_count: request.dof_count,
    };
    report.finish(&sim, &config, run, problems, extra, outputs)
}

/// The `[planner]` and `[task]` of a configuration that plans before it simulates, within
/// the budget.
pub(super) fn planned_task(
    config: &SimConfig,
) -> Result<(&humotion_host::config::PluginSection, &PlanRequest), Failure> {
    let (Some(planner_section), Some(request)) = (&config.planner, &config.request) else {
        return Err(Failure::input(format!(
            "{}: `humotion sim` without --subscribe plans first: it needs [planner] and [task]",
            config.source.file.display()
        )));
    };
    super::budget().check_plan(request)?;
    // Each step keeps its arm.csv row (tens of numbers as text) and velocity histories.
    let steps = (request.duration + config.arm.settle) * config.arm.settings.rate_hz;
    super::budget().check(format_args!("a simulation of {steps:.0} steps"), steps * 2048.0)?;
    Ok((planner_section, request))
}

/// Where a run's results go (`--out`, `--plot`, `--mcap`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Outputs<'a> {
    pub out: Option<&'a Path>,
    pub plot: Option<&'a Path>,
    pub mcap: Option<&'a Path>,
}

/// A simulated run and what was recorded of it for the outputs.
pub(super) struct Executed {
    pub summary: SimSummary,
    arm_csv: Vec<u8>,
    trace: Option<RunTrace>,
    steps: Vec<humotion_host::output::mcap::ArmStep>,
    elapsed: std::time::Duration,
}

/// Runs the arm along `reference` among the configuration's obstacles (moving as it says),
/// recording what `outputs` ask for.
pub(super) fn execute(
    sim: &mut Simulator,
    controller: &mut PluginController,
    reference: &mut dyn humotion_sim::Reference,
    config: &SimConfig,
    dof_count: usize,
    outputs: Outputs<'_>,
) -> Result<Executed, Failure> {
    let steps = (reference.duration() + config.arm.settle) * config.arm.settings.rate_hz;
    let mut arm_csv = ArmCsv::new(Vec::with_capacity(1 << 20), &arm_columns(sim, config.obstacles.len()))
        .map_err(|e| Failure::plugin(format!("arm.csv: {e}")))?;
    let mut written = Ok(());
    let mut trace = outputs.plot.map(|_| RunTrace::new(sim, config.obstacles.len(), steps));
    // The steps for --mcap: time, q, q̇, τ and the hand's pose, recorded after the run.
    let mut recorded_steps: Vec<humotion_host::output::mcap::ArmStep> = Vec::new();
    let scene = humotion_sim::Scene { obstacles: &config.obstacles, motions: &config.motions };
    let started = Instant::now();
    let summary = sim
        .run_following(controller, reference, dof_count, scene, config.arm.settle, |row| {
            if written.is_ok() {
                written = arm_csv.row(row);
            }
            if let Some(trace) = trace.as_mut() {
                trace.record(row);
            }
            if outputs.mcap.is_some() {
                recorded_steps.push(humotion_host::output::mcap::ArmStep::of(row));
            }
        })
        .map_err(|e| Failure::input(format!("{}: simulation: {e}", config.source.file.display())))?;
    let elapsed = started.elapsed();
    let arm_csv =
        written.and_then(|()| arm_csv.finish()).map_err(|e| Failure::plugin(format!("arm.csv: {e}")))?;
    Ok(Executed { summary, arm_csv, trace, steps: recorded_steps, elapsed })
}

/// What the outputs and the printed summary say of a run besides its measures.
pub(super) struct Report<'a> {
    pub path: &'a Path,
    pub planner: String,
    /// The hand's clearance (m) and the links' (m; 0 when the plan was not made for the arm).
    pub clearance: f64,
    pub link_clearance: f64,
    /// The reference the arm followed (the plan, or the executed replanned reference).
    pub reference: &'a [humotion_sdk::Sample],
    pub dof_count: usize,
}

impl Report<'_> {
    /// Writes the outputs, prints the summary and the status, and fails on any problem.
    pub(super) fn finish(
        &self,
        sim: &Simulator,
        config: &SimConfig,
        run: Executed,
        problems: Vec<String>,
        extra: Vec<(&str, toml::Value)>,
        outputs: Outputs<'_>,
    ) -> Result<(), Failure> {
        let path = self.path;
        let summary = &run.summary;
        let mut fields = vec![
            ("status", toml::Value::String(if problems.is_empty() { "ok" } else { "failed" }.into())),
            ("problems", toml::Value::Array(problems.iter().cloned().map(toml::Value::String).collect())),
            ("planner", toml::Value::String(self.planner.clone())),
            ("controller", toml::Value::String(config.controller.plugin.clone())),
        ];
        fields.extend(extra);
        fields.push(("simulation_time_ms", toml::Value::Float(run.elapsed.as_secs_f64() * 1e3)));
        fields.push(("rate_hz", toml::Value::Float(config.arm.settings.rate_hz)));
        if let Some(dir) = outputs.out {
            write_outputs(dir, &run.arm_csv, &sim_summary_toml(summary, &fields))?;
            eprintln!(
                "humotion: simulated {} steps in {:.1} ms; wrote {} and {}",
                summary.steps,
                run.elapsed.as_secs_f64() * 1e3,
                dir.join("arm.csv").display(),
                dir.join("summary.toml").display()
            );
        }
        if let (Some(file), Some(trace)) = (outputs.plot, &run.trace) {
            let title = format!(
                "{} with {}: {} ({})",
                self.planner,
                config.controller.plugin,
                path.display(),
                if problems.is_empty() { "ok" } else { "failed" }
            );
            let svg = trace
                .figure(
                    sim,
                    (&config.obstacles, &config.motions),
                    &title,
                    self.clearance,
                    self.link_clearance,
                )
                .map_err(|e| Failure::input(format!("{}: {e}", file.display())))?;
            super::write_file(file, svg.as_bytes())?;
            eprintln!("humotion: drew the run to {}", file.display());
        }
        if let Some(file) = outputs.mcap {
            record_run(file, sim, config, self.reference, self.dof_count, &run.steps)?;
        }
        say!("{}", summary_line(summary))?;
        status_line(&problems)?;
        if problems.is_empty() {
            Ok(())
        } else {
            Err(Failure {
                status: super::EXIT_PLAN_FAILED,
                message: format!(
                    "{}: the simulated arm did not do what was asked ({} problem{})",
                    path.display(),
                    problems.len(),
                    if problems.len() == 1 { "" } else { "s" }
                ),
            })
        }
    }
}

/// `request` with the simulated arm attached ([`humotion_sdk::PlanRequest::arm`]): its
/// model, capsules and the start posture the simulation will begin in.
fn with_arm(sim: &mut Simulator, config: &SimConfig, request: &PlanRequest) -> Result<PlanRequest, String> {
    let start = humotion_sdk::Sample {
        position: request.start.position,
        velocity: request.start.velocity,
        acceleration: request.start.acceleration,
        t: 0.0,
    };
    let start_posture = sim.initial_posture(&start, request.dof_count).map_err(|e| format!("arm: {e}"))?;
    let arm = config.arm.spec.describe(start_posture, config.arm.link_clearance);
    Ok(PlanRequest { arm: Some(std::sync::Arc::new(arm)), ..request.clone() })
}

/// Rollout postures on each side averaged into each posture handed to the controller.
const POSTURE_SMOOTHING: usize = 5;

/// The host's own kinematic rollout of `arm` along `samples` at the planners' rollout rate
/// ([`humotion_sim::rollout::ROLLOUT_RATE_HZ`], the fPC planner's default
/// `arm_check_rate_hz`): its postures, smoothed where that keeps the link clearance.
fn planned_postures(
    config: &SimConfig,
    arm: &humotion_sdk::ArmDescription,
    samples: &[humotion_sdk::Sample],
    dofs: usize,
) -> Result<PlannedPostures, String> {
    use humotion_sim::rollout::{ArmRollout, PostureTrack, ROLLOUT_RATE_HZ, RolloutSettings};
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err("the plan has no samples".into());
    };
    let mut rollout =
        ArmRollout::new(&config.arm.spec, RolloutSettings::default()).map_err(|e| e.to_string())?;
    let held = rollout.hand_rotation(&arm.start_posture).map_err(|e| e.to_string())?;
    let obstacles = humotion_geometry::ObstacleSet::new(&config.obstacles)?;
    // Each obstacle where it is at each pose (the plan's clock starts with the motion).
    rollout.set_motions(&config.motions);
    let step = 1.0 / ROLLOUT_RATE_HZ;
    let count = ((last.t - first.t) / step).ceil() as usize + 1;
    let poses = (0..count).map(|i| {
        let t = (first.t + i as f64 * step).min(last.t);
        let s = humotion_sim::reference_at(samples, dofs, t);
        let p = [s.position[0], s.position[1], s.position[2]];
        let mut pose = humotion_model::pose_from_rpy(p, [s.position[3], s.position[4], s.position[5]]);
        if dofs == 3 {
            pose.rotation = held;
        }
        (t, pose)
    });
    let mut track = PostureTrack::new(arm.start_posture.len());
    let raw = rollout
        .run_recording(&arm.start_posture, &obstacles, poses, f64::NEG_INFINITY, Some(&mut track))
        .map_err(|e| e.to_string())?
        .min_clearance;
    // Averaged over ±0.1 s: the corners of the rollout (a joint meeting its limit, a link
    // entering an obstacle's reach) otherwise reach the arm as jerk. On the daily-living
    // scenes this takes the median joint jerk from 30.0 to 25.0 rad/s³ and the hand's
    // angular jerk back to what it was without posture references. Averaging can cut a
    // corner towards an obstacle (3 of 200 elbow-side scenes came within 3–5 mm): the
    // smoothed postures are kept only where they keep the clearance the plan was made for
    // (or, when the rollout itself kept less, as much as it did).
    let smoothed = track.smoothed(POSTURE_SMOOTHING);
    let clearance = rollout.track_clearance(&smoothed, &obstacles).map_err(|e| e.to_string())?.min_clearance;
    Ok(if clearance >= raw.min(arm.link_clearance) {
        PlannedPostures { track: smoothed, clearance, smoothed: true }
    } else {
        PlannedPostures { track, clearance: raw, smoothed: false }
    })
}

/// The postures the controller follows, with the smallest link clearance along them (m)
/// and whether they are the smoothed ones.
struct PlannedPostures {
    track: humotion_sim::rollout::PostureTrack,
    clearance: f64,
    smoothed: bool,
}

/// `status: ok`, or `status: FAILED` and one line per problem.
pub(super) fn status_line(problems: &[String]) -> Result<(), Failure> {
    if problems.is_empty() {
        return say!("status: ok");
    }
    say!("status: FAILED")?;
    for problem in problems {
        say!("  - {problem}")?;
    }
    Ok(())
}

/// Writes the run to the MCAP file `file`: the plan, then every step.
pub(super) fn record_run(
    file: &Path,
    sim: &Simulator,
    config: &SimConfig,
    plan: &[humotion_sdk::Sample],
    dof_count: usize,
    steps: &[humotion_host::output::mcap::ArmStep],
) -> Result<(), Failure> {
    use humotion_host::output::mcap::{McapRecorder, link_poses, nanoseconds};
    let chain = sim.chain();
    let mut ws = humotion_model::Workspace::new(chain);
    let joints: Vec<&str> = chain.joints().iter().map(|j| j.name.as_str()).collect();
    let bytes = McapRecorder::in_memory(chain.base_link())
        .and_then(|mut recorder| {
            recorder.trajectory("/humotion", plan, dof_count, (&config.obstacles, &config.motions), 0)?;
            for step in steps {
                let links = link_poses(chain, &mut ws, &step.position);
                let hand = step.hand_pose();
                recorder.arm_state(
                    nanoseconds(step.t),
                    &joints,
                    &step.position,
                    &step.velocity,
                    &step.torque,
                    &links,
                    &hand,
                )?;
            }
            recorder.into_bytes()
        })
        .map_err(|e| Failure::io(file, e))?;
    super::write_file(file, &bytes)?;
    eprintln!("humotion: recorded the run in {}", file.display());
    Ok(())
}

/// What `--plot` draws of a run, recorded at every `stride`-th step (at most about 2000
/// points a line, so that the figure stays a few hundred kilobytes).
pub(super) struct RunTrace {
    stride: usize,
    step: usize,
    obstacles: usize,
    times: Vec<f64>,
    hand: Vec<[f64; 3]>,
    reference: Vec<[f64; 3]>,
    /// Joint-major: joint j's positions.
    joints: Vec<Vec<f64>>,
    /// Capsule-major: each capsule's clearance from the nearest obstacle.
    links: Vec<Vec<f64>>,
}

impl RunTrace {
    fn new(sim: &Simulator, obstacles: usize, steps: f64) -> Self {
        let capsules = if obstacles == 0 { 0 } else { sim.capsule_names().count() };
        Self {
            stride: (steps / 2000.0).ceil().max(1.0) as usize,
            step: 0,
            obstacles,
            times: Vec::new(),
            hand: Vec::new(),
            reference: Vec::new(),
            joints: vec![Vec::new(); sim.chain().dof()],
            links: vec![Vec::new(); capsules],
        }
    }

    fn record(&mut self, row: &humotion_sim::ArmRow<'_>) {
        self.step += 1;
        if !(self.step - 1).is_multiple_of(self.stride) {
            return;
        }
        self.times.push(row.t);
        self.hand.push([row.hand[0], row.hand[1], row.hand[2]]);
        self.reference.push([row.reference[0], row.reference[1], row.reference[2]]);
        for (trace, q) in self.joints.iter_mut().zip(row.q) {
            trace.push(*q);
        }
        for (c, trace) in self.links.iter_mut().enumerate() {
            let distances = &row.distances[c * self.obstacles..(c + 1) * self.obstacles];
            trace.push(distances.iter().copied().fold(f64::INFINITY, f64::min));
        }
    }

    fn figure(
        &self,
        sim: &Simulator,
        (obstacles, motions): (&[humotion_sdk::Obstacle], &[humotion_sdk::ObstacleMotion]),
        title: &str,
        hand_clearance: f64,
        link_clearance: f64,
    ) -> Result<String, humotion_plot::PlotError> {
        let joints: Vec<humotion_plot::JointTrace<'_>> = sim
            .chain()
            .joints()
            .iter()
            .zip(&self.joints)
            .map(|(joint, positions)| humotion_plot::JointTrace {
                name: &joint.name,
                limits: (joint.lower, joint.upper),
                positions,
            })
            .collect();
        let links: Vec<humotion_plot::LinkTrace<'_>> = sim
            .capsule_names()
            .zip(&self.links)
            .map(|(name, clearance)| humotion_plot::LinkTrace { name, clearance })
            .collect();
        humotion_plot::sim_svg(&humotion_plot::SimFigure {
            title,
            times: &self.times,
            hand: &self.hand,
            reference: &self.reference,
            joints: &joints,
            links: &links,
            obstacles,
            motions,
            hand_clearance,
            link_clearance,
        })
    }
}
