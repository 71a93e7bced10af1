//! `humotion sim`: plan, then drive the simulated arm along the plan with a controller
//! plugin; or, with `--subscribe`, execute every trajectory published on a service and
//! publish the arm state back.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use humotion_host::config::SimConfig;
use humotion_host::controller::{PluginController, load_controller};
use humotion_host::plan_once;
use humotion_host::plugin::load_planner;
use humotion_sdk::{ControllerSetup, Planner, Sample};
use humotion_sim::{ArmRow, SimSummary, Simulator};
use humotion_transport::TrajectorySubscriber;
use humotion_transport::arm_state::{ArmStateHeader, ArmStatePublisher, ArmStateSample, MAX_JOINTS};

use super::Failure;

fn controller_for(config: &SimConfig, path: &Path) -> Result<PluginController, Failure> {
    let spec = &config.arm.spec;
    let base = config.controller.base_dir.to_string_lossy();
    let setup = ControllerSetup {
        params_toml: &config.controller.params_toml,
        base_dir: &base,
        urdf: &spec.urdf,
        base_link: &spec.base_link,
        tip_link: &spec.tip_link,
        rest_posture: &spec.rest_posture,
        obstacles: &config.obstacles,
    };
    load_controller(&config.controller.plugin, &config.controller.base_dir, &setup)
        .map_err(|e| Failure::plugin(format!("{}: [controller]: {e}", path.display())))
}

/// Collects the CSV rows of a run in memory (written after it, so a failed run leaves no
/// half-written file behind) and the arm state for publishing.
struct Recorder {
    csv: Vec<u8>,
    states: Vec<ArmStateSample>,
    keep_states: bool,
}

impl Recorder {
    fn new(sim: &Simulator, obstacles: usize, keep_states: bool) -> Self {
        let mut csv = Vec::with_capacity(1 << 20);
        let joints: Vec<&str> = sim.chain().joints().iter().map(|j| j.name.as_str()).collect();
        let mut header = vec!["t".to_owned()];
        for prefix in ["q", "qd", "tau"] {
            header.extend(joints.iter().map(|j| format!("{prefix}_{j}")));
        }
        for prefix in ["hand", "ref"] {
            header.extend(["x", "y", "z", "roll", "pitch", "yaw"].iter().map(|c| format!("{prefix}_{c}")));
        }
        for capsule in sim.capsule_names() {
            header.extend((0..obstacles).map(|o| format!("d_{capsule}_{o}")));
        }
        csv.extend_from_slice(header.join(",").as_bytes());
        csv.push(b'\n');
        Self { csv, states: Vec::new(), keep_states }
    }

    fn record(&mut self, row: &ArmRow<'_>) {
        // Writing into a Vec<u8> cannot fail.
        let _ = write!(self.csv, "{}", row.t);
        for value in row
            .q
            .iter()
            .chain(row.qd)
            .chain(row.tau)
            .chain(&row.hand)
            .chain(&row.reference)
            .chain(row.distances)
        {
            let _ = write!(self.csv, ",{value}");
        }
        self.csv.push(b'\n');
        if self.keep_states {
            let mut state = ArmStateSample {
                t: row.t,
                hand: row.hand,
                reference: row.reference,
                ..ArmStateSample::default()
            };
            let n = row.q.len().min(MAX_JOINTS);
            state.position[..n].copy_from_slice(&row.q[..n]);
            state.velocity[..n].copy_from_slice(&row.qd[..n]);
            state.torque[..n].copy_from_slice(&row.tau[..n]);
            self.states.push(state);
        }
    }
}

fn summary_toml(summary: &SimSummary, extra: &[(&str, String)]) -> String {
    let mut out = String::new();
    for (key, value) in extra {
        out.push_str(&format!("{key} = {value}\n"));
    }
    let number = |x: f64| {
        if x.is_finite() {
            format!("{x:e}")
        } else if x > 0.0 {
            "inf".into()
        } else {
            "nan".into()
        }
    };
    let fields = [
        ("final_position_error_m", summary.final_position_error),
        ("final_orientation_error_rad", summary.final_orientation_error),
        ("settled_position_error_m", summary.settled_position_error),
        ("tracking_rms_position_m", summary.tracking_rms_position),
        ("tracking_rms_orientation_rad", summary.tracking_rms_orientation),
        ("max_position_error_m", summary.max_position_error),
        ("mean_jerk_translation_m_s3", summary.mean_jerk_translation),
        ("mean_jerk_orientation_rad_s3", summary.mean_jerk_orientation),
        ("mean_jerk_joints_rad_s3", summary.mean_jerk_joints),
        ("reference_jerk_translation_m_s3", summary.reference_jerk_translation),
        ("reference_jerk_orientation_rad_s3", summary.reference_jerk_orientation),
        ("min_clearance_m", summary.min_clearance),
        ("min_clearance_time_s", summary.min_clearance_time),
        ("max_limit_excursion", summary.max_limit_excursion),
    ];
    for (key, value) in fields {
        out.push_str(&format!("{key} = {}\n", number(value)));
    }
    out.push_str(&format!("steps = {}\nsaturated_steps = {}\n", summary.steps, summary.saturated_steps));
    out.push_str(&format!("collided = {}\n", summary.first_collision.is_some()));
    if let Some((capsule, obstacle)) = &summary.closest {
        out.push_str(&format!("closest_link = \"{capsule}\"\nclosest_obstacle = {obstacle}\n"));
    }
    if let Some((t, capsule, obstacle)) = &summary.first_collision {
        out.push_str(&format!(
            "first_collision = {{ t = {t}, link = \"{capsule}\", obstacle = {obstacle} }}\n"
        ));
    }
    out
}

fn write_outputs(dir: &Path, recorder: &Recorder, summary: &str) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::io(dir, e))?;
    let arm = dir.join("arm.csv");
    let mut file = BufWriter::new(File::create(&arm).map_err(|e| Failure::io(&arm, e))?);
    file.write_all(&recorder.csv).and_then(|()| file.flush()).map_err(|e| Failure::io(&arm, e))?;
    let path = dir.join("summary.toml");
    std::fs::write(&path, summary).map_err(|e| Failure::io(&path, e))
}

fn simulator(config: &SimConfig) -> Result<Simulator, Failure> {
    Simulator::new(config.arm.spec.clone(), config.arm.settings)
        .map_err(|e| Failure::input(format!("{}: [arm]: {e}", config.source.file.display())))
}

fn print_summary(summary: &SimSummary) {
    println!(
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
    );
}

/// `humotion sim CONFIG [--out DIR]`.
pub fn simulate(path: &Path, out: Option<&Path>) -> Result<(), Failure> {
    let config = SimConfig::load(path).map_err(Failure::input)?;
    let (Some(planner_config), Some(request)) = (&config.planner, &config.request) else {
        return Err(Failure::input(format!(
            "{}: `humotion sim` without --subscribe plans first: it needs [planner] and [task]",
            path.display()
        )));
    };
    let mut sim = simulator(&config)?;
    let mut controller = controller_for(&config, path)?;
    let mut planner =
        load_planner(&planner_config.plugin, &planner_config.params_toml, &planner_config.base_dir)
            .map_err(|e| Failure::plugin(format!("{}: [planner]: {e}", path.display())))?;
    let outcome = plan_once(&mut planner, request).map_err(|(e, _)| Failure::from_plan(&e))?;
    let mut recorder = Recorder::new(&sim, config.obstacles.len(), false);
    let started = Instant::now();
    let summary = sim
        .run(
            &mut controller,
            &outcome.samples,
            request.dof_count,
            &config.obstacles,
            config.arm.settle,
            |row| recorder.record(row),
        )
        .map_err(|e| Failure::input(format!("{}: simulation: {e}", path.display())))?;
    let elapsed = started.elapsed();
    let extra = [
        ("planner", format!("\"{}\"", planner.describe().name)),
        ("controller", format!("\"{}\"", config.controller.plugin)),
        ("planning_time_us", format!("{:.1}", outcome.planning_time.as_secs_f64() * 1e6)),
        // The plan's own distance from the goal at the final time (the paper's planner
        // error); `final_position_error_m` is the arm's distance from the plan.
        ("plan_final_error_m", format!("{:e}", outcome.metrics.final_error_m)),
        ("hand_clearance_m", format!("{:e}", outcome.metrics.min_clearance_m)),
        ("simulation_time_ms", format!("{:.2}", elapsed.as_secs_f64() * 1e3)),
        ("rate_hz", format!("{}", config.arm.settings.rate_hz)),
    ];
    let text = summary_toml(&summary, &extra);
    if let Some(dir) = out {
        write_outputs(dir, &recorder, &text)?;
        eprintln!(
            "humotion: simulated {} steps in {:.1} ms; wrote {} and {}",
            summary.steps,
            elapsed.as_secs_f64() * 1e3,
            dir.join("arm.csv").display(),
            dir.join("summary.toml").display()
        );
    }
    print_summary(&summary);
    Ok(())
}

/// `humotion sim CONFIG --subscribe SERVICE`.
pub fn serve(
    path: &Path,
    service: &str,
    state_service: Option<&str>,
    out: Option<&Path>,
    count: Option<u64>,
    timeout: Option<f64>,
) -> Result<(), Failure> {
    let config = SimConfig::load(path).map_err(Failure::input)?;
    let timeout = super::timeout_flag(timeout)?;
    let mut sim = simulator(&config)?;
    if sim.chain().dof() > MAX_JOINTS {
        return Err(Failure::input(format!(
            "the arm has {} joints; the arm-state format carries {MAX_JOINTS}",
            sim.chain().dof()
        )));
    }
    let mut controller = controller_for(&config, path)?;
    let state_service = state_service.map_or_else(|| format!("{service}/arm_state"), str::to_owned);
    let mut publisher = ArmStatePublisher::open(&state_service).map_err(Failure::transport)?;
    let mut subscriber = TrajectorySubscriber::open(service).map_err(Failure::transport)?;
    eprintln!("humotion: simulating trajectories from `{service}`, arm state on `{state_service}`");
    let mut executed = 0;
    while count.is_none_or(|c| executed < c) {
        let Some(trajectory) = subscriber.next(timeout).map_err(Failure::transport)? else {
            return Err(Failure::input(format!(
                "service `{service}`: nothing arrived for {:.1} s ({executed} trajectories executed)",
                timeout.map_or(0.0, |t| t.as_secs_f64())
            )));
        };
        executed += 1;
        let header = *trajectory.header();
        // Copied out so that the shared-memory sample goes back to the publisher before the
        // (comparatively long) simulation.
        let samples: Vec<Sample> = trajectory.samples().to_vec();
        drop(trajectory);
        let mut recorder = Recorder::new(&sim, config.obstacles.len(), true);
        let result = sim.run(
            &mut controller,
            &samples,
            header.dof_count as usize,
            &config.obstacles,
            config.arm.settle,
            |row| recorder.record(row),
        );
        let mut state = ArmStateHeader {
            joint_count: sim.chain().dof() as u32,
            trajectory_sequence: header.sequence,
            period: 1.0 / config.arm.settings.rate_hz,
            ..ArmStateHeader::default()
        };
        match &result {
            Ok(summary) => {
                state.collided = u32::from(summary.first_collision.is_some());
                state.final_position_error = summary.final_position_error;
                state.tracking_rms = summary.tracking_rms_position;
                state.min_clearance = summary.min_clearance;
                print!("sequence {}: ", header.sequence);
                print_summary(summary);
            }
            Err(e) => {
                // A trajectory the arm cannot execute is reported, and the process goes on.
                state.status = 1;
                state.final_position_error = f64::NAN;
                eprintln!("humotion: sequence {}: {e}", header.sequence);
            }
        }
        publisher.publish(state, &recorder.states).map_err(Failure::transport)?;
        if let (Some(dir), Ok(summary)) = (out, &result) {
            write_outputs(
                dir,
                &recorder,
                &summary_toml(summary, &[("trajectory_sequence", header.sequence.to_string())]),
            )?;
        }
    }
    // The last arm state lives in this process's shared memory: stay a moment so that its
    // subscribers can read it before the segment goes with the process (as `plan --serve`).
    std::thread::sleep(Duration::from_secs(1));
    Ok(())
}
