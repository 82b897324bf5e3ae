//! OBJ + MTL → `scene::load`. The input is `OBJ text`, optionally followed by a line
//! `#MTL` and the MTL text, which is written as `scene.mtl` (`seed.sh` points `mtllib` there).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let dir = DIR.get_or_init(|| common::scratch("obj"));
    let marker = b"\n#MTL\n";
    let (obj, mtl) = match data.windows(marker.len()).position(|w| w == marker) {
        Some(i) => (&data[..i], &data[i + marker.len()..]),
        None => (data, &b""[..]),
    };
    std::fs::write(dir.join("scene.obj"), obj).unwrap();
    std::fs::write(dir.join("scene.mtl"), mtl).unwrap();
    let _ = tonemeter::scene::load(&dir.join("scene.obj"));
});
