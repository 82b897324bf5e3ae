//! Path guiding (issue 26) measured against the same binary without it: time to equal
//! error, side by side, on the staircase (its area light) and the living room under a
//! uniform sky (a sidecar written into a scratch folder).
//!
//! For each scene: a reference render without guiding at `REF_SPP`; then, alternating
//! guided and unguided, `SEEDS` renders at `SPP` each. The image's error is the mean over
//! pixels of the squared luminance error relative to the reference,
//! ((Y − Y_ref)² − var_ref) / (Y_ref² + (0.01 Ȳ_ref)²), the reference's own variance of
//! the mean (its variance channel) subtracted; the diffusors' is the mean of (SE/E)² over
//! them. Time is CPU time (all threads: training passes included), which other tenants of
//! the machine do not inflate. The estimators are unbiased, so error × time is constant
//! in the sample count and time to equal error is proportional to it: the printed
//! "ratio" is unguided/guided, > 1 where guiding reaches the error sooner.
//!
//! Run: `cargo bench --bench guiding`.

mod common;
use common::*;
use std::path::PathBuf;
use tonemeter::render::{render, NoProgress, RenderSettings};
use tonemeter::scene::{self, SceneDesc};

const SPP: u32 = 16;
const REF_SPP: u32 = 512;
const SEEDS: u64 = 4;
const DIFFUSOR_SPP: u32 = 1024;

fn main() {
    println!("guiding: {}", machine());
    let staircase = load("../shared/scenes/staircase/staircase.glb");
    measure("staircase", &staircase);
    let dir = std::env::temp_dir().join(format!("tonemeter-guiding-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let sidecar: PathBuf = dir.join("living-room.toml");
    std::fs::write(
        &sidecar,
        format!(
            "geometry = \"{}\"\n\n[sky]\nmodel = \"uniform\"\nluminance_cd_m2 = 1000.0\n",
            path("../shared/scenes/living-room/living-room.glb").display()
        ),
    )
    .expect("sidecar");
    let living = scene::load(&sidecar).unwrap_or_else(|e| panic!("{e}"));
    measure("living room (uniform sky)", &living);
    let _ = std::fs::remove_dir_all(&dir);
}

fn settings(seed: u64, spp: u32, guiding: bool) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 90,
        spp,
        seed,
        max_depth: 6,
        threads: 2,
        diffusor_spp: DIFFUSOR_SPP,
        guiding,
        ..RenderSettings::default()
    }
}

/// (image relative MSE, diffusors' mean (SE/E)², CPU s, guide bytes) of one render.
fn one(
    desc: &SceneDesc,
    s: &RenderSettings,
    reference: &(Vec<f32>, Vec<f32>),
) -> (f64, f64, f64, u64) {
    let t0 = cpu_s();
    let out = render(desc, &[], s, &NoProgress).expect("render");
    let cpu = cpu_s() - t0;
    let y = out.image.luminance();
    let (yr, vr) = reference;
    let mean_ref = yr.iter().map(|&v| f64::from(v)).sum::<f64>() / yr.len() as f64;
    let floor = (0.01 * mean_ref).powi(2);
    let mse = y
        .iter()
        .zip(yr)
        .zip(vr)
        .map(|((&a, &b), &v)| {
            ((f64::from(a) - f64::from(b)).powi(2) - f64::from(v)) / (f64::from(b).powi(2) + floor)
        })
        .sum::<f64>()
        / y.len() as f64;
    let rel = |r: &tonemeter::image::DiffusorReading| {
        if r.illuminance_lux > 0.0 {
            (r.std_error_lux / r.illuminance_lux).powi(2)
        } else {
            0.0
        }
    };
    let d = out.diffusors.iter().map(rel).sum::<f64>() / out.diffusors.len().max(1) as f64;
    let bytes = out.stats.guiding.as_ref().map_or(0, |g| g.bytes);
    (mse, d, cpu, bytes)
}

fn measure(name: &str, desc: &SceneDesc) {
    let t0 = cpu_s();
    let r =
        render(desc, &[], &settings(1_000_003, REF_SPP, false), &NoProgress).expect("reference");
    let reference = (
        r.image.luminance(),
        r.image.variance.clone().expect("variance"),
    );
    println!(
        "{name}: reference {REF_SPP} spp in {:.1} CPU s",
        cpu_s() - t0
    );
    let mut sums = [[0.0f64; 3]; 2];
    let mut bytes = 0;
    for seed in 0..SEEDS {
        for (k, guiding) in [false, true].into_iter().enumerate() {
            let (mse, d, cpu, b) = one(desc, &settings(seed, SPP, guiding), &reference);
            println!(
                "  seed {seed} guiding {}: image rel. MSE {mse:.5}, diffusors mean (SE/E)² {d:.3e}, {cpu:.2} CPU s",
                if guiding { "on " } else { "off" }
            );
            sums[k][0] += mse;
            sums[k][1] += d;
            sums[k][2] += cpu;
            bytes = bytes.max(b);
        }
    }
    let n = SEEDS as f64;
    let [off, on] = sums.map(|s| s.map(|v| v / n));
    println!(
        "{name}: {SPP} spp, 160×90, depth 6, {SEEDS} seeds; off: rel. MSE {:.5}, {:.2} CPU s; on: rel. MSE {:.5}, {:.2} CPU s (guide {:.2} MiB)",
        off[0],
        off[2],
        on[0],
        on[2],
        bytes as f64 / (1024.0 * 1024.0)
    );
    println!(
        "{name}: time to equal image error, off/on = {:.3}; diffusors (SE/E)²·time, off/on = {:.3}",
        (off[0] * off[2]) / (on[0] * on[2]),
        (off[1] * off[2]) / (on[1] * on[2]),
    );
}
