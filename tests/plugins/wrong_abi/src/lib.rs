//! A library built for a future planner ABI (v999): it exports the version symbol but not
//! `humotion_planner_v1`, so the host must report a version mismatch.

/// The ABI version this library claims.
#[unsafe(no_mangle)]
pub extern "C" fn humotion_plugin_abi_version() -> u32 {
    999
}

/// The entry point of the (imaginary) ABI v999.
#[unsafe(no_mangle)]
pub extern "C" fn humotion_planner_v999() -> *const u8 {
    std::ptr::null()
}
