//! The arm a plan is for: what a planner needs to keep the executing arm's links, not only
//! the hand, clear of obstacles ([`PlanRequest::arm`](crate::PlanRequest::arm)).
//!
//! It is the robot model (URDF text, base and hand links), the posture it will be in when
//! the motion starts, the rest posture its redundancy is pulled towards, and the capsules
//! around its links that the executing side checks. A planner that claims
//! [`Capabilities::arm`](crate::Capabilities::arm) rejects candidate hand trajectories
//! along which a link would come within [`ArmDescription::link_clearance`] of an obstacle.

use crate::types::{RequestError, limits};

/// A link of the arm as a capsule: every point within `radius` of the segment between two
/// link frames' origins.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCapsule {
    /// Name in messages and outputs (`forearm`).
    pub name: String,
    /// Link whose frame origin is one end of the axis.
    pub from: String,
    /// Link whose frame origin is the other end.
    pub to: String,
    /// Radius (m), ≥ 0.
    pub radius: f64,
}

/// The executing arm, as a planner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDescription {
    /// URDF text of the robot.
    pub urdf: String,
    /// Base link: the frame the request's positions are in.
    pub base_link: String,
    /// Hand link: the frame that follows the trajectory.
    pub tip_link: String,
    /// Joint positions when the motion starts (rad or m), one per joint from base to hand.
    pub start_posture: Vec<f64>,
    /// Rest posture the redundancy is pulled towards (rad or m).
    pub rest_posture: Vec<f64>,
    /// The link capsules checked against the obstacles.
    pub capsules: Vec<LinkCapsule>,
    /// Margin every capsule keeps from every obstacle surface (m), ≥ 0.
    pub link_clearance: f64,
}

/// Most joints an arm may have.
pub const MAX_ARM_JOINTS: usize = 64;
/// Most capsules an arm may have.
pub const MAX_ARM_CAPSULES: usize = 256;
/// Largest URDF text (bytes).
pub const MAX_URDF_BYTES: usize = 16 << 20;

impl ArmDescription {
    /// Checks the shape of the description (the URDF itself is the planner's to parse). The
    /// error's field is relative to the arm (`start_posture[2]`, `capsules[1].radius`).
    pub fn validate(&self) -> Result<(), RequestError> {
        if self.urdf.is_empty() || self.urdf.len() > MAX_URDF_BYTES {
            return Err(RequestError::new(
                "urdf",
                format!("{} bytes: expected URDF text of 1 to {MAX_URDF_BYTES} bytes", self.urdf.len()),
            ));
        }
        for (field, name) in [("base_link", &self.base_link), ("tip_link", &self.tip_link)] {
            if name.is_empty() {
                return Err(RequestError::new(field, "expected a link name"));
            }
        }
        let joints = self.start_posture.len();
        if joints == 0 || joints > MAX_ARM_JOINTS {
            return Err(RequestError::new(
                "start_posture",
                format!("{joints} joints: expected 1 to {MAX_ARM_JOINTS}"),
            ));
        }
        if self.rest_posture.len() != joints {
            return Err(RequestError::new(
                "rest_posture",
                format!("{} values; the start posture has {joints}", self.rest_posture.len()),
            ));
        }
        for (field, values) in [("start_posture", &self.start_posture), ("rest_posture", &self.rest_posture)]
        {
            if let Some(i) = values.iter().position(|v| !v.is_finite() || v.abs() > limits::POSITION) {
                return Err(RequestError::new(
                    format!("{field}[{i}]"),
                    format!("{} is not accepted: expected a finite joint position", values[i]),
                ));
            }
        }
        if self.capsules.is_empty() || self.capsules.len() > MAX_ARM_CAPSULES {
            return Err(RequestError::new(
                "capsules",
                format!("{} capsules: expected 1 to {MAX_ARM_CAPSULES}", self.capsules.len()),
            ));
        }
        for (i, c) in self.capsules.iter().enumerate() {
            if c.from.is_empty() || c.to.is_empty() {
                return Err(RequestError::new(
                    format!("capsules[{i}]"),
                    "expected `from` and `to` link names",
                ));
            }
            if !(c.radius.is_finite() && (0.0..=limits::OBSTACLE_SIZE).contains(&c.radius)) {
                return Err(RequestError::new(
                    format!("capsules[{i}].radius"),
                    format!("{} is not accepted: expected a length in metres ≥ 0", c.radius),
                ));
            }
        }
        if !(self.link_clearance.is_finite() && (0.0..=limits::OBSTACLE_SIZE).contains(&self.link_clearance))
        {
            return Err(RequestError::new(
                "link_clearance",
                format!("{} is not accepted: expected a length in metres ≥ 0", self.link_clearance),
            ));
        }
        Ok(())
    }
}
