//! The fused statistics pass: one parallel pass over the pixels for every sum, extremum
//! and count of [`super::ImageStats`] and the log histogram.
//!
//! Deterministic: the float sums are taken per chunk of [`CHUNK`] pixels, collected by
//! chunk index and added in that order, so their rounding does not depend on the thread
//! count; maxima, minima and the integer counts do not depend on the order at all.

use super::histogram::{BinTable, LogHistogram, HIST_BINS, HIST_BIN_WIDTH, HIST_OCTAVES};
use super::{CHUNK, EMITTER_FRACTION_THRESHOLD};
use crate::color::{luminance_f64, scotopic_luminance};
use crate::image::LOG_AVERAGE_MIN_CD_M2;
use crate::tonemap::fastmath;
use crate::tonemap::select::{max_sel, min_sel, Pos};
use rayon::prelude::*;

/// Pixels whose ln Y [`fused_pass`] computes ahead of the rest of their statistics.
const LN_BLOCK: usize = 64;

/// The fused pass's sums, extrema and counts over some pixels (one chunk, or all).
#[derive(Clone, Copy)]
pub(super) struct Partial {
    /// Largest luminance Y, cd/m².
    pub(super) max_y: f64,
    /// Smallest Y > 0 (∞: none yet).
    pub(super) min_y: f64,
    /// Smallest channel value > 0 (∞: none yet).
    pub(super) min_c: f64,
    /// Σ Y over all pixels.
    pub(super) sum_y: f64,
    /// Σ Y over the pixels with 0 < Y < hot.
    pub(super) sum_hot: f64,
    /// How many pixels have 0 < Y < hot.
    pub(super) n_hot: usize,
    /// Σ ln Y over the pixels with Y > `LOG_AVERAGE_MIN_CD_M2`.
    pub(super) sum_ln: f64,
    /// How many pixels that is.
    pub(super) n_ln: usize,
    /// Largest scotopic luminance V.
    pub(super) max_v: f64,
    /// Pixels counted as emitters (`EMITTER_FRACTION_THRESHOLD`).
    pub(super) emit: usize,
    /// Largest channel value over the non-emitting pixels.
    pub(super) max_c_ne: f64,
    /// Largest Y over the non-emitting pixels.
    pub(super) max_y_ne: f64,
    /// How many non-emitting pixels.
    pub(super) n_ne: usize,
    /// Σ var_i over all pixels (variance channel), (cd/m²)².
    pub(super) var_y: f64,
    /// Σ var_i over the pixels with 0 < Y < hot.
    pub(super) var_hot: f64,
    /// Σ var_i/Y_i² over the pixels of the log average (Var(ln Y_i) to first order).
    pub(super) var_ln: f64,
}

impl Partial {
    fn new() -> Self {
        Partial {
            max_y: 0.0,
            min_y: f64::INFINITY,
            min_c: f64::INFINITY,
            sum_y: 0.0,
            sum_hot: 0.0,
            n_hot: 0,
            sum_ln: 0.0,
            n_ln: 0,
            max_v: 0.0,
            emit: 0,
            max_c_ne: 0.0,
            max_y_ne: 0.0,
            n_ne: 0,
            var_y: 0.0,
            var_hot: 0.0,
            var_ln: 0.0,
        }
    }
    fn merge(&mut self, p: &Partial) {
        self.max_y = self.max_y.max(p.max_y);
        self.min_y = self.min_y.min(p.min_y);
        self.min_c = self.min_c.min(p.min_c);
        self.sum_y += p.sum_y;
        self.sum_hot += p.sum_hot;
        self.n_hot += p.n_hot;
        self.sum_ln += p.sum_ln;
        self.n_ln += p.n_ln;
        self.max_v = self.max_v.max(p.max_v);
        self.emit += p.emit;
        self.max_c_ne = self.max_c_ne.max(p.max_c_ne);
        self.max_y_ne = self.max_y_ne.max(p.max_y_ne);
        self.n_ne += p.n_ne;
        self.var_y += p.var_y;
        self.var_hot += p.var_hot;
        self.var_ln += p.var_ln;
    }
}

/// Per-thread state of the fused pass: float partials by chunk index (summed in index
/// order afterwards), and the integer histograms (order-free).
struct Acc {
    partials: Vec<(usize, Partial)>,
    hc: Vec<u64>,
    hy: Vec<u64>,
}

/// One pass over the pixels for every statistic and the histogram, given the top value.
pub(super) fn fused_pass(
    rgb: &[[f32; 3]],
    mask: Option<&[f32]>,
    var: Option<&[f32]>,
    hot: f64,
    top: f64,
) -> (Partial, LogHistogram) {
    let top = if top > 0.0 { top } else { 1.0 };
    let lo = top * (-HIST_OCTAVES).exp2();
    let log2_lo = lo.log2();
    let d = HIST_BIN_WIDTH;
    let k = HIST_BINS;
    let table = BinTable::new(lo, log2_lo, d, k);
    let new_acc = || Acc {
        partials: Vec::new(),
        hc: vec![0u64; 3 * k],
        hy: vec![0u64; k],
    };
    // The pixel unit's (klo, khi) per pixel, packed: a dense O(N) store, not a hash-map
    // insert per pixel.
    let mut pixel_bins = vec![0u32; rgb.len()];
    let acc = rgb
        .par_chunks(CHUNK)
        .zip(pixel_bins.par_chunks_mut(CHUNK))
        .enumerate()
        .fold(new_acc, |mut a, (ci, (chunk, keys))| {
            let mut p = Partial::new();
            let range = ci * CHUNK..ci * CHUNK + chunk.len();
            // Zeros stand in for a missing variance channel or mask (the outputs that
            // depend on them are dropped then), so the loop zips slices: no per-pixel
            // Option test or bounds check.
            static ZEROS: [f32; CHUNK] = [0.0; CHUNK];
            let vars = var.map_or(&ZEROS[..chunk.len()], |v| &v[range.clone()]);
            let emitter = mask.map_or(&ZEROS[..chunk.len()], |m| &m[range]);
            // ln Y first, for a block of pixels: one pixel's log2 is a dependent chain of a
            // division and six multiply-adds, which in the fused loop below would leave the
            // next pixel's work waiting on a CPU with a small scheduler (Zen 1,
            // docs/performance.md). Apart, consecutive pixels' chains overlap.
            // The same function on the same Y, used in the same order: the same sums.
            let blocks = chunk
                .chunks(LN_BLOCK)
                .zip(keys.chunks_mut(LN_BLOCK))
                .zip(vars.chunks(LN_BLOCK).zip(emitter.chunks(LN_BLOCK)));
            for ((chunk, keys), (vars, emitter)) in blocks {
                let mut ln_y = [0.0f64; LN_BLOCK];
                for (c, l) in chunk.iter().zip(ln_y.iter_mut()) {
                    let y = luminance_f64([c[0].pos(), c[1].pos(), c[2].pos()]);
                    *l = fastmath::log2(y) * std::f64::consts::LN_2;
                }
                let pixels = chunk
                    .iter()
                    .zip(keys.iter_mut())
                    .zip(vars.iter().zip(emitter))
                    .zip(&ln_y);
                for (((c, key), (&vi, &em)), &ln_y) in pixels {
                    let c = [c[0].pos(), c[1].pos(), c[2].pos()];
                    let y = luminance_f64(c);
                    let mc = max_sel(max_sel(c[0], c[1]), c[2]) as f64;
                    p.max_y = max_sel(p.max_y, y);
                    let vi = vi.pos() as f64;
                    p.var_y += vi;
                    if y > 0.0 {
                        p.min_y = min_sel(p.min_y, y);
                        if y < hot {
                            p.sum_hot += y;
                            p.n_hot += 1;
                            p.var_hot += vi;
                        }
                    }
                    // Compare-selects, not a branch per channel.
                    let nz = |v: f32| if v > 0.0 { v } else { f32::INFINITY };
                    p.min_c = min_sel(
                        p.min_c,
                        min_sel(min_sel(nz(c[0]), nz(c[1])), nz(c[2])) as f64,
                    );
                    p.sum_y += y;
                    if y > LOG_AVERAGE_MIN_CD_M2 {
                        p.sum_ln += ln_y;
                        p.n_ln += 1;
                        p.var_ln += vi / (y * y);
                    }
                    // V ≤ 7.19·Y for non-negative Rec.709 RGB ((Y+Z)/X is largest, 5.67, for
                    // pure blue), so a pixel with 8·Y ≤ max V cannot raise the maximum: skip
                    // its division (the maximum is unchanged).
                    if 8.0 * y > p.max_v {
                        p.max_v = max_sel(p.max_v, scotopic_luminance(c));
                    }
                    if em > EMITTER_FRACTION_THRESHOLD {
                        p.emit += 1;
                    } else {
                        p.n_ne += 1;
                        p.max_c_ne = max_sel(p.max_c_ne, mc);
                        p.max_y_ne = max_sel(p.max_y_ne, y);
                    }
                    // Written out: `c.map(..)` compiles to an out-of-line call with a
                    // Vec-backed drop guard.
                    let b = [
                        table.bin(c[0] as f64),
                        table.bin(c[1] as f64),
                        table.bin(c[2] as f64),
                    ];
                    // One histogram per channel: a grey pixel's three channels share a bin, and
                    // three increments of one counter wait on each other through memory.
                    a.hc[b[0]] += 1;
                    a.hc[k + b[1]] += 1;
                    a.hc[2 * k + b[2]] += 1;
                    a.hy[table.bin(y)] += 1;
                    let klo = b[0].min(b[1]).min(b[2]) as u32;
                    let khi = b[0].max(b[1]).max(b[2]) as u32;
                    *key = klo << 16 | khi;
                }
            }
            a.partials.push((ci, p));
            a
        })
        .reduce(new_acc, |mut a, b| {
            a.partials.extend(b.partials);
            for (x, y) in a.hc.iter_mut().zip(&b.hc) {
                *x += y;
            }
            for (x, y) in a.hy.iter_mut().zip(&b.hy) {
                *x += y;
            }
            a
        });
    let Acc {
        mut partials,
        hc,
        hy,
    } = acc;
    let component: Vec<u64> = (0..k).map(|i| hc[i] + hc[k + i] + hc[2 * k + i]).collect();
    partials.sort_unstable_by_key(|(i, _)| *i);
    let mut t = Partial::new();
    for (_, p) in &partials {
        t.merge(p);
    }
    (
        t,
        LogHistogram {
            lo,
            log2_lo,
            bin_width: d,
            component,
            pixel_bins,
            luminance: hy,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tonemap::stats::histogram::bin_of;
    use crate::tonemap::stats::DEFAULT_HOT_CD_M2;

    /// The fused pass's order-free outputs (extrema, histograms, pixel bins, counts) equal
    /// a plain per-pixel reference with `bin_of` and `scotopic_luminance`, with and without
    /// a mask, on pixels over 12 decades with zeros, negatives and single-channel colours.
    #[test]
    fn fused_pass_matches_reference() {
        let mut rnd = crate::tonemap::test_uniforms(0x2545_f491_4f6c_dd1d);
        let n = 3 * CHUNK + 123;
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|_| {
                let l = 10f64.powf(-6.0 + 12.0 * rnd());
                [0, 1, 2].map(|_| match (rnd() * 10.0) as u32 {
                    0 => 0.0,
                    1 => -1.0,
                    _ => (l * rnd()) as f32,
                })
            })
            .collect();
        // The largest V after a brighter grey: pure blue at 0.45 of the grey's Y has
        // V = 7.19·Y_blue, above the grey's V = 2.57·Y_grey, so a skip bound below 5.7 fails.
        let mut rgb = rgb;
        rgb[n - 2] = [2e6; 3];
        rgb[n - 1] = [0.0, 0.0, (0.45 * 2e6 / crate::color::LUMA[2]) as f32];
        let mask: Vec<f32> = (0..n).map(|i| (i % 7 == 0) as u32 as f32).collect();
        let top = rgb.iter().flatten().fold(0.0f32, |m, &v| m.max(v)) as f64;
        for m in [None, Some(&mask[..])] {
            let (t, h) = fused_pass(&rgb, m, None, DEFAULT_HOT_CD_M2, top);
            // The log sum in the pass's own order (pixels in a chunk, then chunks), so the
            // ln Y computed ahead of the rest must give the same bits.
            let mut sum_ln = 0.0f64;
            for chunk in rgb.chunks(CHUNK) {
                let mut s = 0.0f64;
                for c in chunk {
                    let y = luminance_f64(c.map(f32::pos));
                    if y > LOG_AVERAGE_MIN_CD_M2 {
                        s += fastmath::log2(y) * std::f64::consts::LN_2;
                    }
                }
                sum_ln += s;
            }
            assert_eq!(t.sum_ln.to_bits(), sum_ln.to_bits(), "sum of ln Y");
            let (lo, l2) = (h.lo, h.log2_lo);
            let bin = |x: f64| bin_of(x, lo, l2, HIST_BIN_WIDTH, HIST_BINS);
            let (mut hc, mut hy) = (vec![0u64; HIST_BINS], vec![0u64; HIST_BINS]);
            let (mut max_v, mut min_c, mut max_c_ne, mut emit) = (0.0f64, f64::INFINITY, 0.0, 0);
            for (i, c) in rgb.iter().enumerate() {
                let c = c.map(|v| v.max(0.0));
                let b = c.map(|v| bin(v as f64));
                b.iter().for_each(|&k| hc[k] += 1);
                hy[bin(luminance_f64(c))] += 1;
                let (klo, khi) = (*b.iter().min().unwrap(), *b.iter().max().unwrap());
                assert_eq!(h.pixel_bin_pair(i), (klo, khi));
                max_v = max_v.max(scotopic_luminance(c));
                for v in c.iter().filter(|v| **v > 0.0) {
                    min_c = min_c.min(*v as f64);
                }
                if m.is_some_and(|m| m[i] > EMITTER_FRACTION_THRESHOLD) {
                    emit += 1;
                } else {
                    max_c_ne = c.iter().fold(max_c_ne, |a: f64, &v| a.max(v as f64));
                }
            }
            assert_eq!(h.component, hc);
            assert_eq!(h.luminance, hy);
            assert_eq!((t.max_v, t.min_c, t.emit), (max_v, min_c, emit));
            assert_eq!(t.max_c_ne, max_c_ne);
        }
    }
}
