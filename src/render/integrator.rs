//! Radiance estimators: the unidirectional path tracer (next-event estimation to every
//! light, BSDF sampling, MIS with the power heuristic, Russian roulette) and the debug
//! integrators. The same code serves camera rays and virtual diffusors: a diffusor is a
//! path vertex with an ideal cosine receiver as its BSDF.

use glam::Vec3A;
use std::f32::consts::PI;

use super::bsdf::{Bsdf, BsdfAt};
use super::light::LightSet;
use super::sampler::Sampler;
use super::sampling::{power_heuristic, power_heuristic_over_pdf, Frame};
use super::shading::{ShadingScene, SurfacePoint};
use crate::accel::{Accel, RayKind, RayQuery};

/// Relative ray-origin offset: spawn points are pushed off the surface by this fraction of
/// their coordinate magnitude (~170 float ulps), so self-intersection cannot occur whatever
/// the scene's scale.
pub const RAY_EPSILON_REL: f32 = 2e-5;

/// Scale-aware offset distance at a point.
#[inline]
pub fn ray_epsilon(p: Vec3A) -> f32 {
    RAY_EPSILON_REL * (1.0 + p.abs().max_element())
}

/// Which estimator to run per camera sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntegratorKind {
    /// The path tracer (absolute photometric radiance).
    Path,
    /// Debug: albedo shaded by |cos| between view and normal (checks materials, textures).
    Debug,
    /// Debug: shading normals mapped to [0, 1]³.
    Normals,
}

/// Result of one camera sample.
#[derive(Debug, Clone, Copy)]
pub struct PathSample {
    /// Radiance estimate, cd/m² per channel.
    pub radiance: Vec3A,
    /// The first hit was self-emitting.
    pub first_hit_emissive: bool,
    /// Rays traced (closest-hit + shadow).
    pub rays: u32,
}

struct Vertex {
    p: Vec3A,
    /// Geometric normal on the side the path arrived from.
    ng: Vec3A,
    frame: Frame,
    /// The BSDF with the outgoing direction (towards the previous vertex) fixed.
    bsdf: BsdfAt,
}

/// The path tracer over one scene, generic over its ray queries (statically dispatched:
/// [`Accel`] in normal renders, a recording wrapper in benchmarks).
pub struct PathIntegrator<'a, Q: RayQuery = Accel> {
    /// Intersection queries.
    pub accel: &'a Q,
    /// Surface data.
    pub shading: ShadingScene<'a>,
    /// Lights.
    pub lights: LightSet,
    /// Maximum path length in segments.
    pub max_depth: u32,
    /// Depth at which Russian roulette starts.
    pub rr_depth: u32,
}

impl<'a, Q: RayQuery> PathIntegrator<'a, Q> {
    // Inlined: returned by value, the vertex was otherwise copied with memcpy (2 % of the
    // render pass's instructions).
    #[inline(always)]
    fn vertex(&self, sp: &SurfacePoint, wo: Vec3A, sampler: &mut Sampler) -> Vertex {
        let ng = if sp.ng.dot(wo) >= 0.0 { sp.ng } else { -sp.ng };
        let ns = if sp.ns.dot(ng) >= 0.0 { sp.ns } else { -sp.ns };
        // Where interpolated normals disagree with the view, shade with the true normal.
        let n = if ns.dot(wo) > 0.0 { ns } else { ng };
        let frame = Frame::new(n);
        Vertex {
            p: sp.p,
            ng,
            frame,
            bsdf: self
                .shading
                .bsdf_sampled(sp, || sampler.next_2d())
                .at(frame.to_local(wo)),
        }
    }

    /// One camera sample along `org + t·dir` (dir unit length).
    pub fn camera_sample(&self, org: Vec3A, dir: Vec3A, sampler: &mut Sampler) -> PathSample {
        let mut rays = 1;
        let Some(hit) = self
            .accel
            .trace(org, dir, 0.0, f32::INFINITY, RayKind::Camera)
        else {
            return PathSample {
                radiance: self.lights.sky().unwrap_or(Vec3A::ZERO),
                first_hit_emissive: false,
                rays,
            };
        };
        let sp = self.shading.surface(org, dir, &hit);
        let le = self.shading.emission(&sp, dir);
        let mut l = le;
        if self.max_depth > 1 {
            let v = self.vertex(&sp, -dir, sampler);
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
    pub fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32) {
        let frame = Frame::new(n);
        let v = Vertex {
            p,
            ng: n,
            frame,
            bsdf: Bsdf::cosine_receiver().at(Vec3A::Z),
        };
        let mut e = Vec3A::ZERO;
        let mut rays = 0;
        // The receiver's f·cos/pdf is π (f = 1, cosine pdf cos/π): its throughput starts at
        // π, not at ≤ 1 like a camera path's, so Russian roulette judges beta / π.
        self.continue_path(v, Vec3A::ONE, 0, PI, sampler, &mut e, &mut rays);
        (e, rays)
    }

    /// Extend a path from vertex `v`; `beta_scale` is the throughput that counts as "full"
    /// for Russian roulette (survival probability min(max(beta) / beta_scale, 0.95)).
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
            if depth >= self.max_depth {
                return;
            }
            let origin = v.p + v.ng * ray_epsilon(v.p);

            // Next-event estimation.
            let u_light = sampler.next_f32();
            let u_pos = sampler.next_2d();
            if let Some((li, prob)) = self.lights.choose(u_light) {
                let sample =
                    self.lights
                        .sample(li, prob, origin, v.frame.n, u_pos, |m, t, b1, b2, wi| {
                            self.shading.emission_at(m, t, b1, b2, wi)
                        });
                if let Some(ls) = sample {
                    if ls.wi.dot(v.ng) > 0.0 {
                        let wi_local = v.frame.to_local(ls.wi);
                        let (f, pdf_bsdf) = v.bsdf.eval(wi_local);
                        let weight = if ls.is_delta {
                            1.0
                        } else {
                            power_heuristic_over_pdf(ls.pdf, pdf_bsdf)
                        };
                        let contrib = beta * f * (wi_local.z * weight) * ls.value;
                        if contrib.max_element() > 0.0 {
                            let tfar = if ls.distance.is_finite() {
                                ls.distance - 2.0 * ray_epsilon(ls.point)
                            } else {
                                f32::INFINITY
                            };
                            *rays += 1;
                            if tfar > 0.0 && !self.accel.blocked(origin, ls.wi, 0.0, tfar) {
                                *l += contrib;
                            }
                        }
                    }
                }
            }

            // BSDF sampling for the next segment.
            let u_lobe = sampler.next_f32();
            let (u1, u2) = sampler.next_2d();
            let Some(bs) = v.bsdf.sample(u_lobe, u1, u2) else {
                return;
            };
            let wi = v.frame.to_world(bs.wi);
            if wi.dot(v.ng) <= 0.0 {
                return;
            }
            beta *= bs.f * (bs.wi.z / bs.pdf);
            *rays += 1;
            let Some(hit) = self
                .accel
                .trace(origin, wi, 0.0, f32::INFINITY, RayKind::Bounce)
            else {
                if let Some(sky) = self.lights.sky() {
                    let pdf_light = self.lights.sky_probability() * wi.dot(v.frame.n).max(0.0) / PI;
                    *l += beta * sky * power_heuristic(bs.pdf, pdf_light);
                }
                return;
            };
            let sp = self.shading.surface(origin, wi, &hit);
            let le = self.shading.emission(&sp, wi);
            if le.max_element() > 0.0 {
                let prob = self.lights.triangle_probability(sp.mesh, sp.triangle);
                let area = self.shading.triangle(sp.mesh, sp.triangle).area;
                let dist2 = (sp.p - origin).length_squared();
                let cos_l = sp.ng.dot(wi).abs().max(1e-8);
                let pdf_light = if area > 0.0 {
                    prob * dist2 / (area * cos_l)
                } else {
                    0.0
                };
                *l += beta * le * power_heuristic(bs.pdf, pdf_light);
            }
            depth += 1;
            if depth >= self.rr_depth {
                let q = (beta.max_element() / beta_scale).min(0.95);
                if q <= 0.0 || sampler.next_f32() >= q {
                    return;
                }
                beta *= q.recip();
            }
            v = self.vertex(&sp, -wi, sampler);
        }
    }

    /// Debug estimators: albedo shaded by |cos θ| or the shading normal.
    pub fn debug_sample(&self, kind: IntegratorKind, org: Vec3A, dir: Vec3A) -> PathSample {
        let Some(hit) = self
            .accel
            .trace(org, dir, 0.0, f32::INFINITY, RayKind::Camera)
        else {
            return PathSample {
                radiance: Vec3A::ZERO,
                first_hit_emissive: false,
                rays: 1,
            };
        };
        let sp = self.shading.surface(org, dir, &hit);
        let emissive = self.shading.emission(&sp, dir).max_element() > 0.0;
        let radiance = match kind {
            IntegratorKind::Normals => sp.ns * 0.5 + Vec3A::splat(0.5),
            _ => self.shading.base_color(&sp) * (0.2 + 0.8 * sp.ns.dot(dir).abs()),
        };
        PathSample {
            radiance,
            first_hit_emissive: emissive,
            rays: 1,
        }
    }
}
