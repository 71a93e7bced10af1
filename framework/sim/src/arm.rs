//! The simulated robot: its model, rest posture and link capsules, and the same arm as a
//! planner is told of it (`humotion_sdk::ArmDescription`).

use humotion_model::{Chain, Frame};

use crate::SimError;

/// Rest posture of the default arm (rad): seated, upper arm slightly forward and out, elbow
/// flexed 80°, forearm neutral, the hand resting forward of the belly, the start posture of
/// every recorded movement.
pub const HUMAN_REST_POSTURE: [f64; 7] = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];

/// An arm link as a capsule between two link frames' origins.
#[derive(Debug, Clone, PartialEq)]
pub struct Capsule {
    /// Name in outputs (`upper_arm`).
    pub name: String,
    /// Link whose frame origin is one end.
    pub from: String,
    /// Link whose frame origin is the other end.
    pub to: String,
    /// Radius (m).
    pub radius: f64,
}

/// The simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSpec {
    /// URDF text.
    pub urdf: String,
    /// Base link (the planners' frame).
    pub base_link: String,
    /// Hand link (follows the trajectory).
    pub tip_link: String,
    /// Rest posture (one value per joint).
    pub rest_posture: Vec<f64>,
    /// Link capsules for collision checks.
    pub capsules: Vec<Capsule>,
}

impl ArmSpec {
    /// humotion's default arm: the de Leva 7-DoF right arm, with capsule radii from typical
    /// adult male limb circumferences (upper arm 0.31 m → r 0.05; forearm 0.25 m → r 0.04)
    /// and half the hand breadth (0.085 m → r 0.04).
    pub fn human() -> Self {
        let capsule = |name: &str, from: &str, to: &str, radius: f64| Capsule {
            name: name.into(),
            from: from.into(),
            to: to.into(),
            radius,
        };
        Self {
            urdf: humotion_model::HUMAN_ARM_URDF.into(),
            base_link: "chest".into(),
            tip_link: "hand".into(),
            rest_posture: HUMAN_REST_POSTURE.to_vec(),
            capsules: vec![
                capsule("upper_arm", "upper_arm", "elbow_link", 0.05),
                capsule("forearm", "forearm", "wrist_link", 0.04),
                capsule("hand", "hand_link", "hand", 0.04),
            ],
        }
    }
}

/// Each capsule's name, end frames and radius on `chain`, or which capsule is unusable.
pub(crate) fn resolve_capsules(
    chain: &Chain,
    capsules: &[Capsule],
) -> Result<Vec<(String, Frame, Frame, f64)>, SimError> {
    capsules
        .iter()
        .map(|c| {
            let frame = |link: &str| {
                chain.frame(link).map_err(|e| SimError::Arm(format!("capsule `{}`: {e}", c.name)))
            };
            if !(c.radius.is_finite() && c.radius >= 0.0) {
                return Err(SimError::Arm(format!(
                    "capsule `{}`: radius {} is not a length ≥ 0",
                    c.name, c.radius
                )));
            }
            Ok((c.name.clone(), frame(&c.from)?, frame(&c.to)?, c.radius))
        })
        .collect()
}

impl ArmSpec {
    /// The arm as a planner sees it ([`humotion_sdk::PlanRequest::arm`]), starting in
    /// `start_posture`, its links keeping `link_clearance` from obstacles.
    pub fn describe(&self, start_posture: Vec<f64>, link_clearance: f64) -> humotion_sdk::ArmDescription {
        humotion_sdk::ArmDescription {
            urdf: self.urdf.clone(),
            base_link: self.base_link.clone(),
            tip_link: self.tip_link.clone(),
            start_posture,
            rest_posture: self.rest_posture.clone(),
            capsules: self
                .capsules
                .iter()
                .map(|c| humotion_sdk::LinkCapsule {
                    name: c.name.clone(),
                    from: c.from.clone(),
                    to: c.to.clone(),
                    radius: c.radius,
                })
                .collect(),
            link_clearance,
        }
    }

    /// The arm a request describes (its model, rest posture and capsules).
    pub fn from_description(arm: &humotion_sdk::ArmDescription) -> Self {
        Self {
            urdf: arm.urdf.clone(),
            base_link: arm.base_link.clone(),
            tip_link: arm.tip_link.clone(),
            rest_posture: arm.rest_posture.clone(),
            capsules: arm
                .capsules
                .iter()
                .map(|c| Capsule {
                    name: c.name.clone(),
                    from: c.from.clone(),
                    to: c.to.clone(),
                    radius: c.radius,
                })
                .collect(),
        }
    }
}
