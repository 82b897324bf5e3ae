//! The path vertex and the stages of extending a path from it — the contract that the
//! one-path-at-a-time path tracer ([`super::path`]) and the batched executor
//! ([`super::batch`]) share. A stage is what happens at one vertex: make the vertex from a
//! surface hit, take a light sample and weigh it (next-event estimation with MIS), sample
//! the BSDF for the next segment, account for what that segment finds (the sky, an
//! emitter), and play Russian roulette. Both executors call these stages in the same order
//! with the same random numbers, so per path they give the same bits; only the order in
//! which their rays reach Embree differs.

use glam::Vec3A;

use super::bsdf::{Bsdf, BsdfAt};
use super::guiding::Guide;
use super::light::{LightSample, LightSet};
use super::light_select::Receiver;
use super::sampler::Sampler;
use super::sampling::{power_heuristic, power_heuristic_over_pdf, Frame};
use super::shading::{ShadingScene, SurfacePoint};
use crate::scene::SceneDesc;

/// Relative ray-origin offset: spawn points are pushed off the surface by this fraction of
/// their coordinate magnitude (~170 float ulps), so self-intersection cannot occur whatever
/// the scene's scale.
pub const RAY_EPSILON_REL: f32 = 2e-5;

/// Scale-aware offset distance at a point.
#[inline]
pub fn ray_epsilon(p: Vec3A) -> f32 {
    RAY_EPSILON_REL * (1.0 + p.abs().max_element())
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

impl PathSample {
    /// A camera ray that hit nothing, for the estimators that see no sky (debug,
    /// illuminance).
    pub(crate) const ESCAPED_FROM_CAMERA: PathSample = PathSample {
        radiance: Vec3A::ZERO,
        first_hit_emissive: false,
        rays: 1,
    };
}

/// A path vertex ready to be extended.
pub(crate) struct Vertex {
    pub(crate) p: Vec3A,
    /// Geometric normal on the side the path arrived from.
    pub(crate) ng: Vec3A,
    pub(crate) frame: Frame,
    /// The BSDF with the outgoing direction (towards the previous vertex) fixed.
    pub(crate) bsdf: BsdfAt,
}

impl Vertex {
    /// The vertex as a light selection sees it, with its rays starting at `origin`.
    #[inline(always)]
    pub(crate) fn light_receiver(&self, origin: Vec3A) -> Receiver {
        Receiver {
            p: origin,
            n: self.frame.n,
            two_sided: self.bsdf.transmits(),
        }
    }

    /// A virtual diffusor at `p` facing unit normal `n`: an ideal cosine receiver.
    #[inline]
    pub(crate) fn receiver(p: Vec3A, n: Vec3A) -> Vertex {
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
pub(crate) fn spawn_origin(v: &Vertex) -> Vec3A {
    v.p + v.ng * ray_epsilon(v.p)
}

/// Where a ray along `dir` from `v` starts: `origin` ([`spawn_origin`]) when `dir` leaves
/// on the side the path came from, else off the surface on the other side (transmission).
#[inline(always)]
pub(crate) fn origin_towards(v: &Vertex, origin: Vec3A, dir: Vec3A) -> Vec3A {
    if dir.dot(v.ng) < 0.0 {
        v.p - v.ng * ray_epsilon(v.p)
    } else {
        origin
    }
}

/// The first half of [`Stages::bsdf_bounce`]: draw the three uniform numbers and
/// sample a local direction (None below the shading surface).
#[inline(always)]
pub(crate) fn bsdf_direction(v: &Vertex, sampler: &mut Sampler) -> Option<[f32; 3]> {
    let u_lobe = sampler.next_f32();
    let (u1, u2) = sampler.next_2d();
    v.bsdf.sample_direction(u_lobe, u1, u2)
}

/// The second half of [`Stages::bsdf_bounce`]: the BSDF value and pdf of the
/// sampled local direction `wi` and the world continuation (None if it points below the
/// geometric surface, or above it for a transmitted direction); updates `beta` when a
/// direction is returned. The continuation starts at `origin_towards(v, origin, dir)`.
#[inline(always)]
pub(crate) fn bounce_along(
    v: &Vertex,
    origin: Vec3A,
    wi: [f32; 3],
    beta: &mut Vec3A,
) -> Option<Bounce> {
    let bs = v.bsdf.evaluate_sampled(wi)?;
    let local = Vec3A::from(bs.wi);
    let dir = v.frame.to_world(local);
    let side = dir.dot(v.ng);
    let same_side = if local.z < 0.0 {
        side < 0.0
    } else {
        side > 0.0
    };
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
pub(crate) struct ShadowRay {
    /// Unit direction towards the light.
    pub dir: Vec3A,
    /// Farthest distance to test (≤ 0: counted, but nothing to trace).
    pub tfar: f32,
    /// Contribution to the path's radiance if unblocked.
    pub contrib: Vec3A,
}

/// A BSDF-sampled continuation.
pub(crate) struct Bounce {
    /// Unit world direction.
    pub dir: Vec3A,
    /// Its solid-angle pdf.
    pub pdf: f32,
    /// Where its ray starts.
    pub origin: Vec3A,
}

/// The scene-side state of the stages: surfaces, lights and the path-length rules. Ray
/// queries are not here: each executor traces its own rays.
pub(crate) struct Stages<'a> {
    /// Surface data.
    pub shading: ShadingScene<'a>,
    /// Lights.
    pub lights: LightSet,
    /// Maximum path length in segments.
    pub max_depth: u32,
    /// Depth at which Russian roulette starts.
    pub rr_depth: u32,
    /// The path guide, if the render guides ([`super::guiding`]): the diffuse and rough
    /// vertices then sample a mix of it and the BSDF, and weigh light samples by the mix.
    pub guide: Option<Guide>,
}

impl<'a> Stages<'a> {
    /// The stages over `desc`, whose bounding sphere has radius `scene_radius` (m).
    pub fn new(desc: &'a SceneDesc, scene_radius: f32, max_depth: u32, rr_depth: u32) -> Self {
        Stages {
            shading: ShadingScene::new(desc),
            lights: LightSet::new(desc, scene_radius),
            max_depth,
            rr_depth,
            guide: None,
        }
    }

    /// The vertex of a path that arrived at `sp` from direction `-wo`.
    // Inlined: returned by value, the vertex would otherwise be copied with memcpy.
    #[inline(always)]
    pub(crate) fn vertex(&self, sp: &SurfacePoint, wo: Vec3A, sampler: &mut Sampler) -> Vertex {
        self.vertex_with(sp, wo, self.surface_bsdf(sp, sampler))
    }

    /// The first half of [`Self::vertex`]: the BSDF at `sp` (a textured one draws the two
    /// numbers of its stochastic texel lookup).
    #[inline(always)]
    pub(crate) fn surface_bsdf(&self, sp: &SurfacePoint, sampler: &mut Sampler) -> Bsdf {
        self.shading.bsdf_sampled(sp, || sampler.next_2d())
    }

    /// The second half of [`Self::vertex`], with the surface's BSDF already looked up.
    #[inline(always)]
    pub(crate) fn vertex_with(&self, sp: &SurfacePoint, wo: Vec3A, bsdf: Bsdf) -> Vertex {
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

    /// Next-event estimation at `v`: one light sample, or None when it carries nothing.
    /// A returned shadow ray counts as traced; it is traced only when `tfar > 0`.
    #[inline(always)]
    pub(crate) fn light_sample(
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
    pub(crate) fn light_point(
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
    pub(crate) fn light_point_from(
        &self,
        n: Vec3A,
        ng: Vec3A,
        transmits: bool,
        origin: Vec3A,
        sampler: &mut Sampler,
    ) -> Option<LightSample> {
        let r = Receiver {
            p: origin,
            n,
            two_sided: transmits,
        };
        let (li, prob, u_pos) = self.choose_light(sampler, &r)?;
        self.light_point_on(li, prob, u_pos, n, ng, transmits, origin)
    }

    /// The first half of [`Self::light_point_from`]: its numbers, the light chosen for
    /// `r` and the light's selection probability (None: no light).
    #[inline(always)]
    pub(crate) fn choose_light(
        &self,
        sampler: &mut Sampler,
        r: &Receiver,
    ) -> Option<(usize, f32, (f32, f32))> {
        let u_light = sampler.next_f32();
        let u_pos = sampler.next_2d();
        let (li, prob) = self.lights.choose(u_light, r)?;
        Some((li, prob, u_pos))
    }

    /// [`Self::light_point_from`] once its numbers are drawn and light `li` is chosen
    /// with probability `prob`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn light_point_on(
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
    pub(crate) fn shadow_tfar(ls: &LightSample) -> f32 {
        if ls.distance.is_finite() {
            ls.distance - 2.0 * ray_epsilon(ls.point)
        } else {
            f32::INFINITY
        }
    }

    /// The second half of [`Self::light_sample`]: the BSDF, the MIS weight and the shadow
    /// ray, or None when the light sample carries nothing.
    #[inline(always)]
    pub(crate) fn light_contribution(
        &self,
        v: &Vertex,
        beta: Vec3A,
        ls: &LightSample,
    ) -> Option<ShadowRay> {
        let wi_local = v.frame.to_local(ls.wi);
        let (f, mut pdf_bsdf) = v.bsdf.eval(wi_local.to_array());
        if let Some((g, at)) = self.guided(v) {
            pdf_bsdf = g.mixed_pdf(at, ls.wi, pdf_bsdf);
        }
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
    pub(crate) fn bsdf_bounce(
        &self,
        v: &Vertex,
        origin: Vec3A,
        beta: &mut Vec3A,
        sampler: &mut Sampler,
    ) -> Option<Bounce> {
        if let Some((g, at)) = self.guided(v) {
            return guided_bounce(g, v, at, origin, beta, sampler);
        }
        bounce_along(v, origin, bsdf_direction(v, sampler)?, beta)
    }

    /// The guide and how it guides vertex `v`, if it does.
    #[inline(always)]
    fn guided(&self, v: &Vertex) -> Option<(&Guide, (f32, usize))> {
        let g = self.guide.as_ref()?;
        if !v.bsdf.guidable() {
            // A sharp or transmitting lobe: the guide would only waste samples on it.
            return None;
        }
        Some((g, g.at_point(v.p)?))
    }

    /// What a bounce ray that left the scene brings back (the sky and the sun, each
    /// MIS-weighted against its own light samples); `r` is the vertex the bounce left as the
    /// light selection saw it.
    #[inline(always)]
    pub(crate) fn escaped(&self, r: &Receiver, bounce: &Bounce, beta: Vec3A) -> Option<Vec3A> {
        let sun = self
            .lights
            .sun(bounce.dir, r)
            .map(|(l, pdf_light)| beta * l * power_heuristic(bounce.pdf, pdf_light));
        let Some(sky) = self.lights.sky(bounce.dir) else {
            return sun;
        };
        let pdf_light = self.lights.sky_pdf(bounce.dir, r);
        let sky = beta * sky * power_heuristic(bounce.pdf, pdf_light);
        Some(sun.map_or(sky, |s| sky + s))
    }

    /// Emission found by a bounce ray that hit `sp` (MIS-weighted against the light sample
    /// the bounce's vertex, `r` to the light selection, took).
    #[inline(always)]
    pub(crate) fn landed(
        &self,
        sp: &SurfacePoint,
        bounce: &Bounce,
        beta: Vec3A,
        r: &Receiver,
    ) -> Option<Vec3A> {
        let le = self.shading.emission(sp, bounce.dir);
        let emits = le.max_element() > 0.0;
        if !emits {
            return None;
        }
        let prob = self.lights.triangle_probability(sp.mesh, sp.triangle, r);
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
    pub(crate) fn roulette(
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
}

/// The continuation from vertex `v` guided as `at`, from the same
/// three numbers that BSDF sampling draws: the first picks the guide (below α) or
/// the BSDF and, rescaled, the guide's bin or the BSDF's lobe. Updates `beta` by
/// f·|cos|/pdf with the mixed pdf, which is also the returned bounce's pdf.
#[inline]
fn guided_bounce(
    guide: &Guide,
    v: &Vertex,
    at: (f32, usize),
    origin: Vec3A,
    beta: &mut Vec3A,
    sampler: &mut Sampler,
) -> Option<Bounce> {
    let (alpha, c) = at;
    let u_lobe = sampler.next_f32();
    let (u1, u2) = sampler.next_2d();
    let (dir, local, f, pdf) = if u_lobe < alpha {
        let (dir, pdf_guide) = guide.sample(c, u_lobe / alpha, u1, u2);
        let local = v.frame.to_local(dir);
        let (f, pdf_bsdf) = v.bsdf.eval(local.to_array());
        let pdf = alpha * pdf_guide + (1.0 - alpha) * pdf_bsdf;
        (dir, local, f, pdf)
    } else {
        let u = ((u_lobe - alpha) / (1.0 - alpha)).min(1.0 - f32::EPSILON / 2.0);
        let bs = v
            .bsdf
            .evaluate_sampled(v.bsdf.sample_direction(u, u1, u2)?)?;
        let local = Vec3A::from(bs.wi);
        let dir = v.frame.to_world(local);
        (dir, local, bs.f, guide.mixed_pdf(at, dir, bs.pdf))
    };
    let side = dir.dot(v.ng);
    let same_side = if local.z < 0.0 {
        side < 0.0
    } else {
        side > 0.0
    };
    let carries = f[0] > 0.0 || f[1] > 0.0 || f[2] > 0.0;
    if !same_side || !carries || !(pdf > 0.0) {
        return None;
    }
    *beta *= Vec3A::from(f) * (local.z.abs() / pdf);
    Some(Bounce {
        dir,
        pdf,
        origin: origin_towards(v, origin, dir),
    })
}
