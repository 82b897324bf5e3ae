//! An environment map as the sky: an equirectangular (latitude–longitude) image in cd/m²,
//! read from OpenEXR or Radiance `.hdr` under the load's texel limit, with its +Y-up
//! mapping between directions and texels, its rotation about +Y, and its unoccluded
//! horizontal illuminance by exact quadrature over the texels.
//!
//! The mapping (documented in `docs/scene-format.md`): row 0 (the top) is the zenith (+Y),
//! the last row the nadir, rows evenly spaced in the zenith angle θ; the image's centre
//! column looks along −Z, its right half towards +X, its left and right edges along +Z.
//! For a unit direction d in the map's frame, u = ½ + atan2(d.x, −d.z)/2π and v = θ/π with
//! cos θ = d.y; texel (⌊u·W⌋, ⌊v·H⌋). Lookups read the nearest texel: the map is piecewise
//! constant over its texels, the function the sky's importance sampling and the quadrature
//! of [`EnvMap::horizontal_illuminance_lux`] integrate exactly.

use glam::Vec3A;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// An equirectangular sky map, texels in cd/m² per linear Rec.709 channel.
#[derive(Clone)]
pub struct EnvMap {
    /// The image file.
    pub file: PathBuf,
    /// `OpenEXR` or `Radiance HDR`.
    pub format: &'static str,
    /// Width in texels (columns, azimuth).
    pub width: u32,
    /// Height in texels (rows, zenith angle).
    pub height: u32,
    /// Row-major texels, top row (zenith) first, cd/m² per channel.
    pub texels_cd_m2: Vec<[f32; 3]>,
    /// Rotation about +Y, radians, counter-clockwise seen from above: a feature the file
    /// shows along map direction d is seen along R_y(rotation) d.
    pub rotation_rad: f32,
    cos_rot: f32,
    sin_rot: f32,
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvMap")
            .field("file", &self.file)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("rotation_rad", &self.rotation_rad)
            .finish_non_exhaustive()
    }
}

/// (u, v) ∈ [0, 1]² of a unit direction in the map's frame (see the module documentation).
#[inline(always)]
pub fn direction_to_uv(d: Vec3A) -> (f32, f32) {
    let u = 0.5 + d.x.atan2(-d.z) * (0.5 / std::f32::consts::PI);
    let v = d.y.clamp(-1.0, 1.0).acos() * std::f32::consts::FRAC_1_PI;
    (u, v)
}

/// The unit direction in the map's frame at azimuth parameter `u` and zenith cosine
/// `cos_theta` (the inverse of [`direction_to_uv`], with v given as cos θ).
#[inline(always)]
pub fn direction_at(u: f32, cos_theta: f32) -> Vec3A {
    let phi = 2.0 * std::f32::consts::PI * (u - 0.5);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    Vec3A::new(sin_theta * s, cos_theta, -sin_theta * c)
}

/// The texel (column, row) of (u, v) on a `width` × `height` grid: columns wrap, rows clamp.
#[inline(always)]
pub fn cell_of(u: f32, v: f32, width: u32, height: u32) -> (u32, u32) {
    let c = (u * width as f32).floor() as i64;
    let c = c.rem_euclid(width as i64) as u32;
    let r = ((v * height as f32) as u32).min(height - 1);
    (c, r)
}

/// cos θ at the top and the bottom of row `row` of `height`.
#[inline(always)]
pub fn row_cosines(row: u32, height: u32) -> (f64, f64) {
    let t0 = PI * row as f64 / height as f64;
    let t1 = PI * (row + 1) as f64 / height as f64;
    (t0.cos(), t1.cos())
}

impl EnvMap {
    /// A map of `width` × `height` texels (cd/m²), rotated by `rotation_deg` about +Y.
    pub fn new(
        file: PathBuf,
        format: &'static str,
        width: u32,
        height: u32,
        texels_cd_m2: Vec<[f32; 3]>,
        rotation_deg: f32,
    ) -> Self {
        let rotation_rad = rotation_deg.to_radians();
        let (sin_rot, cos_rot) = rotation_rad.sin_cos();
        EnvMap {
            file,
            format,
            width,
            height,
            texels_cd_m2,
            rotation_rad,
            cos_rot,
            sin_rot,
        }
    }

    /// A world direction in the map's frame (the rotation undone).
    #[inline(always)]
    pub fn to_map(&self, d: Vec3A) -> Vec3A {
        let (c, s) = (self.cos_rot, self.sin_rot);
        Vec3A::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c)
    }

    /// A map direction in the world (the rotation applied).
    #[inline(always)]
    pub fn to_world(&self, d: Vec3A) -> Vec3A {
        let (c, s) = (self.cos_rot, self.sin_rot);
        Vec3A::new(d.x * c + d.z * s, d.y, -d.x * s + d.z * c)
    }

    /// The texel seen along map direction `d` (nearest), cd/m² per channel.
    #[inline(always)]
    pub fn radiance_map_frame(&self, d: Vec3A) -> Vec3A {
        let (u, v) = direction_to_uv(d);
        let (c, r) = cell_of(u, v, self.width, self.height);
        Vec3A::from(self.texels_cd_m2[(r * self.width + c) as usize])
    }

    /// The luminance seen along world direction `d`, cd/m² per channel.
    #[inline(always)]
    pub fn radiance(&self, d: Vec3A) -> Vec3A {
        self.radiance_map_frame(self.to_map(d))
    }

    /// Σ over texels of f(luminance) × (row weight), rows weighted by `row_weight(cos θ top,
    /// cos θ bottom)`, in f64.
    fn row_sum(&self, row_weight: impl Fn(f64, f64) -> f64) -> f64 {
        let dphi = 2.0 * PI / self.width as f64;
        (0..self.height)
            .map(|r| {
                let (c0, c1) = row_cosines(r, self.height);
                let w = row_weight(c0, c1);
                if w == 0.0 {
                    return 0.0;
                }
                let row =
                    &self.texels_cd_m2[(r * self.width) as usize..((r + 1) * self.width) as usize];
                let sum: f64 = row.iter().map(|t| crate::color::luminance(*t) as f64).sum();
                sum * dphi * w
            })
            .sum()
    }

    /// The illuminance on an unoccluded horizontal surface facing +Y, lux: Σ L ∫ cos θ dω
    /// over the texels above the horizon, each texel's integral in closed form
    /// (Δφ (sin²θ₁ − sin²θ₀)/2). The rotation about +Y does not change it.
    pub fn horizontal_illuminance_lux(&self) -> f64 {
        // ∫ cos θ sin θ dθ from θ₀ to θ₁ = (cos²θ₀ − cos²θ₁)/2, the row cut at the horizon.
        self.row_sum(|c0, c1| {
            let c1 = c1.max(0.0);
            if c0 <= 0.0 {
                0.0
            } else {
                0.5 * (c0 * c0 - c1 * c1)
            }
        })
    }

    /// ∫ L dω over the whole sphere, cd/m² · sr (the luminance-weighted solid angle).
    pub fn luminance_integral(&self) -> f64 {
        self.row_sum(|c0, c1| c0 - c1)
    }
}

/// Read an environment map file (`.exr` or `.hdr`), refusing one of more than `max_texels`
/// texels from its header, before decoding, and negative or non-finite texels. Returns
/// (format, width, height, texels top row first); the error is a phrase for the sidecar's
/// message.
pub(crate) fn read_file(
    file: &Path,
    max_texels: u64,
) -> Result<(&'static str, u32, u32, Vec<[f32; 3]>), String> {
    if !file.is_file() {
        return Err(format!("file not found: {}", file.display()));
    }
    let ext = file
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let too_big = |w: u64, h: u64| -> Result<(), String> {
        let texels = w * h;
        if texels == 0 {
            return Err(format!("{}: the image is {w}×{h} texels", file.display()));
        }
        if texels > max_texels {
            return Err(format!(
                "{}: the image is {w}×{h} = {texels} texels, more than the texture limit of \
                 {max_texels} texels (raise it with --max-texture-pixels)",
                file.display()
            ));
        }
        Ok(())
    };
    let (format, w, h, rgb) = match ext.as_deref() {
        Some("exr") => {
            let meta = exr::meta::MetaData::read_from_file(file, false)
                .map_err(|e| format!("{}: not a readable OpenEXR file: {e}", file.display()))?;
            for hd in meta.headers.iter() {
                too_big(hd.layer_size.width() as u64, hd.layer_size.height() as u64)?;
            }
            let img = crate::image::exr::read(file).map_err(|e| e.to_string())?;
            ("OpenEXR", img.width as u32, img.height as u32, img.rgb)
        }
        Some("hdr") => {
            let open = || {
                image::ImageReader::open(file)
                    .map(|mut r| {
                        r.set_format(image::ImageFormat::Hdr);
                        r
                    })
                    .map_err(|e| format!("{}: cannot be read: {e}", file.display()))
            };
            let bad = |e: image::ImageError| {
                format!("{}: not a readable Radiance HDR file: {e}", file.display())
            };
            let (w, h) = open()?.into_dimensions().map_err(bad)?;
            too_big(w as u64, h as u64)?;
            let mut r = open()?;
            let mut limits = image::Limits::default();
            limits.max_image_width = Some(w);
            limits.max_image_height = Some(h);
            limits.max_alloc = Some((w as u64 * h as u64).saturating_mul(32));
            r.limits(limits);
            let img = r.decode().map_err(bad)?.to_rgb32f();
            let rgb = img.pixels().map(|p| p.0).collect();
            ("Radiance HDR", w, h, rgb)
        }
        _ => {
            return Err(format!(
                "{}: an environment map must be an OpenEXR (.exr) or Radiance (.hdr) file",
                file.display()
            ))
        }
    };
    if let Some(i) = rgb
        .iter()
        .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
    {
        return Err(format!(
            "{}: texel ({}, {}) is {:?}; sky map texels must be finite and non-negative",
            file.display(),
            i % w as usize,
            i / w as usize,
            rgb[i]
        ));
    }
    Ok((format, w, h, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_round_trips_and_names_the_documented_directions() {
        for (d, u, v) in [
            (Vec3A::NEG_Z, 0.5, 0.5),
            (Vec3A::X, 0.75, 0.5),
            (Vec3A::NEG_X, 0.25, 0.5),
            (Vec3A::new(0.0, 1.0, -1e-7), 0.5, 0.0),
            (Vec3A::new(0.0, -1.0, -1e-7), 0.5, 1.0),
        ] {
            let (gu, gv) = direction_to_uv(d);
            assert!(
                (gu - u).abs() < 1e-6 && (gv - v).abs() < 1e-6,
                "{d}: {gu} {gv}"
            );
        }
        let (u, _) = direction_to_uv(Vec3A::Z);
        assert!((u - 1.0).abs() < 1e-6 || u.abs() < 1e-6);
        for i in 0..50 {
            let u = (i as f32 + 0.3) / 50.0;
            let ct = 0.9 - 0.035 * i as f32;
            let d = direction_at(u, ct);
            let (gu, gv) = direction_to_uv(d);
            assert!((gu - u).abs() < 1e-5, "{u} {gu}");
            assert!(((gv * std::f32::consts::PI).cos() - ct).abs() < 1e-5);
        }
        let m = EnvMap::new(PathBuf::new(), "x", 4, 2, vec![[0.0; 3]; 8], 90.0);
        assert!((m.to_world(Vec3A::NEG_Z) - Vec3A::NEG_X).length() < 1e-6);
        assert!(
            (m.to_map(m.to_world(Vec3A::new(0.3, 0.5, -0.8))) - Vec3A::new(0.3, 0.5, -0.8))
                .length()
                < 1e-6
        );
    }
}
