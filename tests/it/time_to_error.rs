//! `tonemeter chart --time-to-error`: two render settings over an spp ladder and seeds, each
//! against its own reference, written as PNG, SVG and CSV; and its bad command lines.

use crate::common::scratch_dir;
use std::path::Path;
use std::process::{Command, Output};

fn tm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .args(args)
        .output()
        .expect("run tonemeter")
}

fn user_scene(dir: &Path) -> String {
    let scene = dir.join("room.gltf");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf"),
        &scene,
    )
    .unwrap();
    scene.to_str().unwrap().into()
}

/// The error of a Monte Carlo render falls as 1/spp: over a 16× ladder each setting's
/// relative MSE must fall at every rung's step from 1 spp and at least 3× overall (16× in
/// expectation; the per-pixel relative error of 2 seeds on 1200 pixels is heavy-tailed),
/// while its render time grows; both settings' rows are in the CSV.
#[test]
fn chart_time_to_error_writes_the_curves_and_the_error_falls_with_time() {
    let dir = scratch_dir("tte-chart");
    let scene = user_scene(&dir);
    let out = dir.join("out");
    let args = [
        "chart",
        &scene,
        "--time-to-error",
        "--variant",
        "shallow=--max-depth 3",
        "--variant",
        "deep=--max-depth 8",
        "--spp",
        "1,4,16",
        "--reference-spp",
        "128",
        "--resolution",
        "40x30",
        "--seeds",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let r = tm(&args);
    let so = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{so}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let png = image::open(out.join("room.time-to-error.png")).expect("a PNG");
    assert_eq!((png.width(), png.height()), (1000, 700));
    assert!(out.join("room.time-to-error.svg").is_file());
    let csv = std::fs::read_to_string(out.join("room.time-to-error.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c_set, c_spp, c_t, c_e) = (
        col("setting"),
        col("spp"),
        col("render_time_s"),
        col("rel_mse_per_pixel"),
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| {
            // The flags column is quoted and has no commas here.
            l.split(',').map(String::from).collect()
        })
        .collect();
    assert_eq!(rows.len(), 6, "{csv}");
    for label in ["shallow", "deep"] {
        let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[c_set] == label).collect();
        let spp: Vec<u32> = mine.iter().map(|r| r[c_spp].parse().unwrap()).collect();
        assert_eq!(spp, [1, 4, 16], "{csv}");
        let t: Vec<f64> = mine.iter().map(|r| r[c_t].parse().unwrap()).collect();
        let e: Vec<f64> = mine.iter().map(|r| r[c_e].parse().unwrap()).collect();
        assert!(e.iter().all(|v| v.is_finite() && *v > 0.0), "{csv}");
        assert!(
            e[2] < e[0] / 3.0 && e[1] < e[0],
            "{label}: error does not fall: {csv}"
        );
        assert!(t[2] > t[0], "{label}: 16 spp not slower than 1: {csv}");
    }
    assert!(so.contains("time to the common target"), "{so}");
    assert!(so.contains("wrote"), "{so}");
    // The references are cached: a second run renders only the ladder.
    let refs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains(".tte-reference-")
        })
        .count();
    assert_eq!(refs, 2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn chart_time_to_error_refuses_bad_variants_as_usage_errors() {
    let dir = scratch_dir("tte-usage");
    let scene = user_scene(&dir);
    let out = dir.join("never");
    let o = out.to_str().unwrap();
    // Each case: the --time-to-error flags after `chart SCENE --out DIR`.
    let bad: Vec<(&str, Vec<&str>)> = vec![
        (
            "one setting is nothing to compare",
            vec!["--time-to-error", "--variant", "a=--max-depth 2"],
        ),
        (
            "no label",
            vec!["--time-to-error", "--variant", "deep", "--variant", "b="],
        ),
        (
            "a flag the chart sets itself",
            vec![
                "--time-to-error",
                "--variant",
                "a=--spp 3",
                "--variant",
                "b=",
            ],
        ),
        (
            "a flag render does not know",
            vec![
                "--time-to-error",
                "--variant",
                "a=--no-such",
                "--variant",
                "b=",
                "--spp",
                "1",
                "--reference-spp",
                "4",
                "--resolution",
                "8x6",
            ],
        ),
        ("--variant without --time-to-error", vec!["--variant", "a="]),
    ];
    for (why, flags) in bad {
        let mut args = vec!["chart", &scene, "--out", o];
        args.extend(flags);
        let r = tm(&args);
        let se = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{why}: {args:?}: {se}");
        assert!(!se.contains("panicked"), "{se}");
    }
    assert!(
        !out.join("room.time-to-error.png").exists(),
        "a bad command line wrote a chart"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
