//! Light selection by contribution against selection by power, through the CLI
//! (`--light-selection`): the mixed scene of issue 21 §4 — a 2 × 2 m emitter, a point light
//! and a uniform sky lighting a diffusor, plus a 2 cm black quad 100 m away that only
//! enlarges the scene's bounding box (and with it the power estimate of the sky). Both
//! selections must read the closed-form illuminance; selection by contribution with a
//! standard error at least 4× lower at the same sample count.

use crate::common::scratch_dir;
use glam::DVec3;
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;
use tonemeter::scene_builder::{quad_facing, Gltf, Pbr, View};

const SKY_CD_M2: f64 = 1000.0;
const LAMP_CD_M2: f64 = 4000.0;
/// Emitter half-size and height above the diffusor, m.
const LAMP_HALF_M: f64 = 1.0;
const LAMP_HEIGHT_M: f64 = 2.0;
const POINT_CD: f64 = 15000.0;
const POINT_AT: [f64; 3] = [2.0, 1.0, 0.0];

/// Form factor from a differential area to a parallel a × b rectangle at distance c whose
/// corner lies on the area's normal: (1/2π)[A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))],
/// A = a/c, B = b/c (Howell's catalogue, configuration B-3).
fn corner_form_factor(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// The diffusor's illuminance, lux: the point light's I cos θ / d², the emitter's π L F
/// and the sky's π L (1 − F) (the emitter hides the fraction F of the cosine-weighted
/// hemisphere; the black quad is below the horizon).
fn closed_form_lux() -> f64 {
    let f = 4.0 * corner_form_factor(LAMP_HALF_M, LAMP_HALF_M, LAMP_HEIGHT_M);
    let d = DVec3::from(POINT_AT);
    let point = POINT_CD * (d.y / d.length()) / d.length_squared();
    point + PI * LAMP_CD_M2 * f + PI * SKY_CD_M2 * (1.0 - f)
}

fn write_scene(dir: &Path) -> std::path::PathBuf {
    let mut g = Gltf::default();
    let lamp = g.material(&Pbr::emissive_lambert("lamp", 0.0, LAMP_CD_M2, false));
    let black = g.material(&Pbr::lambert("black", 0.0));
    g.quad(
        "lamp",
        quad_facing(
            DVec3::new(0.0, LAMP_HEIGHT_M, 0.0),
            DVec3::NEG_Y,
            DVec3::X,
            LAMP_HALF_M,
            LAMP_HALF_M,
        ),
        lamp,
    );
    g.quad(
        "speck",
        quad_facing(DVec3::new(0.0, -100.0, 0.0), DVec3::Y, DVec3::X, 0.01, 0.01),
        black,
    );
    g.point_light("bulb", POINT_AT, POINT_CD);
    g.sky(SKY_CD_M2);
    g.diffusor("desk", [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    g.camera(
        "cam",
        &View::look_at([0.0, 1.0, 6.0], [0.0, 1.0, 0.0], 60.0),
    );
    g.write(dir, "mixed.gltf").unwrap()
}

/// (illuminance, standard error) in lux of the diffusor rendered with `selection`.
fn reading(scene: &Path, dir: &Path, selection: &str) -> (f64, f64) {
    let out = dir.join(selection);
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args([
            "--resolution",
            "8x8",
            "--spp",
            "1",
            "--diffusor-spp",
            "65536",
        ])
        .args(["--light-selection", selection])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("mixed.json")).unwrap()).unwrap();
    assert_eq!(report["light_selection"], selection);
    let d = &report["diffusors"][0];
    (
        d["illuminance_lux"].as_f64().unwrap(),
        d["std_error_lux"].as_f64().unwrap(),
    )
}

#[test]
fn contribution_selection_cuts_the_standard_error_of_a_mixed_scene_fourfold() {
    // The closed form's form factor against a midpoint quadrature of
    // (1/π) ∫∫ h² / (x² + z² + h²)² dx dz over the emitter.
    let n = 1000;
    let step = 2.0 * LAMP_HALF_M / n as f64;
    let h2 = LAMP_HEIGHT_M * LAMP_HEIGHT_M;
    let mut quadrature = 0.0;
    for i in 0..n {
        for j in 0..n {
            let x = -LAMP_HALF_M + (i as f64 + 0.5) * step;
            let z = -LAMP_HALF_M + (j as f64 + 0.5) * step;
            let r2 = x * x + z * z + h2;
            quadrature += h2 / (r2 * r2) * step * step / PI;
        }
    }
    let f = 4.0 * corner_form_factor(LAMP_HALF_M, LAMP_HALF_M, LAMP_HEIGHT_M);
    assert!((quadrature - f).abs() < 1e-6 * f, "{quadrature} vs {f}");

    let dir = scratch_dir("light_selection_mixed");
    let scene = write_scene(&dir);
    let expected = closed_form_lux();
    let (e_new, se_new) = reading(&scene, &dir, "contribution");
    let (e_old, se_old) = reading(&scene, &dir, "power");
    eprintln!(
        "closed form {expected:.2} lux; contribution {e_new:.2} ± {se_new:.2} lux; power {e_old:.2} ± {se_old:.2} lux; SE ratio {:.2}",
        se_old / se_new
    );
    for (what, e, se) in [("contribution", e_new, se_new), ("power", e_old, se_old)] {
        assert!(
            (e - expected).abs() <= 3.0 * se,
            "{what}: {e} ± {se} lux, closed form {expected} lux"
        );
    }
    let combined = (se_new * se_new + se_old * se_old).sqrt();
    assert!(
        (e_new - e_old).abs() <= 3.0 * combined,
        "{e_new} vs {e_old} lux, combined SE {combined} lux"
    );
    assert!(
        se_old >= 4.0 * se_new,
        "standard error {se_new} lux by contribution, {se_old} lux by power: less than 4× lower"
    );
}
