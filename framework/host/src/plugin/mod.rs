//! Plugins from dynamic libraries: finding them ([`resolve`]), opening them once
//! ([`library`]), and the proxies that make them safe Rust again: [`PluginPlanner`]
//! implements [`humotion_sdk::Planner`], [`PluginController`] implements
//! [`humotion_sdk::Controller`]. [`configure_planner`] and [`configure_controller`] set one up
//! from its configuration section, turning a rejected parameter into an error at its line.

pub mod controller;
mod elf;
pub mod library;
pub mod planner;

use std::path::{Path, PathBuf};

use humotion_sdk::ControllerSetup;

pub use controller::{ControllerLibrary, PluginController, load_controller};
pub use planner::{PlannerLibrary, PluginPlanner};

use crate::config::{ConfigError, PluginSection};

/// Environment variable listing extra plugin directories (`:`-separated on Unix).
pub const PLUGIN_PATH_VARIABLE: &str = "HUMOTION_PLUGIN_PATH";

/// Why a plugin could not be loaded or instantiated. Each names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// No library for a plugin name in any searched directory.
    #[error("plugin `{name}` not found: no {file_name} in {}", format_dirs(searched))]
    NotFound {
        /// The plugin name.
        name: String,
        /// The library file name looked for.
        file_name: String,
        /// Directories searched, in order.
        searched: Vec<PathBuf>,
    },
    /// The library exists but could not be opened.
    #[error("{}: cannot open plugin library: {reason}", path.display())]
    Open {
        /// The library.
        path: PathBuf,
        /// The loader's message.
        reason: String,
    },
    /// The library has no humotion entry point.
    #[error("{}: not a humotion {kind} plugin: no `{symbol}` symbol", path.display())]
    MissingEntry {
        /// The library.
        path: PathBuf,
        /// `planner` or `controller`.
        kind: &'static str,
        /// The symbol looked for.
        symbol: String,
    },
    /// The library was built for another ABI version.
    #[error("{}: plugin ABI version {found} does not match the host's version {expected}; rebuild the plugin against humotion-sdk with ABI v{expected}", path.display())]
    AbiMismatch {
        /// The library.
        path: PathBuf,
        /// The plugin's version.
        found: u32,
        /// The host's version.
        expected: u32,
    },
    /// The function table is malformed (too small, wrong version inside, bad name).
    #[error("{}: invalid plugin table: {reason}", path.display())]
    BadTable {
        /// The library.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The library found for a plugin name carries another name.
    #[error("{}: asked for plugin `{requested}`, but the library is plugin `{found}`; a library found by name must carry that name (humotion_sdk::naming)", path.display())]
    NameMismatch {
        /// The library.
        path: PathBuf,
        /// The name in the configuration.
        requested: String,
        /// The name in the library's table.
        found: String,
    },
    /// The plugin rejected its parameters.
    #[error("{}: plugin `{plugin}` rejected its parameters: {}{message}", path.display(), key.as_ref().map_or(String::new(), |k| format!("{k}: ")))]
    InvalidParams {
        /// The library.
        path: PathBuf,
        /// The plugin's name.
        plugin: String,
        /// The key path the plugin named (`samples`, `workspace.min`), if it did.
        key: Option<String>,
        /// The plugin's message.
        message: String,
    },
    /// The plugin panicked or failed while being created.
    #[error("{}: plugin `{plugin}` failed to start (status {status}): {message}", path.display())]
    CreateFailed {
        /// The library.
        path: PathBuf,
        /// The plugin's name.
        plugin: String,
        /// ABI status code.
        status: i32,
        /// The plugin's message.
        message: String,
    },
}

fn format_dirs(dirs: &[PathBuf]) -> String {
    if dirs.is_empty() {
        return "no directories".into();
    }
    dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
}

pub use humotion_sdk::naming::library_file_name;

/// Directories searched for plugins by name: `HUMOTION_PLUGIN_PATH` entries first, then the
/// directory of the running executable.
pub fn search_directories() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os(PLUGIN_PATH_VARIABLE)
        .map(|v| std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()).collect())
        .unwrap_or_default();
    if let Some(dir) = std::env::current_exe().ok().and_then(|e| e.parent().map(Path::to_path_buf)) {
        dirs.push(dir);
    }
    dirs
}

/// Whether a `plugin = "..."` value is a plugin name, searched for, rather than a path.
pub fn is_name(plugin: &str) -> bool {
    !(plugin.contains(std::path::MAIN_SEPARATOR) || plugin.contains('/'))
}

/// A library found for the `plugin = "..."` value `plugin` must carry that name when the
/// value is a name ([`humotion_sdk::naming`]).
pub(crate) fn check_name(plugin: &str, path: &Path, found: &str) -> Result<(), LoadError> {
    if is_name(plugin) && found != plugin {
        return Err(LoadError::NameMismatch {
            path: path.into(),
            requested: plugin.into(),
            found: found.into(),
        });
    }
    Ok(())
}

/// Opens the planner library a `plugin = "..."` value names (see [`resolve`]), checking
/// that a library found by name carries that name.
pub fn open_planner(plugin: &str, base_dir: &Path) -> Result<PlannerLibrary, LoadError> {
    let library = PlannerLibrary::open(&resolve(plugin, base_dir)?)?;
    check_name(plugin, library.path(), library.name())?;
    Ok(library)
}

/// Opens the controller library a `plugin = "..."` value names, as [`open_planner`].
pub fn open_controller(plugin: &str, base_dir: &Path) -> Result<ControllerLibrary, LoadError> {
    let library = ControllerLibrary::open(&resolve(plugin, base_dir)?)?;
    check_name(plugin, library.path(), library.name())?;
    Ok(library)
}

/// Resolves a `plugin = "..."` value: a value with a path separator is a path (relative to
/// `base_dir`); otherwise the platform library name is searched in [`search_directories`].
pub fn resolve(plugin: &str, base_dir: &Path) -> Result<PathBuf, LoadError> {
    if !is_name(plugin) {
        let path = Path::new(plugin);
        return Ok(if path.is_relative() { base_dir.join(path) } else { path.to_path_buf() });
    }
    let file_name = library_file_name(plugin);
    let searched = search_directories();
    let found = searched
        .iter()
        .map(|dir| dir.join(&file_name))
        .find(|candidate| candidate.is_file())
        .ok_or(LoadError::NotFound { name: plugin.into(), file_name, searched })?;
    if found.is_relative() {
        library::warn(format!(
            "{}: plugin found through a relative directory of {PLUGIN_PATH_VARIABLE}, which depends on where humotion is started; use absolute directories",
            found.display()
        ));
    }
    Ok(found)
}

/// Loads plugin `plugin` (a name or a path, see [`resolve`]) and configures it with
/// `params_toml` (for callers without a configuration file; see [`configure_planner`]).
pub fn load_planner(plugin: &str, params_toml: &str, base_dir: &Path) -> Result<PluginPlanner, LoadError> {
    open_planner(plugin, base_dir)?.configure(params_toml, base_dir)
}

/// Why a configured plugin could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The plugin rejected a parameter: an error in the configuration, at the key's line.
    #[error(transparent)]
    Params(ConfigError),
    /// The plugin could not be found, opened or started.
    #[error("{}: [{section}]: {error}", file.display())]
    Plugin {
        /// The configuration file.
        file: PathBuf,
        /// `planner` or `controller`.
        section: &'static str,
        /// What went wrong.
        error: Box<LoadError>,
    },
}

impl SetupError {
    fn from_load(section: &PluginSection, params: &crate::config::PluginParams, error: LoadError) -> Self {
        match error {
            LoadError::InvalidParams { key, message, .. } => {
                SetupError::Params(section.param_error(params, key.as_deref(), &message))
            }
            error => SetupError::Plugin {
                file: section.file().to_path_buf(),
                section: section.section,
                error: Box::new(error),
            },
        }
    }

    fn plugin(section: &PluginSection, error: impl Into<LoadError>) -> Self {
        SetupError::Plugin {
            file: section.file().to_path_buf(),
            section: section.section,
            error: Box::new(error.into()),
        }
    }
}

/// Loads the planner a `[planner]` section names and configures it with its parameters.
pub fn configure_planner(section: &PluginSection) -> Result<PluginPlanner, SetupError> {
    let base_dir = section.base_dir();
    let library = open_planner(&section.plugin, &base_dir).map_err(|e| SetupError::plugin(section, e))?;
    let params = section.params_for(library.name()).map_err(SetupError::Params)?;
    library.configure(&params.toml, &base_dir).map_err(|e| SetupError::from_load(section, &params, e))
}

/// Loads the controller a `[controller]` section names and configures it for the robot and
/// scene in `setup` (whose `params_toml` and `base_dir` are replaced by the section's).
pub fn configure_controller(
    section: &PluginSection,
    setup: &ControllerSetup<'_>,
) -> Result<PluginController, SetupError> {
    let base_dir = section.base_dir();
    let library = open_controller(&section.plugin, &base_dir).map_err(|e| SetupError::plugin(section, e))?;
    let params = section.params_for(library.name()).map_err(SetupError::Params)?;
    let base = base_dir.to_string_lossy();
    let setup = ControllerSetup { params_toml: &params.toml, base_dir: &base, ..*setup };
    library.configure(&setup).map_err(|e| SetupError::from_load(section, &params, e))
}
