//! `tonemeter falsecolor`: a luminance (cd/m²) or illuminance (lux) EXR as a stepped
//! false-colour PNG with a legend, for reading light levels off a picture.

use anyhow::bail;
use std::path::PathBuf;
use tonemeter::image::{RadianceImage, Units};
use tonemeter::output::falsecolor::{self, Options, Quantity, Scale, Spacing};

/// Arguments of `tonemeter falsecolor`.
#[derive(clap::Args)]
pub struct FalsecolorArgs {
    /// Input EXR: a render (cd/m²) or an illuminance image (lux).
    input: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    output: PathBuf,
    /// Spacing of the steps: log | linear.
    #[arg(long, default_value = "log")]
    scale: String,
    /// Lower end of the scale, in the image's unit (default: max/10⁴ for log, 0 for linear).
    #[arg(long)]
    min: Option<f64>,
    /// Upper end of the scale, in the image's unit (default: the 1-2-5 value at or above the
    /// 99th percentile).
    #[arg(long)]
    max: Option<f64>,
    /// Number of colour steps.
    #[arg(long, default_value_t = 8)]
    steps: usize,
    /// Draw black contour lines between the steps.
    #[arg(long)]
    contours: bool,
    /// Leave the legend out (it is drawn by default).
    #[arg(long)]
    no_legend: bool,
}

/// `--scale`'s value; anything else is a usage error.
fn spacing(name: &str) -> anyhow::Result<Spacing> {
    match name {
        "log" => Ok(Spacing::Log),
        "linear" => Ok(Spacing::Linear),
        s => Err(crate::usage(format!(
            "unknown --scale {s:?}; valid: log, linear"
        ))),
    }
}

/// The scale as the user asked for it, fitted to the image where they left it open.
pub(crate) fn fit_scale(
    values: &[f32],
    spacing_name: &str,
    steps: usize,
    min: Option<f64>,
    max: Option<f64>,
) -> anyhow::Result<Scale> {
    Ok(Scale::fit(values, spacing(spacing_name)?, steps, min, max)?)
}

/// The quantity an image holds, or why it cannot be shown in absolute units.
pub(crate) fn quantity_of(img: &RadianceImage, path: &std::path::Path) -> anyhow::Result<Quantity> {
    match img.meta.units {
        Units::AbsoluteCdM2 => Ok(Quantity::Luminance),
        Units::IlluminanceLux => Ok(Quantity::Illuminance),
        Units::Relative => bail!(
            "{}: the image has relative units, so its false colours would mean nothing; it \
             needs tonemeter's units metadata (cd/m² or lux) or an EXR whiteLuminance",
            path.display()
        ),
    }
}

/// The legend as text: one line per step, highest first, its colour as hex and its range
/// (the end steps also take the values beyond the scale).
pub(crate) fn print_legend(scale: &Scale, quantity: Quantity) {
    let b: Vec<String> = scale
        .boundaries()
        .iter()
        .map(|&v| falsecolor::format_value(v))
        .collect();
    let unit = quantity.unit();
    let n = scale.steps;
    for k in (0..n).rev() {
        let [r, g, bl] = scale.colour(k);
        let range = if k + 1 == n {
            format!("{} {unit} and above", b[k])
        } else if k == 0 {
            format!("below {} {unit}", b[1])
        } else {
            format!("{} to {} {unit}", b[k], b[k + 1])
        };
        println!("  #{r:02x}{g:02x}{bl:02x}  {range}");
    }
}

/// Run `tonemeter falsecolor`; returns the exit code.
pub fn run(a: FalsecolorArgs) -> anyhow::Result<u8> {
    // The values of the command line first (usage errors, exit 2), before the image is read.
    spacing(&a.scale)?;
    if !(2..=falsecolor::MAX_STEPS).contains(&a.steps) {
        return Err(crate::usage(format!(
            "--steps must be 2 to {}, got {}",
            falsecolor::MAX_STEPS,
            a.steps
        )));
    }
    let img = tonemeter::image::exr::read(&a.input)?;
    let quantity = quantity_of(&img, &a.input)?;
    let values = img.luminance();
    let scale = fit_scale(&values, &a.scale, a.steps, a.min, a.max)?;
    if let Some(dir) = a.output.parent() {
        crate::create_output_folder(dir)?;
    }
    let options = Options {
        contours: a.contours,
        legend: !a.no_legend,
    };
    falsecolor::render(img.width, img.height, &values, &scale, quantity, options)?
        .write(&a.output)?;
    println!(
        "{} {}, {} steps from {} to {} {} ({} spacing):",
        quantity.name(),
        a.input.display(),
        scale.steps,
        falsecolor::format_value(scale.min),
        falsecolor::format_value(scale.max),
        quantity.unit(),
        a.scale
    );
    print_legend(&scale, quantity);
    println!("wrote {}", a.output.display());
    Ok(0)
}
