//! Finding the line of a key in a TOML source, for error messages that name file, line and
//! field. `toml` reports positions for syntax errors itself; for errors found while
//! validating values (a NaN coordinate, a negative radius) this locator maps the key path
//! back to a line with a light scan of the source.

/// One step of a key path: a table key, or the index into an array of tables.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeyStep {
    /// A key.
    Key(String),
    /// The n-th element of an array of tables (`[[scenario]]`) or of an inline array.
    Index(usize),
}

/// Builds a path from `a.b[2].c`-style text.
pub fn path(text: &str) -> Vec<KeyStep> {
    let mut steps = Vec::new();
    for part in text.split('.') {
        let (key, rest) = part.split_once('[').unwrap_or((part, ""));
        if !key.is_empty() {
            steps.push(KeyStep::Key(key.to_owned()));
        }
        for index in rest.split('[') {
            if let Ok(i) = index.trim_end_matches(']').parse() {
                steps.push(KeyStep::Index(i));
            }
        }
    }
    steps
}

fn header_name(line: &str) -> Option<(bool, &str)> {
    let t = line.trim();
    if let Some(inner) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
        Some((true, inner.trim()))
    } else {
        t.strip_prefix('[').and_then(|r| r.split(']').next()).map(|inner| (false, inner.trim()))
    }
}

fn assigns(line: &str, key: &str) -> bool {
    let t = line.trim_start();
    t.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('='))
}

/// The 1-based line where the key path is set, or the closest enclosing section; 1 when
/// nothing matches. Array indices select the n-th `[[name]]` header or, for inline arrays,
/// the line of the array key.
pub fn line_of(source: &str, steps: &[KeyStep]) -> usize {
    let lines: Vec<&str> = source.lines().collect();
    // Section path: leading keys (with indices) that name a [header] or [[header]].
    let mut best = 1;
    let mut section = String::new();
    let mut range = (0, lines.len());
    let mut consumed = 0;
    while consumed < steps.len() {
        let KeyStep::Key(key) = &steps[consumed] else { break };
        let name = if section.is_empty() { key.clone() } else { format!("{section}.{key}") };
        let index = match steps.get(consumed + 1) {
            Some(KeyStep::Index(i)) => Some(*i),
            _ => None,
        };
        let mut found = None;
        let mut count = 0;
        for (n, line) in lines.iter().enumerate().take(range.1).skip(range.0) {
            if let Some((array, header)) = header_name(line)
                && header == name
            {
                if array && index.is_some_and(|i| i != count) {
                    count += 1;
                    continue;
                }
                found = Some(n);
                break;
            }
        }
        let Some(start) = found else { break };
        let end = (start + 1..range.1)
            .find(|&n| {
                header_name(lines[n]).is_some_and(|(_, h)| h == name || !h.starts_with(&format!("{name}.")))
            })
            .unwrap_or(range.1);
        best = start + 1;
        range = (start + 1, end);
        section = name;
        consumed += if index.is_some() { 2 } else { 1 };
    }
    // The remaining first key is assigned inside the section.
    if let Some(KeyStep::Key(key)) = steps.get(consumed) {
        for (n, line) in lines.iter().enumerate().take(range.1).skip(range.0) {
            if header_name(line).is_some() && !section.is_empty() {
                break;
            }
            if assigns(line, key) {
                return n + 1;
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOURCE: &str = "[planner]\nplugin = \"fpc\"\n[planner.params]\nsamples = 10\n\n[[scenario]]\nid = \"a\"\nduration = 1\n[[scenario.obstacles]]\nradius = 1\n[[scenario]]\nid = \"b\"\nduration = -1\n";

    #[test]
    fn finds_keys_in_sections_and_arrays_of_tables() {
        assert_eq!(line_of(SOURCE, &path("planner.plugin")), 2);
        assert_eq!(line_of(SOURCE, &path("planner.params.samples")), 4);
        assert_eq!(line_of(SOURCE, &path("scenario[0].duration")), 8);
        assert_eq!(line_of(SOURCE, &path("scenario[1].duration")), 13);
        assert_eq!(line_of(SOURCE, &path("scenario[0].obstacles[0].radius")), 10);
        assert_eq!(line_of(SOURCE, &path("scenario[1]")), 11);
    }
}
