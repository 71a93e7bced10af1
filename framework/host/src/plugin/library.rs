//! Opening plugin libraries and checking their function tables, for both kinds.
//!
//! *Architecture invariant:* libraries are never unloaded. Rust `cdylib`s can register
//! thread-local destructors and other state that `dlclose` would leave dangling; each
//! library is opened once per process and kept for its lifetime.

use std::collections::HashMap;
use std::ffi::c_void;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use humotion_sdk::abi::*;

use super::LoadError;

/// Opens a dynamic library once per process (planner and controller tables share it);
/// returns it with its path, both kept for the process's lifetime.
fn open_library(path: &Path) -> Result<(&'static libloading::Library, &'static Path), LoadError> {
    type Opened = HashMap<PathBuf, (&'static libloading::Library, &'static Path)>;
    static OPENED: OnceLock<Mutex<Opened>> = OnceLock::new();
    if !path.is_file() {
        return Err(LoadError::Open { path: path.into(), reason: "no such file".into() });
    }
    let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let mut opened =
        OPENED.get_or_init(Default::default).lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(library) = opened.get(&key) {
        return Ok(*library);
    }
    // SAFETY: loading a library runs its initialisers; plugins are trusted code chosen by
    // the user's configuration, which is the documented contract.
    let library = unsafe { libloading::Library::new(path) }
        .map_err(|e| LoadError::Open { path: path.into(), reason: e.to_string() })?;
    // Never unloaded (see the module documentation).
    let library: &'static libloading::Library = Box::leak(Box::new(library));
    let path: &'static Path = Box::leak(path.to_path_buf().into_boxed_path());
    opened.insert(key, (library, path));
    Ok((library, path))
}

/// The head every plugin table starts with, and where each kind's table is found.
pub(crate) trait PluginTable: Sync + 'static {
    /// `planner` or `controller`, for messages.
    const KIND: &'static str;
    /// The versioned entry symbol, NUL-terminated.
    const ENTRY_SYMBOL: &'static [u8];
    /// The version-agnostic symbol returning the ABI version, NUL-terminated.
    const VERSION_SYMBOL: &'static [u8];
    /// The ABI version this host reads.
    const ABI_VERSION: u32;
    /// `struct_size`, `abi_version`, `name`, `version`.
    fn head(&self) -> (usize, u32, HmStr, HmStr);
}

impl PluginTable for HmPlannerVTable {
    const KIND: &'static str = "planner";
    const ENTRY_SYMBOL: &'static [u8] = PLANNER_ENTRY_SYMBOL;
    const VERSION_SYMBOL: &'static [u8] = ABI_VERSION_SYMBOL;
    const ABI_VERSION: u32 = PLANNER_ABI_VERSION;
    fn head(&self) -> (usize, u32, HmStr, HmStr) {
        (self.struct_size, self.abi_version, self.name, self.version)
    }
}

impl PluginTable for HmControllerVTable {
    const KIND: &'static str = "controller";
    const ENTRY_SYMBOL: &'static [u8] = CONTROLLER_ENTRY_SYMBOL;
    const VERSION_SYMBOL: &'static [u8] = CONTROLLER_ABI_VERSION_SYMBOL;
    const ABI_VERSION: u32 = CONTROLLER_ABI_VERSION;
    fn head(&self) -> (usize, u32, HmStr, HmStr) {
        (self.struct_size, self.abi_version, self.name, self.version)
    }
}

/// Opens the library at `path` and returns its table of kind `T`, with the entry point, ABI
/// version, table size and strings checked.
pub(crate) fn open_table<T: PluginTable>(path: &Path) -> Result<(&'static T, &'static Path), LoadError> {
    let (library, path) = open_library(path)?;
    let name_of = |symbol: &[u8]| String::from_utf8_lossy(&symbol[..symbol.len() - 1]).into_owned();
    // SAFETY: the symbol's type is fixed by the ABI of kind `T`.
    let entry = match unsafe { library.get::<unsafe extern "C" fn() -> *const T>(T::ENTRY_SYMBOL) } {
        Ok(entry) => *entry,
        Err(_) => {
            // SAFETY: the version symbol's type is stable across ABI versions.
            let version = unsafe { library.get::<HmAbiVersionFn>(T::VERSION_SYMBOL) };
            return Err(match version {
                Ok(version) => LoadError::AbiMismatch {
                    path: path.into(),
                    // SAFETY: a plain function without arguments.
                    found: unsafe { version() },
                    expected: T::ABI_VERSION,
                },
                Err(_) => LoadError::MissingEntry {
                    path: path.into(),
                    kind: T::KIND,
                    symbol: name_of(T::ENTRY_SYMBOL),
                },
            });
        }
    };
    // SAFETY: the entry point returns a pointer to a static table (ABI contract).
    let table = unsafe { entry() };
    if table.is_null() {
        return Err(LoadError::BadTable { path: path.into(), reason: "entry point returned null".into() });
    }
    // SAFETY: non-null and static per the ABI.
    let vtable: &'static T = unsafe { &*table };
    let (struct_size, abi_version, name, version) = vtable.head();
    if abi_version != T::ABI_VERSION {
        return Err(LoadError::AbiMismatch {
            path: path.into(),
            found: abi_version,
            expected: T::ABI_VERSION,
        });
    }
    if struct_size < size_of::<T>() {
        return Err(LoadError::BadTable {
            path: path.into(),
            reason: format!(
                "{} table of {struct_size} bytes, ABI v{} needs {}",
                T::KIND,
                T::ABI_VERSION,
                size_of::<T>()
            ),
        });
    }
    // SAFETY: static strings per the ABI.
    if unsafe { name.as_str() }.is_err() || unsafe { version.as_str() }.is_err() {
        return Err(LoadError::BadTable { path: path.into(), reason: "name or version is not UTF-8".into() });
    }
    Ok((vtable, path))
}

/// The instance a plugin's create/configure call returned, or the typed error for its status
/// (with the rejected key, when the plugin wrote one into `key`).
pub(crate) fn created(
    status: i32,
    instance: *mut c_void,
    message: &HmMessage,
    key: &HmMessage,
    path: &Path,
    plugin: &str,
) -> Result<*mut c_void, LoadError> {
    match status {
        STATUS_OK if !instance.is_null() => Ok(instance),
        STATUS_INVALID_CONFIG => Err(LoadError::InvalidParams {
            path: path.into(),
            plugin: plugin.into(),
            key: Some(key.text()).filter(|k| !k.is_empty()),
            message: message.text(),
        }),
        status => Err(LoadError::CreateFailed {
            path: path.into(),
            plugin: plugin.into(),
            status,
            message: if instance.is_null() && status == STATUS_OK {
                "no instance returned".into()
            } else {
                message.text()
            },
        }),
    }
}
