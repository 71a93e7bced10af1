//! Plugin names, and how the host finds a plugin by its name: the rules in one place.
//!
//! - A plugin's name is its [`PlannerPlugin::NAME`](crate::PlannerPlugin::NAME) (or
//!   [`ControllerPlugin::NAME`](crate::ControllerPlugin::NAME)), which the export macros put
//!   into the plugin's table: 1 to [`MAX_NAME_LEN`] bytes of lowercase ASCII letters, digits
//!   and `_`, starting with a letter (`fpc`, `computed_torque`, `min_jerk`). The macros refuse
//!   any other name at compile time; the host refuses a table that carries one.
//! - The library of plugin `NAME` is called [`library_file_name`]`(NAME)`:
//!   `libhumotion_NAME.so` on Linux. With Cargo: `[lib] name = "humotion_NAME"` and
//!   `crate-type = ["cdylib", "rlib"]` (the `rlib` lets tests and other crates use the
//!   planner in-process).
//! - `plugin = "NAME"` in a configuration (a value without `/`) searches for that file in
//!   the directories of `HUMOTION_PLUGIN_PATH` (`:`-separated, in order), then in the
//!   directory of the `humotion` executable; the first file found is loaded, and its table's
//!   name must be `NAME`, or loading fails with both names in the message.
//! - `plugin = "path/to/libanything.so"` (a value with `/`) loads that file, relative to the
//!   configuration file's directory; its name is whatever its table says.
//! - The plugin's own parameter table is `[planner.NAME]` (or `[controller.NAME]`), merged
//!   over the shared `[planner.params]`.
//! - The version shown (`humotion plan`, `humotion check-plugin`) is `VERSION` from the same
//!   table; it is free text, conventionally the crate's `CARGO_PKG_VERSION`.

/// Longest plugin name in bytes.
pub const MAX_NAME_LEN: usize = 64;

/// Why `name` is not a valid plugin name, or `None` when it is. A `const fn`, so that the
/// export macros can check `NAME` at compile time.
pub const fn name_problem(name: &str) -> Option<&'static str> {
    let bytes = name.as_bytes();
    if bytes.is_empty() {
        return Some("a plugin name must not be empty");
    }
    if bytes.len() > MAX_NAME_LEN {
        return Some("a plugin name has at most 64 bytes");
    }
    if !bytes[0].is_ascii_lowercase() {
        return Some("a plugin name starts with a lowercase ASCII letter");
    }
    let mut i = 1;
    while i < bytes.len() {
        let b = bytes[i];
        if !(b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_') {
            return Some("a plugin name has only lowercase ASCII letters, digits and `_`");
        }
        i += 1;
    }
    None
}

/// The platform's library file name for plugin `name`: `libhumotion_NAME.so` on Linux.
pub fn library_file_name(name: &str) -> String {
    format!("{}humotion_{name}{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_rule() {
        for good in ["fpc", "computed_torque", "min_jerk", "a", "p2p_v3"] {
            assert_eq!(name_problem(good), None, "{good}");
        }
        for bad in ["", "Fpc", "1fpc", "_x", "min-jerk", "fpc.so", "über", "a b", &"x".repeat(65)] {
            assert!(name_problem(bad).is_some(), "{bad:?}");
        }
        assert_eq!(library_file_name("fpc"), "libhumotion_fpc.so");
    }
}
