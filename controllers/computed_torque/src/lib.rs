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
//! let input = ControlInput { time: 0.0, period: 1e-3, state, reference: &reference, reference_dofs: 3, posture_reference: None, obstacles: &[] };
//! let mut torques = [0.0; 7];
//! controller.update(&input, &mut torques).unwrap();
//! assert!(torques[3] > 0.5, "the elbow holds the forearm up: {torques:?}");
//! ```
#![deny(missing_docs)]

mod config;
mod limits;

use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::{Cholesky, Matrix6, Matrix6xX, UnitQuaternion, Vector3, Vector6};
use humotion_model::{Chain, Frame, Workspace};
use humotion_sdk::{
    ControlError, ControlInput, Controller, ControllerInfo, ControllerPlugin, ControllerSetup, JointState,
    Obstacle, ObstacleState, ParamError, params,
};

pub use config::{MAX_GAIN, NullSpace, Params, RepulsionLink, RepulsionPoint};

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
    /// The joint accelerations commanded and the joint velocities of the last update, for
    /// the accelerations the arm actually took since (valid while `has_previous_command`).
    previous_command: Vec<f64>,
    previous_velocity: Vec<f64>,
    has_previous_command: bool,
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
            previous_command: vec![0.0; n],
            previous_velocity: vec![0.0; n],
            has_previous_command: false,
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

    /// τ_obs of eqs. 15–16 into `null_torque` (added), against the obstacles displaced by
    /// `moved` (empty: where they were configured).
    fn add_repulsion(&mut self, moved: &[ObstacleState]) {
        let gain = self.params.repulsion_gain;
        for p in 0..self.points.len() {
            let (frame, offset) = self.points[p];
            let point = self.chain.point_position(&self.ws, &frame, &offset);
            // The obstacles' forces on the point, summed: one Jᵀ f for all of them.
            let mut total = Vector3::zeros();
            for o in 0..self.obstacles.len() {
                // In the obstacle's configured frame: the point less the obstacle's displacement.
                let shift = moved.get(o).map_or(Vector3::zeros(), |m| Vector3::from(m.offset));
                let x = point - shift;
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
                total += direction * (gain / d);
            }
            if total != Vector3::zeros() {
                self.apply_point_force(&frame, &point, &total);
            }
        }
    }
}

impl ComputedTorque {
    /// The link repulsion into `null_torque` (added): for every link and obstacle within the
    /// influence distance, a force at the link's closest point (see [`Params::repulsion_links`]);
    /// against the obstacles displaced by `moved` (empty: where they were configured), with
    /// the approach speed relative to the obstacle's velocity.
    fn add_link_repulsion(&mut self, qd: &[f64], moved: &[ObstacleState]) {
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
                let (shift, obstacle_velocity) = moved
                    .get(o)
                    .map_or((Vector3::zeros(), Vector3::zeros()), |m| (m.offset.into(), m.velocity.into()));
                // The segment in the obstacle's configured frame (the same direction there).
                let (a_rel, b_rel) = (a - shift, b - shift);
                let (centre_distance, s) =
                    self.obstacles.segment_signed_distance_to(o, a_rel.into(), b_rel.into());
                let d = centre_distance - radius;
                if d >= rho {
                    continue;
                }
                let x = a_rel + (b_rel - a_rel) * s;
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
                // Along the outward normal, relative to the obstacle: negative when closing in.
                let approach: f64 = self.scratch.iter().zip(qd).map(|(row, v)| row * v).sum::<f64>()
                    - normal.dot(&obstacle_velocity);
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
            // What the arm did differently from the last command, it is taken to do again:
            // the bounds hold for the acceleration it will take, not the one commanded.
            if p.limit_feedback && self.has_previous_command && period > 0.0 {
                let taken = (qd[j] - self.previous_velocity[j]) / period;
                let deviation =
                    (taken - self.previous_command[j]).clamp(-p.limit_deceleration, p.limit_deceleration);
                self.lower[j] -= deviation;
                self.upper[j] -= deviation;
            }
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
        self.previous_command.copy_from_slice(self.solver.x());
        self.previous_velocity.copy_from_slice(qd);
        self.has_previous_command = true;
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
            moving_obstacles: true,
        }
    }

    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError> {
        self.chain
            .update(&mut self.ws, state.position, state.velocity)
            .map_err(|e| ControlError::InvalidInput(e.to_string()))?;
        self.held_orientation = Some(self.chain.frame_pose(&self.ws, &self.tip).rotation);
        self.has_previous_posture = false;
        self.has_previous_command = false;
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
        let moved = input.obstacles;
        if !moved.is_empty() && moved.len() != self.obstacles.len() {
            return Err(ControlError::InvalidInput(format!(
                "{} obstacle states for the {} obstacles it was configured with",
                moved.len(),
                self.obstacles.len()
            )));
        }
        if let Some(i) = moved.iter().position(|m| !m.is_finite()) {
            return Err(ControlError::InvalidInput(format!(
                "the state of obstacle {i} at t = {} s is not finite",
                input.time
            )));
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
            let (e, e_dot_rate) = humotion_model::rpy_rate_maps(rpy, [v[3], v[4], v[5]]);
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
            self.add_repulsion(moved);
        }
        if !self.links.is_empty() {
            self.add_link_repulsion(qd, moved);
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
