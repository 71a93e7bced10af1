//! The rows of `check-plugin` for a controller library: on humotion's human arm, in the
//! simulator.

use std::path::Path;

use humotion_sdk::{ControlInput, Controller, ControllerSetup, JointState, Sample};
use humotion_sim::{ArmSpec, SimSettings, Simulator};

use super::{About, Outcome, RowResult, unknown_key_outcome, with_unknown_key};
use crate::plugin::{ControllerLibrary, LoadError, PluginController};
use crate::verify::{ArmChecks, arm_problems};

/// Every controller row, in order.
pub const ROWS: [&str; 8] = [
    "starts on humotion's human arm with the given parameters and describes itself",
    "rejects an unknown parameter and names it",
    "activates at the rest posture and gives a finite torque for every joint",
    "holds the arm still: the hand stays within 1 mm of its rest pose for 1 s",
    "tracks a 1 s, 10 cm reach: hand within 1 mm of the goal, joints within limits, torques unsaturated",
    "is deterministic: the same run gives the same torques, bit for bit",
    "refuses an update with fewer torque slots than joints",
    "refuses a non-finite joint state",
];

/// Tolerance of the holding and tracking rows (m).
const TOLERANCE_M: f64 = 1e-3;

/// Runs row `row` of [`ROWS`] on `library` configured with `params`.
pub fn run_row(library: ControllerLibrary, params: &str, base_dir: &Path, row: usize) -> RowResult {
    let spec = ArmSpec::human();
    let base = base_dir.to_string_lossy();
    let configure = |params: &str| -> Result<PluginController, LoadError> {
        library.configure(&ControllerSetup {
            params_toml: params,
            base_dir: &base,
            urdf: &spec.urdf,
            base_link: &spec.base_link,
            tip_link: &spec.tip_link,
            rest_posture: &spec.rest_posture,
            obstacles: &[],
        })
    };
    if row == 1 {
        return unknown_key_outcome(configure(&with_unknown_key(params))).into();
    }
    let mut controller = match configure(params) {
        Ok(controller) => controller,
        Err(e) => return Outcome::Failed(format!("does not start: {e}")).into(),
    };
    let outcome = match row {
        0 => {
            let info = controller.describe();
            return RowResult {
                outcome: Outcome::Passed,
                about: Some(About { description: info.description, capabilities: Default::default() }),
            };
        }
        2 => first_torques(&mut controller, &spec),
        3 => holds_still(&mut controller, &spec),
        4 => tracks_a_reach(&mut controller, &spec),
        5 => deterministic(&mut controller, &spec),
        6 => too_few_slots(&mut controller, &spec),
        7 => non_finite_state(&mut controller, &spec),
        other => Outcome::Failed(format!("no row {other}")),
    };
    outcome.into()
}

fn simulator(spec: &ArmSpec) -> Result<Simulator, Outcome> {
    Simulator::new(spec.clone(), SimSettings::default())
        .map_err(|e| Outcome::Failed(format!("simulator: {e}")))
}

/// The hand's rest position: where the rest posture puts it.
fn rest_hand(spec: &ArmSpec) -> Result<[f64; 3], Outcome> {
    let pose = simulator(spec)?.hand_pose(&spec.rest_posture).map_err(|e| Outcome::Failed(e.to_string()))?;
    let p = pose.translation.vector;
    Ok([p.x, p.y, p.z])
}

/// One control input at the rest posture, the reference at the rest hand position.
fn at_rest<'a>(spec: &'a ArmSpec, velocity: &'a [f64], reference: &'a Sample) -> ControlInput<'a> {
    ControlInput {
        time: 0.0,
        period: 1e-3,
        state: JointState { position: &spec.rest_posture, velocity },
        reference,
        reference_dofs: 3,
        posture_reference: None,
        obstacles: &[],
    }
}

fn first_torques(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let hand = match rest_hand(spec) {
        Ok(h) => h,
        Err(o) => return o,
    };
    let n = spec.rest_posture.len();
    let velocity = vec![0.0; n];
    if let Err(e) = controller.activate(&JointState { position: &spec.rest_posture, velocity: &velocity }) {
        return Outcome::Failed(format!("activate failed: {e}"));
    }
    let reference = Sample { position: [hand[0], hand[1], hand[2], 0.0, 0.0, 0.0], ..Sample::default() };
    let mut torques = vec![f64::NAN; n];
    if let Err(e) = controller.update(&at_rest(spec, &velocity, &reference), &mut torques) {
        return Outcome::Failed(format!("update failed: {e}"));
    }
    match torques.iter().position(|t| !t.is_finite()) {
        Some(j) => Outcome::Failed(format!("torque {j} is {} (of {n} joints)", torques[j])),
        None => Outcome::Passed,
    }
}

/// A reference from the rest hand position to `offset` away, minimum-jerk over `duration`
/// at 100 Hz (zero offset: holding still).
fn reference(start: [f64; 3], offset: [f64; 3], duration: f64) -> Vec<Sample> {
    let n = (duration * 100.0).round() as usize + 1;
    (0..n)
        .map(|i| {
            let t = if i + 1 == n { duration } else { i as f64 / 100.0 };
            let s = t / duration;
            let (p, v, a) = (
                10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
                (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration,
                (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / duration.powi(2),
            );
            let mut sample = Sample { t, ..Sample::default() };
            for d in 0..3 {
                sample.position[d] = start[d] + offset[d] * p;
                sample.velocity[d] = offset[d] * v;
                sample.acceleration[d] = offset[d] * a;
            }
            sample
        })
        .collect()
}

/// Runs `trajectory` on the arm from its rest posture; the summary and every step's torques.
fn run(
    controller: &mut PluginController,
    spec: &ArmSpec,
    trajectory: &[Sample],
) -> Result<(humotion_sim::SimSummary, Vec<f64>), Outcome> {
    let mut sim = simulator(spec)?;
    let mut torques = Vec::new();
    let summary = sim
        .run(controller, trajectory, 3, &[], 0.2, |row| torques.extend_from_slice(row.tau))
        .map_err(|e| Outcome::Failed(format!("the simulation failed: {e}")))?;
    Ok((summary, torques))
}

fn holds_still(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let start = match rest_hand(spec) {
        Ok(h) => h,
        Err(o) => return o,
    };
    match run(controller, spec, &reference(start, [0.0; 3], 1.0)) {
        Err(o) => o,
        Ok((s, _)) if s.max_position_error <= TOLERANCE_M => Outcome::Passed,
        Ok((s, _)) => {
            Outcome::Failed(format!("the hand moved {:.3e} m from its rest pose", s.max_position_error))
        }
    }
}

const REACH: [f64; 3] = [0.05, 0.05, 0.0707];

fn tracks_a_reach(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let start = match rest_hand(spec) {
        Ok(h) => h,
        Err(o) => return o,
    };
    let checks = ArmChecks { goal_tolerance_m: TOLERANCE_M, ..ArmChecks::default() };
    match run(controller, spec, &reference(start, REACH, 1.0)) {
        Err(o) => o,
        Ok((summary, _)) => {
            let problems = arm_problems(&summary, 3, &checks);
            if problems.is_empty() { Outcome::Passed } else { Outcome::Failed(problems.join("; ")) }
        }
    }
}

fn deterministic(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let start = match rest_hand(spec) {
        Ok(h) => h,
        Err(o) => return o,
    };
    let trajectory = reference(start, REACH, 1.0);
    let first = run(controller, spec, &trajectory);
    let second = run(controller, spec, &trajectory);
    match (first, second) {
        (Err(o), _) | (_, Err(o)) => o,
        (Ok((_, a)), Ok((_, b))) => match a.iter().zip(&b).position(|(x, y)| x.to_bits() != y.to_bits()) {
            _ if a.len() != b.len() => Outcome::Failed("two runs took different numbers of steps".into()),
            Some(i) => Outcome::Failed(format!(
                "two runs differ at step {} (joint {}): {} vs {}",
                i / spec.rest_posture.len(),
                i % spec.rest_posture.len(),
                a[i],
                b[i]
            )),
            None => Outcome::Passed,
        },
    }
}

fn too_few_slots(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let n = spec.rest_posture.len();
    let velocity = vec![0.0; n];
    if let Err(e) = controller.activate(&JointState { position: &spec.rest_posture, velocity: &velocity }) {
        return Outcome::Failed(format!("activate failed: {e}"));
    }
    let reference = Sample::default();
    let mut torques = vec![0.0; n - 1];
    match controller.update(&at_rest(spec, &velocity, &reference), &mut torques) {
        Err(_) => Outcome::Passed,
        Ok(()) => Outcome::Failed(format!("accepted {} torque slots for {n} joints", n - 1)),
    }
}

fn non_finite_state(controller: &mut PluginController, spec: &ArmSpec) -> Outcome {
    let n = spec.rest_posture.len();
    let velocity = vec![0.0; n];
    if let Err(e) = controller.activate(&JointState { position: &spec.rest_posture, velocity: &velocity }) {
        return Outcome::Failed(format!("activate failed: {e}"));
    }
    let mut position = spec.rest_posture.clone();
    position[1] = f64::NAN;
    let reference = Sample::default();
    let input = ControlInput {
        state: JointState { position: &position, velocity: &velocity },
        ..at_rest(spec, &velocity, &reference)
    };
    let mut torques = vec![0.0; n];
    match controller.update(&input, &mut torques) {
        Err(_) => Outcome::Passed,
        Ok(()) if torques.iter().all(|t| t.is_finite()) => {
            Outcome::Failed("accepted a NaN joint position and returned torques for it".into())
        }
        Ok(()) => Outcome::Failed("accepted a NaN joint position and returned non-finite torques".into()),
    }
}
