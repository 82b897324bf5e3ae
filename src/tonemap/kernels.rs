//! The per-pixel mapping loops of [`super::Prepared::apply_rgb_into`], in f32.
//!
//! Profiled (perf, `benches/tonemap.rs`): the previous f64 per-pixel closures with the
//! colour-mode branch inside the loop ran at 3–37× the streaming floor; the hot lines
//! were f64 `exp2` (13 % of the bench), libm `floor`/`round` calls (the baseline x86-64
//! target has no SSE4.1) and per-pixel f64↔f32 conversions. Here each colour mode has
//! its own loop, the curve is an f32 closure inlined into it, and the work goes in
//! blocks of [`BLOCK`] pixels whose inner loops are branch-free, so LLVM vectorises them.
//!
//! Accuracy: display values are n ∈ [0, 1]; f32 arithmetic and the f32 log2/exp2 of
//! [`super::fastmath`] keep them within ~2·10⁻⁶ of the f64 reference
//! ([`super::Prepared::map_pixel`]), far below 8-bit display resolution (2·10⁻³) and
//! inside the 1e-5 of OPERATORS.md's vectors (checked by a unit test in `mod.rs`).
//!
//! Determinism: each output pixel depends on its input pixel only; the clipped count is
//! an integer sum.

use super::stats::{W_B, W_G, W_R};
use rayon::prelude::*;

/// Pixels per parallel task.
const TASK: usize = 16 * 1024;
/// Pixels per inner block (its scratch arrays live on the stack).
const BLOCK: usize = 64;

/// `clamp(x, lo, hi)` as two compare-selects (NaN → lo).
#[inline(always)]
pub(crate) fn clamp_sel(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x > lo { x } else { lo };
    if x < hi {
        x
    } else {
        hi
    }
}

/// `max(x, 0)` as one compare-select (NaN → 0; `f32::max`'s NaN rule costs more).
trait Pos {
    fn pos(self) -> Self;
}
impl Pos for f32 {
    #[inline(always)]
    fn pos(self) -> f32 {
        if self > 0.0 {
            self
        } else {
            0.0
        }
    }
}

/// Clip to [0, 1] (NaN → 0).
#[inline(always)]
fn clip01(v: f32) -> f32 {
    let v = if v > 0.0 { v } else { 0.0 };
    if v < 1.0 {
        v
    } else {
        1.0
    }
}

/// The smallest f32 ≥ `x` (x ≥ 0), so `c < f32_at_least(lo)` ⇔ `(c as f64) < lo`.
pub fn f32_at_least(x: f64) -> f32 {
    let l = x as f32;
    if (l as f64) < x {
        f32::from_bits(l.to_bits() + 1)
    } else {
        l
    }
}

/// Run `kernel(src, out) -> clipped pixels` over fixed tasks in parallel.
fn par_tasks<K>(out: &mut [[f32; 3]], src: &[[f32; 3]], kernel: K) -> usize
where
    K: Fn(&[[f32; 3]], &mut [[f32; 3]]) -> usize + Sync,
{
    out.par_chunks_mut(TASK)
        .zip(src.par_chunks(TASK))
        .map(|(o, s)| kernel(s, o))
        .sum()
}

/// Per channel (and scale): `n_c = f(max(C_c, 0))`; a pixel clips when a channel maps
/// above 1 or lies below the window's `lo` (0: no window).
pub fn channel<F: Fn(f32) -> f32 + Sync>(
    out: &mut [[f32; 3]],
    src: &[[f32; 3]],
    f: F,
    lo: f32,
) -> usize {
    par_tasks(out, src, |s, o| {
        let mut clipped = 0usize;
        for (sb, ob) in s.chunks(BLOCK).zip(o.chunks_mut(BLOCK)) {
            let (sf, of) = (sb.as_flattened(), ob.as_flattened_mut());
            let mut flag = [0u8; 3 * BLOCK];
            for ((&x, o), fl) in sf.iter().zip(of.iter_mut()).zip(flag.iter_mut()) {
                let x = x.pos();
                let v = f(x);
                *fl = (v > 1.0) as u8 | (x < lo) as u8;
                *o = clip01(v);
            }
            clipped += flag[..sf.len()]
                .chunks_exact(3)
                .map(|p| (p[0] | p[1] | p[2]) as usize)
                .sum::<usize>();
        }
        clipped
    })
}

/// Ratio (chromaticity-preserving): `n_c = C_c·f(Y)/Y`, 0 where Y = 0; a pixel clips
/// when a channel maps above 1 or `0 < Y < lo`.
pub fn ratio<F: Fn(f32) -> f32 + Sync>(
    out: &mut [[f32; 3]],
    src: &[[f32; 3]],
    f: F,
    lo: f32,
) -> usize {
    par_tasks(out, src, |s, o| {
        let mut clipped = 0usize;
        for (sb, ob) in s.chunks(BLOCK).zip(o.chunks_mut(BLOCK)) {
            let mut y = [0.0f32; BLOCK];
            let mut g = [0.0f32; BLOCK];
            for (c, y) in sb.iter().zip(y.iter_mut()) {
                *y = W_R * c[0].pos() + W_G * c[1].pos() + W_B * c[2].pos();
            }
            for (&y, g) in y.iter().zip(g.iter_mut()) {
                let v = f(y);
                *g = if y > 0.0 { v / y } else { 0.0 };
            }
            for ((c, o), (&y, &g)) in sb.iter().zip(ob.iter_mut()).zip(y.iter().zip(&g)) {
                let v = [c[0].pos() * g, c[1].pos() * g, c[2].pos() * g];
                let cl = v[0] > 1.0 || v[1] > 1.0 || v[2] > 1.0 || (y > 0.0 && y < lo);
                clipped += cl as usize;
                *o = [clip01(v[0]), clip01(v[1]), clip01(v[2])];
            }
        }
        clipped
    })
}

/// Ferwerda 1996's colour formula `n_c = a·C_c + b·V`, a = mp/Ldmax, b = k·ms/Ldmax,
/// V the scotopic luminance (OPERATORS.md §10, computed in f32).
pub fn ferwerda(out: &mut [[f32; 3]], src: &[[f32; 3]], a: f32, b: f32) -> usize {
    par_tasks(out, src, |s, o| {
        let mut clipped = 0usize;
        for (sb, ob) in s.chunks(BLOCK).zip(o.chunks_mut(BLOCK)) {
            let mut sc = [0.0f32; BLOCK];
            for (c, sc) in sb.iter().zip(sc.iter_mut()) {
                *sc = b * scotopic_f32([c[0].pos(), c[1].pos(), c[2].pos()]);
            }
            for ((c, o), &sc) in sb.iter().zip(ob.iter_mut()).zip(&sc) {
                let v = c.map(|x| a * x.pos() + sc);
                clipped += (v[0] > 1.0 || v[1] > 1.0 || v[2] > 1.0) as usize;
                *o = v.map(clip01);
            }
        }
        clipped
    })
}

/// Scotopic luminance `V = Y·[1.33·(1 + (Y+Z)/X) − 1.68]` in f32 (0 if X ≤ 0), the f32
/// twin of [`super::stats::scotopic_luminance`].
#[inline(always)]
fn scotopic_f32(c: [f32; 3]) -> f32 {
    let x = 0.4124564 * c[0] + 0.3575761 * c[1] + 0.1804375 * c[2];
    let y = 0.2126729 * c[0] + 0.7151522 * c[1] + 0.0721750 * c[2];
    let z = 0.0193339 * c[0] + 0.1191920 * c[1] + 0.9503041 * c[2];
    let v = y * (1.33 * (1.0 + (y + z) / x.max(f32::MIN_POSITIVE)) - 1.68);
    if x > 0.0 {
        v.pos()
    } else {
        0.0
    }
}
