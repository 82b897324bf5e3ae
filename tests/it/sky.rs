//! The CIE traditional overcast sky from a sidecar: its luminance in the directions a camera
//! sees, and the illuminance it gives a horizontal and a vertical diffusor, against the
//! Moon–Spencer distribution's closed forms.

use crate::common::scratch_dir;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A scene of one small triangle far below and the given `[sky]` table, a camera at the
/// origin looking at the horizon (−Z, 90° field of view) and two diffusors at the origin.
fn overcast_scene(dir: &Path, sky: &str) -> PathBuf {
    std::fs::write(
        dir.join("far.obj"),
        "v -0.5 -500 -0.5\nv 0.5 -500 -0.5\nv 0 -500 0.5\nf 1 2 3\n",
    )
    .unwrap();
    let toml = format!(
        "geometry = \"far.obj\"\n\n[sky]\n{sky}\n\n[camera]\nposition = [0.0, 0.0, 0.0]\n\
         look_at = [0.0, 0.0, -1.0]\nyfov_deg = 90.0\n\n[[diffusor]]\nname = \"up\"\n\
         position = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\n\n[[diffusor]]\n\
         name = \"east\"\nposition = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n"
    );
    let path = dir.join("overcast.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn render(scene: &Path, out: &Path) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args([
            "--resolution",
            "64x64",
            "--spp",
            "16",
            "--diffusor-spp",
            "65536",
        ])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(out.join("overcast.json")).unwrap()).unwrap()
}

/// The illuminance and standard error of diffusor `name` in a report, lux.
pub(crate) fn reading(report: &serde_json::Value, name: &str) -> (f64, f64) {
    let d = report["diffusors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == name)
        .unwrap();
    (
        d["illuminance_lux"].as_f64().unwrap(),
        d["std_error_lux"].as_f64().unwrap(),
    )
}

#[test]
fn overcast_sky_meets_the_moon_spencer_closed_forms() {
    let dir = scratch_dir("sky_overcast");
    let lz = 1000.0;
    let scene = overcast_scene(
        &dir,
        &format!("model = \"cie-overcast\"\nzenith_luminance_cd_m2 = {lz}"),
    );
    let report = render(&scene, &dir);

    // E_h = ∫ L_z (1 + 2 cos θ)/3 cos θ dω over the upper hemisphere = 7π L_z / 9.
    let e_h = 7.0 * PI * lz / 9.0;
    // A vertical receiver sees the upper quarter sphere on its side:
    // L_z/3 ∫₋π/2^π/2 cos φ dφ ∫₀^π/2 (1 + 2 cos θ) sin²θ dθ = L_z (π/6 + 4/9).
    let e_v = lz * (PI / 6.0 + 4.0 / 9.0);
    for (name, expected) in [("up", e_h), ("east", e_v)] {
        let (e, se) = reading(&report, name);
        eprintln!("{name}: {e:.3} ± {se:.3} lux, closed form {expected:.3} lux");
        assert!(
            (e / expected - 1.0).abs() < 0.005,
            "{name}: {e} vs {expected}"
        );
        assert!(
            (e - expected).abs() < 4.0 * se + 1e-9 * expected,
            "{name}: z"
        );
    }
    // The report names the sky's horizontal illuminance.
    let sky = report["lights"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["type"] == "sky")
        .unwrap();
    let listed = sky["horizontal_illuminance_lux"].as_f64().unwrap();
    assert!((listed / e_h - 1.0).abs() < 1e-5, "{listed} vs {e_h}");
    // An overcast sky is sampled by the receiver's cosine (it measures better than its
    // luminance).
    assert_eq!(sky["sampling"], "cosine");

    // The camera's rays that miss read the sky's luminance in their direction; the lower
    // half of the image, below the horizon, is black.
    let img = tonemeter::image::exr::read(&dir.join("overcast.exr")).unwrap();
    let (w, h) = (img.width, img.height);
    let x = w / 2;
    for y in 0..h {
        let sy = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
        let sx = 2.0 * (x as f64 + 0.5) / w as f64 - 1.0;
        let cos_theta = sy / (sx * sx + sy * sy + 1.0).sqrt();
        let expected = if cos_theta > 0.0 {
            lz * (1.0 + 2.0 * cos_theta) / 3.0
        } else {
            0.0
        };
        let got = tonemeter::color::luminance(img.rgb[y * w + x]) as f64;
        if y == h / 2 || y + 1 == h / 2 {
            continue; // the horizon crosses these rows' pixels
        }
        assert!(
            (got - expected).abs() <= 0.005 * lz,
            "row {y}: {got} cd/m² vs {expected} cd/m²"
        );
    }
}

#[test]
fn overcast_sky_set_by_its_horizontal_illuminance_and_bad_tables() {
    let dir = scratch_dir("sky_overcast_eh");
    let scene = overcast_scene(
        &dir,
        "model = \"cie-overcast\"\nhorizontal_illuminance_lux = 10000.0",
    );
    let report = render(&scene, &dir);
    let (e, se) = reading(&report, "up");
    assert!((e / 10000.0 - 1.0).abs() < 0.005, "{e} ± {se} lux");

    for (sky, message) in [
        ("model = \"cie-overcats\"\nzenith_luminance_cd_m2 = 1.0", "did you mean 'cie-overcast'"),
        ("model = \"cie-overcast\"\nluminance_cd_m2 = 1.0", "give zenith_luminance_cd_m2"),
        (
            "model = \"cie-overcast\"\nzenith_luminance_cd_m2 = 1.0\nhorizontal_illuminance_lux = 1.0",
            "exactly one of",
        ),
    ] {
        let bad = scratch_dir("sky_bad");
        let scene = overcast_scene(&bad, sky);
        let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
            .arg("render")
            .arg(&scene)
            .arg("--out")
            .arg(bad.join("out"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("overcast.toml") && err.contains(message), "{err}");
        assert!(!bad.join("out").exists());
    }
}
