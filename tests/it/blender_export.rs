//! A real Blender export (`scenes/blender-export.gltf`, written by Blender 5.0's exporter from
//! `scripts/blender/make_export.py`) through the CLI: its camera and its `diffusor = 1.0`
//! Empties are used, the warning about unscaled emitters comes and goes, and with
//! `--emission-scale blender` (or the sidecar's `emission_scale`) the emitter's luminance and
//! the diffusors' illuminance are the closed forms of the exporter's definitions: a point
//! light of P W is P/4π × 683 cd, an Emission Strength S is 683·S cd/m².

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::scratch_dir;

/// What `make_export.py` built: the point light's power, the quad's Emission Strength.
const POWER_W: f64 = 100.0;
const STRENGTH: f64 = 10.0;
/// lm/W, the exporter's `PBR_WATTS_TO_LUMENS`.
const LM_PER_W: f64 = 683.0;

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args(["--spp", "16", "--resolution", "64x48", "--diffusor-spp"])
        .arg("65536")
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run tonemeter")
}

fn report(out: &Path, stem: &str) -> Value {
    let f = out.join(format!("{stem}.json"));
    serde_json::from_slice(&std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display())))
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn vec3(v: &Value) -> [f64; 3] {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    [a[0], a[1], a[2]]
}

/// The exported file as the exporter wrote it: (light position, light intensity in cd,
/// emitter centre, emitter half side, emissive strength).
fn exported() -> ([f64; 3], f64, [f64; 3], f64, f64) {
    let doc: Value =
        serde_json::from_slice(&std::fs::read(scenes().join("blender-export.gltf")).unwrap())
            .unwrap();
    let node = |name: &str| {
        doc["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["name"] == name)
            .unwrap_or_else(|| panic!("no node '{name}'"))
            .clone()
    };
    let light = &doc["extensions"]["KHR_lights_punctual"]["lights"][0];
    assert_eq!(light["type"], "point");
    let intensity = light["intensity"].as_f64().unwrap();
    let emitter = node("emitter");
    let mesh = &doc["meshes"][emitter["mesh"].as_u64().unwrap() as usize];
    let acc = &doc["accessors"][mesh["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize];
    let (lo, hi) = (vec3(&acc["min"]), vec3(&acc["max"]));
    // A square in the mesh's local x-z plane, centred on its origin, with the node's
    // translation (its rotation turns it over: it faces down, and is double-sided).
    assert!((hi[0] - hi[2]).abs() < 1e-6 && lo[1] == 0.0 && hi[1] == 0.0);
    assert!((lo[0] + hi[0]).abs() < 1e-6 && (lo[2] + hi[2]).abs() < 1e-6);
    let material = &doc["materials"][mesh["primitives"][0]["material"].as_u64().unwrap() as usize];
    assert_eq!(vec3(&material["emissiveFactor"]), [1.0; 3]);
    assert_eq!(material["doubleSided"], true);
    let strength = material["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"]
        .as_f64()
        .unwrap();
    (
        vec3(&node("bulb")["translation"]),
        intensity,
        vec3(&emitter["translation"]),
        hi[0],
        strength,
    )
}

/// Illuminance in lux on an upward-facing receiver at `p` from a horizontal square emitter of
/// luminance `l` (cd/m²) centred at `c` with half side `a`, facing down: ∫ L cos θ_r cos θ_e /
/// r² dA by the midpoint rule (400 × 400).
fn square_illuminance(p: [f64; 3], c: [f64; 3], a: f64, l: f64) -> f64 {
    let n = 400;
    let h = c[1] - p[1];
    let d = 2.0 * a / n as f64;
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            let x = c[0] - a + (i as f64 + 0.5) * d - p[0];
            let z = c[2] - a + (j as f64 + 0.5) * d - p[2];
            let r2 = x * x + z * z + h * h;
            e += h * h / (r2 * r2);
        }
    }
    l * e * d * d
}

/// The exporter's numbers are Blender's through its definitions: P/4π × 683 cd, S as given.
#[test]
fn the_export_holds_the_exporters_conversions() {
    let (_, intensity, _, half, strength) = exported();
    let want = POWER_W / (4.0 * std::f64::consts::PI) * LM_PER_W;
    assert!(
        (intensity - want).abs() < 1e-9 * want,
        "{intensity} cd, want {want}"
    );
    assert_eq!(strength, STRENGTH);
    assert!((half - 0.3).abs() < 1e-6, "half side {half} m");
}

#[test]
fn unscaled_blender_emitters_are_warned_about_and_the_scale_answers_it() {
    let out = scratch_dir("blender-warn");
    let bare = render(&scenes().join("blender-export.gltf"), &out, &[]);
    assert!(bare.status.success(), "{}", stderr(&bare));
    let err = stderr(&bare);
    assert_eq!(
        err.matches("written by Blender's exporter").count(),
        1,
        "{err}"
    );
    assert!(err.contains("--emission-scale blender"), "{err}");
    let j = report(&out, "blender-export");
    let warned = j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| {
            w.as_str()
                .unwrap()
                .contains("written by Blender's exporter")
        })
        .count();
    assert_eq!(warned, 1, "{:#}", j["warnings"]);
    for extra in [
        &["--emission-scale", "1"][..],
        &["--emission-scale", "blender"][..],
    ] {
        let o = render(&scenes().join("blender-export.gltf"), &out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!stderr(&o).contains("Blender"), "{extra:?}: {}", stderr(&o));
    }
    let bad = render(
        &scenes().join("blender-export.gltf"),
        &out,
        &["--emission-scale", "blend"],
    );
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    assert!(
        stderr(&bad).contains("non-negative number or 'blender', got 'blend'"),
        "{}",
        stderr(&bad)
    );
}

/// With the Blender scale, through the CLI flag and through the shipped sidecar: the exported
/// camera is used, the two `diffusor = 1.0` Empties are found, the emitter is seen at
/// 683·S cd/m², and the diffusors read the closed forms (only direct light reaches them: the
/// floor is coplanar, the quad is black, the world is black).
#[test]
fn with_the_blender_scale_the_export_meters_its_closed_forms() {
    let (bulb, intensity, centre, half, strength) = exported();
    let l = strength * LM_PER_W;
    let out = scratch_dir("blender-scaled");
    let gltf = scenes().join("blender-export.gltf");
    let sidecar = scenes().join("blender-export.toml");
    for (scene, extra) in [
        (&gltf, &["--emission-scale", "blender"][..]),
        (&sidecar, &[][..]),
    ] {
        let o = render(scene, &out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        let j = report(&out, "blender-export");
        assert_eq!(j["camera"], "camera", "the exported camera");
        assert_eq!(j["warning_count"], 0, "{:#}", j["warnings"]);
        let max = j["image"]["luminance_cd_m2"]["max"].as_f64().unwrap();
        assert!(
            (max - l).abs() < 1e-4 * l,
            "emitter seen: {max} cd/m², want {l}"
        );
        let ds = j["diffusors"].as_array().unwrap();
        let names: Vec<&str> = ds.iter().map(|d| d["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["under_bulb", "under_emitter"], "{scene:?}");
        for d in ds {
            let p = vec3(&d["position"]);
            assert_eq!(d["source"], "gltf");
            assert!((vec3(&d["normal"])[1] - 1.0).abs() < 1e-6, "Empty's Z → +Y");
            let v = [bulb[0] - p[0], bulb[1] - p[1], bulb[2] - p[2]];
            let r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            let from_light = intensity * v[1] / r2.powf(1.5);
            let want = from_light + square_illuminance(p, centre, half, l);
            let e = d["illuminance_lux"].as_f64().unwrap();
            let se = d["std_error_lux"].as_f64().unwrap();
            assert!(
                (e - want).abs() <= 4.0 * se + 1e-4 * want && se < 0.01 * want,
                "{}: {e} ± {se} lux, closed form {want} lux",
                d["name"]
            );
        }
    }
}

/// The sidecar's `emission_scale`: a number or `"blender"`, scaling the geometry's emitters
/// and not the sidecar's own `[[emitter]]` luminances; the load option replaces it; a value
/// of another type is an error at its line.
#[test]
fn sidecar_emission_scale_scales_the_geometry_only() {
    use tonemeter::scene::{self, LoadLimits};
    let dir = scratch_dir("blender-sidecar");
    for ext in ["gltf", "bin"] {
        let name = format!("blender-export.{ext}");
        std::fs::copy(scenes().join(&name), dir.join(&name)).unwrap();
    }
    let write = |body: &str| {
        let p = dir.join("s.toml");
        std::fs::write(&p, format!("geometry = \"blender-export.gltf\"\n{body}")).unwrap();
        p
    };
    let emission = |s: &scene::SceneDesc| {
        s.materials
            .iter()
            .find(|m| m.name == "emitter")
            .unwrap()
            .emission_cd_m2[1] as f64
    };
    let s = scene::load(&write("emission_scale = 2.5\n")).unwrap();
    assert_eq!(emission(&s), 2.5 * STRENGTH);
    assert!(s.warnings.is_empty(), "{:#?}", s.warnings);
    let s = scene::load(&write("emission_scale = 3\n")).unwrap();
    assert_eq!(emission(&s), 3.0 * STRENGTH);
    let p = write("emission_scale = \"blender\"\n");
    assert_eq!(emission(&scene::load(&p).unwrap()), LM_PER_W * STRENGTH);
    let opts = LoadLimits {
        emission_scale: Some(1.0),
        ..LoadLimits::default()
    };
    assert_eq!(emission(&scene::load_with(&p, &opts).unwrap()), STRENGTH);
    // [[emitter]] luminances are absolute: the scale does not touch them.
    let s = scene::load(&write(
        "emission_scale = \"blender\"\n[[emitter]]\nmaterial = \"emitter\"\nluminance_cd_m2 = 50.0\n",
    ))
    .unwrap();
    assert!((emission(&s) - 50.0).abs() < 1e-3, "{}", emission(&s));
    for (body, msg) in [
        (
            "\nemission_scale = true\n",
            "(line 3): emission_scale must be a number or \"blender\", got a boolean",
        ),
        (
            "emission_scale = -1.0\n",
            "(line 2): emission scale must be a finite non-negative number, got -1",
        ),
        (
            "emission_scale = \"blend\"\n",
            "(line 2): emission scale must be a non-negative number or 'blender', got 'blend'",
        ),
    ] {
        let e = scene::load(&write(body)).unwrap_err().to_string();
        assert!(e.contains(msg), "{body:?}: {e}");
    }
}
