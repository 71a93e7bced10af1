//! # humotion-sdk
//!
//! What a planner plugin author depends on, and nothing more: the plain-data request and
//! trajectory types ([`PlanRequest`], [`Sample`], [`Obstacle`]), the safe [`Planner`] trait,
//! the versioned C ABI ([`abi`]) and the [`export_planner!`] macro that generates the C shims.
//!
//! A plugin implements [`Planner`] and [`PlannerPlugin`] and calls `export_planner!` once;
//! the host loads the resulting `cdylib` and sees the same [`Planner`] trait. Controller
//! plugins do the same with [`Controller`], [`ControllerPlugin`] and [`export_controller!`].
//!
//! A plugin crate depends on this one by path (`humotion-sdk = { path =
//! "…/humotion/framework/sdk" }`; it is not on crates.io), is built as `crate-type =
//! ["cdylib", "rlib"]` with `[lib] name = "humotion_NAME"` (the host finds plugin `NAME` as
//! `libhumotion_NAME.so`, see [`naming`]), parses its parameters with [`params::parse`],
//! and is checked with `humotion check-plugin` on the built library. The guide is
//! `docs/plugins.md` in the repository; `templates/planner-plugin` and
//! `templates/controller-plugin` are complete crates to start from, and
//! `include/humotion_plugin.h` is the same ABI for C.
//!
//! ```
//! use humotion_sdk::{PlanError, PlanReport, PlanRequest, Planner, PlannerInfo, SampleBuffer};
//!
//! /// Moves in a straight line at constant speed (a toy, not human-like).
//! struct Linear;
//!
//! impl Planner for Linear {
//!     fn describe(&self) -> PlannerInfo {
//!         PlannerInfo { name: "linear".into(), ..PlannerInfo::default() }
//!     }
//!     fn plan(&mut self, req: &PlanRequest, out: &mut dyn SampleBuffer) -> Result<PlanReport, PlanError> {
//!         let n = req.sample_count();
//!         let samples = out.allocate(n)?;
//!         for (i, s) in samples.iter_mut().enumerate() {
//!             s.t = req.sample_time(i, n);
//!             let u = s.t / req.duration;
//!             for d in 0..req.dof_count {
//!                 let (a, b) = (req.start.position[d], req.goal.position[d]);
//!                 s.position[d] = a + u * (b - a);
//!                 s.velocity[d] = (b - a) / req.duration;
//!             }
//!         }
//!         Ok(PlanReport::default())
//!     }
//! }
//!
//! let req = PlanRequest::point_to_point([0.0; 3], [0.3, 0.0, 0.0], 1.0, 10.0);
//! let mut samples = Vec::new();
//! Linear.plan(&req, &mut samples).unwrap();
//! assert_eq!(samples.len(), 11);
//! assert_eq!(samples[10].position[0], 0.3);
//! ```
#![deny(missing_docs)]

pub mod abi;
mod arm;
mod controller;
pub mod export;
pub mod files;
mod motion;
pub mod naming;
pub mod panics;
pub mod params;
mod piecewise;
mod planner;
mod types;

pub use arm::{ArmDescription, LinkCapsule, MAX_ARM_CAPSULES, MAX_ARM_JOINTS, MAX_URDF_BYTES};
pub use controller::{
    ControlError, ControlInput, Controller, ControllerInfo, ControllerPlugin, ControllerSetup, JointState,
};
pub use motion::{MotionKnot, ObstacleMotion, ObstacleState};
pub use params::ParamError;
pub use piecewise::{Piece, Pieces, PiecewiseCubic, PiecewiseError};
pub use planner::{Capabilities, PieceBuffer, PlanError, Planner, PlannerInfo, PlannerPlugin, SampleBuffer};
pub use types::{
    BoundaryState, MAX_DOFS, Obstacle, PlanReport, PlanRequest, PlanStage, RequestError, Sample, Trajectory,
    ViaPoint, limits,
};
