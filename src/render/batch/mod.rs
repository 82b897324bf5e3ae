//! The batched executor: the paths of a batch of camera samples (or of diffusor samples)
//! advance together, one stage at a time (every path's light samples, every path's BSDF
//! samples, all shadow rays, all bounce rays, then the hits in short passes), instead of one
//! path running to its end before the next starts. A path vertex is one long dependent
//! chain (hit → surface → frame → square roots and divisions → next ray); within a stage,
//! consecutive iterations belong to different paths, so the core can overlap their chains
//! and cache misses, and each hit's triangle records and candidate texels are prefetched a
//! pass before they are read. The arithmetic of making vertices, taking points on triangle
//! lights, weighing light samples and sampling the BSDF runs over the batch in SIMD lanes
//! ([`lanes`]). `docs/performance.md` has what each of these choices measured.
//!
//! Per path, the arithmetic and the order of its random numbers are exactly those of the
//! one-path reference ([`PathIntegrator`]): both call the stages of [`super::vertex`] in
//! the same order, so the pixels and readings are bit-identical ([`tests`]); only the
//! order in which rays reach Embree changes.

mod lanes;

use glam::Vec3A;
use std::f32::consts::PI;

use super::path::PathIntegrator;
use super::sampler::Sampler;
use super::shading::SurfacePoint;
use super::simd::LANES;
use super::vertex::{spawn_origin, Bounce, PathSample, Stages, Vertex};
use crate::accel::{Hit, RayKind, RayQuery};
use lanes::Lanes;

/// Samples per batch, one lane each: enough independent paths to fill the core's reorder
/// window many times over, few enough that the batch's state (about 120 B a path, and the
/// lanes) stays in L1/L2.
pub(crate) const BATCH: usize = LANES;

/// A live path between stages (its vertex's frame and BSDF are in the batch's [`Lanes`],
/// at the path's position in the batch).
struct Path {
    beta: Vec3A,
    /// Radiance gathered so far.
    l: Vec3A,
    sampler: Sampler,
    /// Segments so far.
    depth: u32,
    rays: u32,
    /// Index of the sample in the batch.
    slot: u32,
    /// The sampled bounce (None: the path ends); its rays start at the lanes' origin.
    bounce: Option<Bounce>,
}

/// The batched executor and its buffers, kept by the caller from one call to the next (no
/// allocation per batch once they have grown).
#[derive(Default)]
pub(crate) struct Batch {
    paths: Vec<Path>,
    lanes: Box<Lanes>,
    /// This wave's light samples of other lights than triangles of constant emission:
    /// lane, light, selection probability, the point's two numbers.
    other_lights: Vec<(u32, u32, f32, (f32, f32))>,
    hits: Vec<Option<Hit>>,
    surfaces: Vec<(u32, SurfacePoint)>,
    /// One batch of diffusor samples' results ([`Batch::irradiance`]).
    samples: Vec<PathSample>,
}

impl Batch {
    /// Camera samples along `org + t·dir` for each `(dir, sampler)` of `starts` (which is
    /// emptied); the result of the `i`-th goes to `out[i]` and equals
    /// [`PathIntegrator::camera_sample`]`(org, dir, sampler)`. More than [`BATCH`] starts run as several
    /// batches.
    pub(crate) fn camera<Q: RayQuery>(
        &mut self,
        integ: &PathIntegrator<Q>,
        org: Vec3A,
        starts: &mut Vec<(Vec3A, Sampler)>,
        out: &mut Vec<PathSample>,
    ) {
        if integ.stages.guide.is_some() {
            // A guided vertex samples and weighs in scalar code (the guide's tables are
            // per cell, not per lane): the reference, one path at a time.
            out.clear();
            out.extend(
                starts
                    .drain(..)
                    .map(|(dir, mut s)| integ.camera_sample(org, dir, &mut s)),
            );
            return;
        }
        if starts.len() <= BATCH {
            return self.one_camera_batch(integ, org, starts, out);
        }
        let mut all = std::mem::take(starts);
        let mut part = Vec::with_capacity(BATCH);
        out.clear();
        while !all.is_empty() {
            let n = all.len().min(BATCH);
            starts.extend(all.drain(..n));
            self.one_camera_batch(integ, org, starts, &mut part);
            out.extend_from_slice(&part);
        }
    }

    /// [`Self::camera`] for at most [`BATCH`] starts (one lane each).
    fn one_camera_batch<Q: RayQuery>(
        &mut self,
        integ: &PathIntegrator<Q>,
        org: Vec3A,
        starts: &mut Vec<(Vec3A, Sampler)>,
        out: &mut Vec<PathSample>,
    ) {
        let st = &integ.stages;
        out.clear();
        self.paths.clear();
        self.hits.clear();
        self.hits.extend(
            starts
                .iter()
                .map(|(dir, _)| trace_prefetched(integ, org, *dir, RayKind::Camera)),
        );
        // The surfaces first, then the vertices: their texel loads overlap.
        self.surfaces.clear();
        for (slot, ((dir, _), hit)) in starts.iter().zip(&self.hits).enumerate() {
            if let Some(hit) = hit {
                let sp = st.shading.surface(org, *dir, hit);
                st.shading.prefetch_texels(&sp);
                self.surfaces.push((slot as u32, sp));
            }
        }
        let mut surfaces = self.surfaces.iter().peekable();
        for (slot, (dir, mut sampler)) in starts.drain(..).enumerate() {
            let Some((_, sp)) = surfaces.next_if(|(s, _)| *s as usize == slot) else {
                out.push(PathSample {
                    radiance: st.lights.background(dir).unwrap_or(Vec3A::ZERO),
                    first_hit_emissive: false,
                    rays: 1,
                });
                continue;
            };
            let le = st.shading.emission(sp, dir);
            out.push(PathSample {
                radiance: le,
                first_hit_emissive: le.max_element() > 0.0,
                rays: 1,
            });
            if st.max_depth > 1 {
                let bsdf = st.surface_bsdf(sp, &mut sampler);
                self.lanes
                    .set_vertex_inputs(self.paths.len(), sp, -dir, &bsdf, Vec3A::ONE);
                self.paths.push(Path {
                    beta: Vec3A::ONE,
                    l: le,
                    sampler,
                    depth: 1,
                    rays: 1,
                    slot: slot as u32,
                    bounce: None,
                });
            }
        }
        self.lanes.vertices(self.paths.len());
        // Camera paths count full throughput as 1 for Russian roulette.
        self.waves(integ, out, 1.0);
    }

    /// Irradiance samples (lux per channel) at a virtual diffusor at `p` facing unit normal
    /// `n`, one for each sampler of `samplers` (which is emptied); the `i`-th's estimate and
    /// ray count go to `out[i]` and equal
    /// [`PathIntegrator::irradiance_sample`]`(p, n, sampler)`.
    pub(crate) fn irradiance<Q: RayQuery>(
        &mut self,
        integ: &PathIntegrator<Q>,
        p: Vec3A,
        n: Vec3A,
        samplers: &mut Vec<Sampler>,
        out: &mut Vec<(Vec3A, u32)>,
    ) {
        out.clear();
        if integ.stages.guide.is_some() {
            // As in `camera`: guided paths run one at a time.
            out.extend(
                samplers
                    .drain(..)
                    .map(|mut s| integ.irradiance_sample(p, n, &mut s)),
            );
            return;
        }
        let v = Vertex::receiver(p, n);
        let origin = spawn_origin(&v);
        let mut part = std::mem::take(&mut self.samples);
        let mut rest = samplers.drain(..);
        loop {
            self.paths.clear();
            part.clear();
            for (slot, sampler) in rest.by_ref().take(BATCH).enumerate() {
                self.lanes
                    .set_vertex(self.paths.len(), &v, origin, Vec3A::ONE);
                self.paths.push(Path {
                    beta: Vec3A::ONE,
                    l: Vec3A::ZERO,
                    sampler,
                    // The receiver is at depth 1, as in `irradiance_sample`.
                    depth: 1,
                    rays: 0,
                    slot: slot as u32,
                    bounce: None,
                });
                part.push(PathSample {
                    radiance: Vec3A::ZERO,
                    first_hit_emissive: false,
                    rays: 0,
                });
            }
            if part.is_empty() {
                self.samples = part;
                return;
            }
            // The receiver's f·cos/pdf is π: its throughput counts as full at π (as in
            // `irradiance_sample`).
            self.waves(integ, &mut part, PI);
            out.extend(part.iter().map(|s| (s.radiance, s.rays)));
        }
    }

    /// Runs the batch's paths (vertices in the lanes) to their ends, each one's radiance
    /// and ray count into `out[slot]`; `beta_scale` is the throughput that counts as full
    /// for Russian roulette.
    fn waves<Q: RayQuery>(
        &mut self,
        integ: &PathIntegrator<Q>,
        out: &mut [PathSample],
        beta_scale: f32,
    ) {
        while !self.paths.is_empty() {
            self.hits.clear();
            sample_stage(
                integ,
                &mut self.paths,
                &mut self.lanes,
                &mut self.other_lights,
                &mut self.hits,
            );
            hit_stage(
                &integ.stages,
                &mut self.paths,
                &self.hits,
                &mut self.surfaces,
                &mut self.lanes,
                beta_scale,
            );
            self.paths.retain(|p| {
                if p.bounce.is_none() {
                    let o = &mut out[p.slot as usize];
                    o.radiance = p.l;
                    o.rays = p.rays;
                }
                p.bounce.is_some()
            });
        }
    }
}

/// Every path's light point and the three numbers of its BSDF sample (the order in
/// which one path draws them), then in lanes the light samples' BSDF values and MIS
/// weights and the BSDF samples, then the shadow rays and continuations.
#[inline(never)]
fn sample_stage<Q: RayQuery>(
    integ: &PathIntegrator<Q>,
    paths: &mut [Path],
    lanes: &mut Lanes,
    others: &mut Vec<(u32, u32, f32, (f32, f32))>,
    hits: &mut Vec<Option<Hit>>,
) {
    let st = &integ.stages;
    others.clear();
    for (i, p) in paths.iter_mut().enumerate() {
        p.bounce = None;
        let live = p.depth < st.max_depth;
        // `Stages::light_point_from` in two halves: the choice here, the points
        // on triangles of constant emission (nearly all samples of most scenes) in
        // lanes, the other lights' points after them.
        let chosen = if live {
            st.choose_light(&mut p.sampler, &lanes.light_receiver(i))
        } else {
            None
        };
        match chosen {
            Some((li, prob, u_pos)) => match st.lights.flat_triangle(li) {
                Some(t) => lanes.set_triangle_light(i, &t, prob, u_pos),
                None => {
                    lanes.set_no_light(i);
                    others.push((i as u32, li as u32, prob, u_pos));
                }
            },
            None => lanes.set_no_light(i),
        }
        // `Stages::bsdf_bounce`'s numbers; the samples follow in lanes.
        let u = live.then(|| {
            let u_lobe = p.sampler.next_f32();
            let (u1, u2) = p.sampler.next_2d();
            (u_lobe, u1, u2)
        });
        lanes.set_bounce_numbers(i, u);
    }
    lanes.triangle_lights(paths.len());
    for &(i, li, prob, u_pos) in others.iter() {
        let (n, ng, origin) = lanes.normals_and_origin(i as usize);
        let transmits = lanes.transmits(i as usize);
        let ls = st.light_point_on(li as usize, prob, u_pos, n, ng, transmits, origin);
        lanes.set_light(
            i as usize,
            ls.as_ref().map(|ls| (ls, Stages::shadow_tfar(ls))),
        );
    }
    // The contributions read the throughput before the BSDF samples update it.
    lanes.light_contributions(paths.len());
    lanes.bounces(paths.len());
    for (i, p) in paths.iter_mut().enumerate() {
        if let Some(contrib) = lanes.contribution(i) {
            p.rays += 1;
            let tfar = lanes.shadow_tfar(i);
            // The rays at once, each path's shadow ray then its bounce ray: Embree's
            // traversal then overlaps with the next path's work here.
            let dir = lanes.light_direction(i);
            if tfar > 0.0
                && !integ
                    .accel
                    .blocked(lanes.origin_towards(i, dir), dir, 0.0, tfar)
            {
                p.l += contrib;
            }
        }
        let hit = lanes.bounce(i).and_then(|(dir, pdf, beta)| {
            let origin = lanes.origin_towards(i, dir);
            p.bounce = Some(Bounce { dir, pdf, origin });
            p.beta = beta;
            p.rays += 1;
            trace_prefetched(integ, origin, dir, RayKind::Bounce)
        });
        hits.push(hit);
    }
}

/// A closest-hit ray whose hit's triangle records start loading at once, so that
/// they are in cache when the hit is shaded after the rest of the batch's rays.
#[inline(always)]
fn trace_prefetched<Q: RayQuery>(
    integ: &PathIntegrator<Q>,
    org: Vec3A,
    dir: Vec3A,
    kind: RayKind,
) -> Option<Hit> {
    let hit = integ.accel.trace(org, dir, 0.0, f32::INFINITY, kind);
    if let Some(h) = &hit {
        integ.stages.shading.prefetch_surface(h);
    }
    hit
}

/// At each bounce hit: the emission found, roulette, the next vertex. A path that ends
/// is left with `bounce == None`. Split in two passes over the batch so that each
/// pass's loads (triangle records, then texels) are independent from one path to the
/// next and their cache misses overlap. Roulette is in the second pass, not a pass of its
/// own: one pass fewer.
#[inline(never)]
fn hit_stage(
    st: &Stages,
    paths: &mut [Path],
    hits: &[Option<Hit>],
    surfaces: &mut Vec<(u32, SurfacePoint)>,
    lanes: &mut Lanes,
    beta_scale: f32,
) {
    surfaces.clear();
    for (i, (p, hit)) in paths.iter_mut().zip(hits).enumerate() {
        let Some(bounce) = &p.bounce else {
            continue;
        };
        match hit {
            Some(hit) => {
                let sp = st.shading.surface(bounce.origin, bounce.dir, hit);
                st.shading.prefetch_texels(&sp);
                surfaces.push((i as u32, sp))
            }
            None => {
                if let Some(c) = st.escaped(&lanes.light_receiver(i), bounce, p.beta) {
                    p.l += c;
                }
                p.bounce = None;
            }
        }
    }
    // Then the emission found, roulette, and for the survivors the BSDFs (texel lookups,
    // prefetched in the first pass) and the vertices' inputs. After the batch drops
    // the others, the `k`-th survivor is at position `k`: its vertex goes to lane `k`.
    let mut k = 0;
    for (i, sp) in surfaces.iter() {
        let p = &mut paths[*i as usize];
        // (Always Some: surfaces are pushed only for paths with a bounce.)
        let Some(bounce) = &p.bounce else {
            continue;
        };
        // (Lane `i` still holds this path's vertex: lanes `< k ≤ i` are rewritten.)
        if let Some(c) = st.landed(sp, bounce, p.beta, &lanes.light_receiver(*i as usize)) {
            p.l += c;
        }
        p.depth += 1;
        if !st.roulette(p.depth, &mut p.beta, beta_scale, &mut p.sampler) {
            p.bounce = None;
            continue;
        }
        let wo = -bounce.dir;
        let bsdf = st.surface_bsdf(sp, &mut p.sampler);
        lanes.set_vertex_inputs(k, sp, wo, &bsdf, p.beta);
        k += 1;
    }
    lanes.vertices(k);
}

#[cfg(test)]
mod tests;
