//! The `tonemeter` command line: argument parsing, progress, file naming and exit codes.
//! All work is done by the library; each subcommand lives in its own module.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod chart_cmd;
mod compare_cmd;
mod daylight_args;
mod falsecolor_cmd;
mod merge_cmd;
mod regress_cmd;
mod render_cmd;
mod shard_cmd;
mod stability_cmd;
mod time_to_error_cmd;
mod tonemap_cmd;
mod view_cmd;
mod view_http;

/// The exit codes, shown under every command's `--help` (and in the README).
const EXIT_CODES: &str = "Exit codes:
  0    success
  1    a failure during the work: unreadable or malformed input, an output that cannot be
       written (one line on stderr; earlier outputs are left untouched)
  2    a bad command line: unknown flag or operator name, a value out of range
  130  a render interrupted with Ctrl-C
compare: 0 the images agree, 1 they differ, 2 any error.
regress: 0 every case passed, 1 a case failed, 2 any error.";

/// A path tracer with a built-in light meter, in absolute photometric units.
#[derive(Parser)]
#[command(name = "tonemeter", version, about, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a glTF/OBJ scene to EXR (cd/m²) + JSON report + PNG previews.
    #[command(after_help = EXIT_CODES)]
    Render(render_cmd::RenderArgs),
    /// Merge the shards of a render (`render --shard I/N`) into exactly what one render with
    /// every sample writes.
    #[command(after_help = EXIT_CODES)]
    Merge(merge_cmd::MergeArgs),
    /// Tone map an RGB EXR (from tonemeter or any renderer) to PNG.
    #[command(after_help = EXIT_CODES)]
    Tonemap(tonemap_cmd::TonemapArgs),
    /// Compare a test EXR with a reference statistically (exit 0 agree, 1 differ, 2 error).
    #[command(after_help = EXIT_CODES)]
    Compare(compare_cmd::CompareArgs),
    /// Regression renders: check every case of scenes/regress.toml against its reference
    /// (exit 0 pass, 1 fail, 2 error); --update re-renders the references.
    #[command(after_help = EXIT_CODES)]
    Regress(regress_cmd::RegressArgs),
    /// Stability under Monte Carlo noise: per operator, the coefficient of variation across
    /// seeds of its scalefactor / curve parameters and of its mean display value.
    #[command(after_help = EXIT_CODES)]
    Stability(stability_cmd::StabilityArgs),
    /// Speed against accuracy: render time vs image, diffusor and display error over an
    /// spp ladder, against a cached high-spp reference (PNG, SVG, CSV).
    #[command(after_help = EXIT_CODES)]
    Chart(chart_cmd::ChartArgs),
    /// False colour: a luminance (cd/m²) or illuminance (lux) EXR as stepped colours with a
    /// legend, to read light levels off a picture.
    Falsecolor(falsecolor_cmd::FalsecolorArgs),
    /// Interactive calibration in the browser: a local server (127.0.0.1) for one EXR.
    #[command(after_help = EXIT_CODES)]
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

/// The file stem outputs are named after (the scene's).
pub(crate) fn stem(scene: &std::path::Path) -> String {
    scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into())
}

/// Create the output folder (and its parents) if it is missing.
pub(crate) fn create_output_folder(out: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    if out.as_os_str().is_empty() {
        return Ok(());
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output folder {}", out.display()))
}

/// A bad value or combination on the command line, found after clap's parsing: exit code 2,
/// like clap's own usage errors.
#[derive(Debug)]
pub(crate) struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// A usage error (exit code 2) with this message.
pub(crate) fn usage(message: impl Into<String>) -> anyhow::Error {
    Usage(message.into()).into()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::View(_)) {
        // Rust ignores SIGPIPE, so printing into a closed pipe (`tonemeter ... | head`) would
        // panic; a command-line tool should end quietly instead, as `cat` does. Not for `view`:
        // its server must survive a browser closing a connection.
        // SAFETY: called before any thread is started; restores the default disposition.
        #[cfg(unix)]
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    let result = match cli.command {
        Command::Render(a) => render_cmd::run(a),
        Command::Merge(a) => merge_cmd::run(a),
        Command::Tonemap(a) => tonemap_cmd::run(a),
        Command::Compare(a) => compare_cmd::run(a),
        Command::Regress(a) => regress_cmd::run(a),
        Command::Stability(a) => stability_cmd::run(a),
        Command::Chart(a) if a.time_to_error => time_to_error_cmd::run(&a),
        Command::Chart(a) => chart_cmd::run(a),
        Command::View(a) => view_cmd::run(a),
        Command::Falsecolor(a) => falsecolor_cmd::run(a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("tonemeter: error: {e:#}");
            ExitCode::from(if e.chain().any(|c| c.is::<Usage>()) {
                2
            } else {
                1
            })
        }
    }
}
