//! The serial chain: joints, rigid bodies and named frames, built from URDF.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::ModelError;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// One actuated joint of the chain.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of the joint frame in the previous body's frame (fixed joints before it folded in).
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad or m); infinite for continuous joints.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); infinite when the URDF gives none.
    pub velocity_limit: f64,
    /// Effort limit (N·m or N); infinite when the URDF gives none.
    pub effort_limit: f64,
    /// Viscous damping (N·m·s/rad) from the URDF `<dynamics>`; 0 when absent.
    pub damping: f64,
}

/// The rigid body a joint moves, with every link fixed to it folded in.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// kg.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, body axes (kg·m²).
    pub inertia: Matrix3<f64>,
}

impl Body {
    fn massless() -> Self {
        Self { mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() }
    }

    /// Adds a part with its own mass, centre of mass and inertia (all in this body's frame).
    fn absorb(&mut self, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) {
        let total = self.mass + mass;
        if total <= 0.0 {
            // Massless parts still have rotational inertia (a URDF gives intermediate links
            // a small one so that the mass matrix stays regular where their joint axes
            // align). Without mass the parallel-axis terms vanish: the tensors add as they are.
            self.inertia += inertia;
            return;
        }
        let new_com = (self.com * self.mass + com * mass) / total;
        let shift =
            |m: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
        self.inertia =
            self.inertia + shift(self.mass, self.com - new_com) + inertia + shift(mass, com - new_com);
        self.mass = total;
        self.com = new_com;
    }
}

/// A named frame rigidly attached to a body of the chain (or to the fixed base).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Index of the moving body, `None` for the base.
    pub body: Option<usize>,
    /// Pose of the frame in that body's frame.
    pub offset: Isometry3<f64>,
}

/// A serial kinematic chain with inertial parameters.
///
/// Bodies are numbered like joints: body `i` is moved by joint `i`. Everything is expressed in
/// the frame of the base link.
#[derive(Debug, Clone)]
pub struct Chain {
    pub(crate) name: String,
    pub(crate) base_link: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) bodies: Vec<Body>,
    pub(crate) frames: Vec<(String, Frame)>,
    pub(crate) tip: Frame,
    pub(crate) tip_link: String,
    pub(crate) gravity: Vector3<f64>,
}

fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's convention.
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
}

fn link_inertia(link: &urdf_rs::Link) -> Result<(f64, Vector3<f64>, Matrix3<f64>), ModelError> {
    let inertial = &link.inertial;
    let i = &inertial.inertia;
    let mass = inertial.mass.value;
    let local = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let bad = |reason: String| ModelError::Inertia { link: link.name.clone(), reason };
    if !mass.is_finite() || mass < 0.0 {
        return Err(bad(format!("mass {mass} is not a finite non-negative number")));
    }
    if local.iter().any(|v| !v.is_finite()) {
        return Err(bad("inertia has a non-finite entry".into()));
    }
    let eigen = local.symmetric_eigenvalues();
    let scale = eigen.amax().max(f64::MIN_POSITIVE);
    if eigen.min() < -1e-9 * scale {
        return Err(bad(format!(
            "inertia is not positive semi-definite (eigenvalues {:?})",
            eigen.as_slice()
        )));
    }
    let (a, b, c) = (eigen[0], eigen[1], eigen[2]);
    if a + b < c - 1e-9 * scale || a + c < b - 1e-9 * scale || b + c < a - 1e-9 * scale {
        return Err(bad("principal moments violate the triangle inequality: no rigid body has them".into()));
    }
    let pose = isometry(&inertial.origin);
    let rotation = pose.rotation.to_rotation_matrix();
    Ok((mass, pose.translation.vector, rotation.matrix() * local * rotation.matrix().transpose()))
}

impl Chain {
    /// Parses URDF text and extracts the chain from `base` to `tip` (link names). Without a
    /// base, the URDF's root link is used; without a tip, its only leaf.
    pub fn from_urdf_str(urdf: &str, base: Option<&str>, tip: Option<&str>) -> Result<Self, ModelError> {
        // A parser bug on hostile text must be an error, not a crash.
        let robot = humotion_sdk::panics::catch_quietly(|| urdf_rs::read_from_string(urdf))
            .map_err(|panic| ModelError::Parse(format!("the URDF parser failed on this text ({panic})")))?
            .map_err(|e| ModelError::Parse(e.to_string().lines().next().unwrap_or_default().to_owned()))?;
        Self::from_urdf(&robot, base, tip)
    }

    /// Reads a URDF file; see [`Chain::from_urdf_str`].
    pub fn from_urdf_file(
        path: &std::path::Path,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<Self, ModelError> {
        let text = humotion_sdk::files::read_to_string(path, humotion_sdk::files::MODEL_LIMIT)
            .map_err(|e| ModelError::Parse(format!("{}: {e}", path.display())))?;
        Self::from_urdf_str(&text, base, tip).map_err(|e| e.in_file(path))
    }

    /// Extracts the chain from a parsed URDF.
    pub fn from_urdf(
        robot: &urdf_rs::Robot,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<Self, ModelError> {
        let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let parent_joint: HashMap<&str, &urdf_rs::Joint> =
            robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for joint in &robot.joints {
            for link in [&joint.parent.link, &joint.child.link] {
                if !links.contains_key(link.as_str()) {
                    return Err(ModelError::Structure(format!(
                        "joint `{}` names link `{link}`, which the URDF does not define",
                        joint.name
                    )));
                }
            }
            children.entry(joint.parent.link.as_str()).or_default().push(joint);
        }
        let base = match base {
            Some(name) if links.contains_key(name) => name,
            Some(name) => return Err(ModelError::UnknownLink(name.into())),
            None => {
                let roots: Vec<&str> = robot
                    .links
                    .iter()
                    .map(|l| l.name.as_str())
                    .filter(|n| !parent_joint.contains_key(n))
                    .collect();
                match roots.as_slice() {
                    [root] => *root,
                    _ => {
                        return Err(ModelError::Structure(format!(
                            "expected one root link, found {roots:?}"
                        )));
                    }
                }
            }
        };
        let tip = match tip {
            Some(name) if links.contains_key(name) => name,
            Some(name) => return Err(ModelError::UnknownLink(name.into())),
            None => {
                let leaves: Vec<&str> = robot
                    .links
                    .iter()
                    .map(|l| l.name.as_str())
                    .filter(|n| !children.contains_key(n) && *n != base)
                    .collect();
                match leaves.as_slice() {
                    [leaf] => *leaf,
                    _ => {
                        return Err(ModelError::Structure(format!(
                            "the URDF has leaves {leaves:?}: name the tip link"
                        )));
                    }
                }
            }
        };
        // Joints from the base down to the tip.
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(joint) = parent_joint.get(link) else {
                return Err(ModelError::Structure(format!("link `{tip}` does not descend from `{base}`")));
            };
            if path.len() > robot.joints.len() {
                return Err(ModelError::Structure("the joints form a cycle".into()));
            }
            path.push(*joint);
            link = joint.parent.link.as_str();
        }
        path.reverse();

        let mut chain = Chain {
            name: robot.name.clone(),
            base_link: base.into(),
            joints: Vec::new(),
            bodies: Vec::new(),
            frames: vec![(base.into(), Frame { body: None, offset: Isometry3::identity() })],
            tip: Frame { body: None, offset: Isometry3::identity() },
            tip_link: tip.into(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
        };
        // `pending` is the pose of the current link in the current body's frame.
        let mut body: Option<usize> = None;
        let mut pending = Isometry3::identity();
        let on_path: Vec<&str> = path.iter().map(|j| j.child.link.as_str()).collect();
        chain.fold_fixed_side_links(base, None, Isometry3::identity(), &children, &links, &on_path)?;
        for joint in &path {
            let origin = pending * isometry(&joint.origin);
            let child = joint.child.link.as_str();
            let kind = match joint.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                ref other => {
                    return Err(ModelError::Structure(format!(
                        "joint `{}` is of type {other:?}; a serial chain takes revolute, continuous, prismatic and fixed joints",
                        joint.name
                    )));
                }
            };
            let Some(kind) = kind else {
                pending = origin;
                chain.attach(child, body, pending, &links)?;
                chain.fold_fixed_side_links(child, body, pending, &children, &links, &on_path)?;
                continue;
            };
            let axis = Vector3::from(joint.axis.xyz.0);
            let norm = axis.norm();
            if !(norm.is_finite() && norm > 1e-9) {
                return Err(ModelError::Structure(format!(
                    "joint `{}` has a zero or invalid axis",
                    joint.name
                )));
            }
            let continuous = matches!(joint.joint_type, urdf_rs::JointType::Continuous);
            let limit = &joint.limit;
            let numbers = [
                ("lower", limit.lower),
                ("upper", limit.upper),
                ("effort", limit.effort),
                ("velocity", limit.velocity),
            ];
            if let Some((key, value)) = numbers.iter().find(|(_, v)| !v.is_finite()) {
                return Err(ModelError::Structure(format!(
                    "joint `{}` has a {key} limit of {value}",
                    joint.name
                )));
            }
            if !continuous && limit.lower > limit.upper {
                return Err(ModelError::Structure(format!(
                    "joint `{}` has inverted limits: lower {} > upper {}",
                    joint.name, limit.lower, limit.upper
                )));
            }
            if let Some((key, value)) = numbers[2..].iter().find(|(_, v)| *v < 0.0) {
                return Err(ModelError::Structure(format!(
                    "joint `{}` has a negative {key} limit ({value})",
                    joint.name
                )));
            }
            // lower == upper is how urdf-rs reads a joint without position limits.
            let (lower, upper) = if continuous || limit.lower == limit.upper {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (limit.lower, limit.upper)
            };
            let positive_or_infinite = |v: f64| if v > 0.0 && v.is_finite() { v } else { f64::INFINITY };
            chain.joints.push(Joint {
                name: joint.name.clone(),
                kind,
                origin,
                axis: axis / norm,
                lower,
                upper,
                velocity_limit: positive_or_infinite(limit.velocity),
                effort_limit: positive_or_infinite(limit.effort),
                damping: joint.dynamics.as_ref().map_or(0.0, |d| d.damping.max(0.0)),
            });
            chain.bodies.push(Body::massless());
            let index = chain.bodies.len() - 1;
            body = Some(index);
            pending = Isometry3::identity();
            chain.attach(child, body, pending, &links)?;
            chain.fold_fixed_side_links(child, body, pending, &children, &links, &on_path)?;
        }
        if chain.joints.is_empty() {
            return Err(ModelError::Structure(format!("no movable joint between `{base}` and `{tip}`")));
        }
        chain.tip = Frame { body, offset: pending };
        Ok(chain)
    }

    /// Records `link` as a frame of `body` at `pose` and adds its inertia to that body.
    fn attach(
        &mut self,
        link: &str,
        body: Option<usize>,
        pose: Isometry3<f64>,
        links: &HashMap<&str, &urdf_rs::Link>,
    ) -> Result<(), ModelError> {
        self.frames.push((link.into(), Frame { body, offset: pose }));
        let Some(index) = body else { return Ok(()) };
        let Some(urdf_link) = links.get(link) else { return Err(ModelError::UnknownLink(link.into())) };
        let (mass, com, inertia) = link_inertia(urdf_link)?;
        let rotation = pose.rotation.to_rotation_matrix();
        let com_in_body = (pose * nalgebra::Point3::from(com)).coords;
        self.bodies[index].absorb(
            mass,
            com_in_body,
            rotation.matrix() * inertia * rotation.matrix().transpose(),
        );
        Ok(())
    }

    /// Folds links hanging off `link` by fixed joints (sensors, flanges) into its body.
    /// Branches that move are not part of a serial chain and are left out.
    fn fold_fixed_side_links(
        &mut self,
        link: &str,
        body: Option<usize>,
        pose: Isometry3<f64>,
        children: &HashMap<&str, Vec<&urdf_rs::Joint>>,
        links: &HashMap<&str, &urdf_rs::Link>,
        on_path: &[&str],
    ) -> Result<(), ModelError> {
        for joint in children.get(link).map(Vec::as_slice).unwrap_or_default() {
            let child = joint.child.link.as_str();
            if on_path.contains(&child) || !matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
                continue;
            }
            let child_pose = pose * isometry(&joint.origin);
            self.attach(child, body, child_pose, links)?;
            self.fold_fixed_side_links(child, body, child_pose, children, links, on_path)?;
        }
        Ok(())
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The actuated joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joints, for adjusting damping or limits after loading.
    pub fn joints_mut(&mut self) -> &mut [Joint] {
        &mut self.joints
    }

    /// The moving bodies, with fixed links folded in.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The base link's name.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The tip link's name.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// The tip (end-effector) frame.
    pub fn tip(&self) -> Frame {
        self.tip
    }

    /// The frame of any link on the chain (or folded into it), by URDF name.
    pub fn frame(&self, link: &str) -> Result<Frame, ModelError> {
        self.frames
            .iter()
            .find(|(name, _)| name == link)
            .map(|(_, frame)| *frame)
            .ok_or_else(|| ModelError::UnknownLink(link.into()))
    }

    /// Names of every link the chain knows, base first.
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.frames.iter().map(|(name, _)| name.as_str())
    }

    /// Gravity in the base frame (m/s²); (0, 0, -9.81) by default.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets gravity in the base frame, e.g. zero for a chain in free fall.
    pub fn set_gravity(&mut self, gravity: Vector3<f64>) {
        self.gravity = gravity;
    }

    /// Total moving mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Clamps `q` into the joint limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (value, joint) in q.iter_mut().zip(&self.joints) {
            *value = value.clamp(joint.lower, joint.upper);
        }
    }

    /// The first joint whose limit `q` violates by more than `tolerance`, with its name.
    pub fn limit_violation(&self, q: &[f64], tolerance: f64) -> Option<(usize, &str)> {
        q.iter()
            .zip(&self.joints)
            .position(|(v, j)| *v < j.lower - tolerance || *v > j.upper + tolerance)
            .map(|i| (i, self.joints[i].name.as_str()))
    }
}
