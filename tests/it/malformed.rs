//! The malformed-input corpus (`tests/malformed/`, made by `generate.py` plus crash inputs
//! from fuzzing): the CLI must refuse every file with a one-line message naming the file and
//! the problem, without a panic, without leaving a file behind, and without touching an
//! output an earlier run left in the output folder. Also: SIGINT during a render keeps the
//! earlier outputs byte-identical.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_tonemeter");

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed")
}

/// Every broken file → words its error message must contain (case-insensitive), besides its
/// file name. `.mtl` files are helpers of the `.obj` files and not run on their own.
const TABLE: &[(&str, &[&str])] = &[
    // glTF
    (
        "gltf-accessor-count-exceeds-view.gltf",
        &["accessor", "1000", "36 bytes"],
    ),
    ("gltf-bad-base64.gltf", &["buffers", "invalid byte"]),
    (
        "gltf-buffer-file-missing.gltf",
        &["missing.bin", "not found"],
    ),
    (
        "gltf-buffer-shorter-than-declared.gltf",
        &["too short", "4096"],
    ),
    ("gltf-float-indices.gltf", &["indices", "u8/u16/u32"]),
    (
        "gltf-index-out-of-range.gltf",
        &["index 7", "vertex count 3"],
    ),
    (
        "gltf-mesh-index-out-of-range.gltf",
        &["nodes[0].mesh", "out of bounds"],
    ),
    ("gltf-nan-position.gltf", &["position", "nan"]),
    ("gltf-node-cycle.gltf", &["cycle"]),
    ("gltf-not-json.gltf", &["invalid json", "line 1"]),
    (
        "gltf-texture-absurd-size.gltf",
        &["100000×100000", "--max-texture-pixels"],
    ),
    ("gltf-texture-is-directory.gltf", &["texture", "directory"]),
    (
        "gltf-texture-not-an-image.gltf",
        &["texture", "cannot decode"],
    ),
    (
        "gltf-texture-outside-folder.gltf",
        &["texture", "outside the scene folder"],
    ),
    ("gltf-texture-zero-size.gltf", &["texture", "dimensions"]),
    ("gltf-truncated.gltf", &["invalid json", "eof"]),
    (
        "gltf-unsupported-required-extension.gltf",
        &["KHR_draco_mesh_compression", "not support"],
    ),
    (
        "gltf-view-outside-buffer.gltf",
        &["bufferViews[1]", "past the end"],
    ),
    // GLB
    ("glb-chunk-length-huge.glb", &["truncated glb", "chunk"]),
    (
        "glb-length-exceeds-file.glb",
        &["truncated glb", "header says"],
    ),
    ("glb-missing-bin-chunk.glb", &["bin chunk", "missing"]),
    ("glb-truncated-chunk.glb", &["truncated glb"]),
    ("glb-truncated-header.glb", &["truncated glb", "12"]),
    ("glb-version-1.glb", &["version 1"]),
    ("glb-wrong-magic.glb", &["wrong magic"]),
    // OBJ / MTL
    ("obj-bad-number.obj", &["line 2", "malformed"]),
    (
        "obj-binary-garbage.obj",
        &["not an OBJ file", "binary data"],
    ),
    ("obj-broken-mtl.obj", &["obj-broken-mtl.mtl", "malformed"]),
    (
        "obj-fuzz-mtl-short-kd.obj", // fuzz crash input, as found
        &["line 3", "vertex"],
    ),
    (
        "obj-mtl-short-kd.obj",
        &["obj-mtl-short-kd.mtl", "malformed"],
    ),
    ("obj-index-out-of-range.obj", &["line 4", "does not exist"]),
    ("obj-mtl-missing.obj", &["nowhere.mtl", "not found"]),
    (
        "obj-mtl-outside-folder.obj",
        &["mtl", "outside the scene folder"],
    ),
    ("obj-nan-position.obj", &["line 1", "nan"]),
    (
        "obj-negative-index-out-of-range.obj",
        &["'-9'", "does not exist"],
    ),
    ("obj-no-faces.obj", &["nothing to render"]),
    ("obj-texture-is-directory.obj", &["map_kd", "directory"]),
    (
        "obj-texture-outside-folder.obj",
        &["map_kd", "outside the scene folder"],
    ),
    ("obj-zero-index.obj", &["'0'", "does not exist"]),
    // TOML sidecars
    (
        "toml-absurd-resolution.toml",
        &["200000x200000", "--max-pixels"],
    ),
    ("toml-absurd-spp.toml", &["samples", "--max-samples"]),
    ("toml-camera-degenerate.toml", &["line 2", "camera"]),
    ("toml-diffusor-zero-normal.toml", &["line 6", "normal"]),
    ("toml-geometry-missing.toml", &["nothere.obj", "not found"]),
    ("toml-includes-itself.toml", &["line 1", "itself"]),
    ("toml-includes-sidecar.toml", &["line 1", "other sidecars"]),
    ("toml-negative-units.toml", &["line 2", "metres_per_unit"]),
    ("toml-no-geometry.toml", &["missing field", "geometry"]),
    ("toml-syntax-error.toml", &["line 2", "unclosed table"]),
    (
        "toml-unknown-key.toml",
        &["line 2", "unknown field `brightness`"],
    ),
    ("toml-wrong-type.toml", &["line 3", "expected u32"]),
    ("toml-zero-resolution.toml", &["line 6", "must be positive"]),
    // EXR (tonemap and compare)
    ("exr-bad-offsets.exr", &["malformed exr"]),
    ("exr-empty.exr", &["malformed exr"]),
    ("exr-huge-declared-size.exr", &["100000×100000", "limit"]),
    ("exr-missing-blue.exr", &["channels", "G, R"]),
    ("exr-missing-channels.exr", &["channels", "A, Z"]),
    ("exr-negative-size.exr", &["malformed exr"]),
    ("exr-truncated-header.exr", &["malformed exr"]),
    ("exr-truncated-pixels.exr", &["malformed exr"]),
    ("exr-unknown-pixel-type.exr", &["malformed exr"]),
    ("exr-wrong-magic.exr", &["malformed exr"]),
    // diffusor JSON (tonemap --diffusors)
    (
        "json-deeply-nested.json",
        &["not valid diffusor json", "recursion"],
    ),
    ("json-empty-file.json", &["not valid diffusor json", "eof"]),
    ("json-empty-list.json", &["list is empty"]),
    (
        "json-missing-illuminance.json",
        &["diffusor 0", "illuminance_lux"],
    ),
    ("json-negative-lux.json", &["diffusor 1", "≥ 0 lux"]),
    ("json-no-diffusors-key.json", &["\"diffusors\""]),
    (
        "json-number-out-of-range.json",
        &["not valid diffusor json", "out of range"],
    ),
    ("json-string-entry.json", &["diffusor 0", "numbers (lux)"]),
    (
        "json-syntax-error.json",
        &["not valid diffusor json", "eof"],
    ),
];

/// Outputs an earlier run left: (file name, bytes). They must survive every failing run.
fn precreate(out: &Path, names: &[String]) -> Vec<(PathBuf, Vec<u8>)> {
    fs::create_dir_all(out).unwrap();
    names
        .iter()
        .map(|n| {
            let p = out.join(n);
            let bytes = format!("earlier output {n}\n").into_bytes();
            fs::write(&p, &bytes).unwrap();
            (p, bytes)
        })
        .collect()
}

/// Run one failing command and check everything the corpus promises. Returns problems.
fn check_run(
    file: &str,
    words: &[&str],
    args: &[String],
    out: &Path,
    keep: &[String],
) -> Vec<String> {
    let before = precreate(out, keep);
    let r = Command::new(BIN)
        .args(args)
        .current_dir(corpus())
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    let mut bad = Vec::new();
    let what = format!("{file} ({})", args[0]);
    if r.status.success() {
        bad.push(format!("{what}: exit code 0"));
    }
    if stderr.contains("panicked") {
        bad.push(format!("{what}: panic: {stderr}"));
    }
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("tonemeter: warning:"))
        .collect();
    if errors.len() != 1 {
        bad.push(format!(
            "{what}: expected one error line, got {}: {stderr:?}",
            errors.len()
        ));
    } else {
        let lower = errors[0].to_lowercase();
        for w in std::iter::once(&file).chain(words) {
            if !lower.contains(&w.to_lowercase()) {
                bad.push(format!("{what}: message lacks '{w}': {}", errors[0]));
            }
        }
    }
    for (p, bytes) in &before {
        if fs::read(p).ok().as_deref() != Some(bytes.as_slice()) {
            bad.push(format!(
                "{what}: earlier output {} was changed",
                p.display()
            ));
        }
    }
    let left: BTreeSet<String> = fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let expected: BTreeSet<String> = keep.iter().cloned().collect();
    if left != expected {
        bad.push(format!(
            "{what}: output folder holds {left:?}, expected only {expected:?}"
        ));
    }
    bad
}

#[test]
fn every_malformed_file_is_refused_cleanly() {
    let dir = corpus();
    // The table must list every file of the corpus, and the corpus must be big enough.
    let on_disk: BTreeSet<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".mtl") && !n.ends_with(".py") && !n.ends_with(".md"))
        .collect();
    let listed: BTreeSet<String> = TABLE.iter().map(|(f, _)| f.to_string()).collect();
    assert_eq!(on_disk, listed, "tests/malformed/ and the TABLE disagree");
    assert!(TABLE.len() >= 40, "only {} malformed files", TABLE.len());

    let root = std::env::temp_dir().join(format!("tonemeter-malformed-{}", std::process::id()));
    let _ = fs::remove_dir_all(&root);
    let mut bad = Vec::new();
    let mut runs = 0;
    for (file, words) in TABLE {
        let stem = Path::new(file)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let ext = Path::new(file)
            .extension()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let out = root.join(&stem);
        let o = out.display().to_string();
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let mut cases: Vec<(Vec<String>, Vec<String>)> = Vec::new();
        match ext.as_str() {
            "gltf" | "glb" | "obj" | "toml" => cases.push((
                s(&[
                    "render",
                    file,
                    "--out",
                    &o,
                    "--threads",
                    "1",
                    "--diffusor-spp",
                    "16",
                ]),
                vec![
                    format!("{stem}.exr"),
                    format!("{stem}.png"),
                    format!("{stem}.json"),
                ],
            )),
            "exr" => {
                let png = format!("{o}/{stem}.png");
                cases.push((
                    s(&["tonemap", file, "-o", &png]),
                    vec![format!("{stem}.png")],
                ));
                let json = format!("{o}/{stem}.json");
                cases.push((
                    s(&["compare", file, "good/ok.exr", "--json", &json]),
                    vec![format!("{stem}.json")],
                ));
                cases.push((
                    s(&["compare", "good/ok.exr", file, "--json", &json]),
                    vec![format!("{stem}.json")],
                ));
            }
            "json" => {
                let png = format!("{o}/{stem}.png");
                cases.push((
                    s(&["tonemap", "good/ok.exr", "--diffusors", file, "-o", &png]),
                    vec![format!("{stem}.png")],
                ));
            }
            e => panic!("no command for .{e} ({file})"),
        }
        for (i, (args, keep)) in cases.into_iter().enumerate() {
            runs += 1;
            let out_i = out.join(i.to_string());
            let args: Vec<String> = args
                .iter()
                .map(|a| a.replace(&o, &out_i.display().to_string()))
                .collect();
            bad.extend(check_run(file, words, &args, &out_i, &keep));
        }
    }
    let _ = fs::remove_dir_all(&root);
    assert!(
        bad.is_empty(),
        "{} problems in {runs} runs:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

/// The good pieces the corpus leans on really are good: otherwise a broken file could fail
/// for the wrong reason (e.g. every JSON case failing because ok.exr is unreadable).
#[test]
fn good_pieces_work() {
    let root =
        std::env::temp_dir().join(format!("tonemeter-malformed-good-{}", std::process::id()));
    fs::create_dir_all(&root).unwrap();
    let png = root.join("ok.png");
    let json = root.join("d.json");
    fs::write(&json, "[300.0, 500.0]").unwrap();
    let r = Command::new(BIN)
        .args(["tonemap", "good/ok.exr", "--diffusors"])
        .arg(&json)
        .arg("-o")
        .arg(&png)
        .current_dir(corpus())
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(png.is_file());
    let r = Command::new(BIN)
        .args(["compare", "good/ok.exr", "good/ok.exr"])
        .current_dir(corpus())
        .output()
        .unwrap();
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let r = Command::new(BIN)
        .args([
            "render",
            "good/tri.obj",
            "--spp",
            "1",
            "--resolution",
            "8x8",
            "--diffusor-spp",
            "16",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&root)
        .current_dir(corpus())
        .output()
        .unwrap();
    // tri.obj has no camera: the only acceptable failure is the missing camera, not the file.
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success() || err.contains("camera"), "{err}");
    let _ = fs::remove_dir_all(&root);
}

/// SIGINT during a render: exit 130, a message saying what did not finish, and the outputs of
/// an earlier run byte-identical, with no temporary file left.
#[test]
fn sigint_keeps_earlier_outputs() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.gltf");
    let out = std::env::temp_dir().join(format!("tonemeter-sigint-{}", std::process::id()));
    let _ = fs::remove_dir_all(&out);
    let keep: Vec<String> = ["exr", "png", "json"]
        .iter()
        .map(|e| format!("default.{e}"))
        .collect();
    let before = precreate(&out, &keep);
    let child = Command::new(BIN)
        .arg("render")
        .arg(&scene)
        .args([
            "--spp",
            "1024",
            "--resolution",
            "512x384",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let r = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted") && stderr.contains("did not finish"),
        "{stderr}"
    );
    assert!(
        stderr.contains("default.gltf") && stderr.contains("samples done"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    for (p, bytes) in &before {
        assert_eq!(&fs::read(p).unwrap(), bytes, "{} changed", p.display());
    }
    let left: BTreeSet<String> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, keep.iter().cloned().collect::<BTreeSet<_>>());
    let _ = fs::remove_dir_all(&out);
}

/// Each user limit refuses one unit over it with a message naming the flag, and a render
/// exactly at every limit goes through (so the limits are raisable, not hard-wired).
#[test]
fn limits_name_their_flag_and_can_be_raised() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.gltf");
    let out = std::env::temp_dir().join(format!("tonemeter-limits-{}", std::process::id()));
    let run = |extra: &[&str]| {
        Command::new(BIN)
            .arg("render")
            .arg(&scene)
            .args([
                "--resolution",
                "64x48",
                "--spp",
                "4",
                "--diffusor-spp",
                "16",
                "--threads",
                "1",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    for (extra, flag) in [
        (&["--max-pixels", "3071"][..], "--max-pixels"),
        (&["--max-samples", "12287"][..], "--max-samples"),
        (&["--max-triangles", "1"][..], "--max-triangles"),
    ] {
        let r = run(extra);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{extra:?}: {err}");
        assert!(
            err.contains(flag) && err.contains("default.gltf") && err.contains("limit"),
            "{err}"
        );
        assert!(!out.exists(), "{extra:?} wrote output");
    }
    let r = run(&["--max-pixels", "3072", "--max-samples", "12288"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.join("default.exr").is_file());
    let _ = fs::remove_dir_all(&out);
}
