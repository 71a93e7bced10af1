//! The versioned C ABI between the host and its plugins: planners, and (below) controllers.
//!
//! *API boundary.* Only the `#[repr(C)]` types of this module cross a dynamic-library
//! boundary; no Rust type with an unstable layout (trait objects, `Vec`, `String`) does.
//!
//! # Layout rules
//! - A plugin exports `humotion_planner_v{N}` returning a `*const HmPlannerVTable`, where `N`
//!   is [`PLANNER_ABI_VERSION`], and `humotion_plugin_abi_version` returning `N`. The host
//!   looks the versioned symbol up; when it is missing but the unversioned one exists, the
//!   host reports an ABI version mismatch instead of a missing entry point.
//! - Every table and struct starts with `struct_size`. Fields are only ever appended; a reader
//!   accepts any `struct_size` at least as large as the version it was built for.
//! - Strings cross as pointer + length ([`HmStr`]), never NUL-terminated, UTF-8.
//! - Output memory is owned by the host: the plugin asks for sample and via-point buffers
//!   through callbacks in [`HmPlanOutput`], and writes messages into fixed inline arrays.
//! - Every entry point catches panics and returns [`STATUS_PANIC`]; none unwinds.

use std::ffi::c_void;

use crate::types::{BoundaryState, Obstacle, PlanRequest, Sample, ViaPoint};

/// Version of this ABI. Bumped on any incompatible change; appending fields does not bump it.
pub const PLANNER_ABI_VERSION: u32 = 1;
/// Name of the versioned entry symbol, NUL-terminated for `dlsym`.
pub const PLANNER_ENTRY_SYMBOL: &[u8] = b"humotion_planner_v1\0";
/// Name of the version-agnostic symbol returning the plugin's ABI version.
pub const ABI_VERSION_SYMBOL: &[u8] = b"humotion_plugin_abi_version\0";

/// Success.
pub const STATUS_OK: i32 = 0;
/// Valid request, but no acceptable trajectory found.
pub const STATUS_NO_SOLUTION: i32 = 1;
/// The request was rejected.
pub const STATUS_INVALID_REQUEST: i32 = 2;
/// The plugin's parameters were rejected.
pub const STATUS_INVALID_CONFIG: i32 = 3;
/// A host buffer could not be obtained.
pub const STATUS_ALLOCATION: i32 = 4;
/// The plugin panicked (caught at the boundary).
pub const STATUS_PANIC: i32 = 5;
/// Any other failure.
pub const STATUS_INTERNAL: i32 = 6;
/// A struct passed in was smaller than this ABI version requires.
pub const STATUS_ABI: i32 = 7;

/// Capacity of [`HmMessage`] in bytes.
pub const MESSAGE_CAPACITY: usize = 2048;

/// A borrowed UTF-8 string.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmStr {
    /// First byte (may be dangling when `len == 0`).
    pub ptr: *const u8,
    /// Length in bytes.
    pub len: usize,
}

impl HmStr {
    /// Borrows a `&'static str`; usable in constants.
    pub const fn from_static(s: &'static str) -> Self {
        Self { ptr: s.as_ptr(), len: s.len() }
    }

    /// Borrows any string for the duration of a call.
    pub fn new(s: &str) -> Self {
        Self { ptr: s.as_ptr(), len: s.len() }
    }

    /// Reads the string back.
    ///
    /// # Safety
    /// `ptr` must point to `len` readable bytes that outlive `'a`.
    pub unsafe fn as_str<'a>(&self) -> Result<&'a str, std::str::Utf8Error> {
        if self.len == 0 {
            return Ok("");
        }
        // SAFETY: guaranteed by the caller.
        let bytes = unsafe { std::slice::from_raw_parts(self.ptr, self.len) };
        std::str::from_utf8(bytes)
    }
}

/// A fixed-capacity, inline UTF-8 message written by the plugin (error texts).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmMessage {
    /// Bytes used.
    pub len: usize,
    /// Storage; only `bytes[..len]` is meaningful.
    pub bytes: [u8; MESSAGE_CAPACITY],
}

impl Default for HmMessage {
    fn default() -> Self {
        Self { len: 0, bytes: [0; MESSAGE_CAPACITY] }
    }
}

impl HmMessage {
    /// Stores `text`, truncated at a character boundary to fit.
    pub fn set(&mut self, text: &str) {
        let mut end = text.len().min(MESSAGE_CAPACITY);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        self.len = end;
    }

    /// Reads the message; invalid UTF-8 (a misbehaving plugin) is replaced, never trusted.
    pub fn text(&self) -> String {
        let len = self.len.min(MESSAGE_CAPACITY);
        String::from_utf8_lossy(&self.bytes[..len]).into_owned()
    }
}

/// Obstacle shape codes of [`HmObstacle::kind`].
pub mod obstacle_kind {
    /// [`crate::Obstacle::Sphere`]: `center`, `radius`.
    pub const SPHERE: u32 = 1;
    /// [`crate::Obstacle::Box`]: `center`, `half_extents`, `rotation_rpy`.
    pub const BOX: u32 = 2;
    /// [`crate::Obstacle::Capsule`]: `a`, `b`, `radius`.
    pub const CAPSULE: u32 = 3;
    /// [`crate::Obstacle::ConvexHull`]: `points`, `point_count`.
    pub const CONVEX_HULL: u32 = 4;
}

/// One obstacle as plain data; which fields matter depends on `kind`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmObstacle {
    /// One of [`obstacle_kind`].
    pub kind: u32,
    /// Centre (sphere, box).
    pub center: [f64; 3],
    /// Half extents (box).
    pub half_extents: [f64; 3],
    /// Roll, pitch, yaw (box).
    pub rotation_rpy: [f64; 3],
    /// Axis start (capsule).
    pub a: [f64; 3],
    /// Axis end (capsule).
    pub b: [f64; 3],
    /// Radius (sphere, capsule).
    pub radius: f64,
    /// Hull points (convex hull).
    pub points: *const [f64; 3],
    /// Number of hull points.
    pub point_count: usize,
}

/// A planning request as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmPlanRequest {
    /// `size_of::<HmPlanRequest>()` as built by the sender.
    pub struct_size: usize,
    /// 3 or 6.
    pub dof_count: u32,
    /// State at t = 0.
    pub start: BoundaryState,
    /// State at t = duration.
    pub goal: BoundaryState,
    /// Seconds.
    pub duration: f64,
    /// Hertz.
    pub rate_hz: f64,
    /// Forced via points.
    pub via_points: *const ViaPoint,
    /// Number of forced via points.
    pub via_point_count: usize,
    /// Obstacles.
    pub obstacles: *const HmObstacle,
    /// Number of obstacles.
    pub obstacle_count: usize,
}

/// Host callback returning a buffer of `count` elements, or null on failure. The buffer
/// stays valid until the plan call returns or the same callback is called again.
pub type HmAllocateSamples = unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut Sample;
/// Host callback returning a buffer of `count` via points, or null on failure.
pub type HmAllocateViaPoints = unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut ViaPoint;

/// Output of a plan call: host-owned buffers (through callbacks) and result fields.
#[repr(C)]
#[derive(Debug)]
pub struct HmPlanOutput {
    /// `size_of::<HmPlanOutput>()` as built by the host.
    pub struct_size: usize,
    /// Opaque host context passed to the callbacks.
    pub ctx: *mut c_void,
    /// Sample buffer callback.
    pub allocate_samples: HmAllocateSamples,
    /// Via-point buffer callback.
    pub allocate_via_points: HmAllocateViaPoints,
    /// Out: number of meaningful DoFs per sample.
    pub dof_count: u32,
    /// Out: [`crate::PlanStage`] as `u32`.
    pub stage: u32,
    /// Out: candidate trajectories evaluated.
    pub candidates_evaluated: u64,
    /// Out: error text when the status is not [`STATUS_OK`].
    pub message: HmMessage,
}

/// A planner's self-description as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmPlannerInfo {
    /// `size_of::<HmPlannerInfo>()` as built by the host.
    pub struct_size: usize,
    /// [`crate::Capabilities`] bit flags.
    pub capabilities: u64,
    /// One human-readable line.
    pub description: HmMessage,
}

/// Arguments of [`HmPlannerVTable::create`].
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmCreateArgs {
    /// `size_of::<HmCreateArgs>()` as built by the host.
    pub struct_size: usize,
    /// The `[planner.params]` table as TOML text.
    pub params_toml: HmStr,
    /// Directory against which relative paths in the parameters are resolved.
    pub base_dir: HmStr,
    /// Appended in 0.1 (read only when `struct_size` covers it; may be null): where `create`
    /// writes the key path of a rejected parameter (`samples`, `workspace.min`) next to the
    /// message, so the host can name the line. Left empty when the error is not about one key.
    pub error_key: *mut HmMessage,
}

/// Bytes of [`HmCreateArgs`] before `error_key` was appended: what older hosts send.
pub const CREATE_ARGS_V1_SIZE: usize = std::mem::offset_of!(HmCreateArgs, error_key);

/// The table a planner plugin exports. Function pointers take an opaque instance handle.
#[repr(C)]
#[derive(Debug)]
pub struct HmPlannerVTable {
    /// `size_of::<HmPlannerVTable>()` as built by the plugin.
    pub struct_size: usize,
    /// [`PLANNER_ABI_VERSION`] the plugin was built with.
    pub abi_version: u32,
    /// Plugin name (static).
    pub name: HmStr,
    /// Plugin version (static).
    pub version: HmStr,
    /// Builds an instance from its parameters; on failure writes `error` and returns non-zero.
    pub create: unsafe extern "C" fn(
        args: *const HmCreateArgs,
        instance: *mut *mut c_void,
        error: *mut HmMessage,
    ) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// Fills `info`.
    pub describe: unsafe extern "C" fn(instance: *mut c_void, info: *mut HmPlannerInfo) -> i32,
    /// Checks a request without planning.
    pub can_service: unsafe extern "C" fn(
        instance: *mut c_void,
        request: *const HmPlanRequest,
        error: *mut HmMessage,
    ) -> i32,
    /// Plans a request.
    pub plan: unsafe extern "C" fn(
        instance: *mut c_void,
        request: *const HmPlanRequest,
        output: *mut HmPlanOutput,
    ) -> i32,
}

// SAFETY: the table only holds pointers to static strings and functions.
unsafe impl Sync for HmPlannerVTable {}

/// Signature of the exported entry symbol.
pub type HmPlannerEntry = unsafe extern "C" fn() -> *const HmPlannerVTable;
/// Signature of the exported ABI version symbol.
pub type HmAbiVersionFn = unsafe extern "C" fn() -> u32;

/// A request encoded for the ABI, borrowing the [`PlanRequest`] it came from.
#[derive(Debug)]
pub struct EncodedRequest<'a> {
    obstacles: Vec<HmObstacle>,
    request: &'a PlanRequest,
}

impl<'a> EncodedRequest<'a> {
    /// Encodes `request`; the result borrows its via points and hull points.
    pub fn new(request: &'a PlanRequest) -> Self {
        let obstacles = request.obstacles.iter().map(encode_obstacle).collect();
        Self { obstacles, request }
    }

    /// The plain-data request, valid while `self` lives.
    pub fn raw(&self) -> HmPlanRequest {
        let r = self.request;
        HmPlanRequest {
            struct_size: size_of::<HmPlanRequest>(),
            dof_count: r.dof_count as u32,
            start: r.start,
            goal: r.goal,
            duration: r.duration,
            rate_hz: r.rate_hz,
            via_points: r.via_points.as_ptr(),
            via_point_count: r.via_points.len(),
            obstacles: self.obstacles.as_ptr(),
            obstacle_count: self.obstacles.len(),
        }
    }
}

fn encode_obstacle(obstacle: &Obstacle) -> HmObstacle {
    let mut raw = HmObstacle {
        kind: 0,
        center: [0.0; 3],
        half_extents: [0.0; 3],
        rotation_rpy: [0.0; 3],
        a: [0.0; 3],
        b: [0.0; 3],
        radius: 0.0,
        points: std::ptr::null(),
        point_count: 0,
    };
    match obstacle {
        Obstacle::Sphere { center, radius } => {
            raw.kind = obstacle_kind::SPHERE;
            raw.center = *center;
            raw.radius = *radius;
        }
        Obstacle::Box { center, half_extents, rotation_rpy } => {
            raw.kind = obstacle_kind::BOX;
            raw.center = *center;
            raw.half_extents = *half_extents;
            raw.rotation_rpy = *rotation_rpy;
        }
        Obstacle::Capsule { a, b, radius } => {
            raw.kind = obstacle_kind::CAPSULE;
            raw.a = *a;
            raw.b = *b;
            raw.radius = *radius;
        }
        Obstacle::ConvexHull { points } => {
            raw.kind = obstacle_kind::CONVEX_HULL;
            raw.points = points.as_ptr();
            raw.point_count = points.len();
        }
    }
    raw
}

/// Slice from a raw pointer + count, treating a null or zero-length pair as empty.
///
/// # Safety
/// When `count > 0`, `ptr` must point to `count` valid elements that outlive `'a`.
unsafe fn slice_or_empty<'a, T>(ptr: *const T, count: usize) -> Result<&'a [T], String> {
    if count == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("null pointer for {count} elements"));
    }
    // SAFETY: guaranteed by the caller.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count) })
}

/// Decodes a plain-data request into an owned [`PlanRequest`] (plugin side).
///
/// # Safety
/// `raw` must have been built by [`EncodedRequest::raw`] (or an equivalent C caller) and its
/// pointers must be valid for the duration of the call.
pub unsafe fn decode_request(raw: &HmPlanRequest) -> Result<PlanRequest, String> {
    if raw.struct_size < size_of::<HmPlanRequest>() {
        return Err(format!(
            "request struct of {} bytes is smaller than the {} bytes of ABI v{PLANNER_ABI_VERSION}",
            raw.struct_size,
            size_of::<HmPlanRequest>()
        ));
    }
    // SAFETY: guaranteed by the caller.
    let via_points = unsafe { slice_or_empty(raw.via_points, raw.via_point_count) }?.to_vec();
    // SAFETY: guaranteed by the caller.
    let obstacles = unsafe { decode_obstacles(raw.obstacles, raw.obstacle_count) }?;
    Ok(PlanRequest {
        dof_count: raw.dof_count as usize,
        start: raw.start,
        goal: raw.goal,
        duration: raw.duration,
        rate_hz: raw.rate_hz,
        via_points,
        obstacles,
    })
}

/// Decodes plain-data obstacles into owned [`Obstacle`]s.
///
/// # Safety
/// When `count > 0`, `ptr` must point to `count` valid obstacles whose hull pointers are valid.
pub unsafe fn decode_obstacles(ptr: *const HmObstacle, count: usize) -> Result<Vec<Obstacle>, String> {
    // SAFETY: guaranteed by the caller.
    let raw_obstacles = unsafe { slice_or_empty(ptr, count) }?;
    let mut obstacles = Vec::with_capacity(raw_obstacles.len());
    for (i, o) in raw_obstacles.iter().enumerate() {
        obstacles.push(match o.kind {
            obstacle_kind::SPHERE => Obstacle::Sphere { center: o.center, radius: o.radius },
            obstacle_kind::BOX => {
                Obstacle::Box { center: o.center, half_extents: o.half_extents, rotation_rpy: o.rotation_rpy }
            }
            obstacle_kind::CAPSULE => Obstacle::Capsule { a: o.a, b: o.b, radius: o.radius },
            obstacle_kind::CONVEX_HULL => Obstacle::ConvexHull {
                // SAFETY: guaranteed by the caller.
                points: unsafe { slice_or_empty(o.points, o.point_count) }?.to_vec(),
            },
            other => return Err(format!("obstacles[{i}] has unknown shape code {other}")),
        });
    }
    Ok(obstacles)
}

/// Encodes obstacles for the ABI; the result borrows hull points from `obstacles`.
pub fn encode_obstacles(obstacles: &[Obstacle]) -> Vec<HmObstacle> {
    obstacles.iter().map(encode_obstacle).collect()
}

// ---------------------------------------------------------------------------------------
// Controller plugins. Same layout rules as planners: versioned entry symbol, `struct_size`
// first, strings as pointer + length, host-owned output buffers, panics caught.

/// Version of the controller ABI.
pub const CONTROLLER_ABI_VERSION: u32 = 1;
/// Name of the versioned controller entry symbol, NUL-terminated.
pub const CONTROLLER_ENTRY_SYMBOL: &[u8] = b"humotion_controller_v1\0";
/// Name of the version-agnostic symbol returning the controller ABI version.
pub const CONTROLLER_ABI_VERSION_SYMBOL: &[u8] = b"humotion_controller_abi_version\0";

/// Arguments of [`HmControllerVTable::configure`].
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmControllerSetup {
    /// `size_of::<HmControllerSetup>()` as built by the host.
    pub struct_size: usize,
    /// The `[controller.params]` table as TOML text.
    pub params_toml: HmStr,
    /// Directory for relative paths in the parameters.
    pub base_dir: HmStr,
    /// Robot model, URDF text.
    pub urdf: HmStr,
    /// Base link name.
    pub base_link: HmStr,
    /// Tip link name.
    pub tip_link: HmStr,
    /// Rest posture, one value per joint.
    pub rest_posture: *const f64,
    /// Entries of `rest_posture`.
    pub rest_posture_count: usize,
    /// Obstacles in the base frame.
    pub obstacles: *const HmObstacle,
    /// Number of obstacles.
    pub obstacle_count: usize,
    /// Appended in 0.1 (read only when `struct_size` covers it; may be null): where
    /// `configure` writes the key path of a rejected parameter, as [`HmCreateArgs::error_key`].
    pub error_key: *mut HmMessage,
}

/// Bytes of [`HmControllerSetup`] before `error_key` was appended: what older hosts send.
pub const CONTROLLER_SETUP_V1_SIZE: usize = std::mem::offset_of!(HmControllerSetup, error_key);

/// Joint state as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmJointState {
    /// Number of joints in both arrays.
    pub dof_count: usize,
    /// Positions.
    pub position: *const f64,
    /// Velocities.
    pub velocity: *const f64,
}

/// One control period's input as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmControlInput {
    /// `size_of::<HmControlInput>()` as built by the host.
    pub struct_size: usize,
    /// Seconds since activation.
    pub time: f64,
    /// Control period (s).
    pub period: f64,
    /// Measured state.
    pub state: HmJointState,
    /// Reference hand state.
    pub reference: Sample,
    /// Meaningful DoFs of `reference` (3 or 6).
    pub reference_dofs: u32,
}

/// A controller's self-description as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmControllerInfo {
    /// `size_of::<HmControllerInfo>()` as built by the host.
    pub struct_size: usize,
    /// One human-readable line.
    pub description: HmMessage,
}

/// The table a controller plugin exports.
#[repr(C)]
#[derive(Debug)]
pub struct HmControllerVTable {
    /// `size_of::<HmControllerVTable>()` as built by the plugin.
    pub struct_size: usize,
    /// [`CONTROLLER_ABI_VERSION`] the plugin was built with.
    pub abi_version: u32,
    /// Plugin name (static).
    pub name: HmStr,
    /// Plugin version (static).
    pub version: HmStr,
    /// Builds an instance; on failure writes `error` and returns non-zero.
    pub configure: unsafe extern "C" fn(
        setup: *const HmControllerSetup,
        instance: *mut *mut c_void,
        error: *mut HmMessage,
    ) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// Fills `info`.
    pub describe: unsafe extern "C" fn(instance: *mut c_void, info: *mut HmControllerInfo) -> i32,
    /// Starts control from a state.
    pub activate:
        unsafe extern "C" fn(instance: *mut c_void, state: *const HmJointState, error: *mut HmMessage) -> i32,
    /// One control period: writes `torque_count` torques.
    pub update: unsafe extern "C" fn(
        instance: *mut c_void,
        input: *const HmControlInput,
        torques: *mut f64,
        torque_count: usize,
        error: *mut HmMessage,
    ) -> i32,
    /// Stops control.
    pub deactivate: unsafe extern "C" fn(instance: *mut c_void),
}

// SAFETY: the table only holds pointers to static strings and functions.
unsafe impl Sync for HmControllerVTable {}

/// Signature of the exported controller entry symbol.
pub type HmControllerEntry = unsafe extern "C" fn() -> *const HmControllerVTable;
