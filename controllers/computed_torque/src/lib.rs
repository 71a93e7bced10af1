//! # humotion-computed-torque
//!
//! The Cartesian computed-torque controller of the paper (eq. 14) on the 6-D hand pose,
//! with the arm's redundancy used in the null space for obstacle repulsion on points of the
//! upper arm, elbow and forearm (eqs. 15–16) and a joint impedance towards the rest posture
//! (eq. 17), as a controller plugin (`libhumotion_computed_torque.so`).
//!
//! τ = Jᵀ Λ (ẍ_d + K_d ė + K_p e − J̇ q̇) + h(q, q̇) + D q̇ + Nᵀ (τ_obs + τ_posture)
//!
//! with Λ = (J M⁻¹ Jᵀ)⁻¹, e = [x_d − x; log(R_d Rᵀ)], D the model's viscous joint damping
//! (zero for the human arm), and Nᵀ = I − Jᵀ J̄ᵀ, J̄ = M⁻¹ Jᵀ Λ. It is computed as joint
//! accelerations (see `limits`): the hand position's task acceleration first, then the
//! orientation's in the consistent null space of the position, then M⁻¹ (τ_obs +
//! τ_posture) in what is left, and τ = M q̈ + h + D q̇. With every joint free of its limits
//! that is exactly the law above. **Joint limits** (`joint_limits`, on by default) bound
//! each joint's acceleration so that it stops `limit_margin` inside its URDF range; a joint
//! at its bound is held there and the others take over the task, the orientation giving
//! before the position when too few remain (saturation in the null space, Flacco, De Luca
//! and Khatib 2012).
//!
//! **The null-space projector differs from the paper's.** The paper writes P = I − J Jᵀ.
//! That is a projector only when J has orthonormal rows, which an arm's Jacobian (metres in
//! three rows, radians in three, configuration-dependent) never has: torques P τ₀ still
//! accelerate the hand (J M⁻¹ P τ₀ ≠ 0) and fight the tracking task. The dynamically
//! consistent projector Nᵀ (Khatib 1987) is the one for which J M⁻¹ Nᵀ τ₀ = 0 for every τ₀:
//! obstacle and posture torques move the elbow but never the hand. `null_space = "paper"`
//! selects the paper's P for comparison.
//!
//! Reference orientation: the three angle DoFs of a trajectory are roll, pitch, yaw about
//! fixed x, y, z (humotion's convention); their rates are mapped to angular velocity and
//! acceleration exactly (ω = E(φ) φ̇, ω̇ = E φ̈ + Ė φ̇).
//!
//! ```
//! use humotion_computed_torque::ComputedTorque;
//! use humotion_sdk::{ControlInput, Controller, ControllerPlugin, ControllerSetup, JointState, Sample};
//! let rest = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];
//! let setup = ControllerSetup {
//!     params_toml: "", base_dir: ".", urdf: humotion_model::HUMAN_ARM_URDF,
//!     base_link: "chest", tip_link: "hand", rest_posture: &rest, obstacles: &[],
//! };
//! let mut controller = ComputedTorque::configure(&setup).unwrap();
//! let state = JointState { position: &rest, velocity: &[0.0; 7] };
//! controller.activate(&state).unwrap();
//! // Hold the hand where it is: the torques are the gravity torques.
//! let mut reference = Sample::default();
//! reference.position[..3].copy_from_slice(&controller.hand_pose(&rest).0);
//! let input = ControlInput { time: 0.0, period: 1e-3, state, reference: &reference, reference_dofs: 3, posture_reference: None };
//! let mut torques = [0.0; 7];
//! controller.update(&input, &mut torques).unwrap();
//! assert!(torques[3] > 0.5, "the elbow holds the forearm up: {torques:?}");
//! ```
#![deny(missing_docs)]

mod limits;

use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::{Cholesky, Matrix3, Matrix6, Matrix6xX, UnitQuaternion, Vector3, Vector6};
use humotion_model::{Chain, Frame, Workspace};
use humotion_sdk::{
    ControlError, ControlInput, Controller, ControllerInfo, ControllerPlugin, ControllerSetup, JointState,
    Obstacle, ParamError, params,
};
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
    /// When the input carries a posture reference ([`ControlInput::posture_reference`]), it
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
        }
    }
}

/// Largest gain of any kind: far beyond a stable loop at 1 kHz, small enough that torques
/// stay finite.
pub const MAX_GAIN: f64 = 1e9;

impl Params {
    fn validate(&self) -> Result<(), ParamError> {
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

/// ω = E(φ) φ̇ for φ = (roll, pitch, yaw) about fixed axes, and Ė φ̇.
fn euler_rate_maps(rpy: [f64; 3], rate: [f64; 3]) -> (Matrix3<f64>, Vector3<f64>) {
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let e = Matrix3::new(cy * cp, -sy, 0.0, sy * cp, cy, 0.0, -sp, 0.0, 1.0);
    let (dr, dp, dy) = (rate[0], rate[1], rate[2]);
    let column_roll_dot = Vector3::new(-sy * dy * cp - cy * sp * dp, cy * dy * cp - sy * sp * dp, -cp * dp);
    let column_pitch_dot = Vector3::new(-cy * dy, -sy * dy, 0.0);
    (e, column_roll_dot * dr + column_pitch_dot * dp)
}

/// The controller. All buffers are allocated at configure time.
#[derive(Debug)]
pub struct ComputedTorque {
    chain: Chain,
    ws: Workspace,
    params: Params,
    tip: Frame,
    rest: Vec<f64>,
    points: Vec<(Frame, Vector3<f64>)>,
    links: Vec<(Frame, Frame, f64)>,
    obstacles: ObstacleSet,
    jacobian: Matrix6xX<f64>,
    /// M⁻¹ Jᵀ, column-major n × 6.
    minv_jt: Vec<f64>,
    h: Vec<f64>,
    null_torque: Vec<f64>,
    scratch: Vec<f64>,
    /// The hand orientation latched at activation; `None` while inactive.
    held_orientation: Option<UnitQuaternion<f64>>,
    /// The posture reference of the last update, for its rate (valid while
    /// `has_previous_posture`; allocated once, as `update` must not allocate).
    previous_posture: Vec<f64>,
    has_previous_posture: bool,
    /// The prioritised solution within the joints' acceleration bounds.
    solver: limits::Prioritized,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl ComputedTorque {
    /// Builds the controller from a parsed chain and parameters.
    pub fn new(
        chain: Chain,
        params: Params,
        rest: &[f64],
        obstacles: &[Obstacle],
    ) -> Result<Self, ControlError> {
        params.validate().map_err(ControlError::InvalidParams)?;
        let n = chain.dof();
        if rest.len() != n || rest.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::InvalidConfig(format!(
                "rest posture has {} finite entries, the chain {n} joints",
                rest.iter().filter(|v| v.is_finite()).count()
            )));
        }
        // Points are only needed against obstacles; a robot without the human arm's link
        // names then runs without naming its own.
        let points = if params.repulsion_gain > 0.0 && !obstacles.is_empty() {
            params
                .repulsion_points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    chain.frame(&p.link).map(|f| (f, Vector3::from(p.offset))).map_err(|e| {
                        ControlError::InvalidParams(ParamError::at(
                            format!("repulsion_points[{i}].link"),
                            format!(
                                "{e}; this robot's links: {}",
                                chain.link_names().collect::<Vec<_>>().join(", ")
                            ),
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let links = if params.link_repulsion_gain > 0.0 && !obstacles.is_empty() {
            params
                .repulsion_links
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let frame = |link: &str, key: &str| {
                        chain.frame(link).map_err(|e| {
                            ControlError::InvalidParams(ParamError::at(
                                format!("repulsion_links[{i}].{key}"),
                                format!(
                                    "{e}; this robot's links: {}",
                                    chain.link_names().collect::<Vec<_>>().join(", ")
                                ),
                            ))
                        })
                    };
                    Ok((frame(&l.from, "from")?, frame(&l.to, "to")?, l.radius))
                })
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let obstacles = ObstacleSet::new(obstacles).map_err(ControlError::InvalidConfig)?;
        Ok(Self {
            links,
            ws: Workspace::new(&chain),
            tip: chain.tip(),
            jacobian: Matrix6xX::zeros(n),
            minv_jt: vec![0.0; n * 6],
            h: vec![0.0; n],
            null_torque: vec![0.0; n],
            scratch: vec![0.0; n],
            rest: rest.to_vec(),
            points,
            obstacles,
            solver: limits::Prioritized::new(n),
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            params,
            chain,
            held_orientation: None,
            previous_posture: vec![0.0; n],
            has_previous_posture: false,
        })
    }

    /// The robot model.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Hand position and roll, pitch, yaw at posture `q` (for setting references).
    pub fn hand_pose(&mut self, q: &[f64]) -> ([f64; 3], [f64; 3]) {
        let zeros = vec![0.0; self.chain.dof()];
        if self.chain.update(&mut self.ws, q, &zeros).is_err() {
            return ([f64::NAN; 3], [f64::NAN; 3]);
        }
        let pose = self.chain.frame_pose(&self.ws, &self.tip);
        (pose.translation.vector.into(), humotion_model::rpy_of(&pose.rotation))
    }

    /// Adds the torque of force `force` (base frame) applied at `point` on `frame`'s body.
    fn apply_point_force(&mut self, frame: &Frame, point: &Vector3<f64>, force: &Vector3<f64>) {
        self.chain.add_point_jacobian_transpose(&self.ws, frame.body, point, force, &mut self.null_torque);
    }

    /// τ_obs of eqs. 15–16 into `null_torque` (added).
    fn add_repulsion(&mut self) {
        let gain = self.params.repulsion_gain;
        for p in 0..self.points.len() {
            let (frame, offset) = self.points[p];
            let x = self.chain.point_position(&self.ws, &frame, &offset);
            for o in 0..self.obstacles.len() {
                // The paper's d_i: distance to the obstacle's centre (spheres); other shapes
                // push from their closest surface point.
                let (from, inside) = match self.obstacles.sphere(o) {
                    Some((center, _)) => (Vector3::from(center), false),
                    None => {
                        let (closest, inside) = self.obstacles.closest_point(o, x.into());
                        (Vector3::from(closest), inside)
                    }
                };
                let away = x - from;
                let d = away.norm();
                if d < 1e-9 {
                    continue;
                }
                let direction = if inside { -away / d } else { away / d };
                let force = direction * (gain / d);
                self.apply_point_force(&frame, &x, &force);
            }
        }
    }
}

impl ComputedTorque {
    /// The link repulsion into `null_torque` (added): for every link and obstacle within the
    /// influence distance, a force at the link's closest point (see [`Params::repulsion_links`]).
    fn add_link_repulsion(&mut self, qd: &[f64]) {
        let n = self.chain.dof();
        let (rho, gain, damping) = (
            self.params.influence_distance,
            self.params.link_repulsion_gain,
            self.params.link_repulsion_damping,
        );
        let zero = Vector3::zeros();
        for l in 0..self.links.len() {
            let (from, to, radius) = self.links[l];
            let a = self.chain.point_position(&self.ws, &from, &zero);
            let b = self.chain.point_position(&self.ws, &to, &zero);
            for o in 0..self.obstacles.len() {
                let (centre_distance, s) = self.obstacles.segment_signed_distance_to(o, a.into(), b.into());
                let d = centre_distance - radius;
                if d >= rho {
                    continue;
                }
                let x = a + (b - a) * s;
                let Some(normal) = self.obstacles.outward_direction(o, x.into()).map(Vector3::from) else {
                    continue;
                };
                // The closest point's Jacobian along the normal (the segment's ends' Jacobians
                // interpolated), and its approach speed.
                self.scratch.fill(0.0);
                self.chain.add_point_jacobian_transpose(
                    &self.ws,
                    from.body,
                    &a,
                    &(normal * (1.0 - s)),
                    &mut self.scratch,
                );
                self.chain.add_point_jacobian_transpose(
                    &self.ws,
                    to.body,
                    &b,
                    &(normal * s),
                    &mut self.scratch,
                );
                let approach: f64 = self.scratch.iter().zip(qd).map(|(row, v)| row * v).sum();
                let force = gain * (1.0 - d.max(0.0) / rho).powi(2) - damping * approach.min(0.0);
                for j in 0..n {
                    self.null_torque[j] += self.scratch[j] * force;
                }
            }
        }
    }

    /// The torques of the prioritised solution of [`limits`]: the hand's position, then its
    /// orientation, then the null-space acceleration M⁻¹ τ₀, with joint accelerations within
    /// the limits' bounds; τ = M q̈ + h + D q̇. With no bound active this is the
    /// operational-space law with the dynamically consistent null space.
    fn bounded_torques(
        &mut self,
        a: &Vector6<f64>,
        q: &[f64],
        qd: &[f64],
        posture: Option<&[f64]>,
        period: f64,
        torques: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.chain.dof();
        let p = &self.params;
        // q̈₀ = M⁻¹ τ₀, plus the posture reference's tracking acceleration.
        self.scratch.copy_from_slice(&self.null_torque);
        self.chain.solve_mass_matrix(&self.ws, &mut self.scratch);
        match posture {
            Some(target) => {
                if !self.has_previous_posture {
                    self.previous_posture.copy_from_slice(target);
                    self.has_previous_posture = true;
                }
                let previous = &mut self.previous_posture;
                for j in 0..n {
                    let rate = if period > 0.0 { (target[j] - previous[j]) / period } else { 0.0 };
                    self.scratch[j] += p.posture_reference_stiffness * (target[j] - q[j])
                        + p.posture_reference_damping * (rate - qd[j]);
                }
                previous.copy_from_slice(target);
            }
            None => self.has_previous_posture = false,
        }
        for j in 0..n {
            let joint = &self.chain.joints()[j];
            (self.lower[j], self.upper[j]) =
                if p.joint_limits && joint.lower.is_finite() && joint.upper.is_finite() {
                    limits::acceleration_bounds(
                        q[j],
                        qd[j],
                        (joint.lower, joint.upper),
                        p.limit_margin,
                        p.limit_horizon,
                        p.limit_deceleration,
                    )
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                };
        }
        self.solver
            .solve(
                &self.ws.mass_matrix,
                self.chain.mass_factor(&self.ws),
                &self.jacobian,
                a,
                &self.scratch,
                (&self.lower, &self.upper),
                p.singularity_damping,
            )
            .ok_or_else(|| ControlError::Failed("the mass matrix is not positive definite".into()))?;
        // τ = M q̈ + h(q, q̇) at the state of this update, plus the model's viscous damping.
        self.chain.inverse_dynamics(&mut self.ws, self.solver.x(), torques);
        for j in 0..n {
            torques[j] += self.chain.joints()[j].damping * qd[j];
        }
        Ok(())
    }

    /// The paper's projector (for comparison): τ = Jᵀ Λ a + h + D q̇ + P τ₀, P = I − J Jᵀ.
    fn paper_torques(
        &mut self,
        task_acceleration: &Vector6<f64>,
        qd: &[f64],
        time: f64,
        torques: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.chain.dof();
        // Λ = (J M⁻¹ Jᵀ)⁻¹.
        for r in 0..6 {
            for j in 0..n {
                self.scratch[j] = self.jacobian[(r, j)];
            }
            self.chain.solve_mass_matrix(&self.ws, &mut self.scratch);
            self.minv_jt[r * n..(r + 1) * n].copy_from_slice(&self.scratch);
        }
        let mut inverse_inertia = Matrix6::zeros();
        for r in 0..6 {
            for c in 0..6 {
                let column = &self.minv_jt[c * n..(c + 1) * n];
                inverse_inertia[(r, c)] = (0..n).map(|j| self.jacobian[(r, j)] * column[j]).sum();
            }
        }
        inverse_inertia += Matrix6::identity() * self.params.singularity_damping;
        let Some(factor) = Cholesky::new(inverse_inertia) else {
            return Err(ControlError::Failed(format!("task-space inertia is singular at t = {time} s")));
        };
        let force = factor.solve(task_acceleration);
        self.chain.nonlinear_effects(&mut self.ws, &mut self.h);
        let mut hand = Vector6::zeros();
        for r in 0..6 {
            hand[r] = (0..n).map(|j| self.jacobian[(r, j)] * self.null_torque[j]).sum();
        }
        for j in 0..n {
            let damping = self.chain.joints()[j].damping * qd[j];
            torques[j] = self.jacobian.column(j).dot(&force) + self.h[j] + damping + self.null_torque[j]
                - self.jacobian.column(j).dot(&hand);
        }
        Ok(())
    }
}

impl Controller for ComputedTorque {
    fn describe(&self) -> ControllerInfo {
        ControllerInfo {
            name: Self::NAME.into(),
            description: format!(
                "Cartesian computed torque on `{}` ({} joints), Kp {}/{}, {} repulsion points, {:?} null space",
                self.chain.tip_link(),
                self.chain.dof(),
                self.params.position_stiffness,
                self.params.orientation_stiffness,
                self.points.len(),
                self.params.null_space
            ),
        }
    }

    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError> {
        self.chain
            .update(&mut self.ws, state.position, state.velocity)
            .map_err(|e| ControlError::InvalidInput(e.to_string()))?;
        self.held_orientation = Some(self.chain.frame_pose(&self.ws, &self.tip).rotation);
        self.has_previous_posture = false;
        Ok(())
    }

    fn update(&mut self, input: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError> {
        let n = self.chain.dof();
        let Some(held) = self.held_orientation else {
            return Err(ControlError::NotActive("update called before activate".into()));
        };
        if torques.len() != n {
            return Err(ControlError::InvalidInput(format!("{} torque slots for {n} joints", torques.len())));
        }
        let reference = input.reference;
        let dofs = input.reference_dofs;
        if dofs != 3 && dofs != 6 {
            return Err(ControlError::InvalidInput(format!("reference has {dofs} DoFs; expected 3 or 6")));
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&reference.position[..dofs])
            || !finite(&reference.velocity[..dofs])
            || !finite(&reference.acceleration[..dofs])
        {
            return Err(ControlError::InvalidInput(format!(
                "reference at t = {} s is not finite",
                reference.t
            )));
        }
        if let Some(posture) = input.posture_reference {
            if posture.len() != n {
                return Err(ControlError::InvalidInput(format!(
                    "posture reference of {} joints for an arm of {n}",
                    posture.len()
                )));
            }
            if let Some(j) = posture.iter().position(|v| !v.is_finite()) {
                return Err(ControlError::InvalidInput(format!(
                    "posture reference of joint `{}` at t = {} s is {}",
                    self.chain.joints()[j].name,
                    input.time,
                    posture[j]
                )));
            }
        }
        self.chain
            .update(&mut self.ws, input.state.position, input.state.velocity)
            .map_err(|e| ControlError::InvalidInput(e.to_string()))?;
        let q = input.state.position;
        let qd = input.state.velocity;

        // Task-space state and reference.
        let pose = self.chain.frame_pose(&self.ws, &self.tip);
        let position = pose.translation.vector;
        // The point queries take the hand position found once above.
        let twist = self.chain.point_velocity(&self.ws, self.tip.body, &position);
        let bias = self.chain.point_bias_acceleration(&self.ws, self.tip.body, &position);
        self.chain.point_jacobian(&self.ws, self.tip.body, &position, &mut self.jacobian);
        let p = &reference.position;
        let v = &reference.velocity;
        let a = &reference.acceleration;
        let (desired_rotation, omega_d, alpha_d) = if dofs == 6 {
            let rpy = [p[3], p[4], p[5]];
            let (e, e_dot_rate) = euler_rate_maps(rpy, [v[3], v[4], v[5]]);
            let rate = Vector3::new(v[3], v[4], v[5]);
            let rate_dot = Vector3::new(a[3], a[4], a[5]);
            (UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]), e * rate, e * rate_dot + e_dot_rate)
        } else {
            (held, Vector3::zeros(), Vector3::zeros())
        };
        let position_error = Vector3::new(p[0], p[1], p[2]) - position;
        // Quaternion logarithm: robust near zero error, where acos of a rotation matrix's trace is not.
        let orientation_error = (desired_rotation * pose.rotation.inverse()).scaled_axis();
        let velocity_error = Vector3::new(v[0], v[1], v[2]) - twist.fixed_rows::<3>(0);
        let omega_error = omega_d - twist.fixed_rows::<3>(3);
        let pk = &self.params;
        let linear = Vector3::new(a[0], a[1], a[2])
            + velocity_error * pk.position_damping
            + position_error * pk.position_stiffness;
        let angular =
            alpha_d + omega_error * pk.orientation_damping + orientation_error * pk.orientation_stiffness;
        let task_acceleration =
            Vector6::new(linear.x, linear.y, linear.z, angular.x, angular.y, angular.z) - bias;

        self.chain.factor_mass_matrix(&mut self.ws).map_err(|e| ControlError::Failed(e.to_string()))?;
        // Null space: repulsion (eqs. 15–16) and posture (eq. 17).
        // Eq. 17 towards the rest posture, unless a posture reference takes its place (as an
        // acceleration, below, in the consistent null space; the paper's projector takes it
        // as eq. 17 towards the reference).
        let posture_acceleration =
            input.posture_reference.is_some() && self.params.null_space == NullSpace::DynamicallyConsistent;
        for j in 0..n {
            let target = input.posture_reference.map_or(self.rest[j], |p| p[j]);
            self.null_torque[j] = if posture_acceleration {
                0.0
            } else {
                -self.params.posture_damping * qd[j] + self.params.posture_stiffness * (target - q[j])
            };
        }
        if self.params.repulsion_gain > 0.0 && !self.obstacles.is_empty() {
            self.add_repulsion();
        }
        if !self.links.is_empty() {
            self.add_link_repulsion(qd);
        }
        match self.params.null_space {
            NullSpace::DynamicallyConsistent => self.bounded_torques(
                &task_acceleration,
                q,
                qd,
                input.posture_reference,
                input.period,
                torques,
            )?,
            NullSpace::Paper => self.paper_torques(&task_acceleration, qd, input.time, torques)?,
        }
        Ok(())
    }

    fn deactivate(&mut self) {
        self.held_orientation = None;
    }
}

impl ControllerPlugin for ComputedTorque {
    const NAME: &'static str = "computed_torque";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn configure(setup: &ControllerSetup<'_>) -> Result<Self, ControlError> {
        let params: Params = params::parse(setup.params_toml).map_err(ControlError::InvalidParams)?;
        let chain = Chain::from_urdf_str(setup.urdf, Some(setup.base_link), Some(setup.tip_link))
            .map_err(|e| ControlError::InvalidConfig(e.to_string()))?;
        Self::new(chain, params, setup.rest_posture, setup.obstacles)
    }
}

humotion_sdk::export_controller!(ComputedTorque);
