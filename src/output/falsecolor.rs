//! False-colour pictures of a photometric quantity (luminance in cd/m² or illuminance in lux):
//! each pixel is coloured by the step of a logarithmic or linear scale it falls in, with a
//! legend whose tick values are exactly the step boundaries, so a client reads numbers off
//! the picture.
//!
//! The colours are viridis sampled at the centre of each step. Viridis is ordered in
//! lightness from dark to bright, so a higher value always looks brighter (also in greyscale
//! print and for the common colour-vision deficiencies), which a rainbow map does not give.

use crate::{Error, Result};
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::Path;

/// Largest number of steps: beyond this neighbouring colours are no longer told apart.
pub const MAX_STEPS: usize = 64;

/// Width of the legend panel to the right of the image, pixels.
pub const LEGEND_WIDTH: usize = 150;

/// Horizontal span of the legend's colour boxes inside the panel, pixels from its left edge.
pub const LEGEND_BOX_COLUMNS: (usize, usize) = (12, 42);

/// How values are spread over the steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spacing {
    /// Equal ratios per step (the eye's and the standards' way of reading light levels).
    Log,
    /// Equal differences per step.
    Linear,
}

/// The quantity shown, for the legend's title.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Luminance, cd/m².
    Luminance,
    /// Illuminance, lux.
    Illuminance,
}

impl Quantity {
    /// The unit as printed.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Luminance => "cd/m²",
            Quantity::Illuminance => "lx",
        }
    }

    /// The quantity's name.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Luminance => "luminance",
            Quantity::Illuminance => "illuminance",
        }
    }
}

/// A stepped scale from `min` to `max` in `steps` colours.
#[derive(Debug, Clone, PartialEq)]
pub struct Scale {
    /// Spacing of the boundaries.
    pub spacing: Spacing,
    /// Lower end (values below fall in the first step), in the quantity's unit.
    pub min: f64,
    /// Upper end (values above fall in the last step), in the quantity's unit.
    pub max: f64,
    /// Number of colour steps.
    pub steps: usize,
}

impl Scale {
    /// A scale, checked: `min < max`, `min > 0` when logarithmic, 2..=[`MAX_STEPS`] steps.
    pub fn new(spacing: Spacing, min: f64, max: f64, steps: usize) -> Result<Self> {
        if !(min.is_finite() && max.is_finite() && min < max) {
            return Err(Error::Config(format!(
                "the false-colour range needs min < max, got min {min} and max {max}"
            )));
        }
        if spacing == Spacing::Log && min <= 0.0 {
            return Err(Error::Config(format!(
                "a logarithmic false-colour scale needs min > 0, got {min}; give --min or use \
                 --scale linear"
            )));
        }
        if !(2..=MAX_STEPS).contains(&steps) {
            return Err(Error::Config(format!(
                "the false-colour scale needs 2 to {MAX_STEPS} steps, got {steps}"
            )));
        }
        Ok(Scale {
            spacing,
            min,
            max,
            steps,
        })
    }

    /// A scale fitted to `values`, where not given: `max` is the smallest 1-2-5 value at or
    /// above the 99th percentile of the positive values (so a few hot pixels do not compress
    /// the rest); `min` is the largest 1-2-5 value at or below the 1st percentile, but at
    /// least `max / 10⁴` (log), or 0 (linear).
    pub fn fit(
        values: &[f32],
        spacing: Spacing,
        steps: usize,
        min: Option<f64>,
        max: Option<f64>,
    ) -> Result<Self> {
        let mut positive: Vec<f32> = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        let mut percentile = |q: f64| -> Option<f64> {
            if positive.is_empty() {
                return None;
            }
            let k = ((positive.len() - 1) as f64 * q).round() as usize;
            let (_, v, _) = positive.select_nth_unstable_by(k, f32::total_cmp);
            Some(*v as f64)
        };
        let max = match max {
            Some(m) => m,
            None => nice_ceiling(percentile(0.99).ok_or_else(|| {
                Error::Config(
                    "the image has no positive value to fit a false-colour scale to; give --max"
                        .into(),
                )
            })?),
        };
        let min = match (min, spacing) {
            (Some(m), _) => m,
            (None, Spacing::Linear) => 0.0,
            (None, Spacing::Log) => percentile(0.01)
                .map(nice_floor)
                .unwrap_or(0.0)
                .max(max / 1e4),
        };
        Scale::new(spacing, min, max, steps)
    }

    /// The `steps + 1` boundaries from `min` to `max`; step `k` spans `[b[k], b[k+1])`.
    pub fn boundaries(&self) -> Vec<f64> {
        (0..=self.steps).map(|k| self.boundary(k)).collect()
    }

    /// Boundary `k` (0 ..= steps): the lower edge of step `k`.
    fn boundary(&self, k: usize) -> f64 {
        let t = k as f64 / self.steps as f64;
        match self.spacing {
            Spacing::Log => self.min * (self.max / self.min).powf(t),
            Spacing::Linear => self.min + (self.max - self.min) * t,
        }
    }

    /// The step a value falls in; below `min` (and NaN) gives 0, at or above `max` the last.
    pub fn step_of(&self, value: f64) -> usize {
        let t = match self.spacing {
            Spacing::Log if value > 0.0 => (value / self.min).ln() / (self.max / self.min).ln(),
            Spacing::Log => 0.0,
            Spacing::Linear => (value - self.min) / (self.max - self.min),
        };
        if !(t > 0.0) {
            return 0;
        }
        let k = (t * self.steps as f64).floor();
        let mut k = (k as usize).min(self.steps - 1);
        // The closed form can land one step off right at a boundary through rounding; the
        // boundaries the legend prints are the ones that decide.
        while k + 1 < self.steps && value >= self.boundary(k + 1) {
            k += 1;
        }
        while k > 0 && value < self.boundary(k) {
            k -= 1;
        }
        k
    }

    /// The colour of step `k`: viridis at the step's centre.
    pub fn colour(&self, k: usize) -> [u8; 3] {
        let c = ViridisRGB.get_color((k as f32 + 0.5) / self.steps as f32);
        [c.0, c.1, c.2]
    }
}

/// The smallest of 1, 2, 5 × 10ⁿ that is ≥ `v` (`v > 0`).
fn nice_ceiling(v: f64) -> f64 {
    let decade = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * decade >= v * (1.0 - 1e-12) {
            return m * decade;
        }
    }
    10.0 * decade
}

/// The largest of 1, 2, 5 × 10ⁿ that is ≤ `v` (`v > 0`).
fn nice_floor(v: f64) -> f64 {
    let decade = 10f64.powf(v.log10().floor());
    for m in [5.0, 2.0, 1.0] {
        if m * decade <= v * (1.0 + 1e-12) {
            return m * decade;
        }
    }
    decade
}

/// A boundary value as the legend prints it: three significant digits, no exponent for
/// values a reader meets in lighting (10⁻³ to 10⁶).
pub fn format_value(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.2e}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// What to draw besides the colour steps.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// Black lines where neighbouring pixels fall in different steps.
    pub contours: bool,
    /// The legend panel to the right of the image.
    pub legend: bool,
}

/// The false-colour picture of `values` (the legend widens it by [`LEGEND_WIDTH`]).
pub fn render(
    width: usize,
    height: usize,
    values: &[f32],
    scale: &Scale,
    quantity: Quantity,
    options: Options,
) -> Result<Picture> {
    if values.len() != width * height || width == 0 || height == 0 {
        return Err(Error::Config(format!(
            "a {width}×{height} false-colour image needs {} values, got {}",
            width * height,
            values.len()
        )));
    }
    let steps: Vec<usize> = values.iter().map(|&v| scale.step_of(v as f64)).collect();
    let colours: Vec<[u8; 3]> = (0..scale.steps).map(|k| scale.colour(k)).collect();
    let out_w = width + if options.legend { LEGEND_WIDTH } else { 0 };
    let out_h = if options.legend {
        height.max(legend_min_height(scale.steps))
    } else {
        height
    };
    let mut buf = vec![255u8; out_w * out_h * 3];
    for y in 0..height {
        for x in 0..width {
            let k = steps[y * width + x];
            let edge = options.contours
                && ((x + 1 < width && steps[y * width + x + 1] != k)
                    || (y + 1 < height && steps[(y + 1) * width + x] != k));
            let c = if edge { [0, 0, 0] } else { colours[k] };
            buf[(y * out_w + x) * 3..][..3].copy_from_slice(&c);
        }
    }
    if options.legend {
        draw_legend(&mut buf, out_w, out_h, width, scale, quantity, &colours)?;
    }
    Ok(Picture {
        rgb8: buf,
        width: out_w,
        height: out_h,
    })
}

fn legend_min_height(steps: usize) -> usize {
    LEGEND_TOP + steps * 14 + 20
}

/// Legend rows start this far below the top (room for the title).
const LEGEND_TOP: usize = 34;

/// Where step `k`'s box lies vertically in a legend of `out_h` rows: the highest step on top.
pub fn legend_box_rows(k: usize, steps: usize, out_h: usize) -> (usize, usize) {
    let box_h = ((out_h - LEGEND_TOP - 20) / steps).clamp(8, 40);
    let top = LEGEND_TOP + (steps - 1 - k) * box_h;
    (top, top + box_h)
}

fn draw_legend(
    buf: &mut [u8],
    out_w: usize,
    out_h: usize,
    x0: usize,
    scale: &Scale,
    quantity: Quantity,
    colours: &[[u8; 3]],
) -> Result<()> {
    super::register_font();
    let (bx0, bx1) = LEGEND_BOX_COLUMNS;
    for (k, c) in colours.iter().enumerate() {
        let (top, bottom) = legend_box_rows(k, scale.steps, out_h);
        for y in top..bottom {
            for x in x0 + bx0..x0 + bx1 {
                buf[(y * out_w + x) * 3..][..3].copy_from_slice(c);
            }
        }
    }
    let root = BitMapBackend::with_buffer(buf, (out_w as u32, out_h as u32)).into_drawing_area();
    let title = ("sans-serif", 14.0).into_font().color(&BLACK);
    root.draw(&Text::new(
        format!("{}, {}", quantity.name(), quantity.unit()),
        ((x0 + 6) as i32, 8),
        title,
    ))
    .map_err(super::plot_err)?;
    let font = ("sans-serif", 12.0).into_font().color(&BLACK);
    let boundaries = scale.boundaries();
    for (k, b) in boundaries.iter().enumerate() {
        // Boundary k is the bottom edge of step k (the top edge of the last step for k = N).
        let y = if k < scale.steps {
            legend_box_rows(k, scale.steps, out_h).1
        } else {
            legend_box_rows(k - 1, scale.steps, out_h).0
        } as i32;
        let xs = (x0 + bx1) as i32;
        root.draw(&PathElement::new(vec![(xs, y), (xs + 5, y)], BLACK))
            .map_err(super::plot_err)?;
        root.draw(&Text::new(format_value(*b), (xs + 8, y - 6), font.clone()))
            .map_err(super::plot_err)?;
    }
    root.present().map_err(super::plot_err)?;
    Ok(())
}

/// A rendered false-colour picture.
pub struct Picture {
    /// 8-bit sRGB bytes, row-major, three per pixel.
    pub rgb8: Vec<u8>,
    /// Width in pixels (the image's plus the legend's).
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
}

impl Picture {
    /// Write as a PNG, atomically.
    pub fn write(self, path: &Path) -> Result<()> {
        crate::image::png::write_rgb8_bytes(path, self.width, self.height, self.rgb8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundaries_and_steps_agree_at_every_edge() {
        let s = Scale::new(Spacing::Log, 1.0, 1e4, 8).unwrap();
        let b = s.boundaries();
        assert_eq!(b.len(), 9);
        assert!((b[2] - 10.0).abs() < 1e-9 && (b[8] - 1e4).abs() < 1e-9);
        for k in 0..8 {
            assert_eq!(s.step_of(b[k] * (1.0 + 1e-9)), k);
            if k > 0 {
                assert_eq!(s.step_of(b[k] * (1.0 - 1e-9)), k - 1);
            }
        }
        assert_eq!(s.step_of(0.0), 0);
        assert_eq!(s.step_of(f64::NAN), 0);
        assert_eq!(s.step_of(1e9), 7);
    }

    #[test]
    fn colours_get_brighter_step_by_step() {
        let s = Scale::new(Spacing::Linear, 0.0, 1.0, 10).unwrap();
        let lum = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        for k in 1..10 {
            assert!(lum(s.colour(k)) > lum(s.colour(k - 1)), "step {k}");
        }
    }

    #[test]
    fn nice_values_and_labels() {
        assert_eq!(nice_ceiling(0.7), 1.0);
        assert_eq!(nice_ceiling(1.0), 1.0);
        assert_eq!(nice_ceiling(130.0), 200.0);
        assert_eq!(nice_ceiling(4100.0), 5000.0);
        assert_eq!(nice_floor(0.7), 0.5);
        assert_eq!(nice_floor(1.0), 1.0);
        assert_eq!(nice_floor(199.0), 100.0);
        assert_eq!(format_value(316.227766), "316");
        assert_eq!(format_value(3.16227766), "3.16");
        assert_eq!(format_value(0.0316227766), "0.0316");
        assert_eq!(format_value(1000.0), "1000");
    }
}
