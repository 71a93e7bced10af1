//! MCAP files of plans and arm runs (`--mcap FILE.mcap` on `plan`, `batch`, `sim` and
//! `listen`): ROS 2 messages, CDR-encoded, with their `ros2msg` schemas in the file, so that
//! Foxglove opens them and `ros2 bag play` plays them.
//!
//! Topics of a trajectory (prefix `/humotion`; in a batch `/humotion/<scenario id>`, the id
//! with every character outside `[A-Za-z0-9_]` made `_`):
//! - `PREFIX/trajectory` (trajectory_msgs/msg/MultiDOFJointTrajectory): the whole plan in one
//!   message at its start, one joint `hand`; each point holds the hand's pose (orientation
//!   from roll, pitch, yaw; the identity for a 3-DoF plan), its twist and its acceleration
//!   (angular velocity and acceleration from the angle rates), and `time_from_start`.
//! - `PREFIX/path` (nav_msgs/msg/Path): the poses, for a 3-D view.
//! - `PREFIX/reference` (geometry_msgs/msg/PoseStamped): one per sample, at its time.
//! - `PREFIX/obstacles` (visualization_msgs/msg/MarkerArray): at the start; spheres, boxes,
//!   capsules (a cylinder and two spheres) and convex hulls (their triangles). When
//!   obstacles move, again at every sample's time, each where it is then (same ids, so a
//!   viewer moves them).
//!
//! An arm run (`sim`) adds, at every simulation step: `/joint_states`
//! (sensor_msgs/msg/JointState: position, velocity and torque as effort), `/tf`
//! (tf2_msgs/msg/TFMessage: every link's pose in the arm's base frame) and `/humotion/hand`
//! (geometry_msgs/msg/PoseStamped: where the simulated hand is).
//!
//! Times: log and publish times, and header stamps, are the trajectory's own (t = 0 at the
//! Unix epoch) for `plan`, `batch` and `sim`; `listen` records each trajectory at the time
//! it arrived plus its sample times. Frames: the arm's base link in `sim`, otherwise
//! `chest` (the basis's origin, the chest centre). SI units, as in the CSV files.

mod cdr;
mod ros;

use std::collections::BTreeMap;
use std::io::{self, Cursor, Seek, Write};

use humotion_geometry::ObstacleSet;
use humotion_model::nalgebra::{Isometry3, UnitQuaternion, Vector3};
use humotion_sdk::{Obstacle, ObstacleMotion, Sample};

use cdr::Cdr;
use ros::MessageType;
pub use ros::{Nanoseconds, nanoseconds};

/// The frame of a plan's coordinates when no arm gives one: the basis's chest centre.
pub const PLAN_FRAME: &str = "chest";

/// An MCAP file being recorded into `W`: memory for one plan or run (written out whole by
/// the caller), an [`crate::output::OutputFile`] for a batch. Either way a failed command
/// leaves no half-written file.
pub struct McapRecorder<W: Write + Seek = Cursor<Vec<u8>>> {
    writer: mcap::Writer<W>,
    channels: BTreeMap<String, u16>,
    frame: String,
    sequence: u32,
}

impl<W: Write + Seek> std::fmt::Debug for McapRecorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder").field("frame", &self.frame).field("channels", &self.channels).finish()
    }
}

fn mcap_error(e: mcap::McapError) -> io::Error {
    io::Error::other(format!("MCAP: {e}"))
}

/// A batch scenario's topic prefix: `/humotion/` and the id with characters outside
/// `[A-Za-z0-9_]` replaced by `_` (ROS names allow no others), `s` put before a leading digit.
pub fn scenario_prefix(id: &str) -> String {
    let mut name: String =
        id.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit()) {
        name.insert(0, 's');
    }
    format!("/humotion/{name}")
}

impl McapRecorder {
    /// A recorder into memory whose messages are in `frame`.
    pub fn in_memory(frame: &str) -> io::Result<Self> {
        Self::new(Cursor::new(Vec::new()), frame)
    }

    /// The finished file's bytes.
    pub fn into_bytes(self) -> io::Result<Vec<u8>> {
        self.finish().map(Cursor::into_inner)
    }
}

impl<W: Write + Seek> McapRecorder<W> {
    /// A recorder into `writer` whose messages are in `frame`.
    pub fn new(writer: W, frame: &str) -> io::Result<Self> {
        let options = mcap::WriteOptions::new().profile("ros2");
        let writer = mcap::Writer::with_options(writer, options).map_err(mcap_error)?;
        Ok(Self { writer, channels: BTreeMap::new(), frame: frame.into(), sequence: 0 })
    }

    fn write(&mut self, topic: &str, message: MessageType, time: Nanoseconds, data: &[u8]) -> io::Result<()> {
        let channel = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let schema = self
                    .writer
                    .add_schema(message.name, "ros2msg", message.schema().as_bytes())
                    .map_err(mcap_error)?;
                let id =
                    self.writer.add_channel(schema, topic, "cdr", &BTreeMap::new()).map_err(mcap_error)?;
                self.channels.insert(topic.into(), id);
                id
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        self.writer.write_to_known_channel(&header, data).map_err(mcap_error)
    }

    /// Records a trajectory under `prefix` (see the module documentation), its times offset
    /// by `start` nanoseconds, among `obstacles` moving as `motions` say (empty: still; the
    /// samples' times are the motions' clock).
    pub fn trajectory(
        &mut self,
        prefix: &str,
        samples: &[Sample],
        dof_count: usize,
        (obstacles, motions): (&[Obstacle], &[ObstacleMotion]),
        start: Nanoseconds,
    ) -> io::Result<()> {
        let Some(first) = samples.first() else { return Ok(()) };
        let stamp = |t: f64| start + ros::nanoseconds(t);
        let t0 = stamp(first.t);
        let pose = |s: &Sample| {
            let orientation = if dof_count == 6 {
                UnitQuaternion::from_euler_angles(s.position[3], s.position[4], s.position[5])
            } else {
                UnitQuaternion::identity()
            };
            (Vector3::new(s.position[0], s.position[1], s.position[2]), orientation)
        };
        let frame = self.frame.clone();
        // The whole plan.
        let mut cdr = Cdr::new();
        ros::header(&mut cdr, t0, &frame);
        cdr.length(1);
        cdr.string("hand");
        cdr.length(samples.len());
        for s in samples {
            let (position, orientation) = pose(s);
            let (angular_velocity, angular_acceleration) = if dof_count == 6 {
                let rpy = [s.position[3], s.position[4], s.position[5]];
                let rate = [s.velocity[3], s.velocity[4], s.velocity[5]];
                let (e, e_dot_rate) = humotion_model::rpy_rate_maps(rpy, rate);
                let second = Vector3::new(s.acceleration[3], s.acceleration[4], s.acceleration[5]);
                (e * Vector3::from(rate), e * second + e_dot_rate)
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            cdr.length(1);
            ros::pose(&mut cdr, &position, &orientation);
            cdr.length(1);
            ros::vector3(&mut cdr, &Vector3::new(s.velocity[0], s.velocity[1], s.velocity[2]));
            ros::vector3(&mut cdr, &angular_velocity);
            cdr.length(1);
            ros::vector3(&mut cdr, &Vector3::new(s.acceleration[0], s.acceleration[1], s.acceleration[2]));
            ros::vector3(&mut cdr, &angular_acceleration);
            ros::duration(&mut cdr, ros::nanoseconds(s.t - first.t));
        }
        self.write(&format!("{prefix}/trajectory"), ros::MULTI_DOF_TRAJECTORY, t0, &cdr.finish())?;
        // The path.
        let mut cdr = Cdr::new();
        ros::header(&mut cdr, t0, &frame);
        cdr.length(samples.len());
        for s in samples {
            let (position, orientation) = pose(s);
            ros::pose_stamped(&mut cdr, stamp(s.t), &frame, &position, &orientation);
        }
        self.write(&format!("{prefix}/path"), ros::PATH, t0, &cdr.finish())?;
        // The obstacles, then the reference pose at every sample.
        let markers = obstacle_markers(obstacles)?;
        let mut cdr = Cdr::new();
        cdr.length(markers.len());
        for m in &markers {
            ros::marker(&mut cdr, t0, &frame, m);
        }
        self.write(&format!("{prefix}/obstacles"), ros::MARKER_ARRAY, t0, &cdr.finish())?;
        let topic = format!("{prefix}/reference");
        let moving = motions.iter().any(|m| !m.is_fixed());
        let mut moved = Vec::with_capacity(if moving { obstacles.len() } else { 0 });
        for (k, s) in samples.iter().enumerate() {
            let (position, orientation) = pose(s);
            let mut cdr = Cdr::new();
            ros::pose_stamped(&mut cdr, stamp(s.t), &frame, &position, &orientation);
            self.write(&topic, ros::POSE_STAMPED_TYPE, stamp(s.t), &cdr.finish())?;
            if moving && k > 0 {
                moved.clear();
                moved.extend(obstacles.iter().zip(motions).map(|(o, m)| o.translated(m.offset_at(s.t))));
                let markers = obstacle_markers(&moved)?;
                let mut cdr = Cdr::new();
                cdr.length(markers.len());
                for m in &markers {
                    ros::marker(&mut cdr, stamp(s.t), &frame, m);
                }
                self.write(&format!("{prefix}/obstacles"), ros::MARKER_ARRAY, stamp(s.t), &cdr.finish())?;
            }
        }
        Ok(())
    }

    /// Records one simulation step: the joints, every link's pose in the base frame (no
    /// `/tf` message when `links` is empty: `listen` has no arm model) and the hand's pose
    /// (see the module documentation).
    #[allow(clippy::too_many_arguments)]
    pub fn arm_state(
        &mut self,
        t: Nanoseconds,
        joints: &[&str],
        position: &[f64],
        velocity: &[f64],
        effort: &[f64],
        links: &[(&str, Isometry3<f64>)],
        hand: &Isometry3<f64>,
    ) -> io::Result<()> {
        let frame = self.frame.clone();
        let mut cdr = Cdr::new();
        ros::header(&mut cdr, t, &frame);
        cdr.length(joints.len());
        for name in joints {
            cdr.string(name);
        }
        cdr.f64s(position);
        cdr.f64s(velocity);
        cdr.f64s(effort);
        self.write("/joint_states", ros::JOINT_STATE, t, &cdr.finish())?;
        if !links.is_empty() {
            self.tf(t, links)?;
        }
        let mut cdr = Cdr::new();
        ros::pose_stamped(&mut cdr, t, &frame, &hand.translation.vector, &hand.rotation);
        self.write("/humotion/hand", ros::POSE_STAMPED_TYPE, t, &cdr.finish())
    }

    fn tf(&mut self, t: Nanoseconds, links: &[(&str, Isometry3<f64>)]) -> io::Result<()> {
        let frame = self.frame.clone();
        let mut cdr = Cdr::new();
        cdr.length(links.len());
        for (name, pose) in links {
            ros::header(&mut cdr, t, &frame);
            cdr.string(name);
            ros::pose(&mut cdr, &pose.translation.vector, &pose.rotation);
        }
        self.write("/tf", ros::TF_MESSAGE, t, &cdr.finish())
    }

    /// Writes the summary and hands back the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.writer.finish().map_err(mcap_error)?;
        Ok(self.writer.into_inner())
    }
}

/// One step of an arm run as `--mcap` records it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmStep {
    /// Time (s).
    pub t: f64,
    /// Joint positions.
    pub position: Vec<f64>,
    /// Joint velocities.
    pub velocity: Vec<f64>,
    /// Joint torques (recorded as JointState's effort).
    pub torque: Vec<f64>,
    /// Hand position and roll, pitch, yaw.
    pub hand: [f64; 6],
}

impl ArmStep {
    /// The step of a simulator row.
    pub fn of(row: &humotion_sim::ArmRow<'_>) -> Self {
        Self {
            t: row.t,
            position: row.q.to_vec(),
            velocity: row.qd.to_vec(),
            torque: row.tau.to_vec(),
            hand: row.hand,
        }
    }

    /// The hand's pose.
    pub fn hand_pose(&self) -> Isometry3<f64> {
        let [x, y, z, roll, pitch, yaw] = self.hand;
        humotion_model::pose_from_rpy([x, y, z], [roll, pitch, yaw])
    }
}

/// Markers for `obstacles` (namespace `obstacles`, ids from 0 in order, grey).
fn obstacle_markers(obstacles: &[Obstacle]) -> io::Result<Vec<ros::Marker>> {
    let set = ObstacleSet::new(obstacles).map_err(io::Error::other)?;
    let grey = [0.55, 0.55, 0.6, 0.8];
    let mut markers = Vec::new();
    let mut add = |kind: i32,
                   position: Vector3<f64>,
                   orientation: UnitQuaternion<f64>,
                   scale: Vector3<f64>,
                   points: Vec<Vector3<f64>>,
                   text: String| {
        markers.push(ros::Marker {
            namespace: "obstacles",
            id: markers.len() as i32,
            kind,
            position,
            orientation,
            scale,
            color: grey,
            points,
            text,
        });
    };
    for (i, obstacle) in obstacles.iter().enumerate() {
        let name = format!("obstacles[{i}] ({})", obstacle.shape_name());
        match obstacle {
            Obstacle::Sphere { center, radius } => add(
                ros::SPHERE,
                Vector3::from(*center),
                UnitQuaternion::identity(),
                Vector3::repeat(2.0 * radius),
                Vec::new(),
                name,
            ),
            Obstacle::Box { center, half_extents, rotation_rpy: [roll, pitch, yaw] } => add(
                ros::CUBE,
                Vector3::from(*center),
                UnitQuaternion::from_euler_angles(*roll, *pitch, *yaw),
                Vector3::from(*half_extents) * 2.0,
                Vec::new(),
                name,
            ),
            Obstacle::Capsule { a, b, radius } => {
                let (a, b) = (Vector3::from(*a), Vector3::from(*b));
                let axis = b - a;
                // A cylinder's axis is its z axis.
                let orientation =
                    UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap_or_else(|| {
                        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                    });
                add(
                    ros::CYLINDER,
                    (a + b) / 2.0,
                    orientation,
                    Vector3::new(2.0 * radius, 2.0 * radius, axis.norm()),
                    Vec::new(),
                    name.clone(),
                );
                for end in [a, b] {
                    add(
                        ros::SPHERE,
                        end,
                        UnitQuaternion::identity(),
                        Vector3::repeat(2.0 * radius),
                        Vec::new(),
                        name.clone(),
                    );
                }
            }
            Obstacle::ConvexHull { .. } => {
                let points = set.hull_triangles(i).iter().flatten().map(|p| Vector3::from(*p)).collect();
                add(
                    ros::TRIANGLE_LIST,
                    Vector3::zeros(),
                    UnitQuaternion::identity(),
                    Vector3::repeat(1.0),
                    points,
                    name,
                );
            }
            other => {
                return Err(io::Error::other(format!(
                    "MCAP: obstacles[{i}]: no marker for {}",
                    other.shape_name()
                )));
            }
        }
    }
    Ok(markers)
}

/// Every link's pose in the base frame (the base link itself left out: tf has no
/// transform from a frame to itself), from a pass of `chain` at `q`.
pub fn link_poses<'c>(
    chain: &'c humotion_model::Chain,
    ws: &mut humotion_model::Workspace,
    q: &[f64],
) -> Vec<(&'c str, Isometry3<f64>)> {
    chain.update_at_rest_unchecked(ws, q);
    chain
        .link_names()
        .filter(|name| *name != chain.base_link())
        .filter_map(|name| chain.frame(name).ok().map(|frame| (name, chain.frame_pose(ws, &frame))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_ids_become_ros_names() {
        assert_eq!(scenario_prefix("c2-0000"), "/humotion/c2_0000");
        assert_eq!(scenario_prefix("#3"), "/humotion/_3");
        assert_eq!(scenario_prefix("3rd reach"), "/humotion/s3rd_reach");
        assert_eq!(scenario_prefix(""), "/humotion/s");
    }
}
