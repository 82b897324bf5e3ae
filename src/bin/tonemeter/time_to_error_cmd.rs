//! `tonemeter chart --time-to-error`: two or more render settings (by default guiding off
//! and on, where `render` has `--guiding`) rendered through `tonemeter render` over the spp
//! ladder and a few seeds, each against its own cached reference; relative MSE of
//! luminance per pixel against render time as PNG, SVG and CSV, and each setting's time to
//! a common error.

use crate::chart_cmd::ChartArgs;
use anyhow::Context;
use std::path::PathBuf;
use std::process::Command;
use tonemeter::analysis::chart::fnv1a;
use tonemeter::analysis::{plot, time_to_error as tte};
use tonemeter::output::staged::Staged;

/// A setting: its label and the `render` flags it adds.
struct Setting {
    label: String,
    flags: Vec<String>,
}

fn render_has_flag(long: &str) -> bool {
    let cmd = <crate::Cli as clap::CommandFactory>::command();
    cmd.find_subcommand("render")
        .is_some_and(|r| r.get_arguments().any(|a| a.get_long() == Some(long)))
}

/// `LABEL=FLAGS` (FLAGS split at whitespace), or the guiding pair by default.
fn settings(variants: &[String]) -> anyhow::Result<Vec<Setting>> {
    if variants.is_empty() {
        if !render_has_flag("guiding") {
            return Err(crate::usage(
                "--time-to-error compares render settings: give two or more --variant LABEL=FLAGS (this build's render has no --guiding to compare by default)",
            ));
        }
        return Ok(["off", "on"]
            .iter()
            .map(|v| Setting {
                label: format!("guiding {v}"),
                flags: vec!["--guiding".into(), (*v).into()],
            })
            .collect());
    }
    let mut out: Vec<Setting> = Vec::new();
    for v in variants {
        let Some((label, flags)) = v.split_once('=') else {
            return Err(crate::usage(format!(
                "--variant {v:?}: expected LABEL=FLAGS, e.g. \"deep=--max-depth 12\""
            )));
        };
        let label = label.trim();
        if label.is_empty() || out.iter().any(|s| s.label == label) {
            return Err(crate::usage(format!(
                "--variant {v:?}: each variant needs its own non-empty label"
            )));
        }
        out.push(Setting {
            label: label.into(),
            flags: flags.split_whitespace().map(String::from).collect(),
        });
    }
    if out.len() < 2 {
        return Err(crate::usage(
            "--time-to-error needs at least two --variant settings to compare",
        ));
    }
    Ok(out)
}

/// Flags that the chart sets itself; a variant giving one would be silently overridden.
const OWN_FLAGS: &[&str] = &[
    "--spp",
    "--seed",
    "--resolution",
    "--out",
    "--threads",
    "--diffusor-spp",
];

/// One `tonemeter render` of the scene: (the image, the report's render time in s).
struct Renderer<'a> {
    exe: PathBuf,
    args: &'a ChartArgs,
    tmp: PathBuf,
    stem: String,
}

impl Renderer<'_> {
    fn render(
        &self,
        s: &Setting,
        spp: u32,
        seed: u64,
    ) -> anyhow::Result<(tonemeter::image::RadianceImage, f64)> {
        let (w, h) = self.args.resolution;
        let out = Command::new(&self.exe)
            .arg("render")
            .arg(&self.args.scene)
            .args(["--spp", &spp.to_string(), "--seed", &seed.to_string()])
            .args(["--resolution", &format!("{w}x{h}")])
            .args(["--threads", &self.args.threads.to_string()])
            .args(["--diffusor-spp", "1", "--out"])
            .arg(&self.tmp)
            .args(&s.flags)
            .output()
            .context("running tonemeter render")?;
        if !out.status.success() {
            let err = String::from_utf8_lossy(&out.stderr);
            let msg = format!(
                "variant '{}' ({}): render failed: {}",
                s.label,
                s.flags.join(" "),
                err.trim()
            );
            // A bad variant flag is a bad command line.
            return Err(if out.status.code() == Some(2) {
                crate::usage(msg)
            } else {
                anyhow::anyhow!(msg)
            });
        }
        let report: serde_json::Value = serde_json::from_slice(
            &std::fs::read(self.tmp.join(format!("{}.json", self.stem)))
                .context("reading the render's report")?,
        )?;
        let secs = report["timing_s"]["render"]
            .as_f64()
            .context("the render's report has no timing_s.render")?;
        let img = tonemeter::image::exr::read(&self.tmp.join(format!("{}.exr", self.stem)))?;
        Ok((img, secs))
    }
}

pub fn run(args: &ChartArgs) -> anyhow::Result<u8> {
    let settings = settings(&args.variant)?;
    for s in &settings {
        if let Some(f) = s.flags.iter().find(|f| OWN_FLAGS.contains(&f.as_str())) {
            return Err(crate::usage(format!(
                "--variant '{}': {f} is set by the chart itself (use --spp, --seed, --resolution, --threads of chart)",
                s.label
            )));
        }
    }
    if args.seeds < 2 {
        return Err(crate::usage(
            "--seeds must be at least 2 (the error's standard error needs two)",
        ));
    }
    let mut spp = args.spp.clone();
    spp.sort_unstable();
    spp.dedup();
    let top = *spp.last().unwrap_or(&0);
    if spp.first() == Some(&0) || top == 0 || args.reference_spp < 4 * top {
        return Err(crate::usage(format!(
            "the reference spp ({}) must be at least 4 x the largest ladder spp ({top}), and every spp at least 1",
            args.reference_spp
        )));
    }
    let bytes = std::fs::read(&args.scene).with_context(|| format!("{}", args.scene.display()))?;
    let stem = crate::stem(&args.scene);
    let path = |ext: &str| args.out.join(format!("{stem}.time-to-error.{ext}"));
    tonemeter::output::staged::check_targets(["png", "svg", "csv"].map(path))?;
    crate::create_output_folder(&args.out)?;
    let tmp = args
        .out
        .join(format!(".time-to-error-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).with_context(|| format!("{}", tmp.display()))?;
    let r = Renderer {
        exe: std::env::current_exe()?,
        args,
        tmp: tmp.clone(),
        stem: stem.clone(),
    };
    let result = measure(&r, &settings, &spp, &bytes);
    let _ = std::fs::remove_dir_all(&tmp);
    let result = result?;

    let panel = result.panel(&stem);
    let mut staged = Staged::new();
    staged.write_with(&path("png"), |p| {
        plot::write_png(p, std::slice::from_ref(&panel), 1000, 700)
    })?;
    staged.write_with(&path("svg"), |p| {
        plot::write_svg(p, std::slice::from_ref(&panel), 1000, 700)
    })?;
    staged.write_bytes(&path("csv"), result.csv().as_bytes())?;
    let written = staged.commit()?;

    println!(
        "{}: {}x{} px, {} seeds per rung, each setting against its own {} spp reference (cached in {})",
        args.scene.display(),
        args.resolution.0,
        args.resolution.1,
        args.seeds,
        args.reference_spp,
        args.out.display()
    );
    println!(
        "{:<16} {:>5} {:>14} {:>32}",
        "setting", "spp", "render (s)", "rel. MSE per pixel (ratio)"
    );
    for c in &result.curves {
        for g in &c.rungs {
            println!(
                "{:<16} {:>5} {:>14.3} {:>20.4e} ± {:<9.2e}",
                c.label, g.spp, g.render_s, g.rel_mse.value, g.rel_mse.std_error
            );
        }
    }
    if let Some(target) = result.target() {
        println!("time to the common target {target:.4e} (the largest top-rung error; log-log interpolation):");
        for (label, t) in result.times_to_target() {
            match t {
                Some(t) => println!("  {label:<16} {t:.3} s"),
                None => println!("  {label:<16} not reached"),
            }
        }
    }
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}

fn measure(
    r: &Renderer,
    settings: &[Setting],
    spp: &[u32],
    scene_bytes: &[u8],
) -> anyhow::Result<tte::TimeToError> {
    let args = r.args;
    let mut curves = Vec::new();
    for s in settings {
        let key = format!(
            "tte {}x{} ref {} seed {} flags {}",
            args.resolution.0,
            args.resolution.1,
            args.reference_spp,
            args.seed,
            s.flags.join(" ")
        );
        let h = fnv1a(key.as_bytes(), fnv1a(scene_bytes, 0xcbf29ce484222325));
        let ref_path = args
            .out
            .join(format!("{}.tte-reference-{h:016x}.exr", r.stem));
        let reference = if ref_path.is_file() {
            tonemeter::image::exr::read(&ref_path)?
        } else {
            eprint!("\r{}: reference {} spp   ", s.label, args.reference_spp);
            let (img, _) = r.render(s, args.reference_spp, args.seed ^ 0x7e7e_7e7e)?;
            tonemeter::image::exr::write(&ref_path, &img)?;
            img
        };
        let mut curve = tte::Curve {
            label: s.label.clone(),
            flags: s.flags.clone(),
            reference_spp: args.reference_spp,
            rungs: Vec::new(),
        };
        for &n in spp {
            let mut seeds = Vec::new();
            for k in 0..args.seeds as u64 {
                eprint!("\r{}: {n} spp, seed {}   ", s.label, k + 1);
                let (img, secs) = r.render(s, n, args.seed + k)?;
                seeds.push((secs, tte::rel_mse_per_pixel(&img, &reference)?));
            }
            curve.push(n, &seeds);
        }
        curves.push(curve);
    }
    eprintln!();
    Ok(tte::TimeToError {
        scene: args.scene.display().to_string(),
        width: args.resolution.0,
        height: args.resolution.1,
        seeds: args.seeds,
        curves,
    })
}
