//! A task table (`[task]` of a plan file, one `[[scenario]]` of a batch) and its obstacles,
//! turned into a [`PlanRequest`].
//!
//! Only the shape of the file is checked here (known keys, three numbers where a point is
//! expected, a known obstacle shape with its fields). Whether the values make a valid task is
//! decided in one place, [`PlanRequest::validate`]; its error names a request field, which
//! [`config_field`] maps back to the key the user wrote, so the message points at its line.

use humotion_sdk::{BoundaryState, MAX_DOFS, MotionKnot, Obstacle, ObstacleMotion, PlanRequest, ViaPoint};
use serde::Deserialize;
use serde::de::DeserializeOwned;

use super::source::{ConfigError, Source};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskSpec {
    // Batch scenarios carry an id (read by the batch itself).
    #[allow(dead_code)]
    id: Option<String>,
    start: [f64; 3],
    goal: [f64; 3],
    duration: f64,
    rate_hz: f64,
    start_orientation: Option<[f64; 3]>,
    goal_orientation: Option<[f64; 3]>,
    start_velocity: Option<Vec<f64>>,
    start_acceleration: Option<Vec<f64>>,
    goal_velocity: Option<Vec<f64>>,
    goal_acceleration: Option<Vec<f64>>,
    #[serde(default)]
    via_points: Vec<ViaSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ViaSpec {
    position: [f64; 3],
    time: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleSpec {
    shape: String,
    center: Option<[f64; 3]>,
    radius: Option<f64>,
    half_extents: Option<[f64; 3]>,
    rotation: Option<[f64; 3]>,
    a: Option<[f64; 3]>,
    b: Option<[f64; 3]>,
    points: Option<Vec<[f64; 3]>>,
    velocity: Option<[f64; 3]>,
    path: Option<Vec<KnotSpec>>,
}

/// A knot of `path = [{ time, center | offset }, …]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KnotSpec {
    time: f64,
    center: Option<[f64; 3]>,
    offset: Option<[f64; 3]>,
}

impl ObstacleSpec {
    /// The fields given, by name.
    fn present(&self) -> [(&'static str, bool); 7] {
        [
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("half_extents", self.half_extents.is_some()),
            ("rotation", self.rotation.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
            ("points", self.points.is_some()),
        ]
    }
}

/// Known shapes and their fields, for messages.
const SHAPES: &str = "sphere (center, radius), box (center, half_extents, optional rotation = [roll, pitch, yaw]), capsule (a, b, radius), convex_hull (points)";

/// Deserializes table `value` (at key path `field`) into `T`, naming the offending key.
pub(crate) fn typed<T: DeserializeOwned>(
    source: &Source,
    field: &str,
    value: toml::Value,
) -> Result<T, ConfigError> {
    let toml::Value::Table(table) = value else {
        return Err(source.error(field, format!("expected a table, got a {}", value.type_str())));
    };
    // Through TOML text again, so that the error comes with the key it is about (the
    // parameters helper plugins use does the same with their tables).
    let text = toml::to_string(&table).map_err(|e| source.error(field, e.to_string()))?;
    humotion_sdk::params::parse::<T>(&text).map_err(|e| {
        let message = plain_message(&e.message);
        match e.key {
            Some(key) => source.error(&format!("{field}.{key}"), message),
            None => source.error(field, message),
        }
    })
}

/// serde's words for a point of the wrong length, in the file's terms.
fn plain_message(message: &str) -> String {
    match message
        .strip_prefix("invalid length ")
        .and_then(|rest| rest.strip_suffix(", expected an array of length 3"))
    {
        Some(got) => format!("expected 3 numbers [x, y, z], got {got}"),
        None => message.to_owned(),
    }
}

/// One obstacle table: its shape where it is at t = 0, and how it moves (`velocity = [vx,
/// vy, vz]`, or `path = [{ time, center }, …]` whose `center` is where the shape's reference
/// point is at that time; `offset` instead of `center` gives the displacement of the shape as
/// written). With a `path` of centres a sphere's or box's own `center` may be left out: it is
/// the first knot's.
pub(crate) fn obstacle(
    source: &Source,
    field: &str,
    value: toml::Value,
) -> Result<(Obstacle, ObstacleMotion), ConfigError> {
    let mut spec: ObstacleSpec = typed(source, field, value)?;
    if spec.velocity.is_some() && spec.path.is_some() {
        return Err(source.error(
            &format!("{field}.path"),
            "an obstacle moves either at a `velocity` or along a `path`, not both",
        ));
    }
    if let Some(path) = &spec.path {
        for (k, knot) in path.iter().enumerate() {
            if knot.center.is_some() == knot.offset.is_some() {
                return Err(source.error(
                    &format!("{field}.path[{k}]"),
                    "a path knot gives its `time` and either `center` (where the obstacle is) or `offset` (how far it has moved)",
                ));
            }
            if let Some((d, x)) = knot.center.iter().flatten().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(source.error(
                    &format!("{field}.path[{k}].center[{d}]"),
                    format!("{x} is not accepted: expected a finite coordinate in metres"),
                ));
            }
        }
        if spec.center.is_none()
            && matches!(spec.shape.as_str(), "sphere" | "box")
            && let Some(first) = path.first().and_then(|k| k.center)
        {
            spec.center = Some(first);
        }
    }
    let takes: &[&str] = match spec.shape.as_str() {
        "sphere" => &["center", "radius"],
        "box" => &["center", "half_extents", "rotation"],
        "capsule" => &["a", "b", "radius"],
        "convex_hull" => &["points"],
        other => {
            return Err(source
                .error(&format!("{field}.shape"), format!("unknown shape `{other}`; supported: {SHAPES}")));
        }
    };
    if let Some((name, _)) = spec.present().into_iter().find(|(name, given)| *given && !takes.contains(name))
    {
        return Err(source.error(
            &format!("{field}.{name}"),
            format!("a {} has no `{name}`; it takes {}", spec.shape, takes.join(", ")),
        ));
    }
    let shape = spec.shape.as_str();
    fn need<T>(
        source: &Source,
        field: &str,
        shape: &str,
        name: &str,
        value: Option<T>,
    ) -> Result<T, ConfigError> {
        value.ok_or_else(|| source.error(field, format!("a {shape} needs `{name}`")))
    }
    let obstacle = match shape {
        "sphere" => Obstacle::Sphere {
            center: need(source, field, shape, "center", spec.center)?,
            radius: need(source, field, shape, "radius", spec.radius)?,
        },
        "box" => Obstacle::Box {
            center: need(source, field, shape, "center", spec.center)?,
            half_extents: need(source, field, shape, "half_extents", spec.half_extents)?,
            rotation_rpy: spec.rotation.unwrap_or([0.0; 3]),
        },
        "capsule" => Obstacle::Capsule {
            a: need(source, field, shape, "a", spec.a)?,
            b: need(source, field, shape, "b", spec.b)?,
            radius: need(source, field, shape, "radius", spec.radius)?,
        },
        _ => Obstacle::ConvexHull { points: need(source, field, shape, "points", spec.points)? },
    };
    let motion = match (spec.velocity, spec.path) {
        (Some(velocity), _) => ObstacleMotion::Velocity(velocity),
        (None, Some(path)) => {
            let reference = obstacle.reference_point();
            ObstacleMotion::Path(
                path.iter()
                    .map(|k| MotionKnot {
                        time: k.time,
                        offset: match (k.center, k.offset) {
                            (Some(c), _) => std::array::from_fn(|d| c[d] - reference[d]),
                            (None, offset) => offset.unwrap_or_default(),
                        },
                    })
                    .collect(),
            )
        }
        (None, None) => ObstacleMotion::Fixed,
    };
    Ok((obstacle, motion))
}

/// Where the task's values and its obstacles sit in the file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TaskFields<'a> {
    /// `task` or `scenario[3]`.
    pub task: &'a str,
    /// `obstacles` or `scenario[3].obstacles`.
    pub obstacles: &'a str,
}

/// Builds the request of a task table and its obstacle tables.
pub(crate) fn request(
    source: &Source,
    fields: TaskFields<'_>,
    task: toml::Value,
    obstacles: Vec<toml::Value>,
) -> Result<PlanRequest, ConfigError> {
    let spec: TaskSpec = typed(source, fields.task, task)?;
    let orientation = match (spec.start_orientation, spec.goal_orientation) {
        (None, None) => None,
        (Some(a), Some(b)) => Some((a, b)),
        (Some(_), None) | (None, Some(_)) => {
            let given =
                if spec.start_orientation.is_some() { "start_orientation" } else { "goal_orientation" };
            return Err(source.error(
                &format!("{}.{given}", fields.task),
                "orientation needs both start_orientation and goal_orientation",
            ));
        }
    };
    let dof_count = if orientation.is_some() { MAX_DOFS } else { 3 };
    let rates = |name: &str, values: &Option<Vec<f64>>| -> Result<[f64; MAX_DOFS], ConfigError> {
        let mut out = [0.0; MAX_DOFS];
        if let Some(values) = values {
            if values.len() != dof_count {
                return Err(source.error(
                    &format!("{}.{name}", fields.task),
                    format!("expected {dof_count} numbers (one per planned DoF), got {}", values.len()),
                ));
            }
            out[..dof_count].copy_from_slice(values);
        }
        Ok(out)
    };
    let pose = |p: [f64; 3], o: Option<[f64; 3]>| {
        let o = o.unwrap_or([0.0; 3]);
        [p[0], p[1], p[2], o[0], o[1], o[2]]
    };
    let (obstacles, motions): (Vec<Obstacle>, Vec<ObstacleMotion>) = obstacles
        .into_iter()
        .enumerate()
        .map(|(i, o)| obstacle(source, &format!("{}[{i}]", fields.obstacles), o))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    // None moving: no motions at all, the request every planner takes.
    let obstacle_motions = if motions.iter().all(ObstacleMotion::is_fixed) { Vec::new() } else { motions };
    let request = PlanRequest {
        dof_count,
        start: BoundaryState {
            position: pose(spec.start, orientation.map(|o| o.0)),
            velocity: rates("start_velocity", &spec.start_velocity)?,
            acceleration: rates("start_acceleration", &spec.start_acceleration)?,
        },
        goal: BoundaryState {
            position: pose(spec.goal, orientation.map(|o| o.1)),
            velocity: rates("goal_velocity", &spec.goal_velocity)?,
            acceleration: rates("goal_acceleration", &spec.goal_acceleration)?,
        },
        duration: spec.duration,
        rate_hz: spec.rate_hz,
        via_points: spec.via_points.iter().map(|v| ViaPoint { position: v.position, time: v.time }).collect(),
        obstacles,
        obstacle_motions,
        arm: None,
    };
    request.validate().map_err(|e| source.error(&config_field(fields, &e.field), e.message))?;
    Ok(request)
}

/// The configuration key of a [`humotion_sdk::RequestError`] field: `start.position[4]` is
/// `task.start_orientation[1]`, `obstacles[0].rotation_rpy` is `obstacles[0].rotation`.
pub(crate) fn config_field(fields: TaskFields<'_>, request_field: &str) -> String {
    let task = fields.task;
    if let Some(rest) = request_field.strip_prefix("obstacles") {
        return format!("{}{}", fields.obstacles, rest.replace(".rotation_rpy", ".rotation"));
    }
    for end in ["start", "goal"] {
        if let Some(rest) = request_field.strip_prefix(&format!("{end}.")) {
            let (quantity, index) = match rest.split_once('[') {
                Some((q, i)) => (q, i.trim_end_matches(']').parse::<usize>().ok()),
                None => (rest, None),
            };
            return match (quantity, index) {
                ("position", Some(i)) if i >= 3 => format!("{task}.{end}_orientation[{}]", i - 3),
                ("position", Some(i)) => format!("{task}.{end}[{i}]"),
                (q, Some(i)) => format!("{task}.{end}_{q}[{i}]"),
                (q, None) => format!("{task}.{end}_{q}"),
            };
        }
    }
    format!("{task}.{request_field}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_fields_map_to_the_keys_users_write() {
        let fields = TaskFields { task: "scenario[2]", obstacles: "scenario[2].obstacles" };
        for (request, config) in [
            ("duration", "scenario[2].duration"),
            ("start.position[1]", "scenario[2].start[1]"),
            ("goal.position[5]", "scenario[2].goal_orientation[2]"),
            ("start.velocity[4]", "scenario[2].start_velocity[4]"),
            ("via_points[1].time", "scenario[2].via_points[1].time"),
            ("obstacles[3].radius", "scenario[2].obstacles[3].radius"),
            ("obstacles[0].rotation_rpy[2]", "scenario[2].obstacles[0].rotation[2]"),
        ] {
            assert_eq!(config_field(fields, request), config, "{request}");
        }
    }
}
