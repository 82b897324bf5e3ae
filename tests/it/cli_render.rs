//! `tonemeter render` end to end: the outputs and the report's stable keys, determinism of
//! the written EXR across thread counts, and clear errors for bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_tonemeter")
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tonemeter-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scene(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn render(args: &[&str]) -> std::process::Output {
    Command::new(bin())
        .arg("render")
        .args(args)
        .output()
        .expect("run tonemeter")
}

/// `render FILE` at 2 spp and 32×24 px into `dest`, plus `extra` options.
fn render_small(file: &Path, dest: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        file.to_str().unwrap(),
        "--spp",
        "2",
        "--resolution",
        "32x24",
    ];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", dest.to_str().unwrap()]);
    render(&args)
}

#[test]
fn default_scene_outputs_and_report_keys() {
    let out = out_dir("default");
    let r = render(&[
        scene("scenes/default.gltf").to_str().unwrap(),
        "--spp",
        "4",
        "--resolution",
        "64x48",
        "--diffusor-spp",
        "256",
        "--tonemap",
        "mean-value,incident,ward94",
        "--diffusor",
        "extra@0,0.5,-2/0,1,0",
        "--diffusors",
        "auto=2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    for f in [
        "default.exr",
        "default.json",
        "default.png",
        "default.diffusors.png",
        "default.incident.png",
        "default.ward94.png",
        "default.sheet.png",
        "default.histogram.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    assert!(
        stdout.contains("M rays/s") && stdout.contains("lux"),
        "units in the summary: {stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("default.json")).unwrap()).unwrap();
    assert_eq!(j["spp"], 4);
    assert_eq!(j["resolution"], serde_json::json!([64, 48]));
    for k in ["load", "build", "render", "total"] {
        assert!(j["timing_s"][k].as_f64().is_some(), "timing_s.{k}");
    }
    assert!(j["rays"]["total"].as_u64().unwrap() > 0 && j["rays"]["per_s"].as_f64().unwrap() > 0.0);
    for k in ["min_nonzero", "max", "mean", "log_mean", "median"] {
        assert!(
            j["image"]["luminance_cd_m2"][k].as_f64().unwrap() > 0.0,
            "image.luminance_cd_m2.{k}"
        );
    }
    let ds = j["diffusors"].as_array().unwrap();
    // 5 from the glTF, 1 from the command line, up to 4 automatic (2×2 grid minus misses).
    assert!(ds.len() >= 7, "{} diffusors", ds.len());
    assert!(ds
        .iter()
        .any(|d| d["source"] == "cli" && d["name"] == "extra"));
    assert!(ds.iter().any(|d| d["source"] == "auto"));
    assert!(ds
        .iter()
        .all(|d| d["std_error_lux"].as_f64().unwrap() > 0.0));
    assert!(j["median_illuminance_lux"].as_f64().unwrap() > 0.0);
    assert!(
        j["tonemap"]["incident"]["derived"].is_array(),
        "tonemap section: {}",
        j["tonemap"]
    );
    // The EXR carries the readings and the units.
    let img = tonemeter::image::exr::read(&out.join("default.exr")).unwrap();
    assert_eq!(img.meta.units, tonemeter::image::Units::AbsoluteCdM2);
    assert_eq!(img.meta.diffusors.len(), ds.len());
    assert!(img.variance.is_some() && img.emitter_fraction.is_some());
}

#[test]
fn written_exr_is_identical_for_one_and_two_threads() {
    let (a, b) = (out_dir("t1"), out_dir("t2"));
    for (dir, t) in [(&a, "1"), (&b, "2")] {
        let r = render(&[
            scene("scenes/default.gltf").to_str().unwrap(),
            "--spp",
            "2",
            "--resolution",
            "40x30",
            "--diffusor-spp",
            "256",
            "--threads",
            t,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let ea = std::fs::read(a.join("default.exr")).unwrap();
    let eb = std::fs::read(b.join("default.exr")).unwrap();
    assert!(ea == eb, "EXR bytes differ between 1 and 2 threads");
}

#[test]
fn bad_input_gets_a_clear_error_and_no_output() {
    let out = out_dir("bad");
    // Missing file.
    let r = render(&["does-not-exist.gltf", "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("does-not-exist.gltf"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    // A scene with no lights and no sky.
    let dark = out.join("dark.gltf");
    std::fs::write(&dark, DARK_GLTF).unwrap();
    let r = render(&[dark.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("dark.gltf") && err.contains("no lights"),
        "{err}"
    );
    assert!(!out.join("dark.exr").exists() && !out.join("dark.json").exists());
    // Bad flag values.
    let r = render(&[
        scene("scenes/default.gltf").to_str().unwrap(),
        "--resolution",
        "0x10",
    ]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("resolution"));
    let r = render(&[
        scene("scenes/default.gltf").to_str().unwrap(),
        "--diffusor",
        "d@1,2/0,0,0",
    ]);
    assert!(!r.status.success());
    let r = render(&[
        scene("scenes/default.gltf").to_str().unwrap(),
        "--camera",
        "nope",
        "--out",
        out.to_str().unwrap(),
        "--spp",
        "1",
        "--resolution",
        "8x8",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("no camera named 'nope'"),
        "{err}"
    );
    let r = render(&[
        scene("scenes/default.gltf").to_str().unwrap(),
        "--tonemap",
        "nope",
        "--out",
        out.to_str().unwrap(),
        "--spp",
        "1",
        "--resolution",
        "8x8",
    ]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("nope"));
}

#[test]
fn cornell_box_sidecar_renders() {
    let out = out_dir("cornell");
    let r = render(&[
        scene("scenes/cornell_box.toml").to_str().unwrap(),
        "--spp",
        "4",
        "--resolution",
        "32x32",
        "--diffusor-spp",
        "256",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("cornell_box.json")).unwrap()).unwrap();
    assert_eq!(j["diffusors"].as_array().unwrap().len(), 3);
    assert!(j["image"]["luminance_cd_m2"]["mean"].as_f64().unwrap() > 0.0);
}

/// One triangle, no emission, no lights.
const DARK_GLTF: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
"bufferViews":[{"buffer":0,"byteLength":36}],
"buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}]}"#;

/// A scene without diffusors asked for the incident-light operator (as a Blender export
/// without Custom Properties comes out): the render finishes, the operator is skipped with
/// a warning that is also in the report, the report lists no diffusors, and no empty
/// contact sheet is attempted.
#[test]
fn incident_without_diffusors_warns_and_still_writes_the_report() {
    let out = out_dir("no-diffusors");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene("scenes/default.gltf")).unwrap())
            .unwrap();
    for node in doc["nodes"].as_array_mut().unwrap() {
        if let Some(extras) = node.get_mut("extras").and_then(|e| e.as_object_mut()) {
            extras.remove("diffusor");
        }
    }
    let file = out.join("nodiff.gltf");
    std::fs::write(&file, doc.to_string()).unwrap();
    let dest = out.join("render");
    let r = render_small(&file, &dest, &["--tonemap", "incident"]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "stderr: {stderr}");
    assert!(
        stderr.contains("tone mapping with incident skipped: incident needs diffusor illuminances"),
        "stderr: {stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dest.join("nodiff.json")).unwrap()).unwrap();
    assert_eq!(report["diffusors"], serde_json::json!([]));
    let warnings: Vec<&str> = report["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("tone mapping with incident skipped")),
        "{warnings:?}"
    );
    assert_eq!(
        report["warning_count"].as_u64(),
        Some(warnings.len() as u64)
    );
    assert!(dest.join("nodiff.exr").is_file() && dest.join("nodiff.png").is_file());
    assert!(!dest.join("nodiff.incident.png").exists());
    assert!(!dest.join("nodiff.sheet.png").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// A render whose image is black (the camera looks at the empty sky above a lit floor):
/// the warning says no PNG was written, it is in the report, and no "wrote" line names a
/// PNG that is not there.
#[test]
fn black_image_names_no_png_it_did_not_write() {
    use tonemeter::scene_builder::{Gltf, Pbr, View};
    let out = out_dir("black");
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(1.0, grey);
    g.point_light("bulb", [0.0, 1.0, 0.0], 10.0);
    g.camera(
        "up",
        &View::look_at([0.0, 2.0, 0.0], [0.0, 10.0, 1.0], 40.0),
    );
    let file = g.write(&out, "black.gltf").unwrap();
    let dest = out.join("render");
    let r = render_small(&file, &dest, &["--threads", "1"]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert!(r.status.success(), "stderr: {stderr}");
    assert!(
        stderr.contains("the image is black; no PNG previews were written"),
        "{stderr}"
    );
    assert!(!stdout.contains(".png"), "stdout names a PNG: {stdout}");
    assert!(stdout.contains(", 1 thread, "), "counts in words: {stdout}");
    assert!(!dest.join("black.png").exists());
    assert!(dest.join("black.exr").is_file());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dest.join("black.json")).unwrap()).unwrap();
    assert!(
        report["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().is_some_and(|w| w.contains("the image is black"))),
        "{}",
        report["warnings"]
    );
    let _ = std::fs::remove_dir_all(&out);
}
