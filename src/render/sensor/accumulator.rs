//! The running sums of one sensor element — a pixel or a diffusor — over its samples, and
//! what they give: the mean per channel, the variance of the mean luminance and the
//! variance of each channel's mean.

use glam::Vec3A;

use crate::color::{luminance, LUMA_B, LUMA_G, LUMA_R};

/// Sums over the finite samples of one sensor element, in f64 and in the order the samples
/// are added (sample order, so a reading does not depend on how its samples were traced).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Accumulator {
    /// Σ of each channel.
    sum: [f64; 3],
    /// Σ Y², Y the luminance of one sample.
    sum_y2: f64,
    /// Σ of each channel's square.
    sum_sq: [f64; 3],
    /// Samples added.
    n: u32,
}

impl Accumulator {
    /// Add a sample; false (and nothing added) when a channel is NaN or infinite.
    #[inline]
    pub(crate) fn add(&mut self, sample: Vec3A) -> bool {
        if !sample.is_finite() {
            return false;
        }
        self.n += 1;
        let rgb = sample.to_array();
        for ((acc, sq), &v) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(&rgb) {
            *acc += v as f64;
            *sq += v as f64 * v as f64;
        }
        let y = luminance(rgb) as f64;
        self.sum_y2 += y * y;
        true
    }

    /// The number of samples added.
    pub(crate) fn count(&self) -> u32 {
        self.n
    }

    /// The mean of each channel (zero without samples).
    pub(crate) fn mean(&self) -> [f64; 3] {
        let nf = self.n.max(1) as f64;
        [self.sum[0] / nf, self.sum[1] / nf, self.sum[2] / nf]
    }

    /// The luminance of the mean, from the f64 sums (zero without samples).
    pub(crate) fn mean_luminance(&self) -> f64 {
        let nf = self.n.max(1) as f64;
        let y =
            LUMA_R as f64 * self.sum[0] + LUMA_G as f64 * self.sum[1] + LUMA_B as f64 * self.sum[2];
        y / nf
    }

    /// The variance of the mean luminance: the samples' variance (with Bessel's correction)
    /// over n, about `mean_y` — the luminance of the mean as the sensor reports it. Zero
    /// with fewer than two samples.
    pub(crate) fn variance_of_mean(&self, mean_y: f64) -> f64 {
        self.spread(self.sum_y2, mean_y)
    }

    /// The variance of each channel's mean, as [`Self::variance_of_mean`] is of the
    /// luminance's, about `mean` (the channels as the sensor reports them).
    pub(crate) fn channel_variance_of_mean(&self, mean: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|c| self.spread(self.sum_sq[c], mean[c]))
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
