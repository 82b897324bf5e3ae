//! Render-time view of the scene description: surface points at hits (positions, normals
//! with normal mapping, texture lookups, vertex colours, BSDFs, emission). Derived once per
//! render from a `SceneDesc`.

use glam::{Vec2, Vec3A};
use std::collections::HashMap;

use super::bsdf::Bsdf;
use super::prefetch::prefetch;
use crate::accel::coverage::Coverage;
use crate::accel::Hit;
use crate::scene::{AlphaMode, Material, SceneDesc, Specular, Texture, TextureRef};
use crate::texture::{transformed_uv, Footprint};

/// A surface point, normals oriented consistently.
#[derive(Debug, Clone, Copy)]
pub struct SurfacePoint {
    /// World position.
    pub p: Vec3A,
    /// Unit geometric normal of the triangle's front face (counter-clockwise winding).
    pub ng: Vec3A,
    /// Unit shading normal (interpolated, on the same side as `ng`).
    pub ns: Vec3A,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Barycentric coordinates in the triangle (weights of vertices 1 and 2).
    pub bary: Vec2,
    /// Material index (of the shading scene's materials).
    pub material: u32,
    /// Mesh index.
    pub mesh: u32,
    /// Triangle index within the mesh.
    pub triangle: u32,
}

/// sRGB 8-bit code → linear value.
fn srgb_lut() -> [f32; 256] {
    let mut lut = [0.0f32; 256];
    for (i, v) in lut.iter_mut().enumerate() {
        *v = crate::color::srgb_to_linear(i as f32 / 255.0);
    }
    lut
}

/// Per-triangle data precomputed once per render (bit-identical to computing it at each
/// hit, which the profile showed in `surface`): the unit geometric normal of the front
/// face (zero for a degenerate triangle) and the area in m².
#[derive(Debug, Clone, Copy)]
pub struct TriangleData {
    /// `(p1 − p0) × (p2 − p0)` normalised, or zero.
    pub normal: Vec3A,
    /// Area, m².
    pub area: f32,
}

impl TriangleData {
    /// From the three corners.
    #[inline]
    pub fn new(p0: Vec3A, p1: Vec3A, p2: Vec3A) -> Self {
        let c = (p1 - p0).cross(p2 - p0);
        TriangleData {
            normal: c.normalize_or_zero(),
            area: 0.5 * c.length(),
        }
    }
}

/// What a hit needs of its triangle's geometry, in one 64-byte record: a hit reads one
/// cache line instead of an index triple and three scattered vertices.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct TriangleGeom {
    p0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    /// Unit front-face normal, zero if degenerate.
    normal: Vec3A,
}

/// Per-vertex shading attributes of a triangle as a base value and two differences, so
/// interpolation at barycentrics (b1, b2) is `a0 + b1·d1 + b2·d2`.
#[derive(Debug, Clone, Copy)]
struct TriangleAttrs {
    n0: Vec3A,
    dn1: Vec3A,
    dn2: Vec3A,
    uv0: Vec2,
    duv1: Vec2,
    duv2: Vec2,
}

/// Vertex colours (linear RGB) of a triangle as a base value and two differences.
#[derive(Debug, Clone, Copy)]
struct TriangleColors {
    c0: Vec3A,
    dc1: Vec3A,
    dc2: Vec3A,
}

/// Tangents of a triangle as a base value and two differences, and the handedness of its
/// first corner (bitangent = sign · normal × tangent).
#[derive(Debug, Clone, Copy)]
struct TriangleTangents {
    t0: Vec3A,
    dt1: Vec3A,
    dt2: Vec3A,
    sign: f32,
}

/// Where a mesh's triangles start in the flat per-triangle arrays.
#[derive(Debug, Clone, Copy)]
struct MeshInfo {
    first: u32,
    /// First entry in `attrs`, or `u32::MAX` when the mesh has neither normals nor uvs.
    attr_first: u32,
    /// First entry in `colors`, or `u32::MAX` without vertex colours.
    color_first: u32,
    /// First entry in `tangents`, or `u32::MAX` when the mesh is not normal-mapped.
    tangent_first: u32,
    has_normals: bool,
    material: u32,
}

/// A material as the integrator reads it at every hit, derived once per render: the BSDF
/// ready-made when no texture varies it, the emission test without scanning channels.
#[derive(Debug, Clone, Copy)]
struct MaterialInfo {
    /// Index in `SceneDesc::materials`.
    source: u32,
    base_color: Vec3A,
    reflection: Reflection,
    emissive: bool,
    emission_cd_m2: Vec3A,
    emission_texture: Option<TextureRef>,
    double_sided: bool,
    /// Normal texture and its scale.
    normal: Option<(TextureRef, f32)>,
}

/// How a material's BSDF is found at a hit.
#[derive(Debug, Clone, Copy)]
enum Reflection {
    /// Untextured, without vertex colours: the same BSDF everywhere.
    Fixed(Bsdf),
    /// Some factor varies with a texture or the vertex colours.
    Textured(TexturedMaterial),
}

/// A material's factors and the textures that multiply them.
#[derive(Debug, Clone, Copy)]
struct TexturedMaterial {
    factors: MaterialFactors,
    base_color: Option<TextureRef>,
    metallic_roughness: Option<TextureRef>,
    specular: Option<TextureRef>,
    specular_color: Option<TextureRef>,
    transmission: Option<TextureRef>,
    /// The mesh's vertex colours multiply the base colour.
    vertex_colors: bool,
    /// When nothing but the base colour varies (the common textured material), its BSDF
    /// ready-made up to the base colour.
    base_only: Option<BaseColorBsdf>,
}

/// The BSDF of a material whose only varying parameter is the base colour: every field is
/// affine in it, so a hit scales three fields instead of rebuilding the model.
#[derive(Debug, Clone, Copy)]
struct BaseColorBsdf {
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
    fn at(&self, base: [f32; 3]) -> Bsdf {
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
struct MaterialFactors {
    base_color: [f32; 3],
    metallic: f32,
    roughness: f32,
    specular: Specular,
    transmission: f32,
    thin_walled: bool,
}

impl MaterialFactors {
    fn bsdf(&self) -> Bsdf {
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
    fn new(m: &Material, source: usize, vertex_colors: bool) -> Self {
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

/// The footprint of texture reference `r` at mesh coordinate `uv`.
#[inline(always)]
fn footprint(tex: &Texture, r: &TextureRef, uv: Vec2) -> Option<Footprint> {
    Footprint::new(tex.width, tex.height, transformed_uv(r, uv), r.sampling)
}

/// Scene data the integrator reads at hits.
pub struct ShadingScene<'a> {
    /// The scene description.
    pub desc: &'a SceneDesc,
    lut: [f32; 256],
    /// The scene's materials, then their variants for meshes with vertex colours.
    materials: Vec<MaterialInfo>,
    meshes: Vec<MeshInfo>,
    geom: Vec<TriangleGeom>,
    area: Vec<f32>,
    attrs: Vec<TriangleAttrs>,
    colors: Vec<TriangleColors>,
    tangents: Vec<TriangleTangents>,
    coverage: Coverage,
}

impl<'a> ShadingScene<'a> {
    /// Wrap a scene description.
    pub fn new(desc: &'a SceneDesc) -> Self {
        let total: usize = desc.meshes.iter().map(|m| m.indices.len()).sum();
        let mut geom = Vec::with_capacity(total);
        let mut area = Vec::with_capacity(total);
        let mut attrs = Vec::new();
        let mut colors = Vec::new();
        let mut tangents = Vec::new();
        let mut meshes = Vec::with_capacity(desc.meshes.len());
        let mut materials: Vec<MaterialInfo> = desc
            .materials
            .iter()
            .enumerate()
            .map(|(i, m)| MaterialInfo::new(m, i, false))
            .collect();
        let mut colored: HashMap<usize, u32> = HashMap::new();
        for m in &desc.meshes {
            let has_attrs = m.normals.is_some() || m.uvs.is_some();
            let material = match &m.colors {
                None => m.material as u32,
                Some(_) => *colored.entry(m.material).or_insert_with(|| {
                    materials.push(MaterialInfo::new(&desc.materials[m.material], m.material, true));
                    materials.len() as u32 - 1
                }),
            };
            let normal_mapped = m.tangents.is_some()
                && m.uvs.is_some()
                && desc.materials[m.material].normal_texture.is_some();
            meshes.push(MeshInfo {
                first: geom.len() as u32,
                attr_first: if has_attrs {
                    attrs.len() as u32
                } else {
                    u32::MAX
                },
                color_first: if m.colors.is_some() {
                    colors.len() as u32
                } else {
                    u32::MAX
                },
                tangent_first: if normal_mapped {
                    tangents.len() as u32
                } else {
                    u32::MAX
                },
                has_normals: m.normals.is_some(),
                material,
            });
            for t in &m.indices {
                let [i0, i1, i2] = t.map(|i| i as usize);
                let p0 = Vec3A::from(m.positions[i0]);
                let p1 = Vec3A::from(m.positions[i1]);
                let p2 = Vec3A::from(m.positions[i2]);
                let td = TriangleData::new(p0, p1, p2);
                geom.push(TriangleGeom {
                    p0,
                    e1: p1 - p0,
                    e2: p2 - p0,
                    normal: td.normal,
                });
                area.push(td.area);
                if has_attrs {
                    let n = |i: usize| m.normals.as_ref().map_or(Vec3A::ZERO, |n| n[i].into());
                    let uv = |i: usize| m.uvs.as_ref().map_or(Vec2::ZERO, |uv| uv[i]);
                    attrs.push(TriangleAttrs {
                        n0: n(i0),
                        dn1: n(i1) - n(i0),
                        dn2: n(i2) - n(i0),
                        uv0: uv(i0),
                        duv1: uv(i1) - uv(i0),
                        duv2: uv(i2) - uv(i0),
                    });
                }
                if let Some(c) = &m.colors {
                    let c = |i: usize| Vec3A::new(c[i][0], c[i][1], c[i][2]);
                    colors.push(TriangleColors {
                        c0: c(i0),
                        dc1: c(i1) - c(i0),
                        dc2: c(i2) - c(i0),
                    });
                }
                if let (true, Some(t)) = (normal_mapped, &m.tangents) {
                    let v = |i: usize| Vec3A::new(t[i][0], t[i][1], t[i][2]);
                    tangents.push(TriangleTangents {
                        t0: v(i0),
                        dt1: v(i1) - v(i0),
                        dt2: v(i2) - v(i0),
                        sign: if t[i0][3] < 0.0 { -1.0 } else { 1.0 },
                    });
                }
            }
        }
        ShadingScene {
            desc,
            lut: srgb_lut(),
            materials,
            meshes,
            geom,
            area,
            attrs,
            colors,
            tangents,
            coverage: Coverage::new(desc),
        }
    }

    /// Precomputed data of a triangle.
    #[inline]
    pub fn triangle(&self, mesh: u32, triangle: u32) -> TriangleData {
        let k = self.meshes[mesh as usize].first as usize + triangle as usize;
        TriangleData {
            normal: self.geom[k].normal,
            area: self.area[k],
        }
    }

    /// Texture coordinates at barycentrics (b1, b2) of a triangle (zero without uvs).
    #[inline]
    pub fn uv_at(&self, mesh: u32, triangle: u32, b1: f32, b2: f32) -> Vec2 {
        let mi = &self.meshes[mesh as usize];
        if mi.attr_first == u32::MAX {
            return Vec2::ZERO;
        }
        let a = &self.attrs[mi.attr_first as usize + triangle as usize];
        a.uv0 + a.duv1 * b1 + a.duv2 * b2
    }

    /// Start loading what [`Self::surface`] will read for `hit`. The batched integrator
    /// calls this as each bounce ray returns, so the triangle records of a batch's hits
    /// (cache misses in a large scene) load while the next rays are traced.
    #[inline(always)]
    pub fn prefetch_surface(&self, hit: &Hit) {
        let mi = &self.meshes[hit.mesh as usize];
        if let Some(g) = self.geom.get(mi.first as usize + hit.triangle as usize) {
            prefetch(g);
        }
        if mi.attr_first != u32::MAX {
            if let Some(a) = self
                .attrs
                .get(mi.attr_first as usize + hit.triangle as usize)
            {
                prefetch(a);
            }
        }
    }

    /// Start loading the texels that [`Self::bsdf_sampled`] may pick at `sp` (all four
    /// candidates: which one it takes depends on random numbers drawn later). The texel
    /// fetch was the staircase's largest single stall. The lookup recomputes the footprint
    /// (a few operations, no division for coordinates inside the texture) rather than the
    /// batch carrying it from this pass to the BSDF pass.
    #[inline(always)]
    pub fn prefetch_texels(&self, sp: &SurfacePoint) {
        let m = &self.materials[sp.material as usize];
        if let Reflection::Textured(TexturedMaterial {
            base_color: Some(t),
            ..
        }) = &m.reflection
        {
            let tex = &self.desc.textures[t.texture];
            if let Some(f) = footprint(tex, t, sp.uv) {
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
    }

    /// The surface point of a hit on the ray `org + t·dir`.
    #[inline(always)]
    pub fn surface(&self, org: Vec3A, dir: Vec3A, hit: &Hit) -> SurfacePoint {
        let mi = &self.meshes[hit.mesh as usize];
        let g = &self.geom[mi.first as usize + hit.triangle as usize];
        let (b1, b2) = (hit.u, hit.v);
        // Barycentric position is more precise than org + t·dir far from the origin.
        let p = if 1.0 - b1 - b2 >= 0.0 {
            g.p0 + g.e1 * b1 + g.e2 * b2
        } else {
            org + dir * hit.t
        };
        let ng = if g.normal == Vec3A::ZERO {
            hit.ng.normalize_or(Vec3A::Z)
        } else {
            g.normal
        };
        let (ns, uv) = if mi.attr_first == u32::MAX {
            (ng, Vec2::ZERO)
        } else {
            let a = &self.attrs[mi.attr_first as usize + hit.triangle as usize];
            let uv = a.uv0 + a.duv1 * b1 + a.duv2 * b2;
            let ns = if mi.has_normals {
                let n = a.n0 + a.dn1 * b1 + a.dn2 * b2;
                let s = n.normalize_or(ng);
                let s = if s.dot(ng) < 0.0 { -s } else { s };
                if mi.tangent_first == u32::MAX {
                    s
                } else {
                    self.normal_mapped(mi, hit.triangle, b1, b2, uv, n, ng, s)
                }
            } else if mi.tangent_first == u32::MAX {
                ng
            } else {
                self.normal_mapped(mi, hit.triangle, b1, b2, uv, ng, ng, ng)
            };
            (ns, uv)
        };
        SurfacePoint {
            p,
            ng,
            ns,
            uv,
            bary: Vec2::new(b1, b2),
            material: mi.material,
            mesh: hit.mesh,
            triangle: hit.triangle,
        }
    }

    /// The shading normal of a normal-mapped triangle at barycentrics (b1, b2) and mesh
    /// coordinate `uv`: the normal texture's tangent-space normal, (2·rgb − 1) with X and
    /// Y scaled, in the frame of the interpolated tangent, bitangent and normal `n` (not
    /// normalised, as MikkTSpace's reference shader does), on the side of `ng` where `n`
    /// is. `fallback` (the unmapped shading normal) where the result is degenerate or
    /// would point below the geometric surface.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn normal_mapped(
        &self,
        mi: &MeshInfo,
        triangle: u32,
        b1: f32,
        b2: f32,
        uv: Vec2,
        n: Vec3A,
        ng: Vec3A,
        fallback: Vec3A,
    ) -> Vec3A {
        let Some((r, scale)) = self.materials[mi.material as usize].normal else {
            return fallback;
        };
        let tg = &self.tangents[mi.tangent_first as usize + triangle as usize];
        let t = tg.t0 + tg.dt1 * b1 + tg.dt2 * b2;
        let b = n.cross(t) * tg.sign;
        let c = self.texture_linear(&r, uv);
        let (x, y, z) = (
            (2.0 * c[0] - 1.0) * scale,
            (2.0 * c[1] - 1.0) * scale,
            2.0 * c[2] - 1.0,
        );
        let mapped = (t * x + b * y + n * z).normalize_or_zero();
        let mapped = if n.dot(ng) < 0.0 { -mapped } else { mapped };
        if mapped.dot(ng) > 0.0 {
            mapped
        } else {
            fallback
        }
    }

    /// Material of a surface point.
    #[inline]
    pub fn material(&self, sp: &SurfacePoint) -> &Material {
        &self.desc.materials[self.materials[sp.material as usize].source as usize]
    }

    /// The interpolated vertex colour (linear RGB) at a surface point; white for a mesh
    /// without vertex colours.
    #[inline]
    pub fn vertex_color(&self, sp: &SurfacePoint) -> Vec3A {
        let mi = &self.meshes[sp.mesh as usize];
        if mi.color_first == u32::MAX {
            return Vec3A::ONE;
        }
        let c = &self.colors[mi.color_first as usize + sp.triangle as usize];
        c.c0 + c.dc1 * sp.bary.x + c.dc2 * sp.bary.y
    }

    /// Bilinear lookup of a colour texture through reference `r` at mesh coordinate `uv`,
    /// decoded to linear RGB.
    pub fn texture_rgb(&self, r: &TextureRef, uv: Vec2) -> Vec3A {
        let tex = &self.desc.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return Vec3A::ONE;
        };
        let top = self.texel(tex, &t, 0, 0) * (1.0 - t.fx) + self.texel(tex, &t, 1, 0) * t.fx;
        let bottom = self.texel(tex, &t, 0, 1) * (1.0 - t.fx) + self.texel(tex, &t, 1, 1) * t.fx;
        top * (1.0 - t.fy) + bottom * t.fy
    }

    /// Bilinear lookup of a texture whose channels are linear: RGBA in [0, 1].
    fn texture_linear(&self, r: &TextureRef, uv: Vec2) -> [f32; 4] {
        let tex = &self.desc.textures[r.texture];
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
    /// equal to its bilinear weight, so the expected value is exactly [`texture_rgb`]'s.
    /// The path tracer averages many samples per pixel anyway, and one fetch instead of
    /// four cuts the cost of large textures, whose lookups are mostly cache misses.
    ///
    /// [`texture_rgb`]: ShadingScene::texture_rgb
    pub fn texture_rgb_stochastic(&self, r: &TextureRef, uv: Vec2, u: (f32, f32)) -> Vec3A {
        let tex = &self.desc.textures[r.texture];
        let Some(t) = footprint(tex, r, uv) else {
            return Vec3A::ONE;
        };
        self.texel(tex, &t, (u.0 < t.fx) as usize, (u.1 < t.fy) as usize)
    }

    /// [`Self::texture_rgb_stochastic`] of a texture whose four channels are linear
    /// (metallic-roughness, specular strength, transmission): RGBA in [0, 1].
    fn texture_linear_stochastic(&self, r: &TextureRef, uv: Vec2, u: (f32, f32)) -> [f32; 4] {
        let tex = &self.desc.textures[r.texture];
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

    /// Base colour (albedo) at a surface point: factor × texture × vertex colour.
    #[inline]
    pub fn base_color(&self, sp: &SurfacePoint) -> Vec3A {
        let m = &self.materials[sp.material as usize];
        match &m.reflection {
            Reflection::Textured(t) => {
                let tex = t.base_color.map_or(Vec3A::ONE, |r| self.texture_rgb(&r, sp.uv));
                let vc = if t.vertex_colors {
                    self.vertex_color(sp)
                } else {
                    Vec3A::ONE
                };
                m.base_color * tex * vc
            }
            _ => m.base_color,
        }
    }

    /// The BSDF at a surface point for a path vertex: textures are looked up
    /// stochastically ([`ShadingScene::texture_rgb_stochastic`]) with the two uniform
    /// numbers that `texel_u` draws only then (one pair for all of a material's textures),
    /// so untextured materials take no samples.
    #[inline]
    pub fn bsdf_sampled(&self, sp: &SurfacePoint, texel_u: impl FnOnce() -> (f32, f32)) -> Bsdf {
        let m = &self.materials[sp.material as usize];
        match &m.reflection {
            Reflection::Fixed(b) => *b,
            Reflection::Textured(t) => self.textured_bsdf(t, sp, texel_u()),
        }
    }

    #[inline]
    fn textured_bsdf(&self, t: &TexturedMaterial, sp: &SurfacePoint, u: (f32, f32)) -> Bsdf {
        let uv = sp.uv;
        let mut base = t.factors.base_color;
        if let Some(r) = &t.base_color {
            let c = self.texture_rgb_stochastic(r, uv, u);
            base = [base[0] * c[0], base[1] * c[1], base[2] * c[2]];
        }
        if t.vertex_colors {
            let c = self.vertex_color(sp);
            base = [base[0] * c[0], base[1] * c[1], base[2] * c[2]];
        }
        if let Some(b) = &t.base_only {
            return b.at(base);
        }
        let mut p = t.factors;
        p.base_color = base;
        if let Some(r) = &t.metallic_roughness {
            let c = self.texture_linear_stochastic(r, uv, u);
            p.roughness *= c[1];
            p.metallic *= c[2];
        }
        if let Specular::Dielectric { factor, color, .. } = &mut p.specular {
            if let Some(r) = &t.specular {
                *factor *= self.texture_linear_stochastic(r, uv, u)[3];
            }
            if let Some(r) = &t.specular_color {
                let c = self.texture_rgb_stochastic(r, uv, u);
                *color = [0, 1, 2].map(|k| color[k] * c[k]);
            }
        }
        if let Some(r) = &t.transmission {
            p.transmission *= self.texture_linear_stochastic(r, uv, u)[0];
        }
        p.bsdf()
    }

    /// Whether the material at a surface point emits.
    #[inline]
    pub fn is_emissive(&self, sp: &SurfacePoint) -> bool {
        self.materials[sp.material as usize].emissive
    }

    /// Emitted luminance towards `-dir` (cd/m² per channel); zero from the back of a
    /// one-sided emitter.
    #[inline]
    pub fn emission(&self, sp: &SurfacePoint, dir: Vec3A) -> Vec3A {
        self.emission_of(sp.material, sp.ng, sp.uv, dir)
    }

    /// [`ShadingScene::emission`] at barycentrics (b1, b2) of a triangle (a light sample),
    /// times the surface's expected presence there (its alpha coverage: 0 where a mask
    /// cuts it out; the coverage of a blended surface, which a ray finds with that
    /// probability).
    #[inline]
    pub fn emission_at(&self, mesh: u32, triangle: u32, b1: f32, b2: f32, dir: Vec3A) -> Vec3A {
        let material = self.meshes[mesh as usize].material;
        let normal = self.triangle(mesh, triangle).normal;
        let le = self.emission_of(material, normal, self.uv_at(mesh, triangle, b1, b2), dir);
        if self.desc.materials[self.materials[material as usize].source as usize].alpha_mode
            == AlphaMode::Opaque
        {
            le
        } else {
            le * self.coverage.weight(mesh, triangle, b1, b2)
        }
    }

    #[inline]
    fn emission_of(&self, material: u32, ng: Vec3A, uv: Vec2, dir: Vec3A) -> Vec3A {
        let m = &self.materials[material as usize];
        if !m.emissive || (!m.double_sided && ng.dot(dir) >= 0.0) {
            return Vec3A::ZERO;
        }
        match &m.emission_texture {
            Some(r) => m.emission_cd_m2 * self.texture_rgb(r, uv),
            None => m.emission_cd_m2,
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
        let desc = SceneDesc {
            textures: vec![Texture {
                name: "t".into(),
                width: w,
                height: h,
                rgba8,
            }],
            ..Default::default()
        };
        let shading = ShadingScene::new(&desc);
        let tex = &crate::scene::TextureRef::new(0);
        let mut s = Sampler::new(1, Stream::Pixel(0), 0);
        for uv in [
            Vec2::new(0.31, 0.47),
            Vec2::new(0.99, 0.02),
            Vec2::new(-0.2, 1.7),
        ] {
            let exact = shading.texture_rgb(tex, uv);
            let n = 200_000;
            let mut sum = Vec3A::ZERO;
            for _ in 0..n {
                sum += shading.texture_rgb_stochastic(tex, uv, s.next_2d());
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
