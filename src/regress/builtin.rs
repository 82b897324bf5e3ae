//! The scenes built in code that a case can name as `builtin:<name>`: documents of
//! [`crate::scene_builder`], written as files and loaded as a user's scene is.

use std::path::PathBuf;

use crate::scene::SceneDesc;
use crate::scene_builder;
use crate::Result;

/// The scenes built in code that a case can name as `builtin:<name>` (`None` for another
/// name): `room`, a closed 2 m room with a ceiling area light and two boxes
/// ([`scene_builder::room`]).
pub fn builtin_scene(name: &str) -> Option<Result<SceneDesc>> {
    let (gltf, sidecar) = match name {
        "room" => scene_builder::room(),
        _ => return None,
    };
    Some(gltf.load_with_sidecar(name, &sidecar).map(|mut desc| {
        // The files loaded are gone; messages name the case's scene instead.
        desc.source = PathBuf::from(format!("{}{name}", super::BUILTIN_PREFIX));
        desc
    }))
}
