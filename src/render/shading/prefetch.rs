//! Cache prefetch hints: the batched integrator asks for a hit's triangle records and
//! texels while other paths' rays are traced, so the loads that follow find them in cache.
//! Besides the Embree bindings, this is the crate's only `unsafe`: the intrinsic takes a
//! raw pointer, although a prefetch never faults and changes no result.
#![allow(unsafe_code)]

/// Ask the cache for the line holding `x` (a hint only).
#[inline(always)]
pub fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` is a hint that never faults, whatever the address; SSE is
    // part of the x86_64 baseline.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            (x as *const T).cast(),
        )
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}
