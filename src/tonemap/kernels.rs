//! The per-pixel mapping loops of [`super::Prepared::apply_rgb_into`], in f32.
//!
//! Why this shape: f64 per-pixel closures with the colour-mode branch inside the loop pay
//! for f64 `exp2`, libm `floor`/`round` calls (the baseline x86-64 target has no SSE4.1)
//! and per-pixel f64↔f32 conversions, and do not vectorise. Here each colour mode has its
//! own loop, the curve is an f32 closure inlined into it, and the work goes in blocks of
//! [`BLOCK`] pixels whose inner loops are branch-free, so LLVM vectorises them.
//! docs/performance.md has the measurements behind this module's choices.
//!
//! Accuracy: display values are n ∈ [0, 1]; f32 arithmetic and the f32 log2/exp2 of
//! [`super::fastmath`] keep them within ~2·10⁻⁶ of the f64 reference
//! ([`super::Prepared::map_pixel`]), far below 8-bit display resolution (2·10⁻³) and
//! inside the 1e-5 of the operators' test vectors (checked by a unit test in `mod.rs`).
//!
//! Vector width: every task runs through pulp's runtime dispatch
//! ([`OnWidestSimd`]), which compiles the same loops for AVX-512 and AVX2 and picks the
//! widest the CPU has, with the x86-64 baseline (SSE2) as the fallback; the `unsafe` of
//! calling target-feature code stays inside pulp. The streaming floor of
//! `benches/tonemap.rs` goes through the same dispatch.
//!
//! Determinism: each output pixel depends on its input pixel only; the clipped count is
//! an integer sum. Every operation is rounded alike on every ISA: separate multiplies and
//! adds never fuse, and the explicit multiply-adds of the power laws
//! ([`super::fastmath::madd`]) are the FMA instruction on AVX2 and AVX-512 and the same
//! correctly rounded result from f64 arithmetic on the SSE2 fallback. So the output bits
//! are the same on every CPU (tested against the baseline).

use super::select::{clip01, max_sel, Pos};
use crate::color::{LUMA_B, LUMA_G, LUMA_R, RGB_TO_XYZ};
use rayon::prelude::*;

/// Pixels per parallel task.
const TASK: usize = 16 * 1024;
/// Pixels per inner block: its scratch arrays live on the stack and stay in L1, and its
/// inner loops are long enough to vectorise (docs/performance.md compares block sizes).
const BLOCK: usize = 32;
/// How many blocks ahead [`run_task`] touches the source, so that the lines of the blocks
/// to come are already on their way from memory while this one is mapped (the distance:
/// docs/performance.md).
const AHEAD: usize = 8;

/// The smallest f32 ≥ `x` (x ≥ 0), so `c < f32_at_least(lo)` ⇔ `(c as f64) < lo`.
pub fn f32_at_least(x: f64) -> f32 {
    let l = x as f32;
    if (l as f64) < x {
        f32::from_bits(l.to_bits() + 1)
    } else {
        l
    }
}

/// A block's per-channel flags (0, or nonzero with bit 0 set), with two elements of
/// padding for [`pixels_flagged`]; the elements past a short block stay 0. The channel
/// kernel's are `u32`: its compare masks then need no packing to bytes. Ferwerda's stay
/// bytes, which measured faster there (docs/performance.md).
type Flags<T> = [T; 3 * BLOCK + 2];

/// 1 at each element of [`Flags`] that starts a pixel.
const PIXEL_STARTS: [u32; 3 * BLOCK] = {
    let mut starts = [0u32; 3 * BLOCK];
    let mut i = 0;
    while i < 3 * BLOCK {
        starts[i] = 1;
        i += 3;
    }
    starts
};

/// How many pixels of a block have a flagged channel: the OR of each element with the
/// next two, kept where a pixel starts, summed. Unlike a per-pixel OR over triples (a
/// scalar loop), every step is a vector operation.
#[inline(always)]
fn pixels_flagged<T: Copy + std::ops::BitOr<Output = T> + Into<u32>>(flag: &Flags<T>) -> usize {
    let mut n = 0u32;
    for j in 0..3 * BLOCK {
        n += (flag[j] | flag[j + 1] | flag[j + 2]).into() & PIXEL_STARTS[j];
    }
    n as usize
}

/// Each pixel's value repeated for its three channels.
#[inline(always)]
fn spread3(v: &[f32; BLOCK]) -> [f32; 3 * BLOCK] {
    let mut v3 = [0.0f32; 3 * BLOCK];
    for (v3, &v) in v3.chunks_exact_mut(3).zip(v) {
        v3.copy_from_slice(&[v, v, v]);
    }
    v3
}

/// A mapping loop over one block of at most [`BLOCK`] pixels: returns the clipped pixel
/// count. Impls mark `block` `#[inline(always)]`, so it is compiled into
/// [`OnWidestSimd`]'s dispatch target.
trait Kernel: Sync {
    /// `fused`: the ISA has FMA (see [`super::fastmath::madd`]).
    fn block(&self, src: &[[f32; 3]], out: &mut [[f32; 3]], fused: bool) -> usize;
}

/// One task: the blocks in order, each after reading one value per 64-byte line of the
/// block [`AHEAD`] blocks on. Those loads start the next cache misses while this block
/// computes; with the hardware prefetcher alone, the memory stream and the arithmetic of
/// the slow operators add up instead of overlapping. The touched values only feed
/// `black_box`.
#[inline(always)]
fn run_task<K: Kernel>(kernel: &K, src: &[[f32; 3]], out: &mut [[f32; 3]], fused: bool) -> usize {
    const FLOATS_PER_LINE: usize = 64 / std::mem::size_of::<f32>();
    let flat = src.as_flattened();
    let mut touched = 0.0f32;
    let mut clipped = 0usize;
    for (i, (sb, ob)) in src.chunks(BLOCK).zip(out.chunks_mut(BLOCK)).enumerate() {
        let ahead = (i + AHEAD) * 3 * BLOCK;
        if ahead + 3 * BLOCK <= flat.len() {
            for line in 0..3 * BLOCK / FLOATS_PER_LINE {
                touched += flat[ahead + line * FLOATS_PER_LINE];
            }
        }
        clipped += kernel.block(sb, ob, fused);
    }
    std::hint::black_box(touched);
    clipped
}

/// One task of a kernel, run by pulp's runtime dispatch with the widest vector ISA the
/// CPU has (AVX-512, AVX2, or the SSE2 baseline). The loops are the same plain Rust for
/// every ISA and round every operation the same way (the module doc: how, with the
/// multiply-adds), so the output is bit-identical (tested below).
struct OnWidestSimd<'a, K> {
    kernel: &'a K,
    src: &'a [[f32; 3]],
    out: &'a mut [[f32; 3]],
}

impl<K: Kernel> pulp::WithSimd for OnWidestSimd<'_, K> {
    type Output = usize;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        // Every pulp ISA but the scalar fallback (AVX2 + FMA, AVX-512) has FMA.
        run_task(self.kernel, self.src, self.out, !S::IS_SCALAR)
    }
}

/// Run `kernel` over fixed tasks in parallel; the sum of clipped pixels.
fn par_tasks<K: Kernel>(out: &mut [[f32; 3]], src: &[[f32; 3]], kernel: &K) -> usize {
    let arch = pulp::Arch::new();
    out.par_chunks_mut(TASK)
        .zip(src.par_chunks(TASK))
        .map(|(out, src)| arch.dispatch(OnWidestSimd { kernel, src, out }))
        .sum()
}

/// A tone curve `n = f(x)` as two stages, each run as its own loop over a block:
/// `inner(x)` first for the whole block, then `outer(x, inner(x))`.
///
/// Why two loops: a power law is log2, then exp2, one dependent chain of ~40 operations.
/// On a CPU with a small floating-point scheduler (AMD Zen 1, whose 256-bit operations
/// also issue as two halves) the chain of one vector fills the window, so the next vector's
/// independent work cannot start; as two loops over the block, consecutive vectors' chains
/// overlap (`scripts/pow_chain.c` measures both forms; docs/performance.md has the figures).
/// The split changes no operation, so the bits are the same (tested).
pub trait Stages: Sync {
    /// Whether `outer` does work of its own. The channel kernel runs a one-stage curve in
    /// one loop, since a second loop over the scratch array only costs there; the ratio
    /// kernel always splits, as its gain division is a second stage of its own.
    const TWO: bool;
    fn inner(&self, x: f32, fused: bool) -> f32;
    fn outer(&self, x: f32, t: f32, fused: bool) -> f32;
}

/// A one-stage curve: all of `f` in the first loop, the clipping in the second.
pub struct OneStage<F>(pub F);

impl<F: Fn(f32, bool) -> f32 + Sync> Stages for OneStage<F> {
    const TWO: bool = false;
    #[inline(always)]
    fn inner(&self, x: f32, fused: bool) -> f32 {
        (self.0)(x, fused)
    }
    #[inline(always)]
    fn outer(&self, _x: f32, t: f32, _fused: bool) -> f32 {
        t
    }
}

/// A two-stage curve `outer(x, inner(x))`.
pub struct TwoStage<A, B>(pub A, pub B);

impl<A: Fn(f32, bool) -> f32 + Sync, B: Fn(f32, f32, bool) -> f32 + Sync> Stages
    for TwoStage<A, B>
{
    const TWO: bool = true;
    #[inline(always)]
    fn inner(&self, x: f32, fused: bool) -> f32 {
        (self.0)(x, fused)
    }
    #[inline(always)]
    fn outer(&self, x: f32, t: f32, fused: bool) -> f32 {
        (self.1)(x, t, fused)
    }
}

/// Per channel (and scale): `n_c = f(max(C_c, 0))`; a pixel clips when a channel maps
/// above 1 or lies below the window's `lo` (0: no window).
pub fn channel<F: Stages>(out: &mut [[f32; 3]], src: &[[f32; 3]], f: F, lo: f32) -> usize {
    // Without a window (lo = 0) `x < lo` is false for every x ≥ 0: a const parameter
    // drops its compare from the loop.
    if lo > 0.0 {
        par_tasks(out, src, &Channel::<F, true> { f, lo })
    } else {
        par_tasks(out, src, &Channel::<F, false> { f, lo })
    }
}

struct Channel<F, const WINDOW: bool> {
    f: F,
    lo: f32,
}

impl<F: Stages, const WINDOW: bool> Kernel for Channel<F, WINDOW> {
    #[inline(always)]
    fn block(&self, sb: &[[f32; 3]], ob: &mut [[f32; 3]], fused: bool) -> usize {
        let (f, lo) = (&self.f, self.lo);
        let (sf, of) = (sb.as_flattened(), ob.as_flattened_mut());
        let mut inner = [0.0f32; 3 * BLOCK];
        if F::TWO {
            for (&x, t) in sf.iter().zip(inner.iter_mut()) {
                *t = f.inner(x.pos(), fused);
            }
        }
        let mut flag: Flags<u32> = [0; 3 * BLOCK + 2];
        for (((&x, &t), o), fl) in sf
            .iter()
            .zip(&inner)
            .zip(of.iter_mut())
            .zip(flag.iter_mut())
        {
            let x = x.pos();
            // A constant branch: one-stage curves run all of `f` here, in one loop.
            let v = if F::TWO {
                f.outer(x, t, fused)
            } else {
                f.inner(x, fused)
            };
            // The compare's all-ones mask as it is (`pixels_flagged` keeps bit 0): no `& 1`.
            *fl = 0u32.wrapping_sub(((v > 1.0) | (WINDOW & (x < lo))) as u32);
            *o = clip01(v);
        }
        pixels_flagged(&flag)
    }
}

/// Ratio (chromaticity-preserving): `n_c = C_c·f(Y)/Y`, 0 where Y = 0; a pixel clips
/// when a channel maps above 1 or `0 < Y < lo`.
///
/// Every loop below runs over whole arrays (the tail of a short block holds Y = 0, which
/// maps to gain 0 and no clip), so each is a plain vector loop; the clip test uses the
/// largest channel, `max_c(C_c·g) = max_c(C_c)·g` exactly for g ≥ 0 (rounding is
/// monotone) and no channel exceeds 1 for g < 0. A per-pixel loop over `[f32; 3]` would
/// be scalar on SSE2.
pub fn ratio<F: Stages>(out: &mut [[f32; 3]], src: &[[f32; 3]], f: F, lo: f32) -> usize {
    par_tasks(out, src, &Ratio { f, lo })
}

struct Ratio<F> {
    f: F,
    lo: f32,
}

impl<F: Stages> Kernel for Ratio<F> {
    #[inline(always)]
    fn block(&self, sb: &[[f32; 3]], ob: &mut [[f32; 3]], fused: bool) -> usize {
        let (f, lo) = (&self.f, self.lo);
        let mut y = [0.0f32; BLOCK];
        let mut mx = [0.0f32; BLOCK];
        for ((c, y), mx) in sb.iter().zip(y.iter_mut()).zip(mx.iter_mut()) {
            let (r, g, b) = (c[0].pos(), c[1].pos(), c[2].pos());
            *y = LUMA_R * r + LUMA_G * g + LUMA_B * b;
            *mx = max_sel(max_sel(r, g), b);
        }
        let mut inner = [0.0f32; BLOCK];
        for (&y, t) in y.iter().zip(inner.iter_mut()) {
            *t = f.inner(y, fused);
        }
        let mut gain = [0.0f32; BLOCK];
        let mut flag = [0u32; BLOCK];
        for i in 0..BLOCK {
            let y = y[i];
            let v = f.outer(y, inner[i], fused);
            let g = if y > 0.0 { v / y } else { 0.0 };
            gain[i] = g;
            // `&`, not `&&`: a short circuit is a branch, and the loop would not vectorise.
            flag[i] = (mx[i] * g > 1.0) as u32 | ((y > 0.0) & (y < lo)) as u32;
        }
        let gain3 = spread3(&gain);
        let (sf, of) = (sb.as_flattened(), ob.as_flattened_mut());
        for ((o, &x), &g) in of.iter_mut().zip(sf).zip(&gain3) {
            *o = clip01(x.pos() * g);
        }
        flag.iter().sum::<u32>() as usize
    }
}

/// Ferwerda 1996's colour formula `n_c = a·C_c + b·V`, a = mp/Ldmax, b = k·ms/Ldmax,
/// V the scotopic luminance (computed in f32).
pub fn ferwerda(out: &mut [[f32; 3]], src: &[[f32; 3]], a: f32, b: f32) -> usize {
    par_tasks(out, src, &Ferwerda { a, b })
}

struct Ferwerda {
    a: f32,
    b: f32,
}

impl Kernel for Ferwerda {
    #[inline(always)]
    fn block(&self, sb: &[[f32; 3]], ob: &mut [[f32; 3]], _fused: bool) -> usize {
        let (a, b) = (self.a, self.b);
        let mut sc = [0.0f32; BLOCK];
        for (c, sc) in sb.iter().zip(sc.iter_mut()) {
            *sc = b * scotopic_f32([c[0].pos(), c[1].pos(), c[2].pos()]);
        }
        // Then, as in the ratio kernel, the scotopic term spread to the three channels and
        // one flat loop: a per-pixel loop over `[f32; 3]` with its `||` does not
        // vectorise.
        let sc3 = spread3(&sc);
        let (sf, of) = (sb.as_flattened(), ob.as_flattened_mut());
        let mut flag: Flags<u8> = [0; 3 * BLOCK + 2];
        for (((&x, o), fl), &s) in sf.iter().zip(of.iter_mut()).zip(flag.iter_mut()).zip(&sc3) {
            let v = a * x.pos() + s;
            *fl = (v > 1.0) as u8;
            *o = clip01(v);
        }
        pixels_flagged(&flag)
    }
}

/// [`RGB_TO_XYZ`] in f32, each entry rounded to the nearest f32.
const XYZ_F32: [[f32; 3]; 3] = {
    let mut m = [[0.0f32; 3]; 3];
    let mut i = 0;
    while i < 9 {
        m[i / 3][i % 3] = RGB_TO_XYZ[i / 3][i % 3] as f32;
        i += 1;
    }
    m
};

/// Scotopic luminance `V = Y·[1.33·(1 + (Y+Z)/X) − 1.68]` in f32 (0 if X ≤ 0), the f32
/// twin of [`crate::color::scotopic_luminance`].
#[inline(always)]
fn scotopic_f32(c: [f32; 3]) -> f32 {
    let [mx, my, mz] = XYZ_F32;
    let x = mx[0] * c[0] + mx[1] * c[1] + mx[2] * c[2];
    let y = my[0] * c[0] + my[1] * c[1] + my[2] * c[2];
    let z = mz[0] * c[0] + mz[1] * c[1] + mz[2] * c[2];
    let v = y * (1.33 * (1.0 + (y + z) / x.max(f32::MIN_POSITIVE)) - 1.68);
    if x > 0.0 {
        v.pos()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tonemap::fastmath::{exp2_f32, log2_f32, madd};
    use crate::tonemap::select::clamp_sel;
    use pulp::Simd;

    /// Radiance values with every edge a kernel must survive (0, negatives, NaN, ∞,
    /// subnormals, values far outside [Lmin, Lmax]) among log-uniform colours.
    fn edge_pixels(n: usize) -> Vec<[f32; 3]> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut u = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let edges = [
            0.0,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            1e-42,
            f32::MIN_POSITIVE,
            1e-30,
            1e30,
            f32::MAX,
        ];
        (0..n)
            .map(|i| {
                let l = 10f32.powf(-4.0 + 9.0 * u());
                let mut c = [l * (0.2 + u()), l * (0.2 + u()), l * (0.2 + u())];
                if i % 7 == 3 {
                    c[i % 3] = edges[(i / 7) % edges.len()];
                }
                c
            })
            .collect()
    }

    /// `kernel` over all of `src` as one task compiled for `simd`'s ISA.
    fn on_isa<S: Simd, K: Kernel>(simd: S, kernel: &K, src: &[[f32; 3]]) -> (Vec<[f32; 3]>, usize) {
        let mut out = vec![[0.0f32; 3]; src.len()];
        let task = OnWidestSimd {
            kernel,
            src,
            out: &mut out,
        };
        let clipped = simd.vectorize(task);
        (out, clipped)
    }

    /// `kernel` through each vector ISA this CPU has must give the bits and clipped count
    /// of the same loops as the fallback runs them (the crate's target ISA, multiply-adds
    /// by `fma_exact`), which is what the plain call below runs; the vector ISAs' use the
    /// FMA instruction.
    fn same_bits_on_every_isa<K: Kernel>(name: &str, kernel: &K, src: &[[f32; 3]]) {
        let mut base = vec![[0.0f32; 3]; src.len()];
        let base_clipped = run_task(kernel, src, &mut base, false);
        let mut tried = Vec::new();
        let mut check = |isa: &str, out: &[[f32; 3]], clipped: usize| {
            tried.push(isa.to_string());
            assert_eq!(clipped, base_clipped, "{name} on {isa}: clipped count");
            for (i, (a, b)) in out.iter().zip(&base).enumerate() {
                assert_eq!(
                    a.map(f32::to_bits),
                    b.map(f32::to_bits),
                    "{name} on {isa}, pixel {i} {:?}: {a:?} vs baseline {b:?}",
                    src[i]
                );
            }
        };
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(simd) = pulp::x86::V3::try_new() {
                let (out, c) = on_isa(simd, kernel, src);
                check("AVX2", &out, c);
            }
            if let Some(simd) = pulp::x86::V4::try_new() {
                let (out, c) = on_isa(simd, kernel, src);
                check("AVX-512", &out, c);
            }
        }
        let (out, c) = on_isa(pulp::Scalar, kernel, src);
        check("scalar fallback", &out, c);
        let mut out = vec![[0.0f32; 3]; src.len()];
        let c = par_tasks(&mut out, src, kernel);
        check("dispatched", &out, c);
        eprintln!("{name}: baseline = {}", tried.join(" = "));
    }

    #[test]
    fn every_isa_gives_the_baseline_bits() {
        // 3 tasks and a short last block.
        let src = edge_pixels(2 * TASK + 3 * BLOCK + 17);
        let pow = |c: f32, fused: bool| {
            let p = exp2_f32(madd(fused, 0.61, log2_f32(c, fused), -3.2), fused);
            if c >= f32::MIN_POSITIVE {
                p
            } else {
                0.0
            }
        };
        same_bits_on_every_isa(
            "channel pow",
            &Channel::<_, false> {
                f: OneStage(pow),
                lo: 0.0,
            },
            &src,
        );
        let window = |x: f32, _| 0.01 * clamp_sel(x, 0.5, 300.0) - 0.005;
        same_bits_on_every_isa(
            "channel window",
            &Channel::<_, true> {
                f: OneStage(window),
                lo: 0.5,
            },
            &src,
        );
        same_bits_on_every_isa(
            "ratio pow",
            &Ratio {
                f: OneStage(pow),
                lo: 0.0,
            },
            &src,
        );
        let expo = |x: f32, fused| 1.0 - exp2_f32(-0.02 * x, fused);
        same_bits_on_every_isa(
            "ratio exponential",
            &Ratio {
                f: OneStage(expo),
                lo: 1e-3,
            },
            &src,
        );
        same_bits_on_every_isa(
            "ferwerda",
            &Ferwerda {
                a: 0.004,
                b: 0.0007,
            },
            &src,
        );
    }

    /// The element-wise pixel count equals the per-pixel OR over channel triples, for
    /// every block length and random flags, in both flag types.
    #[test]
    fn pixels_flagged_counts_pixels() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for len in 0..=BLOCK {
            for _ in 0..50 {
                let mut flag: Flags<u8> = [0; 3 * BLOCK + 2];
                for f in &mut flag[..3 * len] {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    *f = state.is_multiple_of(5) as u8;
                }
                let want = flag[..3 * len]
                    .chunks_exact(3)
                    .filter(|p| p.iter().any(|&f| f != 0))
                    .count();
                assert_eq!(pixels_flagged(&flag), want, "{len} pixels: {flag:?}");
                // The channel kernel's flags are all-ones masks.
                let wide: Flags<u32> = flag.map(|f| 0u32.wrapping_sub(f as u32));
                assert_eq!(pixels_flagged(&wide), want, "{len} pixels: {wide:?}");
            }
        }
    }

    /// The power law as two stages (what `Prepared` runs): the same bits on every ISA,
    /// and the same bits and clipped count as the one-loop form, since the split only
    /// moves operations between loops.
    #[test]
    fn two_stages_give_the_one_stage_bits() {
        let src = edge_pixels(2 * TASK + 3 * BLOCK + 17);
        let one = |c: f32, fused: bool| {
            let p = exp2_f32(madd(fused, 0.61, log2_f32(c, fused), -3.2), fused);
            if c >= f32::MIN_POSITIVE {
                p + 0.01
            } else {
                0.01
            }
        };
        let inner = |c: f32, fused: bool| madd(fused, 0.61, log2_f32(c, fused), -3.2);
        let outer = |c: f32, t: f32, fused: bool| {
            let p = exp2_f32(t, fused);
            if c >= f32::MIN_POSITIVE {
                p + 0.01
            } else {
                0.01
            }
        };
        let same = |name: &str, a: &(Vec<[f32; 3]>, usize), b: &(Vec<[f32; 3]>, usize)| {
            assert_eq!(a.1, b.1, "{name}: clipped count");
            for (i, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
                assert_eq!(
                    x.map(f32::to_bits),
                    y.map(f32::to_bits),
                    "{name}, pixel {i}"
                );
            }
        };
        let run = |k: &dyn Fn(&mut [[f32; 3]]) -> usize| {
            let mut out = vec![[0.0f32; 3]; src.len()];
            let c = k(&mut out);
            (out, c)
        };
        let channel_two = Channel::<_, false> {
            f: TwoStage(inner, outer),
            lo: 0.0,
        };
        same_bits_on_every_isa("channel pow, two stages", &channel_two, &src);
        same(
            "channel",
            &run(&|o| run_task(&channel_two, &src, o, false)),
            &run(&|o| {
                run_task(
                    &Channel::<_, false> {
                        f: OneStage(one),
                        lo: 0.0,
                    },
                    &src,
                    o,
                    false,
                )
            }),
        );
        let ratio_two = Ratio {
            f: TwoStage(inner, outer),
            lo: 1e-3,
        };
        same_bits_on_every_isa("ratio pow, two stages", &ratio_two, &src);
        same(
            "ratio",
            &run(&|o| run_task(&ratio_two, &src, o, false)),
            &run(&|o| {
                run_task(
                    &Ratio {
                        f: OneStage(one),
                        lo: 1e-3,
                    },
                    &src,
                    o,
                    false,
                )
            }),
        );
    }
}
