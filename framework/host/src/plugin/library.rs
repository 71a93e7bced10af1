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
    super::elf::check_shared_object(path).map_err(|reason| LoadError::Open { path: path.into(), reason })?;
    warn_if_writable_by_others(&key);
    // SAFETY: loading a library runs its initialisers; plugins are trusted code chosen by
    // the user's configuration, which is the documented contract.
    let library = unsafe { libloading::Library::new(path) }
        .map_err(|e| LoadError::Open { path: path.into(), reason: loader_message(&e) })?;
    // Never unloaded (see the module documentation).
    let library: &'static libloading::Library = Box::leak(Box::new(library));
    let path: &'static Path = Box::leak(path.to_path_buf().into_boxed_path());
    opened.insert(key, (library, path));
    Ok((library, path))
}

/// libloading's error with the loader's own text (`dlerror`), which it keeps as the source.
fn loader_message(error: &libloading::Error) -> String {
    match std::error::Error::source(error) {
        Some(detail) => format!("{error}: {detail}"),
        None => error.to_string(),
    }
}

static WARNINGS: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Takes the warnings about plugins loaded so far (for the CLI to print).
pub fn take_warnings() -> Vec<String> {
    std::mem::take(&mut *WARNINGS.lock().unwrap_or_else(|poisoned| poisoned.into_inner()))
}

/// Records a warning about a plugin.
pub(crate) fn warn(message: String) {
    WARNINGS.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).push(message);
}

/// Any user who can write a library (or replace it in its directory) runs code in every
/// humotion process that loads it: say so when the file or its directory is writable by all.
fn warn_if_writable_by_others(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let writable = |p: &Path| std::fs::metadata(p).is_ok_and(|m| m.permissions().mode() & 0o002 != 0);
    if writable(path) {
        warn(format!(
            "{}: plugin library is writable by every user; anyone can change the code humotion runs (chmod o-w)",
            path.display()
        ));
    } else if let Some(dir) = path.parent().filter(|d| writable(d)) {
        warn(format!(
            "{}: plugin library is in {}, a directory every user can write to; anyone can replace it",
            path.display(),
            dir.display()
        ));
    }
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
    /// The function pointers every table of this kind must hold: name and byte offset.
    const FUNCTIONS: &'static [(&'static str, usize)];
    /// Byte offsets of `name` and `version`.
    const STRINGS: [(&'static str, usize); 2];
    /// The smallest table this host accepts: the fields of the ABI version's first
    /// release. Fields appended since must be valid when all their bytes are zero (an
    /// `Option` of a function pointer: absent), which is what an older plugin's table reads
    /// as.
    const MIN_SIZE: usize;
}

impl PluginTable for HmPlannerVTable {
    const FUNCTIONS: &'static [(&'static str, usize)] = &[
        ("create", std::mem::offset_of!(Self, create)),
        ("destroy", std::mem::offset_of!(Self, destroy)),
        ("describe", std::mem::offset_of!(Self, describe)),
        ("can_service", std::mem::offset_of!(Self, can_service)),
        ("plan", std::mem::offset_of!(Self, plan)),
    ];
    const STRINGS: [(&'static str, usize); 2] =
        [("name", std::mem::offset_of!(Self, name)), ("version", std::mem::offset_of!(Self, version))];
    const KIND: &'static str = "planner";
    const MIN_SIZE: usize = PLANNER_VTABLE_V1_SIZE;
    const ENTRY_SYMBOL: &'static [u8] = PLANNER_ENTRY_SYMBOL;
    const VERSION_SYMBOL: &'static [u8] = ABI_VERSION_SYMBOL;
    const ABI_VERSION: u32 = PLANNER_ABI_VERSION;
}

impl PluginTable for HmControllerVTable {
    const FUNCTIONS: &'static [(&'static str, usize)] = &[
        ("configure", std::mem::offset_of!(Self, configure)),
        ("destroy", std::mem::offset_of!(Self, destroy)),
        ("describe", std::mem::offset_of!(Self, describe)),
        ("activate", std::mem::offset_of!(Self, activate)),
        ("update", std::mem::offset_of!(Self, update)),
        ("deactivate", std::mem::offset_of!(Self, deactivate)),
    ];
    const STRINGS: [(&'static str, usize); 2] =
        [("name", std::mem::offset_of!(Self, name)), ("version", std::mem::offset_of!(Self, version))];
    const KIND: &'static str = "controller";
    const MIN_SIZE: usize = size_of::<Self>();
    const ENTRY_SYMBOL: &'static [u8] = CONTROLLER_ENTRY_SYMBOL;
    const VERSION_SYMBOL: &'static [u8] = CONTROLLER_ABI_VERSION_SYMBOL;
    const ABI_VERSION: u32 = CONTROLLER_ABI_VERSION;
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
    // SAFETY: the table is read as raw words, each only once the size read before it says
    // the table holds it, and becomes a `&T` (whose function pointers may not be null) only
    // after every check.
    let size = unsafe { check_raw_table::<T>(table.cast(), path)? };
    // The table is read as this host's layout: a shorter (older) table is copied into a
    // zeroed one, so that its missing appended fields read as absent instead of past its end.
    // One small copy per library, which stays loaded for the process's life.
    let mut copy = Box::<T>::new_uninit();
    // SAFETY: `size.min(size_of::<T>())` bytes are readable at `table` (checked above) and
    // writable in `copy`; the rest is zeroed, which `MIN_SIZE`'s contract makes valid, and
    // the first `MIN_SIZE` bytes are a checked table (every function present).
    let vtable: &'static T = unsafe {
        let bytes = copy.as_mut_ptr().cast::<u8>();
        std::ptr::write_bytes(bytes, 0, size_of::<T>());
        std::ptr::copy_nonoverlapping(table.cast::<u8>(), bytes, size.min(size_of::<T>()));
        Box::leak(copy.assume_init())
    };
    Ok((vtable, path))
}

/// Longest plugin name or version string.
const MAX_TABLE_STRING: usize = 256;

/// Checks a plugin table through raw reads: its version, its size, that no function pointer
/// is null, and that its name and version are short UTF-8 strings.
///
/// Returns the table's size.
///
/// # Safety
/// `table` must point to readable memory of at least the size the table's first word states
/// (the plugin's half of the ABI contract: its table is static).
unsafe fn check_raw_table<T: PluginTable>(table: *const u8, path: &Path) -> Result<usize, LoadError> {
    let bad = |reason: String| LoadError::BadTable { path: path.into(), reason };
    // SAFETY: every table starts with `struct_size: usize` then `abi_version: u32`.
    let (struct_size, abi_version) = unsafe {
        (table.cast::<usize>().read_unaligned(), table.add(size_of::<usize>()).cast::<u32>().read_unaligned())
    };
    if abi_version != T::ABI_VERSION {
        return Err(LoadError::AbiMismatch {
            path: path.into(),
            found: abi_version,
            expected: T::ABI_VERSION,
        });
    }
    if struct_size < T::MIN_SIZE {
        return Err(bad(format!(
            "{} table of {struct_size} bytes, ABI v{} needs at least {}",
            T::KIND,
            T::ABI_VERSION,
            T::MIN_SIZE
        )));
    }
    for (function, offset) in T::FUNCTIONS {
        // SAFETY: within the table (struct_size checked above).
        if unsafe { table.add(*offset).cast::<usize>().read_unaligned() } == 0 {
            return Err(bad(format!("the `{function}` function pointer is null")));
        }
    }
    for (field, offset) in T::STRINGS {
        // SAFETY: within the table; an HmStr is a pointer and a length.
        let (ptr, len) = unsafe {
            (
                table.add(offset).cast::<*const u8>().read_unaligned(),
                table.add(offset + size_of::<usize>()).cast::<usize>().read_unaligned(),
            )
        };
        if ptr.is_null() || len == 0 {
            return Err(bad(format!("the plugin's {field} is missing (null or empty)")));
        }
        if len > MAX_TABLE_STRING {
            return Err(bad(format!(
                "the plugin's {field} is {len} bytes long, more than {MAX_TABLE_STRING}"
            )));
        }
        // SAFETY: a static string of `len` bytes per the ABI; the length is bounded above.
        let bytes = unsafe { std::slice::from_raw_parts(ptr, len) };
        match std::str::from_utf8(bytes) {
            Ok(text) if text.chars().any(char::is_control) => {
                return Err(bad(format!("the plugin's {field} {text:?} contains control characters")));
            }
            Ok(text) if field == "name" && humotion_sdk::naming::name_problem(text).is_some() => {
                let rule = humotion_sdk::naming::name_problem(text).unwrap_or_default();
                return Err(bad(format!("the plugin's name {text:?} is not a plugin name: {rule}")));
            }
            Ok(_) => {}
            Err(_) => return Err(bad(format!("the plugin's {field} is not UTF-8"))),
        }
    }
    Ok(struct_size)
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
