//! Pictures for people: the contact sheet of all operators and the log-luminance histogram.
//! Drawn with plotters into an RGB buffer (shipped DejaVu font), encoded with image 0.25.

pub mod histogram;
pub mod sheet;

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
