//! Loading planner plugins from dynamic libraries, behind the safe [`Planner`] trait.
//!
//! *Architecture invariant:* libraries are never unloaded. Rust `cdylib`s can register
//! thread-local destructors and other state that `dlclose` would leave dangling; each
//! library is opened once per process and kept for its lifetime.

use std::collections::HashMap;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use humotion_sdk::abi::*;
use humotion_sdk::{
    Capabilities, PlanError, PlanReport, PlanRequest, PlanStage, Planner, PlannerInfo, Sample, SampleBuffer,
    ViaPoint,
};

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
    /// The plugin rejected its parameters.
    #[error("{}: plugin `{plugin}` rejected its parameters: {message}", path.display())]
    InvalidParams {
        /// The library.
        path: PathBuf,
        /// The plugin's name.
        plugin: String,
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

/// The platform's library file name for plugin `name`: `libhumotion_NAME.so` on Linux.
pub fn library_file_name(name: &str) -> String {
    format!("{}humotion_{name}{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX)
}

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

/// Resolves a `plugin = "..."` value: a value with a path separator is a path (relative to
/// `base_dir`); otherwise the platform library name is searched in [`search_directories`].
pub fn resolve(plugin: &str, base_dir: &Path) -> Result<PathBuf, LoadError> {
    if plugin.contains(std::path::MAIN_SEPARATOR) || plugin.contains('/') {
        let path = Path::new(plugin);
        return Ok(if path.is_relative() { base_dir.join(path) } else { path.to_path_buf() });
    }
    let file_name = library_file_name(plugin);
    let searched = search_directories();
    searched
        .iter()
        .map(|dir| dir.join(&file_name))
        .find(|candidate| candidate.is_file())
        .ok_or(LoadError::NotFound { name: plugin.into(), file_name, searched })
}

/// An opened plugin library (kept loaded for the life of the process).
#[derive(Debug, Clone, Copy)]
pub struct PluginLibrary {
    path: &'static Path,
    vtable: &'static HmPlannerVTable,
}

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

impl PluginLibrary {
    /// Opens the library at `path` and checks its entry point and ABI version.
    pub fn open(path: &Path) -> Result<Self, LoadError> {
        let (vtable, path) = open_table::<HmPlannerVTable>(path)?;
        Ok(Self { path, vtable })
    }

    /// The library file.
    pub fn path(&self) -> &Path {
        self.path
    }

    /// The plugin's name.
    pub fn name(&self) -> &'static str {
        // SAFETY: validated as UTF-8 static data in `open`.
        unsafe { self.vtable.name.as_str() }.unwrap_or("?")
    }

    /// The plugin's version.
    pub fn version(&self) -> &'static str {
        // SAFETY: validated as UTF-8 static data in `open`.
        unsafe { self.vtable.version.as_str() }.unwrap_or("?")
    }

    /// Creates a planner instance from its parameters (TOML text).
    pub fn instantiate(&self, params_toml: &str, base_dir: &Path) -> Result<PluginPlanner, LoadError> {
        let base = base_dir.to_string_lossy();
        let args = HmCreateArgs {
            struct_size: size_of::<HmCreateArgs>(),
            params_toml: HmStr::new(params_toml),
            base_dir: HmStr::new(&base),
        };
        let mut instance: *mut c_void = std::ptr::null_mut();
        let mut message = Box::<HmMessage>::default();
        // SAFETY: valid arguments for the duration of the call; the shim catches panics.
        let status = unsafe { (self.vtable.create)(&args, &mut instance, &mut *message) };
        let instance = created(status, instance, &message, self.path, self.name())?;
        Ok(PluginPlanner { library: *self, instance })
    }
}

/// The instance a plugin's create/configure call returned, or the typed error for its status.
pub(crate) fn created(
    status: i32,
    instance: *mut c_void,
    message: &HmMessage,
    path: &Path,
    plugin: &str,
) -> Result<*mut c_void, LoadError> {
    match status {
        STATUS_OK if !instance.is_null() => Ok(instance),
        STATUS_INVALID_CONFIG => Err(LoadError::InvalidParams {
            path: path.into(),
            plugin: plugin.into(),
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

/// Loads plugin `plugin` (a name or a path, see [`resolve`]) and instantiates it.
pub fn load_planner(plugin: &str, params_toml: &str, base_dir: &Path) -> Result<PluginPlanner, LoadError> {
    PluginLibrary::open(&resolve(plugin, base_dir)?)?.instantiate(params_toml, base_dir)
}

/// A planner instance living in a plugin, usable through the safe [`Planner`] trait.
#[derive(Debug)]
pub struct PluginPlanner {
    library: PluginLibrary,
    instance: *mut c_void,
}

// SAFETY: an instance is only ever used through `&mut self` or `&self` from one thread at a
// time; plugins must not rely on thread identity (documented ABI contract).
unsafe impl Send for PluginPlanner {}

impl Drop for PluginPlanner {
    fn drop(&mut self) {
        // SAFETY: the instance came from this library's `create` and is destroyed once.
        unsafe { (self.library.vtable.destroy)(self.instance) };
    }
}

struct OutputContext<'a> {
    samples: &'a mut dyn SampleBuffer,
    via_points: Vec<ViaPoint>,
    error: Option<PlanError>,
}

unsafe extern "C" fn allocate_samples(ctx: *mut c_void, count: usize) -> *mut Sample {
    // SAFETY: `ctx` is the `OutputContext` of the ongoing `plan` call.
    let context = unsafe { &mut *ctx.cast::<OutputContext<'_>>() };
    match catch_unwind(AssertUnwindSafe(|| context.samples.allocate(count).map(|s| s.as_mut_ptr()))) {
        Ok(Ok(ptr)) => ptr,
        Ok(Err(e)) => {
            context.error = Some(e);
            std::ptr::null_mut()
        }
        Err(_) => {
            context.error = Some(PlanError::OutputAllocation { requested: count });
            std::ptr::null_mut()
        }
    }
}

unsafe extern "C" fn allocate_via_points(ctx: *mut c_void, count: usize) -> *mut ViaPoint {
    // SAFETY: `ctx` is the `OutputContext` of the ongoing `plan` call.
    let context = unsafe { &mut *ctx.cast::<OutputContext<'_>>() };
    if count > 1 << 20 {
        return std::ptr::null_mut();
    }
    context.via_points.clear();
    context.via_points.resize(count, ViaPoint { position: [0.0; 3], time: 0.0 });
    context.via_points.as_mut_ptr()
}

fn error_from_status(status: i32, message: String) -> PlanError {
    match status {
        STATUS_NO_SOLUTION => PlanError::NoSolution(message),
        STATUS_INVALID_REQUEST => PlanError::InvalidRequest(message),
        STATUS_ALLOCATION => PlanError::OutputAllocation { requested: 0 },
        STATUS_PANIC => PlanError::Panicked(message),
        other => PlanError::Internal(format!("status {other}: {message}")),
    }
}

impl PluginPlanner {
    /// The library this planner lives in.
    pub fn library(&self) -> &PluginLibrary {
        &self.library
    }
}

impl Planner for PluginPlanner {
    fn describe(&self) -> PlannerInfo {
        let mut info = Box::new(HmPlannerInfo {
            struct_size: size_of::<HmPlannerInfo>(),
            capabilities: 0,
            description: HmMessage::default(),
        });
        // SAFETY: valid instance and output for the call; the shim catches panics.
        let status = unsafe { (self.library.vtable.describe)(self.instance, &mut *info) };
        let description = info.description.text();
        PlannerInfo {
            name: self.library.name().into(),
            version: self.library.version().into(),
            description: if status == STATUS_OK {
                description
            } else {
                format!("describe failed (status {status}): {description}")
            },
            capabilities: if status == STATUS_OK {
                Capabilities::from_bits(info.capabilities)
            } else {
                Capabilities::default()
            },
        }
    }

    fn can_service(&self, request: &PlanRequest) -> Result<(), PlanError> {
        request.validate().map_err(PlanError::InvalidRequest)?;
        let encoded = EncodedRequest::new(request);
        let raw = encoded.raw();
        let mut message = Box::<HmMessage>::default();
        // SAFETY: valid instance, request and message for the call.
        let status = unsafe { (self.library.vtable.can_service)(self.instance, &raw, &mut *message) };
        if status == STATUS_OK { Ok(()) } else { Err(error_from_status(status, message.text())) }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        // The host validates too: a plugin must never see NaN or nonsense from the host.
        request.validate().map_err(PlanError::InvalidRequest)?;
        let encoded = EncodedRequest::new(request);
        let raw = encoded.raw();
        let mut context = OutputContext { samples: output, via_points: Vec::new(), error: None };
        let mut out = Box::new(HmPlanOutput {
            struct_size: size_of::<HmPlanOutput>(),
            ctx: (&mut context as *mut OutputContext<'_>).cast(),
            allocate_samples,
            allocate_via_points,
            dof_count: 0,
            stage: 0,
            candidates_evaluated: 0,
            message: HmMessage::default(),
        });
        // SAFETY: valid instance, request and output for the call; the shim catches panics.
        let status = unsafe { (self.library.vtable.plan)(self.instance, &raw, &mut *out) };
        if let Some(error) = context.error.take() {
            return Err(error);
        }
        if status != STATUS_OK {
            return Err(error_from_status(status, out.message.text()));
        }
        if out.dof_count as usize != request.dof_count {
            return Err(PlanError::Internal(format!(
                "plugin returned {} DoFs for a {}-DoF request",
                out.dof_count, request.dof_count
            )));
        }
        let stage = PlanStage::from_u32(out.stage).ok_or_else(|| {
            PlanError::Internal(format!("plugin reported unknown plan stage {}", out.stage))
        })?;
        Ok(PlanReport {
            stage,
            via_points: context.via_points,
            candidates_evaluated: out.candidates_evaluated,
        })
    }
}

/// Rejects samples a planner returned that the host cannot pass on: non-finite values or
/// times that go backwards.
pub fn check_output(samples: &[Sample]) -> Result<(), PlanError> {
    let mut previous = f64::NEG_INFINITY;
    for (i, s) in samples.iter().enumerate() {
        let finite = s.t.is_finite()
            && s.position.iter().chain(&s.velocity).chain(&s.acceleration).all(|x| x.is_finite());
        if !finite {
            return Err(PlanError::Internal(format!(
                "plugin returned a non-finite value in sample {i} (t = {})",
                s.t
            )));
        }
        if s.t < previous {
            return Err(PlanError::Internal(format!(
                "plugin returned sample {i} at t = {} before sample {} at t = {previous}",
                s.t,
                i - 1
            )));
        }
        previous = s.t;
    }
    Ok(())
}
