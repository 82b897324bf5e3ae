//! The mistakes a new user makes with a Blender export or a wrong file, fed through
//! `tonemeter render` as files in a temporary folder: no camera (the automatic camera must
//! see the lit surfaces, and say that the file has none), no lights (say why), an image
//! renamed `.obj` or `.gltf` (say what it is), and diffusors that face into a surface, read
//! exactly nothing or lie outside the scene (warn, naming them, on stderr and in the
//! report). Each test checks the message, the exit code and the files left on disk.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use serde_json::Value;

use crate::common::{quad_facing, scratch_dir, Gltf, Pbr, View};

/// What Blender's glTF exporter writes as `asset.generator`.
const BLENDER: &str = "Khronos glTF Blender I/O v4.2.70";

/// Write `g` as `dir/NAME.gltf` with Blender's `asset.generator`.
fn write_as_blender(g: &Gltf, dir: &Path, name: &str) -> PathBuf {
    let mut doc = g.json();
    doc["asset"]["generator"] = Value::from(BLENDER);
    let p = dir.join(format!("{name}.gltf"));
    std::fs::write(&p, doc.to_string()).unwrap();
    p
}

/// `tonemeter render FILE --spp 4 --resolution 48x36 --out DIR` plus `extra`.
fn render(file: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(file)
        .args([
            "--spp",
            "4",
            "--resolution",
            "48x36",
            "--diffusor-spp",
            "512",
        ])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run tonemeter")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The files in `dir`, sorted.
fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A render that must fail while the work is done (a bad scene file): exit code 1, one
/// line on stderr, no panic, nothing written.
fn assert_refused(o: &Output, out: &Path) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        files_in(out).is_empty(),
        "nothing written: {:?}",
        files_in(out)
    );
    err
}

/// The report of a successful render of `stem` into `out`.
fn report(out: &Path, stem: &str) -> Value {
    serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.json"))).unwrap()).unwrap()
}

fn report_warnings(r: &Value) -> Vec<String> {
    r["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_owned())
        .collect()
}

/// The fraction of pixels of `out/stem.exr` whose luminance is above zero.
fn lit_fraction(out: &Path, stem: &str) -> f64 {
    let img = tonemeter::image::exr::read(&out.join(format!("{stem}.exr"))).unwrap();
    let y = img.luminance();
    y.iter().filter(|&&v| v > 0.0).count() as f64 / y.len() as f64
}

/// A camera-less Blender-like file renders the lit side of `g` (most of the image is lit,
/// where the old camera from +Z saw nothing), warns that there is no camera — naming the
/// exporter setting — on stderr and in the report, and writes its outputs.
fn renders_lit_without_camera(g: &Gltf, name: &str) {
    let dir = scratch_dir(name);
    let file = write_as_blender(g, &dir, name);
    let out = dir.join("out");
    let o = render(&file, &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for want in [
        "has no camera",
        "Include › Cameras",
        "automatic camera 'auto'",
    ] {
        assert!(err.contains(want), "stderr lacks {want:?}: {err}");
    }
    let r = report(&out, name);
    assert_eq!(r["camera"], "auto");
    let w = report_warnings(&r);
    assert!(
        w.iter().any(|m| m.contains("has no camera")),
        "report warnings {w:?}"
    );
    assert_eq!(r["warning_count"].as_u64(), Some(w.len() as u64));
    let lit = lit_fraction(&out, name);
    assert!(lit > 0.2, "{name}: only {lit} of the pixels are lit");
    assert!(r["image"]["luminance_cd_m2"]["mean"].as_f64().unwrap() > 0.0);
    for f in ["exr", "json", "png"] {
        assert!(out.join(format!("{name}.{f}")).is_file(), "{name}.{f}");
    }
}

#[test]
fn floor_plane_without_camera_is_seen_from_above() {
    // From +Z the plane y = 0 is seen edge-on: a black image.
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(1.0, grey);
    g.point_light("lamp", [0.0, 1.0, 0.0], 10.0);
    renders_lit_without_camera(&g, "floor");
}

#[test]
fn wall_lit_from_minus_z_without_camera_is_seen_from_its_lit_side() {
    // A wall in the plane z = 0 lit from −Z: from +Z the camera saw its unlit back.
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.quad(
        "wall",
        quad_facing(DVec3::ZERO, DVec3::NEG_Z, DVec3::X, 1.0, 1.0),
        grey,
    );
    g.point_light("lamp", [0.0, 0.0, -1.5], 10.0);
    renders_lit_without_camera(&g, "wall");
}

#[test]
fn no_lights_in_a_blender_export_names_the_exporter_setting() {
    let dir = scratch_dir("nolights");
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(1.0, grey);
    g.camera("cam", &View::look_at([0.0, 1.0, 2.0], [0.0; 3], 50.0));
    let out = dir.join("out");
    let err = assert_refused(
        &render(&write_as_blender(&g, &dir, "dark"), &out, &[]),
        &out,
    );
    for want in [
        "dark.gltf",
        "nothing to render",
        "exported from Blender",
        "Include › Punctual Lights",
    ] {
        assert!(err.contains(want), "stderr lacks {want:?}: {err}");
    }
    // Another exporter's glTF gets the general advice, which still names Blender's setting.
    let plain = g.write(&dir, "plain.gltf").unwrap();
    let err = assert_refused(&render(&plain, &out, &[]), &out);
    for want in [
        "nothing to render",
        "KHR_lights_punctual",
        "Include › Punctual Lights",
    ] {
        assert!(err.contains(want), "stderr lacks {want:?}: {err}");
    }
    assert!(!err.contains("exported from Blender"), "{err}");
}

/// A real PNG image (8×8, grey).
fn png_bytes(dir: &Path) -> Vec<u8> {
    let p = dir.join("image.png");
    tonemeter::image::png::write_srgb8(
        &p,
        8,
        8,
        &vec![[0.5f32; 3]; 64],
        tonemeter::tonemap::Display::default().encoding,
    )
    .unwrap();
    let bytes = std::fs::read(&p).unwrap();
    std::fs::remove_file(&p).unwrap();
    bytes
}

#[test]
fn an_image_renamed_obj_or_gltf_is_not_a_scene() {
    let dir = scratch_dir("renamed");
    let png = png_bytes(&dir);
    let out = dir.join("out");
    let obj = dir.join("photo.obj");
    std::fs::write(&obj, &png).unwrap();
    let err = assert_refused(&render(&obj, &out, &[]), &out);
    assert!(
        err.contains("photo.obj") && err.contains("not an OBJ file: it is a PNG image"),
        "{err}"
    );
    assert!(
        !err.contains("no lights") && !err.contains("nothing to render"),
        "{err}"
    );
    let gltf = dir.join("photo.gltf");
    std::fs::write(&gltf, &png).unwrap();
    let err = assert_refused(&render(&gltf, &out, &[]), &out);
    assert!(
        err.contains("photo.gltf") && err.contains("not a glTF file: it is a PNG image"),
        "{err}"
    );
    // Random bytes with no known signature are binary data.
    let noise: Vec<u8> = (0u32..2048)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(&obj, &noise).unwrap();
    let err = assert_refused(&render(&obj, &out, &[]), &out);
    assert!(err.contains("not an OBJ file: it is binary data"), "{err}");
}

#[test]
fn misplaced_diffusors_are_named_in_warnings_and_the_report() {
    let dir = scratch_dir("diffusor-place");
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(1.0, grey);
    g.point_light("lamp", [0.0, 1.0, 0.0], 10.0);
    g.camera("cam", &View::look_at([0.0, 1.0, 2.0], [0.0; 3], 60.0));
    // 1 mm above the floor, facing it.
    g.diffusor("facing_down", [0.3, 0.001, 0.0], [0.0, -1.0, 0.0]);
    // On the floor, facing down: it sees below the floor, where nothing is lit.
    g.diffusor("under", [-0.3, 0.0, 0.0], [0.0, -1.0, 0.0]);
    // Lit by the lamp, but 4 m beyond the floor's edge.
    g.diffusor("far_away", [5.0, 0.5, 0.0], [0.0, 1.0, 0.0]);
    // Half-way up to the lamp, facing up: nothing to say.
    g.diffusor("good", [0.0, 0.5, 0.5], [0.0, 1.0, 0.0]);
    let file = g.write(&dir, "probes.gltf").unwrap();
    let out = dir.join("out");
    let o = render(&file, &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(
        files_in(&out),
        [
            "probes.diffusors.png",
            "probes.exr",
            "probes.json",
            "probes.png"
        ]
    );
    let r = report(&out, "probes");
    let reading = |name: &str| {
        r["diffusors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["name"] == name)
            .unwrap_or_else(|| panic!("no reading {name}"))
            .clone()
    };
    let warning = |name: &str| reading(name)["warning"].as_str().unwrap_or("").to_owned();
    let w = report_warnings(&r);
    let expect = [
        ("facing_down", "faces into a surface"),
        ("under", "reads exactly 0 lux with zero standard error"),
        ("far_away", "outside the scene"),
    ];
    for (name, want) in expect {
        assert!(warning(name).contains(want), "{name}: {:?}", warning(name));
        let line = format!("diffusor '{name}': ");
        assert!(
            w.iter().any(|m| m.starts_with(&line) && m.contains(want)),
            "report warnings lack {name}: {w:?}"
        );
        assert!(
            err.lines().any(|l| l.contains(&line) && l.contains(want)),
            "stderr lacks {name}: {err}"
        );
    }
    assert_eq!(reading("under")["illuminance_lux"].as_f64(), Some(0.0));
    assert!(reading("far_away")["illuminance_lux"].as_f64().unwrap() > 0.0);
    assert!(
        reading("good")["warning"].is_null(),
        "{:?}",
        reading("good")
    );
    assert!(reading("good")["illuminance_lux"].as_f64().unwrap() > 0.0);
    assert!(
        !warning("under").contains("faces into") && !warning("facing_down").contains("outside"),
        "only the warnings that apply: {:?} / {:?}",
        warning("under"),
        warning("facing_down")
    );
}
