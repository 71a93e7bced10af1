//! # humotion-fpca
//!
//! Offline tooling that makes fPC bases; nothing a planner needs at run time (that is
//! `humotion-basis`), so planner plugins do not link it:
//! - [`fpca::extract`]: functional principal component analysis of recorded trajectories
//!   ([`humotion_basis::Recording`]) into a [`humotion_basis::Basis`].
//! - [`synthetic::ReachModel`]: the seeded model of human reaching behind the embedded
//!   default basis (`humotion synth-reaches` + `humotion fpca` rebuild it).
//!
//! ```
//! use humotion_fpca::{fpca, synthetic::ReachModel};
//! let reaches = ReachModel::default().generate(40, 7);
//! let extraction = fpca::extract(&reaches, 3, 64, 0.0).unwrap();
//! assert_eq!(extraction.basis.components(), 3);
//! assert!(extraction.explained.iter().all(|dof| dof.iter().sum::<f64>() <= 1.0 + 1e-12));
//! ```
#![deny(missing_docs)]

pub mod fpca;
pub mod synthetic;
