//! `humotion sim CONFIG --subscribe SERVICE`: execute every published trajectory on the
//! simulated arm and publish the arm state back.

use std::time::Duration;

use humotion_host::config::SimConfig;
use humotion_host::output::{ArmCsv, sim_summary_toml};
use humotion_sdk::Sample;
use humotion_sim::ArmRow;
use humotion_transport::TrajectorySubscriber;
use humotion_transport::arm_state::{
    ArmStateLayout, ArmStatePublisher, ArmStateRow, ArmStateStatus, ArmStateSummary,
};

use super::sim::{Args, arm_columns, controller_for, simulator, status_line, summary_line, write_outputs};
use super::{Failure, say, timeout_flag};

/// Appends `row` to `rows` as the arm-state message carries it: arm.csv's columns.
fn push_row(rows: &mut Vec<f64>, row: &ArmRow<'_>) {
    let wire = ArmStateRow {
        t: row.t,
        position: row.q,
        velocity: row.qd,
        torque: row.tau,
        hand: row.hand,
        reference: row.reference,
        distances: row.distances,
    };
    wire.extend_into(rows);
}

/// Runs `humotion sim --subscribe`.
pub fn run(args: &Args, service: &str) -> Result<(), Failure> {
    let config = SimConfig::load(&args.config)?;
    let timeout = timeout_flag(args.timeout)?;
    let mut sim = simulator(&config)?;
    // The arm-state rows carry arm.csv's columns; an arm or scene they cannot carry is
    // refused before anything runs.
    let layout = ArmStateLayout::new(
        sim.chain().joints().iter().map(|j| j.name.as_str()),
        sim.capsule_names(),
        config.obstacles.len(),
    )
    .map_err(|e| Failure::input(format!("{}: cannot publish its arm state: {e}", args.config.display())))?;
    let mut controller = controller_for(&config)?;
    let state_service = args.state_service.clone().unwrap_or_else(|| format!("{service}/arm_state"));
    let mut publisher = ArmStatePublisher::open(&state_service, layout).map_err(Failure::transport)?;
    let mut subscriber = TrajectorySubscriber::open(service).map_err(Failure::transport)?;
    eprintln!("humotion: simulating trajectories from `{service}`, arm state on `{state_service}`");
    let columns = arm_columns(&sim, config.obstacles.len());
    let mut executed = 0;
    let (mut refused, mut failed) = (0_u64, 0_u64);
    while args.count.is_none_or(|c| executed < c) {
        let Some(trajectory) = subscriber.next(timeout).map_err(Failure::transport)? else {
            return Err(Failure::timeout(format!(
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
        let mut arm_csv = args
            .out
            .as_ref()
            .map(|_| ArmCsv::new(Vec::with_capacity(1 << 20), &columns))
            .transpose()
            .map_err(|e| Failure::plugin(format!("arm.csv: {e}")))?;
        let mut rows = Vec::new();
        let mut written = Ok(());
        let result = sim.run(
            &mut controller,
            &samples,
            header.dof_count as usize,
            &config.obstacles,
            config.arm.settle,
            |row| {
                push_row(&mut rows, row);
                if let (Some(csv), Ok(())) = (arm_csv.as_mut(), &written) {
                    written = csv.row(row);
                }
            },
        );
        let mut state = ArmStateSummary {
            trajectory_sequence: header.sequence,
            period: 1.0 / config.arm.settings.rate_hz,
            status: ArmStateStatus::Ok,
            collided: false,
            final_position_error: f64::NAN,
            tracking_rms: f64::NAN,
            min_clearance: f64::NAN,
        };
        match &result {
            Ok(summary) => {
                state.collided = summary.first_collision.is_some();
                state.final_position_error = summary.final_position_error;
                state.tracking_rms = summary.tracking_rms_position;
                state.min_clearance = summary.min_clearance;
                let problems = humotion_host::verify::arm_problems(
                    summary,
                    header.dof_count as usize,
                    &config.arm.checks,
                );
                if !problems.is_empty() {
                    failed += 1;
                    state.status = ArmStateStatus::NotOk;
                }
                say!("sequence {}: {}", header.sequence, summary_line(summary))?;
                status_line(&problems)?;
            }
            Err(e) => {
                // A trajectory the arm cannot execute is reported, and the process goes on.
                refused += 1;
                state.status = ArmStateStatus::Refused;
                eprintln!("humotion: sequence {}: refused: {e}", header.sequence);
            }
        }
        publisher.publish(&state, &rows).map_err(Failure::transport)?;
        if let (Some(dir), Ok(summary), Some(csv)) = (&args.out, &result, arm_csv) {
            let csv =
                written.and_then(|()| csv.finish()).map_err(|e| Failure::plugin(format!("arm.csv: {e}")))?;
            let extra = [("trajectory_sequence", toml::Value::Integer(header.sequence as i64))];
            write_outputs(dir, &csv, &sim_summary_toml(summary, &extra))?;
        }
    }
    // The last arm state lives in this process's shared memory: stay a moment so that its
    // subscribers can read it before the segment goes with the process (as `plan --serve`).
    std::thread::sleep(Duration::from_secs(1));
    if refused + failed > 0 {
        return Err(Failure {
            status: super::EXIT_PLAN_FAILED,
            message: format!(
                "service `{service}`: of {executed} trajectories, {refused} were refused and {failed} executed with problems"
            ),
        });
    }
    Ok(())
}
