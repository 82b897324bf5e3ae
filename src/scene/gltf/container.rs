//! A glTF file's bytes → its JSON as written, the gltf crate's document and its buffers,
//! and the encoded bytes of its images. GLB chunks are split by hand, and the guards the
//! gltf crate needs (accessor indices before it validates, buffer URIs before it reads
//! them) run here; external buffers and images are read only from inside the scene folder.
use super::json::array;
use super::Ctx;
use crate::scene::files::{folder_of, resolve_in_folder};
use crate::scene::images::read_image_file;
use crate::Error;
use serde_json::Value;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// A glTF file opened: what the loader reads from.
pub(super) struct Container {
    /// The JSON as written (for what the gltf crate drops: unknown keys, extras, the
    /// extensions it does not parse).
    pub(super) raw: Value,
    pub(super) document: gltf::Document,
    pub(super) buffers: Vec<gltf::buffer::Data>,
    /// The folder relative URIs start from.
    pub(super) folder: PathBuf,
}

/// Open the glTF or GLB file `path` whose contents are `bytes`: split a GLB, parse the
/// JSON, refuse required extensions tonemeter lacks, let the gltf crate validate, and
/// load the buffers.
pub(super) fn open(path: &Path, bytes: &[u8]) -> crate::Result<Container> {
    let is_glb = bytes.starts_with(b"glTF");
    let ext_glb = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json_bytes, _bin) = if is_glb || ext_glb {
        split_glb(path, bytes)?
    } else {
        if let Some(what) = crate::scene::sniff::binary_kind(bytes) {
            return Err(Error::scene(
                path,
                format!("not a glTF file: it is {what}, and a .gltf file is JSON text"),
            ));
        }
        (bytes, None)
    };
    let raw: Value = serde_json::from_slice(json_bytes).map_err(|e| {
        Error::scene_at(
            path,
            format!("line {} column {}", e.line(), e.column()),
            format!("invalid JSON: {e}"),
        )
    })?;
    for ext in array(&raw, "extensionsRequired")
        .iter()
        .filter_map(Value::as_str)
    {
        if !super::SUPPORTED_REQUIRED_EXTENSIONS.contains(&ext) {
            return Err(Error::scene_at(
                path,
                "extensionsRequired",
                format!(
                    "the file requires glTF extension '{ext}', which tonemeter does not support{}",
                    super::check::required_hint(ext)
                ),
            ));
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
    Ok(Container {
        raw,
        document,
        buffers,
        folder,
    })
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

/// Check that every primitive's attribute and index accessors exist, before the gltf crate
/// validates: gltf-json 1.4.1's `primitive_validate_hook` indexes `root.accessors` with the
/// POSITION index unchecked and panics on an out-of-range one.
fn check_primitive_accessors(path: &Path, raw: &Value) -> crate::Result<()> {
    let n = array(raw, "accessors").len();
    for (mi, m) in array(raw, "meshes").iter().enumerate() {
        for (pi, p) in array(m, "primitives").iter().enumerate() {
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
fn percent_decode(uri: &str) -> Result<String, String> {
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

/// Decode a standard or URL-safe base64 string (padding optional).
fn base64_decode(s: &str) -> Option<Vec<u8>> {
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

impl<'a> Ctx<'a> {
    /// The encoded bytes of `image` (a base64 data URI, a file in the scene folder or a
    /// buffer view) and the name its texture gets; `loc` is its JSON path and `what` the
    /// material slot that reads it, for messages.
    pub(super) fn image_bytes(
        &self,
        image: &gltf::Image,
        loc: &str,
        what: &str,
    ) -> crate::Result<(Cow<'a, [u8]>, String)> {
        Ok(match image.source() {
            gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => {
                let payload = uri.split_once(";base64,").map(|(_, p)| p);
                let data = payload.and_then(base64_decode).ok_or_else(|| {
                    self.err(loc, format!("image data URI for {what} is not base64"))
                })?;
                (data.into(), loc.to_string())
            }
            gltf::image::Source::Uri { uri, .. } => {
                let rel = percent_decode(uri)
                    .map_err(|m| self.err(loc, format!("texture URI '{uri}' ({what}): {m}")))?;
                let data =
                    read_image_file(&self.folder, &rel, what).map_err(|m| self.err(loc, m))?;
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
                            loc,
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
                        .unwrap_or_else(|| loc.to_string()),
                )
            }
        })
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
