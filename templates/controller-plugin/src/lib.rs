//! A humotion controller plugin: resolved-acceleration control of the hand position. Each
//! period it asks for the joint accelerations that bring the hand onto its reference
//! (damped least squares on the hand Jacobian, the rest posture in the null space) and
//! returns the torques that produce them (inverse dynamics, gravity included). Position only:
//! a 6-DoF reference is refused. Replace `update` with your controller.

use humotion_model::nalgebra::{Matrix3, Matrix6xX, Vector3};
use humotion_model::{Chain, Frame, Workspace};
use humotion_sdk::params::{self, ParamError};
use humotion_sdk::{
    ControlError, ControlInput, Controller, ControllerInfo, ControllerPlugin, ControllerSetup, JointState,
};

/// The plugin's parameters (`[controller.params]`); a misspelt key is an error naming it.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Hand position stiffness (1/s²).
    pub stiffness: f64,
    /// Hand position damping (1/s).
    pub damping: f64,
    /// Pull towards the rest posture in the null space (1/s²).
    pub posture_stiffness: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self { stiffness: 400.0, damping: 40.0, posture_stiffness: 10.0 }
    }
}

/// The controller.
#[derive(Debug)]
pub struct TemplateController {
    params: Params,
    chain: Chain,
    ws: Workspace,
    tip: Frame,
    rest: Vec<f64>,
    jacobian: Matrix6xX<f64>,
    /// Buffers of `update`, sized once: the null-space term and the joint accelerations.
    posture: Vec<f64>,
    qdd: Vec<f64>,
    active: bool,
}

impl Controller for TemplateController {
    fn describe(&self) -> ControllerInfo {
        ControllerInfo {
            name: Self::NAME.into(),
            description: format!(
                "resolved-acceleration hand position control on `{}` ({} joints), Kp {}",
                self.chain.tip_link(),
                self.chain.dof(),
                self.params.stiffness
            ),
            // It keeps no obstacle clearance of its own: it does not follow moving obstacles.
            moving_obstacles: false,
        }
    }

    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError> {
        self.chain
            .update(&mut self.ws, state.position, state.velocity)
            .map_err(|e| ControlError::InvalidInput(e.to_string()))?;
        self.active = true;
        Ok(())
    }

    fn update(&mut self, input: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError> {
        let n = self.chain.dof();
        if !self.active {
            return Err(ControlError::NotActive("update called before activate".into()));
        }
        if torques.len() != n {
            return Err(ControlError::InvalidInput(format!("{} torque slots for {n} joints", torques.len())));
        }
        if input.reference_dofs != 3 {
            return Err(ControlError::InvalidInput(
                "this controller tracks the hand position only (3 DoFs)".into(),
            ));
        }
        let reference = input.reference;
        if [reference.position, reference.velocity, reference.acceleration]
            .iter()
            .any(|v| v[..3].iter().any(|x| !x.is_finite()))
        {
            return Err(ControlError::InvalidInput(format!(
                "reference at t = {} s is not finite",
                reference.t
            )));
        }
        // Checks the state's size and finiteness, then the kinematics at (q, q̇).
        let (q, qd) = (input.state.position, input.state.velocity);
        self.chain.update(&mut self.ws, q, qd).map_err(|e| ControlError::InvalidInput(e.to_string()))?;
        let hand = self.chain.frame_pose(&self.ws, &self.tip).translation.vector;
        let velocity = self.chain.point_velocity(&self.ws, self.tip.body, &hand);
        let bias = self.chain.point_bias_acceleration(&self.ws, self.tip.body, &hand);
        self.chain.point_jacobian(&self.ws, self.tip.body, &hand, &mut self.jacobian);
        // The hand's linear rows of the Jacobian: J (3 × n), a view, nothing allocated (update
        // runs in the control loop).
        let j = self.jacobian.fixed_rows::<3>(0);
        let p = &self.params;
        let wanted = Vector3::from_column_slice(&reference.acceleration[..3])
            + p.damping
                * (Vector3::from_column_slice(&reference.velocity[..3]) - velocity.fixed_rows::<3>(0))
            + p.stiffness * (Vector3::from_column_slice(&reference.position[..3]) - hand)
            - bias.fixed_rows::<3>(0);
        // Damped least squares: J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹, regular near singular postures.
        let Some(inverse) = (j * j.transpose() + Matrix3::identity() * 1e-6).try_inverse() else {
            return Err(ControlError::Failed("the hand Jacobian is degenerate".into()));
        };
        // q̈ = J⁺ a + (I − J⁺ J) z, with z the rest posture, critically damped: it acts only
        // where it does not disturb the hand.
        for i in 0..n {
            self.posture[i] =
                -p.posture_stiffness * (q[i] - self.rest[i]) - 2.0 * p.posture_stiffness.sqrt() * qd[i];
        }
        let jz = Vector3::from_fn(|r, _| (0..n).map(|i| j[(r, i)] * self.posture[i]).sum());
        let (y, w) = (inverse * wanted, inverse * jz);
        for i in 0..n {
            let column = j.column(i);
            self.qdd[i] = column.dot(&y) + self.posture[i] - column.dot(&w);
        }
        // τ = M q̈ + C q̇ + g at the state above.
        self.chain.inverse_dynamics(&mut self.ws, &self.qdd, torques);
        Ok(())
    }

    fn deactivate(&mut self) {
        self.active = false;
    }
}

impl ControllerPlugin for TemplateController {
    /// The plugin's name: lowercase ASCII, digits and `_`; the library is libhumotion_NAME.so.
    const NAME: &'static str = "template_controller";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn configure(setup: &ControllerSetup<'_>) -> Result<Self, ControlError> {
        let params: Params = params::parse(setup.params_toml).map_err(ControlError::InvalidParams)?;
        for (key, value) in [
            ("stiffness", params.stiffness),
            ("damping", params.damping),
            ("posture_stiffness", params.posture_stiffness),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParams(ParamError::at(key, "must be a gain >= 0")));
            }
        }
        let chain = Chain::from_urdf_str(setup.urdf, Some(setup.base_link), Some(setup.tip_link))
            .map_err(|e| ControlError::InvalidConfig(e.to_string()))?;
        if setup.rest_posture.len() != chain.dof() {
            return Err(ControlError::InvalidConfig(format!(
                "rest posture has {} values for {} joints",
                setup.rest_posture.len(),
                chain.dof()
            )));
        }
        Ok(Self {
            params,
            ws: Workspace::new(&chain),
            tip: chain.tip(),
            rest: setup.rest_posture.to_vec(),
            jacobian: Matrix6xX::zeros(chain.dof()),
            posture: vec![0.0; chain.dof()],
            qdd: vec![0.0; chain.dof()],
            chain,
            active: false,
        })
    }
}

humotion_sdk::export_controller!(TemplateController);
