//! Ray–scene intersection: builds an Embree 4 scene from a [`SceneDesc`] and answers
//! closest-hit and occlusion queries. The unsafe FFI lives in [`embree`] alone. Meshes
//! whose material is masked or blended ([`coverage`]) get a hit filter, so every query
//! passes through where they do not exist; the others are plain triangle meshes.

pub mod coverage;
pub mod embree;

use crate::scene::SceneDesc;
use glam::Vec3A;
use std::sync::Mutex;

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

/// Embree build settings. The defaults are what renders use; `benches/levers.rs`
/// measures the alternatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildOptions {
    /// `RTC_BUILD_QUALITY_HIGH` (spatial splits) instead of `MEDIUM`.
    pub high_quality: bool,
    /// `RTC_SCENE_FLAG_ROBUST`: watertight triangle tests, so no ray slips through a shared
    /// edge of a closed box (a light meter inside it would read light that is not there).
    pub robust: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            high_quality: true,
            robust: true,
        }
    }
}

impl Accel {
    /// Build the BVH for all meshes of `desc`; `threads` limits Embree's build threads.
    pub fn build(desc: &SceneDesc, threads: usize) -> crate::Result<Accel> {
        Self::build_with(desc, threads, BuildOptions::default())
    }

    /// [`Self::build`] with explicit Embree build settings.
    pub fn build_with(
        desc: &SceneDesc,
        threads: usize,
        options: BuildOptions,
    ) -> crate::Result<Accel> {
        let device = embree::Device::new(threads)?;
        let coverage = coverage::Coverage::new(desc);
        let buffers = desc
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let pos: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
                let mesh = embree::TriangleBuffers::new(&pos, &m.indices);
                match coverage.mesh(i) {
                    None => mesh,
                    Some(c) => {
                        let c = c.clone();
                        mesh.with_filter(Box::new(move |h| {
                            c.present(h.prim_id, h.u, h.v, h.org, h.dir)
                        }))
                    }
                }
            })
            .collect();
        Ok(Accel {
            scene: embree::Scene::build(&device, buffers, options.high_quality, options.robust)?,
        })
    }

    /// The bare Embree scene (for benchmarks that call `rtcIntersect1`/`rtcOccluded1`
    /// directly).
    pub fn embree_scene(&self) -> &embree::Scene {
        &self.scene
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

/// Why a ray is traced (recorded by [`RayRecorder`]; ignored by [`Accel`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RayKind {
    /// Primary ray from the camera (closest hit).
    Camera,
    /// Path continuation from a surface or a diffusor (closest hit).
    Bounce,
    /// Next-event shadow ray (occlusion).
    Shadow,
}

/// The ray queries the integrator makes. Implemented by [`Accel`] (the normal path; the
/// integrator is generic over this trait, so calls are statically dispatched and inlined)
/// and by [`RayRecorder`] (which records every ray for replay benchmarks).
pub trait RayQuery: Sync {
    /// The accelerator underneath (for queries that are not part of the render pass).
    fn accel(&self) -> &Accel;
    /// Closest hit along `org + t·dir` for t in (tnear, tfar).
    fn trace(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32, kind: RayKind) -> Option<Hit>;
    /// Whether anything blocks `org + t·dir` for t in (tnear, tfar).
    fn blocked(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> bool;
}

impl RayQuery for Accel {
    #[inline(always)]
    fn accel(&self) -> &Accel {
        self
    }
    #[inline(always)]
    fn trace(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32, _kind: RayKind) -> Option<Hit> {
        self.intersect(org, dir, tnear, tfar)
    }
    #[inline(always)]
    fn blocked(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> bool {
        self.occluded(org, dir, tnear, tfar)
    }
}

/// One traced ray, as the integrator issued it.
#[derive(Debug, Clone, Copy)]
pub struct RecordedRay {
    /// Origin.
    pub org: [f32; 3],
    /// Direction (not necessarily unit length).
    pub dir: [f32; 3],
    /// Start of the interval.
    pub tnear: f32,
    /// End of the interval.
    pub tfar: f32,
    /// Camera, bounce or shadow ray.
    pub kind: RayKind,
}

/// An [`Accel`] that records every query in issue order (one lock per ray: for recording
/// only, never for timing). With one render thread the order is the render's own order.
pub struct RayRecorder {
    accel: Accel,
    rays: Mutex<Vec<RecordedRay>>,
}

impl RayRecorder {
    /// Wrap an accelerator.
    pub fn new(accel: Accel) -> Self {
        RayRecorder {
            accel,
            rays: Mutex::new(Vec::new()),
        }
    }

    /// The recorded rays and the accelerator.
    pub fn into_parts(self) -> (Accel, Vec<RecordedRay>) {
        let rays = self.rays.into_inner().unwrap_or_else(|e| e.into_inner());
        (self.accel, rays)
    }

    fn push(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32, kind: RayKind) {
        let r = RecordedRay {
            org: org.to_array(),
            dir: dir.to_array(),
            tnear,
            tfar,
            kind,
        };
        self.rays.lock().unwrap_or_else(|e| e.into_inner()).push(r);
    }
}

impl RayQuery for RayRecorder {
    fn accel(&self) -> &Accel {
        &self.accel
    }
    fn trace(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32, kind: RayKind) -> Option<Hit> {
        self.push(org, dir, tnear, tfar, kind);
        self.accel.intersect(org, dir, tnear, tfar)
    }
    fn blocked(&self, org: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> bool {
        self.push(org, dir, tnear, tfar, RayKind::Shadow);
        self.accel.occluded(org, dir, tnear, tfar)
    }
}
