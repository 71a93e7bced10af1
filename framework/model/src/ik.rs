//! Inverse kinematics for an initial posture: damped least squares on the 6-D pose error,
//! with the redundancy pulled towards a rest posture in the null space.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6xX, Vector3, Vector6};

use crate::ModelError;
use crate::chain::{Chain, Frame};
use crate::dynamics::Workspace;

/// Settings of [`Chain::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Accepted position error (m).
    pub position_tolerance: f64,
    /// Accepted orientation error (rad).
    pub orientation_tolerance: f64,
    /// Damping λ of the least-squares step (keeps steps bounded near singularities).
    pub damping: f64,
    /// Fraction of the distance to the rest posture taken per iteration in the null space.
    pub rest_gain: f64,
    /// Largest joint step per iteration (rad or m).
    pub max_step: f64,
    /// Match the position only, leaving the orientation to the redundancy.
    pub position_only: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
            damping: 1e-3,
            rest_gain: 0.2,
            max_step: 0.2,
            position_only: false,
        }
    }
}

/// Pose error [p_d − p; log(R_d Rᵀ)] in the base frame: what a velocity of the frame must
/// close to reach `target`.
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp: Vector3<f64> = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

impl Chain {
    /// A posture within the joint limits that puts `frame` at `target`, as close to `rest`
    /// as the redundancy allows. Starts from `rest`.
    pub fn inverse_kinematics(
        &self,
        frame: &Frame,
        target: &Isometry3<f64>,
        rest: &[f64],
        options: &IkOptions,
    ) -> Result<Vec<f64>, ModelError> {
        let n = self.dof();
        let mut ws = Workspace::new(self);
        self.update(&mut ws, rest, &vec![0.0; n])?;
        // Damped least squares is local: when the rest posture leads into a joint limit,
        // retry from postures between rest and the middle of the limits.
        let middle: Vec<f64> = self
            .joints
            .iter()
            .zip(rest)
            .map(
                |(j, r)| {
                    if j.lower.is_finite() && j.upper.is_finite() { 0.5 * (j.lower + j.upper) } else { *r }
                },
            )
            .collect();
        let mut best = (f64::INFINITY, f64::INFINITY);
        for blend in [0.0, 0.5, 1.0, 0.25, 0.75] {
            let seed: Vec<f64> = rest.iter().zip(&middle).map(|(r, m)| r + blend * (m - r)).collect();
            match self.solve_ik_from(&mut ws, frame, target, rest, seed, options) {
                Ok(q) => return Ok(q),
                Err(error) => {
                    if error.0 + error.1 < best.0 + best.1 {
                        best = error;
                    }
                }
            }
        }
        Err(ModelError::Unreachable { position_error: best.0, orientation_error: best.1 })
    }

    fn solve_ik_from(
        &self,
        ws: &mut Workspace,
        frame: &Frame,
        target: &Isometry3<f64>,
        rest: &[f64],
        mut q: Vec<f64>,
        options: &IkOptions,
    ) -> Result<Vec<f64>, (f64, f64)> {
        let n = self.dof();
        let zeros = vec![0.0; n];
        self.clamp_to_limits(&mut q);
        let mut jacobian = Matrix6xX::zeros(n);
        let mut errors = (f64::INFINITY, f64::INFINITY);
        let mut locked = vec![false; n];
        // The first half pulls towards rest; the second polishes the pose alone, so a rest
        // pull blocked by a joint limit cannot keep the task from converging.
        for iteration in 0..options.max_iterations {
            let rest_gain = if iteration < options.max_iterations / 2 { options.rest_gain } else { 0.0 };
            self.update_unchecked(ws, &q, &zeros);
            let pose = self.frame_pose(ws, frame);
            let mut error = pose_error(&pose, target);
            if options.position_only {
                error.fixed_rows_mut::<3>(3).fill(0.0);
            }
            errors = (error.fixed_rows::<3>(0).norm(), error.fixed_rows::<3>(3).norm());
            let converged = errors.0 < options.position_tolerance && errors.1 < options.orientation_tolerance;
            if converged && rest_gain == 0.0 {
                return Ok(q);
            }
            self.frame_jacobian(ws, frame, &mut jacobian);
            locked.fill(false);
            let mut step = DVector::zeros(n);
            // Twice: once free, once with the joints that the first step pushed past a limit
            // taken out of the Jacobian.
            for _ in 0..2 {
                let mut j = DMatrix::from_iterator(6, n, jacobian.iter().copied());
                if options.position_only {
                    j.rows_mut(3, 3).fill(0.0);
                }
                for (i, l) in locked.iter().enumerate() {
                    if *l {
                        j.column_mut(i).fill(0.0);
                    }
                }
                let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * options.damping.powi(2);
                let Some(inverse) = jjt.try_inverse() else { return Err(errors) };
                let pseudo = j.transpose() * inverse;
                let task = &pseudo * DVector::from_column_slice(error.as_slice());
                let to_rest = DVector::from_iterator(
                    n,
                    rest.iter()
                        .zip(&q)
                        .zip(&locked)
                        .map(|((r, v), l)| if *l { 0.0 } else { (r - v) * rest_gain }),
                );
                let null = &to_rest - &pseudo * (&j * &to_rest);
                step = task + null;
                let mut changed = false;
                for i in 0..n {
                    let joint = &self.joints[i];
                    let pushes_out =
                        (q[i] <= joint.lower && step[i] < 0.0) || (q[i] >= joint.upper && step[i] > 0.0);
                    if pushes_out && !locked[i] {
                        locked[i] = true;
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
            }
            let largest = step.amax();
            if largest > options.max_step {
                step *= options.max_step / largest;
            }
            if converged && step.amax() < 1e-9 {
                return Ok(q);
            }
            for i in 0..n {
                q[i] += step[i];
            }
            self.clamp_to_limits(&mut q);
        }
        Err(errors)
    }
}
