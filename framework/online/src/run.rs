//! A scene played back cycle by cycle, and what the executed reference did.

use std::time::{Duration, Instant};

use humotion_geometry::ObstacleSet;
use humotion_sdk::{Obstacle, ObstacleMotion, PlanRequest, Planner, Sample};

use crate::{CycleOutcome, CycleRecord, OnlineError, OnlineSettings, Replanner, observe};

/// How the cycles are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// One after the other, each at its scene time (a benchmark: latencies are measured, the
    /// wall clock does not wait).
    AsFastAsPossible,
    /// Each cycle starts at its scene time on the wall clock (streaming to a robot).
    RealTime,
}

/// Measures of an online run.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineSummary {
    /// Cycles run (the first plan, at t = 0, included).
    pub cycles: usize,
    /// Cycles whose new plan was adopted.
    pub replanned: usize,
    /// Cycles whose planner failed (the last valid plan kept).
    pub failed: usize,
    /// Cycles whose plan did not pass a check (the last valid plan kept).
    pub rejected: usize,
    /// Cycles that kept the plan in force because it still cleared the obstacles as then
    /// predicted ([`crate::Adoption::WhenInvalid`]).
    pub valid: usize,
    /// Cycles within the final hold.
    pub held: usize,
    /// The first reason a plan was not adopted, when one was not.
    pub first_refusal: Option<(f64, String)>,
    /// Median, 99th percentile and largest latency of the cycles after the first plan
    /// (made before the motion starts) and before the final hold: checking the plan in
    /// force, and replanning when it no longer clears.
    pub latency: [Duration; 3],
    /// Cycles that took longer than the period.
    pub deadline_misses: usize,
    /// In real time: cycles that ended after the next cycle's scheduled start (a late start
    /// included).
    pub late_cycles: usize,
    /// Smallest signed distance (m) of the executed reference from the obstacles where they
    /// truly are at each instant, continuously between cycles; infinite without obstacles.
    pub min_clearance_m: f64,
    /// The obstacle and the time (s) of that closest approach.
    pub closest: Option<(usize, f64)>,
    /// Distance of the last sample from the goal position (m).
    pub final_error_m: f64,
    /// Mean norm of the translational jerk (m/s³), from differences of accelerations (as the
    /// host's plan metrics).
    pub mean_jerk_m_s3: f64,
    /// Largest speed (m/s) and acceleration (m/s²) of the executed reference.
    pub peak_speed_m_s: f64,
    /// See `peak_speed_m_s`.
    pub peak_acceleration_m_s2: f64,
}

impl OnlineSummary {
    /// Whether the executed reference stayed within the states humotion accepts
    /// (`humotion_sdk::limits`: speeds to 1e3 m/s, accelerations to 1e5 m/s²) and finite: a
    /// reference that left them diverged, whatever its clearance.
    pub fn diverged(&self) -> bool {
        !(self.peak_speed_m_s <= humotion_sdk::limits::VELOCITY
            && self.peak_acceleration_m_s2 <= humotion_sdk::limits::ACCELERATION)
    }
}

/// An online run: the executed reference at the cycle rate (the plan in force at each
/// cycle's instant, before that cycle replans), every cycle, and the measures.
#[derive(Debug, Clone)]
pub struct OnlineRun {
    /// The stitched reference, one sample per cycle and the last at the end of the motion.
    pub executed: Vec<Sample>,
    /// Every cycle, in order.
    pub cycles: Vec<CycleRecord>,
    /// The measures.
    pub summary: OnlineSummary,
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Plays `task` back (obstacles moving as it says, known to each cycle as
/// `settings.prediction` lets it) with `planner` replanning every cycle, calling
/// `on_cycle` after each. The executed reference is measured against the task's true
/// obstacle motions.
pub fn run(
    planner: &mut dyn Planner,
    task: &PlanRequest,
    settings: OnlineSettings,
    pace: Pace,
    on_cycle: impl FnMut(&CycleRecord, &Replanner),
) -> Result<OnlineRun, OnlineError> {
    let prediction = settings.prediction;
    let mut playback = |t: f64, obstacles: &mut Vec<Obstacle>, motions: &mut Vec<ObstacleMotion>| {
        observe(task, t, prediction, obstacles, motions);
        Ok(())
    };
    run_with(planner, task, settings, pace, &mut playback, on_cycle)
}

/// Where the obstacles are at a cycle's time `t` (s since the start of the motion) and how
/// they are expected to move from there, into the two buffers (motions empty when none
/// moves); an error ends the run.
pub type Observer<'a> =
    dyn FnMut(f64, &mut Vec<Obstacle>, &mut Vec<ObstacleMotion>) -> Result<(), String> + 'a;

/// [`run`] with the obstacles from `observe` (an obstacle service, say) instead of the
/// task's motions; the executed reference is still measured against the task's motions
/// (call [`summarize`] again with the motion observed, when that is the truth).
pub fn run_with(
    planner: &mut dyn Planner,
    task: &PlanRequest,
    settings: OnlineSettings,
    pace: Pace,
    observe: &mut Observer<'_>,
    mut on_cycle: impl FnMut(&CycleRecord, &Replanner),
) -> Result<OnlineRun, OnlineError> {
    // The first plan, from the task's start, as the first cycle sees the obstacles.
    let mut first = task.clone();
    let (mut obstacles, mut motions): (Vec<Obstacle>, Vec<ObstacleMotion>) = (Vec::new(), Vec::new());
    observe(0.0, &mut obstacles, &mut motions).map_err(OnlineError::Observer)?;
    (first.obstacles, first.obstacle_motions) = (obstacles.clone(), motions.clone());
    let wall = Instant::now();
    let mut replanner = Replanner::start(planner, first, settings)?;
    let mut cycles =
        vec![CycleRecord { time: 0.0, latency: wall.elapsed(), outcome: CycleOutcome::Replanned }];
    on_cycle(&cycles[0], &replanner);
    let grid = PlanRequest {
        rate_hz: settings.rate_hz,
        ..PlanRequest::point_to_point([0.0; 3], [0.0; 3], task.duration, 1.0)
    };
    let count = grid.sample_count();
    let mut executed = Vec::with_capacity(count);
    executed.push(replanner.reference_at(0.0));
    let period = Duration::from_secs_f64(settings.period());
    let mut late = 0;
    for i in 1..count {
        let t = grid.sample_time(i, count);
        executed.push(replanner.reference_at(t));
        if i + 1 == count {
            break; // the end of the motion: nothing left to plan
        }
        let scheduled = Duration::from_secs_f64(t);
        if pace == Pace::RealTime {
            while wall.elapsed() < scheduled {
                let left = scheduled.saturating_sub(wall.elapsed());
                if left > Duration::from_micros(200) {
                    std::thread::sleep(left - Duration::from_micros(100));
                } else {
                    std::hint::spin_loop();
                }
            }
        }
        observe(t, &mut obstacles, &mut motions).map_err(OnlineError::Observer)?;
        let record = replanner.cycle(planner, t, &obstacles, &motions);
        if pace == Pace::RealTime && wall.elapsed() > scheduled + period {
            late += 1;
        }
        on_cycle(&record, &replanner);
        cycles.push(record);
    }
    let mut summary = summarize(task, settings, &executed, &cycles);
    summary.late_cycles = late;
    Ok(OnlineRun { executed, cycles, summary })
}

/// The measures of an executed reference and its cycles, against the obstacles of `truth`
/// moving as it says (see [`OnlineSummary`]; `late_cycles` is left 0).
pub fn summarize(
    truth: &PlanRequest,
    settings: OnlineSettings,
    executed: &[Sample],
    cycles: &[CycleRecord],
) -> OnlineSummary {
    let task = truth;
    let count = |f: fn(&CycleOutcome) -> bool| cycles.iter().filter(|c| f(&c.outcome)).count();
    // The first plan is made before the motion starts: not a control cycle.
    let mut latencies: Vec<Duration> =
        cycles.iter().skip(1).filter(|c| c.outcome != CycleOutcome::Held).map(|c| c.latency).collect();
    latencies.sort();
    let quantile = |q: f64| -> Duration {
        if latencies.is_empty() {
            return Duration::ZERO;
        }
        latencies[((latencies.len() - 1) as f64 * q).round() as usize]
    };
    let period = Duration::from_secs_f64(settings.period());
    let deadline_misses = latencies.iter().filter(|l| **l > period).count();
    let first_refusal = cycles.iter().find_map(|c| match &c.outcome {
        CycleOutcome::Failed(e) => Some((c.time, e.to_string())),
        CycleOutcome::Rejected(why) => Some((c.time, why.clone())),
        _ => None,
    });
    let (min_clearance_m, closest) = match ObstacleSet::new(&task.obstacles) {
        Ok(set) if !set.is_empty() => set.trajectory_clearance(executed, 0.0, &task.obstacle_motions).map_or(
            (f64::INFINITY, None),
            |c| {
                let (a, b) = (&executed[c.segment], &executed[(c.segment + 1).min(executed.len() - 1)]);
                (c.distance, Some((c.obstacle, a.t + c.fraction * (b.t - a.t))))
            },
        ),
        _ => (f64::INFINITY, None),
    };
    let last = executed.last().copied().unwrap_or_default();
    let goal = &task.goal.position;
    let final_error_m =
        norm3([last.position[0] - goal[0], last.position[1] - goal[1], last.position[2] - goal[2]]);
    let jerks: Vec<f64> = executed
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .map(|w| {
            let dt = w[1].t - w[0].t;
            norm3(std::array::from_fn(|d| (w[1].acceleration[d] - w[0].acceleration[d]) / dt))
        })
        .collect();
    // NaN wins: a reference with a non-finite value is not within any bound.
    let peak = |f: fn(&Sample) -> [f64; 3]| {
        executed.iter().map(|s| norm3(f(s))).fold(0.0_f64, |a, b| if b.is_nan() || b > a { b } else { a })
    };
    let peak_speed_m_s = peak(|s| [s.velocity[0], s.velocity[1], s.velocity[2]]);
    let peak_acceleration_m_s2 = peak(|s| [s.acceleration[0], s.acceleration[1], s.acceleration[2]]);
    OnlineSummary {
        peak_speed_m_s,
        peak_acceleration_m_s2,
        cycles: cycles.len(),
        replanned: count(|o| *o == CycleOutcome::Replanned),
        failed: count(|o| matches!(o, CycleOutcome::Failed(_))),
        rejected: count(|o| matches!(o, CycleOutcome::Rejected(_))),
        valid: count(|o| *o == CycleOutcome::Valid),
        held: count(|o| *o == CycleOutcome::Held),
        first_refusal,
        latency: [quantile(0.5), quantile(0.99), latencies.last().copied().unwrap_or_default()],
        deadline_misses,
        late_cycles: 0,
        min_clearance_m,
        closest,
        final_error_m,
        mean_jerk_m_s3: if jerks.is_empty() { 0.0 } else { jerks.iter().sum::<f64>() / jerks.len() as f64 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reference_outside_the_accepted_states_has_diverged_whatever_its_clearance() {
        let task = PlanRequest::point_to_point([0.0; 3], [0.1, 0.0, 0.0], 1.0, 10.0);
        let settings = OnlineSettings::default();
        let mut executed: Vec<Sample> =
            (0..=10).map(|i| Sample { t: i as f64 / 10.0, ..Sample::default() }).collect();
        executed[10].position[0] = 0.1;
        let summary = summarize(&task, settings, &executed, &[]);
        assert!(!summary.diverged() && summary.final_error_m < 1e-12, "{summary:?}");
        executed[5].acceleration[1] = 2e5;
        assert!(summarize(&task, settings, &executed, &[]).diverged());
        executed[5].acceleration[1] = f64::NAN;
        let summary = summarize(&task, settings, &executed, &[]);
        assert!(summary.diverged() && summary.peak_acceleration_m_s2.is_nan(), "{summary:?}");
    }
}
