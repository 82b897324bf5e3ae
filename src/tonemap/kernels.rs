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

/// `max(a, b)` as one compare-select (no NaN rule).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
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
            // The per-pixel OR over three channels is a scalar loop (5 instructions a
            // pixel); a vectorised sum first skips it for blocks with nothing clipped.
            if flag.iter().fold(0u8, |a, &f| a | f) != 0 {
                clipped += flag[..sf.len()]
                    .chunks_exact(3)
                    .map(|p| (p[0] | p[1] | p[2]) as usize)
                    .sum::<usize>();
            }
        }
        clipped
    })
}

/// Ratio (chromaticity-preserving): `n_c = C_c·f(Y)/Y`, 0 where Y = 0; a pixel clips
/// when a channel maps above 1 or `0 < Y < lo`.
///
/// Every loop below runs over whole arrays (the tail of a short block holds Y = 0, which
/// maps to gain 0 and no clip), so each is a plain vector loop; the clip test uses the
/// largest channel, `max_c(C_c·g) = max_c(C_c)·g` exactly for g ≥ 0 (rounding is
/// monotone) and no channel exceeds 1 for g < 0. Compared with the previous per-pixel
/// loop over `[f32; 3]` (scalar on SSE2), exponential and tumblin-rushmeier99 ran about
/// 40 % fewer instructions.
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
            let mut mx = [0.0f32; BLOCK];
            for ((c, y), mx) in sb.iter().zip(y.iter_mut()).zip(mx.iter_mut()) {
                let (r, g, b) = (c[0].pos(), c[1].pos(), c[2].pos());
                *y = W_R * r + W_G * g + W_B * b;
                *mx = fmax(fmax(r, g), b);
            }
            let mut gain = [0.0f32; BLOCK];
            let mut flag = [0u32; BLOCK];
            for i in 0..BLOCK {
                let y = y[i];
                let v = f(y);
                let g = if y > 0.0 { v / y } else { 0.0 };
                gain[i] = g;
                // `&`, not `&&`: a short circuit is a branch, and the loop would not vectorise.
                flag[i] = (mx[i] * g > 1.0) as u32 | ((y > 0.0) & (y < lo)) as u32;
            }
            clipped += flag.iter().sum::<u32>() as usize;
            let mut gain3 = [0.0f32; 3 * BLOCK];
            for (g3, &g) in gain3.chunks_exact_mut(3).zip(&gain) {
                g3.copy_from_slice(&[g, g, g]);
            }
            let (sf, of) = (sb.as_flattened(), ob.as_flattened_mut());
            for ((o, &x), &g) in of.iter_mut().zip(sf).zip(&gain3) {
                *o = clip01(x.pos() * g);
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
