//! The path tracer one path at a time — the readable reference of the renderer. A camera
//! sample or a diffusor sample is one path: next-event estimation to one light per vertex,
//! BSDF sampling, MIS with the power heuristic, Russian roulette (the stages of
//! [`super::vertex`]). The render pass runs the same paths in batches
//! ([`super::batch`]), which tests require to give these bits. The debug estimators are
//! here too (one camera ray each), and the illuminance image's estimator.

use glam::Vec3A;
use std::f32::consts::PI;

use super::sampler::Sampler;
use super::settings::IntegratorKind;
use super::vertex::{origin_towards, spawn_origin, PathSample, Stages, Vertex};
use crate::accel::{Accel, RayKind, RayQuery};

/// The path tracer over one scene, generic over its ray queries (statically dispatched:
/// [`Accel`] in normal renders, a recording wrapper in benchmarks).
pub(crate) struct PathIntegrator<'a, Q: RayQuery = Accel> {
    /// Intersection queries.
    pub accel: &'a Q,
    /// What happens at each vertex.
    pub stages: Stages<'a>,
}

impl<Q: RayQuery> PathIntegrator<'_, Q> {
    /// One camera sample along `org + t·dir` (dir unit length). The film runs its samples
    /// in batches ([`super::batch`]); this is their reference, which they match bit for bit.
    pub fn camera_sample(&self, org: Vec3A, dir: Vec3A, sampler: &mut Sampler) -> PathSample {
        let mut rays = 1;
        let Some(hit) = self
            .accel
            .trace(org, dir, 0.0, f32::INFINITY, RayKind::Camera)
        else {
            return PathSample {
                radiance: self.stages.lights.background(dir).unwrap_or(Vec3A::ZERO),
                first_hit_emissive: false,
                rays,
            };
        };
        let sp = self.stages.shading.surface(org, dir, &hit);
        let le = self.stages.shading.emission(&sp, dir);
        let mut l = le;
        if self.stages.max_depth > 1 {
            let v = self.stages.vertex(&sp, -dir, sampler);
            self.continue_path(v, Vec3A::ONE, 1, 1.0, sampler, &mut l, &mut rays);
        }
        PathSample {
            radiance: l,
            first_hit_emissive: le.max_element() > 0.0,
            rays,
        }
    }

    /// One sample of the RGB irradiance (lux) on an ideal one-sided cosine receiver at `p`
    /// with unit normal `n`: direct light by NEE + cosine sampling with MIS, indirect light by
    /// continuing the paths. Returns the estimate and the number of rays traced.
    ///
    /// The receiver is a path vertex at depth 1, as a surface seen by the camera is: with
    /// `max_depth` D it gathers the light of paths of up to D − 1 further segments, exactly
    /// what a white Lambertian surface in its place would reflect into a camera pixel.
    pub fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32) {
        let v = Vertex::receiver(p, n);
        let mut e = Vec3A::ZERO;
        let mut rays = 0;
        // The receiver's f·cos/pdf is π (f = 1, cosine pdf cos/π): its throughput starts at
        // π, not at ≤ 1 like a camera path's, so Russian roulette judges beta / π.
        self.continue_path(v, Vec3A::ONE, 1, PI, sampler, &mut e, &mut rays);
        (e, rays)
    }

    /// One sample of an illuminance image: the RGB irradiance (lux) on the side facing the
    /// camera of the first surface along `org + t·dir`, by [`Self::irradiance_sample`] (so a
    /// pixel reads what a diffusor lying on that surface would). Zero where the ray escapes.
    pub fn illuminance_sample(&self, org: Vec3A, dir: Vec3A, sampler: &mut Sampler) -> PathSample {
        let Some(sp) = self.first_surface(org, dir) else {
            return PathSample::ESCAPED_FROM_CAMERA;
        };
        let n = if sp.ng.dot(dir) < 0.0 { sp.ng } else { -sp.ng };
        let (e, rays) = self.irradiance_sample(sp.p, n, sampler);
        PathSample {
            radiance: e,
            first_hit_emissive: false,
            rays: rays + 1,
        }
    }

    /// Extend a path from vertex `v`; `beta_scale` is the throughput that counts as "full"
    /// for Russian roulette (survival probability min(max(beta) / beta_scale, 0.95)).
    /// Each step is a stage of [`Stages`], which the batched executor ([`super::batch`])
    /// calls in the same order, so both give the same bits.
    #[allow(clippy::too_many_arguments)]
    fn continue_path(
        &self,
        mut v: Vertex,
        mut beta: Vec3A,
        mut depth: u32,
        beta_scale: f32,
        sampler: &mut Sampler,
        l: &mut Vec3A,
        rays: &mut u32,
    ) {
        loop {
            if depth >= self.stages.max_depth {
                return;
            }
            let origin = spawn_origin(&v);
            if let Some(shadow) = self.stages.light_sample(&v, origin, beta, sampler) {
                *rays += 1;
                let from = origin_towards(&v, origin, shadow.dir);
                if shadow.tfar > 0.0 && !self.accel.blocked(from, shadow.dir, 0.0, shadow.tfar) {
                    *l += shadow.contrib;
                }
            }
            let Some(bounce) = self.stages.bsdf_bounce(&v, origin, &mut beta, sampler) else {
                return;
            };
            *rays += 1;
            let Some(hit) = self.accel.trace(
                bounce.origin,
                bounce.dir,
                0.0,
                f32::INFINITY,
                RayKind::Bounce,
            ) else {
                if let Some(c) = self
                    .stages
                    .escaped(&v.light_receiver(origin), &bounce, beta)
                {
                    *l += c;
                }
                return;
            };
            let sp = self.stages.shading.surface(bounce.origin, bounce.dir, &hit);
            if let Some(c) = self
                .stages
                .landed(&sp, &bounce, beta, &v.light_receiver(origin))
            {
                *l += c;
            }
            depth += 1;
            if !self.stages.roulette(depth, &mut beta, beta_scale, sampler) {
                return;
            }
            v = self.stages.vertex(&sp, -bounce.dir, sampler);
        }
    }

    /// The surface a camera ray hits first, if any.
    fn first_surface(&self, org: Vec3A, dir: Vec3A) -> Option<super::shading::SurfacePoint> {
        let hit = self
            .accel
            .trace(org, dir, 0.0, f32::INFINITY, RayKind::Camera)?;
        Some(self.stages.shading.surface(org, dir, &hit))
    }

    /// Debug estimators: albedo shaded by |cos θ| or the shading normal.
    pub fn debug_sample(&self, kind: IntegratorKind, org: Vec3A, dir: Vec3A) -> PathSample {
        let Some(sp) = self.first_surface(org, dir) else {
            return PathSample::ESCAPED_FROM_CAMERA;
        };
        let emissive = self.stages.shading.emission(&sp, dir).max_element() > 0.0;
        let radiance = match kind {
            IntegratorKind::Normals => sp.ns * 0.5 + Vec3A::splat(0.5),
            _ => self.stages.shading.base_color(&sp) * (0.2 + 0.8 * sp.ns.dot(dir).abs()),
        };
        PathSample {
            radiance,
            first_hit_emissive: emissive,
            rays: 1,
        }
    }
}
