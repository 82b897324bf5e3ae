//! The sufficient statistics of one sensor element — a pixel, a diffusor or a sensor point —
//! over a range of its samples: the exact sums of [`Accumulator`], the samples whose first
//! hit was self-emitting and the samples dropped as non-finite. Sums of disjoint ranges
//! merge by integer addition into exactly the sums of their union, which is what lets a
//! render be split into shards and merged back bit for bit.

use super::accumulator::{Accumulator, ACCUMULATOR_WORDS};

/// One element's sums over a range of its samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ElementSums {
    /// Σ of the finite samples (radiance, irradiance or illuminance per channel).
    pub(crate) radiance: Accumulator,
    /// Samples whose first hit was self-emitting (pixels only).
    pub(crate) emitter_hits: u64,
    /// Samples dropped because they were NaN, infinite or out of range.
    pub(crate) nonfinite: u64,
}

/// 32-bit words of one element's sums ([`ElementSums::words`]).
pub const ELEMENT_WORDS: usize = ACCUMULATOR_WORDS + 4;

impl ElementSums {
    /// Add the sums of another, disjoint range of samples.
    pub fn merge(&mut self, other: &ElementSums) {
        self.radiance.merge(&other.radiance);
        self.emitter_hits += other.emitter_hits;
        self.nonfinite += other.nonfinite;
    }

    /// The sums as 32-bit words, in the order of [`word_names`].
    pub fn words(&self) -> [u32; ELEMENT_WORDS] {
        let mut out = [0u32; ELEMENT_WORDS];
        out[..ACCUMULATOR_WORDS].copy_from_slice(&self.radiance.words());
        for (k, v) in [self.emitter_hits, self.nonfinite].into_iter().enumerate() {
            out[ACCUMULATOR_WORDS + 2 * k] = v as u32;
            out[ACCUMULATOR_WORDS + 2 * k + 1] = (v >> 32) as u32;
        }
        out
    }

    /// The sums of [`Self::words`] (`w` holds [`ELEMENT_WORDS`] words).
    pub fn from_words(w: &[u32]) -> ElementSums {
        let long = |k: usize| w[k] as u64 | (w[k + 1] as u64) << 32;
        ElementSums {
            radiance: Accumulator::from_words(&w[..ACCUMULATOR_WORDS]),
            emitter_hits: long(ACCUMULATOR_WORDS),
            nonfinite: long(ACCUMULATOR_WORDS + 2),
        }
    }

    /// Finite samples summed.
    pub fn samples(&self) -> u64 {
        self.radiance.count()
    }

    /// Samples dropped as non-finite.
    pub fn nonfinite(&self) -> u64 {
        self.nonfinite
    }
}

/// The name of each word of [`ElementSums::words`]: `sum.R.0` … `sum.R.7` (Σ R, least
/// significant 32 bits first), likewise `sum.G`, `sum.B`, `sum.Y2` (Σ Y²), `sum.R2`,
/// `sum.G2`, `sum.B2`, then `n.0`, `n.1` (samples summed), `emitter.0`, `emitter.1`,
/// `nonfinite.0`, `nonfinite.1`.
pub fn word_names() -> Vec<String> {
    let mut names = Vec::with_capacity(ELEMENT_WORDS);
    for q in ["R", "G", "B", "Y2", "R2", "G2", "B2"] {
        names.extend((0..super::fixed::WORDS).map(|k| format!("sum.{q}.{k}")));
    }
    for q in ["n", "emitter", "nonfinite"] {
        names.extend((0..2).map(|k| format!("{q}.{k}")));
    }
    names
}
