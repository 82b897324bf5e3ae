//! Pictures and tables for people: the contact sheet of all operators, the log-luminance
//! histogram, the diffusor overlay, false-colour pictures, a sensor grid's value chart and the
//! sensor points' CSV. The pictures are drawn with plotters into an RGB buffer (shipped DejaVu
//! font), encoded with image 0.25.

pub mod falsecolor;
pub mod grid_chart;
pub mod histogram;
pub mod markers;
pub mod partial;
pub mod sensors_csv;
pub mod sheet;
pub mod staged;

use crate::image::RadianceImage;
use crate::tonemap::{self, Display, ImageStats, Mapped, Params};

/// Map `img` with each named operator (statistics computed once, by the caller). Operators
/// that cannot run on this image (e.g. `incident` without diffusors) give their error.
pub fn map_operators(
    img: &RadianceImage,
    stats: &ImageStats,
    display: &Display,
    params: &Params,
    names: &[&str],
) -> Vec<(String, crate::Result<Mapped>)> {
    names
        .iter()
        .map(|&name| {
            let r = tonemap::by_name(name, params)
                .and_then(|op| op.prepare(stats, display))
                .and_then(|p| p.apply(img));
            (name.to_string(), r)
        })
        .collect()
}

/// A sheet label: the operator name and its key derived parameter with unit.
pub fn sheet_label(m: &Mapped) -> String {
    let key = m.report.derived.iter().find(|d| {
        [
            "p", "sf", "A", "s", "mp", "m", "exponent", "gamma_wd", "Lave",
        ]
        .contains(&d.name.as_str())
    });
    match key {
        Some(d) => format!(
            "{}  {}={:.4} {}",
            m.report.name,
            d.name,
            d.value,
            if d.unit == "1" { "" } else { &d.unit }
        ),
        None => m.report.name.clone(),
    }
}

/// The interval [A, B] (cd/m²) that min-info-loss chose, if it is among the runs.
pub fn min_info_loss_interval<'a>(
    mapped: impl IntoIterator<Item = &'a Mapped>,
) -> Option<(f64, f64)> {
    let m = mapped
        .into_iter()
        .find(|m| m.report.name == "min-info-loss")?;
    Some((m.report.derived("A")?, m.report.derived("B")?))
}

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Register the shipped font as plotters' "sans-serif" (idempotent).
pub(crate) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ =
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT);
    });
}

pub(crate) fn plot_err(e: impl std::fmt::Display) -> crate::Error {
    crate::Error::Render(format!("plotting failed: {e}"))
}
