//! Run-time choice of an AVX2 build of the hot kernels. The kernels are written once, as
//! `#[inline(always)]` bodies; [`multiversion!`] wraps each in a baseline function and one
//! compiled with AVX2 and FMA enabled, and calls the second where the CPU has them. Rust
//! contracts nothing into fused multiply-adds and the float operations are the same IEEE
//! operations in the same order, so both builds give bit-identical results (tested); AVX2
//! brings the three-operand encoding (no register copies before each operation) and the
//! wider moves of the `x86-64-v3` target without requiring it of every CPU.

/// Whether the CPU has AVX2 and FMA (checked once; std caches the detection).
#[inline(always)]
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}
