//! `tonemeter tonemap`: tone map an RGB EXR to PNG with one or all of the survey's operators.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use tonemeter::image::Units;
use tonemeter::output::staged::Staged;
use tonemeter::output::{histogram, sheet};
use tonemeter::tonemap::{self, ColourMode, Display, Encoding, ImageStats, Params, StatsOptions};

/// Arguments of `tonemeter tonemap`.
#[derive(clap::Args)]
pub struct TonemapArgs {
    /// Input EXR (linear Rec.709 RGB).
    input: PathBuf,
    /// Operator name, or `all` (one PNG per operator, OUT.<op>.png).
    #[arg(long, default_value = "mean-value")]
    op: String,
    /// Colour mode: scale | ratio | channel (default: the operator's own).
    #[arg(long)]
    colour_mode: Option<String>,
    /// Interactive: aperture a (log2 steps; +1 darkens).
    #[arg(long, allow_hyphen_values = true)]
    aperture: Option<f64>,
    /// Interactive / min-info-loss: contrast c (default: display contrast).
    #[arg(long)]
    contrast: Option<f64>,
    /// Interactive: exponent x of the non-linear form (survey: 0.4).
    #[arg(long)]
    exponent: Option<f64>,
    /// Interactive: thesis affine form of the exponent.
    #[arg(long)]
    thesis_affine: bool,
    /// Min-info-loss unit: component | pixel.
    #[arg(long)]
    unit: Option<String>,
    /// Incident: atmosphere factor c_atm.
    #[arg(long)]
    atmosphere: Option<f64>,
    /// Schlick: p (≥ 1; default automatic).
    #[arg(long)]
    p: Option<f64>,
    /// Schlick: darkest visible level M.
    #[arg(long)]
    m: Option<f64>,
    /// Schlick: number of levels N.
    #[arg(long)]
    n: Option<f64>,
    /// Display maximum luminance, cd/m².
    #[arg(long, default_value_t = 100.0)]
    display_max_cd_m2: f64,
    /// Display contrast (dynamic range).
    #[arg(long, default_value_t = 50.0)]
    display_contrast: f64,
    /// Encoding: srgb | gamma.
    #[arg(long, default_value = "srgb")]
    encoding: String,
    /// Gamma of `--encoding gamma`.
    #[arg(long, default_value_t = 2.2)]
    gamma: f64,
    /// Diffusor readings: a render report JSON (key `diffusors`) or an array of objects
    /// with `illuminance_lux`, or of numbers (lux).
    #[arg(long)]
    diffusors: Option<PathBuf>,
    /// Multiply the input by K (cd/m² per unit) and treat it as absolute.
    #[arg(long, conflicts_with = "assume_absolute")]
    units_scale: Option<f64>,
    /// Treat the input values as cd/m².
    #[arg(long)]
    assume_absolute: bool,
    /// Also write a contact sheet of all operators (OUT.sheet.png) and the histogram (OUT.histogram.png).
    #[arg(long)]
    sheet: bool,
    /// Write a bracket sheet for interactive calibration (aperture −3…+3 × contrasts), OUT.bracket.png.
    #[arg(long)]
    bracket: bool,
    /// Operator, its parameters and the display from a JSON file saved by `tonemeter view`
    /// (instead of --op, --colour-mode, --aperture, --contrast, … and the display flags).
    #[arg(long, conflicts_with_all = ["op", "colour_mode", "aperture", "contrast", "exponent",
        "thesis_affine", "unit", "atmosphere", "p", "m", "n", "display_max_cd_m2",
        "display_contrast", "encoding", "gamma"])]
    params: Option<PathBuf>,
    /// Output PNG.
    #[arg(short = 'o', long)]
    output: PathBuf,
}

/// `OUT.<suffix>.png` beside `-o OUT.png`: the scheme `render` uses for `<stem>.<op>.png`.
fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    out.with_file_name(format!("{stem}.{suffix}.png"))
}

/// Standard errors (`std_error_lux`) of the diffusor objects in a JSON file, if every entry has one.
fn read_diffusor_std_errors(path: &Path) -> Option<Vec<f64>> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    let arr = match &v {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => o.get("diffusors")?.as_array()?,
        _ => return None,
    };
    arr.iter()
        .map(|e| e.get("std_error_lux").and_then(|x| x.as_f64()))
        .collect()
}

fn read_diffusors(path: &Path) -> anyhow::Result<Vec<f64>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(tonemeter::meter::parse_diffusor_json(path, &bytes)?)
}

fn as_tiles(mapped: &[(String, tonemap::Mapped)]) -> Vec<sheet::Tile<'_>> {
    mapped
        .iter()
        .map(|(l, m)| sheet::Tile {
            label: l.clone(),
            width: m.width,
            height: m.height,
            display_linear: &m.display_linear,
        })
        .collect()
}

fn print_report(r: &tonemap::OperatorReport) {
    println!("{} (colour mode {})", r.name, r.colour_mode.as_str());
    for d in &r.derived {
        let unit = if d.unit == tonemap::FLAG_UNIT {
            ""
        } else {
            &d.unit
        };
        match d.std_error {
            Some(se) => println!("  {:24} {:>14} ± {:.6} {unit}", d.name, d.value_text(), se),
            None => println!("  {:24} {:>14} {unit}", d.name, d.value_text()),
        }
    }
    println!(
        "  {:24} {:>14.6} % of pixels",
        "clipped",
        100.0 * r.clipped_fraction
    );
}

/// Take operator, parameters and display from a `tonemeter view` JSON file.
fn apply_params_file(a: &mut TonemapArgs, path: &Path) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let p = tonemeter::view::ViewParams::from_json(&text, &path.display().to_string())?;
    if let (Some(src), Some(name)) = (&p.source, a.input.file_name()) {
        if src.as_str() != name.to_string_lossy() {
            eprintln!(
                "tonemeter: note: {} was saved for {src}, applying it to {}",
                path.display(),
                a.input.display()
            );
        }
    }
    a.op = p.op;
    a.colour_mode = p.colour_mode;
    a.aperture = p.aperture;
    a.contrast = p.contrast;
    a.exponent = p.exponent;
    a.atmosphere = p.atmosphere;
    a.m = p.m;
    a.display_max_cd_m2 = p.display_max_cd_m2;
    a.display_contrast = p.display_contrast;
    a.encoding = p.encoding;
    a.gamma = p.gamma;
    Ok(())
}

/// Run `tonemeter tonemap`; returns the exit code.
pub fn run(mut a: TonemapArgs) -> anyhow::Result<u8> {
    if let Some(path) = a.params.clone() {
        apply_params_file(&mut a, &path)?;
    }
    // The values of the command line first (usage errors, exit 2), before any file is read.
    if let Some(k) = a.units_scale {
        if !(k > 0.0 && k.is_finite()) {
            return Err(crate::usage(format!(
                "--units-scale must be > 0 (cd/m² per unit), got {k}"
            )));
        }
    }
    let encoding = match a.encoding.as_str() {
        "srgb" => Encoding::Srgb,
        "gamma" => Encoding::Gamma(a.gamma),
        e => {
            return Err(crate::usage(format!(
                "--encoding: unknown encoding {e:?}; valid: srgb, gamma"
            )))
        }
    };
    let display = Display {
        max_luminance_cd_m2: a.display_max_cd_m2,
        contrast: a.display_contrast,
        encoding,
    };
    display
        .validate()
        .map_err(|e| crate::usage(e.to_string()))?;
    let params = Params {
        colour_mode: a
            .colour_mode
            .as_deref()
            .map(ColourMode::parse)
            .transpose()
            .map_err(|e| crate::usage(format!("--colour-mode: {e}")))?,
        aperture: a.aperture,
        contrast: a.contrast,
        exponent: a.exponent,
        thesis_affine: a.thesis_affine,
        unit: a.unit.clone(),
        atmosphere: a.atmosphere,
        p: a.p,
        m: a.m,
        n: a.n,
        ..Default::default()
    };
    let all = a.op == "all";
    if !all {
        // unknown name → error listing the valid names
        tonemap::by_name(&a.op, &params).map_err(|e| crate::usage(format!("--op: {e}")))?;
    }
    let names: Vec<&str> = if all || a.sheet {
        tonemap::ALL_OPERATOR_NAMES.to_vec()
    } else {
        vec![a.op.as_str()]
    };
    // Every file this run may write, checked before any work.
    let mut targets = vec![a.output.clone()];
    if all {
        targets.extend(names.iter().map(|n| sibling(&a.output, n)));
    }
    targets.extend(["sheet", "histogram", "bracket"].map(|s| sibling(&a.output, s)));
    tonemeter::output::staged::check_targets(&targets)?;

    let mut img = tonemeter::image::exr::read(&a.input)?;
    if let Some(k) = a.units_scale {
        img.rgb
            .iter_mut()
            .for_each(|c| c.iter_mut().for_each(|v| *v *= k as f32));
        if let Some(var) = img.variance.as_mut() {
            var.iter_mut().for_each(|v| *v *= (k * k) as f32);
        }
        img.meta.units = Units::AbsoluteCdM2;
    } else if a.assume_absolute {
        img.meta.units = Units::AbsoluteCdM2;
    }
    let diffusors = a.diffusors.as_deref().map(read_diffusors).transpose()?;
    let diffusor_se = a.diffusors.as_deref().and_then(read_diffusor_std_errors);
    let mut stats = ImageStats::from_image_with(
        &img,
        &StatsOptions {
            diffusors_lux: diffusors,
            ..Default::default()
        },
    )?;
    if let Some(se) = diffusor_se {
        let lux = stats.diffusors_lux.clone();
        stats = stats.with_diffusor_readings(&lux, &se);
    }
    stats.require_nonblack()?;
    let pm = |se: Option<f64>| se.map(|s| format!(" ± {s:.6}")).unwrap_or_default();
    println!(
        "{}: {}×{} px, {}; mean {:.6}{} cd/m², log average {:.6}{} cd/m², max {:.6} cd/m², min>0 {:.6} cd/m²",
        a.input.display(),
        img.width,
        img.height,
        stats.units,
        stats.mean_luminance,
        pm(stats.mean_luminance_std_error),
        stats.log_average,
        pm(stats.log_average_std_error),
        stats.max_luminance,
        stats.min_nonzero_luminance
    );
    if let Some(e) = stats.median_diffusor_lux {
        println!(
            "  {}, median E {:.6}{} lux (white diffusor luminance {:.6} cd/m²)",
            crate::count(stats.diffusors_lux.len(), "diffusor"),
            e,
            pm(stats.median_diffusor_std_error_lux),
            e / std::f64::consts::PI
        );
    }
    // All or nothing: every PNG is staged and renamed into place only when all were written.
    if let Some(folder) = a.output.parent() {
        crate::create_output_folder(folder)?;
    }
    let mut staged = Staged::new();
    let mut tiles = Vec::new();
    let mut written = 0;
    for name in names {
        let wanted = all || name == a.op;
        let res = tonemap::by_name(name, &params)
            .and_then(|op| op.prepare(&stats, &display))
            .and_then(|p| p.apply(&img));
        let mapped = match res {
            Ok(m) => m,
            Err(e) if !wanted => {
                eprintln!("  (sheet: skipping {name}: {e})");
                continue;
            }
            Err(e) if all => {
                eprintln!("tonemeter: skipping {name}: {e}");
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        if wanted {
            print_report(&mapped.report);
            let out = if all {
                sibling(&a.output, name)
            } else {
                a.output.clone()
            };
            staged.write_with(&out, |p| {
                tonemeter::image::png::write_srgb8(
                    p,
                    mapped.width,
                    mapped.height,
                    &mapped.display_linear,
                    encoding,
                )
            })?;
            written += 1;
        }
        let label = tonemeter::output::sheet_label(&mapped);
        tiles.push((label, mapped));
    }
    if written == 0 {
        bail!("no operator could be applied");
    }
    if a.sheet {
        let t = as_tiles(&tiles);
        staged.write_with(&sibling(&a.output, "sheet"), |p| {
            sheet::write(p, &t, 4, 320, encoding)
        })?;
        let mil = tonemeter::output::min_info_loss_interval(tiles.iter().map(|(_, m)| m));
        staged.write_with(&sibling(&a.output, "histogram"), |p| {
            histogram::write_standard(p, &stats, mil)
        })?;
    }
    if a.bracket {
        let mut mapped = Vec::new();
        for c in [10.0, 50.0, 200.0] {
            for step in -6..=6 {
                let ap = step as f64 * 0.5;
                let p = Params {
                    aperture: Some(ap),
                    contrast: Some(c),
                    ..params.clone()
                };
                let m = tonemap::by_name("interactive", &p)?
                    .prepare(&stats, &display)?
                    .apply(&img)?;
                mapped.push((format!("a={ap:+.1} c={c}"), m));
            }
        }
        let t = as_tiles(&mapped);
        staged.write_with(&sibling(&a.output, "bracket"), |p| {
            sheet::write(p, &t, 13, 160, encoding)
        })?;
    }
    let bracket = sibling(&a.output, "bracket");
    for w in staged.commit()? {
        if w == bracket {
            println!(
                "wrote {} (aperture −3…+3 in 0.5 steps × contrast 10, 50, 200)",
                w.display()
            );
        } else {
            println!("wrote {}", w.display());
        }
    }
    Ok(0)
}
