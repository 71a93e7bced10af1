//! `humotion sim CONFIG --replan`: the arm executes a reference that is replanned online,
//! one replanner cycle per control period, among obstacles that move.

use humotion_host::config::SimConfig;
use humotion_online::{Adoption, CycleOutcome, CycleRecord, OnlineSettings, Prediction, Replanner, observe};
use humotion_sdk::{Obstacle, ObstacleMotion, PlanRequest, Planner, Sample};

use super::replan::PredictionFlag;
use super::sim::{Outputs, Report, controller_for, execute, planned_task, simulator};
use super::{Failure, say};

/// The replanner as the arm's reference: each control step first runs the replanner's cycle
/// at that instant (the obstacles as `prediction` lets it know them then), then hands the
/// controller the reference of the plan in force. Every cycle and every reference handed
/// out within the motion are kept, for the measures.
struct OnlineReference<'a> {
    replanner: Replanner,
    planner: &'a mut dyn Planner,
    task: &'a PlanRequest,
    prediction: Prediction,
    obstacles: Vec<Obstacle>,
    motions: Vec<ObstacleMotion>,
    cycles: Vec<CycleRecord>,
    executed: Vec<Sample>,
}

impl humotion_sim::Reference for OnlineReference<'_> {
    fn start(&self) -> Sample {
        self.replanner.reference_at(0.0)
    }

    fn duration(&self) -> f64 {
        self.task.duration
    }

    fn at(&mut self, t: f64) -> Result<Sample, String> {
        let duration = self.task.duration;
        // The first plan was made at t = 0, before the arm moved; none after the end.
        let within = t <= duration + 1e-9;
        if t > 0.0 && t < duration - 1e-9 {
            observe(self.task, t, self.prediction, &mut self.obstacles, &mut self.motions);
            let record = self.replanner.cycle(&mut *self.planner, t, &self.obstacles, &self.motions);
            self.cycles.push(record);
        }
        let mut sample = self.replanner.reference_at(t.min(duration));
        sample.t = t;
        if within {
            self.executed.push(sample);
        } else {
            // Past the end the hand holds the goal.
            sample.velocity = [0.0; 6];
            sample.acceleration = [0.0; 6];
        }
        Ok(sample)
    }
}

/// `humotion sim CONFIG --replan [--prediction velocity|exact] [--out DIR] [--plot] [--mcap]`.
pub(super) fn simulate(args: &super::sim::Args) -> Result<(), Failure> {
    let path = args.config.as_path();
    let config = SimConfig::load(path)?;
    let (planner_section, task) = planned_task(&config)?;
    let mut sim = simulator(&config)?;
    let mut controller = controller_for(&config)?;
    let mut planner = super::planner(planner_section)?;
    let name = planner.describe().name;
    let safety = planner_section.safety_for(&name)?;
    let claims = planner.describe().capabilities;
    if claims.moving_obstacles && !claims.moving_start {
        // The DMP: its online mode is its coupling, which sees each obstacle where it is at
        // every step of the one rollout `humotion sim` makes without --replan.
        return Err(Failure::input(format!(
            "{}: planner `{name}` cannot be replanned from a moving start; it reacts to moving \
             obstacles as it rolls out: run `humotion sim` without --replan",
            path.display()
        )));
    }
    let prediction = match args.prediction.unwrap_or_default() {
        PredictionFlag::Velocity => Prediction::ConstantVelocity,
        PredictionFlag::Exact => Prediction::Exact,
    };
    // One cycle per control period, as a robot's controller would run it.
    let settings = OnlineSettings {
        rate_hz: config.arm.settings.rate_hz,
        clearance_m: safety.clearance_m,
        prediction,
        adoption: Adoption::WhenInvalid,
        ..OnlineSettings::default()
    };
    // The first plan sees the obstacles as the first cycle does.
    let mut first = task.clone();
    let (mut obstacles, mut motions) = (Vec::new(), Vec::new());
    observe(task, 0.0, prediction, &mut obstacles, &mut motions);
    (first.obstacles, first.obstacle_motions) = (obstacles.clone(), motions.clone());
    let started = std::time::Instant::now();
    let replanner = Replanner::start(&mut planner, first, settings)
        .map_err(|e| super::replan::online_failure(&config.source.file, e))?;
    let first_plan = started.elapsed();
    let mut reference = OnlineReference {
        replanner,
        planner: &mut planner,
        task,
        prediction,
        obstacles,
        motions,
        cycles: vec![CycleRecord { time: 0.0, latency: first_plan, outcome: CycleOutcome::Replanned }],
        executed: Vec::with_capacity(task.sample_count().max(1)),
    };
    let outputs =
        Outputs { out: args.out.as_deref(), plot: args.plot.as_deref(), mcap: args.mcap.as_deref() };
    let run = execute(&mut sim, &mut controller, &mut reference, &config, task.dof_count, outputs)?;
    let (cycles, executed) = (reference.cycles, reference.executed);
    // The replanned reference against the obstacles where they truly were.
    let online = humotion_online::summarize(task, settings, &executed, &cycles);
    let mut problems = humotion_host::verify::arm_problems(&run.summary, task.dof_count, &config.arm.checks);
    if online.diverged() {
        problems.insert(
            0,
            format!(
                "the replanned reference diverged: {:.3e} m/s, {:.3e} m/s²",
                online.peak_speed_m_s, online.peak_acceleration_m_s2
            ),
        );
    } else if online.min_clearance_m < safety.clearance_m - 1e-9 {
        problems.insert(
            0,
            format!(
                "the replanned reference comes within {:.4} m of an obstacle where it was then, inside the clearance of {} m",
                online.min_clearance_m, safety.clearance_m
            ),
        );
    }
    let us = |d: std::time::Duration| d.as_secs_f64() * 1e6;
    say!(
        "replanning:    {} cycles at {} Hz ({}): {} replanned, {} kept valid, {} failed, {} refused, {} in the final hold",
        online.cycles,
        settings.rate_hz,
        match prediction {
            Prediction::Exact => "the obstacles' motions known exactly",
            Prediction::ConstantVelocity => "each obstacle's velocity held from each cycle",
        },
        online.replanned,
        online.valid,
        online.failed,
        online.rejected,
        online.held
    )?;
    if let Some((t, why)) = &online.first_refusal {
        say!("first refusal: at {t:.3} s: {why}")?;
    }
    say!(
        "latency:       p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; {} over the {:.0} µs period (simulated time: the arm waited for each cycle)",
        us(online.latency[0]),
        us(online.latency[1]),
        us(online.latency[2]),
        online.deadline_misses,
        settings.period() * 1e6
    )?;
    super::replan::say_measures(&online, planner.describe().capabilities.exact_goal)?;
    let float = toml::Value::Float;
    let extra = vec![
        ("replanned_online", toml::Value::Boolean(true)),
        ("prediction", toml::Value::String(args.prediction.unwrap_or_default().name().into())),
        ("first_plan_us", float(us(first_plan))),
        ("cycles", toml::Value::Integer(online.cycles as i64)),
        ("replanned_cycles", toml::Value::Integer(online.replanned as i64)),
        ("refused_cycles", toml::Value::Integer((online.failed + online.rejected) as i64)),
        ("cycle_latency_p50_us", float(us(online.latency[0]))),
        ("cycle_latency_p99_us", float(us(online.latency[1]))),
        ("cycle_latency_max_us", float(us(online.latency[2]))),
        ("deadline_misses", toml::Value::Integer(online.deadline_misses as i64)),
        // The executed (replanned) reference against the obstacles where they were.
        ("hand_clearance_m", float(online.min_clearance_m)),
        ("reference_final_error_m", float(online.final_error_m)),
        ("reference_mean_jerk_m_s3", float(online.mean_jerk_m_s3)),
    ];
    let report = Report {
        path,
        planner: name,
        clearance: safety.clearance_m,
        link_clearance: 0.0,
        reference: &executed,
        dof_count: task.dof_count,
    };
    report.finish(&sim, &config, run, problems, extra, outputs)
}
