//! # humotion-model
//!
//! Kinematics and rigid-body dynamics of serial robot chains loaded from URDF, for the arm
//! simulator and the controller plugins.
//!
//! - [`Chain`]: joints (revolute, continuous, prismatic) with limits, and rigid bodies with
//!   every fixed link folded in, extracted from a URDF between a base and a tip link.
//! - [`Workspace`]: every buffer an algorithm writes, allocated once; nothing allocates per
//!   control step.
//! - Algorithms on a chain and a workspace: forward kinematics of any link ([`Chain::frame_pose`]),
//!   the geometric Jacobian, J̇q̇, inverse dynamics by recursive Newton-Euler, the mass matrix
//!   by the composite-rigid-body algorithm, Coriolis/centrifugal and gravity torques, the
//!   Christoffel-consistent Coriolis matrix, forward dynamics, energies, and an
//!   inverse-kinematics solve for an initial posture ([`Chain::inverse_kinematics`]).
//! - [`human_arm`]: humotion's default 7-DoF human arm (de Leva 1996 anthropometrics),
//!   based at the chest centre like the planners' basis.
//!
//! ```
//! use humotion_model::{Workspace, human_arm};
//! let arm = human_arm();
//! let mut ws = Workspace::new(&arm);
//! let q = [0.0; 7];
//! arm.update(&mut ws, &q, &[0.0; 7]).unwrap();
//! // Hanging straight down, the hand is one arm's length below the shoulder.
//! let hand = arm.frame_pose(&ws, &arm.tip());
//! assert!((hand.translation.z - (0.10 - 0.2817 - 0.2689 - 0.0862)).abs() < 1e-12);
//! // Holding the arm still takes torque at the shoulder only once it is raised.
//! let mut g = [0.0; 7];
//! arm.gravity_torques(&mut ws, &mut g);
//! assert!(g[0].abs() < 1e-9);
//! ```
#![deny(missing_docs)]

mod chain;
mod dynamics;
mod ik;
mod ldlt;
mod simd;
mod trig;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

pub use chain::{Body, Chain, Frame, Joint, JointKind};
pub use dynamics::Workspace;
pub use ik::{IkOptions, pose_error};
pub use ldlt::LdltFactor;
pub use nalgebra;

/// URDF text of humotion's default arm (`robots/human_arm.urdf`; sources in its header).
pub const HUMAN_ARM_URDF: &str = include_str!("../robots/human_arm.urdf");

/// Errors of model loading and of the algorithms' input checks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The URDF text could not be parsed.
    #[error("URDF: {0}")]
    Parse(String),
    /// The URDF does not form a usable serial chain.
    #[error("URDF: {0}")]
    Structure(String),
    /// A link name that the URDF does not define (or that is not on the chain).
    #[error("URDF: no link `{0}` on the chain")]
    UnknownLink(String),
    /// Physically impossible inertial parameters.
    #[error("URDF: link `{link}`: {reason}")]
    Inertia {
        /// The link.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// An argument of the wrong size.
    #[error("{0}")]
    Dimension(String),
    /// A NaN or infinite input.
    #[error("{0}")]
    NotFinite(String),
    /// The mass matrix could not be factored.
    #[error("{0}")]
    Singular(String),
    /// Inverse kinematics did not reach the target.
    #[error(
        "inverse kinematics did not reach the target pose within the joint limits (remaining error {position_error:.4} m, {orientation_error:.4} rad)"
    )]
    Unreachable {
        /// Remaining position error (m).
        position_error: f64,
        /// Remaining orientation error (rad).
        orientation_error: f64,
    },
}

impl ModelError {
    /// Prefixes a parse or structure error with the file it came from.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            ModelError::Parse(m) => ModelError::Parse(format!("{}: {m}", path.display())),
            ModelError::Structure(m) => ModelError::Structure(format!("{}: {m}", path.display())),
            other => other,
        }
    }
}

/// humotion's default arm: 7 DoFs, base `chest`, tip `hand`. Infallible: the embedded URDF
/// is checked by the tests.
pub fn human_arm() -> Chain {
    match Chain::from_urdf_str(HUMAN_ARM_URDF, Some("chest"), Some("hand")) {
        Ok(chain) => chain,
        // The embedded file is fixed at compile time and parsed by every test run.
        Err(e) => unreachable!("embedded human arm URDF is invalid: {e}"),
    }
}

/// Orientation as fixed-axis roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)), the
/// convention of humotion's hand-orientation DoFs.
pub fn rpy_of(rotation: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = rotation.euler_angles();
    [r, p, y]
}

/// The maps from roll, pitch, yaw rates to angular velocity, for the convention of
/// [`rpy_of`]: ω = E(rpy) ṙpy (world frame), and Ė ṙpy, so that the angular acceleration
/// is α = E r̈py + Ė ṙpy. Returns (E, Ė ṙpy) at `rpy` with rates `rate`.
pub fn rpy_rate_maps(rpy: [f64; 3], rate: [f64; 3]) -> (Matrix3<f64>, Vector3<f64>) {
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let e = Matrix3::new(cy * cp, -sy, 0.0, sy * cp, cy, 0.0, -sp, 0.0, 1.0);
    let (dr, dp, dy) = (rate[0], rate[1], rate[2]);
    let column_roll_dot = Vector3::new(-sy * dy * cp - cy * sp * dp, cy * dy * cp - sy * sp * dp, -cp * dp);
    let column_pitch_dot = Vector3::new(-cy * dy, -sy * dy, 0.0);
    (e, column_roll_dot * dr + column_pitch_dot * dp)
}

/// A pose from a position and roll, pitch, yaw.
pub fn pose_from_rpy(position: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_rates_map_to_the_angular_velocity_and_acceleration_of_the_rotation() {
        // φ(t) = φ0 + φ1 t + φ2 t²/2: ω from the rotation's change, α from ω's.
        let (phi0, phi1, phi2) = ([0.3, -0.7, 1.9], [0.8, -1.3, 0.4], [-2.0, 0.5, 1.5]);
        let at = |t: f64| std::array::from_fn::<f64, 3, _>(|i| phi0[i] + phi1[i] * t + phi2[i] * t * t / 2.0);
        let rate = |t: f64| std::array::from_fn::<f64, 3, _>(|i| phi1[i] + phi2[i] * t);
        let omega = |t: f64| {
            let (e, _) = rpy_rate_maps(at(t), rate(t));
            e * Vector3::from(rate(t))
        };
        let h = 1e-6;
        let rotation = |t: f64| UnitQuaternion::from_euler_angles(at(t)[0], at(t)[1], at(t)[2]);
        let numeric = (rotation(h) * rotation(-h).inverse()).scaled_axis() / (2.0 * h);
        assert!((numeric - omega(0.0)).norm() < 1e-8, "{numeric} vs {}", omega(0.0));
        let (e, e_dot_rate) = rpy_rate_maps(at(0.0), rate(0.0));
        let alpha = e * Vector3::from(phi2) + e_dot_rate;
        let numeric = (omega(h) - omega(-h)) / (2.0 * h);
        assert!((numeric - alpha).norm() < 1e-7, "{numeric} vs {alpha}");
    }
}
