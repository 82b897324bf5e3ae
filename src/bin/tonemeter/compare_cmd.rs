//! `tonemeter compare`: statistical comparison of a test EXR with a reference EXR.
//!
//! Luminance tests and the colour test (R, G, B) of [`compare::compare`].
//! Exit codes: 0 the images agree, 1 they differ, 2 any error (unreadable file, different
//! resolution, missing channels, differing units). Errors are reported here, not returned,
//! because `main` maps `Err` to exit code 1.

use std::path::{Path, PathBuf};

use tonemeter::compare::{self, CompareOptions, CompareReport};
use tonemeter::image::{exr, Units};
use tonemeter::output::staged::{self, Staged};

/// Arguments of `tonemeter compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// The test image (needs a `variance` channel).
    test: PathBuf,
    /// The reference image (its `variance` channel is used unless --ref-variance is given).
    reference: PathBuf,
    /// Separate reference variance EXR: its `variance` channel, else its luminance.
    #[arg(long, value_name = "REF_VAR.exr")]
    ref_variance: Option<PathBuf>,
    /// Significance level of both tests (the per-pixel one is Šidák-corrected).
    #[arg(long, default_value_t = 0.01)]
    alpha: f64,
    /// Largest fraction of failing pixels that still passes.
    #[arg(long, default_value_t = 0.0025)]
    max_fail_fraction: f64,
    /// Write a false-colour PNG of the per-pixel z-scores.
    #[arg(long, value_name = "OUT.png")]
    diff: Option<PathBuf>,
    /// Write the metrics as JSON.
    #[arg(long, value_name = "OUT.json")]
    json: Option<PathBuf>,
}

/// Run `tonemeter compare`; returns the exit code.
pub fn run(args: CompareArgs) -> anyhow::Result<u8> {
    match run_inner(&args) {
        Ok(true) => Ok(0),
        Ok(false) => Ok(1),
        Err(e) => {
            eprintln!("tonemeter: error: {e}");
            Ok(2)
        }
    }
}

fn run_inner(args: &CompareArgs) -> tonemeter::Result<bool> {
    let outputs: Vec<&Path> = [&args.diff, &args.json]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    staged::check_targets(&outputs)?;
    let test = exr::read(&args.test)?;
    let reference = exr::read(&args.reference)?;
    let ref_var = args.ref_variance.as_deref().map(exr::read).transpose()?;
    let opts = CompareOptions {
        alpha: args.alpha,
        max_fail_fraction: args.max_fail_fraction,
    };
    let report = compare::compare(&test, &reference, ref_var.as_ref(), &opts)?;
    // The outputs are written (all or nothing) before the verdict is printed: a verdict
    // followed by an error would leave the caller unsure which to believe.
    for p in &outputs {
        if let Some(folder) = p.parent().filter(|f| !f.as_os_str().is_empty()) {
            std::fs::create_dir_all(folder).map_err(|e| tonemeter::Error::io(folder, e))?;
        }
    }
    let mut files = Staged::new();
    if let Some(p) = &args.diff {
        files.write_with(p, |tmp| compare::write_diff_png(tmp, &report))?;
    }
    if let Some(p) = &args.json {
        let json = serde_json::to_vec_pretty(&report)
            .map_err(|e| tonemeter::Error::Config(format!("cannot encode the report: {e}")))?;
        files.write_bytes(p, &json)?;
    }
    let written = files.commit()?;
    print_report(&report);
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(report.passed)
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "pass"
    } else {
        "FAIL"
    }
}

fn print_report(r: &CompareReport) {
    let (l, l2) = match r.units {
        Units::AbsoluteCdM2 => ("cd/m²", "(cd/m²)²"),
        Units::Relative => ("(relative units)", "(relative units)²"),
        Units::IlluminanceLux => ("lx", "lx²"),
    };
    println!(
        "image                      {}×{} ({} pixels)",
        r.width,
        r.height,
        r.width * r.height
    );
    println!(
        "mean luminance test        {:.6e} {l}",
        r.mean_luminance_test
    );
    println!(
        "mean luminance reference   {:.6e} {l}",
        r.mean_luminance_ref
    );
    println!(
        "mean luminance ratio       {:.6} (ratio)",
        r.mean_luminance_ratio
    );
    println!(
        "relative MSE               {:.6e} (ratio; ε = {:.3e} {l2})",
        r.relative_mse, r.relative_mse_epsilon
    );
    println!("mean absolute error        {:.6e} {l}", r.mean_abs_error);
    println!(
        "per-pixel z-test           {} failed pixels = {:.6} (fraction), allowed {} (fraction); Šidák α = {:.3e} (|z| > {:.3}): {}",
        r.failed_pixels,
        r.fail_fraction,
        r.max_fail_fraction,
        r.pixel_alpha,
        r.pixel_z_threshold,
        verdict(r.pixel_test_passed)
    );
    if r.invalid_pixels > 0 {
        println!(
            "invalid pixels             {} (NaN/inf, counted as failed)",
            r.invalid_pixels
        );
    }
    println!(
        "image mean test            difference {:.6e} {l} ± {:.3e} {l}, z = {:.3} (|z| limit {:.3}, α = {}), p = {:.3e}: {}",
        r.mean_difference,
        r.mean_difference_std_error,
        r.image_z,
        r.image_z_threshold,
        r.alpha,
        r.image_p_value,
        verdict(r.image_test_passed)
    );
    for line in channel_lines(r) {
        println!("{line}");
    }
    if let Some(why) = &r.channel_test_skipped {
        eprintln!("tonemeter: warning: {why}");
    }
    println!(
        "result                     {}",
        if r.passed { "agree" } else { "DIFFER" }
    );
}

/// The colour test's lines (the same two tests on R, G and B), for `compare` and `regress`.
pub(crate) fn channel_lines(r: &CompareReport) -> Vec<String> {
    let Some(c) = &r.channel_test else {
        return vec![format!(
            "colour test                not run: {}",
            r.channel_test_skipped
                .as_deref()
                .unwrap_or("no per-channel variance")
        )];
    };
    let per = |f: &dyn Fn(usize) -> String| {
        (0..3)
            .map(|k| format!("{} {}", compare::CHANNEL_NAMES[k], f(k)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let n = r.width * r.height;
    vec![
        format!(
            "colour per-pixel z-test    failed pixels {} of {n} each = {:.6} (fraction of pixel channels), allowed {} (fraction); Šidák α = {:.3e} over 3 × {n} (|z| > {:.3}): {}",
            per(&|k| c.failed_pixels[k].to_string()),
            c.fail_fraction,
            r.max_fail_fraction,
            c.pixel_alpha,
            c.pixel_z_threshold,
            verdict(c.pixel_test_passed)
        ),
        format!(
            "colour mean test           {} (|z| limit {:.3}, Šidák α = {:.3e} over 3 channels): {}",
            per(&|k| format!(
                "z = {:.3}, p = {:.3e}",
                c.image_z[k], c.image_p_value[k]
            )),
            c.image_z_threshold,
            c.image_alpha,
            verdict(c.image_test_passed)
        ),
    ]
}
