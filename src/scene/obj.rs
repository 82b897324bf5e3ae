//! OBJ/MTL (through tobj) → [`SceneDesc`](super::SceneDesc).
use super::SceneDesc;
use std::path::Path;

/// Options the sidecar gives an OBJ load.
#[derive(Debug, Clone)]
pub struct ObjOptions {
    /// Metres per OBJ unit.
    pub metres_per_unit: f32,
}

impl Default for ObjOptions {
    fn default() -> Self {
        ObjOptions {
            metres_per_unit: 1.0,
        }
    }
}

/// Load an OBJ file and its MTL files.
pub fn load(path: &Path, _options: &ObjOptions) -> crate::Result<SceneDesc> {
    Err(crate::Error::scene(
        path,
        "OBJ loading is not implemented yet",
    ))
}
