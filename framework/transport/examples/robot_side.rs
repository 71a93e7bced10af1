//! A minimal robot-side process: waits for trajectories on a service and hands each sample
//! to the controller (here: prints where the hand should be at the end and how fast it
//! moves at its fastest). The trajectory is read in place in shared memory.
//!
//! Run: `cargo run -p humotion-transport --example robot_side -- humotion/demo 1`, then in
//! another terminal `humotion plan scenarios/demo.toml --publish humotion/demo`.

use std::time::Duration;

use humotion_transport::TrajectorySubscriber;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let service = args.next().unwrap_or_else(|| "humotion/demo".into());
    let count: u64 = args.next().map_or(Ok(1), |n| n.parse())?;
    let mut subscriber = TrajectorySubscriber::open(&service)?;
    // From here on every trajectory published is ours (a supervisor can wait for this line).
    eprintln!("subscribed to `{service}`");
    for _ in 0..count {
        // Blocks until the publisher wakes us (here at most 30 s).
        let Some(trajectory) = subscriber.next(Some(Duration::from_secs(30)))? else {
            return Err(format!("nothing arrived on `{service}`").into());
        };
        let header = trajectory.header();
        let samples = trajectory.samples();
        let peak_speed = samples
            .iter()
            .map(|s| s.velocity[..3].iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let end = samples.last().map_or([0.0; 3], |s| [s.position[0], s.position[1], s.position[2]]);
        println!(
            "trajectory {} from {}: {} samples at {} Hz, ends at [{:.4}, {:.4}, {:.4}] m, peak speed {:.3} m/s{}",
            header.sequence,
            header.planner(),
            samples.len(),
            1.0 / header.sample_period_s,
            end[0],
            end[1],
            end[2],
            peak_speed,
            if trajectory.missed() > 0 {
                format!(" ({} missed before it)", trajectory.missed())
            } else {
                String::new()
            }
        );
    }
    Ok(())
}
