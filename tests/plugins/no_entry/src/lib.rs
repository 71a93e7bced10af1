//! A valid dynamic library without any humotion symbol.

/// Something unrelated.
#[unsafe(no_mangle)]
pub extern "C" fn unrelated_function() -> i32 {
    42
}
