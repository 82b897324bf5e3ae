//! Where a surface exists: glTF's alpha coverage (`alphaMode` MASK and BLEND). The
//! accelerator's hit filter asks [`MeshCoverage::present`] for every candidate hit on a
//! masked or blended mesh, so camera, bounce and shadow rays all pass through the missing
//! parts; shading weighs light samples on such emitters with [`Coverage::weight`].
//!
//! The coverage at a point is the material's alpha factor × the base colour texture's
//! alpha (linear, bilinear with the texture's sampler and transform) × the vertex colour's
//! alpha. MASK keeps the points where it reaches the cutoff. BLEND keeps a point with
//! probability equal to the coverage (stochastic transparency): the decision is a hash of
//! the ray and the triangle, so it is deterministic, the same for the same ray in any
//! order, and independent between rays.

use std::sync::Arc;

use glam::Vec2;

use crate::scene::{AlphaMode, Material, Mesh, SceneDesc, TextureRef};
use crate::texture::{transformed_uv, Footprint};

/// The coverage of every mesh of a scene (None for meshes that exist everywhere).
#[derive(Default)]
pub struct Coverage {
    meshes: Vec<Option<Arc<MeshCoverage>>>,
}

/// The coverage of one mesh whose material is masked or blended.
pub struct MeshCoverage {
    mesh: u32,
    mode: AlphaMode,
    alpha: f32,
    /// Per triangle, per corner: texture coordinate and vertex colour alpha.
    corners: Vec<[(Vec2, f32); 3]>,
    texture: Option<AlphaTexture>,
}

/// The alpha channel of a base colour texture as one material reads it.
struct AlphaTexture {
    reference: TextureRef,
    width: u32,
    height: u32,
    alpha: Arc<Vec<u8>>,
}

impl Coverage {
    /// The coverage of the meshes of `desc`.
    pub fn new(desc: &SceneDesc) -> Self {
        let mut planes: Vec<Option<Arc<Vec<u8>>>> = vec![None; desc.textures.len()];
        let meshes = desc
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let mat = desc.materials.get(m.material)?;
                MeshCoverage::new(i as u32, m, mat, desc, &mut planes).map(Arc::new)
            })
            .collect();
        Coverage { meshes }
    }

    /// The coverage of mesh `mesh`, if it is masked or blended.
    pub fn mesh(&self, mesh: usize) -> Option<&Arc<MeshCoverage>> {
        self.meshes.get(mesh)?.as_ref()
    }

    /// The expected presence of a point at barycentrics (b1, b2) of a triangle: 1 for an
    /// opaque mesh, 0 or 1 for a masked one, the coverage for a blended one.
    #[inline]
    pub fn weight(&self, mesh: u32, triangle: u32, b1: f32, b2: f32) -> f32 {
        match self.mesh(mesh as usize) {
            None => 1.0,
            Some(c) => {
                let a = c.alpha_at(triangle, b1, b2);
                match c.mode {
                    AlphaMode::Mask(cutoff) => (a >= cutoff) as u32 as f32,
                    _ => a.clamp(0.0, 1.0),
                }
            }
        }
    }
}

impl MeshCoverage {
    fn new(
        index: u32,
        m: &Mesh,
        mat: &Material,
        desc: &SceneDesc,
        planes: &mut [Option<Arc<Vec<u8>>>],
    ) -> Option<Self> {
        if mat.alpha_mode == AlphaMode::Opaque {
            return None;
        }
        let texture = mat.base_color_texture.and_then(|r| {
            let t = desc.textures.get(r.texture)?;
            let alpha = planes
                .get_mut(r.texture)?
                .get_or_insert_with(|| Arc::new(t.rgba8.iter().map(|c| c[3]).collect()))
                .clone();
            Some(AlphaTexture {
                reference: r,
                width: t.width,
                height: t.height,
                alpha,
            })
        });
        let vertex_alpha = m
            .colors
            .as_ref()
            .is_some_and(|c| c.iter().any(|c| c[3] != 1.0));
        // A coverage that is the same everywhere and keeps everything needs no test.
        let constant = texture.is_none() && !vertex_alpha;
        let keeps_all = match mat.alpha_mode {
            AlphaMode::Mask(cutoff) => mat.alpha >= cutoff,
            _ => mat.alpha >= 1.0,
        };
        if constant && keeps_all {
            return None;
        }
        let corner = |i: u32| {
            let i = i as usize;
            let uv = m
                .uvs
                .as_ref()
                .and_then(|u| u.get(i).copied())
                .unwrap_or(Vec2::ZERO);
            let a = m
                .colors
                .as_ref()
                .and_then(|c| c.get(i))
                .map_or(1.0, |c| c[3]);
            (uv, a)
        };
        Some(MeshCoverage {
            mesh: index,
            mode: mat.alpha_mode,
            alpha: mat.alpha,
            corners: m.indices.iter().map(|t| t.map(corner)).collect(),
            texture,
        })
    }

    /// The coverage at barycentrics (b1, b2) of triangle `triangle`.
    #[inline]
    pub fn alpha_at(&self, triangle: u32, b1: f32, b2: f32) -> f32 {
        let Some(&[(uv0, a0), (uv1, a1), (uv2, a2)]) = self.corners.get(triangle as usize) else {
            return self.alpha;
        };
        let vertex = a0 + (a1 - a0) * b1 + (a2 - a0) * b2;
        let texel = match &self.texture {
            None => 1.0,
            Some(t) => {
                let uv = uv0 + (uv1 - uv0) * b1 + (uv2 - uv0) * b2;
                t.alpha_at(uv)
            }
        };
        self.alpha * texel * vertex
    }

    /// Whether the surface exists where the ray `org + t·dir` meets triangle `triangle` at
    /// barycentrics (b1, b2).
    #[inline]
    pub fn present(&self, triangle: u32, b1: f32, b2: f32, org: [f32; 3], dir: [f32; 3]) -> bool {
        let a = self.alpha_at(triangle, b1, b2);
        match self.mode {
            AlphaMode::Mask(cutoff) => a >= cutoff,
            _ => presence_number(self.mesh, triangle, org, dir) < a,
        }
    }
}

impl AlphaTexture {
    /// Bilinear alpha in [0, 1] at mesh coordinate `uv`.
    fn alpha_at(&self, uv: Vec2) -> f32 {
        let r = &self.reference;
        let Some(f) = Footprint::new(self.width, self.height, transformed_uv(r, uv), r.sampling)
        else {
            return 1.0;
        };
        let at = |dx, dy| {
            self.alpha
                .get(f.index(self.width, dx, dy))
                .map_or(1.0, |&a| a as f32 * (1.0 / 255.0))
        };
        let top = at(0, 0) * (1.0 - f.fx) + at(1, 0) * f.fx;
        let bottom = at(0, 1) * (1.0 - f.fx) + at(1, 1) * f.fx;
        top * (1.0 - f.fy) + bottom * f.fy
    }
}

/// A number in [0, 1) from the ray and the triangle (SplitMix64's finaliser over their
/// bits): uniform and independent between distinct rays, the same for the same ray.
#[inline]
fn presence_number(mesh: u32, triangle: u32, org: [f32; 3], dir: [f32; 3]) -> f32 {
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    let pair = |a: f32, b: f32| (u64::from(a.to_bits()) << 32) | u64::from(b.to_bits());
    let mut h = mix((u64::from(mesh) << 32 | u64::from(triangle)) ^ 0x9E37_79B9_7F4A_7C15);
    for w in [
        pair(org[0], org[1]),
        pair(org[2], dir[0]),
        pair(dir[1], dir[2]),
    ] {
        h = mix(h.wrapping_add(0x9E37_79B9_7F4A_7C15) ^ w);
    }
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The presence numbers of many rays are uniform: their mean is ½ and the share
    /// below 0.3 is 0.3, each within 4 standard errors.
    #[test]
    fn presence_numbers_are_uniform() {
        let n = 200_000;
        let (mut sum, mut below) = (0.0f64, 0u32);
        for k in 0..n {
            let x = k as f32 * 1e-3;
            let u = presence_number(3, k % 7, [x, 0.5, -x], [0.0, -1.0, (k as f32).sin()]);
            assert!((0.0..1.0).contains(&u));
            sum += u as f64;
            below += (u < 0.3) as u32;
        }
        let mean = sum / n as f64;
        assert!(
            (mean - 0.5).abs() < 4.0 * (1.0 / 12.0f64 / n as f64).sqrt(),
            "{mean}"
        );
        let share = below as f64 / n as f64;
        assert!(
            (share - 0.3).abs() < 4.0 * (0.21 / n as f64).sqrt(),
            "{share}"
        );
    }
}
