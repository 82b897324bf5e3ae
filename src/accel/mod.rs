//! Ray–scene intersection: builds an Embree 4 scene from a [`SceneDesc`] and answers
//! closest-hit and occlusion queries. The unsafe FFI lives in [`embree`] alone.

pub mod embree;

use crate::scene::SceneDesc;
use glam::Vec3A;

/// A surface hit.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance along the (not necessarily unit) ray direction.
    pub t: f32,
    /// Mesh index in the scene description.
    pub mesh: u32,
    /// Triangle index within the mesh.
    pub triangle: u32,
    /// Barycentric coordinates (weights of vertices 1 and 2).
    pub u: f32,
    /// See `u`.
    pub v: f32,
    /// Unnormalised geometric normal (front face = counter-clockwise winding).
    pub ng: Vec3A,
}

/// The acceleration structure of one scene.
pub struct Accel {
    scene: embree::Scene,
}

impl Accel {
    /// Build the BVH for all meshes of `desc`; `threads` limits Embree's build threads.
    pub fn build(desc: &SceneDesc, threads: usize) -> crate::Result<Accel> {
        let device = embree::Device::new(threads)?;
        let buffers = desc
            .meshes
            .iter()
            .map(|m| {
                let pos: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
                embree::TriangleBuffers::new(&pos, &m.indices)
            })
            .collect();
        Ok(Accel {
            scene: embree::Scene::build(&device, buffers, true)?,
        })
    }

    /// Embree's runtime version number (40400 = 4.4.0).
    pub fn embree_version(&self) -> i64 {
        self.scene.device().version()
    }

    /// Closest hit along `org + t·dir` for t in (tnear, tfar).
    #[inline]
    pub fn intersect(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> Option<Hit> {
        let mut rh = embree::RTCRayHit::new(org.to_array(), dir.to_array(), tnear, tfar);
        self.scene.intersect(&mut rh);
        if rh.hit.geom_id == embree::INVALID_GEOMETRY_ID {
            return None;
        }
        Some(Hit {
            t: rh.ray.tfar,
            mesh: rh.hit.geom_id,
            triangle: rh.hit.prim_id,
            u: rh.hit.u,
            v: rh.hit.v,
            ng: Vec3A::new(rh.hit.ng_x, rh.hit.ng_y, rh.hit.ng_z),
        })
    }

    /// Whether anything blocks `org + t·dir` for t in (tnear, tfar).
    #[inline]
    pub fn occluded(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> bool {
        let mut ray = embree::RTCRay::new(org.to_array(), dir.to_array(), tnear, tfar);
        self.scene.occluded(&mut ray)
    }
}
