//! Plugin parameters: the TOML text of a plugin's parameter table, parsed into a typed struct,
//! with errors that name the key they are about.
//!
//! The host hands a plugin its parameters as TOML text (`[planner.params]` merged with the
//! plugin's own `[planner.NAME]` table, or the same for controllers). A plugin that reports
//! *which* key is wrong lets the host point at the file and line where the user wrote it:
//!
//! ```
//! use humotion_sdk::params::{self, ParamError};
//!
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct Params { samples: usize, clearance: f64 }
//! impl Default for Params {
//!     fn default() -> Self { Self { samples: 1000, clearance: 0.2 } }
//! }
//!
//! let error = params::parse::<Params>("sampels = 3").err().unwrap();
//! assert_eq!(error.key.as_deref(), Some("sampels"));
//! assert!(error.message.starts_with("unknown field `sampels`"));
//!
//! let error = params::parse::<Params>("clearance = \"wide\"").err().unwrap();
//! assert_eq!(error.key.as_deref(), Some("clearance"));
//!
//! // Range checks after parsing name their key the same way:
//! let p: Params = params::parse("samples = 0").unwrap();
//! let error = if p.samples == 0 { ParamError::at("samples", "must be at least 1") } else { unreachable!() };
//! assert_eq!(error.to_string(), "samples: must be at least 1");
//! ```

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

/// A rejected parameter: the key path it is about (`samples`, `workspace.min`,
/// `capsules[1].radius`), when known, and what is wrong and what would be accepted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", match &self.key { Some(key) => format!("{key}: {}", self.message), None => self.message.clone() })]
pub struct ParamError {
    /// Key path inside the parameter table; `None` when the error is about the table as a
    /// whole (or the plugin did not say).
    pub key: Option<String>,
    /// What is wrong and what would be accepted.
    pub message: String,
}

impl ParamError {
    /// An error about key path `key`.
    pub fn at(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self { key: Some(key.into()), message: message.into() }
    }

    /// An error about the parameters as a whole.
    pub fn whole(message: impl Into<String>) -> Self {
        Self { key: None, message: message.into() }
    }
}

/// A plain message: an error about the parameters as a whole.
impl From<String> for ParamError {
    fn from(message: String) -> Self {
        Self::whole(message)
    }
}

/// Parses `params_toml` into `T` (which should `#[serde(deny_unknown_fields)]`); a syntax
/// error, an unknown key, a value of the wrong type or a missing required key comes back
/// with the key path it is about.
pub fn parse<T: DeserializeOwned>(params_toml: &str) -> Result<T, ParamError> {
    toml::from_str(params_toml).map_err(|error| {
        let message = error.message().trim().to_owned();
        // The span of a missing field is the table that lacks it (the whole text at the top).
        let container = error
            .span()
            .filter(|span| !(span.start == 0 && (span.end == 0 || span.end >= params_toml.trim_end().len())))
            .and_then(|span| key_at(params_toml, span.start));
        let missing = message.strip_prefix("missing field `").and_then(|rest| rest.split('`').next());
        let key = match (container, missing) {
            (Some(table), Some(field)) => Some(format!("{table}.{field}")),
            (None, Some(field)) => Some(field.to_owned()),
            (container, None) => container,
        };
        ParamError { key, message }
    })
}

/// One key of a TOML text: its path (`planner.params.samples`, `scenario[3].radius`,
/// `start[1]`) and the byte spans of the key and of its value (for array elements, the
/// element's span for both).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeySpan {
    /// Key path.
    pub path: String,
    /// Bytes of the key as written.
    pub key: std::ops::Range<usize>,
    /// Bytes of the value (for a `[header]` table: the header alone).
    pub value: std::ops::Range<usize>,
}

/// Every key path in `text`, parents before children; `None` when `text` is not TOML. An
/// array of tables (`[[scenario]]`) is one key, at its first header, and one entry per element.
pub fn key_spans(text: &str) -> Option<Vec<KeySpan>> {
    let document = DeTable::parse(text).ok()?;
    let mut spans = Vec::new();
    index_table(document.get_ref(), "", &mut spans);
    Some(spans)
}

fn index_table(table: &DeTable<'_>, prefix: &str, spans: &mut Vec<KeySpan>) {
    for (key, value) in table {
        let path =
            if prefix.is_empty() { key.get_ref().to_string() } else { format!("{prefix}.{}", key.get_ref()) };
        spans.push(KeySpan { path: path.clone(), key: key.span(), value: value.span() });
        index_value(value.get_ref(), &path, spans);
    }
}

fn index_value(value: &DeValue<'_>, path: &str, spans: &mut Vec<KeySpan>) {
    match value {
        DeValue::Table(table) => index_table(table, path, spans),
        DeValue::Array(array) => {
            for (i, element) in array.iter().enumerate() {
                let path = format!("{path}[{i}]");
                spans.push(KeySpan { path: path.clone(), key: element.span(), value: element.span() });
                index_value(element.get_ref(), &path, spans);
            }
        }
        _ => {}
    }
}

/// The deepest key path whose key or value covers byte `offset` of `text`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let covers =
        |span: &std::ops::Range<usize>| span.start <= offset && offset < span.end.max(span.start + 1);
    // Paths of nested keys extend their parents' paths: the longest covering one is deepest.
    key_spans(text)?
        .into_iter()
        .filter(|s| covers(&s.key) || covers(&s.value))
        .max_by_key(|s| s.path.len())
        .map(|s| s.path)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        min: [f64; 3],
        max: [f64; 3],
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        samples: usize,
        workspace: Option<Inner>,
        capsules: Option<Vec<Capsule>>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Capsule {
        name: String,
        radius: f64,
    }

    fn key_of(text: &str) -> Option<String> {
        parse::<Outer>(text).err().unwrap().key
    }

    #[test]
    fn errors_name_the_key_at_every_depth() {
        assert_eq!(key_of("samples = 3\nsampels = 3").as_deref(), Some("sampels"));
        assert_eq!(key_of("samples = -3").as_deref(), Some("samples"));
        assert_eq!(key_of("workspace = { min = [0, 0, 0] }\nsamples = 1").as_deref(), Some("workspace.max"));
        assert_eq!(
            key_of("samples = 1\nworkspace = { min = [0, 0, 0], max = [1, 1] }").as_deref(),
            Some("workspace.max")
        );
        assert_eq!(
            key_of("samples = 1\n[workspace]\nmin = [0, 0, 0]\nmax = [1, \"x\", 1]").as_deref(),
            Some("workspace.max[1]")
        );
        assert_eq!(
            key_of("samples = 1\n[[capsules]]\nname = \"a\"\nradius = 1\n[[capsules]]\nname = \"b\"\nradius = \"r\"")
                .as_deref(),
            Some("capsules[1].radius")
        );
        assert_eq!(key_of("workspace = { min = [0, 0, 0], max = [1, 1, 1] }").as_deref(), Some("samples"));
    }

    #[test]
    fn display_puts_the_key_first() {
        assert_eq!(ParamError::at("k", "must be > 0").to_string(), "k: must be > 0");
        assert_eq!(ParamError::whole("bad").to_string(), "bad");
    }
}
