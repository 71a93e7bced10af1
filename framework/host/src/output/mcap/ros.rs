//! The ROS 2 messages humotion records, as `ros2msg` schemas (each type's definition with
//! its dependencies appended after `=` lines and `MSG: pkg/Type` headers, as `ros2 bag
//! record` writes them) and their CDR encoders. Definitions are those of ROS 2 Humble and
//! Jazzy (identical for these types), comments left out.

use humotion_model::nalgebra::{UnitQuaternion, Vector3};

use super::cdr::Cdr;

const TIME: &str = "builtin_interfaces/Time\nint32 sec\nuint32 nanosec";
const DURATION: &str = "builtin_interfaces/Duration\nint32 sec\nuint32 nanosec";
const HEADER: &str = "std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id";
const POINT: &str = "geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z";
const QUATERNION: &str = "geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1";
const POSE: &str = "geometry_msgs/Pose\nPoint position\nQuaternion orientation";
const POSE_STAMPED: &str = "geometry_msgs/PoseStamped\nstd_msgs/Header header\nPose pose";
const VECTOR3: &str = "geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z";
const TWIST: &str = "geometry_msgs/Twist\nVector3 linear\nVector3 angular";
const TRANSFORM: &str = "geometry_msgs/Transform\nVector3 translation\nQuaternion rotation";
const TRANSFORM_STAMPED: &str =
    "geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform";
const TRAJECTORY_POINT: &str = "trajectory_msgs/MultiDOFJointTrajectoryPoint\ngeometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\ngeometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start";
const COLOR: &str = "std_msgs/ColorRGBA\nfloat32 r\nfloat32 g\nfloat32 b\nfloat32 a";
const COMPRESSED_IMAGE: &str =
    "sensor_msgs/CompressedImage\nstd_msgs/Header header\nstring format\nuint8[] data";
const UV_COORDINATE: &str = "visualization_msgs/UVCoordinate\nfloat32 u\nfloat32 v";
const MESH_FILE: &str = "visualization_msgs/MeshFile\nstring filename\nuint8[] data";
const MARKER: &str = "visualization_msgs/Marker\nint32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ARROW_STRIP=12\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nMeshFile mesh_file\nbool mesh_use_embedded_materials";

/// A message type: its name and its definitions, the type's own first (each definition
/// is its type's name on the first line, then the fields).
#[derive(Debug, Clone, Copy)]
pub(crate) struct MessageType {
    pub(crate) name: &'static str,
    definitions: &'static [&'static str],
}

impl MessageType {
    /// The `ros2msg` schema text.
    pub(crate) fn schema(&self) -> String {
        let mut text = String::new();
        for (i, definition) in self.definitions.iter().enumerate() {
            let (name, fields) = definition.split_once('\n').unwrap_or((definition, ""));
            if i > 0 {
                text.push_str(&format!("\n{}\nMSG: {name}\n", "=".repeat(80)));
            }
            text.push_str(fields);
            text.push('\n');
        }
        text
    }
}

pub(crate) const PATH: MessageType = MessageType {
    name: "nav_msgs/msg/Path",
    definitions: &[
        "nav_msgs/Path\nstd_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
        HEADER,
        TIME,
        POSE_STAMPED,
        POSE,
        POINT,
        QUATERNION,
    ],
};
pub(crate) const POSE_STAMPED_TYPE: MessageType = MessageType {
    name: "geometry_msgs/msg/PoseStamped",
    definitions: &[POSE_STAMPED, HEADER, TIME, POSE, POINT, QUATERNION],
};
pub(crate) const MULTI_DOF_TRAJECTORY: MessageType = MessageType {
    name: "trajectory_msgs/msg/MultiDOFJointTrajectory",
    definitions: &[
        "trajectory_msgs/MultiDOFJointTrajectory\nstd_msgs/Header header\nstring[] joint_names\nMultiDOFJointTrajectoryPoint[] points",
        HEADER,
        TIME,
        TRAJECTORY_POINT,
        TRANSFORM,
        VECTOR3,
        QUATERNION,
        TWIST,
        DURATION,
    ],
};
pub(crate) const JOINT_STATE: MessageType = MessageType {
    name: "sensor_msgs/msg/JointState",
    definitions: &[
        "sensor_msgs/JointState\nstd_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
        HEADER,
        TIME,
    ],
};
pub(crate) const TF_MESSAGE: MessageType = MessageType {
    name: "tf2_msgs/msg/TFMessage",
    definitions: &[
        "tf2_msgs/TFMessage\ngeometry_msgs/TransformStamped[] transforms",
        TRANSFORM_STAMPED,
        HEADER,
        TIME,
        TRANSFORM,
        VECTOR3,
        QUATERNION,
    ],
};
pub(crate) const MARKER_ARRAY: MessageType = MessageType {
    name: "visualization_msgs/msg/MarkerArray",
    definitions: &[
        "visualization_msgs/MarkerArray\nMarker[] markers",
        MARKER,
        HEADER,
        TIME,
        POSE,
        POINT,
        QUATERNION,
        VECTOR3,
        COLOR,
        DURATION,
        COMPRESSED_IMAGE,
        UV_COORDINATE,
        MESH_FILE,
    ],
};

/// A time in nanoseconds since the Unix epoch (log times and header stamps).
pub type Nanoseconds = u64;

/// `t` seconds in nanoseconds, rounded (negative times are 0: MCAP's times start at the
/// epoch).
pub fn nanoseconds(t: f64) -> Nanoseconds {
    (t * 1e9).round().max(0.0) as Nanoseconds
}

/// builtin_interfaces/Time (and Duration): seconds and nanoseconds < 1e9.
fn time(cdr: &mut Cdr, ns: Nanoseconds) {
    let sec = i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX);
    cdr.i32(sec);
    cdr.u32((ns % 1_000_000_000) as u32);
}

/// A builtin_interfaces/Duration of `ns` nanoseconds.
pub(crate) fn duration(cdr: &mut Cdr, ns: Nanoseconds) {
    time(cdr, ns);
}

pub(crate) fn header(cdr: &mut Cdr, t: Nanoseconds, frame: &str) {
    time(cdr, t);
    cdr.string(frame);
}

pub(crate) fn vector3(cdr: &mut Cdr, v: &Vector3<f64>) {
    cdr.f64(v.x);
    cdr.f64(v.y);
    cdr.f64(v.z);
}

pub(crate) fn quaternion(cdr: &mut Cdr, q: &UnitQuaternion<f64>) {
    cdr.f64(q.i);
    cdr.f64(q.j);
    cdr.f64(q.k);
    cdr.f64(q.w);
}

/// geometry_msgs/Pose (and Transform, which has the same layout).
pub(crate) fn pose(cdr: &mut Cdr, position: &Vector3<f64>, orientation: &UnitQuaternion<f64>) {
    vector3(cdr, position);
    quaternion(cdr, orientation);
}

pub(crate) fn pose_stamped(
    cdr: &mut Cdr,
    t: Nanoseconds,
    frame: &str,
    position: &Vector3<f64>,
    orientation: &UnitQuaternion<f64>,
) {
    header(cdr, t, frame);
    pose(cdr, position, orientation);
}

/// One visualization_msgs/Marker (ADD, no lifetime, no texture or mesh).
#[derive(Debug, Clone)]
pub(crate) struct Marker {
    pub(crate) namespace: &'static str,
    pub(crate) id: i32,
    pub(crate) kind: i32,
    pub(crate) position: Vector3<f64>,
    pub(crate) orientation: UnitQuaternion<f64>,
    pub(crate) scale: Vector3<f64>,
    pub(crate) color: [f32; 4],
    pub(crate) points: Vec<Vector3<f64>>,
    pub(crate) text: String,
}

pub(crate) const SPHERE: i32 = 2;
pub(crate) const CUBE: i32 = 1;
pub(crate) const CYLINDER: i32 = 3;
pub(crate) const TRIANGLE_LIST: i32 = 11;

pub(crate) fn marker(cdr: &mut Cdr, t: Nanoseconds, frame: &str, m: &Marker) {
    header(cdr, t, frame);
    cdr.string(m.namespace);
    cdr.i32(m.id);
    cdr.i32(m.kind);
    cdr.i32(0);
    pose(cdr, &m.position, &m.orientation);
    vector3(cdr, &m.scale);
    for c in m.color {
        cdr.f32(c);
    }
    // lifetime 0: forever; frame_locked false.
    cdr.i32(0);
    cdr.u32(0);
    cdr.bool(false);
    cdr.length(m.points.len());
    for p in &m.points {
        vector3(cdr, p);
    }
    cdr.length(0); // colors
    cdr.string(""); // texture_resource
    header(cdr, 0, ""); // texture: an empty CompressedImage
    cdr.string("");
    cdr.length(0);
    cdr.length(0); // uv_coordinates
    cdr.string(&m.text);
    cdr.string(""); // mesh_resource
    cdr.string(""); // mesh_file
    cdr.length(0);
    cdr.bool(false);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_list_dependencies_after_separators() {
        let schema = PATH.schema();
        assert!(schema.starts_with("std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"));
        assert!(schema.contains(&format!("\n{}\nMSG: std_msgs/Header\n", "=".repeat(80))));
        assert_eq!(schema.matches("MSG: ").count(), PATH.definitions.len() - 1);
    }

    #[test]
    fn times_are_seconds_and_nanoseconds() {
        let mut cdr = Cdr::new();
        time(&mut cdr, nanoseconds(1.25));
        assert_eq!(cdr.finish()[4..], [1, 0, 0, 0, 0x80, 0xb2, 0xe6, 0x0e]);
        assert_eq!(nanoseconds(0.01), 10_000_000);
        assert_eq!(nanoseconds(-0.5), 0);
    }
}
