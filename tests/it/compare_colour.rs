//! `compare` sees colour: two renders of a room with a grey panel, by different seeds,
//! agree; the same room with the panel recoloured at equal Rec.709 luminance differs, and
//! it is the colour test (R, G, B) that says so — the luminance tests alone pass it. Run
//! through the CLI on scene files written into a temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use serde_json::Value;
use tonemeter::color::LUMA;

use crate::common::{quad_facing, scratch_dir, Gltf, Pbr, View};

/// A grey room (albedo 0.5) lit by a point light, with a panel of albedo `panel` on its
/// back wall filling much of the camera's view.
fn room(panel: [f64; 3]) -> Gltf {
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::lambert("wall", 0.5));
    g.inward_box([-1.0; 3], [1.0; 3], wall);
    let m = g.material(&Pbr::lambert_rgb("panel", panel));
    g.quad(
        "panel",
        quad_facing(DVec3::new(0.0, 0.0, -0.99), DVec3::Z, DVec3::X, 0.6, 0.6),
        m,
    );
    g.point_light("lamp", [0.0, 0.6, 0.3], 5.0);
    g.camera(
        "cam",
        &View::look_at([0.0, 0.0, 0.9], [0.0, 0.0, -1.0], 70.0),
    );
    g
}

/// `render` of `g` (as `dir/NAME.gltf`) with `seed` at 64 spp, 48×36 px; the EXR.
fn render(g: &Gltf, dir: &Path, name: &str, seed: u64) -> PathBuf {
    let file = g.write(dir, &format!("{name}.gltf")).unwrap();
    let out = dir.join(name);
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(&file)
        .args(["--spp", "64", "--resolution", "48x36", "--seed"])
        .arg(seed.to_string())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join(format!("{name}.exr"))
}

/// `compare TEST REF --json DIR/NAME.json`: the output and the JSON report.
fn compare(test: &Path, reference: &Path, dir: &Path, name: &str) -> (Output, Value) {
    let json = dir.join(format!("{name}.json"));
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("compare")
        .args([test, reference])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let report = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    (o, report)
}

#[test]
fn recolouring_at_equal_luminance_fails_the_colour_test_and_seeds_agree() {
    let dir = scratch_dir("compare-colour");
    // Reddish at the grey's luminance: Y = Σ LUMA·ρ = 0.5 (Rec.709 weights from color.rs,
    // which renders with them; the published rounded ones give the same to 1e-4).
    let (r, b) = (0.8, 0.2);
    let g = (0.5 - LUMA[0] * r - LUMA[2] * b) / LUMA[1];
    let recoloured = [r, g, b];
    assert!((LUMA.iter().zip(recoloured).map(|(w, c)| w * c).sum::<f64>() - 0.5).abs() < 1e-12);

    let grey1 = render(&room([0.5; 3]), &dir, "grey1", 1);
    let grey2 = render(&room([0.5; 3]), &dir, "grey2", 2);
    let red2 = render(&room(recoloured), &dir, "red2", 2);

    let (o, same) = compare(&grey2, &grey1, &dir, "same");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "two seeds agree:\n{stdout}");
    assert!(
        stdout.contains("colour mean test") && stdout.contains("agree"),
        "{stdout}"
    );
    assert_eq!(same["channel_test"]["passed"], true);

    let (o, diff) = compare(&red2, &grey1, &dir, "recoloured");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "recoloured differs:\n{stdout}");
    // The luminance tests pass it: the colour test is what sees the change.
    assert_eq!(diff["pixel_test_passed"], true, "{stdout}");
    assert_eq!(diff["image_test_passed"], true, "{stdout}");
    let c = &diff["channel_test"];
    assert_eq!(c["passed"], false, "{stdout}");
    assert_eq!(c["image_test_passed"], false, "{stdout}");
    let z: Vec<f64> = (0..3).map(|k| c["image_z"][k].as_f64().unwrap()).collect();
    assert!(
        z[0] > 0.0 && z[1] < 0.0 && z[2] < 0.0,
        "R up, G and B down: {z:?}"
    );
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("colour mean test") && l.ends_with("FAIL")),
        "{stdout}"
    );
    assert!(stdout.contains("DIFFER"), "{stdout}");
    eprintln!(
        "seeds: luminance z = {:.3}, colour z = {:?}, p = {:?}; recoloured: luminance z = {:.3} (p = {:.3e}), colour z = {:?}, p = {:?}, failing pixel channels {:?}",
        same["image_z"], same["channel_test"]["image_z"], same["channel_test"]["image_p_value"],
        diff["image_z"].as_f64().unwrap(), diff["image_p_value"].as_f64().unwrap(), c["image_z"], c["image_p_value"], c["failed_pixels"]
    );
}

#[test]
fn an_image_without_per_channel_variance_is_compared_on_luminance_with_a_warning() {
    let dir = scratch_dir("compare-no-channels");
    let grey = render(&room([0.5; 3]), &dir, "grey", 1);
    let mut img = tonemeter::image::exr::read(&grey).unwrap();
    img.channel_variance = None;
    let old = dir.join("old.exr");
    tonemeter::image::exr::write(&old, &img).unwrap();
    let (o, report) = compare(&old, &grey, &dir, "old");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning: the test image has no per-channel variance")
            && stderr.contains("colours were not compared"),
        "{stderr}"
    );
    assert!(report["channel_test"].is_null());
    assert!(report["channel_test_skipped"]
        .as_str()
        .unwrap()
        .contains("no per-channel variance"));
}
