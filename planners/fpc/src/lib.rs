//! # humotion-fpc
//!
//! The fPC planner of Baracca, Averta and Bianchi: per DoF, the trajectory is the dataset's
//! mean trajectory plus a weighted sum of five functional principal components, the weights
//! in closed form from position, velocity and acceleration at both ends ([`model`]).
//! Obstacles are avoided by sampling via points and keeping the shortest collision-free
//! candidate ([`plan`]). Built as a `cdylib` plugin (`libhumotion_fpc.so`) and as an `rlib`.
//!
//! Parameters (`[planner.params]`), all optional:
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `samples` | 1000 | via-point candidates per colliding leg |
//! | `clearance` | 0.2 | metres kept from every obstacle surface |
//! | `seed` | 0 | candidate sampler seed (plans are deterministic for a seed) |
//! | `basis` | embedded | path to a basis: the published `fPC_dataset.mat` or humotion's text format |
//! | `workspace` | around the reach | `{ min = [x, y, z], max = [x, y, z] }` via-point sampling box (m) |
//! | `second_stage` | true | try two via points when one is not enough |
//!
//! ```
//! use humotion_fpc::FpcPlanner;
//! use humotion_sdk::{PlanRequest, Planner, PlannerPlugin};
//!
//! let mut planner = FpcPlanner::from_config("", std::path::Path::new(".")).unwrap();
//! let request = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 100.0);
//! let mut samples = Vec::new();
//! planner.plan(&request, &mut samples).unwrap();
//! let last = samples.last().unwrap();
//! assert_eq!(samples.len(), 501);
//! assert!((last.position[0] - 0.3).abs() < 1e-12);
//! ```
#![deny(missing_docs)]

pub mod arm;
pub mod compact;
pub mod model;
pub mod plan;

use std::path::{Path, PathBuf};

use humotion_basis::Basis;
use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    Capabilities, ParamError, PieceBuffer, PlanError, PlanReport, PlanRequest, Planner, PlannerInfo,
    PlannerPlugin, SampleBuffer, params,
};
use humotion_sdk::{Obstacle, ObstacleMotion};
use serde::Deserialize;

use crate::arm::{ArmCache, ArmGate, ArmSettings};
use crate::model::{DofModel, GroupModel};
use crate::plan::{Scratch, SearchSettings};

/// Sampling box of the via-point search.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Workspace {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// The `[planner.params]` of the fPC planner.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FpcParams {
    /// Via-point candidates per colliding leg.
    pub samples: usize,
    /// Metres kept from every obstacle surface.
    pub clearance: f64,
    /// Candidate sampler seed.
    pub seed: u64,
    /// Basis file; `None` for the embedded default.
    pub basis: Option<PathBuf>,
    /// Via-point sampling box.
    pub workspace: Option<Workspace>,
    /// Try two via points when one is not enough.
    pub second_stage: bool,
    /// Poses per second of the arm rollout that checks candidates when the request describes
    /// the arm (`arm`); the rollout's clearance is continuous between poses.
    pub arm_check_rate_hz: f64,
    /// Hand-clear candidates per leg and search stage the arm is rolled out on before the
    /// search gives up.
    pub arm_candidates: usize,
}

impl Default for FpcParams {
    fn default() -> Self {
        Self {
            samples: 1000,
            clearance: 0.2,
            seed: 0,
            basis: None,
            workspace: None,
            second_stage: true,
            arm_check_rate_hz: 50.0,
            arm_candidates: 500,
        }
    }
}

impl FpcParams {
    fn validate(&self) -> Result<(), ParamError> {
        // Candidates are held in memory (a few dozen bytes each): bound them.
        if !(1..=10_000_000).contains(&self.samples) {
            return Err(ParamError::at(
                "samples",
                format!("{} is not accepted: expected a count between 1 and 10000000", self.samples),
            ));
        }
        let size = humotion_sdk::limits::OBSTACLE_SIZE;
        if !(self.clearance.is_finite() && (0.0..=size).contains(&self.clearance)) {
            return Err(ParamError::at(
                "clearance",
                format!("{} is not accepted: expected metres from 0 to {size:e}", self.clearance),
            ));
        }
        if !(self.arm_check_rate_hz.is_finite() && (1.0..=10_000.0).contains(&self.arm_check_rate_hz)) {
            return Err(ParamError::at(
                "arm_check_rate_hz",
                format!("{} is not accepted: expected hertz from 1 to 10000", self.arm_check_rate_hz),
            ));
        }
        if !(1..=1_000_000).contains(&self.arm_candidates) {
            return Err(ParamError::at(
                "arm_candidates",
                format!("{} is not accepted: expected a count from 1 to 1000000", self.arm_candidates),
            ));
        }
        let within = |x: f64| x.is_finite() && x.abs() <= humotion_sdk::limits::POSITION;
        if let Some(w) = &self.workspace
            && !(0..3).all(|d| within(w.min[d]) && within(w.max[d]) && w.min[d] <= w.max[d])
        {
            return Err(ParamError::at(
                "workspace",
                format!(
                    "min {:?} must be ≤ max {:?} on every axis, both within ±{:e} m",
                    w.min,
                    w.max,
                    humotion_sdk::limits::POSITION
                ),
            ));
        }
        Ok(())
    }
}

/// The fPC planner: a basis, its precomputed per-DoF models and the search settings.
#[derive(Debug)]
pub struct FpcPlanner {
    /// Position group, then (for a 6-DoF basis) the orientation group.
    groups: Vec<GroupModel>,
    settings: SearchSettings,
    basis_source: String,
    scratch: Scratch,
    compact: compact::CompactScratch,
    pieces: Vec<humotion_sdk::Piece>,
    /// The request's obstacles (those that stand still, when some move), rebuilt in place
    /// for every plan.
    obstacles: ObstacleSet,
    /// The request's moving obstacles as written, their motions, and their distance set.
    moving: (Vec<Obstacle>, Vec<ObstacleMotion>, ObstacleSet),
    arm_settings: ArmSettings,
    /// The last arm's rollout, kept across plans.
    arm: ArmCache,
}

impl FpcPlanner {
    /// Builds a planner on `basis` with `params` (the `basis` field of `params` is ignored).
    pub fn new(basis: &Basis, params: &FpcParams) -> Result<Self, ParamError> {
        params.validate()?;
        let mut models = Vec::with_capacity(basis.dof_count());
        if basis.components() != 5 {
            return Err(ParamError::at(
                "basis",
                format!(
                    "{}: the fPC planner needs exactly 5 components per DoF (paper eq. 8), the basis has {}",
                    basis.source(),
                    basis.components()
                ),
            ));
        }
        for d in 0..basis.dof_count() {
            let splines =
                basis.splines(d).map_err(|e| ParamError::at("basis", format!("{}: {e}", basis.source())))?;
            models.push(DofModel::new(&splines).map_err(|e| {
                ParamError::at(
                    "basis",
                    format!("{} DoF {}: {e}", basis.source(), humotion_basis::DOF_NAMES[d]),
                )
            })?);
        }
        let mut models = models.into_iter();
        let mut groups = Vec::with_capacity(2);
        while let (Some(a), Some(b), Some(c)) = (models.next(), models.next(), models.next()) {
            groups.push(GroupModel::new([a, b, c]));
        }
        Ok(Self {
            groups,
            settings: SearchSettings {
                samples: params.samples,
                clearance: params.clearance,
                seed: params.seed,
                workspace: params.workspace.map(|w| (w.min, w.max)),
                second_stage: params.second_stage,
            },
            basis_source: basis.source().to_owned(),
            scratch: Scratch::default(),
            compact: compact::CompactScratch::default(),
            pieces: Vec::new(),
            obstacles: ObstacleSet::default(),
            moving: Default::default(),
            arm_settings: ArmSettings {
                rate_hz: params.arm_check_rate_hz,
                candidates: params.arm_candidates,
            },
            arm: ArmCache::default(),
        })
    }

    /// The search settings in force.
    pub fn settings(&self) -> &SearchSettings {
        &self.settings
    }

    /// Rejects starts, goals and forced via points inside an obstacle or its clearance zone,
    /// naming the point and the obstacle.
    fn check_waypoints(&self, request: &PlanRequest, obstacles: &ObstacleSet) -> Result<(), PlanError> {
        let clearance = self.settings.clearance;
        if obstacles.is_empty() {
            return Ok(());
        }
        // Names are only built for a violation: a plan that passes allocates nothing here.
        let position = |p: &[f64; 6]| [p[0], p[1], p[2]];
        let ends = [("start", position(&request.start.position)), ("goal", position(&request.goal.position))];
        for (name, p) in ends {
            if let Some(message) = obstacles.violation(name, p, clearance) {
                return Err(PlanError::InvalidRequest(message));
            }
        }
        for (i, v) in request.via_points.iter().enumerate() {
            if obstacles.violation("via point", v.position, clearance).is_some() {
                let name = format!("via_points[{i}]");
                let message = obstacles.violation(&name, v.position, clearance).unwrap_or(name);
                return Err(PlanError::InvalidRequest(message));
            }
        }
        Ok(())
    }
}

impl FpcPlanner {
    /// [`Self::check_waypoints`] against obstacles that move: the start where they are at
    /// t = 0, each forced via point and the goal where they are when the hand is there.
    fn check_moving_waypoints(&self, request: &PlanRequest) -> Result<(), PlanError> {
        let clearance = self.settings.clearance;
        let position = |p: &[f64; 6]| [p[0], p[1], p[2]];
        let mut points = vec![("start".to_owned(), position(&request.start.position), 0.0)];
        points.extend(
            request
                .via_points
                .iter()
                .enumerate()
                .map(|(i, v)| (format!("via_points[{i}]"), v.position, v.time)),
        );
        points.push(("goal".to_owned(), position(&request.goal.position), request.duration));
        for (name, p, t) in points {
            let there = ObstacleSet::new(&request.obstacles_at(t)).map_err(PlanError::InvalidRequest)?;
            if let Some(message) = there.violation(&name, p, clearance) {
                return Err(PlanError::InvalidRequest(format!(
                    "{message}, where the obstacles are at t = {t} s"
                )));
            }
        }
        Ok(())
    }
}

impl Planner for FpcPlanner {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            orientation: self.groups.len() == 2,
            obstacles: true,
            via_points: true,
            exact_goal: true,
            moving_start: true,
            collision_free: true,
            arm: true,
            moving_obstacles: true,
        }
    }

    fn describe(&self) -> PlannerInfo {
        PlannerInfo {
            name: Self::NAME.into(),
            description: format!(
                "fPC planner on basis {} ({} DoFs), {} samples, clearance {} m",
                self.basis_source,
                3 * self.groups.len(),
                self.settings.samples,
                self.settings.clearance
            ),
            capabilities: self.capabilities(),
        }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        let path = self.search(request)?;
        let samples = output.allocate(request.sample_count())?;
        // The samples are the pieces' (`plan_pieces`) as the SDK's sampler writes them,
        // bit-identical between the two forms.
        compact::sample(&self.groups, request, &path, &mut self.pieces, &mut self.compact, samples)?;
        let (stage, via_points, candidates_evaluated) = self.scratch.recycle(path);
        Ok(PlanReport { stage, via_points, candidates_evaluated })
    }

    fn offers_pieces(&self) -> bool {
        true
    }

    /// The plan's exact cubic pieces: per leg and basis interval, with the orientation's
    /// re-expanded about the merged breaks where the position has several legs.
    fn plan_pieces(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn PieceBuffer,
    ) -> Result<PlanReport, PlanError> {
        let path = self.search(request)?;
        compact::compact(&self.groups, request, &path, output, &mut self.compact)?;
        let (stage, via_points, candidates_evaluated) = self.scratch.recycle(path);
        Ok(PlanReport { stage, via_points, candidates_evaluated })
    }
}

impl FpcPlanner {
    /// The via-point search of [`Planner::plan`]: the path, before it is sampled.
    fn search(&mut self, request: &PlanRequest) -> Result<plan::PlannedPath, PlanError> {
        self.can_service(request)?;
        if request.has_moving_obstacles() {
            return self.search_moving(request);
        }
        self.obstacles.rebuild(&request.obstacles).map_err(PlanError::InvalidRequest)?;
        let obstacles = &self.obstacles;
        self.check_waypoints(request, obstacles)?;
        let mut arm = ArmGate::new(&mut self.arm, &self.groups, request, self.arm_settings)?;
        plan::plan_path(
            &self.groups[0],
            request,
            (obstacles, None),
            &self.settings,
            &mut self.scratch,
            &mut arm,
        )
    }

    /// [`Self::search`] when some obstacles move: those that stand still take the usual
    /// checks, the others are checked where they are at every instant.
    fn search_moving(&mut self, request: &PlanRequest) -> Result<plan::PlannedPath, PlanError> {
        self.check_moving_waypoints(request)?;
        let (shapes, motions, set) = &mut self.moving;
        shapes.clear();
        motions.clear();
        let mut still = Vec::new();
        for (i, obstacle) in request.obstacles.iter().enumerate() {
            let motion = request.obstacle_motion(i);
            if motion.is_fixed() {
                still.push(obstacle.clone());
            } else {
                shapes.push(obstacle.clone());
                motions.push(motion.clone());
            }
        }
        self.obstacles.rebuild(&still).map_err(PlanError::InvalidRequest)?;
        set.rebuild(shapes).map_err(PlanError::InvalidRequest)?;
        let moving = plan::Moving { obstacles: shapes, set, motions };
        let mut arm = ArmGate::new(&mut self.arm, &self.groups, request, self.arm_settings)?;
        plan::plan_path(
            &self.groups[0],
            request,
            (&self.obstacles, Some(moving)),
            &self.settings,
            &mut self.scratch,
            &mut arm,
        )
    }
}

impl PlannerPlugin for FpcPlanner {
    const NAME: &'static str = "fpc";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn from_config(params_toml: &str, base_dir: &Path) -> Result<Self, ParamError> {
        let params: FpcParams = params::parse(params_toml)?;
        let basis = match &params.basis {
            Some(path) => {
                let path = if path.is_relative() { base_dir.join(path) } else { path.clone() };
                Basis::load(&path).map_err(|e| ParamError::at("basis", e.to_string()))?
            }
            None => {
                Basis::embedded_default().map_err(|e| ParamError::whole(format!("embedded basis: {e}")))?
            }
        };
        Self::new(&basis, &params)
    }
}

humotion_sdk::export_planner!(FpcPlanner);

#[cfg(test)]
mod tests {
    use super::*;
    use humotion_sdk::{Piece, Pieces, Sample};

    fn bits(samples: &[Sample]) -> Vec<u64> {
        let words = |s: &Sample| {
            let mut w = vec![s.t];
            w.extend(s.position.iter().chain(&s.velocity).chain(&s.acceleration));
            w
        };
        samples.iter().flat_map(words).map(f64::to_bits).collect()
    }

    /// A one-leg 6-DoF plan's samples written straight from its knots (`compact::sample` on
    /// a CPU with AVX2 and FMA) are its pieces' samples by the SDK's sampler, both builds,
    /// bit for bit: reaches from rest and from moving states (other active boundary terms
    /// per group, an orientation that starts at zero), durations and rates that put one to
    /// twenty samples in a piece or none in some, and sample counts of every remainder by 4
    /// (the times are divided four at a time: 501, 5001, 73, 5, 326, 4 and 7 samples, whose
    /// times before the last are 0, 0, 0, 0, 1, 3 and 2 more than a multiple of 4).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_one_leg_samples_from_the_knots_are_the_pieces_samples() {
        if !compact::fused::available() {
            eprintln!(
                "SKIPPED: this CPU has no AVX2 and FMA, so the fused one-leg sampler does not run here"
            );
            return;
        }
        let mut planner = FpcPlanner::from_config("", Path::new(".")).unwrap();
        let mut from_rest = PlanRequest::point_to_point([-0.3, 0.5, 0.3], [0.3, -0.5, -0.3], 5.0, 100.0);
        from_rest.dof_count = 6;
        from_rest.start.position[3..].copy_from_slice(&[0.1, -0.2, 0.3]);
        from_rest.goal.position[3..].copy_from_slice(&[-0.4, 0.5, 0.9]);
        let mut moving = from_rest.clone();
        moving.start.velocity[..6].copy_from_slice(&[0.1, -0.05, 0.2, 0.3, 0.0, -0.1]);
        moving.goal.acceleration[..6].copy_from_slice(&[0.0, 0.4, -0.2, 0.0, 0.0, 0.5]);
        let mut orientation_at_zero = from_rest.clone();
        orientation_at_zero.start.position[3..6].fill(0.0);
        let (mut pieces, mut reference_pieces): (Vec<Piece>, Vec<Piece>) = (Vec::new(), Vec::new());
        let mut scratch = compact::CompactScratch::default();
        let mut checked = 0;
        for base in [from_rest, moving, orientation_at_zero] {
            for (duration, rate_hz) in
                [(5.0, 100.0), (5.0, 1000.0), (2.37, 30.0), (0.5, 7.3), (1.3, 250.0), (4.0, 0.75), (1.5, 4.0)]
            {
                let mut request = base.clone();
                (request.duration, request.rate_hz) = (duration, rate_hz);
                let path = planner.search(&request).unwrap();
                assert_eq!(path.segments.len(), 1, "a direct plan");
                let count = request.sample_count();
                let mut fused = vec![Sample::default(); count];
                compact::sample(&planner.groups, &request, &path, &mut pieces, &mut scratch, &mut fused)
                    .unwrap();
                compact::compact(&planner.groups, &request, &path, &mut reference_pieces, &mut scratch)
                    .unwrap();
                let view = Pieces::new(6, &reference_pieces, duration).unwrap();
                let (mut vector, mut portable) =
                    (vec![Sample::default(); count], vec![Sample::default(); count]);
                view.sample_into(rate_hz, &mut vector);
                view.sample_into_portable(rate_hz, &mut portable);
                let case = format!("{duration} s at {rate_hz} Hz, {count} samples");
                assert_eq!(bits(&fused), bits(&vector), "{case}: against the SDK's vector sampler");
                assert_eq!(bits(&fused), bits(&portable), "{case}: against the SDK's portable sampler");
                assert_eq!(fused.last().unwrap().t, duration);
                checked += count;
            }
        }
        assert!(checked > 3 * 5000);
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_kernels_are_bit_identical_to_the_portable_ones() {
        if !model::kernels::has_avx2() {
            return;
        }
        let planner = FpcPlanner::from_config("", Path::new(".")).unwrap();
        let group = &planner.groups[0];
        let weights: [[f64; 4]; 6] =
            std::array::from_fn(|j| [0.3 * j as f64 - 0.7, 1.1, -0.2 * j as f64, 0.0]);
        let mut simd = Vec::new();
        group.combine_knots(&weights, &mut simd);
        for (k, knot) in simd.iter().enumerate() {
            let portable = group.combine_knot(&weights, k);
            assert_eq!(knot[0][..3], portable[0][..3], "knot {k} values");
            assert_eq!(knot[1][..3], portable[1][..3], "knot {k} moments");
        }
        for (k, u) in [(0, 0.0), (17, 0.37), (254, 1.0)] {
            let mut a = Sample::default();
            model::write_between(&mut a, 3, (&simd[k], &simd[k + 1]), u, 255.0, 0.4);
            let [x, dx, ddx] =
                model::evaluate_lanes(&model::interval_coefficients(&simd[k], &simd[k + 1]), u, 255.0);
            for d in 0..3 {
                assert_eq!(a.position[3 + d], x[d]);
                assert_eq!(a.velocity[3 + d], dx[d] * 0.4);
                assert_eq!(a.acceleration[3 + d], ddx[d] * 0.4 * 0.4);
            }
        }
    }
}
