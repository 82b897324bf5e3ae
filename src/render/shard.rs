//! Shards of a render: a share of every sensor element's sample indices, rendered on its
//! own into sums ([`PartialSums`]), and the sums of shards that cover every sample finished
//! into exactly the output of one render with all of them.
//!
//! Exactness by construction: a sample's value is a pure function of (seed, element, sample
//! index), whoever traces it, and the sensors keep exact fixed-point integer sums
//! ([`ElementSums`]), so the sums of disjoint sample ranges add up — in any order — to the
//! very integers one render would have, and the image and readings finished from them are
//! the same bits.

use std::ops::Range;

pub use super::sensor::sums::{word_names, ElementSums, ELEMENT_WORDS};

/// The fraction `[start/of, end/of)` of every element's samples: an element with `n`
/// samples takes the indices `⌊n·start/of⌋ .. ⌊n·end/of⌋`. Shares that tile [0, 1) give
/// every element's indices exactly once, whatever their denominators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Share {
    /// Numerator of the share's start.
    pub start: u64,
    /// Numerator of the share's end.
    pub end: u64,
    /// Denominator.
    pub of: u64,
}

impl Share {
    /// Everything: [0, 1).
    pub const WHOLE: Share = Share {
        start: 0,
        end: 1,
        of: 1,
    };

    /// Shard `index` of `count` (0-based): [index/count, (index+1)/count).
    pub fn shard(index: u64, count: u64) -> Share {
        Share {
            start: index,
            end: index + 1,
            of: count,
        }
    }

    /// The sample indices this share takes of an element with `n` samples.
    pub fn range(&self, n: u32) -> Range<u32> {
        let at = |k: u64| (u128::from(n) * u128::from(k) / u128::from(self.of)) as u32;
        at(self.start)..at(self.end)
    }

    /// Whether it is all of [0, 1).
    pub fn is_whole(&self) -> bool {
        self.start == 0 && self.end == self.of
    }

    /// Compare two fractions `a/b` and `c/d` exactly.
    pub fn cmp_fractions(a: u64, b: u64, c: u64, d: u64) -> std::cmp::Ordering {
        (u128::from(a) * u128::from(d)).cmp(&(u128::from(c) * u128::from(b)))
    }
}

/// The sums one shard produced (or the merged sums of several): every pixel's (row-major),
/// every diffusor's and sensor point's (in the render's order), and its counters.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PartialSums {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// One per pixel, `y · width + x`.
    pub pixels: Vec<ElementSums>,
    /// One per diffusor and sensor point: the scene file's, the caller's, the automatic
    /// grid's, then the sensor sets' points.
    pub diffusors: Vec<ElementSums>,
    /// Rays traced.
    pub rays: u64,
    /// Render pass wall time, s.
    pub render_s: f64,
}

impl PartialSums {
    /// Zero sums for a `width × height` image and `diffusors` elements.
    pub fn zero(width: u32, height: u32, diffusors: usize) -> PartialSums {
        PartialSums {
            width,
            height,
            pixels: vec![ElementSums::default(); width as usize * height as usize],
            diffusors: vec![ElementSums::default(); diffusors],
            rays: 0,
            render_s: 0.0,
        }
    }

    /// Add another shard's sums (same image size and element count; checked by the caller).
    pub fn merge(&mut self, other: &PartialSums) {
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            a.merge(b);
        }
        for (a, b) in self.diffusors.iter_mut().zip(&other.diffusors) {
            a.merge(b);
        }
        self.rays += other.rays;
        self.render_s += other.render_s;
    }
}
