//! Kinematics and dynamics of a [`Chain`], Pinocchio-style: the chain is the model, a
//! [`Workspace`] holds everything an algorithm computes, allocated once.
//!
//! All quantities are in the base frame, about the base origin where a reference point is
//! needed. This keeps every algorithm a plain loop over the chain with 3-vector algebra
//! (no 6×6 spatial matrices), which is what makes a 7-DoF RNEA or CRBA well under a
//! microsecond.

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Matrix6xX, Rotation3, Translation3, UnitQuaternion, Vector3, Vector4,
    Vector6,
};

use crate::ModelError;
use crate::chain::{Chain, Frame, JointKind};
use crate::ldlt::LdltFactor;

/// Buffers for one chain's algorithms; create once with [`Workspace::new`], reuse every step.
#[derive(Debug, Clone)]
pub struct Workspace {
    n: usize,
    /// World rotation of each body frame.
    rot: Vec<Matrix3<f64>>,
    /// World position of each body frame origin (on the joint axis for revolute joints).
    pos: Vec<Vector3<f64>>,
    /// World joint axes.
    axis: Vec<Vector3<f64>>,
    /// World centres of mass.
    com: Vec<Vector3<f64>>,
    /// World inertias about the centres of mass.
    inertia: Vec<Matrix3<f64>>,
    /// Angular velocity of each body.
    omega: Vec<Vector3<f64>>,
    /// Velocity of each body frame origin.
    vel: Vec<Vector3<f64>>,
    /// Velocity-product accelerations (q̈ = 0, no gravity): angular and of the frame origin.
    bias_domega: Vec<Vector3<f64>>,
    bias_acc: Vec<Vector3<f64>>,
    qd: Vec<f64>,
    /// (sin, cos) of each revolute joint's angle.
    sin_cos: Vec<(f64, f64)>,
    // RNEA scratch.
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
    /// CRBA scratch: each joint's motion subspace as a twist at the base origin.
    motion_angular: Vec<Vector3<f64>>,
    motion_linear: Vec<Vector3<f64>>,
    /// The joint-space mass matrix after [`Chain::mass_matrix`] (also after
    /// [`Chain::factor_mass_matrix`], which computes it first).
    pub mass_matrix: DMatrix<f64>,
    factor: LdltFactor,
    has_state: bool,
    /// False after [`Chain::update_for_dynamics_unchecked`], which skips `vel` and the bias terms.
    has_linear_velocities: bool,
}

impl Workspace {
    /// Buffers sized for `chain`.
    pub fn new(chain: &Chain) -> Self {
        let n = chain.dof();
        let v = vec![Vector3::zeros(); n];
        let m = vec![Matrix3::zeros(); n];
        Self {
            n,
            rot: m.clone(),
            pos: v.clone(),
            axis: v.clone(),
            com: v.clone(),
            inertia: m,
            omega: v.clone(),
            vel: v.clone(),
            bias_domega: v.clone(),
            bias_acc: v.clone(),
            qd: vec![0.0; n],
            sin_cos: vec![(0.0, 1.0); n],
            force: v.clone(),
            moment: v.clone(),
            motion_angular: v.clone(),
            motion_linear: v,
            mass_matrix: DMatrix::zeros(n, n),
            factor: LdltFactor::new(n),
            has_state: false,
            has_linear_velocities: false,
        }
    }
}

/// Whether a unit quaternion is exactly the identity (a URDF `rpy="0 0 0"`).
#[inline]
fn is_identity(rotation: &UnitQuaternion<f64>) -> bool {
    rotation.quaternion().coords == Vector4::new(0.0, 0.0, 0.0, 1.0)
}

#[inline]
fn rotation_about(axis: &Vector3<f64>, (s, c): (f64, f64)) -> Matrix3<f64> {
    // Rodrigues, R = c I + s [a]× + (1 − c) a aᵀ for the unit vector a, entry by entry
    // (no matrix products).
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    let (txy, txz, tyz) = (t * x * y, t * x * z, t * y * z);
    Matrix3::new(
        t * x * x + c,
        txy - s * z,
        txz + s * y,
        txy + s * z,
        t * y * y + c,
        tyz - s * x,
        txz - s * y,
        tyz + s * x,
        t * z * z + c,
    )
}

/// `Some((k, ±1))` when `axis` is ±eₖ.
#[inline(always)]
fn coordinate_axis(axis: &Vector3<f64>) -> Option<(usize, f64)> {
    let coordinate = |k: usize| {
        let others = [(k + 1) % 3, (k + 2) % 3];
        (axis[k].abs() == 1.0 && axis[others[0]] == 0.0 && axis[others[1]] == 0.0).then_some((k, axis[k]))
    };
    coordinate(0).or_else(|| coordinate(1)).or_else(|| coordinate(2))
}

/// `r · R(axis, angle)` for a revolute joint. About a coordinate axis (the common case,
/// and every joint of the human arm) only two columns of `r` mix, a quarter of the
/// multiplications of the general product (Pinocchio specialises such joints likewise).
#[inline(always)]
fn rotate_about(r: &Matrix3<f64>, axis: &Vector3<f64>, (sin, cos): (f64, f64)) -> Matrix3<f64> {
    let Some((k, sign)) = coordinate_axis(axis) else {
        return r * rotation_about(axis, (sin, cos));
    };
    let (s, c) = (sign * sin, cos);
    // R_k(θ) turns axis k+1 towards k+2: columns (a, b) = (k+1, k+2) of r become
    // (c·a + s·b, −s·a + c·b). Whole columns with constant indices: element stores at a
    // computed index followed by vector loads of the same matrix stall store forwarding.
    let (x, y, z) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
    let turn = |a: Vector3<f64>, b: Vector3<f64>| (a * c + b * s, b * c - a * s);
    match k {
        0 => {
            let (y, z) = turn(y, z);
            Matrix3::from_columns(&[x, y, z])
        }
        1 => {
            let (z, x) = turn(z, x);
            Matrix3::from_columns(&[x, y, z])
        }
        _ => {
            let (x, y) = turn(x, y);
            Matrix3::from_columns(&[x, y, z])
        }
    }
}

/// R I Rᵀ for a body inertia I in body axes. URDF inertias are mostly diagonal in the link
/// frame (Σ λₖ rₖ rₖᵀ over R's columns: half the products) and often isotropic (massless
/// intermediate links given a small λ 1 to keep M regular: R λ 1 Rᵀ = λ 1, no products).
#[inline(always)]
fn world_inertia(r: &Matrix3<f64>, inertia: &Matrix3<f64>) -> Matrix3<f64> {
    let i = inertia;
    let diagonal = i[(0, 1)] == 0.0
        && i[(0, 2)] == 0.0
        && i[(1, 2)] == 0.0
        && i[(1, 0)] == 0.0
        && i[(2, 0)] == 0.0
        && i[(2, 1)] == 0.0;
    if !diagonal {
        return r * inertia * r.transpose();
    }
    let (l0, l1, l2) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
    if l0 == l1 && l1 == l2 {
        return Matrix3::from_diagonal_element(l0);
    }
    let entry = |a: usize, b: usize| {
        l0 * r[(a, 0)] * r[(b, 0)] + l1 * r[(a, 1)] * r[(b, 1)] + l2 * r[(a, 2)] * r[(b, 2)]
    };
    let (xy, xz, yz) = (entry(0, 1), entry(0, 2), entry(1, 2));
    Matrix3::new(entry(0, 0), xy, xz, xy, entry(1, 1), yz, xz, yz, entry(2, 2))
}

/// Modes of the kinematic pass: at rest (no velocity terms, zeroed), for dynamics (angular
/// velocities only), full.
const AT_REST: u8 = 0;
const DYNAMICS: u8 = 1;
const FULL: u8 = 2;

impl Chain {
    fn check(&self, ws: &Workspace, values: &[f64], what: &str) -> Result<(), ModelError> {
        if ws.n != self.dof() {
            return Err(ModelError::Dimension(format!(
                "workspace built for {} joints used with a {}-joint chain",
                ws.n,
                self.dof()
            )));
        }
        if values.len() != self.dof() {
            return Err(ModelError::Dimension(format!(
                "{what} has {} entries, the chain {} joints",
                values.len(),
                self.dof()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NotFinite(format!(
                "{what}[{i}] (joint `{}`) is {}",
                self.joints[i].name, values[i]
            )));
        }
        Ok(())
    }

    /// Forward kinematics and velocities at (q, q̇): body poses, world inertias, body
    /// velocities and the velocity-product accelerations every later query uses.
    pub fn update(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<(), ModelError> {
        self.check(ws, q, "q")?;
        self.check(ws, qd, "q̇")?;
        self.update_unchecked(ws, q, qd);
        Ok(())
    }

    /// [`Chain::update`] without the size and finiteness checks (hot loops that checked once).
    pub fn update_unchecked(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
        debug_assert!(q.len() == self.dof() && qd.len() == self.dof() && ws.n == self.dof());
        self.update_pass::<FULL>(ws, q, qd);
    }

    /// What forward and inverse dynamics and the mass matrix need at (q, q̇), and no more:
    /// poses, axes, inertias and angular velocities, without the linear velocities and
    /// velocity-product accelerations (an integrator's intermediate stages). Point and frame
    /// velocity queries panic until the next [`Chain::update`]. Unchecked like
    /// [`Chain::update_unchecked`].
    pub fn update_for_dynamics_unchecked(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
        debug_assert!(q.len() == self.dof() && qd.len() == self.dof() && ws.n == self.dof());
        self.update_pass::<DYNAMICS>(ws, q, qd);
    }

    /// [`Chain::update`] at rest (q̇ = 0): poses, axes and inertias only, the velocity terms
    /// set to zero without being computed. What the mass matrix, Jacobians and gravity
    /// torques need; q must be finite and of the chain's size (unchecked).
    pub fn update_at_rest_unchecked(&self, ws: &mut Workspace, q: &[f64]) {
        debug_assert!(q.len() == self.dof() && ws.n == self.dof());
        self.update_pass::<AT_REST>(ws, q, &[]);
    }

    fn update_pass<const MODE: u8>(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.update_pass_avx2::<MODE>(ws, q, qd) };
        }
        self.update_pass_body::<MODE>(ws, q, qd)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn update_pass_avx2<const MODE: u8>(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
        self.update_pass_body::<MODE>(ws, q, qd)
    }

    #[inline(always)]
    fn update_pass_body<const MODE: u8>(&self, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
        // The joints' sines and cosines first, all at once (vectorised; inside the loop each
        // would wait on the frame before it). A prismatic joint's entry is computed, unused.
        crate::trig::sin_cos_into(q, &mut ws.sin_cos);
        let mut r_prev = Matrix3::identity();
        let mut p_prev = Vector3::zeros();
        let mut w_prev = Vector3::zeros();
        let mut v_prev = Vector3::zeros();
        let mut dw_prev = Vector3::zeros();
        let mut a_prev = Vector3::zeros();
        for (i, joint) in self.joints.iter().enumerate() {
            // Most URDF joint frames are not rotated against their parent's: skip the product.
            let r_origin = if is_identity(&joint.origin.rotation) {
                r_prev
            } else {
                r_prev * joint.origin.rotation.to_rotation_matrix().matrix()
            };
            let p_origin = p_prev + r_prev * joint.origin.translation.vector;
            let z = r_origin * joint.axis;
            let (rot, pos) = match joint.kind {
                JointKind::Revolute => (rotate_about(&r_origin, &joint.axis, ws.sin_cos[i]), p_origin),
                JointKind::Prismatic => (r_origin, p_origin + z * q[i]),
            };
            let body = &self.bodies[i];
            ws.rot[i] = rot;
            ws.pos[i] = pos;
            ws.axis[i] = z;
            // Massless intermediate links carry no centre of mass (URDF links between the
            // axes of a spherical joint): pos + R·0 is pos exactly.
            ws.com[i] = if body.com == Vector3::zeros() { pos } else { pos + rot * body.com };
            ws.inertia[i] = world_inertia(&rot, &body.inertia);
            if MODE == DYNAMICS {
                if joint.kind == JointKind::Revolute {
                    w_prev += z * qd[i];
                }
                ws.omega[i] = w_prev;
                ws.qd[i] = qd[i];
            } else if MODE == FULL {
                let (omega, dw) = match joint.kind {
                    JointKind::Revolute => (w_prev + z * qd[i], dw_prev + w_prev.cross(&z) * qd[i]),
                    JointKind::Prismatic => (w_prev, dw_prev),
                };
                let r = pos - p_prev;
                let mut vel = v_prev + w_prev.cross(&r);
                let mut acc = a_prev + dw_prev.cross(&r) + w_prev.cross(&w_prev.cross(&r));
                if joint.kind == JointKind::Prismatic {
                    vel += z * qd[i];
                    acc += w_prev.cross(&z) * (2.0 * qd[i]);
                }
                ws.omega[i] = omega;
                ws.vel[i] = vel;
                ws.bias_domega[i] = dw;
                ws.bias_acc[i] = acc;
                ws.qd[i] = qd[i];
                (w_prev, v_prev, dw_prev, a_prev) = (omega, vel, dw, acc);
            } else {
                ws.omega[i] = Vector3::zeros();
                ws.vel[i] = Vector3::zeros();
                ws.bias_domega[i] = Vector3::zeros();
                ws.bias_acc[i] = Vector3::zeros();
                ws.qd[i] = 0.0;
            }
            (r_prev, p_prev) = (rot, pos);
        }
        ws.has_state = true;
        ws.has_linear_velocities = MODE != DYNAMICS;
    }

    fn body_pose(&self, ws: &Workspace, body: Option<usize>) -> (Matrix3<f64>, Vector3<f64>) {
        match body {
            Some(b) => (ws.rot[b], ws.pos[b]),
            None => (Matrix3::identity(), Vector3::zeros()),
        }
    }

    /// Pose of `frame` in the base frame (after [`Chain::update`]).
    pub fn frame_pose(&self, ws: &Workspace, frame: &Frame) -> Isometry3<f64> {
        let (r, p) = self.body_pose(ws, frame.body);
        let rotation = r * frame.offset.rotation.to_rotation_matrix().matrix();
        let translation = p + r * frame.offset.translation.vector;
        Isometry3::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation)),
        )
    }

    /// Rotation matrix and position of `frame` (cheaper than [`Chain::frame_pose`]).
    pub fn frame_rotation_position(&self, ws: &Workspace, frame: &Frame) -> (Matrix3<f64>, Vector3<f64>) {
        let (r, p) = self.body_pose(ws, frame.body);
        let position = p + r * frame.offset.translation.vector;
        // Most frames (link origins, repulsion points) are not rotated against their body.
        if is_identity(&frame.offset.rotation) {
            return (r, position);
        }
        (r * frame.offset.rotation.to_rotation_matrix().matrix(), position)
    }

    /// World position of `frame`'s origin (its rotation not computed).
    fn frame_position(&self, ws: &Workspace, frame: &Frame) -> Vector3<f64> {
        let (r, p) = self.body_pose(ws, frame.body);
        p + r * frame.offset.translation.vector
    }

    /// World position of a point given in `frame`'s coordinates.
    pub fn point_position(&self, ws: &Workspace, frame: &Frame, local: &Vector3<f64>) -> Vector3<f64> {
        if *local == Vector3::zeros() {
            return self.frame_position(ws, frame);
        }
        let (r, p) = self.frame_rotation_position(ws, frame);
        p + r * local
    }

    /// Geometric Jacobian (rows: linear velocity, angular velocity) of the world point `point`
    /// moving with `body`. Columns of joints after the body are zero.
    pub fn point_jacobian(
        &self,
        ws: &Workspace,
        body: Option<usize>,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) {
        debug_assert_eq!(out.ncols(), self.dof());
        out.fill(0.0);
        let Some(last) = body else { return };
        for j in 0..=last {
            let z = ws.axis[j];
            let (linear, angular) = match self.joints[j].kind {
                JointKind::Revolute => (z.cross(&(point - ws.pos[j])), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            out.fixed_view_mut::<3, 1>(0, j).copy_from(&linear);
            out.fixed_view_mut::<3, 1>(3, j).copy_from(&angular);
        }
    }

    /// Adds Jᵀ f to `out`, J the linear rows of [`Chain::point_jacobian`] at the world
    /// `point` moving with `body`: the joint torques of the force `force` there (or, for a
    /// unit direction, the Jacobian's row along it), without forming J.
    pub fn add_point_jacobian_transpose(
        &self,
        ws: &Workspace,
        body: Option<usize>,
        point: &Vector3<f64>,
        force: &Vector3<f64>,
        out: &mut [f64],
    ) {
        debug_assert_eq!(out.len(), self.dof());
        let Some(last) = body else { return };
        for j in 0..=last {
            let z = ws.axis[j];
            // (z × r)·f = z·(r × f).
            out[j] += match self.joints[j].kind {
                JointKind::Revolute => z.dot(&(point - ws.pos[j]).cross(force)),
                JointKind::Prismatic => z.dot(force),
            };
        }
    }

    /// Geometric Jacobian of `frame`'s origin and orientation.
    pub fn frame_jacobian(&self, ws: &Workspace, frame: &Frame, out: &mut Matrix6xX<f64>) {
        let p = self.frame_position(ws, frame);
        self.point_jacobian(ws, frame.body, &p, out);
    }

    /// Twist (linear velocity of the point, angular velocity) of a world point moving with `body`.
    pub fn point_velocity(&self, ws: &Workspace, body: Option<usize>, point: &Vector3<f64>) -> Vector6<f64> {
        assert!(ws.has_linear_velocities, "point velocity after update_for_dynamics_unchecked");
        let Some(b) = body else { return Vector6::zeros() };
        let v = ws.vel[b] + ws.omega[b].cross(&(point - ws.pos[b]));
        Vector6::new(v.x, v.y, v.z, ws.omega[b].x, ws.omega[b].y, ws.omega[b].z)
    }

    /// J̇ q̇ of a world point moving with `body`: its acceleration when q̈ = 0 (no gravity).
    pub fn point_bias_acceleration(
        &self,
        ws: &Workspace,
        body: Option<usize>,
        point: &Vector3<f64>,
    ) -> Vector6<f64> {
        assert!(ws.has_linear_velocities, "bias acceleration after update_for_dynamics_unchecked");
        let Some(b) = body else { return Vector6::zeros() };
        let d = point - ws.pos[b];
        let w = ws.omega[b];
        let a = ws.bias_acc[b] + ws.bias_domega[b].cross(&d) + w.cross(&w.cross(&d));
        let dw = ws.bias_domega[b];
        Vector6::new(a.x, a.y, a.z, dw.x, dw.y, dw.z)
    }

    /// Twist of `frame`.
    pub fn frame_velocity(&self, ws: &Workspace, frame: &Frame) -> Vector6<f64> {
        let p = self.frame_position(ws, frame);
        self.point_velocity(ws, frame.body, &p)
    }

    /// Twist of `frame` as J(q) q̇, summed over the joints' axes: the same twist as
    /// [`Chain::frame_velocity`] up to rounding, and valid after
    /// [`Chain::update_for_dynamics_unchecked`], which skips the linear velocities (a
    /// simulator that needs the hand's twist but no bias accelerations).
    pub fn frame_velocity_from_axes(&self, ws: &Workspace, frame: &Frame) -> Vector6<f64> {
        debug_assert!(ws.has_state);
        let Some(last) = frame.body else { return Vector6::zeros() };
        let point = self.frame_position(ws, frame);
        let mut linear = Vector3::zeros();
        for j in 0..=last {
            let z = ws.axis[j];
            linear += match self.joints[j].kind {
                JointKind::Revolute => z.cross(&(point - ws.pos[j])) * ws.qd[j],
                JointKind::Prismatic => z * ws.qd[j],
            };
        }
        let w = ws.omega[last];
        Vector6::new(linear.x, linear.y, linear.z, w.x, w.y, w.z)
    }

    /// J̇ q̇ of `frame`.
    pub fn frame_bias_acceleration(&self, ws: &Workspace, frame: &Frame) -> Vector6<f64> {
        let p = self.frame_position(ws, frame);
        self.point_bias_acceleration(ws, frame.body, &p)
    }

    /// Recursive Newton-Euler at the workspace's (q, q̇): τ = M q̈ + C q̇ + g, with q̈ from
    /// `qdd` when `ACCELERATION` (else 0 and `qdd` unused), q̇ when `VELOCITY` (else taken as
    /// 0) and gravity when `GRAVITY`. Constant flags: each use compiles without the terms it
    /// does not have (forward dynamics' q̈ = 0 pass, gravity compensation's static one).
    fn rnea_pass<const ACCELERATION: bool, const VELOCITY: bool, const GRAVITY: bool>(
        &self,
        ws: &mut Workspace,
        qdd: &[f64],
        tau: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.rnea_pass_avx2::<ACCELERATION, VELOCITY, GRAVITY>(ws, qdd, tau) };
        }
        self.rnea_pass_body::<ACCELERATION, VELOCITY, GRAVITY>(ws, qdd, tau)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn rnea_pass_avx2<const ACCELERATION: bool, const VELOCITY: bool, const GRAVITY: bool>(
        &self,
        ws: &mut Workspace,
        qdd: &[f64],
        tau: &mut [f64],
    ) {
        self.rnea_pass_body::<ACCELERATION, VELOCITY, GRAVITY>(ws, qdd, tau)
    }

    #[inline(always)]
    fn rnea_pass_body<const ACCELERATION: bool, const VELOCITY: bool, const GRAVITY: bool>(
        &self,
        ws: &mut Workspace,
        qdd: &[f64],
        tau: &mut [f64],
    ) {
        let n = self.dof();
        debug_assert!(ws.has_state);
        assert!(tau.len() == n && (!ACCELERATION || qdd.len() == n), "one value per joint");
        let mut p_prev = Vector3::zeros();
        let mut w_prev = Vector3::zeros();
        let mut dw_prev = Vector3::zeros();
        let mut a_prev = if GRAVITY { -self.gravity } else { Vector3::zeros() };
        for i in 0..n {
            let z = ws.axis[i];
            let r = ws.pos[i] - p_prev;
            let mut acc = a_prev + dw_prev.cross(&r);
            if VELOCITY {
                acc += w_prev.cross(&w_prev.cross(&r));
            }
            let dw = match self.joints[i].kind {
                JointKind::Revolute => {
                    let mut dw = dw_prev;
                    if VELOCITY {
                        dw += w_prev.cross(&z) * ws.qd[i];
                    }
                    if ACCELERATION {
                        dw += z * qdd[i];
                    }
                    dw
                }
                JointKind::Prismatic => {
                    if VELOCITY {
                        acc += w_prev.cross(&z) * (2.0 * ws.qd[i]);
                    }
                    if ACCELERATION {
                        acc += z * qdd[i];
                    }
                    dw_prev
                }
            };
            let inertia = &ws.inertia[i];
            let mut moment = inertia * dw;
            if VELOCITY {
                let omega = ws.omega[i];
                moment += omega.cross(&(inertia * omega));
                w_prev = omega;
            }
            let mass = self.bodies[i].mass;
            if mass == 0.0 {
                // A massless link (rotational inertia only): no force, and the moment of a
                // zero force adds exact zeros; skipping them changes no result.
                ws.force[i] = Vector3::zeros();
                ws.moment[i] = moment;
            } else {
                let d = ws.com[i] - ws.pos[i];
                let mut a_com = acc + dw.cross(&d);
                if VELOCITY {
                    let omega = ws.omega[i];
                    a_com += omega.cross(&omega.cross(&d));
                }
                let force = a_com * mass;
                ws.force[i] = force;
                ws.moment[i] = moment + d.cross(&force);
            }
            (p_prev, dw_prev, a_prev) = (ws.pos[i], dw, acc);
        }
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut p_next = Vector3::zeros();
        for i in (0..n).rev() {
            let moment = ws.moment[i] + n_next + (p_next - ws.pos[i]).cross(&f_next);
            let f = ws.force[i] + f_next;
            tau[i] = match self.joints[i].kind {
                JointKind::Revolute => ws.axis[i].dot(&moment),
                JointKind::Prismatic => ws.axis[i].dot(&f),
            };
            (f_next, n_next, p_next) = (f, moment, ws.pos[i]);
        }
    }

    /// Inverse dynamics (recursive Newton-Euler) at the workspace's state: the joint
    /// torques that produce `qdd` under gravity.
    pub fn inverse_dynamics(&self, ws: &mut Workspace, qdd: &[f64], tau: &mut [f64]) {
        self.rnea_pass::<true, true, true>(ws, qdd, tau);
    }

    /// Inverse dynamics from scratch: [`Chain::update`] then [`Chain::inverse_dynamics`].
    pub fn rnea(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) -> Result<(), ModelError> {
        self.update(ws, q, qd)?;
        self.check(ws, qdd, "q̈")?;
        if tau.len() != self.dof() {
            return Err(ModelError::Dimension(format!(
                "τ has {} entries, the chain {} joints",
                tau.len(),
                self.dof()
            )));
        }
        self.inverse_dynamics(ws, qdd, tau);
        Ok(())
    }

    /// h(q, q̇) = C(q, q̇) q̇ + g(q) at the workspace's state.
    pub fn nonlinear_effects(&self, ws: &mut Workspace, h: &mut [f64]) {
        self.rnea_pass::<false, true, true>(ws, &[], h);
    }

    /// Gravity torques g(q) at the workspace's configuration.
    pub fn gravity_torques(&self, ws: &mut Workspace, g: &mut [f64]) {
        self.rnea_pass::<false, false, true>(ws, &[], g);
    }

    /// Coriolis and centrifugal torques C(q, q̇) q̇ (no gravity).
    pub fn coriolis_torques(&self, ws: &mut Workspace, c: &mut [f64]) {
        self.rnea_pass::<false, true, false>(ws, &[], c);
    }

    /// Joint-space mass matrix by the composite-rigid-body algorithm, into
    /// `ws.mass_matrix` (after [`Chain::update`]).
    pub fn mass_matrix<'w>(&self, ws: &'w mut Workspace) -> &'w DMatrix<f64> {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { self.mass_matrix_avx2(ws) };
            return &ws.mass_matrix;
        }
        self.mass_matrix_body(ws);
        &ws.mass_matrix
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn mass_matrix_avx2(&self, ws: &mut Workspace) {
        self.mass_matrix_body(ws)
    }

    #[inline(always)]
    fn mass_matrix_body(&self, ws: &mut Workspace) {
        debug_assert!(ws.has_state);
        let n = self.dof();
        // Composite inertia of bodies i..n about the base origin: mass, first moment, and the
        // rotational inertia Ī = Σ I_c + m(|c|² 1 − c cᵀ).
        // Motion subspace of each joint as a twist at the base origin, once (the inner loop
        // below then takes two dot products per entry).
        for j in 0..n {
            let z = ws.axis[j];
            (ws.motion_angular[j], ws.motion_linear[j]) = match self.joints[j].kind {
                JointKind::Revolute => (z, ws.pos[j].cross(&z)),
                JointKind::Prismatic => (Vector3::zeros(), z),
            };
        }
        let mut mass = 0.0;
        let mut first = Vector3::zeros();
        // The composite's rotational inertia, symmetric: its six distinct entries
        // (xx, yy, zz, xy, xz, yz), each updated as the full matrix expression
        // Ī += I_c + (|c|² 1 − c cᵀ) m would update it (the same operations, half of them).
        let mut rotational = [0.0; 6];
        let dim = ws.mass_matrix.nrows();
        assert!(dim == n && ws.mass_matrix.ncols() == n, "the mass matrix is sized for the chain");
        for i in (0..n).rev() {
            let m = self.bodies[i].mass;
            let inertia = &ws.inertia[i];
            let c = ws.com[i];
            // A massless link adds its rotational inertia alone (its mass terms are zeros).
            let massless = m == 0.0;
            if !massless {
                mass += m;
                first += c * m;
            }
            let squared = c.norm_squared();
            for (entry, (a, b)) in rotational.iter_mut().zip([(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)])
            {
                let diagonal = if a == b { squared } else { 0.0 };
                *entry +=
                    if massless { inertia[(a, b)] } else { inertia[(a, b)] + (diagonal - c[a] * c[b]) * m };
            }
            let [xx, yy, zz, xy, xz, yz] = rotational;
            let rotational = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
            let (w, v) = (ws.motion_angular[i], ws.motion_linear[i]);
            // Momentum of the composite moving with that twist.
            let angular = rotational * w + first.cross(&v);
            let linear = v * mass + w.cross(&first);
            // Row i left of the diagonal and column i above it, through the column-major
            // storage (no per-entry index checks).
            let entries = ws.mass_matrix.as_mut_slice();
            let (motion_angular, motion_linear) = (&ws.motion_angular[..=i], &ws.motion_linear[..=i]);
            for (j, (a, l)) in motion_angular.iter().zip(motion_linear).enumerate() {
                let value = a.dot(&angular) + l.dot(&linear);
                entries[j * dim + i] = value;
                entries[i * dim + j] = value;
            }
        }
    }

    /// The Coriolis matrix C(q, q̇) in the Christoffel-consistent factorisation (Ṁ − 2C is
    /// skew-symmetric), into `out` (after [`Chain::update`]). O(n³); for analysis and
    /// tests — controllers use [`Chain::nonlinear_effects`].
    pub fn coriolis_matrix(&self, ws: &Workspace, out: &mut DMatrix<f64>) {
        assert!(ws.has_linear_velocities, "Coriolis matrix after update_for_dynamics_unchecked");
        let n = self.dof();
        out.fill(0.0);
        let mut jv = Matrix6xX::<f64>::zeros(n);
        let mut jv_dot = Matrix6xX::<f64>::zeros(n);
        for k in 0..n {
            let c = ws.com[k];
            let w = ws.omega[k];
            let v_com = ws.vel[k] + w.cross(&(c - ws.pos[k]));
            jv.fill(0.0);
            jv_dot.fill(0.0);
            for j in 0..=k {
                let z = ws.axis[j];
                let z_dot = ws.omega[j].cross(&z);
                let (lin, ang, lin_dot, ang_dot) = match self.joints[j].kind {
                    JointKind::Revolute => {
                        let r = c - ws.pos[j];
                        (z.cross(&r), z, z_dot.cross(&r) + z.cross(&(v_com - ws.vel[j])), z_dot)
                    }
                    JointKind::Prismatic => (z, Vector3::zeros(), z_dot, Vector3::zeros()),
                };
                jv.fixed_view_mut::<3, 1>(0, j).copy_from(&lin);
                jv.fixed_view_mut::<3, 1>(3, j).copy_from(&ang);
                jv_dot.fixed_view_mut::<3, 1>(0, j).copy_from(&lin_dot);
                jv_dot.fixed_view_mut::<3, 1>(3, j).copy_from(&ang_dot);
            }
            let m = self.bodies[k].mass;
            let inertia = ws.inertia[k];
            let (jl, ja) = (jv.fixed_rows::<3>(0), jv.fixed_rows::<3>(3));
            let (jl_dot, ja_dot) = (jv_dot.fixed_rows::<3>(0), jv_dot.fixed_rows::<3>(3));
            *out += jl.transpose() * jl_dot * m
                + ja.transpose() * (inertia * ja_dot)
                + ja.transpose() * (w.cross_matrix() * inertia) * ja;
        }
    }

    /// Kinetic energy at the workspace's state (J).
    pub fn kinetic_energy(&self, ws: &Workspace) -> f64 {
        assert!(ws.has_linear_velocities, "kinetic energy after update_for_dynamics_unchecked");
        (0..self.dof())
            .map(|k| {
                let w = ws.omega[k];
                let v = ws.vel[k] + w.cross(&(ws.com[k] - ws.pos[k]));
                0.5 * self.bodies[k].mass * v.norm_squared() + 0.5 * w.dot(&(ws.inertia[k] * w))
            })
            .sum()
    }

    /// Potential energy in gravity at the workspace's configuration (J, zero at the base origin).
    pub fn potential_energy(&self, ws: &Workspace) -> f64 {
        (0..self.dof()).map(|k| -self.bodies[k].mass * self.gravity.dot(&ws.com[k])).sum()
    }

    /// Forward dynamics at the workspace's state: q̈ = M⁻¹ (τ − h(q, q̇) − D q̇), with D the
    /// URDF joint damping. Allocation-free; fails only when M is not positive definite (a
    /// joint that moves no mass).
    pub fn forward_dynamics(
        &self,
        ws: &mut Workspace,
        tau: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = self.dof();
        debug_assert!(tau.len() == n && qdd.len() == n);
        self.nonlinear_effects(ws, qdd);
        for i in 0..n {
            qdd[i] = tau[i] - qdd[i] - self.joints[i].damping * ws.qd[i];
        }
        self.factor_mass_matrix(ws)?;
        ws.factor.solve(qdd);
        Ok(())
    }

    /// Solves M x = b in place with the factor of the last [`Chain::forward_dynamics`] or
    /// [`Chain::factor_mass_matrix`].
    pub fn solve_mass_matrix(&self, ws: &Workspace, b: &mut [f64]) {
        ws.factor.solve(b);
    }

    /// The factor of M from the last [`Chain::forward_dynamics`] or
    /// [`Chain::factor_mass_matrix`] (for solves with several right-hand sides).
    pub fn mass_factor<'w>(&self, ws: &'w Workspace) -> &'w LdltFactor {
        &ws.factor
    }

    /// Computes and factors M at the workspace's state (for repeated M⁻¹ solves).
    pub fn factor_mass_matrix(&self, ws: &mut Workspace) -> Result<(), ModelError> {
        self.mass_matrix(ws);
        ws.factor.factor(&ws.mass_matrix).map_err(|i| {
            ModelError::Singular(format!(
                "the mass matrix is not positive definite at joint `{}`",
                self.joints[i].name
            ))
        })
    }

    /// Joint velocities last passed to [`Chain::update`].
    pub fn velocities<'w>(&self, ws: &'w Workspace) -> &'w [f64] {
        &ws.qd
    }

    /// World position of body `i`'s frame origin (its joint, for a revolute joint).
    pub fn body_origin(&self, ws: &Workspace, i: usize) -> Vector3<f64> {
        ws.pos[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every buffer of two workspaces, bit for bit.
    #[cfg(target_arch = "x86_64")]
    fn assert_same(a: &Workspace, b: &Workspace, what: &str) {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let flat3 = |v: &[Vector3<f64>]| bits(&v.iter().flat_map(|x| x.iter().copied()).collect::<Vec<_>>());
        let flat33 = |v: &[Matrix3<f64>]| bits(&v.iter().flat_map(|x| x.iter().copied()).collect::<Vec<_>>());
        assert_eq!(flat33(&a.rot), flat33(&b.rot), "{what}: rotations");
        assert_eq!(flat33(&a.inertia), flat33(&b.inertia), "{what}: inertias");
        for (name, x, y) in [
            ("positions", &a.pos, &b.pos),
            ("axes", &a.axis, &b.axis),
            ("centres of mass", &a.com, &b.com),
            ("angular velocities", &a.omega, &b.omega),
            ("velocities", &a.vel, &b.vel),
            ("bias angular accelerations", &a.bias_domega, &b.bias_domega),
            ("bias accelerations", &a.bias_acc, &b.bias_acc),
            ("forces", &a.force, &b.force),
            ("moments", &a.moment, &b.moment),
        ] {
            assert_eq!(flat3(x), flat3(y), "{what}: {name}");
        }
        assert_eq!(bits(a.mass_matrix.as_slice()), bits(b.mass_matrix.as_slice()), "{what}: M");
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_builds_of_the_kernels_give_the_baseline_results_bit_for_bit() {
        if !crate::simd::has_avx2() {
            eprintln!("SKIPPED: this CPU has no AVX2 and FMA; only the baseline build runs here");
            return;
        }
        let iiwa = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_iiwa.urdf");
        let iiwa = Chain::from_urdf_file(&iiwa, Some("lbr_iiwa_link_0"), Some("lbr_iiwa_link_7")).unwrap();
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for chain in [crate::human_arm(), iiwa] {
            let n = chain.dof();
            let (mut base, mut avx2) = (Workspace::new(&chain), Workspace::new(&chain));
            for _ in 0..200 {
                let q: Vec<f64> = (0..n).map(|_| 2.0 * uniform()).collect();
                let qd: Vec<f64> = (0..n).map(|_| 3.0 * uniform()).collect();
                let qdd: Vec<f64> = (0..n).map(|_| 10.0 * uniform()).collect();
                let name = &chain.name;
                chain.update_pass_body::<FULL>(&mut base, &q, &qd);
                // SAFETY (each call): AVX2 and FMA detected above.
                unsafe { chain.update_pass_avx2::<FULL>(&mut avx2, &q, &qd) };
                assert_same(&base, &avx2, &format!("{name}: full pass"));
                let (mut t1, mut t2) = (vec![0.0; n], vec![0.0; n]);
                chain.rnea_pass_body::<true, true, true>(&mut base, &qdd, &mut t1);
                unsafe { chain.rnea_pass_avx2::<true, true, true>(&mut avx2, &qdd, &mut t2) };
                assert_eq!(t1, t2, "{name}: inverse dynamics");
                chain.rnea_pass_body::<false, true, true>(&mut base, &[], &mut t1);
                unsafe { chain.rnea_pass_avx2::<false, true, true>(&mut avx2, &[], &mut t2) };
                assert_eq!(t1, t2, "{name}: h(q, q̇)");
                chain.mass_matrix_body(&mut base);
                unsafe { chain.mass_matrix_avx2(&mut avx2) };
                assert_same(&base, &avx2, &format!("{name}: mass matrix"));
                let (mut f1, mut f2) = (LdltFactor::new(n), LdltFactor::new(n));
                let (r1, r2) =
                    (f1.factor_sized(&base.mass_matrix), unsafe { f2.factor_avx2(&avx2.mass_matrix) });
                assert_eq!((r1, &f1), (r2, &f2), "{name}: LDLᵀ");
                for mode in [DYNAMICS, AT_REST] {
                    if mode == DYNAMICS {
                        chain.update_pass_body::<DYNAMICS>(&mut base, &q, &qd);
                        unsafe { chain.update_pass_avx2::<DYNAMICS>(&mut avx2, &q, &qd) };
                    } else {
                        chain.update_pass_body::<AT_REST>(&mut base, &q, &[]);
                        unsafe { chain.update_pass_avx2::<AT_REST>(&mut avx2, &q, &[]) };
                    }
                    assert_same(&base, &avx2, &format!("{name}: pass {mode}"));
                }
            }
        }
    }

    #[test]
    fn the_world_inertia_is_the_general_product() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.4).into_inner();
        let general = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.1);
        for inertia in [
            Matrix3::from_diagonal(&Vector3::new(0.3, 0.2, 0.1)),
            Matrix3::from_diagonal_element(1e-4),
            general,
        ] {
            let expected = r * inertia * r.transpose();
            assert!((world_inertia(&r, &inertia) - expected).abs().max() < 1e-15, "{inertia}");
        }
    }

    #[test]
    fn the_coordinate_axis_rotation_is_the_general_product() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.4).into_inner();
        let axes = [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            -Vector3::y(),
            -Vector3::z(),
            Vector3::new(0.0, 0.6, 0.8),
        ];
        for axis in axes {
            for angle in [-2.7f64, -0.4, 0.0, 1.3, 3.1] {
                let fast = rotate_about(&r, &axis, angle.sin_cos());
                let general = r * rotation_about(&axis, angle.sin_cos());
                assert!((fast - general).abs().max() < 1e-15, "{axis:?} {angle}: {fast} vs {general}");
            }
        }
    }
}
