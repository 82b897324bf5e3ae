//! `render --integrator illuminance`: an EXR in lux whose pixels read what a diffusor lying on
//! the surface seen there reads, checked against the diffusors metered in the same pass.

use crate::common::scratch_dir;
use glam::{Quat, Vec3};
use std::process::Command;

/// Where a world point appears in a glTF perspective camera's image (x right, y down,
/// pixels), by the glTF camera model: the camera looks along its local −Z with +Y up, the
/// vertical field of view spans the image height.
fn project(eye: Vec3, rotation: Quat, yfov: f32, w: u32, h: u32, p: Vec3) -> (f32, f32) {
    let local = rotation.inverse() * (p - eye);
    let depth = -local.z;
    let t = (0.5 * yfov).tan();
    let aspect = w as f32 / h as f32;
    let sx = local.x / (depth * t * aspect);
    let sy = local.y / (depth * t);
    ((sx + 1.0) * 0.5 * w as f32, (1.0 - sy) * 0.5 * h as f32)
}

/// The default scene seen from under the ceiling straight down, so that every one of its
/// diffusors (all facing up) lies on a surface in view.
fn default_scene_from_above(dir: &std::path::Path) -> (std::path::PathBuf, serde_json::Value) {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf");
    let mut gltf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene).unwrap()).unwrap();
    let nodes = gltf["nodes"].as_array_mut().unwrap();
    let camera_node = nodes
        .iter_mut()
        .find(|n| n.get("camera").is_some())
        .unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    camera_node["translation"] = serde_json::json!([-0.1, 2.3, -0.6]);
    camera_node["rotation"] = serde_json::json!([-h, 0.0, 0.0, h]);
    gltf["cameras"][0]["perspective"]["yfov"] = serde_json::json!(1.4);
    let path = dir.join("default.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    (path, gltf)
}

#[test]
fn illuminance_pixels_match_the_diffusors_of_the_default_scene() {
    let out_dir = scratch_dir("illuminance_image");
    let (scene, gltf) = default_scene_from_above(&out_dir);
    let nodes = gltf["nodes"].as_array().unwrap();
    let camera_node = nodes.iter().find(|n| n.get("camera").is_some()).unwrap();
    let v3 = |v: &serde_json::Value| {
        Vec3::new(
            v[0].as_f64().unwrap() as f32,
            v[1].as_f64().unwrap() as f32,
            v[2].as_f64().unwrap() as f32,
        )
    };
    let eye = v3(&camera_node["translation"]);
    let r = &camera_node["rotation"];
    let rotation = Quat::from_xyzw(
        r[0].as_f64().unwrap() as f32,
        r[1].as_f64().unwrap() as f32,
        r[2].as_f64().unwrap() as f32,
        r[3].as_f64().unwrap() as f32,
    )
    .normalize();
    let yfov = gltf["cameras"][0]["perspective"]["yfov"].as_f64().unwrap() as f32;

    let (w, h) = (160u32, 120u32);
    let out = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(&scene)
        .args(["--integrator", "illuminance", "--spp", "512"])
        .args([
            "--resolution",
            &format!("{w}x{h}"),
            "--diffusor-spp",
            "16384",
        ])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = tonemeter::image::exr::read(&out_dir.join("default.exr")).unwrap();
    assert_eq!(img.meta.units, tonemeter::image::Units::IlluminanceLux);
    let variance = img.variance.as_ref().unwrap();
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("default.json")).unwrap()).unwrap();
    let diffusors = report["diffusors"].as_array().unwrap();
    assert_eq!(diffusors.len(), 5);
    for d in diffusors {
        let name = d["name"].as_str().unwrap();
        let (x, y) = project(eye, rotation, yfov, w, h, v3(&d["position"]));
        assert!(
            x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32,
            "{name} out of view"
        );
        let i = y as usize * w as usize + x as usize;
        let pixel_lux = tonemeter::color::luminance(img.rgb[i]) as f64;
        let pixel_se = (variance[i] as f64).sqrt();
        let (e, se) = (
            d["illuminance_lux"].as_f64().unwrap(),
            d["std_error_lux"].as_f64().unwrap(),
        );
        let z = (pixel_lux - e) / (pixel_se * pixel_se + se * se).sqrt();
        eprintln!(
            "{name}: pixel ({x:.1}, {y:.1}) {pixel_lux:.2} ± {pixel_se:.2} lx, diffusor {e:.2} ± {se:.2} lx, z = {z:.2}"
        );
        assert!(z.abs() < 3.0, "{name}: z = {z}");
    }
}
