//! Exact fixed-point sums: a signed 256-bit integer counting units of 2^-[`FRACTION_BITS`].
//!
//! Every sample's value is rounded once to this grid (a pure function of the value), and
//! from then on sums are integer additions: associative and commutative, so a sum split
//! into any ranges of samples and added back together — a shard's partial sums merged with
//! another's — is the same integer, bit for bit, as the sum taken in one go. f64 sums are
//! not (their rounding depends on the order), which is why the sensors do not keep them.
//!
//! Resolution 2^-64 ≈ 5.4 × 10⁻²⁰ (of the summed quantity: cd/m², lux, or their squares).
//! Range ±2^191 ≈ 3.1 × 10⁵⁷: a sample's magnitude is limited to [`MAX_MAGNITUDE`] = 2^64
//! so that even its square, summed over 2^40 samples, stays within range; a larger sample is
//! treated as a non-finite one (dropped and counted).

/// Bits below the binary point.
pub(crate) const FRACTION_BITS: i32 = 64;

/// The largest magnitude a sample's value may have (2^64 ≈ 1.8 × 10¹⁹).
pub(crate) const MAX_MAGNITUDE: f64 = 18_446_744_073_709_551_616.0;

/// 2^FRACTION_BITS as f64.
const SCALE: f64 = (1u128 << FRACTION_BITS) as f64;

/// 32-bit words of a [`Wide`] (least significant first).
pub(crate) const WORDS: usize = 8;

/// A signed 256-bit two's-complement integer: `hi · 2^128 + lo`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Wide {
    lo: u128,
    hi: i128,
}

impl Wide {
    /// `x · 2^FRACTION_BITS` rounded to the nearest integer (ties away from zero). `x`
    /// must be finite with |x| ≤ 2^190.
    #[inline]
    pub(crate) fn of(x: f64) -> Wide {
        let scaled = (x * SCALE).round();
        if scaled.abs() < 1.7e38 {
            // Below 2^127: the integer is exactly an i128.
            let v = scaled as i128;
            return Wide {
                lo: v as u128,
                hi: v >> 127,
            };
        }
        Self::of_large(scaled)
    }

    /// An integer-valued f64 of magnitude 2^127 or more, exactly.
    #[cold]
    fn of_large(scaled: f64) -> Wide {
        let bits = scaled.to_bits();
        let mantissa = ((bits & ((1u64 << 52) - 1)) | (1u64 << 52)) as u128;
        let exponent = ((bits >> 52) & 0x7ff) as u32 - 1075;
        let magnitude = if exponent >= 128 {
            Wide {
                lo: 0,
                hi: (mantissa << (exponent - 128)) as i128,
            }
        } else {
            Wide {
                lo: mantissa << exponent,
                hi: (mantissa >> (128 - exponent)) as i128,
            }
        };
        if scaled < 0.0 {
            magnitude.negated()
        } else {
            magnitude
        }
    }

    fn negated(self) -> Wide {
        let (lo, borrow) = (!self.lo).overflowing_add(1);
        Wide {
            lo,
            hi: (!self.hi).wrapping_add(borrow as i128),
        }
    }

    /// Add `other` (exact within the range).
    #[inline]
    pub(crate) fn add(&mut self, other: Wide) {
        let (lo, carry) = self.lo.overflowing_add(other.lo);
        self.lo = lo;
        self.hi = self.hi.wrapping_add(other.hi).wrapping_add(carry as i128);
    }

    /// The value in the summed quantity's units (the integer over 2^FRACTION_BITS), rounded
    /// to f64 — a pure function of the integer.
    pub(crate) fn value(self) -> f64 {
        (self.hi as f64 * 2f64.powi(128) + self.lo as f64) / SCALE
    }

    /// The integer as 32-bit words, least significant first.
    pub(crate) fn words(self) -> [u32; WORDS] {
        let hi = self.hi as u128;
        std::array::from_fn(|k| {
            let limb = if k < 4 { self.lo } else { hi };
            (limb >> (32 * (k % 4))) as u32
        })
    }

    /// The integer of [`Self::words`].
    pub(crate) fn from_words(w: &[u32]) -> Wide {
        let limb = |k: usize| (0..4).fold(0u128, |a, i| a | (w[k + i] as u128) << (32 * i));
        Wide {
            lo: limb(0),
            hi: limb(4) as i128,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sums in any grouping are the same integer, and equal the exact rational sum, which
    /// is computed here independently with i128 arithmetic on values whose scaled
    /// representation fits in it.
    #[test]
    fn sums_are_exact_and_independent_of_grouping() {
        let values: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919 % 1013) as f64 - 500.0) * 1.37e-3 + (i as f64).sqrt())
            .collect();
        let exact: i128 = values.iter().map(|v| (v * SCALE).round() as i128).sum();
        let mut one = Wide::default();
        values.iter().for_each(|&v| one.add(Wide::of(v)));
        let mut parts = [Wide::default(); 7];
        for (i, &v) in values.iter().enumerate() {
            parts[i * 7 / values.len()].add(Wide::of(v));
        }
        let mut merged = Wide::default();
        parts.iter().rev().for_each(|&p| merged.add(p));
        assert_eq!(one, merged);
        assert_eq!(one, Wide::of_i128(exact));
        assert_eq!((one.value() - exact as f64 / SCALE).abs(), 0.0);
    }

    impl Wide {
        fn of_i128(v: i128) -> Wide {
            Wide {
                lo: v as u128,
                hi: v >> 127,
            }
        }
    }

    /// Large values (beyond i128 once scaled) and negative ones: their sum's value against
    /// the f64 arithmetic of numbers small enough in count to be exact.
    #[test]
    fn large_and_negative_values() {
        let big = 2f64.powi(63) * 3.0; // scaled: 3 · 2^127
        let mut s = Wide::of(big);
        s.add(Wide::of(big));
        assert_eq!(s.value(), 2.0 * big);
        s.add(Wide::of(-2.0 * big));
        assert_eq!(s, Wide::default());
        let mut t = Wide::of(-MAX_MAGNITUDE * MAX_MAGNITUDE);
        assert_eq!(t.value(), -MAX_MAGNITUDE * MAX_MAGNITUDE);
        t.add(Wide::of(0.5));
        assert_eq!(Wide::from_words(&t.words()), t);
        assert_eq!(Wide::of(-1.5).value(), -1.5);
    }
}
