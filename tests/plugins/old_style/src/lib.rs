//! A planner plugin as one built before `HmCreateArgs` grew its `error_key` slot: it knows
//! the three original fields only and reports a rejected parameter by message alone. The
//! host must still point at the parameter table's line and exit 2. It plans a straight line
//! at constant speed when its parameters are accepted (`speed_scale` is its one key). Its
//! function table is the first release's too, without `plan_pieces`: the host must read it
//! as a planner that returns samples only.

use std::ffi::c_void;

use humotion_sdk::abi::{
    HmMessage, HmPlanOutput, HmPlanRequest, HmPlannerInfo, HmPlannerVTable, HmStr, PLANNER_ABI_VERSION,
    STATUS_ABI, STATUS_INTERNAL, STATUS_INVALID_CONFIG, STATUS_OK,
};

/// `HmCreateArgs` as ABI v1 first shipped it.
#[repr(C)]
struct CreateArgsV1 {
    struct_size: usize,
    params_toml: HmStr,
    base_dir: HmStr,
}

fn set(message: *mut HmMessage, text: &str) {
    if !message.is_null() {
        // SAFETY: the host passes a valid, exclusive message slot.
        unsafe { (*message).set(text) };
    }
}

unsafe extern "C" fn create(
    args: *const HmCreateArgsOpaque,
    instance: *mut *mut c_void,
    error: *mut HmMessage,
) -> i32 {
    let args = args.cast::<CreateArgsV1>();
    // SAFETY: the host passes at least the v1 fields.
    let args = unsafe { &*args };
    if args.struct_size < size_of::<CreateArgsV1>() {
        return STATUS_ABI;
    }
    // SAFETY: valid for the call.
    let Ok(params) = (unsafe { args.params_toml.as_str() }) else { return STATUS_INVALID_CONFIG };
    for line in params.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')) {
        let key = line.split('=').next().unwrap_or("").trim();
        if key != "speed_scale" {
            set(error, &format!("unknown field `{key}`, expected `speed_scale`"));
            return STATUS_INVALID_CONFIG;
        }
    }
    // Any non-null handle will do: this planner has no state.
    // SAFETY: the host passes a writable slot.
    unsafe { *instance = std::ptr::NonNull::<u8>::dangling().as_ptr().cast() };
    STATUS_OK
}

/// Stands for the SDK's `HmCreateArgs`, whose newer layout this plugin does not know.
type HmCreateArgsOpaque = humotion_sdk::abi::HmCreateArgs;

unsafe extern "C" fn destroy(_instance: *mut c_void) {}

unsafe extern "C" fn describe(_instance: *mut c_void, info: *mut HmPlannerInfo) -> i32 {
    // SAFETY: a valid info slot.
    let info = unsafe { &mut *info };
    info.capabilities = 0;
    info.description.set("straight line, built against the first ABI v1 layout");
    STATUS_OK
}

unsafe extern "C" fn can_service(
    _instance: *mut c_void,
    _request: *const HmPlanRequest,
    _error: *mut HmMessage,
) -> i32 {
    STATUS_OK
}

unsafe extern "C" fn plan(
    _instance: *mut c_void,
    request: *const HmPlanRequest,
    output: *mut HmPlanOutput,
) -> i32 {
    // SAFETY: valid for the call.
    let (request, output) = unsafe { (&*request, &mut *output) };
    let steps = (request.duration * request.rate_hz).ceil().max(1.0) as usize;
    let count = steps + 1;
    // SAFETY: host callback and context.
    let samples = unsafe { (output.allocate_samples)(output.ctx, count) };
    if samples.is_null() {
        return STATUS_INTERNAL;
    }
    // SAFETY: the host returned `count` writable samples.
    let samples = unsafe { std::slice::from_raw_parts_mut(samples, count) };
    let dofs = request.dof_count as usize;
    for (i, s) in samples.iter_mut().enumerate() {
        s.t = if i == steps { request.duration } else { i as f64 / request.rate_hz };
        let u = s.t / request.duration;
        for d in 0..dofs {
            let (a, b) = (request.start.position[d], request.goal.position[d]);
            s.position[d] = a + u * (b - a);
            s.velocity[d] = (b - a) / request.duration;
            s.acceleration[d] = 0.0;
        }
    }
    output.dof_count = request.dof_count;
    output.stage = 0;
    output.candidates_evaluated = 1;
    STATUS_OK
}

/// `HmPlannerVTable` as ABI v1 first shipped it.
#[repr(C)]
struct PlannerVTableV1 {
    struct_size: usize,
    abi_version: u32,
    name: HmStr,
    version: HmStr,
    create: unsafe extern "C" fn(*const HmCreateArgsOpaque, *mut *mut c_void, *mut HmMessage) -> i32,
    destroy: unsafe extern "C" fn(*mut c_void),
    describe: unsafe extern "C" fn(*mut c_void, *mut HmPlannerInfo) -> i32,
    can_service: unsafe extern "C" fn(*mut c_void, *const HmPlanRequest, *mut HmMessage) -> i32,
    plan: unsafe extern "C" fn(*mut c_void, *const HmPlanRequest, *mut HmPlanOutput) -> i32,
}

// SAFETY: the table only holds pointers to static strings and functions.
unsafe impl Sync for PlannerVTableV1 {}

const _: () = assert!(size_of::<PlannerVTableV1>() == humotion_sdk::abi::PLANNER_VTABLE_V1_SIZE);

static TABLE: PlannerVTableV1 = PlannerVTableV1 {
    struct_size: size_of::<PlannerVTableV1>(),
    abi_version: PLANNER_ABI_VERSION,
    name: HmStr::from_static("old_style"),
    version: HmStr::from_static("0.0.1"),
    create,
    destroy,
    describe,
    can_service,
    plan,
};

/// Entry point (planner ABI v1).
#[unsafe(no_mangle)]
pub extern "C" fn humotion_planner_v1() -> *const HmPlannerVTable {
    (&raw const TABLE).cast()
}

/// The planner ABI version.
#[unsafe(no_mangle)]
pub extern "C" fn humotion_plugin_abi_version() -> u32 {
    PLANNER_ABI_VERSION
}
