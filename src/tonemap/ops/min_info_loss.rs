//! Minimum information loss [NEUM96] (survey §2.3; docs/operators.md): the window
//! [A, B = c·A] on the base-2 log histogram that loses the fewest entries, found in linear
//! time.
//!
//! Standard errors: none. The interval is the argmin over histogram windows, a
//! discontinuous function of the pixels with no delta-method estimate, so `std_error`
//! is `None`; the `stability` command measures the seed-to-seed spread.

use crate::tonemap::{
    above_one, ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper,
};
use crate::{Error, Result};
use serde::Serialize;
use serde_json::json;

/// What an histogram entry is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// One entry per R, G, B value ("minimum information loss").
    Component,
    /// A pixel is kept iff all its components are in the window ("minimum area loss").
    Pixel,
}

impl Unit {
    /// Parse `component|pixel`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "component" => Ok(Unit::Component),
            "pixel" => Ok(Unit::Pixel),
            _ => Err(Error::Config(format!(
                "unknown min-info-loss unit {s:?}; valid: component, pixel"
            ))),
        }
    }
}

/// Minimum information loss.
#[derive(Debug, Clone, Copy)]
pub struct MinInfoLoss {
    /// Contrast c > 1 (None: the display contrast).
    pub contrast: Option<f64>,
    /// Histogram unit.
    pub unit: Unit,
    /// Map `(C − A)/(B − A)` instead of `C/B` (A ↦ 1/c).
    pub affine: bool,
    /// Colour mode (default channel: each channel clipped to [A, B]).
    pub colour_mode: ColourMode,
}

impl Default for MinInfoLoss {
    fn default() -> Self {
        MinInfoLoss {
            contrast: None,
            unit: Unit::Component,
            affine: false,
            colour_mode: ColourMode::Channel,
        }
    }
}

/// The best window: start bin, entries lost, total entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First bin a of the window [a, a + CLIP − 1].
    pub start: usize,
    /// Entries (components or pixels) outside.
    pub lost: u64,
    /// All entries.
    pub total: u64,
}

/// Window length in bins for contrast c: `round(log2(c)/d)`.
pub fn clip_bins(c: f64, d: f64) -> usize {
    (c.log2() / d).round().max(1.0) as usize
}

/// The first (lowest a) minimum of a sequence of per-window losses.
fn first_minimum(lost: impl Iterator<Item = u64>, total: u64) -> Window {
    let mut best = Window {
        start: 0,
        lost: u64::MAX,
        total,
    };
    for (a, l) in lost.enumerate() {
        if l < best.lost {
            best = Window {
                start: a,
                lost: l,
                total,
            };
        }
    }
    best
}

/// Component unit, O(K): sliding `err(a+1) = err(a) + H[a] − H[a+CLIP]`; first minimum.
pub fn search_component(hist: &[u64], clip: usize) -> Window {
    let k = hist.len();
    let total: u64 = hist.iter().sum();
    let clip = clip.min(k);
    let mut inside: u64 = hist[..clip].iter().sum();
    let lost = (0..=(k - clip)).map(|a| {
        if a > 0 {
            inside = inside - hist[a - 1] + hist[a + clip - 1];
        }
        total - inside
    });
    first_minimum(lost, total)
}

/// Pixels per task of the parallel pixel-unit search.
const SEARCH_CHUNK: usize = 64 * 1024;

/// Pixel unit, O(N + K) over the per-pixel packed `klo << 16 | khi`
/// ([`crate::tonemap::LogHistogram::pixel_bins`]): a pixel is kept for
/// a ∈ [khi − CLIP + 1, klo] (empty when khi − klo ≥ CLIP); difference array (integer
/// counts per fixed chunk, added up: independent of the thread count), prefix sum; first
/// minimum.
pub fn search_pixel(pixel_bins: &[u32], bins: usize, clip: usize) -> Window {
    use rayon::prelude::*;
    let clip = clip.min(bins);
    let last = bins - clip;
    let total = pixel_bins.len() as u64;
    let diff = pixel_bins
        .par_chunks(SEARCH_CHUNK)
        .fold(
            || vec![0i64; last + 2],
            |mut diff, keys| {
                for &key in keys {
                    let (klo, khi) = ((key >> 16) as usize, (key & 0xffff) as usize);
                    let start = (khi + 1).saturating_sub(clip);
                    let stop = klo.min(last);
                    if khi - klo >= clip || start > stop {
                        continue;
                    }
                    diff[start] += 1;
                    diff[stop + 1] -= 1;
                }
                diff
            },
        )
        .reduce(
            || vec![0i64; last + 2],
            |mut a, b| {
                for (a, b) in a.iter_mut().zip(&b) {
                    *a += b;
                }
                a
            },
        );
    let mut kept = 0i64;
    let lost = diff[..=last].iter().map(|d| {
        kept += d;
        total - kept as u64
    });
    first_minimum(lost, total)
}

impl ToneMapper for MinInfoLoss {
    fn name(&self) -> &'static str {
        "min-info-loss"
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        let c = above_one(
            self.name(),
            "contrast",
            self.contrast.unwrap_or(display.contrast),
        )?;
        let h = &stats.histogram;
        let clip = clip_bins(c, h.bin_width);
        let w = match self.unit {
            Unit::Component => search_component(&h.component, clip),
            Unit::Pixel => search_pixel(&h.pixel_bins, h.bins(), clip),
        };
        let a = h.value_of_bin(w.start as f64);
        let b = c * a;
        let curve = if self.affine {
            Curve::Power {
                lo: a,
                hi: b,
                scale: 1.0 / (b - a),
                exponent: 1.0,
                offset: -a / (b - a),
            }
        } else {
            Curve::Power {
                lo: a,
                hi: b,
                scale: 1.0 / b,
                exponent: 1.0,
                offset: 0.0,
            }
        };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "contrast": c, "unit": self.unit, "affine": self.affine, "bin_width_log2": h.bin_width }),
            vec![
                Derived::new("A", a, "cd/m²"),
                Derived::new("B", b, "cd/m²"),
                Derived::new("window_start_bin", w.start as f64, "bins"),
                Derived::new("window_bins", clip as f64, "bins"),
                Derived::new(
                    "lost_entries",
                    w.lost as f64,
                    if self.unit == Unit::Pixel {
                        "pixels"
                    } else {
                        "components"
                    },
                ),
                Derived::new("lost_fraction", w.lost as f64 / w.total.max(1) as f64, "1"),
            ],
        ))
    }
}
