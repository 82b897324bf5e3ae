//! glTF / GLB bytes → `scene::load` (the CLI's `render` path up to rendering). Inputs that
//! start with the GLB magic are written as `.glb`, all others as `.gltf`.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

#[path = "common.rs"]
mod common;

static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let dir = DIR.get_or_init(|| common::scratch("gltf"));
    let name = if data.starts_with(b"glTF") { "s.glb" } else { "s.gltf" };
    let p = dir.join(name);
    std::fs::write(&p, data).unwrap();
    if let Ok(s) = tonemeter::scene::load(&p) {
        let _ = s.triangle_count();
    }
});
