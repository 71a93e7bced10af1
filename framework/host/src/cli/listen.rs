//! `humotion listen SERVICE`: receive published trajectories and print or write them.

use std::path::PathBuf;

use humotion_host::output::mcap::{ArmStep, McapRecorder, Nanoseconds, PLAN_FRAME, nanoseconds};
use humotion_transport::TrajectorySubscriber;
use humotion_transport::arm_state::{ArmState, ArmStateSubscriber};

use super::{Failure, create, say, timeout_flag};

/// Receive trajectories published on an iceoryx2 service and print or write them.
///
/// Waits (woken by the publisher, no polling) for each trajectory; prints a line per
/// trajectory, or with --out writes it as `plan --out` does (the same bytes for the same
/// trajectory). Reports trajectories it missed. Exits 4 when --timeout passes with nothing.
///
/// On an arm-state service (what `sim --subscribe SERVICE` publishes on SERVICE/arm_state)
/// it prints a line per executed trajectory and, with --out, writes the arm's state as
/// `sim --out` writes `arm.csv` (the same columns, and the same bytes for the same run).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Service name, as given to `plan --publish`.
    service: String,
    /// Write each trajectory to this CSV file (the last one received stays).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Record every trajectory (or arm state) received as ROS 2 messages in this MCAP file,
    /// each at the time it arrived; the file is rewritten whole after each one.
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// Stop after this many trajectories (default: run until interrupted).
    #[arg(long)]
    count: Option<u64>,
    /// Give up when nothing arrives for this long (s); exit status 4.
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
    /// The message type to expect (`plan --wire`): by default what the service carries, or
    /// samples for a service that does not exist yet. Cubic pieces are written out (--out,
    /// --mcap) as samples at the period their header gives, the request's.
    #[arg(long, value_enum)]
    wire: Option<super::WireFlag>,
}

/// Runs `humotion listen`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let service = &args.service;
    let timeout = timeout_flag(args.timeout)?;
    // An existing service says what it carries; one that does not exist yet is an
    // arm-state service when its name is `sim --subscribe`'s (…/arm_state).
    let arm_state = match humotion_transport::service_types(service) {
        Some((_, payload)) => payload == ARM_STATE_PAYLOAD,
        None => service.ends_with("/arm_state"),
    };
    if arm_state {
        return listen_arm_state(args, timeout);
    }
    let carried = humotion_transport::service_types(service).map(|(_, payload)| payload);
    let pieces = match (args.wire, carried.as_deref()) {
        (Some(flag), _) => flag == super::WireFlag::Pieces,
        (None, Some(payload)) => payload == PIECES_PAYLOAD,
        (None, None) => false,
    };
    if pieces {
        return listen_pieces(args, timeout);
    }
    let mut subscriber = TrajectorySubscriber::open(service).map_err(Failure::transport)?;
    // Subscribed from here on: scripts (and the tests) wait for this line before publishing.
    eprintln!("humotion: listening on `{service}`");
    let mut received = 0;
    let mut seen_publishers = 1;
    // What --mcap records: each trajectory with its arrival time (s since the epoch).
    let mut recorded: Vec<(Nanoseconds, Vec<humotion_sdk::Sample>, usize)> = Vec::new();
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
        if let Some(path) = &args.mcap {
            recorded.push((now(), trajectory.samples().to_vec(), dofs));
            record_trajectories(path, &recorded)?;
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

/// Rewrites the MCAP file `path` with every trajectory received so far, each at its arrival.
fn record_trajectories(
    path: &std::path::Path,
    recorded: &[(Nanoseconds, Vec<humotion_sdk::Sample>, usize)],
) -> Result<(), Failure> {
    let bytes = McapRecorder::in_memory(PLAN_FRAME)
        .and_then(|mut recorder| {
            for (arrived, samples, dofs) in recorded {
                recorder.trajectory("/humotion", samples, *dofs, (&[], &[]), *arrived)?;
            }
            recorder.into_bytes()
        })
        .map_err(|e| Failure::io(path, e))?;
    super::write_file(path, &bytes)
}

/// The iceoryx2 payload type name of arm-state services.
const ARM_STATE_PAYLOAD: &str = "humotion::ArmStateValue/v2";
/// The iceoryx2 payload type name of pieces services.
const PIECES_PAYLOAD: &str = "humotion::WirePiece/v1";

/// `listen` on a pieces service (`plan --publish --wire pieces`): a line per trajectory;
/// with --out and --mcap, the trajectory sampled from its pieces at its header's period.
fn listen_pieces(args: &Args, timeout: Option<std::time::Duration>) -> Result<(), Failure> {
    let service = &args.service;
    let mut subscriber = humotion_transport::PiecesSubscriber::open(service).map_err(Failure::transport)?;
    eprintln!("humotion: listening on `{service}` (cubic pieces)");
    let mut received = 0;
    let mut recorded: Vec<(Nanoseconds, Vec<humotion_sdk::Sample>, usize)> = Vec::new();
    while args.count.is_none_or(|count| received < count) {
        let Some(message) = subscriber.next(timeout).map_err(Failure::transport)? else {
            return Err(Failure::timeout(format!(
                "service `{service}`: nothing arrived for {:.1} s ({received} trajectories received)",
                timeout.map_or(0.0, |t| t.as_secs_f64())
            )));
        };
        received += 1;
        let header = *message.header();
        let dofs = header.dof_count as usize;
        if message.missed() > 0 {
            eprintln!(
                "humotion: missed {} trajectories before sequence {}",
                message.missed(),
                header.sequence
            );
        }
        let Some(pieces) = message.pieces() else {
            return Err(Failure::plugin(format!("service `{service}`: a pieces message without pieces")));
        };
        let (start, end) = pieces.span();
        if args.out.is_some() || args.mcap.is_some() {
            // The sample times of a request of this period over the span (the last at the end).
            let samples = dense(&pieces, header.sample_period_s).map_err(Failure::input)?;
            if let Some(path) = &args.out {
                let mut file = create(path)?;
                humotion_host::output::write_trajectory(&mut file, &samples, dofs)
                    .and_then(|()| file.commit())
                    .map_err(|e| Failure::io(path, e))?;
            }
            if let Some(path) = &args.mcap {
                recorded.push((now(), samples, dofs));
                record_trajectories(path, &recorded)?;
            }
        }
        say!(
            "sequence {}: {} cubic pieces of {} DoFs over {start} to {end} s from {}{}",
            header.sequence,
            header.piece_count,
            dofs,
            header.planner(),
            if message.publisher_restarted() { " (a publisher not heard from before)" } else { "" }
        )?;
    }
    Ok(())
}

/// `pieces` sampled as a request of `period` over their span is (`i · period` from the
/// start, the last sample exactly at the end), under the host's memory budget.
fn dense(pieces: &humotion_sdk::Pieces<'_>, period: f64) -> Result<Vec<humotion_sdk::Sample>, String> {
    let (start, end) = pieces.span();
    let mut request =
        humotion_sdk::PlanRequest::point_to_point([0.0; 3], [0.0; 3], end - start, 1.0 / period);
    request.dof_count = pieces.dof_count().clamp(3, 6);
    if !(period.is_finite() && period > 0.0)
        || request.sample_count() as f64 > humotion_sdk::PlanRequest::MAX_SAMPLES
    {
        return Err(format!("a sample period of {period} s over {} s cannot be written out", end - start));
    }
    super::budget().check_plan(&request).map_err(|e| e.to_string())?;
    let mut samples = vec![humotion_sdk::Sample::default(); request.sample_count()];
    pieces.sample_into(1.0 / period, &mut samples);
    Ok(samples)
}

/// `listen` on an arm-state service (`sim --subscribe`'s SERVICE/arm_state): a line per
/// executed trajectory; with --out, the arm's state as `arm.csv`.
fn listen_arm_state(args: &Args, timeout: Option<std::time::Duration>) -> Result<(), Failure> {
    let service = &args.service;
    let mut subscriber = ArmStateSubscriber::open(service).map_err(Failure::transport)?;
    eprintln!("humotion: listening on `{service}` (arm states)");
    let mut received = 0;
    // What --mcap records: each arm state's rows and joint names with its arrival time.
    let mut recorded: Vec<(Nanoseconds, Vec<String>, Vec<ArmStep>)> = Vec::new();
    while args.count.is_none_or(|count| received < count) {
        // Without --timeout, wait as long as it takes (a day at a time).
        let wait = timeout.unwrap_or(std::time::Duration::from_secs(86_400));
        let Some(state) = subscriber.next(wait).map_err(Failure::transport)? else {
            if timeout.is_none() {
                continue;
            }
            return Err(Failure::timeout(format!(
                "service `{service}`: nothing arrived for {:.1} s ({received} arm states received)",
                wait.as_secs_f64()
            )));
        };
        received += 1;
        let header = *state.header();
        let joints = header.joint_count as usize;
        if let Some(path) = &args.out {
            let mut file = create(path)?;
            write_arm_state(&mut file, &state)
                .and_then(|()| file.commit())
                .map_err(|e| Failure::io(path, e))?;
        }
        if let Some(path) = &args.mcap {
            let names = header.joint_names().map(str::to_owned).collect();
            let steps = state
                .rows()
                .map(|row| ArmStep {
                    t: row.t,
                    position: row.position.to_vec(),
                    velocity: row.velocity.to_vec(),
                    torque: row.torque.to_vec(),
                    hand: row.hand,
                })
                .collect();
            recorded.push((now(), names, steps));
            let bytes = McapRecorder::in_memory(PLAN_FRAME)
                .and_then(|mut recorder| {
                    for (arrived, names, steps) in &recorded {
                        let names: Vec<&str> = names.iter().map(String::as_str).collect();
                        for step in steps {
                            let hand = step.hand_pose();
                            recorder.arm_state(
                                arrived + nanoseconds(step.t),
                                &names,
                                &step.position,
                                &step.velocity,
                                &step.torque,
                                &[],
                                &hand,
                            )?;
                        }
                    }
                    recorder.into_bytes()
                })
                .map_err(|e| Failure::io(path, e))?;
            super::write_file(path, &bytes)?;
        }
        let status = header.outcome().map_or("unknown status", |s| s.as_str());
        say!(
            "arm state {}: {} steps of {joints} joints for trajectory {}, {status}; final hand error {:.3e} m, tracking RMS {:.3e} m{}",
            header.sequence,
            header.step_count,
            header.trajectory_sequence,
            header.final_position_error,
            header.tracking_rms,
            if header.collided != 0 { ", a link collided" } else { "" }
        )?;
    }
    Ok(())
}

/// Now, in nanoseconds since the Unix epoch.
fn now() -> Nanoseconds {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

fn write_arm_state(out: &mut impl std::io::Write, state: &ArmState) -> std::io::Result<()> {
    let header = state.header();
    let columns = humotion_host::output::arm_columns(
        header.joint_names(),
        header.capsule_names(),
        header.obstacle_count as usize,
    );
    let mut csv = humotion_host::output::ArmCsv::new(out, &columns)?;
    for row in state.rows() {
        csv.row(&humotion_sim::ArmRow {
            t: row.t,
            q: row.position,
            qd: row.velocity,
            tau: row.torque,
            hand: row.hand,
            reference: row.reference,
            distances: row.distances,
        })?;
    }
    csv.finish().map(|_| ())
}
