//! glTF 2.0 (`.gltf`, `.glb`) → [`SceneDesc`](super::SceneDesc).
//!
//! The `gltf` crate parses and validates the document and resolves buffers; everything it
//! reads from user data after that (accessors, indices, images) is read here with explicit
//! bounds checks, because its accessor reader and image import trust the file:
//! * `gltf::accessor::Iter` slices buffer views without checking `count × stride` against
//!   the view length (panics on a short view) — guarded in [`accessors`];
//! * `gltf::import_buffers` percent-decodes relative URIs with `.unwrap()` (panics on a URI
//!   that decodes to invalid UTF-8) — guarded in [`container`];
//! * `gltf::image::Data::from_source` decodes images of any size — we decode ourselves with
//!   a texel limit ([`super::MAX_TEXTURE_TEXELS`]);
//! * as a last resort the whole loader runs under `catch_unwind`, and a panic becomes
//!   "malformed glTF".
//!
//! One load is a [`Ctx`]: [`container`] opens the file, [`check`] warns about what the
//! JSON says that is not read, [`materials`] reads the materials and their textures, and
//! [`nodes`] walks the scene graph, whose meshes [`primitives`] reads through
//! [`accessors`]; [`json`] has what they share for reading the raw JSON.
mod accessors;
mod check;
mod container;
mod json;
mod materials;
mod nodes;
mod primitives;

use crate::scene::triangles::degenerate_warning;
use crate::scene::SceneDesc;
use crate::Error;
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Extensions that may appear in `extensionsRequired`: the ones tonemeter implements.
pub const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] = check::SUPPORTED_EXTENSIONS;

/// Load a glTF or GLB file.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    // Last-resort guard: a panic inside the gltf crate (or an arithmetic edge we missed)
    // must not take the program down. The default panic hook still prints the panic.
    crate::error::catch_panic(|| load_bytes(path, &bytes), "unknown panic").unwrap_or_else(|what| {
        Err(Error::scene(
            path,
            format!("malformed glTF: the reader failed ({what})"),
        ))
    })
}

fn load_bytes(path: &Path, bytes: &[u8]) -> crate::Result<SceneDesc> {
    let container::Container {
        raw,
        document,
        buffers,
        folder,
    } = container::open(path, bytes)?;
    let mut ctx = Ctx {
        path,
        folder,
        doc: &document,
        raw: &raw,
        buffers: &buffers,
        scene: SceneDesc {
            source: path.to_path_buf(),
            generator: raw
                .pointer("/asset/generator")
                .and_then(Value::as_str)
                .map(str::to_owned),
            ..Default::default()
        },
        image_cache: HashMap::new(),
        default_material: None,
        degenerate: (0, 0),
    };
    for w in check::check_document(&raw) {
        ctx.warn(w);
    }
    for m in document.materials() {
        let mat = ctx.material(&m)?;
        ctx.scene.materials.push(mat);
    }
    ctx.traverse()?;
    if let Some(w) = degenerate_warning(ctx.degenerate) {
        ctx.warn(w);
    }
    let generator = raw
        .get("asset")
        .and_then(|a| a.get("generator"))
        .and_then(Value::as_str);
    if let Some(w) = crate::scene::emission::blender_warning(generator, &ctx.scene) {
        ctx.warn(w);
    }
    Ok(ctx.scene)
}

/// One load in progress: the opened file and the scene built from it so far.
struct Ctx<'a> {
    path: &'a Path,
    folder: PathBuf,
    doc: &'a gltf::Document,
    raw: &'a Value,
    buffers: &'a [gltf::buffer::Data],
    scene: SceneDesc,
    /// glTF image index → index in `scene.textures`.
    image_cache: HashMap<usize, usize>,
    default_material: Option<usize>,
    /// Dropped triangles: (repeated index, zero area).
    degenerate: (usize, usize),
}

impl Ctx<'_> {
    fn warn(&mut self, msg: impl AsRef<str>) {
        self.scene
            .warnings
            .push(format!("{}: {}", self.path.display(), msg.as_ref()));
    }

    fn err(&self, loc: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::scene_at(self.path, loc, msg)
    }
}
