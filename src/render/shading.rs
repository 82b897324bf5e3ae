//! Render-time view of the scene description: surface points at hits (positions, normals,
//! texture lookups, BSDFs, emission). Derived once per render from a `SceneDesc`.

use glam::{Vec2, Vec3A};

use super::bsdf::Bsdf;
use crate::accel::Hit;
use crate::scene::{Material, SceneDesc, Texture};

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
    /// Material index.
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

/// Scene data the integrator reads at hits.
pub struct ShadingScene<'a> {
    /// The scene description.
    pub desc: &'a SceneDesc,
    lut: [f32; 256],
    /// Per mesh, per triangle.
    triangles: Vec<Vec<TriangleData>>,
}

impl<'a> ShadingScene<'a> {
    /// Wrap a scene description.
    pub fn new(desc: &'a SceneDesc) -> Self {
        let triangles = desc
            .meshes
            .iter()
            .map(|m| {
                m.indices
                    .iter()
                    .map(|t| {
                        TriangleData::new(
                            Vec3A::from(m.positions[t[0] as usize]),
                            Vec3A::from(m.positions[t[1] as usize]),
                            Vec3A::from(m.positions[t[2] as usize]),
                        )
                    })
                    .collect()
            })
            .collect();
        ShadingScene {
            desc,
            lut: srgb_lut(),
            triangles,
        }
    }

    /// Precomputed data of a triangle.
    #[inline]
    pub fn triangle(&self, mesh: u32, triangle: u32) -> &TriangleData {
        &self.triangles[mesh as usize][triangle as usize]
    }

    /// The surface point of a hit on the ray `org + t·dir`.
    #[inline]
    pub fn surface(&self, org: Vec3A, dir: Vec3A, hit: &Hit) -> SurfacePoint {
        let mesh = &self.desc.meshes[hit.mesh as usize];
        let [i0, i1, i2] = mesh.indices[hit.triangle as usize];
        let (i0, i1, i2) = (i0 as usize, i1 as usize, i2 as usize);
        let (b1, b2) = (hit.u, hit.v);
        let b0 = 1.0 - b1 - b2;
        let p0 = Vec3A::from(mesh.positions[i0]);
        let p1 = Vec3A::from(mesh.positions[i1]);
        let p2 = Vec3A::from(mesh.positions[i2]);
        // Barycentric position is more precise than org + t·dir far from the origin.
        let p = if b0 >= 0.0 {
            p0 * b0 + p1 * b1 + p2 * b2
        } else {
            org + dir * hit.t
        };
        let ng = self.triangle(hit.mesh, hit.triangle).normal;
        let ng = if ng == Vec3A::ZERO {
            hit.ng.normalize_or(Vec3A::Z)
        } else {
            ng
        };
        let ns = match &mesh.normals {
            Some(n) => {
                let s = Vec3A::from(n[i0]) * b0 + Vec3A::from(n[i1]) * b1 + Vec3A::from(n[i2]) * b2;
                let s = s.normalize_or(ng);
                if s.dot(ng) < 0.0 {
                    -s
                } else {
                    s
                }
            }
            None => ng,
        };
        let uv = match &mesh.uvs {
            Some(t) => t[i0] * b0 + t[i1] * b1 + t[i2] * b2,
            None => Vec2::ZERO,
        };
        SurfacePoint {
            p,
            ng,
            ns,
            uv,
            material: mesh.material as u32,
            mesh: hit.mesh,
            triangle: hit.triangle,
        }
    }

    /// Material of a surface point.
    #[inline]
    pub fn material(&self, sp: &SurfacePoint) -> &Material {
        &self.desc.materials[sp.material as usize]
    }

    /// Bilinear, repeat-wrapped lookup of a colour texture, decoded to linear RGB.
    pub fn texture_rgb(&self, tex: &Texture, uv: Vec2) -> Vec3A {
        let (w, h) = (tex.width as usize, tex.height as usize);
        if w == 0 || h == 0 {
            return Vec3A::ONE;
        }
        let x = uv.x * w as f32 - 0.5;
        let y = uv.y * h as f32 - 0.5;
        let (fx, fy) = (x - x.floor(), y - y.floor());
        // Wrap once per axis (two divisions instead of eight); the +1 neighbour wraps to 0.
        let x0 = (x.floor() as i64).rem_euclid(w as i64) as usize;
        let y0 = (y.floor() as i64).rem_euclid(h as i64) as usize;
        let xs = [x0, if x0 + 1 == w { 0 } else { x0 + 1 }];
        let ys = [y0, if y0 + 1 == h { 0 } else { y0 + 1 }];
        let texel = |dx: usize, dy: usize| {
            let c = tex.rgba8[ys[dy] * w + xs[dx]];
            Vec3A::new(
                self.lut[c[0] as usize],
                self.lut[c[1] as usize],
                self.lut[c[2] as usize],
            )
        };
        let top = texel(0, 0) * (1.0 - fx) + texel(1, 0) * fx;
        let bottom = texel(0, 1) * (1.0 - fx) + texel(1, 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Base colour (albedo) at a surface point.
    #[inline]
    pub fn base_color(&self, sp: &SurfacePoint) -> Vec3A {
        let m = self.material(sp);
        let mut c = Vec3A::from(m.base_color);
        if let Some(t) = m.base_color_texture {
            c *= self.texture_rgb(&self.desc.textures[t.texture], sp.uv);
        }
        c
    }

    /// The BSDF at a surface point.
    #[inline]
    pub fn bsdf(&self, sp: &SurfacePoint) -> Bsdf {
        let m = self.material(sp);
        let base = self.base_color(sp);
        match m.specular {
            Some(ks) => Bsdf::diffuse_specular(base, Vec3A::from(ks), m.roughness),
            None => Bsdf::metallic_roughness(base, m.metallic, m.roughness),
        }
    }

    /// Emitted luminance towards `-dir` (cd/m² per channel); zero from the back of a
    /// one-sided emitter.
    #[inline]
    pub fn emission(&self, sp: &SurfacePoint, dir: Vec3A) -> Vec3A {
        let m = self.material(sp);
        if !m.is_emissive() || (!m.double_sided && sp.ng.dot(dir) >= 0.0) {
            return Vec3A::ZERO;
        }
        let mut e = Vec3A::from(m.emission_cd_m2);
        if let Some(t) = m.emission_texture {
            e *= self.texture_rgb(&self.desc.textures[t.texture], sp.uv);
        }
        e
    }
}
