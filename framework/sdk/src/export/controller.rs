//! The C shims that [`export_controller!`](crate::export_controller) wires up for a
//! [`ControllerPlugin`]; the same rules as the planner shims (panics caught, the rejected
//! parameter's key in the host's slot when it has one).

use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};

use super::{guarded, key_slot, write_message, write_param_error};
use crate::abi::*;
use crate::controller::{ControlError, ControlInput, ControllerPlugin, ControllerSetup, JointState};
use crate::motion::ObstacleState;

/// Maps a controller error to its ABI status code.
pub fn controller_status_of(error: &ControlError) -> i32 {
    match error {
        ControlError::InvalidConfig(_) | ControlError::InvalidParams(_) => STATUS_INVALID_CONFIG,
        ControlError::InvalidInput(_) => STATUS_INVALID_REQUEST,
        ControlError::Panicked(_) => STATUS_PANIC,
        ControlError::NotActive(_) | ControlError::Failed(_) => STATUS_INTERNAL,
    }
}

/// Borrows `count` values, treating a null or empty pair as empty.
///
/// # Safety
/// When `count > 0` and `ptr` is non-null, `ptr` must point to `count` valid values.
unsafe fn values<'a>(ptr: *const f64, count: usize) -> Option<&'a [f64]> {
    if count == 0 {
        return Some(&[]);
    }
    if ptr.is_null() {
        return None;
    }
    // SAFETY: guaranteed by the caller.
    Some(unsafe { std::slice::from_raw_parts(ptr, count) })
}

unsafe extern "C" fn controller_configure<C: ControllerPlugin>(
    setup: *const HmControllerSetup,
    instance: *mut *mut c_void,
    error: *mut HmMessage,
) -> i32 {
    guarded(error, || {
        if setup.is_null() || instance.is_null() {
            write_message(error, "configure called with a null pointer");
            return STATUS_INTERNAL;
        }
        // SAFETY: non-null; every host struct starts with its size.
        let size = unsafe { setup.cast::<usize>().read_unaligned() };
        if size < CONTROLLER_SETUP_V1_SIZE {
            write_message(error, "controller setup is smaller than this ABI version requires");
            return STATUS_ABI;
        }
        // SAFETY: `size` bytes are there (the host's word).
        let key_slot =
            unsafe { key_slot(setup.cast(), size, std::mem::offset_of!(HmControllerSetup, error_key)) };
        // SAFETY: the first `CONTROLLER_SETUP_V1_SIZE` bytes are there; only fields within
        // them are read through this copy.
        let raw = unsafe { std::ptr::read_unaligned(setup.cast::<HmControllerSetupV1>()) };
        // SAFETY: the host passes strings valid for the call.
        let strings = unsafe {
            (
                raw.params_toml.as_str(),
                raw.base_dir.as_str(),
                raw.urdf.as_str(),
                raw.base_link.as_str(),
                raw.tip_link.as_str(),
            )
        };
        let (Ok(params_toml), Ok(base_dir), Ok(urdf), Ok(base_link), Ok(tip_link)) = strings else {
            write_message(error, "a setup string is not valid UTF-8");
            return STATUS_INVALID_CONFIG;
        };
        // SAFETY: the host passes arrays valid for the call.
        let Some(rest_posture) = (unsafe { values(raw.rest_posture, raw.rest_posture_count) }) else {
            write_message(error, "null rest posture");
            return STATUS_INVALID_CONFIG;
        };
        // SAFETY: as above.
        let obstacles = match unsafe { decode_obstacles(raw.obstacles, raw.obstacle_count) } {
            Ok(o) => o,
            Err(e) => {
                write_message(error, &e);
                return STATUS_INVALID_CONFIG;
            }
        };
        let setup = ControllerSetup {
            params_toml,
            base_dir,
            urdf,
            base_link,
            tip_link,
            rest_posture,
            obstacles: &obstacles,
        };
        match C::configure(&setup) {
            Ok(controller) => {
                // SAFETY: `instance` is non-null and writable.
                unsafe { *instance = Box::into_raw(Box::new(controller)).cast() };
                STATUS_OK
            }
            Err(ControlError::InvalidParams(param_error)) => {
                write_param_error(error, key_slot, &param_error);
                STATUS_INVALID_CONFIG
            }
            Err(e) => {
                write_message(error, &e.to_string());
                controller_status_of(&e)
            }
        }
    })
}

/// The fields of [`HmControllerSetup`] that every host sends (those before `error_key`).
#[repr(C)]
#[derive(Clone, Copy)]
struct HmControllerSetupV1 {
    struct_size: usize,
    params_toml: HmStr,
    base_dir: HmStr,
    urdf: HmStr,
    base_link: HmStr,
    tip_link: HmStr,
    rest_posture: *const f64,
    rest_posture_count: usize,
    obstacles: *const HmObstacle,
    obstacle_count: usize,
}

const _: () = assert!(size_of::<HmControllerSetupV1>() == CONTROLLER_SETUP_V1_SIZE);

unsafe extern "C" fn controller_destroy<C: ControllerPlugin>(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `instance` came from `controller_configure::<C>` and is destroyed once.
        drop(unsafe { Box::from_raw(instance.cast::<C>()) });
    }));
}

unsafe extern "C" fn controller_describe<C: ControllerPlugin>(
    instance: *mut c_void,
    info: *mut HmControllerInfo,
) -> i32 {
    if instance.is_null() || info.is_null() {
        return STATUS_INTERNAL;
    }
    // SAFETY: non-null; every host sends at least `struct_size`.
    let struct_size = unsafe { (*info).struct_size };
    if struct_size < CONTROLLER_INFO_V1_SIZE {
        return STATUS_ABI;
    }
    // Field pointers, not a reference to the whole struct: an older host's is shorter.
    // SAFETY: within the V1 fields the host sent.
    let message: *mut HmMessage = unsafe { &raw mut (*info).description };
    guarded(message, || {
        // SAFETY: a live instance of `C`.
        let controller = unsafe { &*instance.cast::<C>() };
        let described = controller.describe();
        // SAFETY: exclusive for the call, within the V1 fields.
        unsafe { (*message).set(&described.description) };
        if struct_size >= size_of::<HmControllerInfo>() {
            let bits = if described.moving_obstacles { CONTROLLER_CAPABILITY_MOVING_OBSTACLES } else { 0 };
            // SAFETY: the host's struct covers the appended field.
            unsafe { (&raw mut (*info).capabilities).write(bits) };
        }
        STATUS_OK
    })
}

/// Borrows a plain-data joint state.
///
/// # Safety
/// The state's pointers must be valid for `dof_count` values for the call.
unsafe fn joint_state<'a>(raw: &HmJointState) -> Option<JointState<'a>> {
    // SAFETY: guaranteed by the caller.
    let position = unsafe { values(raw.position, raw.dof_count) }?;
    // SAFETY: guaranteed by the caller.
    let velocity = unsafe { values(raw.velocity, raw.dof_count) }?;
    Some(JointState { position, velocity })
}

unsafe extern "C" fn controller_activate<C: ControllerPlugin>(
    instance: *mut c_void,
    state: *const HmJointState,
    error: *mut HmMessage,
) -> i32 {
    guarded(error, || {
        if instance.is_null() || state.is_null() {
            write_message(error, "activate called with a null pointer");
            return STATUS_INTERNAL;
        }
        // SAFETY: valid for the call.
        let Some(state) = (unsafe { joint_state(&*state) }) else {
            write_message(error, "null joint state arrays");
            return STATUS_INVALID_REQUEST;
        };
        // SAFETY: a live, exclusively borrowed instance of `C`.
        let controller = unsafe { &mut *instance.cast::<C>() };
        match controller.activate(&state) {
            Ok(()) => STATUS_OK,
            Err(e) => {
                write_message(error, &e.to_string());
                controller_status_of(&e)
            }
        }
    })
}

unsafe extern "C" fn controller_update<C: ControllerPlugin>(
    instance: *mut c_void,
    input: *const HmControlInput,
    torques: *mut f64,
    torque_count: usize,
    error: *mut HmMessage,
) -> i32 {
    guarded(error, || {
        if instance.is_null() || input.is_null() || (torques.is_null() && torque_count > 0) {
            write_message(error, "update called with a null pointer");
            return STATUS_INTERNAL;
        }
        // Fields through the raw pointer, never a reference to the whole struct: an older
        // host's is shorter than this build's.
        // SAFETY: every host sends at least `struct_size`.
        let struct_size = unsafe { (*input).struct_size };
        if struct_size < CONTROL_INPUT_V1_SIZE {
            write_message(error, "control input is smaller than this ABI version requires");
            return STATUS_ABI;
        }
        // SAFETY: V1 fields, which the size covers.
        let (time, period, raw_state, reference, reference_dofs) = unsafe {
            ((*input).time, (*input).period, (*input).state, (*input).reference, (*input).reference_dofs)
        };
        // SAFETY: read only when the size covers the appended field.
        let posture = if struct_size >= CONTROL_INPUT_V2_SIZE {
            unsafe { (*input).posture_reference }
        } else {
            std::ptr::null()
        };
        let posture_reference = (!posture.is_null()).then(|| {
            // SAFETY: the host passes `dof_count` positions for the call.
            unsafe { std::slice::from_raw_parts(posture, raw_state.dof_count) }
        });
        let (states, state_count) = if struct_size >= size_of::<HmControlInput>() {
            // SAFETY: the size covers the appended fields.
            unsafe { ((*input).obstacle_states, (*input).obstacle_state_count) }
        } else {
            (std::ptr::null(), 0)
        };
        let obstacles: &[ObstacleState] = if states.is_null() || state_count == 0 {
            &[]
        } else {
            // SAFETY: the host passes `obstacle_state_count` states for the call.
            unsafe { std::slice::from_raw_parts(states, state_count) }
        };
        if let Some(i) = obstacles.iter().position(|o| !o.is_finite()) {
            write_message(error, &format!("obstacle state {i} is not finite"));
            return STATUS_INVALID_REQUEST;
        }
        // SAFETY: valid for the call.
        let Some(state) = (unsafe { joint_state(&raw_state) }) else {
            write_message(error, "null joint state arrays");
            return STATUS_INVALID_REQUEST;
        };
        let torques: &mut [f64] = if torque_count == 0 {
            &mut []
        } else {
            // SAFETY: the host passes `torque_count` writable values, exclusively.
            unsafe { std::slice::from_raw_parts_mut(torques, torque_count) }
        };
        let input = ControlInput {
            time,
            period,
            state,
            reference: &reference,
            reference_dofs: reference_dofs as usize,
            posture_reference,
            obstacles,
        };
        // SAFETY: a live, exclusively borrowed instance of `C`.
        let controller = unsafe { &mut *instance.cast::<C>() };
        match controller.update(&input, torques) {
            Ok(()) => STATUS_OK,
            Err(e) => {
                write_message(error, &e.to_string());
                controller_status_of(&e)
            }
        }
    })
}

unsafe extern "C" fn controller_deactivate<C: ControllerPlugin>(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a live, exclusively borrowed instance of `C`.
        unsafe { &mut *instance.cast::<C>() }.deactivate();
    }));
}

struct ControllerTable<C>(std::marker::PhantomData<C>);

impl<C: ControllerPlugin> ControllerTable<C> {
    const VTABLE: HmControllerVTable = HmControllerVTable {
        struct_size: size_of::<HmControllerVTable>(),
        abi_version: CONTROLLER_ABI_VERSION,
        name: HmStr::from_static(C::NAME),
        version: HmStr::from_static(C::VERSION),
        configure: controller_configure::<C>,
        destroy: controller_destroy::<C>,
        describe: controller_describe::<C>,
        activate: controller_activate::<C>,
        update: controller_update::<C>,
        deactivate: controller_deactivate::<C>,
    };
}

/// The static function table for controller `C`; what the exported entry symbol returns.
pub fn controller_vtable<C: ControllerPlugin>() -> &'static HmControllerVTable {
    &ControllerTable::<C>::VTABLE
}

/// Exports a [`ControllerPlugin`] from a `cdylib`: defines `humotion_controller_v1` and
/// `humotion_controller_abi_version`.
///
/// ```ignore
/// humotion_sdk::export_controller!(MyController);
/// ```
#[macro_export]
macro_rules! export_controller {
    ($controller:ty) => {
        const _: () = assert!(
            $crate::naming::name_problem(<$controller as $crate::ControllerPlugin>::NAME).is_none(),
            "ControllerPlugin::NAME is not a valid plugin name: lowercase ASCII letters, digits and `_`, starting with a letter, at most 64 bytes (humotion_sdk::naming)"
        );
        /// Entry point of this controller plugin (humotion controller ABI v1).
        #[unsafe(no_mangle)]
        pub extern "C" fn humotion_controller_v1() -> *const $crate::abi::HmControllerVTable {
            $crate::export::controller_vtable::<$controller>()
        }

        /// The controller ABI version this plugin was built with.
        #[unsafe(no_mangle)]
        pub extern "C" fn humotion_controller_abi_version() -> u32 {
            $crate::abi::CONTROLLER_ABI_VERSION
        }
    };
}
