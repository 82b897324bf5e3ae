//! glTF 2.0 (`.gltf`, `.glb`) → [`SceneDesc`](super::SceneDesc).
use super::SceneDesc;
use std::path::Path;

/// Load a glTF or GLB file.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    Err(crate::Error::scene(
        path,
        "glTF loading is not implemented yet",
    ))
}
