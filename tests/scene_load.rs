//! Scene loading through the public API: small glTF/GLB/OBJ/TOML files built in a temp dir,
//! malformed inputs (each error names the file and the problem), and the real scenes in
//! `../shared/scenes`.
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tonemeter::scene::{self, DiffusorSource, Light, SceneDesc};

/// CI layout: the repo clone with `shared/` beside it (`../shared`). A git worktree under
/// `/work/wt/NAME` has it one level further up, so fall back to `../../shared`.
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");
const SHARED_WT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared");

fn shared(rel: &str) -> PathBuf {
    let p = Path::new(SHARED).join(rel);
    if p.exists() {
        return p;
    }
    let q = Path::new(SHARED_WT).join(rel);
    assert!(
        q.exists(),
        "shared scene file {rel} not found beside the repo ({SHARED})"
    );
    q
}
const CORNELL_TOML: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell_box.toml");

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-4
}

#[test]
fn staircase_glb_loads() {
    let t0 = Instant::now();
    let s = scene::load(&shared("scenes/staircase/staircase.glb")).expect("staircase loads");
    eprintln!(
        "staircase.glb load time: {:.3} s",
        t0.elapsed().as_secs_f64()
    );
    // The file holds 262,663 triangles (SOURCES.md); 155 of them have exactly zero area in
    // world space (collinear or coincident vertices from the source OBJs) and are dropped.
    assert_eq!(s.triangle_count(), 262_663 - 155);
    assert!(
        s.warnings.iter().any(|w| w.contains("155 with zero area")),
        "{:?}",
        s.warnings
    );
    assert_eq!(s.cameras.len(), 1);
    assert_eq!(s.materials.len(), 25);
    assert_eq!(s.textures.len(), 9);
    assert_eq!(s.diffusors.len(), 5);
    let d = |n: &str| {
        s.diffusors
            .iter()
            .find(|d| d.name == n)
            .unwrap_or_else(|| panic!("diffusor {n}"))
    };
    for n in [
        "stair_tread",
        "floor",
        "back_wall",
        "camera_to_light",
        "under_light",
    ] {
        assert_eq!(d(n).source, DiffusorSource::Gltf);
    }
    assert!(close(d("floor").normal, Vec3::Y));
    assert!(close(d("floor").position, Vec3::new(0.20, 0.026438, -1.10)));
    assert!(
        close(d("back_wall").normal, Vec3::Z),
        "{:?}",
        d("back_wall").normal
    );
    assert!(close(d("under_light").normal, Vec3::Y));
    assert!(close(
        d("camera_to_light").normal,
        Vec3::new(-0.061006, 0.666825, -0.742713).normalize()
    ));
    let light = s
        .materials
        .iter()
        .find(|m| m.name == "AreaLight")
        .expect("AreaLight");
    assert_eq!(light.emission_cd_m2, [3000.0; 3]);
    assert!(!light.double_sided);
    assert!(s.has_light());
    let cam = &s.cameras[0];
    let fwd = cam.world_from_camera.transform_vector3(Vec3::NEG_Z);
    assert!(
        close(fwd, Vec3::new(-0.00765, 0.04506, -0.99896))
            || (fwd - Vec3::new(-0.00765, 0.04506, -0.99896)).length() < 1e-3
    );
    assert!((cam.yfov_rad - 1.0217852).abs() < 1e-5);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("transmission ignored")),
        "{:?}",
        s.warnings
    );
}
