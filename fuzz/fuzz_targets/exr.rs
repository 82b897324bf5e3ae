//! EXR bytes → `image::exr::read`, then what `tonemap` and `compare` do with the image
//! before writing anything: luminance statistics and a self-comparison.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let dir = DIR.get_or_init(|| common::scratch("exr"));
    let p = dir.join("in.exr");
    std::fs::write(&p, data).unwrap();
    let Ok(img) = tonemeter::image::exr::read(&p) else {
        return;
    };
    if let Ok(stats) = tonemeter::tonemap::ImageStats::from_image(&img) {
        let _ = stats.require_nonblack();
    }
    let _ = tonemeter::compare::compare(
        &img,
        &img,
        None,
        &tonemeter::compare::CompareOptions {
            alpha: 0.01,
            max_fail_fraction: 0.0025,
        },
    );
});
