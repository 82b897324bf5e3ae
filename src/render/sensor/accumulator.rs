//! The running sums of one sensor element — a pixel or a diffusor — over its samples, and
//! what they give: the mean per channel, the variance of the mean luminance and the
//! variance of each channel's mean.

use glam::Vec3A;

use super::fixed::{Wide, MAX_MAGNITUDE, WORDS};
use crate::color::{luminance, LUMA_B, LUMA_G, LUMA_R};

/// Sums over the finite samples of one sensor element, as exact fixed-point integers
/// ([`super::fixed`]): the sums do not depend on the order the samples were added in, so
/// the sums of disjoint ranges of samples add up to exactly those of all of them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Accumulator {
    /// Σ of each channel.
    sum: [Wide; 3],
    /// Σ Y², Y the luminance of one sample.
    sum_y2: Wide,
    /// Σ of each channel's square.
    sum_sq: [Wide; 3],
    /// Samples added.
    n: u64,
}

/// 32-bit words of an [`Accumulator`]'s sums and count.
pub(crate) const ACCUMULATOR_WORDS: usize = 7 * WORDS + 2;

impl Accumulator {
    /// Add a sample; false (and nothing added) when a channel is NaN, infinite or larger in
    /// magnitude than the fixed-point sums allow ([`MAX_MAGNITUDE`]).
    #[inline]
    pub(crate) fn add(&mut self, sample: Vec3A) -> bool {
        if !(sample.abs().max_element() as f64 <= MAX_MAGNITUDE) {
            return false;
        }
        self.n += 1;
        let rgb = sample.to_array();
        for ((acc, sq), &v) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(&rgb) {
            acc.add(Wide::of(v as f64));
            // Exact: a product of two 24-bit mantissas fits in f64's 53.
            sq.add(Wide::of(v as f64 * v as f64));
        }
        let y = luminance(rgb) as f64;
        self.sum_y2.add(Wide::of(y * y));
        true
    }

    /// Add the sums of another range of samples.
    pub(crate) fn merge(&mut self, other: &Accumulator) {
        for c in 0..3 {
            self.sum[c].add(other.sum[c]);
            self.sum_sq[c].add(other.sum_sq[c]);
        }
        self.sum_y2.add(other.sum_y2);
        self.n += other.n;
    }

    /// The sums and the count as 32-bit words: Σ R, G, B, Σ Y², Σ R², G², B² (each
    /// [`WORDS`] words, least significant first), then n (low word first).
    pub(crate) fn words(&self) -> [u32; ACCUMULATOR_WORDS] {
        let mut out = [0u32; ACCUMULATOR_WORDS];
        let wides = self.sum.iter().chain([&self.sum_y2]).chain(&self.sum_sq);
        for (k, w) in wides.enumerate() {
            out[k * WORDS..(k + 1) * WORDS].copy_from_slice(&w.words());
        }
        out[7 * WORDS] = self.n as u32;
        out[7 * WORDS + 1] = (self.n >> 32) as u32;
        out
    }

    /// The accumulator of [`Self::words`].
    pub(crate) fn from_words(w: &[u32]) -> Accumulator {
        let wide = |k: usize| Wide::from_words(&w[k * WORDS..(k + 1) * WORDS]);
        Accumulator {
            sum: [wide(0), wide(1), wide(2)],
            sum_y2: wide(3),
            sum_sq: [wide(4), wide(5), wide(6)],
            n: w[7 * WORDS] as u64 | (w[7 * WORDS + 1] as u64) << 32,
        }
    }

    /// The number of samples added.
    pub(crate) fn count(&self) -> u64 {
        self.n
    }

    /// The mean of each channel (zero without samples).
    pub(crate) fn mean(&self) -> [f64; 3] {
        let nf = self.n.max(1) as f64;
        self.sum.map(|s| s.value() / nf)
    }

    /// The luminance of the mean, from the f64 sums (zero without samples).
    pub(crate) fn mean_luminance(&self) -> f64 {
        let nf = self.n.max(1) as f64;
        let [r, g, b] = self.sum.map(Wide::value);
        let y = LUMA_R as f64 * r + LUMA_G as f64 * g + LUMA_B as f64 * b;
        y / nf
    }

    /// The variance of the mean luminance: the samples' variance (with Bessel's correction)
    /// over n, about `mean_y` — the luminance of the mean as the sensor reports it. Zero
    /// with fewer than two samples.
    pub(crate) fn variance_of_mean(&self, mean_y: f64) -> f64 {
        self.spread(self.sum_y2.value(), mean_y)
    }

    /// The variance of each channel's mean, as [`Self::variance_of_mean`] is of the
    /// luminance's, about `mean` (the channels as the sensor reports them).
    pub(crate) fn channel_variance_of_mean(&self, mean: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|c| self.spread(self.sum_sq[c].value(), mean[c]))
    }

    /// The sample variance (Bessel-corrected) over n, from Σ x² and the mean it is about.
    fn spread(&self, sum_sq: f64, mean: f64) -> f64 {
        if self.n <= 1 {
            return 0.0;
        }
        let nf = self.n as f64;
        ((sum_sq / nf - mean * mean) * nf / (nf - 1.0)).max(0.0) / nf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean and the variance of the mean against the textbook formulas over the same
    /// samples, in f64.
    #[test]
    fn mean_and_variance_of_the_mean() {
        let samples = [
            [1.0f32, 2.0, 3.0],
            [0.5, 0.25, 4.0],
            [7.0, 1.0, 0.0],
            [2.0, 2.0, 2.0],
        ];
        let mut acc = Accumulator::default();
        for s in samples {
            assert!(acc.add(Vec3A::from(s)));
        }
        assert!(!acc.add(Vec3A::new(f32::NAN, 0.0, 0.0)));
        assert!(!acc.add(Vec3A::new(0.0, f32::INFINITY, 0.0)));
        assert_eq!(acc.count(), 4);
        let n = samples.len() as f64;
        let mean: Vec<f64> = (0..3)
            .map(|c| samples.iter().map(|s| s[c] as f64).sum::<f64>() / n)
            .collect();
        for c in 0..3 {
            assert!((acc.mean()[c] - mean[c]).abs() < 1e-12);
        }
        let y = |s: [f32; 3]| {
            0.212_639 * s[0] as f64 + 0.715_168_68 * s[1] as f64 + 0.072_192_32 * s[2] as f64
        };
        let ys: Vec<f64> = samples.iter().map(|&s| y(s)).collect();
        let my = ys.iter().sum::<f64>() / n;
        assert!((acc.mean_luminance() - my).abs() < 1e-6);
        let var = ys.iter().map(|v| (v - my) * (v - my)).sum::<f64>() / (n - 1.0);
        let got = acc.variance_of_mean(acc.mean_luminance());
        assert!((got - var / n).abs() < 1e-6 * var, "{got} vs {}", var / n);
        let per_channel = acc.channel_variance_of_mean(acc.mean());
        for c in 0..3 {
            let v = samples
                .iter()
                .map(|s| (s[c] as f64 - mean[c]).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            assert!((per_channel[c] - v / n).abs() < 1e-9 * v, "channel {c}");
        }
    }

    #[test]
    fn fewer_than_two_samples_have_no_variance() {
        let mut acc = Accumulator::default();
        assert_eq!((acc.mean(), acc.mean_luminance()), ([0.0; 3], 0.0));
        assert_eq!(acc.variance_of_mean(0.0), 0.0);
        acc.add(Vec3A::splat(3.0));
        assert_eq!(acc.channel_variance_of_mean(acc.mean()), [0.0; 3]);
        assert_eq!(acc.variance_of_mean(acc.mean_luminance()), 0.0);
    }
}
