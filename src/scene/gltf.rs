//! glTF 2.0 (`.gltf`, `.glb`) → [`SceneDesc`](super::SceneDesc).
//!
//! The `gltf` crate parses and validates the document and resolves buffers; everything it
//! reads from user data after that (accessors, indices, images) is read here with explicit
//! bounds checks, because its accessor reader and image import trust the file:
//! * `gltf::accessor::Iter` slices buffer views without checking `count × stride` against
//!   the view length (panics on a short view) — guarded by [`Ctx::accessor_bytes`];
//! * `gltf::import_buffers` percent-decodes relative URIs with `.unwrap()` (panics on a URI
//!   that decodes to invalid UTF-8) — guarded by [`check_buffer_uris`];
//! * `gltf::image::Data::from_source` decodes images of any size — we decode ourselves with
//!   a texel limit ([`super::MAX_TEXTURE_TEXELS`]);
//! * as a last resort the whole loader runs under `catch_unwind`, and a panic becomes
//!   "malformed glTF".
use super::files::{folder_of, resolve_in_folder};
use super::images::{decode_texture, read_image_file};
use super::triangles::{degenerate_warning, keep_triangle};
use super::{
    AlphaMode, Camera, Diffusor, DiffusorSource, Light, Material, Mesh, SceneDesc, Specular,
    TextureRef, TextureSampling, Wrap,
};
use crate::Error;
use glam::{Affine2, Mat2, Mat3, Mat4, Vec2, Vec3};
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Deepest node hierarchy accepted (guards against stack-like blow-ups on hostile files).
const MAX_NODE_DEPTH: usize = 1024;

/// Extensions that may appear in `extensionsRequired`: the ones tonemeter implements.
pub const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] = super::gltf_check::SUPPORTED_EXTENSIONS;

/// Load a glTF or GLB file.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    // Last-resort guard: a panic inside the gltf crate (or an arithmetic edge we missed)
    // must not take the program down. The default panic hook still prints the panic.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load_bytes(path, &bytes))) {
        Ok(r) => r,
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(Error::scene(
                path,
                format!("malformed glTF: the reader failed ({what})"),
            ))
        }
    }
}

/// The JSON text and optional BIN chunk of a GLB, checked by hand so that a truncated or
/// foreign file gets a precise message (the gltf crate's `binary::Error`s are terse).
fn split_glb<'a>(path: &Path, bytes: &'a [u8]) -> crate::Result<(&'a [u8], Option<&'a [u8]>)> {
    let u32_at = |o: usize| -> Option<u32> {
        let b = bytes.get(o..o.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.len() < 12 {
        return Err(Error::scene(
            path,
            format!(
                "truncated GLB: {} bytes, the header alone is 12",
                bytes.len()
            ),
        ));
    }
    if bytes.get(0..4) != Some(b"glTF".as_slice()) {
        return Err(Error::scene(
            path,
            "not a GLB file: wrong magic (expected 'glTF')",
        ));
    }
    let version = u32_at(4).unwrap_or(0);
    if version != 2 {
        return Err(Error::scene(
            path,
            format!("unsupported GLB version {version} (expected 2)"),
        ));
    }
    let total = u32_at(8).unwrap_or(0) as usize;
    if total > bytes.len() {
        return Err(Error::scene(
            path,
            format!(
                "truncated GLB: header says {total} bytes, file has {}",
                bytes.len()
            ),
        ));
    }
    let bytes = &bytes[..total.max(12).min(bytes.len())];
    let chunk = |o: usize| -> crate::Result<Option<(u32, &'a [u8])>> {
        if o >= bytes.len() {
            return Ok(None);
        }
        let (len, ty) = match (u32_at(o), u32_at(o + 4)) {
            (Some(l), Some(t)) => (l as usize, t),
            _ => {
                return Err(Error::scene(
                    path,
                    format!("truncated GLB: chunk header at byte {o} is cut off"),
                ))
            }
        };
        let data = o
            .checked_add(8)
            .and_then(|s| Some((s, s.checked_add(len)?)))
            .and_then(|(s, e)| bytes.get(s..e))
            .ok_or_else(|| Error::scene(path, format!("truncated GLB: chunk at byte {o} claims {len} bytes past the end of the file")))?;
        Ok(Some((ty, data)))
    };
    let json = match chunk(12)? {
        Some((0x4E4F_534A, data)) => data,
        Some(_) => {
            return Err(Error::scene(
                path,
                "malformed GLB: the first chunk is not JSON",
            ))
        }
        None => return Err(Error::scene(path, "truncated GLB: no JSON chunk")),
    };
    let next = (20 + json.len() + 3) & !3;
    let bin = match chunk(next)? {
        Some((0x004E_4942, data)) => Some(data),
        _ => None,
    };
    Ok((json, bin))
}

/// Describe a gltf crate error in plain words.
fn gltf_error(path: &Path, e: gltf::Error) -> Error {
    match e {
        gltf::Error::Validation(errs) => {
            let list: Vec<String> = errs
                .iter()
                .take(5)
                .map(|(p, e)| format!("{p}: {e}"))
                .collect();
            let loc = errs.first().map(|(p, _)| p.to_string()).unwrap_or_default();
            let more = if errs.len() > 5 {
                format!(" (and {} more)", errs.len() - 5)
            } else {
                String::new()
            };
            Error::scene_at(
                path,
                loc,
                format!("invalid glTF: {}{more}", list.join("; ")),
            )
        }
        gltf::Error::Deserialize(e) => Error::scene_at(
            path,
            format!("line {} column {}", e.line(), e.column()),
            format!("invalid glTF JSON structure: {e}"),
        ),
        gltf::Error::Binary(e) => Error::scene(path, format!("malformed GLB: {e:?}")),
        other => Error::scene(path, format!("malformed glTF: {other}")),
    }
}

fn load_bytes(path: &Path, bytes: &[u8]) -> crate::Result<SceneDesc> {
    let is_glb = bytes.starts_with(b"glTF");
    let ext_glb = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json_bytes, _bin) = if is_glb || ext_glb {
        split_glb(path, bytes)?
    } else {
        (bytes, None)
    };
    let raw: Value = serde_json::from_slice(json_bytes).map_err(|e| {
        Error::scene_at(
            path,
            format!("line {} column {}", e.line(), e.column()),
            format!("invalid JSON: {e}"),
        )
    })?;
    if let Some(req) = raw.get("extensionsRequired").and_then(Value::as_array) {
        for ext in req.iter().filter_map(Value::as_str) {
            if !SUPPORTED_REQUIRED_EXTENSIONS.contains(&ext) {
                return Err(Error::scene_at(
                    path,
                    "extensionsRequired",
                    format!(
                        "the file requires glTF extension '{ext}', which tonemeter does not support{}",
                        super::gltf_check::required_hint(ext)
                    ),
                ));
            }
        }
    }
    check_primitive_accessors(path, &raw)?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice(bytes).map_err(|e| gltf_error(path, e))?;
    let folder = folder_of(path);
    check_buffer_uris(path, &folder, &document)?;
    let buffers = gltf::import_buffers(&document, Some(&folder), blob).map_err(|e| match e {
        gltf::Error::Io(io) => Error::scene(path, format!("cannot read a buffer file: {io}")),
        gltf::Error::BufferLength {
            buffer,
            expected,
            actual,
        } => Error::scene_at(
            path,
            format!("buffers[{buffer}]"),
            format!("buffer is too short: byteLength {expected} but only {actual} bytes"),
        ),
        gltf::Error::MissingBlob => Error::scene_at(
            path,
            "buffers[0]",
            "buffer refers to the GLB BIN chunk, which is missing",
        ),
        other => Error::scene(path, format!("cannot load buffers: {other}")),
    })?;
    let mut ctx = Ctx {
        path,
        folder,
        doc: &document,
        raw: &raw,
        buffers: &buffers,
        scene: SceneDesc {
            source: path.to_path_buf(),
            ..Default::default()
        },
        image_cache: HashMap::new(),
        default_material: None,
        degenerate: (0, 0),
    };
    for w in super::gltf_check::check_document(&raw) {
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
    Ok(ctx.scene)
}

/// Check that every primitive's attribute and index accessors exist, before the gltf crate
/// validates: gltf-json 1.4.1's `primitive_validate_hook` indexes `root.accessors` with the
/// POSITION index unchecked and panics on an out-of-range one.
fn check_primitive_accessors(path: &Path, raw: &Value) -> crate::Result<()> {
    let n = raw
        .get("accessors")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let meshes = raw
        .get("meshes")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    for (mi, m) in meshes.iter().enumerate() {
        let prims = m
            .get("primitives")
            .and_then(Value::as_array)
            .map(Vec::as_slice)
            .unwrap_or(&[]);
        for (pi, p) in prims.iter().enumerate() {
            let attrs = p
                .get("attributes")
                .and_then(Value::as_object)
                .into_iter()
                .flatten();
            let refs = attrs
                .map(|(k, v)| (format!("attributes.{k}"), v))
                .chain(p.get("indices").map(|v| ("indices".to_string(), v)));
            for (what, v) in refs {
                if let Some(i) = v.as_u64().filter(|&i| i >= n as u64) {
                    return Err(Error::scene_at(
                        path,
                        format!("meshes[{mi}].primitives[{pi}].{what}"),
                        format!("accessor index {i} out of range (the file has {n} accessors)"),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Check external buffer URIs before `gltf::import_buffers` sees them: it panics on a URI
/// whose percent-decoding is not UTF-8, and it would read files outside the scene folder.
fn check_buffer_uris(path: &Path, folder: &Path, doc: &gltf::Document) -> crate::Result<()> {
    for b in doc.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if uri.starts_with("data:") {
                continue;
            }
            let loc = format!("buffers[{}]", b.index());
            let rel = percent_decode(uri)
                .map_err(|m| Error::scene_at(path, &loc, format!("buffer URI '{uri}': {m}")))?;
            resolve_in_folder(folder, &rel)
                .map_err(|m| Error::scene_at(path, &loc, format!("buffer file '{rel}' {m}")))?;
        }
    }
    Ok(())
}

/// Decode `%XX` escapes of a URI reference.
pub(crate) fn percent_decode(uri: &str) -> Result<String, String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(v) => out.push(v),
                None => return Err("bad percent escape".into()),
            }
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "percent-decodes to invalid UTF-8".into())
}



/// `KHR_texture_transform` as an affine map of texture coordinates, uv' = T·R·S·uv. The
/// rotation turns the UVs counter-clockwise as seen in UV space, whose V axis points down
/// (the extension's text and its example, "offset [0, 1], rotation π/2, scale ½ uses the
/// lower left quadrant rotated clockwise", and the implementations it lists): u' = cos·u
/// + sin·v, v' = −sin·u + cos·v. (The GLSL listing's column-major matrix is the transpose,
/// which contradicts its own example.)
fn uv_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Affine2 {
    let (s, c) = rotation.sin_cos();
    let rs = Mat2::from_cols(
        Vec2::new(c, -s) * scale[0],
        Vec2::new(s, c) * scale[1],
    );
    Affine2::from_mat2_translation(rs, Vec2::from_array(offset))
}

/// Decode a standard or URL-safe base64 string (padding optional).
pub(crate) fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}


/// A primitive's geometry in its own coordinates, for tangent generation.
struct LocalGeometry<'p> {
    positions: &'p [[f32; 3]],
    /// Present when the primitive's normals are used.
    normals: Option<&'p [[f32; 3]]>,
    /// Its node's world transform, and whether it mirrors.
    world: &'p Mat4,
    flip: bool,
}

/// [`mikktspace::Geometry`] over a primitive's triangles; collects the tangent of every
/// corner (xyz, w = handedness).
struct MikkGeometry<'p> {
    faces: &'p [[u32; 3]],
    positions: &'p [[f32; 3]],
    normals: Option<&'p [[f32; 3]]>,
    uvs: &'p [Vec2],
    tangents: Vec<[[f32; 4]; 3]>,
}

impl MikkGeometry<'_> {
    fn corner(&self, face: usize, vert: usize) -> usize {
        self.faces.get(face).map_or(0, |f| f[vert.min(2)] as usize)
    }
}

impl mikktspace::Geometry for MikkGeometry<'_> {
    fn num_faces(&self) -> usize {
        self.faces.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions
            .get(self.corner(face, vert))
            .copied()
            .unwrap_or_default()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        match self.normals {
            Some(n) => Vec3::from_array(n.get(self.corner(face, vert)).copied().unwrap_or_default())
                .normalize_or_zero()
                .to_array(),
            // Flat shading: the face's normal.
            None => {
                let p = |k| Vec3::from_array(self.position(face, k));
                (p(1) - p(0)).cross(p(2) - p(0)).normalize_or_zero().to_array()
            }
        }
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let uv = self
            .uvs
            .get(self.corner(face, vert))
            .copied()
            .unwrap_or_default();
        [uv.x, 1.0 - uv.y]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        if let Some(f) = self.tangents.get_mut(face) {
            f[vert.min(2)] = tangent;
        }
    }
}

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

/// One element type of an accessor as far as we read it.
#[derive(Clone, Copy)]
struct Layout {
    comp_size: usize,
    ncomp: usize,
}

impl<'a> Ctx<'a> {
    fn warn(&mut self, msg: impl AsRef<str>) {
        self.scene
            .warnings
            .push(format!("{}: {}", self.path.display(), msg.as_ref()));
    }

    fn err(&self, loc: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::scene_at(self.path, loc, msg)
    }

    // ---------------------------------------------------------------- accessors

    /// The bytes of an accessor plus its stride, after checking that every element lies
    /// inside its buffer view and the view inside its buffer (the gltf crate does not).
    fn accessor_bytes(
        &self,
        acc: &gltf::Accessor,
        lay: Layout,
        loc: &str,
    ) -> crate::Result<(&'a [u8], usize)> {
        let ai = acc.index();
        let loc = format!("{loc} (accessors[{ai}])");
        if acc.sparse().is_some() {
            return Err(self.err(loc, "sparse accessors are not supported"));
        }
        let view = acc
            .view()
            .ok_or_else(|| self.err(&loc, "accessor has no bufferView"))?;
        let data: &'a [u8] = self
            .buffers
            .get(view.buffer().index())
            .map(|d| &d.0[..])
            .ok_or_else(|| self.err(&loc, "buffer index out of range"))?;
        let elem = lay.comp_size * lay.ncomp;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(
                &loc,
                format!("byteStride {stride} is smaller than the element size {elem}"),
            ));
        }
        let view_bytes = view
            .offset()
            .checked_add(view.length())
            .and_then(|end| data.get(view.offset()..end))
            .ok_or_else(|| {
                self.err(
                    &loc,
                    format!("bufferViews[{}] (offset {}, length {}) runs past the end of its buffer ({} bytes)", view.index(), view.offset(), view.length(), data.len()),
                )
            })?;
        let count = acc.count();
        let need = if count == 0 {
            Some(acc.offset())
        } else {
            (count - 1)
                .checked_mul(stride)
                .and_then(|n| n.checked_add(elem))
                .and_then(|n| n.checked_add(acc.offset()))
        };
        match need {
            Some(n) if n <= view_bytes.len() => Ok((&view_bytes[acc.offset().min(view_bytes.len())..], stride)),
            _ => Err(self.err(
                loc,
                format!("accessor needs {count} elements × stride {stride} from offset {} but bufferViews[{}] has only {} bytes", acc.offset(), view.index(), view_bytes.len()),
            )),
        }
    }

    /// Read a float accessor (or a normalized integer one if `allow_norm`) with `n` components.
    fn read_floats<const N: usize>(
        &self,
        acc: &gltf::Accessor,
        allow_norm: bool,
        loc: &str,
    ) -> crate::Result<Vec<[f32; N]>> {
        use gltf::accessor::{DataType, Dimensions};
        let dims_ok = matches!(
            (acc.dimensions(), N),
            (Dimensions::Vec2, 2)
                | (Dimensions::Vec3, 3)
                | (Dimensions::Vec4, 4)
                | (Dimensions::Scalar, 1)
        );
        if !dims_ok {
            return Err(self.err(
                format!("{loc} (accessors[{}])", acc.index()),
                format!(
                    "expected a {N}-component accessor, found {:?}",
                    acc.dimensions()
                ),
            ));
        }
        let dt = acc.data_type();
        let comp_size = match dt {
            DataType::F32 => 4,
            DataType::U8 | DataType::I8 if allow_norm && acc.normalized() => 1,
            DataType::U16 | DataType::I16 if allow_norm && acc.normalized() => 2,
            _ => {
                return Err(self.err(
                    format!("{loc} (accessors[{}])", acc.index()),
                    format!("component type {dt:?}{} is not supported here (KHR_mesh_quantization is not supported)", if acc.normalized() { " normalized" } else { "" }),
                ))
            }
        };
        let (bytes, stride) = self.accessor_bytes(
            acc,
            Layout {
                comp_size,
                ncomp: N,
            },
            loc,
        )?;
        let mut out = Vec::with_capacity(acc.count());
        for i in 0..acc.count() {
            let mut v = [0f32; N];
            for (c, slot) in v.iter_mut().enumerate() {
                let o = i * stride + c * comp_size;
                let b = bytes
                    .get(o..o + comp_size)
                    .unwrap_or(&[0, 0, 0, 0][..comp_size]);
                *slot = match dt {
                    DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    DataType::U8 => f32::from(b[0]) / 255.0,
                    DataType::I8 => (f32::from(b[0] as i8) / 127.0).max(-1.0),
                    DataType::U16 => f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
                    _ => (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0),
                };
            }
            out.push(v);
        }
        Ok(out)
    }

    fn read_indices(&self, acc: &gltf::Accessor, loc: &str) -> crate::Result<Vec<u32>> {
        use gltf::accessor::{DataType, Dimensions};
        let comp_size = match (acc.dimensions(), acc.data_type()) {
            (Dimensions::Scalar, DataType::U8) => 1,
            (Dimensions::Scalar, DataType::U16) => 2,
            (Dimensions::Scalar, DataType::U32) => 4,
            (d, t) => {
                return Err(self.err(
                    format!("{loc} (accessors[{}])", acc.index()),
                    format!("indices must be scalar u8/u16/u32, found {d:?} {t:?}"),
                ))
            }
        };
        let (bytes, stride) = self.accessor_bytes(
            acc,
            Layout {
                comp_size,
                ncomp: 1,
            },
            loc,
        )?;
        let mut out = Vec::with_capacity(acc.count());
        for i in 0..acc.count() {
            let o = i * stride;
            let v = match bytes.get(o..o + comp_size) {
                Some([a]) => u32::from(*a),
                Some([a, b]) => u32::from(u16::from_le_bytes([*a, *b])),
                Some([a, b, c, d]) => u32::from_le_bytes([*a, *b, *c, *d]),
                _ => return Err(self.err(loc, "index data cut off")),
            };
            out.push(v);
        }
        Ok(out)
    }

    // ---------------------------------------------------------------- materials

    fn material(&mut self, m: &gltf::Material) -> crate::Result<Material> {
        let idx = m.index().unwrap_or(0);
        let name = m
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("material{idx}"));
        let loc = format!("materials[{idx}]");
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let emissive = m.emissive_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = emissive.map(|c| c * strength);
        let mr = [pbr.metallic_factor(), pbr.roughness_factor()];
        let ior = m.ior().unwrap_or(1.5);
        let spec = m.specular();
        let specular_factor = spec.as_ref().map_or(1.0, |s| s.specular_factor());
        let specular_color = spec.as_ref().map_or([1.0; 3], |s| s.specular_color_factor());
        let transmission = m.transmission();
        let transmission_factor = transmission
            .as_ref()
            .map_or(0.0, |t| t.transmission_factor());
        if bc
            .iter()
            .chain(emission.iter())
            .chain(mr.iter())
            .chain(specular_color.iter())
            .chain([specular_factor, transmission_factor].iter())
            .any(|v| !v.is_finite() || *v < 0.0)
        {
            return Err(self.err(
                loc,
                format!("material '{name}': factors must be finite and non-negative"),
            ));
        }
        if !(ior == 0.0 || (ior >= 1.0 && ior.is_finite())) {
            return Err(self.err(
                format!("{loc}.extensions.KHR_materials_ior.ior"),
                format!("material '{name}': ior must be at least 1 (or 0), got {ior}"),
            ));
        }
        let mut mat = Material {
            name: name.clone(),
            base_color: [bc[0], bc[1], bc[2]],
            base_color_texture: None,
            metallic: pbr.metallic_factor().min(1.0),
            roughness: pbr.roughness_factor().min(1.0),
            metallic_roughness_texture: None,
            specular: Specular::Dielectric {
                ior,
                factor: specular_factor.min(1.0),
                color: specular_color,
            },
            specular_texture: None,
            specular_color_texture: None,
            transmission: transmission_factor.min(1.0),
            transmission_texture: None,
            thin_walled: true,
            emission_cd_m2: emission,
            emission_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            double_sided: m.double_sided(),
            alpha_mode: AlphaMode::Opaque,
            alpha: bc[3].min(1.0),
        };
        if let Some(t) = pbr.base_color_texture() {
            mat.base_color_texture = Some(self.texture(&t, &name, "baseColorTexture")?);
        }
        if let Some(t) = m.emissive_texture() {
            mat.emission_texture = Some(self.texture(&t, &name, "emissiveTexture")?);
        }
        if let Some(t) = pbr.metallic_roughness_texture() {
            mat.metallic_roughness_texture =
                Some(self.texture(&t, &name, "metallicRoughnessTexture")?);
        }
        if let Some(s) = &spec {
            if let Some(t) = s.specular_texture() {
                mat.specular_texture = Some(self.texture(&t, &name, "specularTexture")?);
            }
            if let Some(t) = s.specular_color_texture() {
                mat.specular_color_texture =
                    Some(self.texture(&t, &name, "specularColorTexture")?);
            }
        }
        if let Some(t) = transmission.as_ref().and_then(|t| t.transmission_texture()) {
            mat.transmission_texture = Some(self.texture(&t, &name, "transmissionTexture")?);
        }
        if let Some(t) = m.normal_texture() {
            mat.normal_scale = t.scale();
            mat.normal_texture = Some(self.normal_texture(idx, &t, &name)?);
        }
        mat.alpha_mode = self.alpha_mode(m, &loc, &name)?;
        // KHR_materials_volume: a thickness above zero makes the mesh the boundary of a
        // volume, whose surfaces refract with the material's ior; zero (or no extension)
        // is a thin wall. (The thickness itself only serves rasterisers, which cannot
        // trace the volume: a path tracer meets the far surface.)
        mat.thin_walled = !m.volume().is_some_and(|v| v.thickness_factor() > 0.0);
        Ok(mat)
    }

    fn default_material(&mut self) -> usize {
        if let Some(i) = self.default_material {
            return i;
        }
        // glTF 2.0 spec defaults: baseColorFactor [1,1,1,1], metallicFactor 1, roughnessFactor 1.
        self.scene.materials.push(Material {
            name: "default".into(),
            base_color: [1.0; 3],
            metallic: 1.0,
            roughness: 1.0,
            ..Material::default()
        });
        let i = self.scene.materials.len() - 1;
        self.default_material = Some(i);
        i
    }

    /// glTF `alphaMode` and `alphaCutoff` of material `m`.
    fn alpha_mode(&self, m: &gltf::Material, loc: &str, name: &str) -> crate::Result<AlphaMode> {
        Ok(match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            gltf::material::AlphaMode::Mask => {
                let cutoff = m.alpha_cutoff().unwrap_or(0.5);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(self.err(
                        format!("{loc}.alphaCutoff"),
                        format!("material '{name}': alphaCutoff must be a non-negative number, got {cutoff}"),
                    ));
                }
                AlphaMode::Mask(cutoff)
            }
        })
    }

    /// A material's `normalTexture` (the gltf crate reads no extensions on it, so its
    /// `KHR_texture_transform` comes from the JSON).
    fn normal_texture(
        &mut self,
        material: usize,
        t: &gltf::material::NormalTexture,
        mat: &str,
    ) -> crate::Result<TextureRef> {
        let slot = "normalTexture";
        let ext = self
            .raw
            .get("materials")
            .and_then(|ms| ms.get(material))
            .and_then(|m| m.get(slot))
            .and_then(|n| n.get("extensions"))
            .and_then(|x| x.get("KHR_texture_transform"));
        let transform = match ext {
            None => None,
            Some(v) => {
                let tt: gltf::json::extensions::texture::TextureTransform =
                    serde_json::from_value(v.clone()).map_err(|e| {
                        self.err(
                            format!("materials[{material}].{slot}.extensions.KHR_texture_transform"),
                            format!("material '{mat}': {e}"),
                        )
                    })?;
                Some((tt.offset.0, tt.rotation.0, tt.scale.0, tt.tex_coord))
            }
        };
        self.texture_ref(t.texture(), t.tex_coord(), transform, mat, slot)
    }

    fn texture(
        &mut self,
        info: &gltf::texture::Info,
        mat: &str,
        slot: &str,
    ) -> crate::Result<TextureRef> {
        let transform = info
            .texture_transform()
            .map(|t| (t.offset(), t.rotation(), t.scale(), t.tex_coord()));
        self.texture_ref(info.texture(), info.tex_coord(), transform, mat, slot)
    }

    /// The reference of one material slot to `texture`: its image (decoded once per
    /// image), its sampler, and its `KHR_texture_transform` (offset, rotation, scale,
    /// texCoord override).
    fn texture_ref(
        &mut self,
        texture: gltf::Texture,
        tex_coord: u32,
        transform: Option<([f32; 2], f32, [f32; 2], Option<u32>)>,
        mat: &str,
        slot: &str,
    ) -> crate::Result<TextureRef> {
        let tex_coord = transform.and_then(|t| t.3).unwrap_or(tex_coord);
        if tex_coord != 0 {
            self.warn(format!(
                "material '{mat}' {slot}: TEXCOORD_{tex_coord} not supported, TEXCOORD_0 used"
            ));
        }
        let transform = match transform {
            None => None,
            Some((offset, rotation, scale, _)) => {
                if !offset.iter().chain(&scale).chain([&rotation]).all(|v| v.is_finite()) {
                    return Err(self.err(
                        format!("textures[{}]", texture.index()),
                        format!("material '{mat}' {slot}: KHR_texture_transform values must be finite"),
                    ));
                }
                Some(uv_transform(offset, rotation, scale))
            }
        };
        let sampler = texture.sampler();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        };
        let sampling = TextureSampling {
            wrap_s: wrap(sampler.wrap_s()),
            wrap_t: wrap(sampler.wrap_t()),
            nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
        };
        let reference = |t: usize| TextureRef {
            texture: t,
            sampling,
            transform,
        };
        let image = texture.source();
        let ii = image.index();
        if let Some(&t) = self.image_cache.get(&ii) {
            return Ok(reference(t));
        }
        let loc = format!("images[{ii}]");
        let what = format!("{slot} of material '{mat}'");
        let (bytes, name): (std::borrow::Cow<'a, [u8]>, String) = match image.source() {
            gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => {
                let payload = uri.split_once(";base64,").map(|(_, p)| p);
                let data = payload.and_then(base64_decode).ok_or_else(|| {
                    self.err(&loc, format!("image data URI for {what} is not base64"))
                })?;
                (data.into(), loc.clone())
            }
            gltf::image::Source::Uri { uri, .. } => {
                let rel = percent_decode(uri)
                    .map_err(|m| self.err(&loc, format!("texture URI '{uri}' ({what}): {m}")))?;
                let data =
                    read_image_file(&self.folder, &rel, &what).map_err(|m| self.err(&loc, m))?;
                (data.into(), rel)
            }
            gltf::image::Source::View { view, .. } => {
                let data = self
                    .buffers
                    .get(view.buffer().index())
                    .and_then(|d| {
                        d.0.get(view.offset()..view.offset().checked_add(view.length())?)
                    })
                    .ok_or_else(|| {
                        self.err(
                            &loc,
                            format!(
                                "image bufferViews[{}] ({what}) runs past the end of its buffer",
                                view.index()
                            ),
                        )
                    })?;
                (
                    data.into(),
                    image
                        .name()
                        .map(str::to_string)
                        .unwrap_or_else(|| loc.clone()),
                )
            }
        };
        let tex = decode_texture(&bytes, name, &what).map_err(|m| self.err(&loc, m))?;
        self.scene.textures.push(tex);
        let t = self.scene.textures.len() - 1;
        self.image_cache.insert(ii, t);
        Ok(reference(t))
    }

    // ---------------------------------------------------------------- nodes

    fn traverse(&mut self) -> crate::Result<()> {
        let doc = self.doc;
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        let roots: Vec<gltf::Node> = match &scene {
            Some(s) => s.nodes().collect(),
            None => {
                let mut is_child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        if let Some(slot) = is_child.get_mut(c.index()) {
                            *slot = true;
                        }
                    }
                }
                if doc.nodes().len() > 0 {
                    self.warn("the file has no scene; rendering all root nodes");
                }
                doc.nodes()
                    .filter(|n| !is_child.get(n.index()).copied().unwrap_or(false))
                    .collect()
            }
        };
        if let Some(s) = &scene {
            self.scene_extras(s.index())?;
        }
        let mut visited = vec![false; doc.nodes().len()];
        let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY, 0))
            .collect();
        while let Some((node, parent, depth)) = stack.pop() {
            let ni = node.index();
            let loc = format!("nodes[{ni}]");
            match visited.get_mut(ni) {
                Some(v) if !*v => *v = true,
                _ => {
                    return Err(self.err(
                        loc,
                        "node is reached twice (a cycle, or a node with two parents)",
                    ))
                }
            }
            if depth > MAX_NODE_DEPTH {
                return Err(self.err(loc, format!("node hierarchy deeper than {MAX_NODE_DEPTH}")));
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            if !local.is_finite() {
                return Err(self.err(loc, "transform is NaN or infinite"));
            }
            let world = parent * local;
            self.node(&node, &world)?;
            let children: Vec<gltf::Node> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world, depth + 1));
            }
        }
        Ok(())
    }

    fn node(&mut self, node: &gltf::Node, world: &Mat4) -> crate::Result<()> {
        let ni = node.index();
        if let Some(mesh) = node.mesh() {
            let det = world.determinant();
            if det == 0.0 || !det.is_finite() {
                self.warn(format!(
                    "nodes[{ni}]: transform is singular; mesh {} skipped",
                    mesh.index()
                ));
            } else {
                for prim in mesh.primitives() {
                    if let Some(m) = self.primitive(&mesh, &prim, world, det < 0.0)? {
                        self.scene.meshes.push(m);
                    }
                }
            }
        }
        let origin = world.transform_point3(Vec3::ZERO);
        let minus_z = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        if let Some(light) = node.light() {
            self.light(node, &light, origin, minus_z)?;
        }
        if let Some(cam) = node.camera() {
            self.camera(node, &cam, world);
        }
        self.diffusor(node, world, origin)?;
        Ok(())
    }

    fn light(
        &mut self,
        node: &gltf::Node,
        light: &gltf::khr_lights_punctual::Light,
        origin: Vec3,
        dir: Vec3,
    ) -> crate::Result<()> {
        use gltf::khr_lights_punctual::Kind;
        let li = light.index();
        let loc = format!("extensions.KHR_lights_punctual.lights[{li}]");
        let name = light
            .name()
            .or(node.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("light{}", self.scene.lights.len()));
        let c = light.color();
        let i = light.intensity();
        if !i.is_finite() || i < 0.0 || c.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(self.err(
                loc,
                format!("light '{name}': intensity and color must be finite and non-negative"),
            ));
        }
        if dir == Vec3::ZERO && !matches!(light.kind(), Kind::Point) {
            return Err(self.err(
                format!("nodes[{}]", node.index()),
                format!("light '{name}': the node's transform gives no direction"),
            ));
        }
        let v = c.map(|x| x * i);
        if light.range().is_some_and(f32::is_finite) {
            self.warn(format!(
                "{loc} '{name}': range ignored (lights fall off with the inverse square law only)"
            ));
        }
        let l = match light.kind() {
            Kind::Point => Light::Point {
                name,
                position: origin,
                intensity_cd: v,
            },
            Kind::Directional => Light::Directional {
                name,
                direction: dir,
                illuminance_lux: v,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                // The extension requires 0 ≤ inner < outer ≤ π/2; the gltf crate does not check.
                let ok = inner_cone_angle >= 0.0
                    && inner_cone_angle < outer_cone_angle
                    && outer_cone_angle <= std::f32::consts::FRAC_PI_2 + 1e-6;
                if !ok {
                    return Err(self.err(
                        loc,
                        format!("spot light '{name}': need 0 ≤ innerConeAngle < outerConeAngle ≤ π/2, got {inner_cone_angle} and {outer_cone_angle}"),
                    ));
                }
                Light::Spot {
                    name,
                    position: origin,
                    direction: dir,
                    intensity_cd: v,
                    inner_cone_rad: inner_cone_angle,
                    outer_cone_rad: outer_cone_angle,
                }
            }
        };
        self.scene.lights.push(l);
        Ok(())
    }

    fn camera(&mut self, node: &gltf::Node, cam: &gltf::Camera, world: &Mat4) {
        let name = cam
            .name()
            .or(node.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("camera{}", self.scene.cameras.len()));
        match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let (_s, r, t) = world.to_scale_rotation_translation();
                let yfov = p.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    self.warn(format!(
                        "cameras[{}] '{name}': yfov {yfov} out of range; camera skipped",
                        cam.index()
                    ));
                    return;
                }
                let aspect = p.aspect_ratio().filter(|a| a.is_finite() && *a > 0.0);
                self.scene.cameras.push(Camera {
                    name,
                    world_from_camera: Mat4::from_rotation_translation(r.normalize(), t),
                    yfov_rad: yfov,
                    aspect_ratio: aspect,
                });
            }
            gltf::camera::Projection::Orthographic(_) => {
                self.warn(format!(
                    "cameras[{}] '{name}': orthographic cameras are not supported; skipped",
                    cam.index()
                ));
            }
        }
    }

    fn diffusor(&mut self, node: &gltf::Node, world: &Mat4, origin: Vec3) -> crate::Result<()> {
        let Some(raw) = node.extras() else {
            return Ok(());
        };
        let Ok(extras) = serde_json::from_str::<Value>(raw.get()) else {
            return Ok(());
        };
        let Some(d) = extras.get("diffusor") else {
            return Ok(());
        };
        let loc = format!("nodes[{}].extras.diffusor", node.index());
        let nd = self.scene.diffusors.len();
        let default_name = || {
            node.name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("diffusor{nd}"))
        };
        let y_axis = world.transform_vector3(Vec3::Y).normalize_or_zero();
        let (name, normal) = match d {
            Value::Bool(false) => return Ok(()),
            Value::Bool(true) => (default_name(), y_axis),
            Value::Object(o) => {
                const KEYS: &[&str] = &["name", "normal"];
                for k in o.keys().filter(|k| !KEYS.contains(&k.as_str())) {
                    self.warn(format!(
                        "{loc}.{k}: unknown key ignored{}",
                        super::names::hint(k, KEYS)
                    ));
                }
                let name = match o.get("name") {
                    None => default_name(),
                    Some(Value::String(s)) => s.clone(),
                    Some(_) => return Err(self.err(loc, "'name' must be a string")),
                };
                let normal = match o.get("normal") {
                    None => y_axis,
                    Some(v) => {
                        let arr = v.as_array().filter(|a| a.len() == 3).and_then(|a| {
                            a.iter()
                                .map(|x| x.as_f64().map(|f| f as f32))
                                .collect::<Option<Vec<f32>>>()
                        });
                        let Some(a) = arr else {
                            return Err(self.err(loc, "'normal' must be an array of 3 numbers"));
                        };
                        Vec3::new(a[0], a[1], a[2]).normalize_or_zero()
                    }
                };
                (name, normal)
            }
            _ => {
                return Err(self.err(
                    loc,
                    "must be true, false or an object {\"name\": ..., \"normal\": [x, y, z]}",
                ))
            }
        };
        if normal == Vec3::ZERO || !normal.is_finite() {
            return Err(self.err(
                loc,
                format!("diffusor '{name}': normal is zero or not finite"),
            ));
        }
        self.scene.diffusors.push(Diffusor {
            name,
            position: origin,
            normal,
            source: DiffusorSource::Gltf,
        });
        Ok(())
    }

    fn scene_extras(&mut self, si: usize) -> crate::Result<()> {
        let Some(tm) = self
            .raw
            .get("scenes")
            .and_then(|s| s.get(si))
            .and_then(|s| s.get("extras"))
            .and_then(|e| e.get("tonemeter"))
        else {
            return Ok(());
        };
        let loc = format!("scenes[{si}].extras.tonemeter");
        let Some(obj) = tm.as_object() else {
            return Err(self.err(loc, "must be an object"));
        };
        const KEYS: &[&str] = &["sky_luminance_cd_m2", "sky_color"];
        for k in obj.keys().filter(|k| !KEYS.contains(&k.as_str())) {
            self.warn(format!(
                "{loc}.{k}: unknown key ignored{}",
                super::names::hint(k, KEYS)
            ));
        }
        let color = match obj.get("sky_color") {
            None => [1.0; 3],
            Some(v) => match v.as_array().filter(|a| a.len() == 3).and_then(|a| {
                a.iter()
                    .map(|x| x.as_f64().map(|f| f as f32))
                    .collect::<Option<Vec<f32>>>()
            }) {
                Some(c) if c.iter().all(|x| x.is_finite() && *x >= 0.0) => [c[0], c[1], c[2]],
                _ => return Err(self.err(loc, "'sky_color' must be 3 non-negative numbers")),
            },
        };
        match obj
            .get("sky_luminance_cd_m2")
            .map(|v| v.as_f64().map(|f| f as f32))
        {
            None => {
                if obj.contains_key("sky_color") {
                    self.warn(format!(
                        "{loc}: sky_color without sky_luminance_cd_m2 ignored"
                    ));
                }
            }
            Some(Some(l)) if l.is_finite() && l >= 0.0 => {
                self.scene.sky_cd_m2 = Some(crate::color::with_luminance(color, l))
            }
            Some(_) => {
                return Err(self.err(loc, "'sky_luminance_cd_m2' must be a non-negative number"))
            }
        }
        Ok(())
    }

    // ---------------------------------------------------------------- primitives

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        world: &Mat4,
        flip: bool,
    ) -> crate::Result<Option<Mesh>> {
        use gltf::mesh::Mode;
        let loc = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warn(format!(
                "{loc}: mode {mode:?} is not triangles; primitive skipped"
            ));
            return Ok(None);
        }
        let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
            return Err(self.err(loc, "primitive has no POSITION attribute"));
        };
        let local_pos =
            self.read_floats::<3>(&pos_acc, false, &format!("{loc}.attributes.POSITION"))?;
        let n = local_pos.len();
        if let Some(v) = local_pos
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(self.err(
                format!("{loc}.attributes.POSITION"),
                format!("vertex {v} position is NaN or infinite"),
            ));
        }
        let positions: Vec<Vec3> = local_pos
            .iter()
            .map(|p| world.transform_point3(Vec3::from_array(*p)))
            .collect();
        let mut local_normals = None;
        let normals = match prim.get(&gltf::Semantic::Normals) {
            None => None,
            Some(acc) => {
                let nl = self.read_floats::<3>(&acc, false, &format!("{loc}.attributes.NORMAL"))?;
                if nl.len() != n {
                    return Err(self.err(
                        format!("{loc}.attributes.NORMAL"),
                        format!("{} normals for {n} vertices", nl.len()),
                    ));
                }
                let nm = Mat3::from_mat4(*world).inverse().transpose();
                let out: Vec<Vec3> = nl
                    .iter()
                    .map(|v| (nm * Vec3::from_array(*v)).normalize_or_zero())
                    .collect();
                if out.iter().any(|v| *v == Vec3::ZERO || !v.is_finite()) {
                    self.warn(format!(
                        "{loc}: zero or non-finite normals; flat shading used"
                    ));
                    None
                } else {
                    local_normals = Some(nl);
                    Some(out)
                }
            }
        };
        let uvs = match prim.get(&gltf::Semantic::TexCoords(0)) {
            None => None,
            Some(acc) => {
                let t =
                    self.read_floats::<2>(&acc, true, &format!("{loc}.attributes.TEXCOORD_0"))?;
                if t.len() != n {
                    return Err(self.err(
                        format!("{loc}.attributes.TEXCOORD_0"),
                        format!("{} texture coordinates for {n} vertices", t.len()),
                    ));
                }
                if t.iter().any(|v| !v[0].is_finite() || !v[1].is_finite()) {
                    return Err(self.err(
                        format!("{loc}.attributes.TEXCOORD_0"),
                        "texture coordinate is NaN or infinite",
                    ));
                }
                Some(t.into_iter().map(Vec2::from_array).collect())
            }
        };
        let colors = match prim.get(&gltf::Semantic::Colors(0)) {
            None => None,
            Some(acc) => Some(self.vertex_colors(&acc, n, &format!("{loc}.attributes.COLOR_0"))?),
        };
        let flat: Vec<u32> = match prim.indices() {
            Some(acc) => self.read_indices(&acc, &format!("{loc}.indices"))?,
            None => (0..n as u32).collect(),
        };
        if let Some(bad) = flat.iter().find(|&&i| i as usize >= n) {
            return Err(self.err(
                format!("{loc}.indices"),
                format!("triangle index {bad} ≥ vertex count {n}"),
            ));
        }
        let tris: Vec<[u32; 3]> = match mode {
            Mode::TriangleStrip => (0..flat.len().saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [flat[i], flat[i + 1], flat[i + 2]]
                    } else {
                        [flat[i + 1], flat[i], flat[i + 2]]
                    }
                })
                .collect(),
            Mode::TriangleFan => (1..flat.len().saturating_sub(1))
                .map(|i| [flat[0], flat[i], flat[i + 1]])
                .collect(),
            _ => {
                if !flat.len().is_multiple_of(3) {
                    self.warn(format!(
                        "{loc}: index count {} is not a multiple of 3; the rest is ignored",
                        flat.len()
                    ));
                }
                flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
        };
        let mut indices = Vec::with_capacity(tris.len());
        for t in tris {
            let [a, b, c] = t;
            if !keep_triangle(&positions, t, &mut self.degenerate) {
                continue;
            }
            // A mirroring transform turns CCW into CW: swap to keep the front face.
            indices.push(if flip { [a, c, b] } else { [a, b, c] });
        }
        if indices.is_empty() {
            return Ok(None);
        }
        let material = match prim.material().index() {
            Some(i) if i < self.scene.materials.len() => i,
            Some(i) => {
                return Err(self.err(
                    format!("{loc}.material"),
                    format!("material index {i} out of range"),
                ))
            }
            None => self.default_material(),
        };
        let name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("mesh{}", mesh.index()));
        let mut out = Mesh {
            name,
            positions,
            normals,
            uvs,
            colors,
            tangents: None,
            indices,
            material,
        };
        if self.scene.materials[material].normal_texture.is_some() {
            let local = LocalGeometry {
                positions: &local_pos,
                normals: local_normals.as_deref(),
                world,
                flip,
            };
            self.tangents(prim, &loc, &mut out, &local)?;
        }
        Ok(Some(out))
    }

    /// `COLOR_0` as linear RGBA (vec3 or vec4; float or normalized unsigned byte/short).
    fn vertex_colors(
        &mut self,
        acc: &gltf::Accessor,
        n: usize,
        loc: &str,
    ) -> crate::Result<Vec<[f32; 4]>> {
        use gltf::accessor::{DataType, Dimensions};
        if matches!(acc.data_type(), DataType::I8 | DataType::I16) {
            return Err(self.err(
                format!("{loc} (accessors[{}])", acc.index()),
                "vertex colours must be float or normalized unsigned byte/short",
            ));
        }
        let colors: Vec<[f32; 4]> = match acc.dimensions() {
            Dimensions::Vec3 => self
                .read_floats::<3>(acc, true, loc)?
                .into_iter()
                .map(|[r, g, b]| [r, g, b, 1.0])
                .collect(),
            _ => self.read_floats::<4>(acc, true, loc)?,
        };
        if colors.len() != n {
            return Err(self.err(loc, format!("{} colours for {n} vertices", colors.len())));
        }
        if let Some(v) = colors
            .iter()
            .position(|c| !c.iter().all(|x| x.is_finite() && *x >= 0.0))
        {
            return Err(self.err(
                loc,
                format!("vertex {v} colour is negative, NaN or infinite"),
            ));
        }
        Ok(colors)
    }

    /// World-space tangents of a mesh whose material has a normal texture: the
    /// primitive's `TANGENT`, else MikkTSpace's (the tangent space glTF specifies for
    /// normal textures when the file has none). MikkTSpace runs on the primitive's own
    /// coordinates and winding, with V flipped so that its bitangent points up in the
    /// image, which is glTF's +Y of a normal texel; it may split vertices whose faces
    /// disagree on the tangent.
    fn tangents(
        &mut self,
        prim: &gltf::Primitive,
        loc: &str,
        mesh: &mut Mesh,
        local: &LocalGeometry,
    ) -> crate::Result<()> {
        let n = mesh.positions.len();
        let Some(uvs) = mesh.uvs.clone() else {
            self.warn(format!(
                "{loc}: the material's normalTexture needs TEXCOORD_0, which the primitive lacks; not applied"
            ));
            return Ok(());
        };
        let m3 = Mat3::from_mat4(*local.world);
        let handedness = if local.flip { -1.0 } else { 1.0 };
        let to_world = |t: [f32; 4]| -> [f32; 4] {
            let v = (m3 * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
            let v = if v.is_finite() { v } else { Vec3::ZERO };
            let w = if t[3] < 0.0 { -handedness } else { handedness };
            [v.x, v.y, v.z, w]
        };
        if let Some(acc) = prim.get(&gltf::Semantic::Tangents) {
            let tl = self.read_floats::<4>(&acc, false, &format!("{loc}.attributes.TANGENT"))?;
            if tl.len() != n {
                return Err(self.err(
                    format!("{loc}.attributes.TANGENT"),
                    format!("{} tangents for {n} vertices", tl.len()),
                ));
            }
            mesh.tangents = Some(tl.into_iter().map(to_world).collect());
            return Ok(());
        }
        // The triangles in the file's winding.
        let faces: Vec<[u32; 3]> = mesh
            .indices
            .iter()
            .map(|&[a, b, c]| if local.flip { [a, c, b] } else { [a, b, c] })
            .collect();
        let mut geometry = MikkGeometry {
            faces: &faces,
            positions: local.positions,
            normals: local.normals,
            uvs: &uvs,
            tangents: vec![[[0.0; 4]; 3]; faces.len()],
        };
        if !mikktspace::generate_tangents(&mut geometry) {
            self.warn(format!(
                "{loc}: MikkTSpace could not generate tangents; normalTexture not applied"
            ));
            return Ok(());
        }
        // One vertex per distinct (vertex, tangent): faces that share a vertex but not a
        // tangent get copies of it.
        let mut welded: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
        let mut source: Vec<u32> = Vec::new();
        let mut tangents: Vec<[f32; 4]> = Vec::new();
        let mut indices = Vec::with_capacity(faces.len());
        for (face, corners) in faces.iter().zip(&geometry.tangents) {
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let t = to_world(corners[k]);
                let key = (face[k], t.map(f32::to_bits));
                tri[k] = *welded.entry(key).or_insert_with(|| {
                    source.push(face[k]);
                    tangents.push(t);
                    (source.len() - 1) as u32
                });
            }
            indices.push(if local.flip {
                [tri[0], tri[2], tri[1]]
            } else {
                tri
            });
        }
        fn gather<T: Copy>(v: &[T], source: &[u32]) -> Vec<T> {
            source.iter().map(|&i| v[i as usize]).collect()
        }
        mesh.positions = gather(&mesh.positions, &source);
        mesh.normals = mesh.normals.as_deref().map(|v| gather(v, &source));
        mesh.uvs = Some(gather(&uvs, &source));
        mesh.colors = mesh.colors.as_deref().map(|v| gather(v, &source));
        mesh.indices = indices;
        mesh.tangents = Some(tangents);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_percent_decoding() {
        assert_eq!(base64_decode("aGVsbG8=").as_deref(), Some(&b"hello"[..]));
        assert_eq!(base64_decode("aGVsbG8").as_deref(), Some(&b"hello"[..]));
        assert_eq!(base64_decode("a*b"), None);
        assert_eq!(percent_decode("my%20tex.png").as_deref(), Ok("my tex.png"));
        assert!(percent_decode("bad%zz").is_err());
        assert!(percent_decode("%ff%fe").is_err(), "not UTF-8");
    }


}
