//! Training a [`Guide`]: a fixed schedule of passes of camera and diffusor paths (each
//! pass sampling with the guide of the passes before it), whose vertices splat the
//! radiance they received (by their light samples and their bounces) into their cell's
//! directional bins. The training paths' own
//! estimates are discarded: the render that follows uses fresh random streams, so the
//! guide it samples from is independent of its samples.
//!
//! Deterministic: every training path's numbers come from its own stream, paths run in
//! chunks whose splats are kept in path order, and the chunks' splats are added to the
//! sums in chunk order — the guide is the same bits for any thread count.

use glam::Vec3A;
use rayon::prelude::*;

use super::guiding::{bin_of, Grid, Guide, BINS, MAX_BYTES, MAX_CELLS};
use crate::accel::{RayKind, RayQuery};
use crate::color::luminance;
use crate::render::camera::PinholeCamera;
use crate::render::path::PathIntegrator;
use crate::render::sampler::{Sampler, Stream};
use crate::render::vertex::{origin_towards, spawn_origin, Vertex};

/// The training schedule: each pass's share of the render's own samples (camera samples
/// over the image, and each diffusor's samples). Later passes sample with the guide of
/// the earlier ones; all passes' splats are kept.
pub const SCHEDULE: [f64; 3] = [1.0 / 32.0, 1.0 / 32.0, 1.0 / 16.0];

/// Training paths per chunk (one rayon job), and chunks whose splats are held at once.
const CHUNK: u64 = 1024;
const CHUNKS_AT_ONCE: usize = 32;

/// One splat: cell, directional bin, the estimate of the bin's integral of luminance.
type Splat = (u32, u8, f32);

/// What a training run did.
#[derive(Debug, Clone, Default)]
pub struct TrainingStats {
    /// Training paths traced.
    pub paths: u64,
    /// Rays traced.
    pub rays: u64,
    /// Splats added.
    pub splats: u64,
}

/// The diffusor sensors the training paths start from: position, unit normal, the
/// render's samples for it.
pub(crate) type Receiver = (Vec3A, Vec3A, u32);

/// Train a guide over the box `lo..hi` for the render of `pixels` (width, height) at
/// `spp` through `cam`, and for `receivers`; `integ`'s guide is replaced pass by pass and
/// holds the final guide on return.
#[allow(clippy::too_many_arguments)]
pub(crate) fn train<Q: RayQuery>(
    integ: &mut PathIntegrator<Q>,
    lo: Vec3A,
    hi: Vec3A,
    cam: &PinholeCamera,
    pixels: (u32, u32),
    spp: u32,
    receivers: &[Receiver],
    seed: u64,
    pool: &rayon::ThreadPool,
) -> TrainingStats {
    let n_pixels = u64::from(pixels.0) * u64::from(pixels.1);
    let camera_paths = |share: f64| (n_pixels as f64 * f64::from(spp) * share).ceil() as u64;
    let receiver_paths = |share: f64, r: &Receiver| (f64::from(r.2) * share).ceil() as u64;
    let total: u64 = SCHEDULE
        .iter()
        .map(|&s| camera_paths(s) + receivers.iter().map(|r| receiver_paths(s, r)).sum::<u64>())
        .sum();
    // About 16 training paths a cell: finer grids than the data supports are noise.
    let grid = Grid::new(lo, hi, (total / 16).clamp(64, MAX_CELLS as u64) as usize);
    let mut sums = vec![0.0f64; grid.len() * BINS];
    let mut counts = vec![0u32; grid.len()];
    let mut stats = TrainingStats::default();
    for (pass, &share) in SCHEDULE.iter().enumerate() {
        // The jobs of this pass: camera chunks, then each receiver's chunks.
        let mut jobs: Vec<(Option<usize>, u64, u64)> = Vec::new();
        let chunks = |n: u64, who: Option<usize>, jobs: &mut Vec<_>| {
            let mut a = 0;
            while a < n {
                let b = (a + CHUNK).min(n);
                jobs.push((who, a, b));
                a = b;
            }
        };
        let n_cam = camera_paths(share);
        chunks(n_cam, None, &mut jobs);
        for (i, r) in receivers.iter().enumerate() {
            chunks(receiver_paths(share, r), Some(i), &mut jobs);
        }
        let integ_ref = &*integ;
        let stream = |who: Option<usize>| {
            Stream::Guide(((pass as u64) << 32) | who.map_or(0, |i| i as u64 + 1))
        };
        for group in jobs.chunks(CHUNKS_AT_ONCE) {
            let outs: Vec<(Vec<Splat>, u64)> = pool.install(|| {
                group
                    .par_iter()
                    .with_max_len(1)
                    .map(|&(who, a, b)| {
                        let mut splats = Vec::new();
                        let mut rays = 0;
                        let mut pending = Vec::new();
                        for m in a..b {
                            let mut sampler = Sampler::new(seed, stream(who), m);
                            let mut tr = Trainer {
                                integ: integ_ref,
                                grid: &grid,
                                splats: &mut splats,
                                pending: &mut pending,
                                rays: 0,
                            };
                            match who {
                                None => {
                                    // Stratified over the pixels, jittered inside them.
                                    let px = m * n_pixels / n_cam.max(1);
                                    let (x, y) =
                                        (px % u64::from(pixels.0), px / u64::from(pixels.0));
                                    let (jx, jy) = sampler.next_2d();
                                    let dir = cam.direction(x as f32 + jx, y as f32 + jy);
                                    tr.camera_path(cam.origin(), dir, &mut sampler);
                                }
                                Some(i) => {
                                    let (p, n, _) = receivers[i];
                                    tr.path(
                                        Vertex::receiver(p, n),
                                        1,
                                        std::f32::consts::PI,
                                        &mut sampler,
                                    );
                                }
                            }
                            rays += tr.rays;
                        }
                        (splats, rays)
                    })
                    .collect()
            });
            for (splats, rays) in outs {
                stats.rays += rays;
                stats.splats += splats.len() as u64;
                for (c, b, v) in splats {
                    sums[c as usize * BINS + b as usize] += f64::from(v);
                    counts[c as usize] = counts[c as usize].saturating_add(1);
                }
            }
        }
        stats.paths += jobs.iter().map(|&(_, a, b)| b - a).sum::<u64>();
        let sums32: Vec<f32> = sums.iter().map(|&s| s as f32).collect();
        let guide = Guide::from_sums(grid, &sums32, &counts);
        debug_assert!(guide.bytes() <= MAX_BYTES);
        integ.stages.guide = Some(guide);
    }
    stats
}

/// A bounce whose received radiance is known when the path ends: its cell and bin, the
/// path's luminance before it, the throughput's luminance after it, its pdf.
type Pending = (u32, u8, f32, f32, f32);

/// One training path's tracer: the path tracer's loop ([`PathIntegrator`]) that also
/// splats what each vertex received.
struct Trainer<'a, 'b, Q: RayQuery> {
    integ: &'a PathIntegrator<'b, Q>,
    grid: &'a Grid,
    splats: &'a mut Vec<Splat>,
    pending: &'a mut Vec<Pending>,
    rays: u64,
}

impl<Q: RayQuery> Trainer<'_, '_, Q> {
    fn camera_path(&mut self, org: Vec3A, dir: Vec3A, sampler: &mut Sampler) {
        self.rays += 1;
        let st = &self.integ.stages;
        let Some(hit) = self
            .integ
            .accel
            .trace(org, dir, 0.0, f32::INFINITY, RayKind::Camera)
        else {
            return;
        };
        if st.max_depth <= 1 {
            return;
        }
        let sp = st.shading.surface(org, dir, &hit);
        let v = st.vertex(&sp, -dir, sampler);
        self.path(v, 1, 1.0, sampler);
    }

    /// Extend a path from `v` at `depth` as `PathIntegrator::continue_path` does (beta
    /// starting at 1), splatting each light sample that arrives and, at the end, each
    /// bounce's received radiance.
    fn path(&mut self, mut v: Vertex, mut depth: u32, beta_scale: f32, sampler: &mut Sampler) {
        let st = &self.integ.stages;
        let accel = self.integ.accel;
        let mut beta = Vec3A::ONE;
        let mut l = 0.0f32;
        self.pending.clear();
        loop {
            if depth >= st.max_depth {
                break;
            }
            let origin = spawn_origin(&v);
            let cell = self.grid.cell(v.p) as u32;
            if let Some(shadow) = st.light_sample(&v, origin, beta, sampler) {
                self.rays += 1;
                let from = origin_towards(&v, origin, shadow.dir);
                if shadow.tfar > 0.0 && !accel.blocked(from, shadow.dir, 0.0, shadow.tfar) {
                    let c = luminance(shadow.contrib.to_array());
                    l += c;
                    // Splatted too (the guide learning bounced light alone measured worse):
                    // the light sample's radiance over its pdf, the contribution over the
                    // throughput's f·|cos|.
                    let local = v.frame.to_local(shadow.dir);
                    let (f, _) = v.bsdf.eval(local.to_array());
                    let w = luminance((beta * Vec3A::from(f) * local.z.abs()).to_array());
                    if w > 0.0 && c.is_finite() {
                        self.splats.push((cell, bin_of(shadow.dir) as u8, c / w));
                    }
                }
            }
            let Some(bounce) = st.bsdf_bounce(&v, origin, &mut beta, sampler) else {
                break;
            };
            self.pending.push((
                cell,
                bin_of(bounce.dir) as u8,
                l,
                luminance(beta.to_array()),
                bounce.pdf,
            ));
            self.rays += 1;
            let Some(hit) = accel.trace(
                bounce.origin,
                bounce.dir,
                0.0,
                f32::INFINITY,
                RayKind::Bounce,
            ) else {
                if let Some(c) = st.escaped(&v.light_receiver(origin), &bounce, beta) {
                    l += luminance(c.to_array());
                }
                break;
            };
            let sp = st.shading.surface(bounce.origin, bounce.dir, &hit);
            if let Some(c) = st.landed(&sp, &bounce, beta, &v.light_receiver(origin)) {
                l += luminance(c.to_array());
            }
            depth += 1;
            if !st.roulette(depth, &mut beta, beta_scale, sampler) {
                break;
            }
            v = st.vertex(&sp, -bounce.dir, sampler);
        }
        for &(cell, bin, before, beta_y, pdf) in self.pending.iter() {
            let received = (l - before) / beta_y / pdf;
            if received > 0.0 && received.is_finite() {
                self.splats.push((cell, bin, received));
            }
        }
    }
}
