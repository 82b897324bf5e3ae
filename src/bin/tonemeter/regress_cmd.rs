//! `tonemeter regress`: render every case of a config at its small budget and test it
//! against the committed references (`--update` re-renders the references).
//!
//! Exit codes: 0 every case passed, 1 any case failed, 2 any error (missing reference,
//! unreadable config or scene). All cases are run even after a failure or an error.

use std::io::Write;
use std::path::{Path, PathBuf};

use tonemeter::compare::CompareOptions;
use tonemeter::output::staged::Staged;
use tonemeter::regress::{self, CaseReport, Comparison, Config, RegressOptions, UpdateReport};

/// Arguments of `tonemeter regress`.
#[derive(clap::Args)]
pub struct RegressArgs {
    /// The list of cases; references are read from `refs/` beside it [default:
    /// scenes/regress.toml in the project root: the nearest folder, from the current one
    /// upwards, that holds scenes/regress.toml or Cargo.toml].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where failure artefacts (<name>.test.exr, .ref.exr, .diff.png, .json) are written
    /// [default: target/regress-out in the project root].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Re-render the references at `reference_spp` and report what changed.
    #[arg(long)]
    update: bool,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Only the cases with these names (repeatable).
    #[arg(long = "case", value_name = "NAME")]
    cases: Vec<String>,
    /// Run only job I of N (0-based) of the cases: a deterministic share balanced by the
    /// cases' expected cost, so that N jobs (a CI matrix) run every case exactly once; `auto`
    /// as for `render --shard`.
    #[arg(long, value_parser = crate::shard_cmd::parse_shard)]
    shard: Option<crate::shard_cmd::ShardArg>,
}

/// Run `tonemeter regress`; returns the exit code.
pub fn run(args: RegressArgs) -> anyhow::Result<u8> {
    let root = match (&args.config, &args.out) {
        (Some(_), Some(_)) => None,
        _ => std::env::current_dir().ok().and_then(|d| project_root(&d)),
    };
    let config_path = match (&args.config, &root) {
        (Some(c), _) => c.clone(),
        (None, Some(r)) => r.join(DEFAULT_CONFIG),
        (None, None) => {
            eprintln!(
                "tonemeter: error: no project root (a folder holding {DEFAULT_CONFIG} or Cargo.toml) in the current folder or above it; run from inside the project or pass --config FILE"
            );
            return Ok(2);
        }
    };
    let out = match (&args.out, &root) {
        (Some(o), _) => o.clone(),
        (None, Some(r)) => r.join(DEFAULT_OUT),
        (None, None) => PathBuf::from(DEFAULT_OUT),
    };
    let config = match Config::load(&config_path) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("tonemeter: error: {e}");
            if args.config.is_none() {
                eprintln!("tonemeter: note: pass --config FILE to use another list of cases");
            }
            return Ok(2);
        }
    };
    if let Some(unknown) = args
        .cases
        .iter()
        .find(|n| !config.cases.iter().any(|c| &c.name == *n))
    {
        eprintln!(
            "tonemeter: error: {}: no case named '{unknown}'",
            config_path.display()
        );
        return Ok(2);
    }
    let opts = RegressOptions {
        out_dir: out.clone(),
        threads: args.threads,
        compare: CompareOptions::default(),
        tonemap_rel_tol: regress::DEFAULT_TONEMAP_REL_TOL,
    };
    let mut cases: Vec<_> = config
        .cases
        .iter()
        .filter(|c| args.cases.is_empty() || args.cases.contains(&c.name))
        .collect();
    if let Some(shard) = args.shard {
        let (index, count) = crate::shard_cmd::resolve(shard)?;
        let jobs = regress::shard::deal(&cases, count as usize, args.update);
        let all = cases.len();
        cases = cases
            .into_iter()
            .zip(jobs)
            .filter(|&(_, j)| j as u64 == index)
            .map(|(c, _)| c)
            .collect();
        let names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
        println!(
            "shard {index}/{count}: {} of {all} cases: {}",
            cases.len(),
            names.join(", ")
        );
        if cases.is_empty() {
            return Ok(0);
        }
    }
    if cases.is_empty() {
        eprintln!(
            "tonemeter: error: {}: no [[case]] to run",
            config_path.display()
        );
        return Ok(2);
    }
    if args.update {
        // All or nothing: the new references are renamed into place only when every case
        // rendered and every file was written.
        let mut staged = Staged::new();
        let mut errors = 0;
        let mut reports = Vec::new();
        for case in cases {
            match regress::update_case(&config, case, &opts, &mut staged) {
                Ok(r) => {
                    for w in &r.warnings {
                        eprintln!("tonemeter: warning: case '{}': {w}", r.name);
                    }
                    reports.push(r)
                }
                Err(e) => {
                    errors += 1;
                    eprintln!("tonemeter: error: case '{}': {e}", case.name);
                }
            }
        }
        if errors > 0 {
            drop(staged);
            eprintln!(
                "tonemeter: error: {} failed; no reference was updated",
                crate::count(errors, "case")
            );
            return Ok(2);
        }
        if let Err(e) = staged.commit() {
            eprintln!("tonemeter: error: {e}; no reference was updated");
            return Ok(2);
        }
        for r in &reports {
            print_update(r);
        }
        return Ok(0);
    }

    let mut rows = Vec::new();
    let (mut failed, mut errors) = (false, 0);
    for case in cases {
        match regress::check_case(&config, case, &opts) {
            Ok(r) => {
                for w in &r.warnings {
                    eprintln!("tonemeter: warning: case '{}': {w}", r.name);
                }
                failed |= !r.passed();
                rows.push(Ok(r));
            }
            Err(e) => {
                errors += 1;
                // stdout first: its lines so far stay before this one when both go to one file.
                let _ = std::io::stdout().flush();
                eprintln!("tonemeter: error: case '{}': {e}", case.name);
                rows.push(Err((case.name.clone(), e.to_string())));
            }
        }
    }
    print_table(&rows);
    for r in rows.iter().flatten().filter(|r| !r.passed()) {
        print_failure(r);
    }
    if failed {
        println!(
            "failure artefacts (<name>.test.exr, .ref.exr, .diff.png, .json) are in {}",
            out.display()
        );
    }
    let passed = rows.iter().flatten().filter(|r| r.passed()).count();
    println!(
        "regress: {}: {passed} passed, {} failed, {}",
        crate::count(rows.len(), "case"),
        rows.len() - passed - errors,
        crate::count(errors, "error")
    );
    Ok(if errors > 0 {
        2
    } else if failed {
        1
    } else {
        0
    })
}

/// The config `regress` reads unless told otherwise, relative to the project root.
const DEFAULT_CONFIG: &str = "scenes/regress.toml";
/// Where failure artefacts go unless told otherwise, relative to the project root.
const DEFAULT_OUT: &str = "target/regress-out";

/// The nearest folder from `start` upwards that holds `scenes/regress.toml` or `Cargo.toml`.
fn project_root(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .find(|d| d.join(DEFAULT_CONFIG).is_file() || d.join("Cargo.toml").is_file())
        .map(Path::to_path_buf)
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "pass"
    } else {
        "FAIL"
    }
}

fn print_table(rows: &[Result<CaseReport, (String, String)>]) {
    println!(
        "{:<16} {:<6} {:>14} {:>14} {:>16} {:>12} {:>18} {:>9}",
        "case",
        "status",
        "mean Y ratio",
        "rel. MSE",
        "failing pixels",
        "image z",
        "worst diffusor z",
        "time"
    );
    for row in rows {
        match row {
            Ok(r) => {
                let c = &r.comparison;
                println!(
                    "{:<16} {:<6} {:>8.4} ratio {:>8.2e} ratio {:>7.3} % pixels {:>8.2} (σ) {:>14} {:>7.2} s",
                    r.name,
                    verdict(r.passed()),
                    c.image.mean_luminance_ratio,
                    c.image.relative_mse,
                    100.0 * c.image.fail_fraction,
                    c.image.image_z,
                    worst_z(c),
                    r.seconds
                );
            }
            Err((name, e)) => println!("{name:<16} {:<6} {e}", "ERROR"),
        }
    }
}

fn worst_z(c: &Comparison) -> String {
    match c.diffusors.worst_abs_z {
        Some(z) => format!("{z:.2} (σ)"),
        None => "none".into(),
    }
}

/// Details of one comparison: the parts that failed, or (for `--update`) everything.
fn print_details(c: &Comparison, all: bool) {
    let i = &c.image;
    if all || !i.pixel_test_passed {
        println!(
            "  per-pixel z-test: {} of {} pixels = {:.3} % fail (allowed {:.2} %), Šidák |z| > {:.3}: {}",
            i.failed_pixels,
            i.width * i.height,
            100.0 * i.fail_fraction,
            100.0 * i.max_fail_fraction,
            i.pixel_z_threshold,
            verdict(i.pixel_test_passed)
        );
    }
    if all || !i.image_test_passed {
        println!(
            "  image mean test: mean Y {:.6e} vs {:.6e} cd/m² (ratio {:.5}), difference {:.3e} ± {:.3e} cd/m², z = {:.2} (limit {:.2}): {}",
            i.mean_luminance_test,
            i.mean_luminance_ref,
            i.mean_luminance_ratio,
            i.mean_difference,
            i.mean_difference_std_error,
            i.image_z,
            i.image_z_threshold,
            verdict(i.image_test_passed)
        );
    }
    if all || !i.channel_test.as_ref().is_some_and(|t| t.passed) {
        for line in crate::compare_cmd::channel_lines(i) {
            println!(
                "  {}",
                line.split_whitespace().collect::<Vec<_>>().join(" ")
            );
        }
    }
    let d = &c.diffusors;
    for k in d.checks.iter().filter(|k| all || k.failed) {
        println!(
            "  diffusor '{}': E = {:.6e} ± {:.2e} lux vs {:.6e} ± {:.2e} lux, z = {:.2} (Šidák limit {:.2}): {}",
            k.name,
            k.test_lux,
            k.test_std_error_lux,
            k.ref_lux,
            k.ref_std_error_lux,
            k.z,
            d.z_threshold,
            verdict(!k.failed)
        );
    }
    for n in &d.missing {
        println!("  diffusor '{n}': in the reference only: FAIL");
    }
    for n in &d.extra {
        println!("  diffusor '{n}': not in the reference: FAIL");
    }
    for k in c.tonemap.checks.iter().filter(|k| all || k.failed) {
        println!(
            "  tonemap {}.{}: {} vs {}, relative difference {:.3e} (ratio; tolerance {}): {}",
            k.operator,
            k.key,
            value_or_missing(k.test),
            value_or_missing(k.reference),
            k.rel_diff,
            c.tonemap.rel_tol,
            verdict(!k.failed)
        );
    }
}

/// A tone mapping value in the test or the reference, or the word `missing`.
fn value_or_missing(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6e}"))
        .unwrap_or_else(|| "missing".into())
}

fn print_failure(r: &CaseReport) {
    println!("{}: FAIL", r.name);
    print_details(&r.comparison, false);
}

fn print_update(r: &UpdateReport) {
    println!(
        "{}: wrote {} and {} in {:.2} s",
        r.name,
        r.files[0].display(),
        r.files[1].display(),
        r.seconds
    );
    match &r.previous {
        None => println!("  no previous reference"),
        Some(Err(e)) => println!("  cannot compare with the previous reference: {e}"),
        Some(Ok(c)) => {
            println!(
                "  compared with the previous reference: {}",
                if c.passed {
                    "statistically the same"
                } else {
                    "CHANGED"
                }
            );
            print_details(c, true);
        }
    }
}
