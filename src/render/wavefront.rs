//! Batched path tracing for the film: a batch of camera samples advances together, one
//! stage at a time (every path's light samples, every path's BSDF samples, all shadow rays,
//! all bounce rays, then the hits in short passes), instead of one path running to its end
//! before the next starts. A path vertex is one long dependent chain (hit → surface →
//! frame → square roots and divisions → next ray); within a stage, consecutive iterations
//! belong to different paths, so the core can overlap their chains and cache misses, and
//! each hit's triangle records and candidate texels are prefetched a pass before they are
//! read. The arithmetic of making vertices, taking points on triangle lights, weighing
//! light samples and sampling the BSDF runs over the batch in SIMD lanes
//! ([`super::lanes`]). (`benches/render` measured the
//! batches at 2–5 % more of the Embree ceiling than one path at a time, the prefetches
//! 1–5 % more, the lanes 1–9 % less time; see the README.)
//!
//! Per path, the arithmetic and the order of its random numbers are exactly those of
//! [`PathIntegrator::camera_sample`] (both call the same stage helpers), so the pixels are
//! bit-identical (tested); only the order in which rays reach Embree changes.

use glam::Vec3A;
use std::f32::consts::PI;

use super::integrator::{spawn_origin, Bounce, PathIntegrator, PathSample, Vertex};
use super::lanes::Lanes;
use super::sampler::Sampler;
use super::shading::SurfacePoint;
use crate::accel::{Hit, RayKind, RayQuery};

/// Camera samples per batch: enough independent paths to fill the core's reorder window
/// many times over and the SIMD lanes of [`Lanes`], few enough that the batch's state
/// (≈ 120 B a path, and 23 KB of lanes) stays in L1/L2.
pub const BATCH: usize = 64;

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
    /// Index of the camera sample in the batch.
    slot: u32,
    /// The sampled bounce (None: the path ends); its rays start at the lanes' origin.
    bounce: Option<Bounce>,
}

/// Reusable buffers of one batch (kept by the caller across batches: no allocation per
/// batch once they have grown).
#[derive(Default)]
pub struct BatchBuffers {
    paths: Vec<Path>,
    lanes: Box<Lanes>,
    /// This wave's light samples of other lights than triangles of constant emission:
    /// lane, light, selection probability, the point's two numbers.
    other_lights: Vec<(u32, u32, f32, (f32, f32))>,
    hits: Vec<Option<Hit>>,
    surfaces: Vec<(u32, SurfacePoint)>,
    /// One batch of diffusor samples' results ([`PathIntegrator::irradiance_batch`]).
    samples: Vec<PathSample>,
}

impl<Q: RayQuery> PathIntegrator<'_, Q> {
    /// Camera samples along `org + t·dir` for each `(dir, sampler)` of `starts` (which is
    /// emptied); the result of the `i`-th goes to `out[i]` and equals
    /// `camera_sample(org, dir, sampler)`. More than [`BATCH`] starts run as several
    /// batches.
    pub fn camera_batch(
        &self,
        org: Vec3A,
        starts: &mut Vec<(Vec3A, Sampler)>,
        out: &mut Vec<PathSample>,
        buf: &mut BatchBuffers,
    ) {
        if starts.len() <= BATCH {
            return self.one_batch(org, starts, out, buf);
        }
        let mut all = std::mem::take(starts);
        let mut part = Vec::with_capacity(BATCH);
        out.clear();
        while !all.is_empty() {
            let n = all.len().min(BATCH);
            starts.extend(all.drain(..n));
            self.one_batch(org, starts, &mut part, buf);
            out.extend_from_slice(&part);
        }
    }

    /// [`Self::camera_batch`] for at most [`BATCH`] starts (one lane each).
    fn one_batch(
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
                let bsdf = self.surface_bsdf(sp, &mut sampler);
                buf.lanes
                    .set_vertex_inputs(buf.paths.len(), sp, -dir, &bsdf, Vec3A::ONE);
                buf.paths.push(Path {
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
        buf.lanes.vertices(buf.paths.len());
        // Camera paths count full throughput as 1 for Russian roulette.
        self.waves(buf, out, 1.0);
    }

    /// Irradiance samples (lux per channel) at a virtual diffusor at `p` facing unit normal
    /// `n`, one for each sampler of `samplers` (which is emptied); the `i`-th's estimate and
    /// ray count go to `out[i]` and equal `irradiance_sample(p, n, sampler)`.
    pub fn irradiance_batch(
        &self,
        p: Vec3A,
        n: Vec3A,
        samplers: &mut Vec<Sampler>,
        out: &mut Vec<(Vec3A, u32)>,
        buf: &mut BatchBuffers,
    ) {
        out.clear();
        let v = Vertex::receiver(p, n);
        let origin = spawn_origin(&v);
        let mut part = std::mem::take(&mut buf.samples);
        let mut rest = samplers.drain(..);
        loop {
            buf.paths.clear();
            part.clear();
            for (slot, sampler) in rest.by_ref().take(BATCH).enumerate() {
                buf.lanes
                    .set_vertex(buf.paths.len(), &v, origin, Vec3A::ONE);
                buf.paths.push(Path {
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
                buf.samples = part;
                return;
            }
            // The receiver's f·cos/pdf is π: its throughput counts as full at π (as in
            // `irradiance_sample`).
            self.waves(buf, &mut part, PI);
            out.extend(part.iter().map(|s| (s.radiance, s.rays)));
        }
    }

    /// Runs the batch's paths (vertices in the lanes) to their ends, each one's radiance
    /// and ray count into `out[slot]`; `beta_scale` is the throughput that counts as full
    /// for Russian roulette.
    fn waves(&self, buf: &mut BatchBuffers, out: &mut [PathSample], beta_scale: f32) {
        while !buf.paths.is_empty() {
            buf.hits.clear();
            self.sample_stage(
                &mut buf.paths,
                &mut buf.lanes,
                &mut buf.other_lights,
                &mut buf.hits,
            );
            self.hit_stage(
                &mut buf.paths,
                &buf.hits,
                &mut buf.surfaces,
                &mut buf.lanes,
                beta_scale,
            );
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

    /// Every path's light point and the three numbers of its BSDF sample (the order in
    /// which one path draws them), then in lanes the light samples' BSDF values and MIS
    /// weights and the BSDF samples, then the shadow rays and continuations.
    #[inline(never)]
    fn sample_stage(
        &self,
        paths: &mut [Path],
        lanes: &mut Lanes,
        others: &mut Vec<(u32, u32, f32, (f32, f32))>,
        hits: &mut Vec<Option<Hit>>,
    ) {
        others.clear();
        for (i, p) in paths.iter_mut().enumerate() {
            p.bounce = None;
            let live = p.depth < self.max_depth;
            // `PathIntegrator::light_point_from` in two halves: the choice here, the points
            // on triangles of constant emission (nearly all samples of most scenes) in
            // lanes, the other lights' points after them.
            let chosen = if live {
                self.choose_light(&mut p.sampler)
            } else {
                None
            };
            match chosen {
                Some((li, prob, u_pos)) => match self.lights.flat_triangle(li) {
                    Some(t) => lanes.set_triangle_light(i, &t, prob, u_pos),
                    None => {
                        lanes.set_no_light(i);
                        others.push((i as u32, li as u32, prob, u_pos));
                    }
                },
                None => lanes.set_no_light(i),
            }
            // `PathIntegrator::bsdf_bounce`'s numbers; the samples follow in lanes.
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
            let ls = self.light_point_on(li as usize, prob, u_pos, n, ng, transmits, origin);
            lanes.set_light(
                i as usize,
                ls.as_ref().map(|ls| (ls, Self::shadow_tfar(ls))),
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
                    && !self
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
                self.trace_prefetched(origin, dir, RayKind::Bounce)
            });
            hits.push(hit);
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

    /// At each bounce hit: the emission found, roulette, the next vertex. A path that ends
    /// is left with `bounce == None`. Split in two passes over the batch so that each
    /// pass's loads (triangle records, then texels) are independent from one path to the
    /// next and their cache misses overlap. (Roulette had a pass of its own; in the second
    /// it is 0.5–1.8 % faster.)
    #[inline(never)]
    fn hit_stage(
        &self,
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
                    let sp = self.shading.surface(bounce.origin, bounce.dir, hit);
                    self.shading.prefetch_texels(&sp);
                    surfaces.push((i as u32, sp))
                }
                None => {
                    let (n, _, _) = lanes.normals_and_origin(i);
                    if let Some(c) = self.escaped_from(n, bounce, p.beta) {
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
            if let Some(c) = self.landed(sp, bounce, p.beta) {
                p.l += c;
            }
            p.depth += 1;
            if !self.roulette(p.depth, &mut p.beta, beta_scale, &mut p.sampler) {
                p.bounce = None;
                continue;
            }
            let wo = -bounce.dir;
            let bsdf = self.surface_bsdf(sp, &mut p.sampler);
            lanes.set_vertex_inputs(k, sp, wo, &bsdf, p.beta);
            k += 1;
        }
        lanes.vertices(k);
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
        with_integrator(desc, max_depth, |integ| {
            camera_batches_match(desc, integ, batch)
        });
    }

    /// `f` with the path tracer of `desc` (roulette from depth 3).
    fn with_integrator(desc: &SceneDesc, max_depth: u32, f: impl FnOnce(&PathIntegrator)) {
        let accel = Accel::build(desc, 1).expect("accel");
        let (lo, hi) = crate::render::camera::bounds(desc);
        let integ = PathIntegrator {
            accel: &accel,
            shading: ShadingScene::new(desc),
            lights: LightSet::new(desc, ((hi - lo).length() * 0.5).max(1e-3)),
            max_depth,
            rr_depth: 3,
        };
        f(&integ);
    }

    fn camera_batches_match(desc: &SceneDesc, integ: &PathIntegrator, batch: usize) {
        let max_depth = integ.max_depth;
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

    /// Irradiance samples at each of the scene's diffusors, once through
    /// `irradiance_sample` one by one and once through `irradiance_batch` (in calls of
    /// `per_call` samples, which it splits into batches): the same bits and ray counts.
    fn assert_irradiance_batches_match(desc: &SceneDesc, max_depth: u32, per_call: usize) {
        with_integrator(desc, max_depth, |integ| {
            irradiance_batches_match(desc, integ, per_call)
        });
    }

    fn irradiance_batches_match(desc: &SceneDesc, integ: &PathIntegrator, per_call: usize) {
        let max_depth = integ.max_depth;
        assert!(!desc.diffusors.is_empty(), "{}", desc.source.display());
        let n_samples = 150u64;
        let (mut samplers, mut out, mut buf) = (Vec::new(), Vec::new(), BatchBuffers::default());
        let (mut bounced, mut lit) = (0, 0);
        for (index, d) in desc.diffusors.iter().enumerate() {
            let (p, n) = (Vec3A::from(d.position), Vec3A::from(d.normal).normalize());
            let sampler = |k: u64| Sampler::new(11, Stream::Diffusor(index as u64), k);
            for first in (0..n_samples).step_by(per_call) {
                let last = (first + per_call as u64).min(n_samples);
                samplers.extend((first..last).map(sampler));
                integ.irradiance_batch(p, n, &mut samplers, &mut out, &mut buf);
                assert!(samplers.is_empty());
                assert_eq!(out.len() as u64, last - first);
                for (&(got_e, got_rays), k) in out.iter().zip(first..last) {
                    let (want_e, want_rays) = integ.irradiance_sample(p, n, &mut sampler(k));
                    let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
                    assert_eq!(
                        (bits(got_e), got_rays),
                        (bits(want_e), want_rays),
                        "{}: diffusor {index}, sample {k}, max depth {max_depth}, {per_call} a call",
                        desc.source.display()
                    );
                    bounced += (want_rays > 2) as u64;
                    lit += (want_e.max_element() > 0.0) as u64;
                }
            }
        }
        let total = n_samples * desc.diffusors.len() as u64;
        if max_depth > 2 {
            assert!(bounced > total / 4, "{bounced} of {total} samples bounced");
        }
        // A diffusor is a vertex at depth 1: with one segment it receives nothing.
        if max_depth > 1 {
            assert!(lit > total / 8, "{lit} of {total} samples found light");
        } else {
            assert_eq!(lit, 0, "one segment: no light");
        }
    }

    #[test]
    fn irradiance_batches_equal_one_sample_at_a_time() {
        let mut default = scene::load(&manifest("scenes/default.gltf")).expect("default scene");
        for (depth, per_call) in [(1, 64), (2, 5), (8, 1), (8, 64), (8, 150)] {
            assert_irradiance_batches_match(&default, depth, per_call);
        }
        default.sky_cd_m2 = Some([300.0, 320.0, 400.0]);
        let (lo, hi) = crate::render::camera::bounds(&default);
        default.lights.push(Light::Point {
            name: "p".into(),
            position: Vec3::from((lo + hi) * 0.5),
            intensity_cd: [50.0, 40.0, 30.0],
        });
        assert_irradiance_batches_match(&default, 8, 64);
        let details = with_surface_details(scene::load(&manifest("scenes/default.gltf")).unwrap());
        assert_irradiance_batches_match(&details, 8, 64);
        let stairs = scene::load(&manifest("../shared/scenes/staircase/staircase.glb"))
            .expect("../shared/scenes/staircase/staircase.glb");
        assert_irradiance_batches_match(&stairs, 8, 100);
    }

    /// The default scene with every surface detail that changes what a hit computes: a
    /// blended box, a masked box cut by its vertex alphas, a vertex-coloured, textured,
    /// normal-mapped sphere (texture transform, clamped and mirrored sampler), a blended
    /// lamp, a refracting glass sphere and a thin transmitting wall.
    fn with_surface_details(mut d: SceneDesc) -> SceneDesc {
        use crate::scene::{AlphaMode, Material, Texture, TextureRef, TextureSampling, Wrap};
        let find = |d: &SceneDesc, name: &str| d.meshes.iter().position(|m| m.name == name);
        let variant = |d: &mut SceneDesc, name: &str, f: &dyn Fn(&mut Material)| {
            let mesh = find(d, name).expect(name);
            let mut m = d.materials[d.meshes[mesh].material].clone();
            f(&mut m);
            d.materials.push(m);
            d.meshes[mesh].material = d.materials.len() - 1;
            mesh
        };
        d.textures.push(Texture {
            name: "normals".into(),
            width: 2,
            height: 2,
            rgba8: vec![[200, 90, 230, 255], [128, 128, 255, 255], [60, 160, 220, 255], [128, 200, 200, 90]],
        });
        let t = d.textures.len() - 1;
        let reference = TextureRef {
            texture: t,
            sampling: TextureSampling {
                wrap_s: Wrap::ClampToEdge,
                wrap_t: Wrap::MirroredRepeat,
                nearest: false,
            },
            transform: Some(glam::Affine2::from_scale_angle_translation(
                glam::Vec2::new(2.0, 0.5),
                0.3,
                glam::Vec2::new(0.1, 0.2),
            )),
        };
        variant(&mut d, "tall_box", &|m| {
            m.alpha_mode = AlphaMode::Blend;
            m.alpha = 0.5;
        });
        let short = variant(&mut d, "short_box", &|m| m.alpha_mode = AlphaMode::Mask(0.5));
        let m = &mut d.meshes[short];
        m.colors = Some((0..m.positions.len()).map(|i| [1.0, 0.8, 0.6, (i % 2) as f32]).collect());
        let sphere = variant(&mut d, "matte_sphere", &|m| {
            m.normal_texture = Some(reference);
            m.normal_scale = 0.7;
            m.base_color_texture = Some(reference);
        });
        let m = &mut d.meshes[sphere];
        let p = m.positions.clone();
        m.uvs = Some(p.iter().map(|p| glam::Vec2::new(p.x * 3.0, p.z * 3.0)).collect());
        m.colors = Some(p.iter().map(|p| [p.x.fract().abs(), p.y.fract().abs(), 0.5, 1.0]).collect());
        m.tangents = Some(vec![[1.0, 0.0, 0.0, 1.0]; p.len()]);
        variant(&mut d, "ceiling_light", &|m| {
            m.alpha_mode = AlphaMode::Blend;
            m.alpha = 0.7;
        });
        // A glass sphere that refracts (a volume), and a thin, rough transmitting wall.
        variant(&mut d, "glossy_sphere", &|m| {
            m.transmission = 1.0;
            m.thin_walled = false;
            m.roughness = 0.1;
            m.metallic = 0.0;
        });
        variant(&mut d, "wall_left", &|m| {
            m.transmission = 0.6;
            m.roughness = 0.4;
        });
        d
    }

    fn manifest(rel: &str) -> std::path::PathBuf {
        FsPath::new(env!("CARGO_MANIFEST_DIR")).join(rel)
    }

    #[test]
    fn batches_equal_one_path_at_a_time() {
        let mut default = scene::load(&manifest("scenes/default.gltf")).expect("default scene");
        for (depth, batch) in [(1, 64), (2, 5), (8, 1), (8, 7), (8, 64), (8, 100)] {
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
        let details = with_surface_details(scene::load(&manifest("scenes/default.gltf")).unwrap());
        assert_batches_match(&details, 8, 64);
        // Textured, large: the staircase from ../shared.
        let stairs = scene::load(&manifest("../shared/scenes/staircase/staircase.glb"))
            .expect("../shared/scenes/staircase/staircase.glb");
        assert_batches_match(&stairs, 8, 64);
    }
}
