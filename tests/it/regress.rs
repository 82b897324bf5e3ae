//! CI regression renders: every case of scenes/regress.toml must pass against its committed
//! reference (what `tonemeter regress` does). Failure artefacts go to
//! `$CARGO_TARGET_TMPDIR/regress-out`. Re-render references with `tonemeter regress --update`.

use std::path::Path;
use std::time::Instant;

use tonemeter::regress::{self, Config, RegressOptions};

#[test]
fn every_regress_case_passes() {
    let t0 = Instant::now();
    let cfg = Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/regress.toml"))
        .expect("scenes/regress.toml");
    assert!(!cfg.cases.is_empty(), "scenes/regress.toml lists no case");
    let opts = RegressOptions {
        out_dir: Path::new(env!("CARGO_TARGET_TMPDIR")).join("regress-out"),
        ..RegressOptions::default()
    };
    let mut failures = Vec::new();
    for case in &cfg.cases {
        match regress::check_case(&cfg, case, &opts) {
            Ok(r) => {
                let c = &r.comparison;
                println!(
                    "{}: {} — mean Y ratio {:.4} (ratio), relative MSE {:.2e} (ratio), failing pixels {:.3} %, image z {:.2} (σ), worst diffusor |z| {:.2} (σ), {:.2} s",
                    r.name,
                    if r.passed() { "pass" } else { "FAIL" },
                    c.image.mean_luminance_ratio,
                    c.image.relative_mse,
                    100.0 * c.image.fail_fraction,
                    c.image.image_z,
                    c.diffusors.worst_abs_z.unwrap_or(0.0),
                    r.seconds
                );
                if !r.passed() {
                    failures.push(format!(
                        "{}: failed (artefacts in {})",
                        r.name,
                        opts.out_dir.display()
                    ));
                }
            }
            Err(e) => failures.push(format!("{}: error: {e}", case.name)),
        }
    }
    println!(
        "regress: {} cases in {:.2} s",
        cfg.cases.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
