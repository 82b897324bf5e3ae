//! Minimum, maximum and clamps as compare-selects, for the per-pixel loops of the
//! statistics pass and the mapping kernels.
//!
//! Why not `f32::max`/`f32::min`/`clamp`: their NaN rules cost a blend per call and keep
//! LLVM from reducing a loop to plain `maxps`/`minps`. Here NaN goes where the comparison
//! sends it (the doc of each says where); the callers either reject non-finite pixels
//! first or want NaN mapped to the lower end.

/// `a` if `a > b`, else `b` (no NaN rule: NaN in `a` gives `b`).
#[inline(always)]
pub(crate) fn max_sel<T: PartialOrd>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

/// `a` if `a < b`, else `b` (no NaN rule: NaN in `a` gives `b`).
#[inline(always)]
pub(crate) fn min_sel<T: PartialOrd>(a: T, b: T) -> T {
    if a < b {
        a
    } else {
        b
    }
}

/// `clamp(x, lo, hi)` as two compare-selects (NaN → lo).
#[inline(always)]
pub(crate) fn clamp_sel(x: f32, lo: f32, hi: f32) -> f32 {
    min_sel(max_sel(x, lo), hi)
}

/// Clip to [0, 1] (NaN → 0).
#[inline(always)]
pub(crate) fn clip01(v: f32) -> f32 {
    clamp_sel(v, 0.0, 1.0)
}

/// `max(x, 0)` as one compare-select (NaN → 0), as a method for the loops' arithmetic.
pub(crate) trait Pos {
    fn pos(self) -> Self;
}

impl Pos for f32 {
    #[inline(always)]
    fn pos(self) -> f32 {
        max_sel(self, 0.0)
    }
}
