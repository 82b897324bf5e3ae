//! Texture lookups in linear units: bilinear, and stochastic bilinear (one texel picked with
//! its bilinear weight) for path vertices, through a texture reference's transform and
//! wrap modes; colour textures decoded from sRGB, data textures (metallic-roughness,
//! specular strength, transmission) read as they are.

use glam::{Vec2, Vec3A};

use super::prefetch::prefetch;
use crate::scene::{Texture, TextureRef};
use crate::texture::{transformed_uv, Footprint};

/// sRGB 8-bit code → linear value.
fn srgb_lut() -> [f32; 256] {
    let mut lut = [0.0f32; 256];
    for (i, v) in lut.iter_mut().enumerate() {
        *v = crate::color::srgb_to_linear(i as f32 / 255.0);
    }
    lut
}

/// The footprint of texture reference `r` at mesh coordinate `uv`.
#[inline(always)]
fn footprint(tex: &Texture, r: &TextureRef, uv: Vec2) -> Option<Footprint> {
    Footprint::new(tex.width, tex.height, transformed_uv(r, uv), r.sampling)
}

/// A scene's textures, ready for lookups.
pub(crate) struct Texels<'a> {
    textures: &'a [Texture],
    lut: [f32; 256],
}

impl<'a> Texels<'a> {
    /// Lookups into `textures` (a [`TextureRef`]'s `texture` indexes it).
    pub(crate) fn new(textures: &'a [Texture]) -> Self {
        Texels {
            textures,
            lut: srgb_lut(),
        }
    }

    /// Start loading the four texels that a lookup through `r` at `uv` may read.
    #[inline(always)]
    pub(crate) fn prefetch(&self, r: &TextureRef, uv: Vec2) {
        let tex = &self.textures[r.texture];
        if let Some(f) = footprint(tex, r, uv) {
            let w = tex.width as usize;
            for y in f.ys {
                for x in f.xs {
                    if let Some(c) = tex.rgba8.get(y * w + x) {
                        prefetch(c);
                    }
                }
            }
        }
    }

    /// Bilinear lookup of a colour texture through reference `r` at mesh coordinate `uv`,
    /// decoded to linear RGB.
    pub(crate) fn rgb(&self, r: &TextureRef, uv: Vec2) -> Vec3A {
        let tex = &self.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return Vec3A::ONE;
        };
        let top = self.texel(tex, &t, 0, 0) * (1.0 - t.fx) + self.texel(tex, &t, 1, 0) * t.fx;
        let bottom = self.texel(tex, &t, 0, 1) * (1.0 - t.fx) + self.texel(tex, &t, 1, 1) * t.fx;
        top * (1.0 - t.fy) + bottom * t.fy
    }

    /// Bilinear lookup of a texture whose channels are linear: RGBA in [0, 1].
    pub(crate) fn linear(&self, r: &TextureRef, uv: Vec2) -> [f32; 4] {
        let tex = &self.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return [1.0; 4];
        };
        let at = |dx, dy| tex.rgba8[t.index(tex.width, dx, dy)].map(|c| c as f32 * (1.0 / 255.0));
        let (c00, c10, c01, c11) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
        [0, 1, 2, 3].map(|k| {
            let top = c00[k] * (1.0 - t.fx) + c10[k] * t.fx;
            let bottom = c01[k] * (1.0 - t.fx) + c11[k] * t.fx;
            top * (1.0 - t.fy) + bottom * t.fy
        })
    }

    /// Stochastic bilinear lookup (Pharr et al. 2024, "Filtering After Shading with
    /// Stochastic Texture Filtering"): one of the four texels, picked with probability
    /// equal to its bilinear weight, so the expected value is exactly [`Self::rgb`]'s.
    /// The path tracer averages many samples per pixel anyway, and one fetch instead of
    /// four cuts the cost of large textures, whose lookups are mostly cache misses.
    pub(crate) fn rgb_stochastic(&self, r: &TextureRef, uv: Vec2, u: (f32, f32)) -> Vec3A {
        let tex = &self.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return Vec3A::ONE;
        };
        self.texel(tex, &t, (u.0 < t.fx) as usize, (u.1 < t.fy) as usize)
    }

    /// [`Self::rgb_stochastic`] of a texture whose four channels are linear
    /// (metallic-roughness, specular strength, transmission): RGBA in [0, 1].
    pub(crate) fn linear_stochastic(&self, r: &TextureRef, uv: Vec2, u: (f32, f32)) -> [f32; 4] {
        let tex = &self.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return [1.0; 4];
        };
        let (dx, dy) = ((u.0 < t.fx) as usize, (u.1 < t.fy) as usize);
        tex.rgba8[t.index(tex.width, dx, dy)].map(|c| c as f32 * (1.0 / 255.0))
    }

    #[inline]
    fn texel(&self, tex: &Texture, t: &Footprint, dx: usize, dy: usize) -> Vec3A {
        let c = tex.rgba8[t.index(tex.width, dx, dy)];
        Vec3A::new(
            self.lut[c[0] as usize],
            self.lut[c[1] as usize],
            self.lut[c[2] as usize],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampler::{Sampler, Stream};

    /// The stochastic lookup is unbiased: its mean over many draws is the bilinear value,
    /// including at the wrap-around edge.
    #[test]
    fn stochastic_texel_mean_is_bilinear() {
        let (w, h) = (5u32, 3u32);
        let rgba8 = (0..w * h)
            .map(|i| {
                [
                    (i * 37 % 256) as u8,
                    (i * 91 % 256) as u8,
                    (255 - i * 13) as u8,
                    255,
                ]
            })
            .collect();
        let textures = [Texture {
            name: "t".into(),
            width: w,
            height: h,
            rgba8,
        }];
        let texels = Texels::new(&textures);
        let tex = &TextureRef::new(0);
        let mut s = Sampler::new(1, Stream::Pixel(0), 0);
        for uv in [
            Vec2::new(0.31, 0.47),
            Vec2::new(0.99, 0.02),
            Vec2::new(-0.2, 1.7),
        ] {
            let exact = texels.rgb(tex, uv);
            let n = 200_000;
            let mut sum = Vec3A::ZERO;
            for _ in 0..n {
                sum += texels.rgb_stochastic(tex, uv, s.next_2d());
            }
            let mean = sum / n as f32;
            // Texel values are in [0, 1]: the standard error of the mean is below 1/√n.
            assert!(
                (mean - exact).abs().max_element() < 4.0 / (n as f32).sqrt(),
                "uv {uv}: mean {mean} vs bilinear {exact}"
            );
        }
    }
}
