//! The controller's parameters (`[controller.params]`): gains, repulsion points and links,
//! the null-space projector and the joint-limit bounds, with their defaults and checks.

use humotion_sdk::ParamError;
use serde::Deserialize;

/// Which null-space projector shapes τ_obs + τ_posture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NullSpace {
    /// Nᵀ = I − Jᵀ J̄ᵀ: null-space torques never accelerate the hand (default).
    #[default]
    DynamicallyConsistent,
    /// The paper's P = I − J Jᵀ (for comparison; it disturbs the hand).
    Paper,
}

/// A point of the arm that obstacles repel: a link frame and an offset in it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RepulsionPoint {
    /// URDF link name.
    pub link: String,
    /// Offset in the link frame (m).
    #[serde(default)]
    pub offset: [f64; 3],
}

/// A link segment that obstacles repel at its closest point: the axis between two link
/// frames' origins, with the link's radius.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RepulsionLink {
    /// Link whose frame origin is one end of the axis.
    pub from: String,
    /// Link whose frame origin is the other end.
    pub to: String,
    /// The link's radius (m): distances are from its surface.
    pub radius: f64,
}

/// `[controller.params]` of the computed-torque plugin.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// K_p on the hand position (1/s²).
    pub position_stiffness: f64,
    /// K_d on the hand velocity (1/s).
    pub position_damping: f64,
    /// K_p on the hand orientation (1/s²).
    pub orientation_stiffness: f64,
    /// K_d on the hand angular velocity (1/s).
    pub orientation_damping: f64,
    /// Joint stiffness towards the rest posture, eq. 17 (N·m/rad).
    pub posture_stiffness: f64,
    /// Joint damping of eq. 17 (N·m·s/rad).
    pub posture_damping: f64,
    /// When the input carries a posture reference ([`humotion_sdk::ControlInput::posture_reference`]), it
    /// replaces eq. 17: a null-space acceleration K (q_ref − q) + D (q̇_ref − q̇), q̇_ref the
    /// reference's change over the last period. K here (1/s²).
    pub posture_reference_stiffness: f64,
    /// D of the posture reference (1/s; 2√K is critical damping).
    pub posture_reference_damping: f64,
    /// Gain k of the repulsive force F = k (x − x_obs)/‖x − x_obs‖ · 1/d, eq. 16 (N·m);
    /// the paper's force is k = 1. Zero switches repulsion off.
    pub repulsion_gain: f64,
    /// Points repelled by obstacles; by default the human arm's mid upper arm, elbow and
    /// mid forearm (eq. 15).
    pub repulsion_points: Vec<RepulsionPoint>,
    /// Links repelled at their closest point to every obstacle within `influence_distance`
    /// (several moving control points along the arm, Khatib 1986), with the force
    /// `link_repulsion_gain · (1 − d/ρ)²` along the obstacle's outward direction, which
    /// vanishes smoothly at ρ (distance-scaled, Flacco et al. 2012), and a damping
    /// `link_repulsion_damping` on the approach speed. By default the human arm's upper arm
    /// and forearm, with the simulator's capsule radii.
    pub repulsion_links: Vec<RepulsionLink>,
    /// Influence distance ρ of the link repulsion (m, from the link surface).
    pub influence_distance: f64,
    /// Link repulsion force at contact (N). Zero switches it off.
    pub link_repulsion_gain: f64,
    /// Damping of the link's approach speed within the influence distance (N·s/m).
    pub link_repulsion_damping: f64,
    /// Null-space projector.
    pub null_space: NullSpace,
    /// Tikhonov damping added to J M⁻¹ Jᵀ (of each task level) before inversion: keeps the
    /// accelerations bounded near singular postures.
    pub singularity_damping: f64,
    /// Keep every joint inside its URDF limits (with the dynamically consistent null
    /// space): the joint accelerations are bounded so that no joint passes
    /// `limit - limit_margin`, and the other joints take over the hand's task.
    pub joint_limits: bool,
    /// How far inside its limits a joint is held (rad or m).
    pub limit_margin: f64,
    /// Look-ahead of the acceleration bounds (s): the longer, the earlier a joint slows.
    pub limit_horizon: f64,
    /// Deceleration a joint is assumed to manage when it brakes for a limit (rad/s²).
    pub limit_deceleration: f64,
    /// Shift each joint's acceleration bounds by the difference between the acceleration
    /// commanded at the last update and the one the arm took since (from the two
    /// velocities), limited to ±`limit_deceleration`. A torque held over a period, or a
    /// model that is not the arm's, does not give the commanded acceleration exactly; near
    /// the shoulder's coordinate singularity (abduction 90°, where the mass matrix has an
    /// eigenvalue of only the intermediate links' 1e-4 kg·m²) the difference reached
    /// 3 rad/s² for a held joint, which then crept 0.018 rad past its limit under
    /// bounds it never left. With the shift the held joint stops at its margin.
    pub limit_feedback: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            // ω_n = 20 rad/s, critically damped: tracks a human reach (peak accelerations of
            // a few m/s²) to well under a millimetre.
            position_stiffness: 400.0,
            position_damping: 40.0,
            orientation_stiffness: 400.0,
            orientation_damping: 40.0,
            posture_stiffness: 2.0,
            posture_damping: 0.5,
            // ω_n = 20 rad/s, critically damped, as the hand: the elbow keeps to the planned
            // posture to a few millimetres (at 10 rad/s it lagged by 1–2 cm).
            posture_reference_stiffness: 400.0,
            posture_reference_damping: 40.0,
            repulsion_gain: 1.0,
            repulsion_points: vec![
                RepulsionPoint { link: "upper_arm".into(), offset: [0.0, 0.0, -0.14] },
                RepulsionPoint { link: "elbow_link".into(), offset: [0.0; 3] },
                RepulsionPoint { link: "forearm".into(), offset: [0.0, 0.0, -0.134] },
            ],
            repulsion_links: vec![
                RepulsionLink { from: "upper_arm".into(), to: "elbow_link".into(), radius: 0.05 },
                RepulsionLink { from: "forearm".into(), to: "wrist_link".into(), radius: 0.04 },
            ],
            influence_distance: 0.15,
            link_repulsion_gain: 20.0,
            link_repulsion_damping: 30.0,
            null_space: NullSpace::DynamicallyConsistent,
            singularity_damping: 1e-8,
            joint_limits: true,
            limit_margin: 0.005,
            limit_horizon: 0.1,
            limit_deceleration: 200.0,
            limit_feedback: true,
        }
    }
}

/// Largest gain of any kind: far beyond a stable loop at 1 kHz, small enough that torques
/// stay finite.
pub const MAX_GAIN: f64 = 1e9;

impl Params {
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        let gains = [
            ("position_stiffness", self.position_stiffness),
            ("position_damping", self.position_damping),
            ("orientation_stiffness", self.orientation_stiffness),
            ("orientation_damping", self.orientation_damping),
            ("posture_stiffness", self.posture_stiffness),
            ("posture_damping", self.posture_damping),
            ("posture_reference_stiffness", self.posture_reference_stiffness),
            ("posture_reference_damping", self.posture_reference_damping),
            ("repulsion_gain", self.repulsion_gain),
            ("link_repulsion_gain", self.link_repulsion_gain),
            ("link_repulsion_damping", self.link_repulsion_damping),
            ("singularity_damping", self.singularity_damping),
            ("limit_margin", self.limit_margin),
            ("limit_deceleration", self.limit_deceleration),
        ];
        for (name, value) in gains {
            if !(value.is_finite() && (0.0..=MAX_GAIN).contains(&value)) {
                return Err(ParamError::at(
                    name,
                    format!("{value} is not accepted: expected a number from 0 to {MAX_GAIN:e}"),
                ));
            }
        }
        if !(self.influence_distance.is_finite() && (1e-4..=10.0).contains(&self.influence_distance)) {
            return Err(ParamError::at("influence_distance", "expected metres from 1e-4 to 10"));
        }
        if let Some(i) = self.repulsion_links.iter().position(|l| !(l.radius.is_finite() && l.radius >= 0.0))
        {
            return Err(ParamError::at(
                format!("repulsion_links[{i}].radius"),
                "expected a length ≥ 0 in metres",
            ));
        }
        if !(self.limit_horizon.is_finite() && (1e-4..=10.0).contains(&self.limit_horizon)) {
            return Err(ParamError::at("limit_horizon", "expected seconds from 1e-4 to 10"));
        }
        if self.null_space == NullSpace::Paper && self.joint_limits {
            return Err(ParamError::at(
                "joint_limits",
                "the paper's projector (null_space = \"paper\") does not keep joint limits; set joint_limits = false with it",
            ));
        }
        Ok(())
    }
}
