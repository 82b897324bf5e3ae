//! Deterministic random numbers: every value is a pure function of
//! (seed, sensor, element, sample index, dimension), as in pbrt-v4's IndependentSampler.
//! The thread schedule therefore never changes a pixel.

use rand::Rng;
use rand_pcg::Pcg32;

/// Which sensor a sample stream belongs to (keeps camera and diffusor streams apart).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Camera pixel `index = y·width + x`.
    Pixel(u64),
    /// Diffusor `index`.
    Diffusor(u64),
    /// Diffusor placement checks (inside-geometry probe) for diffusor `index`.
    DiffusorCheck(u64),
    /// Path guiding's training paths (pass and sensor in `index`).
    Guide(u64),
}

/// A per-sample random stream; dimensions are consumed in order.
pub struct Sampler {
    rng: Pcg32,
}

fn mix64(mut z: u64) -> u64 {
    // SplitMix64 finaliser: decorrelates nearby (seed, element) pairs.
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Sampler {
    /// The stream for sample `sample` of `stream` under `seed`.
    pub fn new(seed: u64, stream: Stream, sample: u64) -> Self {
        let (kind, element) = match stream {
            Stream::Pixel(i) => (1u64, i),
            Stream::Diffusor(i) => (2, i),
            Stream::DiffusorCheck(i) => (3, i),
            Stream::Guide(i) => (4, i),
        };
        let state = mix64(mix64(seed ^ kind.wrapping_mul(0xA076_1D64_78BD_642F)) ^ element);
        Sampler {
            rng: Pcg32::new(state, mix64(sample ^ (kind << 56))),
        }
    }

    /// Next uniform value in [0, 1): 24 random bits, converted by hand so goldens never
    /// depend on a crate's distribution code.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Next two uniform values.
    #[inline]
    pub fn next_2d(&mut self) -> (f32, f32) {
        let a = self.next_f32();
        (a, self.next_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn consistent_values() {
        let mut a = Sampler::new(7, Stream::Pixel(12), 3);
        let mut b = Sampler::new(7, Stream::Pixel(12), 3);
        for _ in 0..100 {
            assert_eq!(a.next_f32().to_bits(), b.next_f32().to_bits());
        }
        let mut c = Sampler::new(7, Stream::Pixel(12), 4);
        let mut d = Sampler::new(7, Stream::Diffusor(12), 3);
        let mut a = Sampler::new(7, Stream::Pixel(12), 3);
        let x = a.next_f32();
        assert_ne!(x, c.next_f32());
        assert_ne!(x, d.next_f32());
    }
    #[test]
    fn uniform_mean() {
        let mut s = Sampler::new(1, Stream::Pixel(0), 0);
        let n = 100_000;
        let mean: f64 = (0..n).map(|_| s.next_f32() as f64).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
    }
}
