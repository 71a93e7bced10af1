//! MAT-file bytes → a basis: a value or a `BasisError`, never a panic, and never more memory
//! than the inflation cap allows.
#![no_main]

use humotion_basis::Basis;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = Basis::from_mat_bytes(data, std::path::Path::new("fuzz.mat"));
});
