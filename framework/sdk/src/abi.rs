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

use crate::motion::{MotionKnot, ObstacleMotion, ObstacleState};
use crate::piecewise::Piece;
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
    /// Appended in 0.1 (read only when `struct_size` covers it; null for none): the arm that
    /// will execute the plan ([`PlanRequest::arm`]).
    pub arm: *const HmArm,
    /// Appended after `arm` (read only when `struct_size` covers it): `obstacle_count`
    /// motions, one per obstacle in order, or null when no obstacle moves
    /// ([`PlanRequest::obstacle_motions`]). A host sends moving obstacles only to a planner
    /// that claims [`crate::Capabilities::moving_obstacles`].
    pub obstacle_motions: *const HmObstacleMotion,
}

/// Bytes of [`HmPlanRequest`] before `arm` was appended: what older hosts send.
pub const PLAN_REQUEST_V1_SIZE: usize = std::mem::offset_of!(HmPlanRequest, arm);
/// Bytes of [`HmPlanRequest`] up to and including `arm`, before `obstacle_motions`.
pub const PLAN_REQUEST_ARM_SIZE: usize = std::mem::offset_of!(HmPlanRequest, obstacle_motions);
/// Bytes of [`HmPlanRequest`] up to and including `obstacle_motions`.
pub const PLAN_REQUEST_MOTIONS_SIZE: usize = PLAN_REQUEST_ARM_SIZE + size_of::<*const HmObstacleMotion>();

// `obstacle_motions` is the request's last field: the sizes above cover it all.
const _: () = assert!(PLAN_REQUEST_MOTIONS_SIZE == size_of::<HmPlanRequest>());

/// Motion codes of [`HmObstacleMotion::kind`].
pub mod motion_kind {
    /// [`crate::ObstacleMotion::Fixed`].
    pub const FIXED: u32 = 0;
    /// [`crate::ObstacleMotion::Velocity`]: `velocity`.
    pub const VELOCITY: u32 = 1;
    /// [`crate::ObstacleMotion::Path`]: `knots`, `knot_count`.
    pub const PATH: u32 = 2;
}

/// How one obstacle moves, as plain data; which fields matter depends on `kind`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmObstacleMotion {
    /// One of [`motion_kind`].
    pub kind: u32,
    /// m/s, for [`motion_kind::VELOCITY`].
    pub velocity: [f64; 3],
    /// The path's knots, for [`motion_kind::PATH`].
    pub knots: *const MotionKnot,
    /// Number of knots.
    pub knot_count: usize,
}

/// A link capsule of [`HmArm`] ([`crate::LinkCapsule`]).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmLinkCapsule {
    /// Name.
    pub name: HmStr,
    /// Link of one end.
    pub from: HmStr,
    /// Link of the other end.
    pub to: HmStr,
    /// Radius (m).
    pub radius: f64,
}

/// The executing arm ([`crate::ArmDescription`]).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmArm {
    /// `size_of::<HmArm>()` as built by the sender.
    pub struct_size: usize,
    /// URDF text.
    pub urdf: HmStr,
    /// Base link.
    pub base_link: HmStr,
    /// Hand link.
    pub tip_link: HmStr,
    /// Entries of `start_posture` and `rest_posture` (one per joint).
    pub joint_count: usize,
    /// Joint positions when the motion starts.
    pub start_posture: *const f64,
    /// Rest posture.
    pub rest_posture: *const f64,
    /// Link capsules.
    pub capsules: *const HmLinkCapsule,
    /// Number of capsules.
    pub capsule_count: usize,
    /// Margin every capsule keeps from every obstacle surface (m).
    pub link_clearance: f64,
}

/// Host callback returning a buffer of `count` elements, or null on failure. The buffer
/// stays valid until the plan call returns or the same callback is called again.
pub type HmAllocateSamples = unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut Sample;
/// Host callback returning a buffer of `count` via points, or null on failure.
pub type HmAllocateViaPoints = unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut ViaPoint;
/// Host callback returning a buffer of `count` cubic pieces ([`Piece`], 200 bytes each), or
/// null on failure; valid like [`HmAllocateSamples`]'s.
pub type HmAllocatePieces = unsafe extern "C" fn(ctx: *mut c_void, count: usize) -> *mut Piece;
/// [`HmPlannerVTable::plan_pieces`]: plans a request into the pieces buffer of `output`.
pub type HmPlanPieces = unsafe extern "C" fn(
    instance: *mut c_void,
    request: *const HmPlanRequest,
    output: *mut HmPlanOutput,
) -> i32;

/// Bit of [`HmPlannerInfo::capabilities`] (past [`crate::Capabilities`]' bits) set by a
/// plugin whose `plan_pieces` returns its trajectory ([`crate::Planner::offers_pieces`]).
pub const CAPABILITY_PIECES: u64 = 1 << 7;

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
    /// Appended in 0.2 (read only when `struct_size` covers it): the pieces buffer callback
    /// of [`HmPlannerVTable::plan_pieces`]; null when the host asks for samples.
    pub allocate_pieces: Option<HmAllocatePieces>,
}

/// Bytes of [`HmPlanOutput`] before `allocate_pieces` was appended: what older hosts send.
pub const PLAN_OUTPUT_V1_SIZE: usize = std::mem::offset_of!(HmPlanOutput, allocate_pieces);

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
    /// Appended in 0.2 (read only when `struct_size` covers it; may be null): plans a
    /// request as cubic pieces, asked for through `output.allocate_pieces` instead of
    /// samples ([`crate::Planner::plan_pieces`]). A host calls it only for a plugin whose
    /// `describe` sets [`CAPABILITY_PIECES`].
    pub plan_pieces: Option<HmPlanPieces>,
}

/// Bytes of [`HmPlannerVTable`] before `plan_pieces` was appended: what older plugins export.
pub const PLANNER_VTABLE_V1_SIZE: usize = std::mem::offset_of!(HmPlannerVTable, plan_pieces);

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
    motions: Vec<HmObstacleMotion>,
    capsules: Vec<HmLinkCapsule>,
    arm: Option<HmArm>,
    request: &'a PlanRequest,
}

impl<'a> EncodedRequest<'a> {
    /// Encodes `request`; the result borrows its via points, hull points and arm.
    pub fn new(request: &'a PlanRequest) -> Self {
        let obstacles = request.obstacles.iter().map(encode_obstacle).collect();
        let capsules: Vec<HmLinkCapsule> = request.arm.as_ref().map_or_else(Vec::new, |arm| {
            arm.capsules
                .iter()
                .map(|c| HmLinkCapsule {
                    name: HmStr::new(&c.name),
                    from: HmStr::new(&c.from),
                    to: HmStr::new(&c.to),
                    radius: c.radius,
                })
                .collect()
        });
        // The capsule array's heap buffer does not move when the Vec is moved into `Self`.
        let arm = request.arm.as_ref().map(|arm| HmArm {
            struct_size: size_of::<HmArm>(),
            urdf: HmStr::new(&arm.urdf),
            base_link: HmStr::new(&arm.base_link),
            tip_link: HmStr::new(&arm.tip_link),
            joint_count: arm.start_posture.len().min(arm.rest_posture.len()),
            start_posture: arm.start_posture.as_ptr(),
            rest_posture: arm.rest_posture.as_ptr(),
            capsules: capsules.as_ptr(),
            capsule_count: capsules.len(),
            link_clearance: arm.link_clearance,
        });
        // Fixed obstacles only: null, what a host without motions sends.
        let motions = if request.has_moving_obstacles() {
            request.obstacle_motions.iter().map(encode_motion).collect()
        } else {
            Vec::new()
        };
        Self { obstacles, motions, capsules, arm, request }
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
            arm: self.arm.as_ref().map_or(std::ptr::null(), |arm| {
                debug_assert_eq!(arm.capsules, self.capsules.as_ptr());
                arm as *const HmArm
            }),
            obstacle_motions: if self.motions.is_empty() { std::ptr::null() } else { self.motions.as_ptr() },
        }
    }
}

fn encode_motion(motion: &ObstacleMotion) -> HmObstacleMotion {
    let mut raw = HmObstacleMotion {
        kind: motion_kind::FIXED,
        velocity: [0.0; 3],
        knots: std::ptr::null(),
        knot_count: 0,
    };
    match motion {
        ObstacleMotion::Velocity(v) => {
            raw.kind = motion_kind::VELOCITY;
            raw.velocity = *v;
        }
        ObstacleMotion::Path(knots) => {
            raw.kind = motion_kind::PATH;
            raw.knots = knots.as_ptr();
            raw.knot_count = knots.len();
        }
        // `Fixed`, and any motion added later is encoded as its own code before it ships.
        _ => {}
    }
    raw
}

/// Decodes `count` plain-data motions (plugin side).
///
/// # Safety
/// When `count > 0` and `ptr` is not null, `ptr` must point to `count` valid motions whose
/// knot pointers are valid.
unsafe fn decode_motions(ptr: *const HmObstacleMotion, count: usize) -> Result<Vec<ObstacleMotion>, String> {
    if ptr.is_null() {
        return Ok(Vec::new());
    }
    // SAFETY: guaranteed by the caller.
    let raw = unsafe { slice_or_empty(ptr, count) }?;
    let mut motions = Vec::with_capacity(raw.len());
    for (i, m) in raw.iter().enumerate() {
        motions.push(match m.kind {
            motion_kind::FIXED => ObstacleMotion::Fixed,
            motion_kind::VELOCITY => ObstacleMotion::Velocity(m.velocity),
            motion_kind::PATH => {
                if m.knot_count > crate::limits::MOTION_KNOTS {
                    return Err(format!(
                        "obstacles[{i}] has a path of {} knots, more than {}",
                        m.knot_count,
                        crate::limits::MOTION_KNOTS
                    ));
                }
                // SAFETY: guaranteed by the caller.
                ObstacleMotion::Path(unsafe { slice_or_empty(m.knots, m.knot_count) }?.to_vec())
            }
            other => return Err(format!("obstacles[{i}] has unknown motion code {other}")),
        });
    }
    Ok(motions)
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
    if raw.struct_size < PLAN_REQUEST_V1_SIZE {
        return Err(format!(
            "request struct of {} bytes is smaller than the {PLAN_REQUEST_V1_SIZE} bytes of ABI v{PLANNER_ABI_VERSION}",
            raw.struct_size,
        ));
    }
    let arm = if raw.struct_size >= PLAN_REQUEST_ARM_SIZE && !raw.arm.is_null() {
        // SAFETY: guaranteed by the caller.
        Some(std::sync::Arc::new(unsafe { decode_arm(&*raw.arm) }?))
    } else {
        None
    };
    // SAFETY: guaranteed by the caller.
    let via_points = unsafe { slice_or_empty(raw.via_points, raw.via_point_count) }?.to_vec();
    // SAFETY: guaranteed by the caller.
    let obstacles = unsafe { decode_obstacles(raw.obstacles, raw.obstacle_count) }?;
    let obstacle_motions = if raw.struct_size >= PLAN_REQUEST_MOTIONS_SIZE {
        // SAFETY: guaranteed by the caller.
        unsafe { decode_motions(raw.obstacle_motions, raw.obstacle_count) }?
    } else {
        Vec::new()
    };
    Ok(PlanRequest {
        dof_count: raw.dof_count as usize,
        start: raw.start,
        goal: raw.goal,
        duration: raw.duration,
        rate_hz: raw.rate_hz,
        via_points,
        obstacles,
        obstacle_motions,
        arm,
    })
}

/// Decodes a plain-data arm (plugin side).
///
/// # Safety
/// The pointers of `raw` must be valid for the duration of the call.
unsafe fn decode_arm(raw: &HmArm) -> Result<crate::ArmDescription, String> {
    if raw.struct_size < size_of::<HmArm>() {
        return Err(format!(
            "arm struct of {} bytes is smaller than {}",
            raw.struct_size,
            size_of::<HmArm>()
        ));
    }
    if raw.joint_count > crate::MAX_ARM_JOINTS || raw.capsule_count > crate::MAX_ARM_CAPSULES {
        return Err(format!(
            "arm with {} joints and {} capsules: at most {} and {}",
            raw.joint_count,
            raw.capsule_count,
            crate::MAX_ARM_JOINTS,
            crate::MAX_ARM_CAPSULES
        ));
    }
    let text = |s: HmStr, field: &str| -> Result<String, String> {
        if s.len > crate::MAX_URDF_BYTES {
            return Err(format!("arm.{field}: {} bytes, more than {}", s.len, crate::MAX_URDF_BYTES));
        }
        if s.len > 0 && s.ptr.is_null() {
            return Err(format!("arm.{field}: null pointer for {} bytes", s.len));
        }
        // SAFETY: guaranteed by the caller.
        unsafe { s.as_str() }.map(str::to_owned).map_err(|e| format!("arm.{field} is not UTF-8: {e}"))
    };
    // SAFETY: guaranteed by the caller.
    let raw_capsules = unsafe { slice_or_empty(raw.capsules, raw.capsule_count) }?;
    let mut capsules = Vec::with_capacity(raw_capsules.len());
    for (i, c) in raw_capsules.iter().enumerate() {
        capsules.push(crate::LinkCapsule {
            name: text(c.name, &format!("capsules[{i}].name"))?,
            from: text(c.from, &format!("capsules[{i}].from"))?,
            to: text(c.to, &format!("capsules[{i}].to"))?,
            radius: c.radius,
        });
    }
    Ok(crate::ArmDescription {
        urdf: text(raw.urdf, "urdf")?,
        base_link: text(raw.base_link, "base_link")?,
        tip_link: text(raw.tip_link, "tip_link")?,
        // SAFETY: guaranteed by the caller.
        start_posture: unsafe { slice_or_empty(raw.start_posture, raw.joint_count) }?.to_vec(),
        // SAFETY: guaranteed by the caller.
        rest_posture: unsafe { slice_or_empty(raw.rest_posture, raw.joint_count) }?.to_vec(),
        capsules,
        link_clearance: raw.link_clearance,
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
    /// `state.dof_count` joint positions for the redundancy to follow, or null (appended;
    /// absent, as null, from hosts that send [`CONTROL_INPUT_V1_SIZE`] bytes).
    pub posture_reference: *const f64,
    /// `obstacle_state_count` states of the configured obstacles, or null while they stand
    /// where they were configured (appended; absent, as null, from hosts that send
    /// [`CONTROL_INPUT_V2_SIZE`] bytes). A host sends them only to a controller whose
    /// `describe` sets [`CONTROLLER_CAPABILITY_MOVING_OBSTACLES`].
    pub obstacle_states: *const ObstacleState,
    /// Entries of `obstacle_states`: the configured obstacle count, or 0.
    pub obstacle_state_count: usize,
}

/// Bytes of [`HmControlInput`] before `posture_reference` was appended: what older hosts send.
pub const CONTROL_INPUT_V1_SIZE: usize = std::mem::offset_of!(HmControlInput, posture_reference);
/// Bytes of [`HmControlInput`] before `obstacle_states` was appended.
pub const CONTROL_INPUT_V2_SIZE: usize = std::mem::offset_of!(HmControlInput, obstacle_states);

/// [`HmControllerInfo::capabilities`]: the controller reads
/// [`HmControlInput::obstacle_states`] (it follows obstacles that move).
pub const CONTROLLER_CAPABILITY_MOVING_OBSTACLES: u64 = 1;

/// A controller's self-description as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HmControllerInfo {
    /// `size_of::<HmControllerInfo>()` as built by the host.
    pub struct_size: usize,
    /// One human-readable line.
    pub description: HmMessage,
    /// `CONTROLLER_CAPABILITY_*` bits (appended: the host sets it to 0 and a controller built
    /// before it leaves it so, claiming nothing; written only when the host's `struct_size`
    /// covers it).
    pub capabilities: u64,
}

/// Bytes of [`HmControllerInfo`] before `capabilities` was appended.
pub const CONTROLLER_INFO_V1_SIZE: usize = std::mem::offset_of!(HmControllerInfo, capabilities);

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ArmDescription, LinkCapsule};

    fn request_with_arm() -> PlanRequest {
        let mut request = PlanRequest::point_to_point([0.1, 0.2, 0.3], [0.4, 0.0, 0.1], 2.0, 50.0);
        request.obstacles = vec![Obstacle::Sphere { center: [0.2, 0.1, 0.2], radius: 0.03 }];
        request.arm = Some(std::sync::Arc::new(ArmDescription {
            urdf: "<robot name=\"r\"/>".into(),
            base_link: "chest".into(),
            tip_link: "hand".into(),
            start_posture: vec![0.1, -0.2, 0.3],
            rest_posture: vec![0.0, 0.5, 1.0],
            capsules: vec![
                LinkCapsule { name: "upper_arm".into(), from: "a".into(), to: "b".into(), radius: 0.05 },
                LinkCapsule { name: "forearm".into(), from: "b".into(), to: "c".into(), radius: 0.04 },
            ],
            link_clearance: 0.005,
        }));
        request
    }

    #[test]
    fn a_request_with_an_arm_round_trips_through_the_abi() {
        let request = request_with_arm();
        let encoded = EncodedRequest::new(&request);
        // SAFETY: built by `EncodedRequest::raw`, which `encoded` keeps alive.
        let decoded = unsafe { decode_request(&encoded.raw()) }.unwrap();
        assert_eq!(decoded, request);
    }

    #[test]
    fn a_request_from_a_host_before_the_arm_was_appended_has_no_arm() {
        let request = request_with_arm();
        let encoded = EncodedRequest::new(&request);
        let mut raw = encoded.raw();
        raw.struct_size = PLAN_REQUEST_V1_SIZE;
        // SAFETY: as above; the reader must not look past the v1 size.
        let decoded = unsafe { decode_request(&raw) }.unwrap();
        assert_eq!(decoded.arm, None);
        assert_eq!(decoded.obstacles, request.obstacles);
        raw.struct_size = PLAN_REQUEST_V1_SIZE - 1;
        // SAFETY: as above.
        let error = unsafe { decode_request(&raw) }.unwrap_err();
        assert!(error.contains("smaller than"), "{error}");
    }

    #[test]
    fn moving_obstacles_round_trip_and_an_older_host_sends_none() {
        let mut request = request_with_arm();
        request.obstacles.push(Obstacle::Capsule { a: [0.0; 3], b: [0.1, 0.0, 0.0], radius: 0.02 });
        request.obstacles.push(Obstacle::Sphere { center: [0.5; 3], radius: 0.1 });
        request.obstacle_motions = vec![
            ObstacleMotion::Velocity([0.1, -0.2, 0.3]),
            ObstacleMotion::Fixed,
            ObstacleMotion::Path(vec![
                MotionKnot { time: 0.0, offset: [0.0; 3] },
                MotionKnot { time: 1.5, offset: [0.2, 0.0, -0.1] },
            ]),
        ];
        let encoded = EncodedRequest::new(&request);
        let mut raw = encoded.raw();
        // SAFETY: built by `EncodedRequest::raw`, which `encoded` keeps alive.
        assert_eq!(unsafe { decode_request(&raw) }.unwrap(), request);
        // A host from before the motions were appended: the arm, and no motions.
        raw.struct_size = PLAN_REQUEST_ARM_SIZE;
        // SAFETY: as above; the reader must not look past the arm.
        let older = unsafe { decode_request(&raw) }.unwrap();
        assert!(older.obstacle_motions.is_empty() && older.arm.is_some());
        // Fixed obstacles only: no motions are sent at all.
        request.obstacle_motions = vec![ObstacleMotion::Fixed; 3];
        assert!(EncodedRequest::new(&request).raw().obstacle_motions.is_null());
    }

    #[test]
    fn an_unknown_motion_code_is_refused_with_its_obstacle() {
        let mut request = request_with_arm();
        request.obstacle_motions = vec![ObstacleMotion::Velocity([0.1, 0.0, 0.0])];
        let encoded = EncodedRequest::new(&request);
        let raw = encoded.raw();
        // SAFETY: `raw.obstacle_motions` points into `encoded`, alive here.
        let mut motion = unsafe { *raw.obstacle_motions };
        motion.kind = 9;
        let raw = HmPlanRequest { obstacle_motions: &motion, ..raw };
        // SAFETY: every pointer is valid.
        let error = unsafe { decode_request(&raw) }.unwrap_err();
        assert!(error.contains("obstacles[0]") && error.contains("motion code 9"), "{error}");
    }

    #[test]
    fn a_malformed_arm_is_refused_with_its_field() {
        let request = request_with_arm();
        let encoded = EncodedRequest::new(&request);
        let raw = encoded.raw();
        // SAFETY: `raw.arm` points into `encoded`, alive here.
        let mut arm = unsafe { *raw.arm };
        arm.urdf = HmStr { ptr: std::ptr::null(), len: 10 };
        let raw = HmPlanRequest { arm: &arm, ..raw };
        // SAFETY: every pointer but the one under test is valid.
        let error = unsafe { decode_request(&raw) }.unwrap_err();
        assert!(error.contains("arm.urdf") && error.contains("null"), "{error}");
        let mut invalid = request_with_arm();
        std::sync::Arc::make_mut(invalid.arm.as_mut().unwrap()).start_posture[1] = f64::NAN;
        let error = invalid.validate().unwrap_err();
        assert_eq!(error.field, "arm.start_posture[1]", "{error}");
    }
}
