//! Plan and batch configuration files (TOML), parsed into [`PlanRequest`]s.
//!
//! The format is a contract other tools rely on: extend it, don't change it.
//! Every error names the file, the line and the field, and says what is accepted.

use std::path::{Path, PathBuf};

use humotion_sdk::{BoundaryState, Obstacle, PlanRequest, ViaPoint};
use serde::Deserialize;

use crate::locate::{line_of, path as key_path};

/// A configuration error with its location (`line` 0 when the file itself is the problem).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct ConfigError {
    /// The configuration file.
    pub file: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// Key path of the offending field (e.g. `task.start`), or the section.
    pub field: String,
    /// What is wrong and what would be accepted.
    pub message: String,
}

impl ConfigError {
    fn describe(&self) -> String {
        if self.line == 0 {
            format!("{}: {}", self.file.display(), self.message)
        } else {
            format!("{}:{}: {}: {}", self.file.display(), self.line, self.field, self.message)
        }
    }
}

/// A parsed configuration source, for locating fields in error messages.
#[derive(Debug, Clone)]
pub struct Source {
    /// The file.
    pub file: PathBuf,
    /// Its text.
    pub text: String,
}

impl Source {
    /// Reads `file`.
    pub fn read(file: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(file).map_err(|e| ConfigError {
            file: file.into(),
            line: 0,
            field: "file".into(),
            message: format!("cannot read: {e}"),
        })?;
        Ok(Self { file: file.into(), text })
    }

    /// An error at key path `field`.
    pub fn error(&self, field: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            line: line_of(&self.text, &key_path(field)),
            field: field.into(),
            message: message.into(),
        }
    }

    /// The directory relative paths in the file are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        match self.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }

    fn parse(&self) -> Result<toml::Table, ConfigError> {
        self.text.parse::<toml::Table>().map_err(|e| {
            let line =
                e.span().map_or(1, |s| self.text[..s.start.min(self.text.len())].lines().count().max(1));
            ConfigError {
                file: self.file.clone(),
                line,
                field: "syntax".into(),
                message: e.message().to_owned(),
            }
        })
    }
}

/// The `[planner]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// Plugin name (`fpc`) or path to a library.
    pub plugin: String,
    /// `[planner.params]` as TOML text, handed to the plugin.
    pub params_toml: String,
    /// Directory for relative paths (the configuration file's).
    pub base_dir: PathBuf,
}

/// A plan configuration: one planner, one task.
#[derive(Debug, Clone)]
pub struct PlanConfig {
    /// The planner.
    pub planner: PlannerConfig,
    /// `[transport]`: where to publish, when given.
    pub transport: Option<TransportConfig>,
    /// The request built from `[task]` and `[[obstacles]]`.
    pub request: PlanRequest,
    /// Where it came from.
    pub source: Source,
}

/// One `[[scenario]]` of a batch file: an id and its request, or why it is invalid.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario's `id` (or `#index` when missing).
    pub id: String,
    /// The request, or the configuration error that makes this scenario invalid.
    pub request: Result<PlanRequest, ConfigError>,
}

/// A batch configuration: one planner, many scenarios.
#[derive(Debug, Clone)]
pub struct BatchConfig {
    /// The planner.
    pub planner: PlannerConfig,
    /// `[transport]`: where to publish, when given.
    pub transport: Option<TransportConfig>,
    /// The scenarios, in file order; invalid ones carry their error.
    pub scenarios: Vec<Scenario>,
    /// Where it came from.
    pub source: Source,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskSpec {
    id: Option<String>,
    start: Vec<f64>,
    goal: Vec<f64>,
    duration: f64,
    rate_hz: f64,
    start_orientation: Option<Vec<f64>>,
    goal_orientation: Option<Vec<f64>>,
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
    position: Vec<f64>,
    time: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleSpec {
    shape: String,
    center: Option<Vec<f64>>,
    radius: Option<f64>,
    half_extents: Option<Vec<f64>>,
    rotation: Option<Vec<f64>>,
    a: Option<Vec<f64>>,
    b: Option<Vec<f64>>,
    points: Option<Vec<Vec<f64>>>,
}

/// Known shapes and their fields, for messages.
const SHAPES: &str = "sphere (center, radius), box (center, half_extents, optional rotation = [roll, pitch, yaw]), capsule (a, b, radius), convex_hull (points)";

fn vector3(source: &Source, field: &str, v: &[f64]) -> Result<[f64; 3], ConfigError> {
    match v {
        [x, y, z] => {
            if let Some(i) = v.iter().position(|c| !c.is_finite()) {
                Err(source.error(field, format!("component {i} is {}, expected a finite number", v[i])))
            } else {
                Ok([*x, *y, *z])
            }
        }
        _ => Err(source.error(field, format!("expected 3 numbers [x, y, z], got {}", v.len()))),
    }
}

fn deserialize<T: for<'de> Deserialize<'de>>(
    source: &Source,
    field: &str,
    value: toml::Value,
) -> Result<T, ConfigError> {
    value.try_into::<T>().map_err(|e| {
        // Name the offending key when serde's message does (`unknown field `x``, `missing field `x``).
        let message = e.message().trim().to_owned();
        let key = message.split('`').nth(1).filter(|_| message.contains("field `"));
        let located = match key {
            Some(k) if !message.starts_with("missing") => format!("{field}.{k}"),
            _ => field.to_owned(),
        };
        source.error(&located, message)
    })
}

fn positive(source: &Source, field: &str, x: f64, unit: &str) -> Result<f64, ConfigError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(source.error(field, format!("{x} is not accepted: expected a finite number of {unit} > 0")))
    }
}

fn obstacle(source: &Source, field: &str, value: toml::Value) -> Result<Obstacle, ConfigError> {
    let spec: ObstacleSpec = deserialize(source, field, value)?;
    let require = |name: &str, v: Option<Vec<f64>>| -> Result<[f64; 3], ConfigError> {
        let f = format!("{field}.{name}");
        let v = v.ok_or_else(|| source.error(field, format!("a {} needs `{name}`", spec.shape)))?;
        vector3(source, &f, &v)
    };
    let radius = |r: Option<f64>| -> Result<f64, ConfigError> {
        let r = r.ok_or_else(|| source.error(field, format!("a {} needs `radius`", spec.shape)))?;
        positive(source, &format!("{field}.radius"), r, "metres")
    };
    let unexpected = |allowed: &[&str]| -> Result<(), ConfigError> {
        let present = [
            ("center", spec.center.is_some()),
            ("radius", spec.radius.is_some()),
            ("half_extents", spec.half_extents.is_some()),
            ("rotation", spec.rotation.is_some()),
            ("a", spec.a.is_some()),
            ("b", spec.b.is_some()),
            ("points", spec.points.is_some()),
        ];
        match present.iter().find(|(name, is)| *is && !allowed.contains(name)) {
            Some((name, _)) => Err(source.error(
                &format!("{field}.{name}"),
                format!("a {} has no `{name}`; it takes {}", spec.shape, allowed.join(", ")),
            )),
            None => Ok(()),
        }
    };
    match spec.shape.as_str() {
        "sphere" => {
            unexpected(&["center", "radius"])?;
            Ok(Obstacle::Sphere {
                center: require("center", spec.center.clone())?,
                radius: radius(spec.radius)?,
            })
        }
        "box" => {
            unexpected(&["center", "half_extents", "rotation"])?;
            let half_extents = require("half_extents", spec.half_extents.clone())?;
            for (i, h) in half_extents.iter().enumerate() {
                positive(source, &format!("{field}.half_extents[{i}]"), *h, "metres")?;
            }
            let rotation_rpy = match &spec.rotation {
                Some(r) => vector3(source, &format!("{field}.rotation"), r)?,
                None => [0.0; 3],
            };
            Ok(Obstacle::Box { center: require("center", spec.center.clone())?, half_extents, rotation_rpy })
        }
        "capsule" => {
            unexpected(&["a", "b", "radius"])?;
            Ok(Obstacle::Capsule {
                a: require("a", spec.a.clone())?,
                b: require("b", spec.b.clone())?,
                radius: radius(spec.radius)?,
            })
        }
        "convex_hull" => {
            unexpected(&["points"])?;
            let points =
                spec.points.clone().ok_or_else(|| source.error(field, "a convex_hull needs `points`"))?;
            let points = points
                .iter()
                .enumerate()
                .map(|(i, p)| vector3(source, &format!("{field}.points[{i}]"), p))
                .collect::<Result<Vec<_>, _>>()?;
            if points.len() < 4 {
                return Err(source.error(
                    &format!("{field}.points"),
                    format!("a convex hull needs at least 4 points, got {}", points.len()),
                ));
            }
            Ok(Obstacle::ConvexHull { points })
        }
        other => {
            Err(source
                .error(&format!("{field}.shape"), format!("unknown shape `{other}`; supported: {SHAPES}")))
        }
    }
}

/// Builds a request from a task table (`[task]` or one `[[scenario]]`) and its obstacles.
fn request(
    source: &Source,
    field: &str,
    task: toml::Value,
    obstacles: Vec<toml::Value>,
    obstacles_field: &str,
) -> Result<(Option<String>, PlanRequest), ConfigError> {
    let spec: TaskSpec = deserialize(source, field, task)?;
    let f = |name: &str| format!("{field}.{name}");
    let start = vector3(source, &f("start"), &spec.start)?;
    let goal = vector3(source, &f("goal"), &spec.goal)?;
    let duration = positive(source, &f("duration"), spec.duration, "seconds")?;
    let rate_hz = positive(source, &f("rate_hz"), spec.rate_hz, "hertz")?;
    let orientation = match (&spec.start_orientation, &spec.goal_orientation) {
        (None, None) => None,
        (Some(a), Some(b)) => {
            Some((vector3(source, &f("start_orientation"), a)?, vector3(source, &f("goal_orientation"), b)?))
        }
        (Some(_), None) => {
            return Err(source.error(
                &f("start_orientation"),
                "orientation needs both start_orientation and goal_orientation",
            ));
        }
        (None, Some(_)) => {
            return Err(source.error(
                &f("goal_orientation"),
                "orientation needs both start_orientation and goal_orientation",
            ));
        }
    };
    let dof_count = if orientation.is_some() { 6 } else { 3 };
    let rates = |name: &str, v: &Option<Vec<f64>>| -> Result<[f64; 6], ConfigError> {
        let mut out = [0.0; 6];
        if let Some(v) = v {
            if v.len() != dof_count {
                return Err(source.error(
                    &f(name),
                    format!("expected {dof_count} numbers (one per planned DoF), got {}", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|c| !c.is_finite()) {
                return Err(
                    source.error(&f(name), format!("component {i} is {}, expected a finite number", v[i]))
                );
            }
            out[..dof_count].copy_from_slice(v);
        }
        Ok(out)
    };
    let pose = |p: [f64; 3], o: Option<[f64; 3]>| {
        let o = o.unwrap_or([0.0; 3]);
        [p[0], p[1], p[2], o[0], o[1], o[2]]
    };
    let start_state = BoundaryState {
        position: pose(start, orientation.map(|o| o.0)),
        velocity: rates("start_velocity", &spec.start_velocity)?,
        acceleration: rates("start_acceleration", &spec.start_acceleration)?,
    };
    let goal_state = BoundaryState {
        position: pose(goal, orientation.map(|o| o.1)),
        velocity: rates("goal_velocity", &spec.goal_velocity)?,
        acceleration: rates("goal_acceleration", &spec.goal_acceleration)?,
    };
    let mut via_points = Vec::with_capacity(spec.via_points.len());
    let mut previous = 0.0;
    for (i, via) in spec.via_points.iter().enumerate() {
        let field = f(&format!("via_points[{i}]"));
        let position = vector3(source, &format!("{field}.position"), &via.position)?;
        if !(via.time.is_finite() && via.time > previous && via.time < duration) {
            return Err(source.error(&field, format!("time {} must be after the previous via point ({previous} s) and before the end ({duration} s)", via.time)));
        }
        previous = via.time;
        via_points.push(ViaPoint { position, time: via.time });
    }
    let obstacles = obstacles
        .into_iter()
        .enumerate()
        .map(|(i, o)| obstacle(source, &format!("{obstacles_field}[{i}]"), o))
        .collect::<Result<Vec<_>, _>>()?;
    let request = PlanRequest {
        dof_count,
        start: start_state,
        goal: goal_state,
        duration,
        rate_hz,
        via_points,
        obstacles,
    };
    request.validate().map_err(|e| source.error(field, e))?;
    Ok((spec.id, request))
}

fn planner(source: &Source, table: &mut toml::Table) -> Result<PlannerConfig, ConfigError> {
    let section = table
        .remove("planner")
        .ok_or_else(|| source.error("planner", "missing [planner] section with `plugin = \"...\"`"))?;
    let toml::Value::Table(mut section) = section else {
        return Err(source.error("planner", "`planner` must be a table"));
    };
    let plugin = match section.remove("plugin") {
        Some(toml::Value::String(s)) if !s.trim().is_empty() => s,
        Some(_) => {
            return Err(source
                .error("planner.plugin", "expected a plugin name such as \"fpc\" or a path to a library"));
        }
        None => {
            return Err(source
                .error("planner", "missing `plugin = \"...\"` (a plugin name such as \"fpc\", or a path)"));
        }
    };
    let params = match section.remove("params") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => return Err(source.error("planner.params", "expected a table of planner parameters")),
        None => toml::Table::new(),
    };
    if let Some(key) = section.keys().next() {
        return Err(source.error(
            &format!("planner.{key}"),
            "unknown key in [planner]; expected `plugin` and `[planner.params]`",
        ));
    }
    let params_toml = toml::to_string(&params).map_err(|e| source.error("planner.params", e.to_string()))?;
    Ok(PlannerConfig { plugin, params_toml, base_dir: source.base_dir() })
}

/// `[transport]`: the iceoryx2 service trajectories are published on.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportConfig {
    /// Service name (`service = "..."`).
    pub service: String,
    /// Seconds a `plan` keeps serving late listeners (`serve = ...`, default 1).
    pub serve: f64,
}

fn transport(source: &Source, table: &mut toml::Table) -> Result<Option<TransportConfig>, ConfigError> {
    let Some(section) = table.remove("transport") else { return Ok(None) };
    let toml::Value::Table(mut section) = section else {
        return Err(source.error("transport", "expected a [transport] table"));
    };
    let service = match section.remove("service") {
        Some(toml::Value::String(s)) if !s.is_empty() => s,
        Some(_) => {
            return Err(source.error("transport.service", "expected a service name such as \"humotion/arm\""));
        }
        None => return Err(source.error("transport", "missing `service = \"...\"`")),
    };
    let serve = match section.remove("serve") {
        None => 1.0,
        Some(value) => match value.as_float().or_else(|| value.as_integer().map(|i| i as f64)) {
            Some(x) if x.is_finite() && x >= 0.0 => x,
            _ => return Err(source.error("transport.serve", "expected a number of seconds ≥ 0")),
        },
    };
    if let Some(key) = section.keys().next() {
        return Err(source
            .error(&format!("transport.{key}"), "unknown key in [transport]; expected `service`, `serve`"));
    }
    Ok(Some(TransportConfig { service, serve }))
}

fn take_array(source: &Source, table: &mut toml::Table, key: &str) -> Result<Vec<toml::Value>, ConfigError> {
    match table.remove(key) {
        None => Ok(Vec::new()),
        Some(toml::Value::Array(a)) => Ok(a),
        Some(_) => Err(source.error(key, format!("expected an array of tables ([[{key}]])"))),
    }
}

impl PlanConfig {
    /// Reads and validates a plan configuration file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::parse(Source::read(file)?)
    }

    /// Parses and validates `source`.
    pub fn parse(source: Source) -> Result<Self, ConfigError> {
        let mut table = source.parse()?;
        let planner = planner(&source, &mut table)?;
        let transport = transport(&source, &mut table)?;
        let task = table
            .remove("task")
            .ok_or_else(|| source.error("task", "missing [task] section (start, goal, duration, rate_hz)"))?;
        let obstacles = take_array(&source, &mut table, "obstacles")?;
        // A simulation file is also a plan file: its [controller] and [arm] are the
        // simulator's business (checked by `humotion sim`), so `plan --publish` can read it.
        for section in ["controller", "arm"] {
            if let Some(value) = table.remove(section)
                && !value.is_table()
            {
                return Err(source.error(section, format!("`{section}` must be a table")));
            }
        }
        if let Some(key) = table.keys().next() {
            return Err(source.error(
                key,
                "unknown section; expected [planner], [task], [[obstacles]], [transport] (and [controller], [arm] of a simulation file)",
            ));
        }
        if let toml::Value::Table(t) = &task {
            for key in ["id", "obstacles"] {
                if t.contains_key(key) {
                    return Err(source.error(&format!("task.{key}"), format!("`{key}` belongs to batch scenarios; a plan file lists obstacles as top-level [[obstacles]]")));
                }
            }
        }
        let (_, request) = request(&source, "task", task, obstacles, "obstacles")?;
        Ok(Self { planner, transport, request, source })
    }
}

impl BatchConfig {
    /// Reads a batch file. File-level problems (syntax, `[planner]`) are errors; a bad
    /// scenario is kept with its error so the batch can report it and go on.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::parse(Source::read(file)?)
    }

    /// Parses `source` (see [`BatchConfig::load`]).
    pub fn parse(source: Source) -> Result<Self, ConfigError> {
        let mut table = source.parse()?;
        let planner = planner(&source, &mut table)?;
        let transport = transport(&source, &mut table)?;
        let raw = take_array(&source, &mut table, "scenario")?;
        if let Some(key) = table.keys().next() {
            return Err(source.error(key, "unknown section; expected [planner], [[scenario]], [transport]"));
        }
        if raw.is_empty() {
            return Err(source.error("scenario", "no [[scenario]] entries"));
        }
        let scenarios = raw
            .into_iter()
            .enumerate()
            .map(|(i, value)| {
                let field = format!("scenario[{i}]");
                let id =
                    value.get("id").and_then(|v| v.as_str()).map_or_else(|| format!("#{i}"), str::to_owned);
                let request = (|| {
                    let toml::Value::Table(mut t) = value else {
                        return Err(source.error(&field, "expected a table"));
                    };
                    if !matches!(t.get("id"), Some(toml::Value::String(_))) {
                        return Err(source.error(&field, "every scenario needs a string `id`"));
                    }
                    let obstacles = match t.remove("obstacles") {
                        None => Vec::new(),
                        Some(toml::Value::Array(a)) => a,
                        Some(_) => {
                            return Err(source.error(
                                &format!("{field}.obstacles"),
                                "expected [[scenario.obstacles]] tables",
                            ));
                        }
                    };
                    request(&source, &field, toml::Value::Table(t), obstacles, &format!("{field}.obstacles"))
                        .map(|(_, r)| r)
                })();
                Scenario { id, request }
            })
            .collect();
        Ok(Self { planner, transport, scenarios, source })
    }
}

/// The `[controller]` section of a simulation file.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Plugin name (`computed_torque`) or path to a library.
    pub plugin: String,
    /// `[controller.params]` as TOML text, handed to the plugin.
    pub params_toml: String,
    /// Directory for relative paths (the configuration file's).
    pub base_dir: PathBuf,
}

/// The `[arm]` section: the simulated robot and how it is integrated.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    /// The robot (default: humotion's human arm).
    pub spec: humotion_sim::ArmSpec,
    /// Rate, integrator, torque limits.
    pub settings: humotion_sim::SimSettings,
    /// Seconds simulated after the trajectory's end (default 0.5).
    pub settle: f64,
}

/// A simulation file: a planner and task (for `humotion sim FILE --out DIR`), the scene,
/// the controller and the arm. `[planner]` and `[task]` may be left out by a file that is
/// only used with `--subscribe`.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// `[planner]`, when given.
    pub planner: Option<PlannerConfig>,
    /// The request from `[task]` and `[[obstacles]]`, when `[task]` is given.
    pub request: Option<PlanRequest>,
    /// The obstacles (also inside `request`).
    pub obstacles: Vec<Obstacle>,
    /// `[controller]`.
    pub controller: ControllerConfig,
    /// `[arm]`.
    pub arm: ArmConfig,
    /// `[transport]`, when given (the service `plan --publish` uses).
    pub transport: Option<TransportConfig>,
    /// Where it came from.
    pub source: Source,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmSection {
    urdf: Option<String>,
    base_link: Option<String>,
    tip_link: Option<String>,
    rest_posture: Option<Vec<f64>>,
    rate_hz: Option<f64>,
    integrator: Option<String>,
    settle: Option<f64>,
    torque_limits: Option<bool>,
    capsules: Option<Vec<CapsuleSpec>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CapsuleSpec {
    name: String,
    from: String,
    to: String,
    radius: f64,
}

fn plugin_section(
    source: &Source,
    table: &mut toml::Table,
    section_name: &str,
    example: &str,
) -> Result<(String, String), ConfigError> {
    let section = table.remove(section_name).ok_or_else(|| {
        source.error(section_name, format!("missing [{section_name}] section with `plugin = \"{example}\"`"))
    })?;
    let toml::Value::Table(mut section) = section else {
        return Err(source.error(section_name, format!("`{section_name}` must be a table")));
    };
    let plugin = match section.remove("plugin") {
        Some(toml::Value::String(s)) if !s.trim().is_empty() => s,
        _ => {
            return Err(source.error(
                &format!("{section_name}.plugin"),
                format!("expected a plugin name such as \"{example}\" or a path to a library"),
            ));
        }
    };
    let params = match section.remove("params") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => {
            return Err(source.error(&format!("{section_name}.params"), "expected a table of parameters"));
        }
        None => toml::Table::new(),
    };
    if let Some(key) = section.keys().next() {
        return Err(source.error(
            &format!("{section_name}.{key}"),
            format!("unknown key in [{section_name}]; expected `plugin` and `[{section_name}.params]`"),
        ));
    }
    let params_toml = toml::to_string(&params)
        .map_err(|e| source.error(&format!("{section_name}.params"), e.to_string()))?;
    Ok((plugin, params_toml))
}

fn arm(source: &Source, table: &mut toml::Table) -> Result<ArmConfig, ConfigError> {
    let mut config = ArmConfig {
        spec: humotion_sim::ArmSpec::human(),
        settings: humotion_sim::SimSettings::default(),
        settle: 0.5,
    };
    let Some(section) = table.remove("arm") else { return Ok(config) };
    let spec: ArmSection = deserialize(source, "arm", section)?;
    if let Some(urdf) = &spec.urdf {
        let path = source.base_dir().join(urdf);
        config.spec.urdf = std::fs::read_to_string(&path)
            .map_err(|e| source.error("arm.urdf", format!("cannot read {}: {e}", path.display())))?;
        // Another robot: its links and posture are not the human arm's.
        config.spec.capsules.clear();
        let rest = spec
            .rest_posture
            .as_ref()
            .ok_or_else(|| source.error("arm", "an [arm] with its own `urdf` needs `rest_posture`"))?;
        config.spec.rest_posture = rest.clone();
        for key in ["base_link", "tip_link"] {
            let given = if key == "base_link" { &spec.base_link } else { &spec.tip_link };
            if given.is_none() {
                return Err(source.error("arm", format!("an [arm] with its own `urdf` needs `{key}`")));
            }
        }
    }
    if let Some(base) = spec.base_link {
        config.spec.base_link = base;
    }
    if let Some(tip) = spec.tip_link {
        config.spec.tip_link = tip;
    }
    if let Some(rest) = spec.rest_posture {
        if let Some(i) = rest.iter().position(|v| !v.is_finite()) {
            return Err(source.error("arm.rest_posture", format!("entry {i} is not a finite number")));
        }
        config.spec.rest_posture = rest;
    }
    if let Some(rate) = spec.rate_hz {
        config.settings.rate_hz = positive(source, "arm.rate_hz", rate, "hertz")?;
    }
    if let Some(integrator) = spec.integrator {
        config.settings.integrator = match integrator.as_str() {
            "rk4" => humotion_sim::Integrator::Rk4,
            "semi_implicit_euler" => humotion_sim::Integrator::SemiImplicitEuler,
            other => {
                return Err(source.error(
                    "arm.integrator",
                    format!("unknown integrator `{other}`; expected \"rk4\" or \"semi_implicit_euler\""),
                ));
            }
        };
    }
    if let Some(settle) = spec.settle {
        if !(settle.is_finite() && settle >= 0.0) {
            return Err(source.error("arm.settle", format!("{settle} is not accepted: expected seconds ≥ 0")));
        }
        config.settle = settle;
    }
    if let Some(limits) = spec.torque_limits {
        config.settings.torque_limits = limits;
    }
    if let Some(capsules) = spec.capsules {
        config.spec.capsules = capsules
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                let radius = if c.radius.is_finite() && c.radius >= 0.0 {
                    c.radius
                } else {
                    return Err(
                        source.error(&format!("arm.capsules[{i}].radius"), "expected a length ≥ 0 in metres")
                    );
                };
                Ok(humotion_sim::Capsule { name: c.name, from: c.from, to: c.to, radius })
            })
            .collect::<Result<_, _>>()?;
    }
    Ok(config)
}

impl SimConfig {
    /// Reads and validates a simulation file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::parse(Source::read(file)?)
    }

    /// Parses and validates `source`.
    pub fn parse(source: Source) -> Result<Self, ConfigError> {
        let mut table = source.parse()?;
        let planner = if table.contains_key("planner") { Some(planner(&source, &mut table)?) } else { None };
        let transport = transport(&source, &mut table)?;
        let (plugin, params_toml) = plugin_section(&source, &mut table, "controller", "computed_torque")?;
        let controller = ControllerConfig { plugin, params_toml, base_dir: source.base_dir() };
        let arm = arm(&source, &mut table)?;
        let task = table.remove("task");
        let raw_obstacles = take_array(&source, &mut table, "obstacles")?;
        if let Some(key) = table.keys().next() {
            return Err(source.error(
                key,
                "unknown section; expected [planner], [task], [[obstacles]], [controller], [arm], [transport]",
            ));
        }
        let (request, obstacles) = match task {
            Some(task) => {
                let (_, request) = request(&source, "task", task, raw_obstacles, "obstacles")?;
                let obstacles = request.obstacles.clone();
                (Some(request), obstacles)
            }
            None => {
                let obstacles = raw_obstacles
                    .into_iter()
                    .enumerate()
                    .map(|(i, value)| obstacle(&source, &format!("obstacles[{i}]"), value))
                    .collect::<Result<Vec<_>, _>>()?;
                (None, obstacles)
            }
        };
        if request.is_some() && planner.is_none() {
            return Err(source.error("task", "a [task] needs a [planner] to plan it"));
        }
        Ok(Self { planner, request, obstacles, controller, arm, transport, source })
    }
}
