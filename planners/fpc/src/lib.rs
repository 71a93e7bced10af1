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

pub mod model;
pub mod plan;

use std::path::{Path, PathBuf};

use humotion_basis::Basis;
use humotion_geometry::ObstacleSet;
use humotion_sdk::{
    Capabilities, PlanError, PlanReport, PlanRequest, Planner, PlannerInfo, PlannerPlugin, SampleBuffer,
};
use serde::Deserialize;

use crate::model::{DofModel, GroupModel};
use crate::plan::{SamplingScratch, Scratch, SearchSettings};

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
}

impl Default for FpcParams {
    fn default() -> Self {
        Self { samples: 1000, clearance: 0.2, seed: 0, basis: None, workspace: None, second_stage: true }
    }
}

impl FpcParams {
    fn validate(&self) -> Result<(), String> {
        if self.samples == 0 {
            return Err("samples must be at least 1".into());
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(format!("clearance must be a finite number of metres ≥ 0, got {}", self.clearance));
        }
        if let Some(w) = &self.workspace
            && !(0..3).all(|d| w.min[d].is_finite() && w.max[d].is_finite() && w.min[d] <= w.max[d])
        {
            return Err(format!(
                "workspace min {:?} must be finite and ≤ max {:?} on every axis",
                w.min, w.max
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
    sampling: SamplingScratch,
}

impl FpcPlanner {
    /// Builds a planner on `basis` with `params` (the `basis` field of `params` is ignored).
    pub fn new(basis: &Basis, params: &FpcParams) -> Result<Self, String> {
        params.validate()?;
        let mut models = Vec::with_capacity(basis.dof_count());
        if basis.components() != 5 {
            return Err(format!(
                "basis {}: the fPC planner needs exactly 5 components per DoF (paper eq. 8), the basis has {}",
                basis.source(),
                basis.components()
            ));
        }
        for d in 0..basis.dof_count() {
            let splines = basis.splines(d).map_err(|e| format!("basis {}: {e}", basis.source()))?;
            models.push(DofModel::new(&splines).map_err(|e| {
                format!("basis {} DoF {}: {e}", basis.source(), humotion_basis::DOF_NAMES[d])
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
            sampling: SamplingScratch::default(),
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
        let mut points =
            vec![("start".to_owned(), request.start.position), ("goal".to_owned(), request.goal.position)];
        for (i, v) in request.via_points.iter().enumerate() {
            points.push((
                format!("via_points[{i}]"),
                [v.position[0], v.position[1], v.position[2], 0.0, 0.0, 0.0],
            ));
        }
        for (name, p) in points {
            let p = [p[0], p[1], p[2]];
            let (d, Some(index)) = obstacles.signed_distance(p) else { continue };
            if d < 0.0 {
                return Err(PlanError::InvalidRequest(format!(
                    "{name} {p:?} lies inside obstacles[{index}] ({:.4} m deep)",
                    -d
                )));
            }
            if d < clearance {
                return Err(PlanError::InvalidRequest(format!(
                    "{name} {p:?} is {d:.4} m from obstacles[{index}], inside the clearance of {clearance} m"
                )));
            }
        }
        Ok(())
    }
}

impl Planner for FpcPlanner {
    fn describe(&self) -> PlannerInfo {
        PlannerInfo {
            name: Self::NAME.into(),
            version: Self::VERSION.into(),
            description: format!(
                "fPC planner on basis {} ({} DoFs), {} samples, clearance {} m",
                self.basis_source,
                3 * self.groups.len(),
                self.settings.samples,
                self.settings.clearance
            ),
            capabilities: Capabilities {
                orientation: self.groups.len() == 2,
                obstacles: true,
                via_points: true,
                exact_goal: true,
                moving_start: true,
            },
        }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        self.can_service(request)?;
        let obstacles = ObstacleSet::new(&request.obstacles).map_err(PlanError::InvalidRequest)?;
        self.check_waypoints(request, &obstacles)?;
        let path = plan::plan_path(&self.groups[0], request, &obstacles, &self.settings, &mut self.scratch)?;
        let samples = output.allocate(request.sample_count())?;
        plan::sample(&self.groups, request, &path, samples, &mut self.sampling);
        Ok(PlanReport {
            stage: path.stage,
            via_points: path.via_points,
            candidates_evaluated: path.candidates_evaluated,
        })
    }
}

impl PlannerPlugin for FpcPlanner {
    const NAME: &'static str = "fpc";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn from_config(params_toml: &str, base_dir: &Path) -> Result<Self, String> {
        let params: FpcParams = toml::from_str(params_toml).map_err(|e| e.message().to_owned())?;
        let basis = match &params.basis {
            Some(path) => {
                let path = if path.is_relative() { base_dir.join(path) } else { path.clone() };
                Basis::load(&path).map_err(|e| format!("basis: {e}"))?
            }
            None => Basis::embedded_default().map_err(|e| format!("embedded basis: {e}"))?,
        };
        Self::new(&basis, &params)
    }
}

humotion_sdk::export_planner!(FpcPlanner);
