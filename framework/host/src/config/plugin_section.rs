//! The `[planner]` and `[controller]` sections: which plugin, and the parameters it gets.
//!
//! ```toml
//! [planner]
//! plugin = "fpc"          # swap to "dmp": nothing else changes
//!
//! [planner.params]        # shared: handed to whichever plugin is chosen
//! clearance = 0.2
//!
//! [planner.fpc]           # only for the plugin named `fpc`
//! samples = 1000
//!
//! [planner.dmp]           # only for the plugin named `dmp`
//! k = 1050.0
//! ```
//!
//! A plugin gets `[planner.params]` with its own `[planner.NAME]` merged over it (its own
//! value wins where both set a key), as TOML text. NAME is the name the plugin reports, which
//! for a plugin found by name is the name written in `plugin`. When the plugin rejects a
//! parameter and names the key, the error points at the line where that key was written.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::source::{ConfigError, Source};
use crate::verify::Safety;

/// A `[planner]` or `[controller]` section.
#[derive(Debug, Clone)]
pub struct PluginSection {
    /// `planner` or `controller`.
    pub section: &'static str,
    /// Plugin name (`fpc`) or path to a library.
    pub plugin: String,
    /// `[SECTION.params]`, handed to every plugin.
    shared: toml::Table,
    /// `[SECTION.NAME]` tables, each handed only to the plugin called NAME.
    own: BTreeMap<String, toml::Table>,
    /// Where the section came from.
    source: Arc<Source>,
}

/// The parameters one plugin gets, with where each of their keys was written.
#[derive(Debug, Clone, PartialEq)]
pub struct PluginParams {
    /// The merged table as TOML text (what crosses the ABI).
    pub toml: String,
    /// Top-level key → the table it came from (`planner.params`, `planner.fpc`).
    origins: BTreeMap<String, String>,
    /// The table errors without a key are reported at.
    table: String,
}

impl PluginSection {
    /// Takes section `section` out of `table`. `example` is a plugin name for messages.
    pub(crate) fn take(
        source: &Arc<Source>,
        table: &mut toml::Table,
        section: &'static str,
        example: &str,
    ) -> Result<Self, ConfigError> {
        let value = table.remove(section).ok_or_else(|| {
            source.error(section, format!("missing [{section}] section with `plugin = \"{example}\"`"))
        })?;
        let toml::Value::Table(mut value) = value else {
            return Err(source.error(section, format!("`{section}` must be a table")));
        };
        let plugin = match value.remove("plugin") {
            Some(toml::Value::String(s)) if !s.trim().is_empty() => s,
            Some(_) => {
                return Err(source.error(
                    &format!("{section}.plugin"),
                    format!("expected a plugin name such as \"{example}\" or a path to a library"),
                ));
            }
            None => {
                return Err(source.error(
                    section,
                    format!("missing `plugin = \"...\"` (a plugin name such as \"{example}\", or a path)"),
                ));
            }
        };
        let mut shared = toml::Table::new();
        let mut own = BTreeMap::new();
        for (key, value) in value {
            match (key.as_str(), value) {
                ("params", toml::Value::Table(t)) => shared = t,
                (name, toml::Value::Table(t)) => {
                    own.insert(name.to_owned(), t);
                }
                (name, _) => {
                    return Err(source.error(
                        &format!("{section}.{name}"),
                        format!(
                            "unknown key in [{section}]; expected `plugin`, a [{section}.params] table of shared parameters, or a [{section}.NAME] table of one plugin's parameters"
                        ),
                    ));
                }
            }
        }
        // A parameter that names a file (a basis, a demonstration) makes it an input: no
        // output of this run may be written over it.
        for table in std::iter::once(&shared).chain(own.values()) {
            for value in table.values() {
                if let toml::Value::String(name) = value {
                    crate::output::protect(&source.base_dir().join(name));
                }
            }
        }
        Ok(Self { section, plugin, shared, own, source: Arc::clone(source) })
    }

    /// The directory relative paths (the plugin, files in its parameters) are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.source.base_dir()
    }

    /// The configuration file.
    pub fn file(&self) -> &std::path::Path {
        &self.source.file
    }

    /// The parameters of the plugin called `name`: the shared table with its own merged over.
    pub fn params_for(&self, name: &str) -> Result<PluginParams, ConfigError> {
        let shared_table = format!("{}.params", self.section);
        let own_table = format!("{}.{name}", self.section);
        let mut merged = self.shared.clone();
        let mut origins: BTreeMap<String, String> =
            self.shared.keys().map(|k| (k.clone(), shared_table.clone())).collect();
        if let Some(own) = self.own.get(name) {
            for (key, value) in own {
                merged.insert(key.clone(), value.clone());
                origins.insert(key.clone(), own_table.clone());
            }
        }
        let table = if self.own.contains_key(name) {
            own_table
        } else if !self.shared.is_empty() {
            shared_table
        } else {
            self.section.to_owned()
        };
        let toml = toml::to_string(&merged).map_err(|e| self.source.error(&table, e.to_string()))?;
        Ok(PluginParams { toml, origins, table })
    }

    /// What the host's check requires of the plans of the plugin called `name`: the
    /// `clearance` it is configured with (merged as in [`PluginSection::params_for`]), 0 m
    /// when it has none. The host checks every path against it, whatever the planner does.
    pub fn safety_for(&self, name: &str) -> Result<Safety, ConfigError> {
        let own = self
            .own
            .get(name)
            .and_then(|t| t.get("clearance"))
            .map(|v| (v, format!("{}.{name}", self.section)));
        let shared = self.shared.get("clearance").map(|v| (v, format!("{}.params", self.section)));
        let Some((value, table)) = own.or(shared) else { return Ok(Safety::default()) };
        match value.as_float().or_else(|| value.as_integer().map(|i| i as f64)) {
            Some(clearance_m) if clearance_m.is_finite() && clearance_m >= 0.0 => Ok(Safety { clearance_m }),
            _ => Err(self.source.error(
                &format!("{table}.clearance"),
                format!("{value} is not accepted: expected a distance in metres >= 0"),
            )),
        }
    }

    /// Per-plugin tables that the plugin called `name` does not read, when it has none of its
    /// own (a misspelt `[planner.fcp]`, say). Tables for other plugins beside its own are the
    /// point of per-plugin tables and are not reported.
    pub fn unused_tables(&self, name: &str) -> Vec<String> {
        if self.own.contains_key(name) {
            return Vec::new();
        }
        self.own
            .keys()
            .map(|k| {
                format!(
                    "{}:{}: [{}.{k}]",
                    self.source.file.display(),
                    self.source.line_of(&format!("{}.{k}", self.section)),
                    self.section
                )
            })
            .collect()
    }

    /// The error for a parameter the plugin rejected: at the line of `key` (a path inside the
    /// merged table) when the plugin named it, else at the table it was given.
    pub fn param_error(&self, params: &PluginParams, key: Option<&str>, message: &str) -> ConfigError {
        let field = match key {
            Some(key) => {
                let top = key.split(['.', '[']).next().unwrap_or(key);
                let table = params.origins.get(top).unwrap_or(&params.table);
                format!("{table}.{key}")
            }
            None => params.table.clone(),
        };
        self.source.error(&field, message)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const TEXT: &str = "[planner]\nplugin = \"fpc\"\n[planner.params]\nclearance = 0.2\nseed = 1\n[planner.fpc]\nsamples = 10\nseed = 7\n[planner.dmp]\nk = 1.0\n";

    fn section() -> PluginSection {
        let source = Arc::new(Source::new("p.toml", TEXT));
        let mut table = source.parse().unwrap();
        PluginSection::take(&source, &mut table, "planner", "fpc").unwrap()
    }

    #[test]
    fn a_plugin_gets_the_shared_table_with_its_own_over_it() {
        let section = section();
        let fpc: toml::Table = section.params_for("fpc").unwrap().toml.parse().unwrap();
        assert_eq!(fpc.get("seed").and_then(toml::Value::as_integer), Some(7));
        assert_eq!(fpc.get("clearance").and_then(toml::Value::as_float), Some(0.2));
        assert!(!fpc.contains_key("k"));
        let dmp: toml::Table = section.params_for("dmp").unwrap().toml.parse().unwrap();
        assert_eq!(dmp.get("seed").and_then(toml::Value::as_integer), Some(1));
        assert!(!dmp.contains_key("samples"));
    }

    #[test]
    fn rejected_keys_point_at_the_table_they_came_from() {
        let section = section();
        let params = section.params_for("fpc").unwrap();
        assert_eq!(section.param_error(&params, Some("seed"), "bad").line, 8);
        assert_eq!(section.param_error(&params, Some("clearance"), "bad").line, 4);
        assert_eq!(section.param_error(&params, Some("clearance"), "bad").field, "planner.params.clearance");
        assert_eq!(section.param_error(&params, None, "bad").line, 6);
        let other = section.params_for("other").unwrap();
        assert_eq!(section.param_error(&other, None, "bad").field, "planner.params");
        assert_eq!(section.unused_tables("other").len(), 2);
        assert!(section.unused_tables("dmp").is_empty());
    }
}
