//! A material as the path tracer reads it at every hit, derived once per render: the BSDF
//! ready-made when nothing varies it, or up to the base colour when only that varies, and
//! the factors that textures multiply otherwise.

use glam::Vec3A;

use crate::render::bsdf::Bsdf;
use crate::scene::{Material, Specular, TextureRef};

/// A material as the integrator reads it at every hit, derived once per render: the BSDF
/// ready-made when no texture varies it, the emission test without scanning channels.
#[derive(Debug, Clone, Copy)]
pub(super) struct MaterialInfo {
    /// Index in `SceneDesc::materials`.
    pub(super) source: u32,
    pub(super) base_color: Vec3A,
    pub(super) reflection: Reflection,
    pub(super) emissive: bool,
    pub(super) emission_cd_m2: Vec3A,
    pub(super) emission_texture: Option<TextureRef>,
    pub(super) double_sided: bool,
    /// Normal texture and its scale.
    pub(super) normal: Option<(TextureRef, f32)>,
}

/// How a material's BSDF is found at a hit.
#[derive(Debug, Clone, Copy)]
pub(super) enum Reflection {
    /// Untextured, without vertex colours: the same BSDF everywhere.
    Fixed(Bsdf),
    /// Some factor varies with a texture or the vertex colours.
    Textured(TexturedMaterial),
}

/// A material's factors and the textures that multiply them.
#[derive(Debug, Clone, Copy)]
pub(super) struct TexturedMaterial {
    pub(super) factors: MaterialFactors,
    pub(super) base_color: Option<TextureRef>,
    pub(super) metallic_roughness: Option<TextureRef>,
    pub(super) specular: Option<TextureRef>,
    pub(super) specular_color: Option<TextureRef>,
    pub(super) transmission: Option<TextureRef>,
    /// The mesh's vertex colours multiply the base colour.
    pub(super) vertex_colors: bool,
    /// When nothing but the base colour varies (the common textured material), its BSDF
    /// ready-made up to the base colour.
    pub(super) base_only: Option<BaseColorBsdf>,
}

/// The BSDF of a material whose only varying parameter is the base colour: every field is
/// affine in it, so a hit scales three fields instead of rebuilding the model.
#[derive(Debug, Clone, Copy)]
pub(super) struct BaseColorBsdf {
    /// The BSDF with a black base colour.
    black: Bsdf,
    /// diffuse = k_diffuse · base.
    k_diffuse: f32,
    /// f0 = black.f0 + k_f0 · base.
    k_f0: f32,
    /// transmission = k_transmission · base.
    k_transmission: f32,
}

impl BaseColorBsdf {
    fn new(f: &MaterialFactors) -> Self {
        let (m, t) = (f.metallic.clamp(0.0, 1.0), f.transmission.clamp(0.0, 1.0));
        let black = MaterialFactors {
            base_color: [0.0; 3],
            ..*f
        }
        .bsdf();
        match f.specular {
            Specular::Dielectric { .. } => BaseColorBsdf {
                black,
                k_diffuse: (1.0 - m) * (1.0 - t),
                k_f0: m,
                k_transmission: (1.0 - m) * t,
            },
            Specular::Constant(_) => BaseColorBsdf {
                black,
                k_diffuse: 1.0,
                k_f0: 0.0,
                k_transmission: 0.0,
            },
        }
    }

    #[inline(always)]
    pub(super) fn at(&self, base: [f32; 3]) -> Bsdf {
        let mut b = self.black;
        for c in 0..3 {
            b.diffuse[c] = base[c] * self.k_diffuse;
            b.f0[c] += base[c] * self.k_f0;
            b.transmission[c] = base[c] * self.k_transmission;
        }
        b
    }
}

/// The parameters of a material at one point (factors × textures).
#[derive(Debug, Clone, Copy)]
pub(super) struct MaterialFactors {
    pub(super) base_color: [f32; 3],
    pub(super) metallic: f32,
    pub(super) roughness: f32,
    pub(super) specular: Specular,
    pub(super) transmission: f32,
    pub(super) thin_walled: bool,
}

impl MaterialFactors {
    pub(super) fn bsdf(&self) -> Bsdf {
        match self.specular {
            Specular::Dielectric { ior, factor, color } => {
                let (f0, f90) = Bsdf::dielectric_fresnel(ior, factor, color);
                Bsdf::gltf(
                    self.base_color,
                    self.metallic,
                    self.roughness,
                    f0,
                    f90,
                    self.transmission,
                    if self.thin_walled { 0.0 } else { ior },
                )
            }
            Specular::Constant(ks) => Bsdf::constant(self.base_color, ks, self.roughness),
        }
    }
}

impl MaterialInfo {
    /// Material `source` of the scene, as a mesh with (`vertex_colors`) or without vertex
    /// colours sees it.
    pub(super) fn new(m: &Material, source: usize, vertex_colors: bool) -> Self {
        let base_color = Vec3A::from(m.base_color);
        let factors = MaterialFactors {
            base_color: m.base_color,
            metallic: m.metallic,
            roughness: m.roughness,
            specular: m.specular,
            transmission: m.transmission,
            thin_walled: m.thin_walled,
        };
        let textured = TexturedMaterial {
            factors,
            base_color: m.base_color_texture,
            metallic_roughness: m.metallic_roughness_texture,
            specular: m.specular_texture,
            specular_color: m.specular_color_texture,
            transmission: m.transmission_texture,
            vertex_colors,
            base_only: None,
        };
        let only_base = [
            textured.metallic_roughness,
            textured.specular,
            textured.specular_color,
            textured.transmission,
        ]
        .iter()
        .all(Option::is_none);
        let textured = TexturedMaterial {
            base_only: only_base.then(|| BaseColorBsdf::new(&factors)),
            ..textured
        };
        let varies = vertex_colors
            || [
                textured.base_color,
                textured.metallic_roughness,
                textured.specular,
                textured.specular_color,
                textured.transmission,
            ]
            .iter()
            .any(Option::is_some);
        MaterialInfo {
            source: source as u32,
            base_color,
            reflection: if varies {
                Reflection::Textured(textured)
            } else {
                Reflection::Fixed(factors.bsdf())
            },
            emissive: m.is_emissive(),
            emission_cd_m2: Vec3A::from(m.emission_cd_m2),
            emission_texture: m.emission_texture,
            double_sided: m.double_sided,
            normal: m.normal_texture.map(|t| (t, m.normal_scale)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampler::{Sampler, Stream};

    /// The ready-made BSDF of a material whose base colour alone varies is the BSDF that
    /// the material's factors give at that base colour.
    #[test]
    fn base_colour_bsdf_is_the_material_bsdf() {
        let mut s = Sampler::new(4, Stream::Pixel(0), 0);
        for k in 0..2000 {
            let specular = if k % 3 == 0 {
                Specular::Constant([s.next_f32() * 0.3, 0.1, s.next_f32() * 0.2])
            } else {
                Specular::Dielectric {
                    ior: 1.0 + 2.0 * s.next_f32(),
                    factor: s.next_f32(),
                    color: [2.0 * s.next_f32(), s.next_f32(), 1.0],
                }
            };
            let f = MaterialFactors {
                base_color: [1.0, 1.0, 1.0],
                metallic: if k % 4 == 1 { 1.0 } else { s.next_f32() },
                roughness: s.next_f32(),
                specular,
                transmission: if k % 5 == 2 { 0.0 } else { s.next_f32() },
                thin_walled: k % 2 == 0,
            };
            let base = [s.next_f32(), s.next_f32(), s.next_f32()];
            let want = MaterialFactors {
                base_color: base,
                ..f
            }
            .bsdf();
            let got = BaseColorBsdf::new(&f).at(base);
            let close = |a: [f32; 3], b: [f32; 3]| (0..3).all(|c| (a[c] - b[c]).abs() <= 1e-6);
            assert!(
                close(got.diffuse, want.diffuse)
                    && close(got.f0, want.f0)
                    && close(got.transmission, want.transmission)
                    && got.f90 == want.f90
                    && (got.fd0, got.fd_rise, got.alpha, got.volume_ior)
                        == (want.fd0, want.fd_rise, want.alpha, want.volume_ior),
                "{f:?} at {base:?}: {got:?} vs {want:?}"
            );
        }
    }
}
