//! TOML sidecar → `scene::load` (`.toml`), next to a valid one-triangle `geom.obj`.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let dir = DIR.get_or_init(|| {
        let d = common::scratch("sidecar");
        std::fs::write(d.join("geom.obj"), common::GEOM_OBJ).unwrap();
        std::fs::write(d.join("geom.mtl"), common::GEOM_MTL).unwrap();
        d
    });
    let p = dir.join("scene.toml");
    std::fs::write(&p, data).unwrap();
    let _ = tonemeter::scene::load(&p);
});
