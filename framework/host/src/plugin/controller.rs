//! Controller plugins behind the safe [`Controller`] trait; the same library rules as
//! planners: versioned entry symbol, opened once, never unloaded.

use std::ffi::c_void;
use std::path::Path;

use humotion_sdk::abi::*;
use humotion_sdk::{ControlError, ControlInput, Controller, ControllerInfo, ControllerSetup, JointState};

use super::LoadError;
use super::library::{created, open_table};

/// An opened controller library.
#[derive(Debug, Clone, Copy)]
pub struct ControllerLibrary {
    path: &'static Path,
    vtable: &'static HmControllerVTable,
}

impl ControllerLibrary {
    /// Opens the library at `path` and checks its controller entry point and ABI version.
    pub fn open(path: &Path) -> Result<Self, LoadError> {
        let (vtable, path) = open_table::<HmControllerVTable>(path)?;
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

    /// Configures a controller instance.
    pub fn configure(&self, setup: &ControllerSetup<'_>) -> Result<PluginController, LoadError> {
        let obstacles = encode_obstacles(setup.obstacles);
        let mut message = Box::<HmMessage>::default();
        let mut key = Box::<HmMessage>::default();
        let raw = HmControllerSetup {
            struct_size: size_of::<HmControllerSetup>(),
            params_toml: HmStr::new(setup.params_toml),
            base_dir: HmStr::new(setup.base_dir),
            urdf: HmStr::new(setup.urdf),
            base_link: HmStr::new(setup.base_link),
            tip_link: HmStr::new(setup.tip_link),
            rest_posture: setup.rest_posture.as_ptr(),
            rest_posture_count: setup.rest_posture.len(),
            obstacles: obstacles.as_ptr(),
            obstacle_count: obstacles.len(),
            error_key: &mut *key,
        };
        let mut instance: *mut c_void = std::ptr::null_mut();
        // SAFETY: valid arguments for the duration of the call; the shim catches panics.
        let status = unsafe { (self.vtable.configure)(&raw, &mut instance, &mut *message) };
        let instance = created(status, instance, &message, &key, self.path, self.name())?;
        Ok(PluginController { library: *self, instance, message })
    }
}

/// Loads controller plugin `plugin` (a name or a path, as for planners) and configures it.
pub fn load_controller(
    plugin: &str,
    base_dir: &Path,
    setup: &ControllerSetup<'_>,
) -> Result<PluginController, LoadError> {
    super::open_controller(plugin, base_dir)?.configure(setup)
}

/// A controller instance living in a plugin.
#[derive(Debug)]
pub struct PluginController {
    library: ControllerLibrary,
    instance: *mut c_void,
    /// Preallocated so that `update` never allocates.
    message: Box<HmMessage>,
}

// SAFETY: an instance is used through `&mut self` from one thread at a time (ABI contract).
unsafe impl Send for PluginController {}

impl PluginController {
    /// The library this controller lives in.
    pub fn library(&self) -> &ControllerLibrary {
        &self.library
    }
}

impl Drop for PluginController {
    fn drop(&mut self) {
        // SAFETY: the instance came from this library's `configure` and is destroyed once.
        unsafe { (self.library.vtable.destroy)(self.instance) };
    }
}

fn control_error(status: i32, message: String) -> ControlError {
    match status {
        STATUS_INVALID_CONFIG => ControlError::InvalidConfig(message),
        STATUS_INVALID_REQUEST => ControlError::InvalidInput(message),
        STATUS_PANIC => ControlError::Panicked(message),
        _ => ControlError::Failed(format!("status {status}: {message}")),
    }
}

impl Controller for PluginController {
    fn describe(&self) -> ControllerInfo {
        let mut info = HmControllerInfo {
            struct_size: size_of::<HmControllerInfo>(),
            description: HmMessage::default(),
            // A controller built before the field leaves it 0: it claims nothing.
            capabilities: 0,
        };
        // SAFETY: a live instance and a valid info slot.
        let status = unsafe { (self.library.vtable.describe)(self.instance, &mut info) };
        let described = status == STATUS_OK;
        ControllerInfo {
            name: self.library.name().into(),
            description: if described { info.description.text() } else { String::new() },
            moving_obstacles: described && info.capabilities & CONTROLLER_CAPABILITY_MOVING_OBSTACLES != 0,
        }
    }

    fn activate(&mut self, state: &JointState<'_>) -> Result<(), ControlError> {
        if state.position.len() != state.velocity.len() {
            return Err(ControlError::InvalidInput("position and velocity of different lengths".into()));
        }
        let raw = HmJointState {
            dof_count: state.position.len(),
            position: state.position.as_ptr(),
            velocity: state.velocity.as_ptr(),
        };
        // SAFETY: a live instance; arrays valid for the call.
        let status = unsafe { (self.library.vtable.activate)(self.instance, &raw, &mut *self.message) };
        if status == STATUS_OK { Ok(()) } else { Err(control_error(status, self.message.text())) }
    }

    fn update(&mut self, input: &ControlInput<'_>, torques: &mut [f64]) -> Result<(), ControlError> {
        let state = &input.state;
        if state.position.len() != state.velocity.len() {
            return Err(ControlError::InvalidInput("position and velocity of different lengths".into()));
        }
        if input.posture_reference.is_some_and(|p| p.len() != state.position.len()) {
            return Err(ControlError::InvalidInput(format!(
                "posture reference of {} joints for a state of {}",
                input.posture_reference.map_or(0, <[f64]>::len),
                state.position.len()
            )));
        }
        let raw = HmControlInput {
            struct_size: size_of::<HmControlInput>(),
            time: input.time,
            period: input.period,
            state: HmJointState {
                dof_count: state.position.len(),
                position: state.position.as_ptr(),
                velocity: state.velocity.as_ptr(),
            },
            reference: *input.reference,
            reference_dofs: input.reference_dofs as u32,
            posture_reference: input.posture_reference.map_or(std::ptr::null(), <[f64]>::as_ptr),
            obstacle_states: if input.obstacles.is_empty() {
                std::ptr::null()
            } else {
                input.obstacles.as_ptr()
            },
            obstacle_state_count: input.obstacles.len(),
        };
        // SAFETY: a live instance; arrays valid for the call; `torques` exclusively borrowed.
        let status = unsafe {
            (self.library.vtable.update)(
                self.instance,
                &raw,
                torques.as_mut_ptr(),
                torques.len(),
                &mut *self.message,
            )
        };
        if status == STATUS_OK { Ok(()) } else { Err(control_error(status, self.message.text())) }
    }

    fn deactivate(&mut self) {
        // SAFETY: a live instance.
        unsafe { (self.library.vtable.deactivate)(self.instance) };
    }
}
