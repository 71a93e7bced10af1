//! Configuration files (TOML): plan, batch and simulation files, parsed into
//! [`PlanRequest`]s and plugin sections.
//!
//! The format is a contract other tools rely on: extend it, don't change it. Every error
//! names the file, the line and the field, and says what is accepted.
//!
//! - [`source`]: the file's text, the line of every key, [`ConfigError`].
//! - `task`: `[task]` / `[[scenario]]` and their obstacles → [`PlanRequest`].
//! - [`plugin_section`]: `[planner]` and `[controller]`: the plugin and its parameters.
//! - [`sim`]: the simulation file's `[controller]` and `[arm]`.

pub mod plugin_section;
pub mod sim;
pub mod source;
pub(crate) mod task;

use std::path::Path;
use std::sync::Arc;

use humotion_sdk::PlanRequest;
use serde::Deserialize;

pub use plugin_section::{PluginParams, PluginSection};
pub use sim::{ArmConfig, SimConfig};
pub use source::{ConfigError, Source};
use task::{TaskFields, typed};

/// A plan configuration: one planner, one task.
#[derive(Debug, Clone)]
pub struct PlanConfig {
    /// `[planner]`.
    pub planner: PluginSection,
    /// `[transport]`: where to publish, when given.
    pub transport: Option<TransportConfig>,
    /// The request built from `[task]` and `[[obstacles]]`.
    pub request: PlanRequest,
    /// Where it came from.
    pub source: Arc<Source>,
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
    /// `[planner]`.
    pub planner: PluginSection,
    /// `[transport]`: where to publish, when given.
    pub transport: Option<TransportConfig>,
    /// The scenarios, in file order; invalid ones carry their error.
    pub scenarios: Vec<Scenario>,
    /// Where it came from.
    pub source: Arc<Source>,
}

/// `[transport]`: the iceoryx2 service trajectories are published on.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportConfig {
    /// Service name (`service = "..."`).
    pub service: String,
    /// Seconds a `plan` keeps serving late listeners (`serve = ...`, default 1).
    pub serve: f64,
    /// What is published (`message = "samples"`, the default, or `"pieces"`).
    pub message: WireMessage,
}

/// The message type a trajectory is published as (docs/wire-protocol.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WireMessage {
    /// Dense samples at the request's rate (`TrajectoryHeader` + `WireSample`s).
    #[default]
    Samples,
    /// The trajectory's exact cubic pieces (`PiecesHeader` + `WirePiece`s), for planners
    /// that offer them.
    Pieces,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TransportSpec {
    service: String,
    serve: Option<f64>,
    message: Option<WireMessage>,
}

/// Takes `[transport]` out of `table`.
pub(crate) fn transport(
    source: &Source,
    table: &mut toml::Table,
) -> Result<Option<TransportConfig>, ConfigError> {
    let Some(section) = table.remove("transport") else { return Ok(None) };
    let spec: TransportSpec = typed(source, "transport", section)?;
    if spec.service.is_empty() {
        return Err(source.error("transport.service", "expected a service name such as \"humotion/arm\""));
    }
    let serve = spec.serve.unwrap_or(1.0);
    if !(serve.is_finite() && serve >= 0.0) {
        return Err(source.error("transport.serve", format!("{serve} is not accepted: expected seconds ≥ 0")));
    }
    Ok(Some(TransportConfig { service: spec.service, serve, message: spec.message.unwrap_or_default() }))
}

/// Takes the array of tables `key` out of `table` (empty when absent).
pub(crate) fn take_array(
    source: &Source,
    table: &mut toml::Table,
    key: &str,
) -> Result<Vec<toml::Value>, ConfigError> {
    match table.remove(key) {
        None => Ok(Vec::new()),
        Some(toml::Value::Array(a)) => Ok(a),
        Some(_) => Err(source.error(key, format!("expected an array of tables ([[{key}]])"))),
    }
}

/// Refuses any section left in `table` once the known ones were taken out; `expected` lists
/// them for the message.
pub(crate) fn no_other_sections(
    source: &Source,
    table: &toml::Table,
    expected: &str,
) -> Result<(), ConfigError> {
    match table.keys().next() {
        Some(key) => Err(source.error(key, format!("unknown section; expected {expected}"))),
        None => Ok(()),
    }
}

/// What plan and batch files open with: the parsed source, its table without them, the
/// `[planner]` and the `[transport]`.
fn open_planner_file(
    source: Source,
) -> Result<(Arc<Source>, toml::Table, PluginSection, Option<TransportConfig>), ConfigError> {
    let source = Arc::new(source);
    let mut table = source.parse()?;
    let planner = PluginSection::take(&source, &mut table, "planner", "fpc")?;
    let transport = transport(&source, &mut table)?;
    Ok((source, table, planner, transport))
}

/// Longest scenario id.
pub const MAX_ID_LENGTH: usize = 128;

/// Why `id` cannot be a scenario id. Ids go into every output row, so they are plain names:
/// letters, digits and `_ - . : /` or spaces, starting with a letter, digit or `_`, at most
/// [`MAX_ID_LENGTH`] characters. That keeps them one CSV field on one line, and never a
/// spreadsheet formula (`=`, `+`, `-`, `@` first).
pub fn check_id(id: &str) -> Result<(), String> {
    let allowed = |c: char| c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | ':' | '/' | ' ');
    match id.chars().next() {
        None => Err("an id cannot be empty".into()),
        Some(c) if !(c.is_alphanumeric() || c == '_') => Err(format!(
            "{id:?} starts with {c:?}; an id starts with a letter, a digit or `_` (never `=`, `+`, `-` or `@`, which spreadsheets run as formulas)"
        )),
        Some(_) if id.chars().count() > MAX_ID_LENGTH => {
            Err(format!("an id has at most {MAX_ID_LENGTH} characters, this one {}", id.chars().count()))
        }
        Some(_) => match id.chars().find(|c| !allowed(*c)) {
            Some(c) => Err(format!(
                "{id:?} contains {c:?}; an id holds letters, digits, `_ - . : /` and spaces only"
            )),
            None => Ok(()),
        },
    }
}

/// The request of `[[scenario]]` number `index`.
fn scenario_request(source: &Source, index: usize, value: toml::Value) -> Result<PlanRequest, ConfigError> {
    let field = format!("scenario[{index}]");
    let toml::Value::Table(mut table) = value else {
        return Err(source.error(&field, "expected a table"));
    };
    if !matches!(table.get("id"), Some(toml::Value::String(_))) {
        return Err(source.error(&field, "every scenario needs a string `id`"));
    }
    let obstacles_field = format!("{field}.obstacles");
    let obstacles = take_array(source, &mut table, "obstacles")
        .map_err(|_| source.error(&obstacles_field, "expected [[scenario.obstacles]] tables"))?;
    let fields = TaskFields { task: &field, obstacles: &obstacles_field };
    task::request(source, fields, toml::Value::Table(table), obstacles)
}

impl PlanConfig {
    /// Reads and validates a plan configuration file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::parse(Source::read(file)?)
    }

    /// Parses and validates `source`.
    pub fn parse(source: Source) -> Result<Self, ConfigError> {
        let (source, mut table, planner, transport) = open_planner_file(source)?;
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
        no_other_sections(
            &source,
            &table,
            "[planner], [task], [[obstacles]], [transport] (and [controller], [arm] of a simulation file)",
        )?;
        if let toml::Value::Table(t) = &task {
            for key in ["id", "obstacles"] {
                if t.contains_key(key) {
                    return Err(source.error(&format!("task.{key}"), format!("`{key}` belongs to batch scenarios; a plan file lists obstacles as top-level [[obstacles]]")));
                }
            }
        }
        let request =
            task::request(&source, TaskFields { task: "task", obstacles: "obstacles" }, task, obstacles)?;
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
        let (source, mut table, planner, transport) = open_planner_file(source)?;
        let raw = take_array(&source, &mut table, "scenario")?;
        no_other_sections(&source, &table, "[planner], [[scenario]], [transport]")?;
        if raw.is_empty() {
            return Err(source.error("scenario", "no [[scenario]] entries"));
        }
        let mut first_use: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        let mut scenarios = Vec::with_capacity(raw.len());
        for (i, value) in raw.into_iter().enumerate() {
            let id = value.get("id").and_then(|v| v.as_str()).map_or_else(|| format!("#{i}"), str::to_owned);
            if value.get("id").is_some() {
                let field = format!("scenario[{i}].id");
                check_id(&id).map_err(|m| source.error(&field, m))?;
                if let Some(&first) = first_use.get(&id) {
                    return Err(source.error(
                        &field,
                        format!(
                            "`{id}` is already the id of scenario[{first}] (line {}); ids must be unique",
                            source.line_of(&format!("scenario[{first}].id"))
                        ),
                    ));
                }
                first_use.insert(id.clone(), i);
            }
            scenarios.push(Scenario { id: id.clone(), request: scenario_request(&source, i, value) });
        }
        Ok(Self { planner, transport, scenarios, source })
    }
}
