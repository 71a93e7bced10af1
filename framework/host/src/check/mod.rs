//! What `humotion check-plugin` checks: every claimed capability of a planner or controller
//! library, through the real ABI, one row at a time (the CLI runs each row in its own
//! process, so that a plugin that crashes fails its row instead of ending the check).
//!
//! A row's [`Outcome`] is `Passed`, `Skipped` (the plugin does not claim what the row
//! checks) or `Failed` with what went wrong. Planner rows are [`planner::rows`] (the
//! conformance suite's checks among them), controller rows [`controller::ROWS`].

pub mod controller;
pub mod planner;

use std::path::Path;

pub use humotion_conformance::Outcome;

use crate::plugin::{ControllerLibrary, LoadError, PlannerLibrary};

/// A parameter no plugin has: a plugin must refuse it and name it.
pub const UNKNOWN_KEY: &str = "humotion_check_unknown_key";

/// What a plugin says about itself, from the row that starts it.
#[derive(Debug, Clone, PartialEq)]
pub struct About {
    /// Its one-line description.
    pub description: String,
    /// The capabilities it claims (planners).
    pub capabilities: humotion_sdk::Capabilities,
}

/// One row's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RowResult {
    /// The outcome.
    pub outcome: Outcome,
    /// What the plugin said about itself (the first row only).
    pub about: Option<About>,
}

impl From<Outcome> for RowResult {
    fn from(outcome: Outcome) -> Self {
        Self { outcome, about: None }
    }
}

/// The kinds of plugin a library holds.
#[derive(Debug, Clone, Copy)]
pub enum Library {
    /// A planner library.
    Planner(PlannerLibrary),
    /// A controller library.
    Controller(ControllerLibrary),
}

/// Opens `path` as every kind of plugin it holds (a library may hold both); an error when it
/// holds neither, or a table that does not check out.
pub fn open(path: &Path) -> Result<Vec<Library>, LoadError> {
    let planner = PlannerLibrary::open(path);
    let controller = ControllerLibrary::open(path);
    let missing = |e: Option<&LoadError>| matches!(e, Some(LoadError::MissingEntry { .. }));
    if missing(planner.as_ref().err()) && missing(controller.as_ref().err()) {
        return Err(LoadError::MissingEntry {
            path: path.into(),
            kind: "planner or controller",
            symbol: "humotion_planner_v1` or `humotion_controller_v1".into(),
        });
    }
    let mut found = Vec::new();
    match planner {
        Ok(library) => found.push(Library::Planner(library)),
        Err(e) if !matches!(e, LoadError::MissingEntry { .. }) => return Err(e),
        Err(_) => {}
    }
    match controller {
        Ok(library) => found.push(Library::Controller(library)),
        Err(e) if !matches!(e, LoadError::MissingEntry { .. }) => return Err(e),
        Err(_) => {}
    }
    Ok(found)
}

/// The row "rejects an unknown parameter and names it", from what configuring with
/// [`UNKNOWN_KEY`] added gave.
fn unknown_key_outcome<T>(result: Result<T, LoadError>) -> Outcome {
    match result {
        Ok(_) => Outcome::Failed(format!(
            "accepted `{UNKNOWN_KEY} = 1`: a misspelt parameter would be ignored silently"
        )),
        Err(LoadError::InvalidParams { key: Some(key), .. }) if key == UNKNOWN_KEY => Outcome::Passed,
        Err(LoadError::InvalidParams { key: Some(key), message, .. }) => {
            Outcome::Failed(format!("rejected it, but named `{key}` instead: {message}"))
        }
        Err(LoadError::InvalidParams { key: None, message, .. }) => Outcome::Failed(format!(
            "rejected it without naming the key (the host cannot point at the line): {message}"
        )),
        Err(e) => Outcome::Failed(format!("failed otherwise instead of rejecting the parameter: {e}")),
    }
}

/// `params` with [`UNKNOWN_KEY`] first (top-level keys precede tables in TOML).
fn with_unknown_key(params: &str) -> String {
    format!("{UNKNOWN_KEY} = 1\n{params}")
}
