//! The `humotion` commands, one module each, and what they share: exit statuses and the
//! [`Failure`] that carries one, stdout that ends quietly on a closed pipe ([`say!`]), the
//! publisher flags, and turning library errors into messages that name the file.

pub mod basis;
pub mod batch;
pub mod bench_online;
pub mod check_plugin;
pub mod eval;
pub mod listen;
pub mod obstacles;
pub mod plan;
pub mod replan;
pub mod scenes;
pub mod sim;
mod sim_online;
mod sim_serve;

use std::fmt;
use std::io::{self, Write};
use std::path::Path;
use std::time::Duration;

use humotion_host::budget::{MemoryBudget, OverBudget};
use humotion_host::config::{ConfigError, PluginSection, Source, TransportConfig, WireMessage};
use humotion_host::output::OutputFile;
use humotion_host::plugin::{PluginController, PluginPlanner, SetupError};
use humotion_sdk::PlanError;
use humotion_transport::{PiecesPublisher, TrajectoryPublisher, TransportError};

/// Exit status: the plan could not be found (e.g. no collision-free trajectory), or the
/// host's check found it unsafe, or (`sim`) the arm did not do what was asked.
pub const EXIT_PLAN_FAILED: u8 = 1;
/// Exit status: invalid input (configuration, request, parameters, files).
pub const EXIT_INVALID_INPUT: u8 = 2;
/// Exit status: the plugin could not be loaded or failed internally, or a transport error.
pub const EXIT_PLUGIN: u8 = 3;
/// Exit status: `listen` or `sim --subscribe` waited `--timeout` seconds and nothing arrived.
pub const EXIT_TIMEOUT: u8 = 4;

/// How a command ended when it did not succeed: an exit status and a message for stderr
/// (empty for a quiet end, such as stdout closed by the reader).
#[derive(Debug)]
pub struct Failure {
    /// The process's exit status.
    pub status: u8,
    /// One line for stderr; empty for none.
    pub message: String,
}

impl Failure {
    /// Invalid input (exit 2).
    pub fn input(message: impl fmt::Display) -> Self {
        Self { status: EXIT_INVALID_INPUT, message: message.to_string() }
    }

    /// A plugin failure (exit 3).
    pub fn plugin(message: impl fmt::Display) -> Self {
        Self { status: EXIT_PLUGIN, message: message.to_string() }
    }

    /// A file that could not be read or written (exit 2).
    pub fn io(path: &Path, error: io::Error) -> Self {
        Self::input(format!("{}: {error}", path.display()))
    }

    /// A transport error (exit 3).
    pub fn transport(error: TransportError) -> Self {
        Self { status: EXIT_PLUGIN, message: error.to_string() }
    }

    /// Nothing arrived in time (exit 4).
    pub fn timeout(message: impl fmt::Display) -> Self {
        Self { status: EXIT_TIMEOUT, message: message.to_string() }
    }

    /// Stdout was closed by its reader (`humotion plan … | head -1`): a quiet success for
    /// what was written.
    pub fn closed_stdout() -> Self {
        Self { status: 0, message: String::new() }
    }

    /// A plan the host's check found unsafe (exit 1), for the configuration `file`.
    pub fn unsafe_plan(file: &Path, violation: &humotion_host::verify::Violation) -> Self {
        Self { status: EXIT_PLAN_FAILED, message: format!("{}: unsafe plan: {violation}", file.display()) }
    }

    /// A planning error for the task of `source` at key path `task`: a request the planner
    /// refused points at the task's line, a plan that was not found exits 1.
    pub fn from_plan(error: &PlanError, source: &Source, task: &str) -> Self {
        match error {
            PlanError::NoSolution(m) => Self {
                status: EXIT_PLAN_FAILED,
                message: format!("{}: planning failed: {m}", source.file.display()),
            },
            PlanError::InvalidRequest(m) => Self::input(source.error(task, format!("invalid request: {m}"))),
            other => Self::plugin(format!("{}: {other}", source.file.display())),
        }
    }
}

impl From<ConfigError> for Failure {
    fn from(error: ConfigError) -> Self {
        Self::input(error)
    }
}

impl From<SetupError> for Failure {
    fn from(error: SetupError) -> Self {
        match error {
            SetupError::Params(e) => Self::input(e),
            other => Self::plugin(other),
        }
    }
}

/// Writes one line to stdout; a reader that went away ends the command quietly.
pub fn say_line(line: fmt::Arguments<'_>) -> Result<(), Failure> {
    let mut stdout = io::stdout().lock();
    match stdout.write_fmt(line).and_then(|()| stdout.write_all(b"\n")) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Failure::closed_stdout()),
        Err(e) => Err(Failure::plugin(format!("stdout: {e}"))),
    }
}

/// `println!` for commands: `say!("…", args)?`, ending quietly when stdout is closed.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::say_line(format_args!($($arg)*))
    };
}
pub(crate) use say;

static BUDGET: std::sync::OnceLock<MemoryBudget> = std::sync::OnceLock::new();

/// Sets the memory budget of this run (`--memory-budget`), once, before any command runs.
pub fn set_budget(budget: MemoryBudget) {
    let _ = BUDGET.set(budget);
}

/// The memory budget of this run.
pub fn budget() -> MemoryBudget {
    BUDGET.get().copied().unwrap_or_default()
}

impl From<OverBudget> for Failure {
    fn from(error: OverBudget) -> Self {
        Self::input(error)
    }
}

/// The planner a `[planner]` section names, configured; per-plugin tables it does not read
/// are warned about.
pub fn planner(section: &PluginSection) -> Result<PluginPlanner, Failure> {
    let planner = humotion_host::plugin::configure_planner(section)?;
    warn_unused(section, planner.library().name());
    Ok(planner)
}

/// The controller a `[controller]` section names, configured for `setup`'s robot and scene.
pub fn controller(
    section: &PluginSection,
    setup: &humotion_sdk::ControllerSetup<'_>,
) -> Result<PluginController, Failure> {
    let controller = humotion_host::plugin::configure_controller(section, setup)?;
    warn_unused(section, controller.library().name());
    Ok(controller)
}

fn warn_unused(section: &PluginSection, name: &str) {
    for warning in humotion_host::plugin::library::take_warnings() {
        eprintln!("humotion: warning: {warning}");
    }
    for table in section.unused_tables(name) {
        eprintln!(
            "humotion: warning: {table} is not used: the plugin is `{name}`, which reads [{}.{name}]",
            section.section
        );
    }
}

/// `--timeout SECONDS` of the commands that wait on a service.
pub fn timeout_flag(seconds: Option<f64>) -> Result<Option<Duration>, Failure> {
    match seconds {
        Some(t) if t.is_finite() && t > 0.0 && t < 1e9 => Ok(Some(Duration::from_secs_f64(t))),
        Some(t) => Err(Failure::input(format!(
            "--timeout must be a number of seconds in (0, 1e9), got {}",
            humotion_sdk::limits::shown(t)
        ))),
        None => Ok(None),
    }
}

/// The publisher `--publish` or `[transport]` asks for (the flags win), opened before any
/// planning so that a bad service name fails first, and the seconds to serve after.
pub fn open_publisher(
    publish: Option<&str>,
    serve: Option<f64>,
    wire: Option<WireMessage>,
    transport: Option<&TransportConfig>,
) -> Result<(Option<AnyPublisher>, Duration), Failure> {
    let service = publish.or(transport.map(|t| t.service.as_str()));
    let serve = serve.or(transport.map(|t| t.serve)).unwrap_or(1.0);
    if !(serve.is_finite() && (0.0..1e9).contains(&serve)) {
        return Err(Failure::input(format!(
            "--serve must be a number of seconds in [0, 1e9), got {}",
            humotion_sdk::limits::shown(serve)
        )));
    }
    let message = wire.or(transport.map(|t| t.message)).unwrap_or_default();
    let publisher = service
        .map(|service| match message {
            WireMessage::Samples => TrajectoryPublisher::open(service).map(AnyPublisher::Samples),
            WireMessage::Pieces => PiecesPublisher::open(service).map(AnyPublisher::Pieces),
        })
        .transpose()
        .map_err(Failure::transport)?;
    Ok((publisher, Duration::from_secs_f64(serve)))
}

/// A publisher of either message type (`--wire`, `[transport] message`).
#[derive(Debug)]
pub enum AnyPublisher {
    /// Dense samples.
    Samples(TrajectoryPublisher),
    /// Cubic pieces.
    Pieces(PiecesPublisher),
}

impl AnyPublisher {
    /// The service name.
    pub fn service(&self) -> &str {
        match self {
            Self::Samples(p) => p.service(),
            Self::Pieces(p) => p.service(),
        }
    }

    /// Messages sent so far.
    pub fn sequence(&self) -> u64 {
        match self {
            Self::Samples(p) => p.sequence(),
            Self::Pieces(p) => p.sequence(),
        }
    }

    /// Serves late subscribers for `duration`.
    pub fn serve(&mut self, duration: Duration) -> Result<(), TransportError> {
        match self {
            Self::Samples(p) => p.serve(duration),
            Self::Pieces(p) => p.serve(duration),
        }
    }
}

/// Refuses, before any planning, a planner that does not offer cubic pieces when they are
/// asked for (`--form pieces`, or `--wire pieces` which needs them).
pub fn require_pieces(
    planner: &PluginPlanner,
    form: FormFlag,
    publisher: Option<&AnyPublisher>,
) -> Result<(), Failure> {
    use humotion_sdk::Planner;
    let wire = matches!(publisher, Some(AnyPublisher::Pieces(_)));
    if wire && form == FormFlag::Samples {
        return Err(Failure::input("--wire pieces needs the planner's pieces: not with --form samples"));
    }
    if (wire || form == FormFlag::Pieces) && !planner.offers_pieces() {
        let asked = if wire { "--wire pieces" } else { "--form pieces" };
        return Err(Failure::input(format!(
            "{asked}: the planner `{}` ({}) returns samples only, not cubic pieces",
            planner.library().name(),
            planner.library().path().display()
        )));
    }
    Ok(())
}

/// `--form`: how the host asks the planner for its trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FormFlag {
    /// Cubic pieces when the planner offers them (the host writes the samples), else samples.
    #[default]
    Auto,
    /// Cubic pieces; a planner that does not offer them is refused.
    Pieces,
    /// Samples written by the planner.
    Samples,
}

impl From<FormFlag> for humotion_host::OutputForm {
    fn from(flag: FormFlag) -> Self {
        match flag {
            FormFlag::Auto => Self::Auto,
            FormFlag::Pieces => Self::Pieces,
            FormFlag::Samples => Self::Samples,
        }
    }
}

/// `--wire`: the message type `--publish` sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WireFlag {
    /// Dense samples at the request's rate.
    Samples,
    /// The trajectory's exact cubic pieces.
    Pieces,
}

impl From<WireFlag> for WireMessage {
    fn from(flag: WireFlag) -> Self {
        match flag {
            WireFlag::Samples => Self::Samples,
            WireFlag::Pieces => Self::Pieces,
        }
    }
}

/// Starts writing the output file `path` (see [`OutputFile`]: complete or not at all, never
/// over an input, a loaded library or through a link); [`OutputFile::commit`] it when done.
pub fn create(path: &Path) -> Result<OutputFile, Failure> {
    OutputFile::create(path).map_err(|e| Failure::io(path, e))
}

/// Writes the whole output file `path` (see [`create`]).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    OutputFile::write_all_to(path, bytes).map_err(|e| Failure::io(path, e))
}
