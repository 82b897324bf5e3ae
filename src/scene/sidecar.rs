//! TOML sidecar: what OBJ lacks (units, camera, lights, sky, diffusors, render settings).
use super::SceneDesc;
use std::path::Path;

/// Load a sidecar and the geometry file it names.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    Err(crate::Error::scene(
        path,
        "sidecar loading is not implemented yet",
    ))
}
