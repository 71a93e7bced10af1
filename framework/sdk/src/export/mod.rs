//! The C shims that [`export_planner!`](crate::export_planner) wires up for a
//! [`PlannerPlugin`]. Every shim catches panics and turns them into [`STATUS_PANIC`].

use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use crate::abi::*;
use crate::params::ParamError;
use crate::piecewise::Piece;
use crate::planner::{PieceBuffer, PlanError, PlannerPlugin, SampleBuffer};
use crate::types::Sample;

mod controller;

pub use controller::{controller_status_of, controller_vtable};

/// Turns a caught panic payload into text.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_owned()
    }
}

/// Maps an error to its ABI status code.
pub fn status_of(error: &PlanError) -> i32 {
    match error {
        PlanError::InvalidRequest(_) => STATUS_INVALID_REQUEST,
        PlanError::NoSolution(_) => STATUS_NO_SOLUTION,
        PlanError::OutputAllocation { .. } => STATUS_ALLOCATION,
        PlanError::Panicked(_) => STATUS_PANIC,
        PlanError::Internal(_) => STATUS_INTERNAL,
    }
}

/// The text of `error` without the variant's prefix: the host names the kind from the status.
pub fn error_text(error: &PlanError) -> String {
    match error {
        PlanError::InvalidRequest(m)
        | PlanError::NoSolution(m)
        | PlanError::Panicked(m)
        | PlanError::Internal(m) => m.clone(),
        other => other.to_string(),
    }
}

/// Runs `body`, converting a panic into `STATUS_PANIC` with the panic text in `message`.
fn guarded(message: *mut HmMessage, body: impl FnOnce() -> i32) -> i32 {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(status) => status,
        Err(payload) => {
            if !message.is_null() {
                // SAFETY: the host passes a valid, exclusive message slot.
                unsafe { (*message).set(&panic_message(payload.as_ref())) };
            }
            STATUS_PANIC
        }
    }
}

fn write_message(message: *mut HmMessage, text: &str) {
    if !message.is_null() {
        // SAFETY: the host passes a valid, exclusive message slot.
        unsafe { (*message).set(text) };
    }
}

/// A buffer the host hands out through its callback `allocate` (samples or pieces).
struct HostBuffer<T> {
    ctx: *mut c_void,
    allocate: unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut T,
}

impl<T> HostBuffer<T> {
    fn get(&mut self, count: usize) -> Result<&mut [T], PlanError> {
        // SAFETY: the host guarantees the callback and context are valid for this call.
        let ptr = unsafe { (self.allocate)(self.ctx, count) };
        if ptr.is_null() {
            return Err(PlanError::OutputAllocation { requested: count });
        }
        if count == 0 {
            return Ok(&mut []);
        }
        // SAFETY: the host returned `count` writable elements that stay valid for this call.
        Ok(unsafe { std::slice::from_raw_parts_mut(ptr, count) })
    }
}

impl SampleBuffer for HostBuffer<Sample> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], PlanError> {
        self.get(count)
    }
}

impl PieceBuffer for HostBuffer<Piece> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Piece], PlanError> {
        self.get(count)
    }
}

/// Writes a rejected parameter's message, and its key where the host gave a slot for it.
fn write_param_error(message: *mut HmMessage, key_slot: *mut HmMessage, error: &ParamError) {
    write_message(message, &error.message);
    if let Some(key) = &error.key {
        write_message(key_slot, key);
    }
}

/// The `error_key` slot of a host struct whose `struct_size` is `size`, or null when the host
/// is older than the field (`field_offset`) or passed none.
///
/// # Safety
/// `base` points to a host struct of at least `size` bytes.
unsafe fn key_slot(base: *const u8, size: usize, field_offset: usize) -> *mut HmMessage {
    if size < field_offset + size_of::<*mut HmMessage>() {
        return std::ptr::null_mut();
    }
    // SAFETY: the field lies within the `size` bytes the host passed.
    unsafe { base.add(field_offset).cast::<*mut HmMessage>().read_unaligned() }
}

unsafe extern "C" fn create<P: PlannerPlugin>(
    args: *const HmCreateArgs,
    instance: *mut *mut c_void,
    error: *mut HmMessage,
) -> i32 {
    guarded(error, || {
        if args.is_null() || instance.is_null() {
            write_message(error, "create called with a null pointer");
            return STATUS_INTERNAL;
        }
        // SAFETY: non-null; every host struct starts with its size.
        let size = unsafe { args.cast::<usize>().read_unaligned() };
        if size < CREATE_ARGS_V1_SIZE {
            write_message(error, "create arguments are smaller than this ABI version requires");
            return STATUS_ABI;
        }
        // SAFETY: the first `CREATE_ARGS_V1_SIZE` bytes are there; the fields read below lie in them.
        let (params, base_dir) = unsafe { ((*args).params_toml, (*args).base_dir) };
        // SAFETY: `size` bytes are there (the host's word).
        let key_slot = unsafe { key_slot(args.cast(), size, std::mem::offset_of!(HmCreateArgs, error_key)) };
        // SAFETY: the host passes strings valid for the call.
        let (params, base_dir) = match unsafe { (params.as_str(), base_dir.as_str()) } {
            (Ok(p), Ok(b)) => (p, b),
            _ => {
                write_message(error, "parameters or base directory are not valid UTF-8");
                return STATUS_INVALID_CONFIG;
            }
        };
        match P::from_config(params, Path::new(base_dir)) {
            Ok(planner) => {
                // SAFETY: `instance` is non-null and writable.
                unsafe { *instance = Box::into_raw(Box::new(planner)).cast() };
                STATUS_OK
            }
            Err(param_error) => {
                write_param_error(error, key_slot, &param_error);
                STATUS_INVALID_CONFIG
            }
        }
    })
}

unsafe extern "C" fn destroy<P: PlannerPlugin>(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    // A panicking destructor must not unwind into the host; the instance is lost either way.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `instance` came from `create::<P>` and is destroyed once.
        drop(unsafe { Box::from_raw(instance.cast::<P>()) });
    }));
}

unsafe extern "C" fn describe<P: PlannerPlugin>(instance: *mut c_void, info: *mut HmPlannerInfo) -> i32 {
    if instance.is_null() || info.is_null() {
        return STATUS_INTERNAL;
    }
    // SAFETY: non-null and exclusive for the call.
    let info = unsafe { &mut *info };
    let message: *mut HmMessage = &mut info.description;
    guarded(message, || {
        // SAFETY: `instance` came from `create::<P>`.
        let planner = unsafe { &*instance.cast::<P>() };
        let described = planner.describe();
        info.capabilities =
            described.capabilities.to_bits() | if planner.offers_pieces() { CAPABILITY_PIECES } else { 0 };
        info.description.set(&described.description);
        STATUS_OK
    })
}

unsafe extern "C" fn can_service<P: PlannerPlugin>(
    instance: *mut c_void,
    request: *const HmPlanRequest,
    error: *mut HmMessage,
) -> i32 {
    guarded(error, || {
        if instance.is_null() || request.is_null() {
            write_message(error, "can_service called with a null pointer");
            return STATUS_INTERNAL;
        }
        // SAFETY: `instance` came from `create::<P>`; `request` is valid for the call.
        let (planner, request) = unsafe { (&*instance.cast::<P>(), &*request) };
        // SAFETY: the host built the request with valid pointers.
        let request = match unsafe { decode_request(request) } {
            Ok(r) => r,
            Err(e) => {
                write_message(error, &e);
                return STATUS_INVALID_REQUEST;
            }
        };
        match planner.can_service(&request) {
            Ok(()) => STATUS_OK,
            Err(e) => {
                write_message(error, &error_text(&e));
                status_of(&e)
            }
        }
    })
}

unsafe extern "C" fn plan<P: PlannerPlugin>(
    instance: *mut c_void,
    request: *const HmPlanRequest,
    output: *mut HmPlanOutput,
) -> i32 {
    // SAFETY: forwarded from the host; `plan` needs only the v1 fields of `output`.
    unsafe {
        planned::<P>(instance, request, output, PLAN_OUTPUT_V1_SIZE, |planner, request, output| {
            // SAFETY: within the v1 fields.
            let (ctx, allocate) = ((*output).ctx, (*output).allocate_samples);
            planner.plan(request, &mut HostBuffer { ctx, allocate })
        })
    }
}

unsafe extern "C" fn plan_pieces<P: PlannerPlugin>(
    instance: *mut c_void,
    request: *const HmPlanRequest,
    output: *mut HmPlanOutput,
) -> i32 {
    // SAFETY: forwarded from the host, which must pass the whole struct with `allocate_pieces`.
    unsafe {
        planned::<P>(instance, request, output, size_of::<HmPlanOutput>(), |planner, request, output| {
            // SAFETY: `planned` checked that `struct_size` covers `allocate_pieces`.
            let (ctx, allocate) = ((*output).ctx, (*output).allocate_pieces);
            let Some(allocate) = allocate else {
                return Err(PlanError::Internal(
                    "plan_pieces called without an allocate_pieces callback".into(),
                ));
            };
            planner.plan_pieces(request, &mut HostBuffer { ctx, allocate })
        })
    }
}

/// The body of `plan` and `plan_pieces`: checks the pointers and `output`'s size (at least
/// `min_size`), decodes the request, runs `body`, and writes the report or the error into
/// `output`. `output` is only touched through its fields, which lie within the size the
/// host states, never as a whole struct (an older host's is shorter).
///
/// # Safety
/// The host's side of the ABI contract: `instance` from `create::<P>`, `request` and
/// `output` valid for the call.
unsafe fn planned<P: PlannerPlugin>(
    instance: *mut c_void,
    request: *const HmPlanRequest,
    output: *mut HmPlanOutput,
    min_size: usize,
    body: impl FnOnce(&mut P, &crate::PlanRequest, *mut HmPlanOutput) -> Result<crate::PlanReport, PlanError>,
) -> i32 {
    if output.is_null() {
        return STATUS_INTERNAL;
    }
    // SAFETY: non-null; every host struct starts with its size.
    if unsafe { (*output).struct_size } < min_size {
        return STATUS_ABI;
    }
    // SAFETY: the message lies within the v1 fields.
    let message: *mut HmMessage = unsafe { &raw mut (*output).message };
    guarded(message, || {
        // SAFETY (every access to `output` below): v1 fields, exclusive for the call.
        let set = |text: &str| unsafe { (*message).set(text) };
        if instance.is_null() || request.is_null() {
            set("plan called with a null pointer");
            return STATUS_INTERNAL;
        }
        // SAFETY: `instance` came from `create::<P>`; `request` is valid for the call.
        let (planner, request) = unsafe { (&mut *instance.cast::<P>(), &*request) };
        // SAFETY: the host built the request with valid pointers.
        let request = match unsafe { decode_request(request) } {
            Ok(r) => r,
            Err(e) => {
                set(&e);
                return STATUS_INVALID_REQUEST;
            }
        };
        match body(planner, &request, output) {
            Ok(report) => unsafe {
                (*output).dof_count = request.dof_count as u32;
                (*output).stage = report.stage as u32;
                (*output).candidates_evaluated = report.candidates_evaluated;
                let count = report.via_points.len();
                let via = ((*output).allocate_via_points)((*output).ctx, count);
                if via.is_null() && count > 0 {
                    set("host could not allocate the via-point buffer");
                    return STATUS_ALLOCATION;
                }
                if count > 0 {
                    // The host returned `count` writable via points.
                    std::slice::from_raw_parts_mut(via, count).copy_from_slice(&report.via_points);
                }
                STATUS_OK
            },
            Err(e) => {
                set(&error_text(&e));
                status_of(&e)
            }
        }
    })
}

struct Table<P>(std::marker::PhantomData<P>);

impl<P: PlannerPlugin> Table<P> {
    const VTABLE: HmPlannerVTable = HmPlannerVTable {
        struct_size: size_of::<HmPlannerVTable>(),
        abi_version: PLANNER_ABI_VERSION,
        name: HmStr::from_static(P::NAME),
        version: HmStr::from_static(P::VERSION),
        create: create::<P>,
        destroy: destroy::<P>,
        describe: describe::<P>,
        can_service: can_service::<P>,
        plan: plan::<P>,
        plan_pieces: Some(plan_pieces::<P>),
    };
}

/// The static function table for `P`; what the exported entry symbol returns.
pub fn vtable<P: PlannerPlugin>() -> &'static HmPlannerVTable {
    &Table::<P>::VTABLE
}

/// Exports a [`PlannerPlugin`] from a `cdylib`: defines the versioned entry symbol
/// `humotion_planner_v1` and the unversioned `humotion_plugin_abi_version`.
///
/// ```ignore
/// humotion_sdk::export_planner!(MyPlanner);
/// ```
#[macro_export]
macro_rules! export_planner {
    ($planner:ty) => {
        const _: () = assert!(
            $crate::naming::name_problem(<$planner as $crate::PlannerPlugin>::NAME).is_none(),
            "PlannerPlugin::NAME is not a valid plugin name: lowercase ASCII letters, digits and `_`, starting with a letter, at most 64 bytes (humotion_sdk::naming)"
        );
        /// Entry point of this planner plugin (humotion planner ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn humotion_planner_v1() -> *const $crate::abi::HmPlannerVTable {
            $crate::export::vtable::<$planner>()
        }

        /// The planner ABI version this plugin was built with.
        #[unsafe(no_mangle)]
        pub extern "C" fn humotion_plugin_abi_version() -> u32 {
            $crate::abi::PLANNER_ABI_VERSION
        }
    };
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{PlanReport, PlanRequest, Planner, PlannerInfo};

    /// Rejects every parameter, naming the key `depth`.
    struct Picky;

    impl Planner for Picky {
        fn describe(&self) -> PlannerInfo {
            PlannerInfo::default()
        }
        fn plan(&mut self, _: &PlanRequest, _: &mut dyn SampleBuffer) -> Result<PlanReport, PlanError> {
            Ok(PlanReport::default())
        }
    }

    impl PlannerPlugin for Picky {
        const NAME: &'static str = "picky";
        const VERSION: &'static str = "0";
        fn from_config(_: &str, _: &Path) -> Result<Self, ParamError> {
            Err(ParamError::at("depth", "too deep"))
        }
    }

    fn create_with(struct_size: usize, key: &mut HmMessage) -> (i32, HmMessage) {
        let mut message = HmMessage::default();
        let args = HmCreateArgs {
            struct_size,
            params_toml: HmStr::new(""),
            base_dir: HmStr::new("."),
            error_key: key,
        };
        let mut instance = std::ptr::null_mut();
        // SAFETY: valid arguments for the call.
        let status = unsafe { create::<Picky>(&args, &mut instance, &mut message) };
        (status, message)
    }

    #[test]
    fn the_key_goes_into_the_hosts_slot() {
        let mut key = HmMessage::default();
        let (status, message) = create_with(size_of::<HmCreateArgs>(), &mut key);
        assert_eq!(status, STATUS_INVALID_CONFIG);
        assert_eq!((message.text(), key.text()), ("too deep".to_owned(), "depth".to_owned()));
    }

    #[test]
    fn a_host_older_than_the_key_slot_gets_the_message_alone() {
        // The field is there in memory but the host's size says it is not: leave it alone.
        let mut key = HmMessage::default();
        key.set("untouched");
        let (status, message) = create_with(CREATE_ARGS_V1_SIZE, &mut key);
        assert_eq!(status, STATUS_INVALID_CONFIG);
        assert_eq!((message.text(), key.text()), ("too deep".to_owned(), "untouched".to_owned()));
        let (status, _) = create_with(CREATE_ARGS_V1_SIZE - 1, &mut key);
        assert_eq!(status, STATUS_ABI);
    }
}
