//! humotion's text basis format → a basis: a value or a `BasisError`, never a panic.
#![no_main]

use humotion_basis::Basis;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = Basis::from_text(text, std::path::Path::new("fuzz.txt"));
});
