//! A configuration file's text, the line of every key in it, and errors that name file, line
//! and field.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A configuration error with its location (`line` 0 when the file itself is the problem).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct ConfigError {
    /// The configuration file.
    pub file: PathBuf,
    /// 1-based line; 0 when the error is about the file as a whole.
    pub line: usize,
    /// Key path of the offending field (e.g. `task.start[1]`), or the section.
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

/// A configuration file: its path, its text and where each key path is written.
#[derive(Debug, Clone)]
pub struct Source {
    /// The file.
    pub file: PathBuf,
    /// Its text.
    pub text: String,
    /// Key path (`planner.params.samples`, `scenario[3].obstacles[0].radius`,
    /// `task.start[2]`) → 1-based line of the key (of the element, for array entries).
    lines: HashMap<String, usize>,
}

impl Source {
    /// Reads `file`.
    pub fn read(file: &Path) -> Result<Self, ConfigError> {
        let text =
            humotion_sdk::files::read_to_string(file, humotion_sdk::files::CONFIG_LIMIT).map_err(|e| {
                ConfigError {
                    file: file.into(),
                    line: 0,
                    field: "file".into(),
                    message: format!("cannot read: {e}"),
                }
            })?;
        crate::output::protect(file);
        Ok(Self::new(file, text))
    }

    /// A source from text (for tests and tools that build configurations in memory).
    pub fn new(file: impl Into<PathBuf>, text: impl Into<String>) -> Self {
        let text = text.into();
        // A file with a syntax error has no index; `parse` reports the error's own line.
        // Line starts once, then a binary search per key: counting newlines from the top for
        // every key was quadratic (a 16 MB batch file took many minutes).
        let starts = line_starts(&text);
        let lines: HashMap<String, usize> = humotion_sdk::params::key_spans(&text)
            .unwrap_or_default()
            .into_iter()
            .map(|span| (span.path, line_in(&starts, span.key.start)))
            .collect();
        Self { file: file.into(), text, lines }
    }

    /// The 1-based line where key path `field` is written, or where its closest written
    /// ancestor is (a missing key is reported at its table); 0 when nothing of it is.
    pub fn line_of(&self, field: &str) -> usize {
        let mut path = field;
        loop {
            if let Some(line) = self.lines.get(path) {
                return *line;
            }
            match path.rfind(['.', '[']) {
                Some(end) => path = &path[..end],
                None => return 0,
            }
        }
    }

    /// An error at key path `field`.
    pub fn error(&self, field: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            line: self.line_of(field),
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

    /// The file's top-level table.
    pub(crate) fn parse(&self) -> Result<toml::Table, ConfigError> {
        self.text.parse::<toml::Table>().map_err(|e| ConfigError {
            file: self.file.clone(),
            line: e.span().map_or(1, |s| line_at(&self.text, s.start)),
            field: "syntax".into(),
            message: e.message().trim().to_owned(),
        })
    }
}

fn line_at(text: &str, offset: usize) -> usize {
    line_in(&line_starts(text), offset)
}

/// Byte offsets where each line starts.
fn line_starts(text: &str) -> Vec<usize> {
    std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect()
}

/// The 1-based line holding byte `offset`, given the line starts.
fn line_in(starts: &[usize], offset: usize) -> usize {
    starts.partition_point(|&start| start <= offset).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOURCE: &str = "[planner]\nplugin = \"fpc\"\n[planner.params]\nsamples = 10\nworkspace = { min = [1, 2, 3] }\n\n[[scenario]]\nid = \"a\"\nduration = 1\n[[scenario.obstacles]]\nradius = 1\n[[scenario]]\nid = \"b\"\nduration = -1\n[task]\nstart = [\n  0.1,\n  nan,\n]\n";

    #[test]
    fn finds_keys_in_sections_inline_tables_and_arrays_of_tables() {
        let source = Source::new("c.toml", SOURCE);
        assert_eq!(source.line_of("planner.plugin"), 2);
        assert_eq!(source.line_of("planner.params.samples"), 4);
        assert_eq!(source.line_of("planner.params.workspace.min[2]"), 5);
        assert_eq!(source.line_of("scenario[0].duration"), 9);
        assert_eq!(source.line_of("scenario[1].duration"), 14);
        assert_eq!(source.line_of("scenario[0].obstacles[0].radius"), 11);
        assert_eq!(source.line_of("scenario[1]"), 12);
        assert_eq!(source.line_of("task.start[1]"), 18);
    }

    #[test]
    fn a_missing_key_is_reported_at_its_table_and_an_unknown_section_nowhere() {
        let source = Source::new("c.toml", SOURCE);
        assert_eq!(source.line_of("scenario[1].goal"), 12);
        assert_eq!(source.line_of("planner.params.basis"), 3);
        assert_eq!(source.line_of("arm"), 0);
        let error = source.error("task.start[1]", "is NaN");
        assert_eq!(error.to_string(), "c.toml:18: task.start[1]: is NaN");
    }
}
