//! Test scenes written as files and loaded through `tonemeter::scene::load`, the path a
//! user's scene takes (the glTF writer is the library's [`tonemeter::scene_builder`],
//! re-exported here, with a load that fails the test on any warning), plus the statistics
//! the analytic tests share.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use tonemeter::scene::SceneDesc;
// Each test file uses a different part of the builder.
#[allow(unused_imports)]
pub use tonemeter::scene_builder::{closed_emissive_box, inward_box, quad_facing, Gltf, Pbr, View};

/// A fresh scratch folder for one test (removed and recreated). Unique per call: every
/// integration test runs in one process, on parallel threads, and two modules may pick the
/// same name.
pub fn scratch_dir(name: &str) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let d = std::env::temp_dir().join(format!(
        "tonemeter-test-{}-{}-{name}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch folder");
    d
}

/// Load a scene file through the public loader; a loader warning fails the test (every
/// file these tests write is meant to be understood completely).
pub fn load_clean(path: &Path) -> SceneDesc {
    let desc = tonemeter::scene::load(path)
        .unwrap_or_else(|e| panic!("{} does not load: {e}", path.display()));
    assert!(
        desc.warnings.is_empty(),
        "{}: unexpected loader warnings {:?}",
        path.display(),
        desc.warnings
    );
    desc
}

/// A built document loaded as [`load_clean`] loads a file: a loader warning fails the test.
pub trait LoadClean {
    /// Write the document as `NAME.gltf`, load it and remove it
    /// ([`Gltf::load`](tonemeter::scene_builder::Gltf::load)); an error or a warning panics.
    fn load_clean(&self, name: &str) -> SceneDesc;
}

impl LoadClean for Gltf {
    fn load_clean(&self, name: &str) -> SceneDesc {
        let desc = self
            .load(name)
            .unwrap_or_else(|e| panic!("{name}.gltf does not load: {e}"));
        assert!(
            desc.warnings.is_empty(),
            "{name}.gltf: unexpected loader warnings {:?}",
            desc.warnings
        );
        desc
    }
}

/// Mean and standard error of the luminance over a pixel rectangle, from the per-pixel
/// variance channel.
pub fn region_mean(
    img: &tonemeter::image::RadianceImage,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
) -> (f64, f64) {
    let var = img.variance.as_ref().expect("variance channel");
    let (mut s, mut v, mut n) = (0.0f64, 0.0f64, 0usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * img.width + x;
            s += tonemeter::color::luminance(img.rgb[i]) as f64;
            v += var[i] as f64;
            n += 1;
        }
    }
    (s / n as f64, (v).sqrt() / n as f64)
}

/// Mean and standard error of the luminance over the whole image.
pub fn image_mean(img: &tonemeter::image::RadianceImage) -> (f64, f64) {
    region_mean(img, 0, 0, img.width, img.height)
}

/// `measured ± se` agrees with `expected` within `rel` (relative) or 3 standard errors,
/// whichever is larger, and the standard error is small enough for a `rel` check to mean
/// something (3·se ≤ rel·expected).
pub fn assert_close(what: &str, measured: f64, se: f64, expected: f64, rel: f64) {
    let tol = (rel * expected.abs()).max(3.0 * se);
    assert!(
        (measured - expected).abs() <= tol,
        "{what}: measured {measured:.6} ± {se:.6}, expected {expected:.6} (tolerance {tol:.6})"
    );
    assert!(
        3.0 * se <= rel * expected.abs() + 1e-12,
        "{what}: standard error {se} too large for a {:.1} % check",
        100.0 * rel
    );
}

/// Render the same scene with 1 and with 2 threads (for determinism tests).
pub fn render_one_and_two_threads(
    desc: &SceneDesc,
    base: &tonemeter::render::RenderSettings,
) -> (
    tonemeter::render::RenderOutput,
    tonemeter::render::RenderOutput,
) {
    let with = |threads| {
        let s = tonemeter::render::RenderSettings {
            threads,
            ..base.clone()
        };
        tonemeter::render::render(desc, &[], &s, &tonemeter::render::NoProgress).unwrap()
    };
    (with(1), with(2))
}
