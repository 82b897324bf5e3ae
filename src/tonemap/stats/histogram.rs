//! The base-2 log histogram of min-info-loss: its bins (`bin_of`), the exact table that
//! bins a value without a log2 ([`BinTable`]), and the histogram the statistics pass fills.

use rayon::prelude::*;

/// Octaves covered by the base-2 log histogram below the largest component (docs/operators.md,
/// min-info-loss).
pub const HIST_OCTAVES: f64 = 30.0;

/// Width of one histogram bin in log2 units (thesis example d = 0.005).
pub const HIST_BIN_WIDTH: f64 = 0.005;
/// Number of histogram bins, `round(30/d) + 1`.
pub const HIST_BINS: usize = 6001;

/// The base-2 log histogram of min-info-loss (docs/operators.md), for the component and the
/// pixel unit.
#[derive(Debug, Clone)]
pub struct LogHistogram {
    /// Lower end `lo = top·2^-30`; values ≤ lo (zeros included) go to bin 0.
    pub lo: f64,
    /// log2 of `lo`.
    pub log2_lo: f64,
    /// Bin width d in log2 units.
    pub bin_width: f64,
    /// Component unit: one entry per R, G, B value (3 per pixel), `HIST_BINS` bins.
    pub component: Vec<u64>,
    /// Pixel unit: per pixel (row-major) its min and max component bin, packed as
    /// `klo << 16 | khi` ([`HIST_BINS`] < 2¹⁶); the window search is O(N + K) over it.
    pub pixel_bins: Vec<u32>,
    /// Pixel luminance Y histogram on the same bins (for plots).
    pub luminance: Vec<u64>,
}

impl LogHistogram {
    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.component.len()
    }
    /// The pixel unit's `(klo, khi)` of pixel `i`.
    #[inline]
    pub fn pixel_bin_pair(&self, i: usize) -> (usize, usize) {
        let v = self.pixel_bins[i];
        ((v >> 16) as usize, (v & 0xffff) as usize)
    }
    /// Bin index of a value.
    #[inline]
    pub fn bin_of(&self, x: f64) -> usize {
        bin_of(
            x,
            self.lo,
            self.log2_lo,
            self.bin_width,
            self.component.len(),
        )
    }
    /// Value at the (lower) centre of bin `k`: `lo·2^(k·d)`.
    pub fn value_of_bin(&self, k: f64) -> f64 {
        self.lo * (k * self.bin_width).exp2()
    }
}

/// Bin of `x`: `clamp(floor((log2 max(x,lo) − log2 lo)/d + 0.5), 0, K−1)`.
#[inline]
pub fn bin_of(x: f64, lo: f64, log2_lo: f64, d: f64, bins: usize) -> usize {
    if !(x > lo) {
        return 0;
    }
    let k = ((x.log2() - log2_lo) / d + 0.5).floor();
    (k.max(0.0) as usize).min(bins - 1)
}

/// log2 of the number of [`BinTable`] buckets per octave. A bucket (at most 2⁻⁹ relative
/// width) is narrower than a bin (2^0.005 − 1 ≈ 3.5·10⁻³ relative), so it holds at most
/// one bin boundary.
const BUCKET_BITS: u32 = 9;
/// f64 bits → bucket index: the exponent and the top [`BUCKET_BITS`] mantissa bits.
const BUCKET_SHIFT: u32 = 52 - BUCKET_BITS;

/// [`bin_of`] by table, identical to it for every input, instead of four f64 log2 a pixel
/// (three of them for the component bins) plus the guard-band test a fast log2 would need to
/// stay exact.
///
/// `bin_of` is a non-decreasing step function of x (log2, then monotone f64 operations), so
/// it is fixed by its boundaries: `thresholds[k − 1]` is the smallest f64 with bin ≥ k,
/// found by bisection on the f64 bit patterns (ordered like the values for x > 0) with
/// `bin_of` itself. A bucket of the f64 bit patterns stores the bin at its start and the
/// one boundary inside it (NaN if none): bin = `k0 + (x ≥ boundary)`. Building it takes 6000
/// bisections of 15 log2 each, in parallel; ~16 k buckets of 10 bytes.
pub struct BinTable {
    lo: f64,
    first_bucket: u64,
    k0: Vec<u16>,
    boundary: Vec<f64>,
}

impl BinTable {
    /// The table of `bin_of(·, lo, log2_lo, d, bins)` (`bins` ≤ 2¹⁶, lo > 0 normal).
    pub fn new(lo: f64, log2_lo: f64, d: f64, bins: usize) -> Self {
        assert!(bins <= 1 << 16 && lo > f64::MIN_POSITIVE && lo.is_finite());
        let bin = |x: f64| bin_of(x, lo, log2_lo, d, bins);
        let thresholds: Vec<f64> = (1..bins)
            .into_par_iter()
            .map(|k| {
                // Bracket the analytic boundary lo·2^((k − ½)d), widening if rounding put
                // it outside, then bisect to adjacent bit patterns a < b, bin(a) < k ≤ bin(b).
                let c = lo * ((k as f64 - 0.5) * d).exp2();
                let mut w = 1e-12;
                let (mut a, mut b) = (c * (1.0 - w), c * (1.0 + w));
                while bin(a) >= k {
                    w *= 16.0;
                    a = (c * (1.0 - w)).max(lo);
                }
                while bin(b) < k {
                    w *= 16.0;
                    b = c * (1.0 + w);
                }
                let (mut a, mut b) = (a.to_bits(), b.to_bits());
                while b - a > 1 {
                    let m = a + (b - a) / 2;
                    if bin(f64::from_bits(m)) >= k {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                f64::from_bits(b)
            })
            .collect();
        let first_bucket = lo.to_bits() >> BUCKET_SHIFT;
        // One bucket past the last boundary: from there on every x is in the top bin.
        let last_bucket = thresholds
            .last()
            .map_or(first_bucket, |t| t.to_bits() >> BUCKET_SHIFT)
            + 1;
        let n = (last_bucket - first_bucket + 1) as usize;
        let (mut k0, mut boundary) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut j = 0; // boundaries ≤ the current bucket's start
        for bucket in first_bucket..=last_bucket {
            let start = f64::from_bits(bucket << BUCKET_SHIFT);
            let end = f64::from_bits((bucket + 1) << BUCKET_SHIFT);
            while j < thresholds.len() && thresholds[j] <= start {
                j += 1;
            }
            k0.push(j as u16);
            let inside = thresholds.get(j).filter(|&&t| t < end);
            assert!(
                thresholds.get(j + 1).is_none_or(|&t| t >= end),
                "two bin boundaries in one bucket"
            );
            // NaN: `x ≥ NaN` is false for every x, ∞ included.
            boundary.push(inside.copied().unwrap_or(f64::NAN));
        }
        BinTable {
            lo,
            first_bucket,
            k0,
            boundary,
        }
    }

    /// The bin of `x` (any f64; NaN and x ≤ lo: 0).
    #[inline(always)]
    pub fn bin(&self, x: f64) -> usize {
        if x > self.lo {
            // x > lo, so its bucket is at or after lo's.
            let i = ((x.to_bits() >> BUCKET_SHIFT) - self.first_bucket)
                .min(self.k0.len() as u64 - 1) as usize;
            self.k0[i] as usize + (x >= self.boundary[i]) as usize
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bin table equals the reference on random values and on values a few ulps
    /// either side of every bin boundary (f32 components and f64 luminances), for several tops.
    #[test]
    fn bin_table_equals_bin_of() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for &top in &[1.0f64, 3.7, 1234.5, 1.7e-3, 65504.0, 2.0f64.powi(20), 3e38] {
            let lo = top * (-HIST_OCTAVES).exp2();
            let l2 = lo.log2();
            let (d, k) = (HIST_BIN_WIDTH, HIST_BINS);
            let t = BinTable::new(lo, l2, d, k);
            for _ in 0..200_000 {
                let x = top * (-32.0 * rnd()).exp2() * 1.001;
                for x in [x, x as f32 as f64] {
                    assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
                }
            }
            for x in [0.0, -1.0, lo, f64::NAN, f64::INFINITY, f64::MAX] {
                assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
            }
            for b in 0..k {
                let edge = lo * ((b as f64 - 0.5) * d).exp2();
                let (mut v32, mut v64) = (edge as f32, edge);
                for _ in 0..4 {
                    v32 = f32::from_bits(v32.to_bits().saturating_sub(1));
                    v64 = f64::from_bits(v64.to_bits().saturating_sub(1));
                }
                for _ in 0..9 {
                    for x in [v32 as f64, v64] {
                        assert_eq!(t.bin(x), bin_of(x, lo, l2, d, k), "x = {x:e}");
                    }
                    v32 = f32::from_bits(v32.to_bits() + 1);
                    v64 = f64::from_bits(v64.to_bits() + 1);
                }
            }
        }
    }
}
