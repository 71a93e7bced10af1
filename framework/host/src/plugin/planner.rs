//! Planner plugins behind the safe [`Planner`] trait.

use std::cell::OnceCell;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use humotion_sdk::abi::*;
use humotion_sdk::{
    Capabilities, Piece, PieceBuffer, PlanError, PlanReport, PlanRequest, PlanStage, Planner, PlannerInfo,
    Sample, SampleBuffer, ViaPoint,
};

use super::LoadError;
use super::library::{created, open_table};

/// An opened planner library (kept loaded for the life of the process).
#[derive(Debug, Clone, Copy)]
pub struct PlannerLibrary {
    path: &'static Path,
    vtable: &'static HmPlannerVTable,
}

impl PlannerLibrary {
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
    pub fn configure(&self, params_toml: &str, base_dir: &Path) -> Result<PluginPlanner, LoadError> {
        let base = base_dir.to_string_lossy();
        let mut message = Box::<HmMessage>::default();
        let mut key = Box::<HmMessage>::default();
        let args = HmCreateArgs {
            struct_size: size_of::<HmCreateArgs>(),
            params_toml: HmStr::new(params_toml),
            base_dir: HmStr::new(&base),
            error_key: &mut *key,
        };
        let mut instance: *mut c_void = std::ptr::null_mut();
        // SAFETY: valid arguments for the duration of the call; the shim catches panics.
        let status = unsafe { (self.vtable.create)(&args, &mut instance, &mut *message) };
        let instance = created(status, instance, &message, &key, self.path, self.name())?;
        Ok(PluginPlanner { library: *self, instance, checks_requests: true, offers_pieces: OnceCell::new() })
    }
}

/// A planner instance living in a plugin, usable through the safe [`Planner`] trait.
#[derive(Debug)]
pub struct PluginPlanner {
    library: PlannerLibrary,
    instance: *mut c_void,
    /// Whether requests are validated before the plugin sees them (the host's gate).
    checks_requests: bool,
    /// [`Planner::offers_pieces`], asked of the plugin once: what an instance returns is
    /// fixed from its creation, and the host asks before every plan (`plan_as`).
    offers_pieces: OnceCell<bool>,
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

/// Where a plan call's output goes: samples (`plan`) or pieces (`plan_pieces`).
enum Destination<'a> {
    Samples(&'a mut dyn SampleBuffer),
    Pieces(&'a mut dyn PieceBuffer),
}

struct OutputContext<'a> {
    destination: Destination<'a>,
    via_points: Vec<ViaPoint>,
    error: Option<PlanError>,
}

/// The buffer a host callback hands out: `allocate`'s, or null with the reason kept in
/// `error` (a refusal, or a panic of the buffer, which must not unwind into the plugin).
fn handed_out<T>(
    error: &mut Option<PlanError>,
    count: usize,
    allocate: impl FnOnce() -> Result<*mut T, PlanError>,
) -> *mut T {
    match catch_unwind(AssertUnwindSafe(allocate)) {
        Ok(Ok(ptr)) => ptr,
        Ok(Err(e)) => {
            *error = Some(e);
            std::ptr::null_mut()
        }
        Err(_) => {
            *error = Some(PlanError::OutputAllocation { requested: count });
            std::ptr::null_mut()
        }
    }
}

unsafe extern "C" fn allocate_samples(ctx: *mut c_void, count: usize) -> *mut Sample {
    // SAFETY: `ctx` is the `OutputContext` of the ongoing `plan` call.
    let context = unsafe { &mut *ctx.cast::<OutputContext<'_>>() };
    let Destination::Samples(samples) = &mut context.destination else {
        context.error =
            Some(PlanError::Internal("the plugin asked for samples in a plan_pieces call".into()));
        return std::ptr::null_mut();
    };
    handed_out(&mut context.error, count, || samples.allocate(count).map(|s| s.as_mut_ptr()))
}

unsafe extern "C" fn allocate_pieces(ctx: *mut c_void, count: usize) -> *mut Piece {
    // SAFETY: `ctx` is the `OutputContext` of the ongoing `plan_pieces` call.
    let context = unsafe { &mut *ctx.cast::<OutputContext<'_>>() };
    let Destination::Pieces(pieces) = &mut context.destination else {
        context.error = Some(PlanError::Internal("the plugin asked for pieces in a plan call".into()));
        return std::ptr::null_mut();
    };
    handed_out(&mut context.error, count, || pieces.allocate(count).map(|s| s.as_mut_ptr()))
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
    // Plugins built with SDK 0.1.0 sent the error's display text, prefix included.
    let strip = |prefix: &str| message.strip_prefix(prefix).unwrap_or(&message).to_owned();
    match status {
        STATUS_NO_SOLUTION => PlanError::NoSolution(strip("no solution: ")),
        STATUS_INVALID_REQUEST => PlanError::InvalidRequest(strip("invalid request: ")),
        STATUS_ALLOCATION => PlanError::OutputAllocation { requested: 0 },
        STATUS_PANIC => PlanError::Panicked(strip("planner panicked: ")),
        other => PlanError::Internal(format!("status {other}: {message}")),
    }
}

impl PluginPlanner {
    /// The library this planner lives in.
    pub fn library(&self) -> &PlannerLibrary {
        &self.library
    }

    /// This planner without the host's request validation: the plugin sees every request
    /// as given, malformed ones included. For `check-plugin`, which tests how a plugin
    /// handles them itself (other hosts may not validate for it).
    pub fn without_request_checks(mut self) -> Self {
        self.checks_requests = false;
        self
    }

    /// Calls the plugin's `plan` with `raw` as it is (its `struct_size` included), and
    /// returns the plugin's status and message, and the error the host's callbacks
    /// recorded (a buffer `output` refused). For `check-plugin`'s probes of the raw ABI.
    pub fn plan_raw(
        &mut self,
        raw: &HmPlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> (i32, String, Option<PlanError>) {
        let mut context =
            OutputContext { destination: Destination::Samples(output), via_points: Vec::new(), error: None };
        let mut out = Self::output_for(&mut context);
        // SAFETY: valid instance and output for the call; `raw` is the caller's (its
        // pointers must be valid for the call); the shim catches panics.
        let status = unsafe { (self.library.vtable.plan)(self.instance, raw, &mut *out) };
        (status, out.message.text(), context.error.take())
    }

    fn output_for(context: &mut OutputContext<'_>) -> Box<HmPlanOutput> {
        let pieces = matches!(context.destination, Destination::Pieces(_));
        Box::new(HmPlanOutput {
            struct_size: size_of::<HmPlanOutput>(),
            ctx: (context as *mut OutputContext<'_>).cast(),
            allocate_samples,
            allocate_via_points,
            dof_count: 0,
            stage: 0,
            candidates_evaluated: 0,
            message: HmMessage::default(),
            allocate_pieces: pieces.then_some(allocate_pieces as HmAllocatePieces),
        })
    }

    /// The plugin's `describe`: status, capability bits and description.
    fn describe_raw(&self) -> (i32, u64, String) {
        let mut info = Box::new(HmPlannerInfo {
            struct_size: size_of::<HmPlannerInfo>(),
            capabilities: 0,
            description: HmMessage::default(),
        });
        // SAFETY: valid instance and output for the call; the shim catches panics.
        let status = unsafe { (self.library.vtable.describe)(self.instance, &mut *info) };
        (status, info.capabilities, info.description.text())
    }

    /// Calls `entry` (`plan` or `plan_pieces`) with `request` into `destination`, and turns
    /// what came back into a report or an error.
    fn call(
        &mut self,
        entry: HmPlanPieces,
        request: &PlanRequest,
        destination: Destination<'_>,
    ) -> Result<PlanReport, PlanError> {
        // The gate: a plugin never sees NaN or nonsense from the host.
        if self.checks_requests {
            request.validate()?;
        }
        let encoded = EncodedRequest::new(request);
        let raw = encoded.raw();
        let mut context = OutputContext { destination, via_points: Vec::new(), error: None };
        let mut out = Self::output_for(&mut context);
        // SAFETY: valid instance, request and output for the call; the shim catches panics.
        let status = unsafe { entry(self.instance, &raw, &mut *out) };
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

impl Planner for PluginPlanner {
    fn describe(&self) -> PlannerInfo {
        let (status, bits, description) = self.describe_raw();
        PlannerInfo {
            name: self.library.name().into(),
            description: if status == STATUS_OK {
                description
            } else {
                format!("describe failed (status {status}): {description}")
            },
            capabilities: if status == STATUS_OK {
                Capabilities::from_bits(bits)
            } else {
                Capabilities::default()
            },
        }
    }

    fn can_service(&self, request: &PlanRequest) -> Result<(), PlanError> {
        if self.checks_requests {
            request.validate()?;
        }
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
        self.call(self.library.vtable.plan, request, Destination::Samples(output))
    }

    /// The plugin claims pieces ([`CAPABILITY_PIECES`]) and its table has `plan_pieces`
    /// (an older plugin's table has not, and reads as not offering them).
    fn offers_pieces(&self) -> bool {
        *self.offers_pieces.get_or_init(|| {
            let (status, bits, _) = self.describe_raw();
            status == STATUS_OK && bits & CAPABILITY_PIECES != 0 && self.library.vtable.plan_pieces.is_some()
        })
    }

    fn plan_pieces(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn PieceBuffer,
    ) -> Result<PlanReport, PlanError> {
        let Some(entry) = self.library.vtable.plan_pieces else {
            return Err(PlanError::InvalidRequest(format!(
                "the plugin {} ({}) has no plan_pieces entry (built before SDK 0.2): it returns samples only",
                self.library.name(),
                self.library.path().display()
            )));
        };
        self.call(entry, request, Destination::Pieces(output))
    }
}
