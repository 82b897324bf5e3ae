//! Evidence for choosing an operator: where each of the survey's methods fails
//! (pixel regions of a scene, display statistics), how stable each operator is under Monte
//! Carlo noise ([`stability`]), and what a render costs for a given accuracy ([`chart`]).
//!
//! Everything here is library code: it renders, measures and plots, and never prints.

pub mod chart;
pub mod plot;
pub mod regions;
pub mod stability;
pub mod time_to_error;

use crate::image::RadianceImage;
use crate::render::{self, NoProgress, RenderOutput, RenderSettings};
use crate::scene::SceneDesc;
use crate::tonemap::{self, Derived, Display, ImageStats, Mapped, OperatorReport, Params};

/// Render `desc` with the path tracer at `width × height`, `spp` samples per pixel, `seed`,
/// `diffusor_spp` samples per diffusor and `threads` threads (0 = all cores).
pub fn render_at(
    desc: &SceneDesc,
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
    diffusor_spp: u32,
    threads: usize,
) -> crate::Result<RenderOutput> {
    let settings = RenderSettings {
        spp,
        seed,
        threads,
        width,
        height,
        diffusor_spp,
        ..RenderSettings::default()
    };
    render::render(desc, &[], &settings, &NoProgress)
}

/// Map `img` with one operator (default parameters, default display); the statistics pick
/// up the diffusor readings from `img.meta.diffusors`.
pub fn map_one(img: &RadianceImage, name: &str) -> crate::Result<Mapped> {
    let stats = ImageStats::from_image(img)?;
    tonemap::by_name(name, &Params::default())?
        .prepare(&stats, &Display::default())?
        .apply(img)
}

/// Map `img` with every named operator, statistics computed once.
pub fn map_many(
    img: &RadianceImage,
    names: &[&str],
) -> crate::Result<Vec<(String, crate::Result<Mapped>)>> {
    let stats = ImageStats::from_image(img)?;
    Ok(crate::output::map_operators(
        img,
        &stats,
        &Display::default(),
        &Params::default(),
        names,
    ))
}

/// Luminance Y of a linear display value (the display's relative luminance, with the
/// BT.709 weights as published: [`crate::color::LUMA_BT709_PUBLISHED`]).
#[inline]
pub fn display_y(c: [f32; 3]) -> f64 {
    let w = crate::color::LUMA_BT709_PUBLISHED;
    w[0] * c[0] as f64 + w[1] * c[1] as f64 + w[2] * c[2] as f64
}

/// Mean display luminance (linear, 0..1) over all pixels.
pub fn mean_display(m: &Mapped) -> f64 {
    let n = m.display_linear.len().max(1) as f64;
    m.display_linear.iter().map(|&c| display_y(c)).sum::<f64>() / n
}

/// Mean display luminance over the pixels where `mask` is true (None if none is).
pub fn mean_display_where(m: &Mapped, mask: &[bool]) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for (c, &k) in m.display_linear.iter().zip(mask) {
        if k {
            s += display_y(*c);
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// The derived value that best summarises an operator: its scalefactor `sf`, Schlick's `p`,
/// the min-info-loss window start `A`, the interactive `s`, the exponential's `Lave`, the
/// adaptation `Lwa` of the Tumblin–Rushmeier operators, Ferwerda's `mp` (first found).
pub fn key_parameter(report: &OperatorReport) -> Option<&Derived> {
    const ORDER: &[&str] = &["sf", "p", "A", "s", "Lave", "mp", "Lwa"];
    ORDER
        .iter()
        .find_map(|k| report.derived.iter().find(|d| d.name == *k))
}

/// Mean, sample standard deviation and coefficient of variation (sd / |mean|) of `xs`,
/// with the standard error of the CV under a normal model, CV/sqrt(2(n−1)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Spread {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator).
    pub sd: f64,
    /// Coefficient of variation sd / |mean| (dimensionless; 0 if the mean is 0).
    pub cv: f64,
    /// Standard error of `cv`.
    pub cv_std_error: f64,
}

impl Spread {
    /// Compute from values (summed in order: deterministic).
    pub fn of(xs: &[f64]) -> Spread {
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n.max(1) as f64;
        let var = if n > 1 {
            xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let sd = var.sqrt();
        let cv = if mean != 0.0 { sd / mean.abs() } else { 0.0 };
        let cv_std_error = if n > 1 {
            cv / (2.0 * (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Spread {
            n,
            mean,
            sd,
            cv,
            cv_std_error,
        }
    }
}
