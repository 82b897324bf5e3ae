//! What a scene file is when it is not the text its extension promises: a loader asks
//! [`binary_kind`] before parsing, so that an image or archive renamed `.obj` or `.gltf`
//! is refused as such instead of giving an empty scene ("nothing to render") or a JSON
//! syntax error.

/// Known binary formats by their leading bytes, and how to name them.
const MAGIC: &[(&[u8], &str)] = &[
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"\x76\x2f\x31\x01", "an OpenEXR image"),
    (b"glTF", "a binary glTF (GLB) file"),
    (b"PK\x03\x04", "a ZIP archive"),
    (b"\x1f\x8b", "a gzip archive"),
    (b"BLENDER", "a Blender .blend file"),
    (b"%PDF", "a PDF document"),
    (b"\x7fELF", "an executable"),
];

/// Bytes looked at to decide whether a file is text.
const SNIFF_BYTES: usize = 4096;

/// `Some(what it is)` when `bytes` are not text: a known format by its magic bytes, else
/// "binary data" when the first 4 KiB hold a NUL byte or more than 1 in 20 control bytes
/// (other than tab, line feed, form feed and carriage return). Bytes above 127 are allowed:
/// old exporters write Latin-1 names and comments.
pub(crate) fn binary_kind(bytes: &[u8]) -> Option<&'static str> {
    if let Some((_, what)) = MAGIC.iter().find(|(m, _)| bytes.starts_with(m)) {
        return Some(what);
    }
    let head = &bytes[..bytes.len().min(SNIFF_BYTES)];
    let control = head
        .iter()
        .filter(|&&b| (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\x0c' | b'\r')) || b == 0x7f)
        .count();
    (head.contains(&0) || control * 20 > head.len()).then_some("binary data")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_text_and_binaries_are_named() {
        assert_eq!(binary_kind(b"v 0 0 0\nv 1 0 0\n"), None);
        assert_eq!(binary_kind("o café\n".as_bytes()), None);
        assert_eq!(binary_kind(b""), None);
        assert_eq!(
            binary_kind(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"),
            Some("a PNG image")
        );
        assert_eq!(binary_kind(b"v 0 0\0 0"), Some("binary data"));
        assert_eq!(binary_kind(b"v 0 0 0 \x01\x02\x03"), Some("binary data"));
        // Latin-1 is text.
        assert_eq!(binary_kind(b"# caf\xe9\nv 0 0 0\n"), None);
    }
}
