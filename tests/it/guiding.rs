//! Path guiding (`RenderSettings::guiding`, `render --guiding on`) keeps the renderer
//! unbiased and deterministic: guided renders of closed-form scenes give the closed form,
//! guided diffusor readings agree with unguided ones within their combined standard
//! errors and their spread over seeds matches the reported standard error, the same
//! scene, seed and samples give the same bits on 1 and 2 threads, and the CLI switch
//! reports the guide's size. Every test first checks that the guide guided somewhere, so
//! that a guide that never engages cannot pass them.

use crate::common;
use common::*;
use tonemeter::render::{render, NoProgress, RenderOutput, RenderSettings};
use tonemeter::scene::SceneDesc;

fn guided(desc: &SceneDesc, s: &RenderSettings) -> RenderOutput {
    let out = render(
        desc,
        &[],
        &RenderSettings {
            guiding: true,
            ..s.clone()
        },
        &NoProgress,
    )
    .unwrap();
    let g = out.stats.guiding.as_ref().expect("guiding stats");
    assert!(g.guiding_cells > 0, "no cell guides: {g:?}");
    out
}

/// The closed emissive box (every radiance inside le/(1 − ρ)): pixels read it (within
/// 1 %), and a diffusor near the centre reads π·le/(1 − ρ) (within 2 %: its paths are long). Both pdfs of a guided bounce enter its
/// weight, so a wrong mixed pdf would bias this even though the radiance is uniform.
#[test]
fn guided_closed_box_gives_the_closed_form() {
    let (rho, le) = (0.5, 10.0);
    let mut g = closed_emissive_box(rho, le);
    g.diffusor("centre", [0.1, -0.2, 0.05], [0.3, 1.0, 0.2]);
    let desc = g.load_clean("guided-box");
    let s = RenderSettings {
        spp: 64,
        width: 32,
        height: 32,
        max_depth: 1000,
        threads: 2,
        diffusor_spp: 16384,
        ..RenderSettings::default()
    };
    let out = guided(&desc, &s);
    let (m, se) = image_mean(&out.image);
    let l = le / (1.0 - rho);
    assert_close("guided closed box, pixels", m, se, l, 0.01);
    let d = &out.diffusors[0];
    assert_close(
        "guided closed box, diffusor",
        d.illuminance_lux,
        d.std_error_lux,
        std::f64::consts::PI * l,
        0.02,
    );
}

/// A Lambertian plane under a uniform sky reads ρ·L: the sky is found both by light
/// samples and by (guided) bounces, so this checks the mixed pdf in MIS on both sides.
#[test]
fn guided_plane_under_uniform_sky() {
    let (rho, ls) = (0.7, 1000.0);
    let mut g = Gltf::default();
    let floor = g.material(&Pbr::lambert("floor", rho));
    g.floor_plane(5.0, floor);
    g.sky(ls);
    g.camera("down", &View::look_at([0.0, 1.0, 0.0], [0.0; 3], 10.0));
    let desc = g.load_clean("guided-sky");
    let s = RenderSettings {
        spp: 256,
        width: 16,
        height: 16,
        max_depth: 4,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = guided(&desc, &s);
    let (m, se) = image_mean(&out.image);
    assert_close("guided plane under sky", m, se, rho * ls, 0.01);
}

/// The regression room (a ceiling light, its diffusors lit directly and by bounces):
/// guided and unguided readings agree within 3 combined standard errors, and over 10
/// seeds the guided readings scatter as their reported standard error says.
#[test]
fn guided_diffusor_readings_agree_and_their_errors_are_honest() {
    let (g, sidecar) = tonemeter::scene_builder::room();
    let desc = g.load_with_sidecar("guided-room", &sidecar).unwrap();
    let s = RenderSettings {
        spp: 4,
        width: 32,
        height: 24,
        max_depth: 8,
        threads: 2,
        diffusor_spp: 8192,
        ..RenderSettings::default()
    };
    let plain = render(&desc, &[], &s, &NoProgress).unwrap();
    let on = guided(&desc, &s);
    for (a, b) in plain.diffusors.iter().zip(&on.diffusors) {
        let combined = (a.std_error_lux.powi(2) + b.std_error_lux.powi(2)).sqrt();
        assert!(
            (a.illuminance_lux - b.illuminance_lux).abs() <= 3.0 * combined,
            "{}: unguided {} ± {}, guided {} ± {} lux",
            a.name,
            a.illuminance_lux,
            a.std_error_lux,
            b.illuminance_lux,
            b.std_error_lux
        );
    }
    let seeds = 10;
    let few = RenderSettings {
        diffusor_spp: 512,
        width: 16,
        height: 12,
        ..s
    };
    let runs: Vec<RenderOutput> = (0..seeds)
        .map(|seed| {
            guided(
                &desc,
                &RenderSettings {
                    seed,
                    ..few.clone()
                },
            )
        })
        .collect();
    for k in 0..runs[0].diffusors.len() {
        let e: Vec<f64> = runs
            .iter()
            .map(|r| r.diffusors[k].illuminance_lux)
            .collect();
        let mean = e.iter().sum::<f64>() / seeds as f64;
        let spread =
            (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64).sqrt();
        let reported = (runs
            .iter()
            .map(|r| r.diffusors[k].std_error_lux.powi(2))
            .sum::<f64>()
            / seeds as f64)
            .sqrt();
        // The sample standard deviation of 10 values is within ±45 % of the truth at
        // about 3 of its own standard errors (√(1/18) ≈ 0.24 relative).
        let ratio = spread / reported;
        assert!(
            (0.45..=1.75).contains(&ratio),
            "{}: spread over seeds {spread} lux, reported SE {reported} lux (ratio {ratio})",
            runs[0].diffusors[k].name
        );
    }
}

/// Guided renders are the same bits on 1 and 2 threads, training passes included.
#[test]
fn guided_renders_are_deterministic_across_threads() {
    let (g, sidecar) = tonemeter::scene_builder::room();
    let desc = g.load_with_sidecar("guided-threads", &sidecar).unwrap();
    let base = RenderSettings {
        spp: 8,
        width: 40,
        height: 30,
        max_depth: 8,
        diffusor_spp: 2048,
        guiding: true,
        ..RenderSettings::default()
    };
    let (one, two) = render_one_and_two_threads(&desc, &base);
    assert!(one.stats.guiding.as_ref().unwrap().guiding_cells > 0);
    let bits = |o: &RenderOutput| {
        o.image
            .rgb
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.image.variance, two.image.variance);
    for (a, b) in one.diffusors.iter().zip(&two.diffusors) {
        assert_eq!(a.illuminance_lux.to_bits(), b.illuminance_lux.to_bits());
        assert_eq!(a.std_error_lux.to_bits(), b.std_error_lux.to_bits());
    }
    // And guiding changed the render (it is not the unguided one).
    let plain = render(
        &desc,
        &[],
        &RenderSettings {
            guiding: false,
            threads: 2,
            ..base
        },
        &NoProgress,
    )
    .unwrap();
    assert_ne!(bits(&plain), bits(&two));
}

/// `render --guiding on` prints the guide's size and puts it in the report, within the
/// documented cap; `--guiding off` has neither; a bad value is a usage error.
#[test]
fn cli_guiding_switch() {
    let (g, sidecar) = tonemeter::scene_builder::room();
    let dir = scratch_dir("guided-cli");
    let gltf = g.write(&dir, "room.gltf").unwrap();
    std::fs::write(dir.join("room.toml"), sidecar.toml("room.gltf").unwrap()).unwrap();
    let run = |flag: &str, out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tonemeter"))
            .args([
                "render",
                gltf.to_str().unwrap(),
                "--spp",
                "2",
                "--resolution",
                "32x24",
            ])
            .args(["--diffusor-spp", "256", "--guiding", flag, "--out"])
            .arg(dir.join(out))
            .output()
            .unwrap()
    };
    let on = run("on", "on");
    assert!(
        on.status.success(),
        "{}",
        String::from_utf8_lossy(&on.stderr)
    );
    let stdout = String::from_utf8_lossy(&on.stdout);
    assert!(
        stdout.contains("guiding: ") && stdout.contains(" MiB"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("on/room.json")).unwrap()).unwrap();
    let bytes = report["guiding"]["bytes"].as_u64().expect("guiding.bytes");
    assert!(
        bytes > 0 && bytes <= (4096 * (64 * 8 + 1)) as u64,
        "{bytes}"
    );
    let off = run("off", "off");
    assert!(off.status.success());
    assert!(!String::from_utf8_lossy(&off.stdout).contains("guiding: "));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("off/room.json")).unwrap()).unwrap();
    assert!(report.get("guiding").is_none());
    let bad = run("maybe", "bad");
    assert_eq!(bad.status.code(), Some(2));
}
