//! The `tonemeter` command line: argument parsing, progress, file naming and exit codes.
//! All work is done by the library; each subcommand lives in its own module.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod compare_cmd;
mod regress_cmd;
mod render_cmd;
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
    /// Interactive calibration in the browser: a local server (127.0.0.1) for one EXR.
    View(view_cmd::ViewArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render_cmd::run(a),
        Command::Tonemap(a) => tonemap_cmd::run(a),
        Command::Compare(a) => compare_cmd::run(a),
        Command::Regress(a) => regress_cmd::run(a),
        Command::View(a) => view_cmd::run(a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("tonemeter: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
