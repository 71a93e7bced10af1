//! `humotion obstacles CONFIG --publish SERVICE`: plays a task's obstacle motions onto an
//! obstacle-state service in real time (a tracker stand-in for `humotion replan --obstacles`).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use humotion_host::config::PlanConfig;
use humotion_transport::obstacles::{ObstaclePublisher, ObstacleState};

use super::Failure;

/// Play a task's obstacle motions onto an obstacle-state service in real time.
///
/// At --rate-hz, publishes each [[obstacles]]'s displacement and velocity at that instant
/// (from its `velocity` or `path`) on SERVICE, from t = 0 until the task's duration plus
/// --tail; `humotion replan --obstacles SERVICE` reads them. A stand-in for a tracker.
#[derive(Debug, clap::Args)]
pub struct ObstaclesArgs {
    /// Configuration whose [[obstacles]] move (a plan configuration).
    config: PathBuf,
    /// The obstacle-state service to publish on.
    #[arg(long, value_name = "SERVICE")]
    publish: String,
    /// States per second.
    #[arg(long, default_value_t = 200.0)]
    rate_hz: f64,
    /// Seconds to keep publishing (the last state) after the task's duration.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.5)]
    tail: f64,
    /// Seconds to publish the t = 0 state before the motion starts (time for readers to
    /// join).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    lead: f64,
}

/// Runs `humotion obstacles`.
pub fn run(args: &ObstaclesArgs) -> Result<(), Failure> {
    let config = PlanConfig::load(&args.config)?;
    let task = &config.request;
    for (name, value) in [("--rate-hz", args.rate_hz), ("--tail", args.tail), ("--lead", args.lead)] {
        let ok = (0.0..1e6).contains(&value) && (name != "--rate-hz" || value > 0.0);
        if !ok {
            return Err(Failure::input(format!("{name} must be a number in range, got {value}")));
        }
    }
    let mut publisher = ObstaclePublisher::open(&args.publish).map_err(Failure::transport)?;
    let states_at = |t: f64| -> Vec<ObstacleState> {
        (0..task.obstacles.len())
            .map(|i| {
                let motion = task.obstacle_motion(i);
                ObstacleState { offset: motion.offset_at(t), velocity: motion.velocity_at(t) }
            })
            .collect()
    };
    let began = Instant::now();
    let period = 1.0 / args.rate_hz;
    let end = args.lead + task.duration + args.tail;
    let mut sent = 0u64;
    let mut k = 0u64;
    loop {
        let wall = k as f64 * period;
        if wall > end {
            break;
        }
        let scheduled = Duration::from_secs_f64(wall);
        if let Some(left) = scheduled.checked_sub(began.elapsed()) {
            std::thread::sleep(left);
        }
        let t = (wall - args.lead).clamp(0.0, task.duration + args.tail);
        publisher.publish(wall, &states_at(t)).map_err(Failure::transport)?;
        if sent == 0 {
            eprintln!(
                "humotion: publishing {} obstacle states per second on `{}`",
                args.rate_hz, args.publish
            );
        }
        sent += 1;
        k += 1;
    }
    eprintln!(
        "humotion: published {sent} obstacle states of {} obstacles on `{}` over {:.2} s",
        task.obstacles.len(),
        args.publish,
        began.elapsed().as_secs_f64()
    );
    Ok(())
}
