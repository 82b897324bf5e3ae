//! Texture images: reading an image file a scene names and decoding PNG/JPEG into 8-bit
//! RGBA under the load's texel limit, which is checked on the image header before anything
//! is allocated.
use super::files::resolve_in_folder;
use super::Texture;
use std::path::Path;

thread_local! {
    // The texel limit of the load running on this thread: loads are single-threaded, and a
    // thread-local keeps the limit out of every loader signature between `load_with` and
    // the texture decoder.
    static TEXEL_LIMIT: std::cell::Cell<u64> = const { std::cell::Cell::new(super::MAX_TEXTURE_TEXELS) };
}

/// Run `load` with `texels` as the texel limit of the textures it decodes on this thread.
pub(crate) fn with_texel_limit<T>(texels: u64, load: impl FnOnce() -> T) -> T {
    struct Restore(u64);
    impl Drop for Restore {
        fn drop(&mut self) {
            TEXEL_LIMIT.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(TEXEL_LIMIT.with(|c| c.replace(texels)));
    load()
}

/// The texel limit of the load running on this thread.
pub(crate) fn texel_limit() -> u64 {
    TEXEL_LIMIT.with(|c| c.get())
}

/// The bytes of the image file `rel` (relative to the scene's `folder`), which `what`
/// describes (the material slot); the error is the whole message.
pub(crate) fn read_image_file(folder: &Path, rel: &str, what: &str) -> Result<Vec<u8>, String> {
    let file =
        resolve_in_folder(folder, rel).map_err(|m| format!("texture file '{rel}' ({what}) {m}"))?;
    std::fs::read(&file).map_err(|e| format!("texture file '{rel}' ({what}) cannot be read: {e}"))
}

/// Decode an encoded image (PNG/JPEG) named `name`, which `what` describes, into an 8-bit
/// RGBA texture, refusing images over the load's texel limit before allocating. The error
/// is the whole message.
pub(crate) fn decode_texture(bytes: &[u8], name: String, what: &str) -> Result<Texture, String> {
    match decode_rgba8(bytes) {
        Ok((width, height, rgba8)) => Ok(Texture {
            name,
            width,
            height,
            rgba8,
        }),
        Err(m) => Err(format!("texture '{name}' ({what}): {m}")),
    }
}

/// Width, height and texels of [`decode_texture`]; the error is a phrase.
fn decode_rgba8(bytes: &[u8]) -> Result<(u32, u32, Vec<[u8; 4]>), String> {
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot read image: {e}"))
    };
    let (w, h) = reader()?
        .into_dimensions()
        .map_err(|e| format!("cannot decode image: {e}"))?;
    let texels = u64::from(w) * u64::from(h);
    let limit = TEXEL_LIMIT.with(|c| c.get());
    if texels == 0 {
        return Err(format!("image is {w}×{h} texels; it needs at least 1"));
    }
    if texels > limit {
        return Err(format!(
            "image is {w}×{h} = {texels} texels, more than the texture limit of {limit} texels (raise it with --max-texture-pixels)"
        ));
    }
    let mut r = reader()?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some(limit.saturating_mul(16));
    r.limits(limits);
    let img = r
        .decode()
        .map_err(|e| format!("cannot decode image: {e}"))?
        .to_rgba8();
    Ok((w, h, img.pixels().map(|p| p.0).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_limit_checked_before_decoding() {
        fn crc32(data: &[u8]) -> u32 {
            let mut c = 0xFFFF_FFFFu32;
            for &b in data {
                c ^= u32::from(b);
                for _ in 0..8 {
                    c = if c & 1 != 0 {
                        0xEDB8_8320 ^ (c >> 1)
                    } else {
                        c >> 1
                    };
                }
            }
            !c
        }
        // A valid PNG header claiming 100000 × 100000 texels: refused from the header alone.
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0d".to_vec();
        png.extend_from_slice(&ihdr);
        png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
        for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
            png.extend_from_slice(&[0, 0, 0, 0]);
            png.extend_from_slice(chunk);
            png.extend_from_slice(&crc32(chunk).to_be_bytes());
        }
        let e = decode_texture(&png, "big".into(), "a test").unwrap_err();
        assert!(e.contains("limit"), "{e}");
        assert!(decode_texture(b"not an image", "x".into(), "a test").is_err());
    }
}
