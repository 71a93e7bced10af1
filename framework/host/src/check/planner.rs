//! The rows of `check-plugin` for a planner library.

use std::path::Path;

use humotion_conformance::Options;
use humotion_geometry::ObstacleSet;
use humotion_sdk::abi::{EncodedRequest, STATUS_ABI, STATUS_ALLOCATION, STATUS_INVALID_REQUEST, STATUS_OK};
use humotion_sdk::{Obstacle, PlanError, PlanRequest, Planner, Sample, SampleBuffer, ViaPoint};

use super::{About, Outcome, RowResult, unknown_key_outcome, with_unknown_key};
use crate::plugin::{PlannerLibrary, PluginPlanner};
use crate::verify::{self, Safety, Verdict};

/// The rows before the conformance suite's.
const FIRST: [&str; 2] =
    ["starts with the given parameters and describes itself", "rejects an unknown parameter and names it"];
/// The rows after the conformance suite's.
const LAST: [&str; 6] = [
    "every plan passes the host's output checks (count, times, finite values, start, exact goal, clearance)",
    "fills exactly the buffer it asks for: once, the request's size, every sample, nothing outside, zeros past its DoFs",
    "returns an allocation error when the host has no buffer for it",
    "refuses a request struct smaller than planner ABI v1",
    "keeps a described arm's links clear (human arm, an obstacle beside the upper arm): the host's own rollout of the arm along the plan keeps the link clearance",
    "returns cubic pieces that join, start at 0 and end at the duration, and are the trajectory its samples are (on every request its claims cover)",
];

/// Every planner row's name, in order.
pub fn rows() -> Vec<&'static str> {
    FIRST.into_iter().chain(humotion_conformance::check_names()).chain(LAST).collect()
}

/// Runs row `row` of [`rows`] on `library` configured with `params`.
pub fn run_row(
    library: PlannerLibrary,
    params: &str,
    base_dir: &Path,
    options: &Options,
    row: usize,
) -> RowResult {
    let configure = || library.configure(params, base_dir);
    if row == 1 {
        return unknown_key_outcome(library.configure(&with_unknown_key(params), base_dir)).into();
    }
    let planner = match configure() {
        Ok(planner) => planner,
        Err(e) => return Outcome::Failed(format!("does not start: {e}")).into(),
    };
    // Malformed requests reach the plugin as they are: it must refuse them itself.
    let mut planner = planner.without_request_checks();
    if row == 0 {
        let info = planner.describe();
        if info.description.starts_with("describe failed") {
            return Outcome::Failed(info.description).into();
        }
        return RowResult {
            outcome: Outcome::Passed,
            about: Some(About { description: info.description, capabilities: info.capabilities }),
        };
    }
    let conformance = humotion_conformance::check_names().len();
    match row - FIRST.len() {
        index if index < conformance => humotion_conformance::run_check(&mut planner, index, options)
            .unwrap_or_else(|| Outcome::Failed(format!("no check {index}"))),
        index => match index - conformance {
            0 => host_checks(&mut planner, options),
            1 => fills_its_buffer(&mut planner),
            2 => no_buffer(&mut planner),
            3 => small_request(&mut planner),
            4 => keeps_the_arm_clear(&mut planner),
            5 => pieces_are_the_plan(&mut planner, options),
            _ => Outcome::Failed(format!("no row {row}")),
        },
    }
    .into()
}

/// The `arm` claim: a reach of the human arm whose straight path sweeps the upper arm through
/// a sphere (even with the rollout's null-space push) that the hand passes 0.34 m from; the plan must be one along which the host's rollout
/// of the arm (the same kinematic rollout, at the request's 50 Hz) keeps every link the
/// request's `link_clearance` from it.
fn keeps_the_arm_clear(planner: &mut PluginPlanner) -> Outcome {
    use humotion_sim::rollout::{ArmRollout, RolloutSettings};
    if !planner.describe().capabilities.arm {
        return Outcome::Skipped("the planner does not claim to keep an arm's links clear (arm = false)");
    }
    let spec = humotion_sim::ArmSpec::human();
    let mut request = PlanRequest::point_to_point([0.4054, -0.1624, -0.1735], [0.55, -0.1, 0.05], 3.0, 50.0);
    request.obstacles = vec![Obstacle::Sphere { center: [0.1556, -0.1831, -0.0630], radius: 0.03 }];
    let link_clearance = 0.005;
    let start = Sample { position: request.start.position, ..Sample::default() };
    let result = (|| -> Result<Outcome, String> {
        let mut sim = humotion_sim::Simulator::new(spec.clone(), humotion_sim::SimSettings::default())
            .map_err(|e| e.to_string())?;
        let start_posture = sim.initial_posture(&start, 3).map_err(|e| e.to_string())?;
        let arm = spec.describe(start_posture.clone(), link_clearance);
        request.arm = Some(std::sync::Arc::new(arm));
        let samples = plan(planner, &request).map_err(|e| format!("plan failed: {e}"))?;
        let mut rollout = ArmRollout::new(&spec, RolloutSettings::default()).map_err(|e| e.to_string())?;
        let held = rollout.hand_rotation(&start_posture).map_err(|e| e.to_string())?;
        let obstacles = ObstacleSet::new(&request.obstacles)?;
        let poses = samples.iter().map(|s| {
            let mut pose =
                humotion_model::pose_from_rpy([s.position[0], s.position[1], s.position[2]], [0.0; 3]);
            pose.rotation = held;
            (s.t, pose)
        });
        let report =
            rollout.run(&start_posture, &obstacles, poses, f64::NEG_INFINITY).map_err(|e| e.to_string())?;
        // The planner's rollout and this one evaluate the same path at the same instants;
        // they may differ by rounding only.
        Ok(if report.min_clearance >= link_clearance - 1e-6 && report.max_hand_error <= 0.005 {
            Outcome::Passed
        } else {
            let link = report.closest.map_or("?", |c| spec.capsules[c.0].name.as_str()).to_owned();
            Outcome::Failed(format!(
                "along the plan the arm's `{link}` comes {:.4} m from the sphere (the request keeps {link_clearance} m), the hand {:.4} m off the path",
                report.min_clearance, report.max_hand_error
            ))
        })
    })();
    result.unwrap_or_else(Outcome::Failed)
}

/// The pieces claim (`offers_pieces`): through the host's own path (`plan_pieces_into`, the
/// pieces checked and sampled by the host), on every request the claims cover, the samples
/// from the pieces are the plugin's own samples to 1e-9.
fn pieces_are_the_plan(planner: &mut PluginPlanner, options: &Options) -> Outcome {
    if !planner.offers_pieces() {
        return Outcome::Skipped("the planner does not offer cubic pieces");
    }
    let info = planner.describe();
    let clearance_m =
        if info.capabilities.collision_free { options.clearance - options.clearance_tolerance } else { 0.0 };
    for (what, request) in claimed_requests(planner) {
        let dense = match plan(planner, &request) {
            Ok(samples) => samples,
            Err(e) => return Outcome::Failed(format!("{what}: plan failed: {e}")),
        };
        let (mut pieces, mut from_pieces) = (Vec::new(), Vec::new());
        let safety = Safety { clearance_m };
        if let Err((e, _)) = crate::plan_pieces_into(planner, &request, safety, &mut pieces, &mut from_pieces)
        {
            return Outcome::Failed(format!("{what}: plan_pieces: {e}"));
        }
        let worst = dense
            .iter()
            .zip(&from_pieces)
            .flat_map(|(a, b)| {
                let values = |s: &Sample| -> Vec<f64> {
                    s.position.iter().chain(&s.velocity).chain(&s.acceleration).copied().collect()
                };
                values(a).into_iter().zip(values(b)).map(|(x, y)| (x - y).abs())
            })
            // A NaN difference is kept (f64::max would drop it).
            .fold(0.0_f64, |most, d| if d.is_nan() || d > most { d } else { most });
        if dense.len() != from_pieces.len() || worst.is_nan() || worst > 1e-9 {
            return Outcome::Failed(format!(
                "{what}: the samples of its pieces differ from its samples by up to {worst:e} ({} against {} samples)",
                from_pieces.len(),
                dense.len()
            ));
        }
    }
    Outcome::Passed
}

fn reach() -> PlanRequest {
    PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.35, -0.3, -0.25], 2.0, 100.0)
}

/// The requests a planner's claims cover: a reach, and the same in 6 DoFs, through via
/// points and among obstacles when it claims those.
fn claimed_requests(planner: &PluginPlanner) -> Vec<(&'static str, PlanRequest)> {
    let claims = planner.describe().capabilities;
    let mut requests = vec![("a 3-DoF reach", reach())];
    if claims.orientation {
        let mut r = reach();
        r.dof_count = 6;
        r.goal.position[3..].copy_from_slice(&[0.4, -0.3, 0.8]);
        requests.push(("a 6-DoF reach", r));
    }
    if claims.via_points {
        let mut r = reach();
        r.via_points = vec![ViaPoint { position: [0.1, 0.3, 0.3], time: 0.8 }];
        requests.push(("a reach through a via point", r));
    }
    if claims.obstacles {
        let mut r = reach();
        r.obstacles = vec![Obstacle::Sphere { center: [0.02, 0.05, 0.0], radius: 0.1 }];
        requests.push(("a reach past a sphere", r));
    }
    requests
}

fn plan(planner: &mut PluginPlanner, request: &PlanRequest) -> Result<Vec<Sample>, PlanError> {
    let mut samples = Vec::new();
    planner.plan(request, &mut samples)?;
    Ok(samples)
}

fn host_checks(planner: &mut PluginPlanner, options: &Options) -> Outcome {
    let info = planner.describe();
    for (what, request) in claimed_requests(planner) {
        let samples = match plan(planner, &request) {
            Ok(samples) => samples,
            Err(e) => return Outcome::Failed(format!("{what}: plan failed: {e}")),
        };
        let obstacles = match ObstacleSet::new(&request.obstacles) {
            Ok(set) => set,
            Err(e) => return Outcome::Failed(e),
        };
        let closest = verify::path_clearance(&request, &samples, &obstacles);
        // Only a planner that guarantees clearance breaks a promise by coming close.
        let clearance_m = if info.capabilities.collision_free {
            options.clearance - options.clearance_tolerance
        } else {
            0.0
        };
        match verify::verify(
            &request,
            &samples,
            &info.name,
            info.capabilities,
            closest,
            Safety { clearance_m },
        ) {
            Ok(Verdict::Ok) => {}
            Ok(Verdict::Unsafe(violation)) if info.capabilities.collision_free => {
                return Outcome::Failed(format!("{what}: {violation}"));
            }
            Ok(Verdict::Unsafe(_)) => {}
            Err(e) => return Outcome::Failed(format!("{what}: {e}")),
        }
    }
    Outcome::Passed
}

/// A sample whose every value is a NaN with a payload no computation produces: what the
/// buffer holds before the plugin writes, and around the part it was given.
fn poison() -> Sample {
    let p = f64::from_bits(0x7ff4_dead_beef_0042);
    Sample { t: p, position: [p; 6], velocity: [p; 6], acceleration: [p; 6] }
}

fn is_poison(x: f64) -> bool {
    x.to_bits() == poison().t.to_bits()
}

/// Samples handed out between guard samples, with every request recorded.
struct GuardedBuffer {
    storage: Vec<Sample>,
    requests: Vec<usize>,
}

const GUARD: usize = 64;

impl SampleBuffer for GuardedBuffer {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], PlanError> {
        self.requests.push(count);
        if count > 10_000_000 {
            return Err(PlanError::OutputAllocation { requested: count });
        }
        self.storage = vec![poison(); count + 2 * GUARD];
        Ok(&mut self.storage[GUARD..GUARD + count])
    }
}

fn fills_its_buffer(planner: &mut PluginPlanner) -> Outcome {
    for (what, request) in claimed_requests(planner).into_iter().filter(|(_, r)| r.obstacles.is_empty()) {
        let mut buffer = GuardedBuffer { storage: Vec::new(), requests: Vec::new() };
        if let Err(e) = planner.plan(&request, &mut buffer) {
            return Outcome::Failed(format!("{what}: plan failed: {e}"));
        }
        let n = request.sample_count();
        if buffer.requests != [n] {
            return Outcome::Failed(format!(
                "{what}: asked for buffers of {:?} samples; expected one of {n}",
                buffer.requests
            ));
        }
        let all = |s: &Sample| -> Vec<f64> {
            std::iter::once(s.t).chain(s.position).chain(s.velocity).chain(s.acceleration).collect()
        };
        let outside = buffer.storage[..GUARD]
            .iter()
            .chain(&buffer.storage[GUARD + n..])
            .filter(|s| !all(s).into_iter().all(is_poison))
            .count();
        if outside > 0 {
            return Outcome::Failed(format!(
                "{what}: wrote {outside} samples outside the buffer it was given"
            ));
        }
        for (i, s) in buffer.storage[GUARD..GUARD + n].iter().enumerate() {
            if all(s).into_iter().any(is_poison) {
                return Outcome::Failed(format!("{what}: left values of sample {i} unwritten"));
            }
            let dofs = request.dof_count;
            if s.position[dofs..]
                .iter()
                .chain(&s.velocity[dofs..])
                .chain(&s.acceleration[dofs..])
                .any(|&x| x != 0.0)
            {
                return Outcome::Failed(format!(
                    "{what}: sample {i} has non-zero values past its {dofs} DoFs"
                ));
            }
        }
    }
    Outcome::Passed
}

/// A buffer the host cannot provide.
struct NoBuffer {
    asked: bool,
}

impl SampleBuffer for NoBuffer {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], PlanError> {
        self.asked = true;
        Err(PlanError::OutputAllocation { requested: count })
    }
}

fn no_buffer(planner: &mut PluginPlanner) -> Outcome {
    let request = reach();
    let encoded = EncodedRequest::new(&request);
    let mut buffer = NoBuffer { asked: false };
    let (status, message, _) = planner.plan_raw(&encoded.raw(), &mut buffer);
    match status {
        _ if !buffer.asked => {
            Outcome::Failed(format!("did not ask for a buffer (status {status}: {message})"))
        }
        STATUS_ALLOCATION => Outcome::Passed,
        STATUS_OK => Outcome::Failed("returned OK without a buffer to write to".into()),
        other => Outcome::Failed(format!(
            "returned status {other} ({message}) instead of the allocation error (status {STATUS_ALLOCATION})"
        )),
    }
}

fn small_request(planner: &mut PluginPlanner) -> Outcome {
    let request = reach();
    let encoded = EncodedRequest::new(&request);
    let mut raw = encoded.raw();
    raw.struct_size = 16;
    let mut buffer = GuardedBuffer { storage: Vec::new(), requests: Vec::new() };
    let (status, message, _) = planner.plan_raw(&raw, &mut buffer);
    match status {
        STATUS_ABI | STATUS_INVALID_REQUEST if buffer.requests.is_empty() => Outcome::Passed,
        STATUS_ABI | STATUS_INVALID_REQUEST => {
            Outcome::Failed("refused it, but only after asking for a buffer".into())
        }
        STATUS_OK => Outcome::Failed("planned a request 16 bytes long as if it were whole".into()),
        other => Outcome::Failed(format!(
            "returned status {other} ({message}) instead of an ABI or invalid-request error"
        )),
    }
}
