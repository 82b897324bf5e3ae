//! Time to a common error, tonemeter against Mitsuba 3 (`llvm_ad_rgb`) and Blender's Cycles
//! (with and without path guiding) on the staircase and the living room: runs
//! `scripts/time_to_error.py` with this build's `tonemeter` binary. The script says what it
//! installs and skips a renderer it cannot install, with the reason.
//!
//! `cargo bench --bench time_to_error [-- SCRIPT FLAGS]` (e.g. `-- --scenes staircase`).

use std::process::{exit, Command};

fn main() {
    let root = env!("CARGO_MANIFEST_DIR");
    // cargo passes `--bench` to a bench without the harness; the rest goes to the script.
    let pass: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let status = Command::new("python3")
        .arg(format!("{root}/scripts/time_to_error.py"))
        .arg("--tonemeter")
        .arg(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("--work")
        .arg(format!("{root}/target/time-to-error"))
        .args(pass)
        .status();
    match status {
        Ok(s) if s.success() => {}
        Ok(s) => exit(s.code().unwrap_or(1)),
        Err(e) => {
            eprintln!("time_to_error: cannot run python3 ({e}); skipped");
        }
    }
}
