//! # humotion-dmp
//!
//! The baseline the paper compares the fPC planner against: discrete dynamic movement
//! primitives (Ijspeert et al. 2013) with mollifier-like basis functions (Ginesi et al. 2021),
//! learned from one demonstration and generalised to new starts, goals and durations, with
//! the dynamic potential field of Park et al. (2008) for obstacles. Built as a `cdylib`
//! plugin (`libhumotion_dmp.so`) and as an `rlib`.
//!
//! A DMP does not force the goal at the final time and a potential field does not guarantee
//! clearance: the planner claims neither (`exact_goal`, `collision_free`), and the host
//! reports its final error and clearance like any other trajectory's.
//!
//! Parameters (`[planner.params]`), all optional:
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `k` | 1050 | spring K (damping D = 2√K) |
//! | `alpha` | 4 | phase rate α |
//! | `basis_functions` | 21 | number of basis functions (the paper's choice) |
//! | `basis` | `"mollifier"` | `"mollifier"` or `"gaussian"` |
//! | `lambda` | 10 | potential-field gain λ (Ginesi's code uses 1 for point obstacles; against surfaces grown by a 0.2 m clearance that lets 60 % of the paper's scenes into the margin, see BENCHMARKS.md) |
//! | `beta` | 2 | potential-field exponent β (≥ 1) |
//! | `clearance` | 0.2 | metres added to every obstacle surface in the field |
//! | `step` | 0.001 | integration step (s), from 1e-6 to 0.1; one rollout takes at most 5e6 steps ([`MAX_ROLLOUT_STEPS`]) |
//! | `integrator` | `"exact"` | `"exact"`: the spring-damper propagated exactly over each step (matrix exponential), forcing linear and obstacle coupling held over the step; `"rk4"`: classical Runge-Kutta 4 on the whole system (four coupling evaluations per step) |
//! | `demonstration` | embedded | CSV with `t,x,y,z` (and `roll,pitch,yaw`); velocities and accelerations from the file's `vx..az` columns when present, else derived |
//!
//! The embedded demonstration is the fPC planner's rest-to-rest 6-DoF reach on the embedded
//! default basis (`data/demonstration.csv`, rebuilt with
//! `humotion plan scenarios/dmp-demonstration.toml --out planners/dmp/data/demonstration.csv`):
//! a human-like reach humotion can ship, where the paper used one recorded human reach.
//!
//! ```
//! use humotion_dmp::DmpPlanner;
//! use humotion_sdk::{PlanRequest, Planner, PlannerPlugin};
//! let mut planner = DmpPlanner::from_config("", std::path::Path::new(".")).unwrap();
//! let request = PlanRequest::point_to_point([-0.3, 0.4, 0.2], [0.3, -0.2, -0.1], 2.0, 100.0);
//! let mut samples = Vec::new();
//! planner.plan(&request, &mut samples).unwrap();
//! let end = samples.last().unwrap();
//! assert!((end.position[0] - 0.3).abs() < 0.01, "close to, not exactly at, the goal");
//! ```
#![deny(missing_docs)]

pub mod basis;
pub mod coupling;
pub mod dmp;

use std::path::{Path, PathBuf};

use humotion_basis::Recording;
use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    Capabilities, ParamError, PlanError, PlanReport, PlanRequest, PlanStage, Planner, PlannerInfo,
    PlannerPlugin, Sample, SampleBuffer, params,
};
use serde::Deserialize;

use crate::basis::{BasisKind, PhaseBasis};
use crate::coupling::Field;
use crate::dmp::{Demonstration, Dmp, Gains, Integration, Integrator, Rollout};

/// Largest stiffness, phase rate or field gain (`k`, `alpha`, `lambda`): beyond it the
/// rollout's arithmetic overflows long before any motion is meaningful.
pub const MAX_GAIN: f64 = 1e9;

/// Smallest integration step (s): below it rounding dominates the spring-damper update.
pub const MIN_STEP: f64 = 1e-6;
/// Most integration steps of one rollout: its state history (position, velocity and
/// acceleration of six DoFs per step) stays under 2.2 GiB.
pub const MAX_ROLLOUT_STEPS: f64 = 5e6;

/// The embedded demonstration (see the crate documentation).
pub const DEFAULT_DEMONSTRATION: &str = include_str!("../data/demonstration.csv");

/// Grid points a position-only demonstration is resampled to before learning.
const DEMONSTRATION_POINTS: usize = 1000;

/// The `[planner.params]` of the DMP planner.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DmpParams {
    /// Spring K.
    pub k: f64,
    /// Phase rate α.
    pub alpha: f64,
    /// Number of basis functions.
    pub basis_functions: usize,
    /// Basis family.
    pub basis: BasisKind,
    /// Field gain λ.
    pub lambda: f64,
    /// Field exponent β.
    pub beta: f64,
    /// Clearance (m).
    pub clearance: f64,
    /// Integration step (s).
    pub step: f64,
    /// Integration scheme.
    pub integrator: Integrator,
    /// Demonstration file; `None` for the embedded one.
    pub demonstration: Option<PathBuf>,
}

impl Default for DmpParams {
    fn default() -> Self {
        Self {
            k: 1050.0,
            alpha: 4.0,
            basis_functions: 21,
            basis: BasisKind::Mollifier,
            lambda: 10.0,
            beta: 2.0,
            clearance: 0.2,
            step: 1e-3,
            integrator: Integrator::Exact,
            demonstration: None,
        }
    }
}

impl DmpParams {
    fn validate(&self) -> Result<(), ParamError> {
        let positive = |x: f64, name: &str| {
            if x.is_finite() && x > 0.0 && x <= MAX_GAIN {
                Ok(())
            } else {
                Err(ParamError::at(
                    name,
                    format!("{x} is not accepted: expected a number > 0 and ≤ {MAX_GAIN:e}"),
                ))
            }
        };
        positive(self.k, "k")?;
        positive(self.alpha, "alpha")?;
        positive(self.step, "step")?;
        if self.step < MIN_STEP {
            return Err(ParamError::at(
                "step",
                format!("{} s is not accepted: expected at least {MIN_STEP:e} s", self.step),
            ));
        }
        if self.step > 0.1 {
            return Err(ParamError::at(
                "step",
                format!(
                    "{} s is not accepted: expected at most 0.1 s for an accurate integration",
                    self.step
                ),
            ));
        }
        if !(2..=1000).contains(&self.basis_functions) {
            return Err(ParamError::at(
                "basis_functions",
                format!("{} is not accepted: expected 2 to 1000", self.basis_functions),
            ));
        }
        if !(self.lambda.is_finite() && (0.0..=MAX_GAIN).contains(&self.lambda)) {
            return Err(ParamError::at(
                "lambda",
                format!("{} is not accepted: expected a number from 0 to {MAX_GAIN:e}", self.lambda),
            ));
        }
        if !(self.beta.is_finite() && (1.0..=100.0).contains(&self.beta)) {
            return Err(ParamError::at(
                "beta",
                format!("{} is not accepted: expected a number from 1 to 100", self.beta),
            ));
        }
        let size = humotion_sdk::limits::OBSTACLE_SIZE;
        if !(self.clearance.is_finite() && (0.0..=size).contains(&self.clearance)) {
            return Err(ParamError::at(
                "clearance",
                format!("{} is not accepted: expected metres from 0 to {size:e}", self.clearance),
            ));
        }
        Ok(())
    }
}

/// Reads a demonstration: positions from `t,x,y,z[,roll,pitch,yaw]`, and the derivative
/// columns `vx,vy,vz,ax,ay,az` (`vroll..ayaw` for orientation) when all are present; files
/// with the legacy `rx,ry,rz` names are read too.
pub fn read_demonstration(text: &str, path: &Path) -> Result<Demonstration, String> {
    let recording = Recording::parse_csv(text, path).map_err(|e| e.to_string())?;
    let dofs = recording.dofs.len();
    let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').map(str::trim).collect();
    let legacy = header.contains(&"rx");
    let names =
        if legacy { ["x", "y", "z", "rx", "ry", "rz"] } else { ["x", "y", "z", "roll", "pitch", "yaw"] };
    let column = |name: String| header.iter().position(|h| *h == name);
    let velocity: Option<Vec<usize>> = names[..dofs].iter().map(|n| column(format!("v{n}"))).collect();
    let acceleration: Option<Vec<usize>> = names[..dofs].iter().map(|n| column(format!("a{n}"))).collect();
    let (Some(velocity), Some(acceleration)) = (velocity, acceleration) else {
        return Demonstration::from_positions(&recording, DEMONSTRATION_POINTS);
    };
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            l.split(',')
                .map(|f| {
                    f.trim()
                        .parse::<f64>()
                        .map_err(|_| format!("{}:{}: `{f}` is not a number", path.display(), i + 2))
                })
                .collect::<Result<Vec<f64>, String>>()
        })
        .collect::<Result<_, _>>()?;
    let pick = |col: usize| -> Result<Vec<f64>, String> {
        rows.iter()
            .enumerate()
            .map(|(i, r)| match r.get(col) {
                Some(v) if v.is_finite() => Ok(*v),
                _ => Err(format!(
                    "{}:{}: missing or non-finite value in column {}",
                    path.display(),
                    i + 2,
                    col + 1
                )),
            })
            .collect()
    };
    let t0 = recording.t[0];
    Ok(Demonstration {
        t: recording.t.iter().map(|t| t - t0).collect(),
        y: recording.dofs.clone(),
        yd: velocity.iter().map(|&c| pick(c)).collect::<Result<_, _>>()?,
        ydd: acceleration.iter().map(|&c| pick(c)).collect::<Result<_, _>>()?,
    })
}

/// The DMP planner.
#[derive(Debug)]
pub struct DmpPlanner {
    dmp: Dmp,
    params: DmpParams,
    source: String,
    integration: Integration,
}

impl DmpPlanner {
    /// Learns from `demonstration` with `params`.
    pub fn new(demonstration: &Demonstration, params: DmpParams, source: String) -> Result<Self, ParamError> {
        params.validate()?;
        let gains = Gains { k: params.k, alpha: params.alpha };
        let basis = PhaseBasis::new(params.basis, params.basis_functions, params.alpha);
        let dmp = Dmp::learn(demonstration, gains, basis)
            .map_err(|e| ParamError::at("demonstration", format!("{source}: {e}")))?;
        Ok(Self { dmp, params, source, integration: Integration::default() })
    }
}

/// Whether every value is finite: 0·v is ±0 for finite v and NaN otherwise, summed in four
/// lanes so that the check vectorises (a per-element `is_finite` branch costs more than the
/// 1 kHz rollout's bookkeeping).
fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0; 4];
    let chunks = values.chunks_exact(4);
    let tail = chunks.remainder();
    for chunk in chunks {
        for (lane, v) in lanes.iter_mut().zip(chunk) {
            *lane += v * 0.0;
        }
    }
    lanes.iter().chain(tail).all(|v| v.is_finite())
}

/// Cubic Hermite interpolation of the integration states at the output times: positions and
/// velocities from the Hermite cubic on (y, ẏ) at the neighbouring steps, accelerations
/// linearly between the ODE's accelerations there; the states themselves when the output
/// rate is the integration rate.
fn resample(integration: &Integration, dofs: usize, request: &PlanRequest, out: &mut [Sample]) {
    let h = integration.h;
    let count = out.len();
    // Output at the integration rate (1 kHz output, 1 ms step): sample i is state i (their
    // times agree to rounding), so the states are copied instead of interpolated.
    if count == integration.steps + 1 && (h * request.rate_hz - 1.0).abs() < 1e-9 {
        fn rows(v: &[f64], dofs: usize) -> std::slice::ChunksExact<'_, f64> {
            v.chunks_exact(dofs)
        }
        let (y, yd, ydd) = (&integration.y, &integration.yd, &integration.ydd);
        let states = rows(y, dofs).zip(rows(yd, dofs)).zip(rows(ydd, dofs));
        // Each sample built whole and written once (not zeroed, then partly overwritten).
        let padded =
            |values: &[f64]| -> [f64; 6] { std::array::from_fn(|d| values.get(d).copied().unwrap_or(0.0)) };
        for (i, (s, ((y, yd), ydd))) in out.iter_mut().zip(states).enumerate() {
            *s = Sample {
                t: request.sample_time(i, count),
                position: padded(y),
                velocity: padded(yd),
                acceleration: padded(ydd),
            };
        }
        return;
    }
    interpolate(integration, dofs, request, out);
}

/// The Hermite interpolation of [`resample`], at any output rate.
fn interpolate(integration: &Integration, dofs: usize, request: &PlanRequest, out: &mut [Sample]) {
    let h = integration.h;
    let count = out.len();
    for (i, s) in out.iter_mut().enumerate() {
        let t = request.sample_time(i, count);
        let j = ((t / h) as usize).min(integration.steps - 1);
        let u = ((t - j as f64 * h) / h).clamp(0.0, 1.0);
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) =
            (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
        let (d00, d10, d01, d11) =
            (6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u);
        *s = Sample { t, ..Sample::default() };
        for d in 0..dofs {
            let (a, b) = (j * dofs + d, (j + 1) * dofs + d);
            let (y0, y1, v0, v1) = (integration.y[a], integration.y[b], integration.yd[a], integration.yd[b]);
            s.position[d] = h00 * y0 + h10 * h * v0 + h01 * y1 + h11 * h * v1;
            s.velocity[d] = (d00 * y0 + d01 * y1) / h + d10 * v0 + d11 * v1;
            s.acceleration[d] = (1.0 - u) * integration.ydd[a] + u * integration.ydd[b];
        }
    }
}

impl Planner for DmpPlanner {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            orientation: self.dmp.dof_count() == 6,
            obstacles: true,
            via_points: false,
            exact_goal: false,
            moving_start: false,
            collision_free: false,
            arm: false,
            moving_obstacles: true,
        }
    }

    fn describe(&self) -> PlannerInfo {
        PlannerInfo {
            name: Self::NAME.into(),
            description: format!(
                "DMP with {} {:?} basis functions learned from {}, K {}, α {}, field λ {} β {}",
                self.params.basis_functions,
                self.params.basis,
                self.source,
                self.params.k,
                self.params.alpha,
                self.params.lambda,
                self.params.beta
            ),
            capabilities: self.capabilities(),
        }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        self.can_service(request)?;
        // Still and moving obstacles apart: the moving ones are coupled where they are at
        // each instant (the field in their frame).
        let (mut still, mut moving, mut motions) = (Vec::new(), Vec::new(), Vec::new());
        if request.has_moving_obstacles() {
            for (i, obstacle) in request.obstacles.iter().enumerate() {
                let motion = request.obstacle_motion(i);
                if motion.is_fixed() {
                    still.push(obstacle.clone());
                } else {
                    moving.push(obstacle.clone());
                    motions.push(motion.clone());
                }
            }
        }
        let still = if moving.is_empty() { &request.obstacles } else { &still };
        let obstacles = ObstacleSet::new(still).map_err(PlanError::InvalidRequest)?;
        let moving_set = ObstacleSet::new(&moving).map_err(PlanError::InvalidRequest)?;
        for (name, state, t) in [("start", &request.start, 0.0), ("goal", &request.goal, request.duration)] {
            let p = [state.position[0], state.position[1], state.position[2]];
            let there = if moving.is_empty() {
                None
            } else {
                Some(ObstacleSet::new(&request.obstacles_at(t)).map_err(PlanError::InvalidRequest)?)
            };
            let message = match &there {
                Some(all) => all
                    .violation(name, p, self.params.clearance)
                    .map(|m| format!("{m}, where the obstacles are at t = {t} s")),
                None => obstacles.violation(name, p, self.params.clearance),
            };
            if let Some(message) = message {
                return Err(PlanError::InvalidRequest(message));
            }
        }
        let steps = request.duration / self.params.step;
        if steps > MAX_ROLLOUT_STEPS {
            return Err(PlanError::InvalidRequest(format!(
                "a rollout of {} s in steps of {} s is {steps:.3e} steps, more than the limit of {MAX_ROLLOUT_STEPS:e} (about {} MiB of state); use a larger `step`",
                request.duration,
                self.params.step,
                (MAX_ROLLOUT_STEPS * 3.0 * 6.0 * 8.0) as u64 >> 20
            )));
        }
        let dofs = request.dof_count;
        let field =
            Field { lambda: self.params.lambda, beta: self.params.beta, clearance: self.params.clearance };
        let rollout = Rollout {
            dofs,
            start: &request.start.position[..dofs],
            start_velocity: &request.start.velocity[..dofs],
            goal: &request.goal.position[..dofs],
            duration: request.duration,
            step: self.params.step,
            integrator: self.params.integrator,
            field: (!request.obstacles.is_empty() && self.params.lambda > 0.0)
                .then_some((&field, &obstacles)),
            moving: (!moving.is_empty()).then_some((&moving_set, motions.as_slice())),
        };
        let diverged = || PlanError::Internal("the DMP integration diverged (non-finite state)".into());
        let samples = output.allocate(request.sample_count())?;
        // At the integration rate the sphere kernel writes the samples as it goes.
        match self.dmp.rollout_into_samples(&rollout, &mut self.integration, samples, request.rate_hz) {
            Some(true) => {}
            Some(false) => return Err(diverged()),
            None => {
                if !all_finite(&self.integration.y) {
                    return Err(diverged());
                }
                resample(&self.integration, dofs, request, samples);
            }
        }
        Ok(PlanReport { stage: PlanStage::NotApplicable, via_points: Vec::new(), candidates_evaluated: 0 })
    }
}

impl PlannerPlugin for DmpPlanner {
    const NAME: &'static str = "dmp";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn from_config(params_toml: &str, base_dir: &Path) -> Result<Self, ParamError> {
        let params: DmpParams = params::parse(params_toml)?;
        let (demonstration, source) = match &params.demonstration {
            Some(path) => {
                let path = if path.is_relative() { base_dir.join(path) } else { path.clone() };
                let at_key = |e: String| ParamError::at("demonstration", e);
                let text = humotion_sdk::files::read_to_string(&path, humotion_sdk::files::DATA_LIMIT)
                    .map_err(|e| at_key(format!("{}: {e}", path.display())))?;
                (read_demonstration(&text, &path).map_err(at_key)?, path.display().to_string())
            }
            None => (
                read_demonstration(DEFAULT_DEMONSTRATION, Path::new("<embedded demonstration>"))?,
                "the embedded demonstration".to_owned(),
            ),
        };
        Self::new(&demonstration, params, source)
    }
}

humotion_sdk::export_planner!(DmpPlanner);

#[cfg(test)]
mod tests {
    use super::all_finite;

    /// At 1 kHz output (the integration rate) the samples are the states: on AVX2 written by
    /// the sphere kernel as it goes, bit for bit the states of the same rollout copied
    /// afterwards, and the interpolation's values there to rounding (it evaluates at u = 0
    /// or 1).
    #[test]
    fn output_at_the_integration_rate_is_the_states() {
        use humotion_geometry::ObstacleSet;
        use humotion_sdk::{Obstacle, PlanRequest, Planner, PlannerPlugin, Sample};

        use crate::coupling::Field;
        use crate::dmp::{Integration, Rollout};

        let mut planner = super::DmpPlanner::from_config("clearance = 0.05", ".".as_ref()).unwrap();
        let mut request = PlanRequest::point_to_point([-0.4, 0.1, 0.0], [0.4, -0.1, 0.1], 2.0, 1000.0);
        request.obstacles = vec![Obstacle::Sphere { center: [0.0, 0.05, 0.05], radius: 0.1 }];
        let mut copied = Vec::new();
        planner.plan(&request, &mut copied).unwrap();
        assert_eq!(copied.len(), 2001);
        // The plan's rollout again, into the integration's rows.
        let params = &planner.params;
        let field = Field { lambda: params.lambda, beta: params.beta, clearance: params.clearance };
        let obstacles = ObstacleSet::new(&request.obstacles).unwrap();
        let rollout = Rollout {
            dofs: 3,
            start: &request.start.position[..3],
            start_velocity: &request.start.velocity[..3],
            goal: &request.goal.position[..3],
            duration: request.duration,
            step: params.step,
            integrator: params.integrator,
            field: Some((&field, &obstacles)),
            moving: None,
        };
        let mut integration = Integration::default();
        planner.dmp.rollout(&rollout, &mut integration);
        let mut rows = vec![Sample::default(); copied.len()];
        super::resample(&integration, 3, &request, &mut rows);
        let bits = |s: &Sample| {
            let values = [s.position, s.velocity, s.acceleration].concat();
            (s.t.to_bits(), values.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        };
        for (i, (a, b)) in copied.iter().zip(&rows).enumerate() {
            assert_eq!(bits(a), bits(b), "sample {i}: {a:?} against {b:?}");
        }
        assert_eq!(copied[700].position[..3], integration.y[700 * 3..701 * 3]);
        let mut interpolated = vec![Sample::default(); copied.len()];
        super::interpolate(&integration, 3, &request, &mut interpolated);
        for (a, b) in copied.iter().zip(&interpolated) {
            assert_eq!(a.t, b.t);
            for d in 0..6 {
                assert!((a.position[d] - b.position[d]).abs() < 1e-12, "{a:?} {b:?}");
                assert!((a.velocity[d] - b.velocity[d]).abs() < 1e-9, "{a:?} {b:?}");
                assert!((a.acceleration[d] - b.acceleration[d]).abs() < 1e-6, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn all_finite_finds_a_non_finite_value_anywhere() {
        let mut values = vec![1.5; 11];
        assert!(all_finite(&values));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0, 5, 10] {
                let keep = values[at];
                values[at] = bad;
                assert!(!all_finite(&values), "{bad} at {at}");
                values[at] = keep;
            }
        }
    }
}
