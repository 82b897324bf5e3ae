//! Radiance estimators: the unidirectional path tracer (next-event estimation to every
//! light, BSDF sampling, MIS with the power heuristic, Russian roulette) and the debug
//! integrators. The same code serves camera rays and virtual diffusors: a diffusor is a
//! path vertex with an ideal cosine receiver as its BSDF.

use glam::Vec3A;
use std::f32::consts::PI;

use super::bsdf::{Bsdf, BsdfAt};
use super::light::{LightSample, LightSet};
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

/// A path vertex ready to be extended.
pub(super) struct Vertex {
    pub(super) p: Vec3A,
    /// Geometric normal on the side the path arrived from.
    pub(super) ng: Vec3A,
    pub(super) frame: Frame,
    /// The BSDF with the outgoing direction (towards the previous vertex) fixed.
    pub(super) bsdf: BsdfAt,
}

impl Vertex {
    /// A virtual diffusor at `p` facing unit normal `n`: an ideal cosine receiver.
    #[inline]
    pub(super) fn receiver(p: Vec3A, n: Vec3A) -> Vertex {
        Vertex {
            p,
            ng: n,
            frame: Frame::new(n),
            bsdf: Bsdf::cosine_receiver().at([0.0, 0.0, 1.0], true),
        }
    }
}

/// Where the next rays of a path start: off the surface on the side it was reached from.
#[inline(always)]
pub(super) fn spawn_origin(v: &Vertex) -> Vec3A {
    v.p + v.ng * ray_epsilon(v.p)
}

/// Where a ray along `dir` from `v` starts: `origin` ([`spawn_origin`]) when `dir` leaves
/// on the side the path came from, else off the surface on the other side (transmission).
#[inline(always)]
pub(super) fn origin_towards(v: &Vertex, origin: Vec3A, dir: Vec3A) -> Vec3A {
    if dir.dot(v.ng) < 0.0 {
        v.p - v.ng * ray_epsilon(v.p)
    } else {
        origin
    }
}

/// The first half of [`PathIntegrator::bsdf_bounce`]: draw the three uniform numbers and
/// sample a local direction (None below the shading surface).
#[inline(always)]
pub(super) fn bsdf_direction(v: &Vertex, sampler: &mut Sampler) -> Option<[f32; 3]> {
    let u_lobe = sampler.next_f32();
    let (u1, u2) = sampler.next_2d();
    v.bsdf.sample_direction(u_lobe, u1, u2)
}

/// The second half of [`PathIntegrator::bsdf_bounce`]: the BSDF value and pdf of the
/// sampled local direction `wi` and the world continuation (None if it points below the
/// geometric surface, or above it for a transmitted direction); updates `beta` when a
/// direction is returned. The continuation starts at `origin_towards(v, origin, dir)`.
#[inline(always)]
pub(super) fn bounce_along(
    v: &Vertex,
    origin: Vec3A,
    wi: [f32; 3],
    beta: &mut Vec3A,
) -> Option<Bounce> {
    let bs = v.bsdf.evaluate_sampled(wi)?;
    let local = Vec3A::from(bs.wi);
    let dir = v.frame.to_world(local);
    let side = dir.dot(v.ng);
    let same_side = if local.z < 0.0 { side < 0.0 } else { side > 0.0 };
    if !same_side {
        return None;
    }
    *beta *= Vec3A::from(bs.f) * (local.z.abs() / bs.pdf);
    Some(Bounce {
        dir,
        pdf: bs.pdf,
        origin: origin_towards(v, origin, dir),
    })
}

/// A next-event shadow ray and what it delivers if nothing blocks it.
pub(super) struct ShadowRay {
    /// Unit direction towards the light.
    pub dir: Vec3A,
    /// Farthest distance to test (≤ 0: counted, but nothing to trace).
    pub tfar: f32,
    /// Contribution to the path's radiance if unblocked.
    pub contrib: Vec3A,
}

/// A BSDF-sampled continuation.
pub(super) struct Bounce {
    /// Unit world direction.
    pub dir: Vec3A,
    /// Its solid-angle pdf.
    pub pdf: f32,
    /// Where its ray starts.
    pub origin: Vec3A,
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
    pub(super) fn vertex(&self, sp: &SurfacePoint, wo: Vec3A, sampler: &mut Sampler) -> Vertex {
        self.vertex_with(sp, wo, self.surface_bsdf(sp, sampler))
    }

    /// The first half of [`Self::vertex`]: the BSDF at `sp` (a textured one draws the two
    /// numbers of its stochastic texel lookup).
    #[inline(always)]
    pub(super) fn surface_bsdf(&self, sp: &SurfacePoint, sampler: &mut Sampler) -> Bsdf {
        self.shading.bsdf_sampled(sp, || sampler.next_2d())
    }

    /// The second half of [`Self::vertex`], with the surface's BSDF already looked up.
    #[inline(always)]
    pub(super) fn vertex_with(&self, sp: &SurfacePoint, wo: Vec3A, bsdf: Bsdf) -> Vertex {
        let outside = sp.ng.dot(wo) >= 0.0;
        let ng = if outside { sp.ng } else { -sp.ng };
        let ns = if sp.ns.dot(ng) >= 0.0 { sp.ns } else { -sp.ns };
        // Where interpolated normals disagree with the view, shade with the true normal.
        let n = if ns.dot(wo) > 0.0 { ns } else { ng };
        let frame = Frame::new(n);
        Vertex {
            p: sp.p,
            ng,
            frame,
            bsdf: bsdf.at(frame.to_local(wo).to_array(), outside),
        }
    }

    /// One camera sample along `org + t·dir` (dir unit length), one path at a time. The
    /// film runs its samples in batches ([`super::wavefront`]); this is their reference,
    /// which they match bit for bit.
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

    /// Extend a path from vertex `v`; `beta_scale` is the throughput that counts as "full"
    /// for Russian roulette (survival probability min(max(beta) / beta_scale, 0.95)).
    /// The stages are the helpers below, which the batched film integrator
    /// ([`super::wavefront`]) calls in the same order, so both give the same bits.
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
            let origin = spawn_origin(&v);
            if let Some(shadow) = self.light_sample(&v, origin, beta, sampler) {
                *rays += 1;
                let from = origin_towards(&v, origin, shadow.dir);
                if shadow.tfar > 0.0 && !self.accel.blocked(from, shadow.dir, 0.0, shadow.tfar) {
                    *l += shadow.contrib;
                }
            }
            let Some(bounce) = self.bsdf_bounce(&v, origin, &mut beta, sampler) else {
                return;
            };
            *rays += 1;
            let Some(hit) =
                self.accel
                    .trace(bounce.origin, bounce.dir, 0.0, f32::INFINITY, RayKind::Bounce)
            else {
                if let Some(c) = self.escaped(&v, &bounce, beta) {
                    *l += c;
                }
                return;
            };
            let sp = self.shading.surface(bounce.origin, bounce.dir, &hit);
            if let Some(c) = self.landed(&sp, &bounce, beta) {
                *l += c;
            }
            depth += 1;
            if !self.roulette(depth, &mut beta, beta_scale, sampler) {
                return;
            }
            v = self.vertex(&sp, -bounce.dir, sampler);
        }
    }

    /// Next-event estimation at `v`: one light sample, or None when it carries nothing.
    /// A returned shadow ray counts as traced; it is traced only when `tfar > 0`.
    #[inline(always)]
    pub(super) fn light_sample(
        &self,
        v: &Vertex,
        origin: Vec3A,
        beta: Vec3A,
        sampler: &mut Sampler,
    ) -> Option<ShadowRay> {
        let ls = self.light_point(v, origin, sampler)?;
        self.light_contribution(v, beta, &ls)
    }

    /// The first half of [`Self::light_sample`]: a point on a light seen from above `v`'s
    /// geometric surface.
    #[inline(always)]
    pub(super) fn light_point(
        &self,
        v: &Vertex,
        origin: Vec3A,
        sampler: &mut Sampler,
    ) -> Option<LightSample> {
        self.light_point_from(v.frame.n, v.ng, v.bsdf.transmits(), origin, sampler)
    }

    /// [`Self::light_point`] from a vertex's shading normal `n` and geometric normal `ng`
    /// (a vertex that `transmits` also takes light samples below its surface).
    #[inline(always)]
    pub(super) fn light_point_from(
        &self,
        n: Vec3A,
        ng: Vec3A,
        transmits: bool,
        origin: Vec3A,
        sampler: &mut Sampler,
    ) -> Option<LightSample> {
        let (li, prob, u_pos) = self.choose_light(sampler)?;
        self.light_point_on(li, prob, u_pos, n, ng, transmits, origin)
    }

    /// The first half of [`Self::light_point_from`]: its numbers, the chosen light and
    /// the light's selection probability (None: no light).
    #[inline(always)]
    pub(super) fn choose_light(&self, sampler: &mut Sampler) -> Option<(usize, f32, (f32, f32))> {
        let u_light = sampler.next_f32();
        let u_pos = sampler.next_2d();
        let (li, prob) = self.lights.choose(u_light)?;
        Some((li, prob, u_pos))
    }

    /// [`Self::light_point_from`] once its numbers are drawn and light `li` is chosen
    /// with probability `prob`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn light_point_on(
        &self,
        li: usize,
        prob: f32,
        u_pos: (f32, f32),
        n: Vec3A,
        ng: Vec3A,
        transmits: bool,
        origin: Vec3A,
    ) -> Option<LightSample> {
        let ls = self
            .lights
            .sample(li, prob, origin, n, u_pos, |m, t, b1, b2, wi| {
                self.shading.emission_at(m, t, b1, b2, wi)
            })?;
        // Each test is a `> 0` or `< 0` that NaN fails.
        let side = ls.wi.dot(ng);
        let usable = side > 0.0 || (transmits && side < 0.0);
        usable.then_some(ls)
    }

    /// The end of the shadow ray to `ls` (it stops short of the light's surface).
    #[inline(always)]
    pub(super) fn shadow_tfar(ls: &LightSample) -> f32 {
        if ls.distance.is_finite() {
            ls.distance - 2.0 * ray_epsilon(ls.point)
        } else {
            f32::INFINITY
        }
    }

    /// The second half of [`Self::light_sample`]: the BSDF, the MIS weight and the shadow
    /// ray, or None when the light sample carries nothing.
    #[inline(always)]
    pub(super) fn light_contribution(
        &self,
        v: &Vertex,
        beta: Vec3A,
        ls: &LightSample,
    ) -> Option<ShadowRay> {
        let wi_local = v.frame.to_local(ls.wi);
        let (f, pdf_bsdf) = v.bsdf.eval(wi_local.to_array());
        let weight = if ls.is_delta {
            1.0
        } else {
            power_heuristic_over_pdf(ls.pdf, pdf_bsdf)
        };
        let contrib = beta * Vec3A::from(f) * (wi_local.z.abs() * weight) * ls.value;
        let carries = contrib.max_element() > 0.0;
        if !carries {
            return None;
        }
        Some(ShadowRay {
            dir: ls.wi,
            tfar: Self::shadow_tfar(ls),
            contrib,
        })
    }

    /// BSDF sampling for the next segment from `v`, whose rays start at `origin`
    /// ([`spawn_origin`]); updates `beta` when a direction is returned.
    #[inline(always)]
    pub(super) fn bsdf_bounce(
        &self,
        v: &Vertex,
        origin: Vec3A,
        beta: &mut Vec3A,
        sampler: &mut Sampler,
    ) -> Option<Bounce> {
        bounce_along(v, origin, bsdf_direction(v, sampler)?, beta)
    }

    /// What a bounce ray that left the scene brings back (the sky, MIS-weighted).
    #[inline(always)]
    pub(super) fn escaped(&self, v: &Vertex, bounce: &Bounce, beta: Vec3A) -> Option<Vec3A> {
        self.escaped_from(v.frame.n, bounce, beta)
    }

    /// [`Self::escaped`] from the shading normal `n` of the vertex the bounce left.
    #[inline(always)]
    pub(super) fn escaped_from(&self, n: Vec3A, bounce: &Bounce, beta: Vec3A) -> Option<Vec3A> {
        let sky = self.lights.sky()?;
        let pdf_light = self.lights.sky_probability() * bounce.dir.dot(n).max(0.0) / PI;
        Some(beta * sky * power_heuristic(bounce.pdf, pdf_light))
    }

    /// Emission found by a bounce ray that hit `sp` (MIS-weighted against the light sample).
    #[inline(always)]
    pub(super) fn landed(&self, sp: &SurfacePoint, bounce: &Bounce, beta: Vec3A) -> Option<Vec3A> {
        let le = self.shading.emission(sp, bounce.dir);
        let emits = le.max_element() > 0.0;
        if !emits {
            return None;
        }
        let prob = self.lights.triangle_probability(sp.mesh, sp.triangle);
        let area = self.shading.triangle(sp.mesh, sp.triangle).area;
        let dist2 = (sp.p - bounce.origin).length_squared();
        let cos_l = sp.ng.dot(bounce.dir).abs().max(1e-8);
        let pdf_light = if area > 0.0 {
            prob * dist2 / (area * cos_l)
        } else {
            0.0
        };
        Some(beta * le * power_heuristic(bounce.pdf, pdf_light))
    }

    /// Russian roulette after `depth` segments: whether the path survives (`beta` is
    /// reweighted if so).
    #[inline(always)]
    pub(super) fn roulette(
        &self,
        depth: u32,
        beta: &mut Vec3A,
        beta_scale: f32,
        sampler: &mut Sampler,
    ) -> bool {
        if depth < self.rr_depth {
            return true;
        }
        let q = (beta.max_element() / beta_scale).min(0.95);
        if q <= 0.0 || sampler.next_f32() >= q {
            return false;
        }
        *beta *= q.recip();
        true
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
