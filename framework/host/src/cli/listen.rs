//! `humotion listen SERVICE`: receive published trajectories and print or write them.

use std::path::PathBuf;

use humotion_transport::TrajectorySubscriber;

use super::{Failure, create, say, timeout_flag};

/// Receive trajectories published on an iceoryx2 service and print or write them.
///
/// Waits (woken by the publisher, no polling) for each trajectory; prints a line per
/// trajectory, or with --out writes it as `plan --out` does (the same bytes for the same
/// trajectory). Reports trajectories it missed. Exits 4 when --timeout passes with nothing.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Service name, as given to `plan --publish`.
    service: String,
    /// Write each trajectory to this CSV file (the last one received stays).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Stop after this many trajectories (default: run until interrupted).
    #[arg(long)]
    count: Option<u64>,
    /// Give up when nothing arrives for this long (s); exit status 4.
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
}

/// Runs `humotion listen`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let service = &args.service;
    let timeout = timeout_flag(args.timeout)?;
    let mut subscriber = TrajectorySubscriber::open(service).map_err(Failure::transport)?;
    // Subscribed from here on: scripts (and the tests) wait for this line before publishing.
    eprintln!("humotion: listening on `{service}`");
    let mut received = 0;
    let mut seen_publishers = 1;
    while args.count.is_none_or(|count| received < count) {
        let Some(trajectory) = subscriber.next(timeout).map_err(Failure::transport)? else {
            return Err(Failure::timeout(format!(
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
        if let Some(path) = &args.out {
            let mut file = create(path)?;
            humotion_host::output::write_trajectory(&mut file, trajectory.samples(), dofs)
                .and_then(|()| file.commit())
                .map_err(|e| Failure::io(path, e))?;
        }
        say!(
            "sequence {}: {} samples of {} DoFs from {}{}",
            header.sequence,
            header.sample_count,
            dofs,
            header.planner(),
            if trajectory.publisher_restarted() { " (a publisher not heard from before)" } else { "" }
        )?;
        let publishers = subscriber.publishers();
        if publishers > 1 && publishers != seen_publishers {
            eprintln!(
                "humotion: `{service}` has {publishers} publishers; sequence numbers and misses are counted per publisher"
            );
        }
        seen_publishers = publishers;
    }
    Ok(())
}
