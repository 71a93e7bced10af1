//! # humotion-basis
//!
//! Functional bases of human hand motion for the fPC planner:
//! - [`Basis`]: per-DoF mean trajectory S0 and components S1..Sk on a normalised-time grid,
//!   loaded from the published MAT-file ([`Basis::from_mat_bytes`], millimetres converted to
//!   metres) or humotion's text format ([`Basis::from_text`], [`Basis::to_text`]).
//! - [`CubicSpline`]: the not-a-knot cubic interpolant that turns grid samples into a
//!   continuous, twice-differentiable function.
//! - [`Recording`]: recorded trajectories in CSV (`t,x,y,z[,roll,pitch,yaw]`), the input of
//!   fPCA and of the DMP's demonstration.
//! - [`Basis::embedded_default`]: the embedded default basis. It is synthetic (made by the
//!   `humotion-fpca` crate's reach model and fPCA, offline tooling that planners do not
//!   link); load the published human basis for the paper's behaviour.
//!
//! ```
//! use humotion_basis::Basis;
//! let basis = Basis::embedded_default().unwrap();
//! assert_eq!((basis.dof_count(), basis.components(), basis.samples()), (6, 5, 256));
//! let s0_x = &basis.splines(0).unwrap()[0];
//! let [value, rate, _] = s0_x.evaluate(0.5);
//! assert!(value.is_finite() && rate.is_finite());
//! ```
#![deny(missing_docs)]

mod basis;
pub mod mat;
mod recording;
mod spline;

pub use basis::{Basis, BasisError, DEFAULT_BASIS_TEXT, DOF_NAMES, DofBasis};
pub use recording::{POSITION_COLUMNS, Recording, RecordingError};
pub use spline::{CubicSpline, evaluate_local};
