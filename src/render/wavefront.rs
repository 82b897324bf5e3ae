//! Batched path tracing for the film: a batch of camera samples advances together, one
//! stage at a time (every path's light samples, every path's BSDF samples, all shadow rays,
//! all bounce rays, then the hits in short passes), instead of one path running to its end
//! before the next starts. A path vertex is one long dependent chain (hit → surface →
//! frame → square roots and divisions → next ray); within a stage, consecutive iterations
//! belong to different paths, so the core can overlap their chains and cache misses, and
//! each hit's triangle records and candidate texels are prefetched a pass before they are
//! read. This is also the layout a SIMD integrator needs (`benches/render` measured the
//! batches at 2–5 % more of the Embree ceiling than one path at a time, the prefetches
//! 1–5 % more; see the README).
//!
//! Per path, the arithmetic and the order of its random numbers are exactly those of
//! [`PathIntegrator::camera_sample`] (both call the same stage helpers), so the pixels are
//! bit-identical (tested); only the order in which rays reach Embree changes.

use glam::Vec3A;

use super::bsdf::Bsdf;
use super::integrator::{
    bounce_along, bsdf_direction, spawn_origin, Bounce, PathIntegrator, PathSample, Vertex,
};
use super::light::LightSample;
use super::sampler::Sampler;
use super::shading::SurfacePoint;
use crate::accel::{Hit, RayKind, RayQuery};

/// Camera samples per batch: enough independent paths to fill the core's reorder window
/// many times over, few enough that the batch's state (≈ 250 B a path) stays in L1/L2.
pub const BATCH: usize = 64;

/// A live path between stages.
struct Path {
    v: Vertex,
    beta: Vec3A,
    /// Radiance gathered so far.
    l: Vec3A,
    sampler: Sampler,
    /// Segments so far.
    depth: u32,
    rays: u32,
    /// Index of the camera sample in the batch.
    slot: u32,
    /// Where this wave's rays start, and the sampled bounce (None: the path ends).
    origin: Vec3A,
    bounce: Option<Bounce>,
}

/// One pending shadow ray.
struct Shadow {
    path: u32,
    origin: Vec3A,
    dir: Vec3A,
    tfar: f32,
    contrib: Vec3A,
}

/// Reusable buffers of one batch (kept by the caller across batches: no allocation per
/// batch once they have grown).
#[derive(Default)]
pub struct BatchBuffers {
    paths: Vec<Path>,
    lights: Vec<(u32, LightSample)>,
    directions: Vec<(u32, Vec3A)>,
    shadows: Vec<Shadow>,
    hits: Vec<Option<Hit>>,
    surfaces: Vec<(u32, SurfacePoint)>,
    bsdfs: Vec<Bsdf>,
}

impl<Q: RayQuery> PathIntegrator<'_, Q> {
    /// Camera samples along `org + t·dir` for each `(dir, sampler)` of `starts` (which is
    /// emptied); the result of the `i`-th goes to `out[i]` and equals
    /// `camera_sample(org, dir, sampler)`.
    pub fn camera_batch(
        &self,
        org: Vec3A,
        starts: &mut Vec<(Vec3A, Sampler)>,
        out: &mut Vec<PathSample>,
        buf: &mut BatchBuffers,
    ) {
        out.clear();
        buf.paths.clear();
        buf.hits.clear();
        buf.hits.extend(
            starts
                .iter()
                .map(|(dir, _)| self.trace_prefetched(org, *dir, RayKind::Camera)),
        );
        // The surfaces first, then the vertices: their texel loads overlap.
        buf.surfaces.clear();
        for (slot, ((dir, _), hit)) in starts.iter().zip(&buf.hits).enumerate() {
            if let Some(hit) = hit {
                let sp = self.shading.surface(org, *dir, hit);
                self.shading.prefetch_texels(&sp);
                buf.surfaces.push((slot as u32, sp));
            }
        }
        let mut surfaces = buf.surfaces.iter().peekable();
        for (slot, (dir, mut sampler)) in starts.drain(..).enumerate() {
            let Some((_, sp)) = surfaces.next_if(|(s, _)| *s as usize == slot) else {
                out.push(PathSample {
                    radiance: self.lights.sky().unwrap_or(Vec3A::ZERO),
                    first_hit_emissive: false,
                    rays: 1,
                });
                continue;
            };
            let le = self.shading.emission(sp, dir);
            out.push(PathSample {
                radiance: le,
                first_hit_emissive: le.max_element() > 0.0,
                rays: 1,
            });
            if self.max_depth > 1 {
                let v = self.vertex(sp, -dir, &mut sampler);
                buf.paths.push(Path {
                    v,
                    beta: Vec3A::ONE,
                    l: le,
                    sampler,
                    depth: 1,
                    rays: 1,
                    slot: slot as u32,
                    origin: Vec3A::ZERO,
                    bounce: None,
                });
            }
        }
        while !buf.paths.is_empty() {
            buf.shadows.clear();
            self.sample_stage(
                &mut buf.paths,
                &mut buf.lights,
                &mut buf.shadows,
                &mut buf.directions,
            );
            self.shadow_stage(&mut buf.paths, &buf.shadows);
            buf.hits.clear();
            self.bounce_stage(&buf.paths, &mut buf.hits);
            self.hit_stage(&mut buf.paths, &buf.hits, &mut buf.surfaces, &mut buf.bsdfs);
            buf.paths.retain(|p| {
                if p.bounce.is_none() {
                    let o = &mut out[p.slot as usize];
                    o.radiance = p.l;
                    o.rays = p.rays;
                }
                p.bounce.is_some()
            });
        }
    }

    /// Every path's light point, then their BSDF values and MIS weights, then every path's
    /// BSDF sample: short loops rather than one long one, so that the core's reorder window
    /// spans several paths.
    #[inline(never)]
    fn sample_stage(
        &self,
        paths: &mut [Path],
        lights: &mut Vec<(u32, LightSample)>,
        shadows: &mut Vec<Shadow>,
        directions: &mut Vec<(u32, Vec3A)>,
    ) {
        lights.clear();
        for (i, p) in paths.iter_mut().enumerate() {
            p.bounce = None;
            if p.depth >= self.max_depth {
                continue;
            }
            p.origin = spawn_origin(&p.v);
            if let Some(ls) = self.light_point(&p.v, p.origin, &mut p.sampler) {
                lights.push((i as u32, ls));
            }
        }
        for (i, ls) in lights.iter() {
            let p = &mut paths[*i as usize];
            if let Some(s) = self.light_contribution(&p.v, p.beta, ls) {
                p.rays += 1;
                if s.tfar > 0.0 {
                    shadows.push(Shadow {
                        path: *i,
                        origin: p.origin,
                        dir: s.dir,
                        tfar: s.tfar,
                        contrib: s.contrib,
                    });
                }
            }
        }
        // `PathIntegrator::bsdf_bounce` in two passes: the directions, then their values.
        directions.clear();
        for (i, p) in paths.iter_mut().enumerate() {
            if p.depth >= self.max_depth {
                continue;
            }
            if let Some(wi) = bsdf_direction(&p.v, &mut p.sampler) {
                directions.push((i as u32, wi));
            }
        }
        for (i, wi) in directions.iter() {
            let p = &mut paths[*i as usize];
            p.bounce = bounce_along(&p.v, *wi, &mut p.beta);
            p.rays += p.bounce.is_some() as u32;
        }
    }

    /// A closest-hit ray whose hit's triangle records start loading at once, so that
    /// they are in cache when the hit is shaded after the rest of the batch's rays.
    #[inline(always)]
    fn trace_prefetched(&self, org: Vec3A, dir: Vec3A, kind: RayKind) -> Option<Hit> {
        let hit = self.accel.trace(org, dir, 0.0, f32::INFINITY, kind);
        if let Some(h) = &hit {
            self.shading.prefetch_surface(h);
        }
        hit
    }

    /// The shadow rays; unblocked ones deliver their light.
    #[inline(never)]
    fn shadow_stage(&self, paths: &mut [Path], shadows: &[Shadow]) {
        for s in shadows {
            if !self.accel.blocked(s.origin, s.dir, 0.0, s.tfar) {
                paths[s.path as usize].l += s.contrib;
            }
        }
    }

    /// The bounce rays.
    #[inline(never)]
    fn bounce_stage(&self, paths: &[Path], hits: &mut Vec<Option<Hit>>) {
        hits.extend(paths.iter().map(|p| {
            p.bounce
                .as_ref()
                .and_then(|b| self.trace_prefetched(p.origin, b.dir, RayKind::Bounce))
        }));
    }

    /// At each bounce hit: the emission found, roulette, the next vertex. A path that ends
    /// is left with `bounce == None`. Split in passes over the batch so that each pass's
    /// loads (triangle records, then texels) are independent from one path to the next and
    /// their cache misses overlap.
    #[inline(never)]
    fn hit_stage(
        &self,
        paths: &mut [Path],
        hits: &[Option<Hit>],
        surfaces: &mut Vec<(u32, SurfacePoint)>,
        bsdfs: &mut Vec<Bsdf>,
    ) {
        surfaces.clear();
        for (i, (p, hit)) in paths.iter_mut().zip(hits).enumerate() {
            let Some(bounce) = &p.bounce else {
                continue;
            };
            match hit {
                Some(hit) => {
                    let sp = self.shading.surface(p.origin, bounce.dir, hit);
                    self.shading.prefetch_texels(&sp);
                    surfaces.push((i as u32, sp))
                }
                None => {
                    if let Some(c) = self.escaped(&p.v, bounce, p.beta) {
                        p.l += c;
                    }
                    p.bounce = None;
                }
            }
        }
        // Camera paths count full throughput as 1 for Russian roulette.
        let beta_scale = 1.0;
        surfaces.retain(|(i, sp)| {
            let p = &mut paths[*i as usize];
            // (Always Some: surfaces are pushed only for paths with a bounce.)
            let Some(bounce) = &p.bounce else {
                return false;
            };
            if let Some(c) = self.landed(sp, p.origin, bounce, p.beta) {
                p.l += c;
            }
            p.depth += 1;
            let survives = self.roulette(p.depth, &mut p.beta, beta_scale, &mut p.sampler);
            if !survives {
                p.bounce = None;
            }
            survives
        });
        bsdfs.clear();
        bsdfs.extend(
            surfaces
                .iter()
                .map(|(i, sp)| self.surface_bsdf(sp, &mut paths[*i as usize].sampler)),
        );
        for ((i, sp), bsdf) in surfaces.iter().zip(bsdfs.iter()) {
            let p = &mut paths[*i as usize];
            // (Always Some: the roulette pass kept only paths with a bounce.)
            let Some(bounce) = &p.bounce else {
                continue;
            };
            p.v = self.vertex_with(sp, -bounce.dir, *bsdf);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Accel;
    use crate::render::camera::PinholeCamera;
    use crate::render::light::LightSet;
    use crate::render::sampler::Stream;
    use crate::render::shading::ShadingScene;
    use crate::scene::{self, Light, SceneDesc};
    use glam::Vec3;
    use std::path::Path as FsPath;

    /// Every camera sample of a small image, once through `camera_sample` one by one and
    /// once through batches of `batch` samples: the same bits, ray counts and emitter flags.
    fn assert_batches_match(desc: &SceneDesc, max_depth: u32, batch: usize) {
        let accel = Accel::build(desc, 1).expect("accel");
        let (lo, hi) = crate::render::camera::bounds(desc);
        let integ = PathIntegrator {
            accel: &accel,
            shading: ShadingScene::new(desc),
            lights: LightSet::new(desc, ((hi - lo).length() * 0.5).max(1e-3)),
            max_depth,
            rr_depth: 3,
        };
        let cam = desc
            .cameras
            .first()
            .cloned()
            .unwrap_or_else(|| PinholeCamera::framing(desc));
        let (w, h, spp) = (24u32, 18u32, 3u64);
        let cam = PinholeCamera::new(&cam, w, h);
        let start = |j: u64| {
            let pixel = j / spp;
            let mut s = Sampler::new(7, Stream::Pixel(pixel), j % spp);
            let (jx, jy) = s.next_2d();
            let (x, y) = ((pixel % w as u64) as f32, (pixel / w as u64) as f32);
            (cam.direction(x + jx, y + jy), s)
        };
        let n = w as u64 * h as u64 * spp;
        let (mut starts, mut out, mut buf) = (Vec::new(), Vec::new(), BatchBuffers::default());
        let (mut bounced, mut lit) = (0, 0);
        for first in (0..n).step_by(batch) {
            let last = (first + batch as u64).min(n);
            starts.extend((first..last).map(start));
            integ.camera_batch(cam.origin(), &mut starts, &mut out, &mut buf);
            assert_eq!(out.len() as u64, last - first);
            for (got, j) in out.iter().zip(first..last) {
                let (dir, mut sampler) = start(j);
                let want = integ.camera_sample(cam.origin(), dir, &mut sampler);
                let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
                assert_eq!(
                    (bits(got.radiance), got.rays, got.first_hit_emissive),
                    (bits(want.radiance), want.rays, want.first_hit_emissive),
                    "{}: sample {j}, max depth {max_depth}, batch {batch}",
                    desc.source.display()
                );
                bounced += (want.rays > 2) as u32;
                lit += (want.radiance.max_element() > 0.0) as u32;
            }
        }
        // The comparison means something only if paths went on and found light (with one
        // segment, only emitters seen directly are lit, and the default scene shows none).
        if max_depth > 2 {
            assert!(bounced as u64 > n / 4, "{bounced} of {n} paths bounced");
        }
        if max_depth > 1 {
            assert!(lit as u64 > n / 8, "{lit} of {n} samples found light");
        }
    }

    fn manifest(rel: &str) -> std::path::PathBuf {
        FsPath::new(env!("CARGO_MANIFEST_DIR")).join(rel)
    }

    #[test]
    fn batches_equal_one_path_at_a_time() {
        let mut default = scene::load(&manifest("scenes/default.gltf")).expect("default scene");
        for (depth, batch) in [(1, 64), (2, 5), (8, 1), (8, 7), (8, 64)] {
            assert_batches_match(&default, depth, batch);
        }
        // Every other kind of light: sky (escaped paths), point, spot, directional.
        default.sky_cd_m2 = Some([300.0, 320.0, 400.0]);
        let (lo, hi) = crate::render::camera::bounds(&default);
        let centre = Vec3::from((lo + hi) * 0.5);
        default.lights.extend([
            Light::Point {
                name: "p".into(),
                position: centre,
                intensity_cd: [50.0, 40.0, 30.0],
            },
            Light::Spot {
                name: "s".into(),
                position: centre,
                direction: Vec3::NEG_Y,
                intensity_cd: [80.0; 3],
                inner_cone_rad: 0.3,
                outer_cone_rad: 0.6,
            },
            Light::Directional {
                name: "d".into(),
                direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
                illuminance_lux: [1000.0; 3],
            },
        ]);
        assert_batches_match(&default, 8, 64);
        // Textured, large: the staircase from ../shared.
        let stairs = scene::load(&manifest("../shared/scenes/staircase/staircase.glb"))
            .expect("../shared/scenes/staircase/staircase.glb");
        assert_batches_match(&stairs, 8, 64);
    }
}
