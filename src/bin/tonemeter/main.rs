//! The `tonemeter` command line: argument parsing, progress, file naming and exit codes.
//! All work is done by the library; each subcommand lives in its own module.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod chart_cmd;
mod compare_cmd;
mod falsecolor_cmd;
mod regress_cmd;
mod render_cmd;
mod stability_cmd;
mod tonemap_cmd;
mod view_cmd;
mod view_http;

/// A path tracer with a built-in light meter, in absolute photometric units.
#[derive(Parser)]
#[command(name = "tonemeter", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a glTF/OBJ scene to EXR (cd/m²) + JSON report + PNG previews.
    Render(render_cmd::RenderArgs),
    /// Tone map an RGB EXR (from tonemeter or any renderer) to PNG.
    Tonemap(tonemap_cmd::TonemapArgs),
    /// Compare a test EXR with a reference statistically (exit 0 agree, 1 differ, 2 error).
    Compare(compare_cmd::CompareArgs),
    /// Regression renders: check every case of scenes/regress.toml against its reference
    /// (exit 0 pass, 1 fail, 2 error); --update re-renders the references.
    Regress(regress_cmd::RegressArgs),
    /// Stability under Monte Carlo noise: per operator, the coefficient of variation across
    /// seeds of its scalefactor / curve parameters and of its mean display value.
    Stability(stability_cmd::StabilityArgs),
    /// Speed against accuracy: render time vs image, diffusor and display error over an
    /// spp ladder, against a cached high-spp reference (PNG, SVG, CSV).
    Chart(chart_cmd::ChartArgs),
    /// False colour: a luminance (cd/m²) or illuminance (lux) EXR as stepped colours with a
    /// legend, to read light levels off a picture.
    Falsecolor(falsecolor_cmd::FalsecolorArgs),
    /// Interactive calibration in the browser: a local server (127.0.0.1) for one EXR.
    View(view_cmd::ViewArgs),
}

/// `n` things in words: "1 thread", "2 threads".
pub(crate) fn count(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// Every operator's name, for the commands that compare all of them (chart, stability).
pub(crate) fn all_operators() -> Vec<String> {
    tonemeter::tonemap::ALL_OPERATOR_NAMES
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// Create the output folder and return the file stem outputs are named after (the scene's).
pub(crate) fn output_stem(
    out: &std::path::Path,
    scene: &std::path::Path,
) -> anyhow::Result<String> {
    use anyhow::Context;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    Ok(scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render_cmd::run(a),
        Command::Tonemap(a) => tonemap_cmd::run(a),
        Command::Compare(a) => compare_cmd::run(a),
        Command::Regress(a) => regress_cmd::run(a),
        Command::Stability(a) => stability_cmd::run(a),
        Command::Chart(a) => chart_cmd::run(a),
        Command::View(a) => view_cmd::run(a),
        Command::Falsecolor(a) => falsecolor_cmd::run(a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("tonemeter: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
