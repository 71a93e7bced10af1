//! URDF text → a kinematic chain with its dynamics: a value or a `ModelError`, never a panic.
#![no_main]

use humotion_model::Chain;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = Chain::from_urdf_str(text, None, None);
});
