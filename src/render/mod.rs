//! The renderer: builds the accelerator, then runs ONE rayon pass over all sensors' work —
//! camera film tiles and virtual diffusors, interleaved — sharing the BVH, the lights, the
//! integrator and the thread pool. Results are collected by work index and assembled in
//! order, so images and readings are identical for any thread count.

pub mod bsdf;
pub mod camera;
pub mod integrator;
mod lanes;
pub mod light;
mod prefetch;
pub mod sampler;
pub mod sampling;
pub mod shading;
pub mod wavefront;

use glam::Vec3A;
use rayon::prelude::*;
use std::time::Instant;

use crate::accel::{Accel, RayQuery, RayRecorder, RecordedRay};
use crate::image::{DiffusorReading, ImageMeta, RadianceImage, Units};
use crate::meter::{self, IrradianceEstimator, MeterBudget};
use crate::scene::{Diffusor, DiffusorSource, SceneDesc};
use camera::PinholeCamera;
pub use integrator::IntegratorKind;
use integrator::{PathIntegrator, PathSample};
use sampler::{Sampler, Stream};
use wavefront::{BatchBuffers, BATCH};

/// Tile edge in pixels: small enough to balance 2 threads on small images, large enough
/// that per-tile overhead vanishes.
pub const TILE: u32 = 16;

/// What to render and how.
#[derive(Debug, Clone)]
pub struct RenderSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every random stream.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Maximum path length in segments.
    pub max_depth: u32,
    /// Depth at which Russian roulette starts.
    pub rr_depth: u32,
    /// Camera name (None = the first).
    pub camera: Option<String>,
    /// Estimator.
    pub integrator: IntegratorKind,
    /// Samples per diffusor.
    pub diffusor_spp: u32,
    /// Optional target relative standard error per diffusor.
    pub diffusor_rel_error: Option<f64>,
    /// Place an N×N grid of diffusors at the first camera hits.
    pub auto_diffusors: Option<u32>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            spp: 64,
            seed: 0,
            threads: 0,
            width: 512,
            height: 384,
            max_depth: 16,
            rr_depth: 4,
            camera: None,
            integrator: IntegratorKind::Path,
            diffusor_spp: 8192,
            diffusor_rel_error: None,
            auto_diffusors: None,
        }
    }
}

/// Progress reporting and cancellation, implemented by the CLI (the library never prints).
pub trait Progress: Sync {
    /// The pass is starting with this many work units (pixel samples + diffusor samples).
    fn start(&self, _total_units: u64) {}
    /// `units` more are done.
    fn advance(&self, _units: u64) {}
    /// Whether the user asked to stop (checked between work items).
    fn cancelled(&self) -> bool {
        false
    }
}

/// A progress sink that ignores everything.
pub struct NoProgress;
impl Progress for NoProgress {}

/// Timings and counters of one render.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RenderStats {
    /// BVH build time, s.
    pub build_s: f64,
    /// Render pass wall time, s.
    pub render_s: f64,
    /// Thread time spent on diffusors, s (summed over threads).
    pub diffusor_thread_s: f64,
    /// Thread time spent on image tiles, s (summed over threads).
    pub tile_thread_s: f64,
    /// Rays traced (closest-hit and shadow).
    pub rays: u64,
    /// Samples dropped because they were NaN or infinite.
    pub nonfinite_samples: u64,
    /// Worker threads used.
    pub threads: usize,
    /// Embree runtime version (40400 = 4.4.0).
    pub embree_version: i64,
    /// Camera used.
    pub camera: String,
}

/// What a render produces.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    /// The image, cd/m² per channel, with emitter fraction and variance.
    pub image: RadianceImage,
    /// One reading per diffusor, in order: scene file, extra (CLI), auto.
    pub diffusors: Vec<DiffusorReading>,
    /// Each diffusor's position in the image, pixels (None = behind the camera).
    pub diffusor_pixels: Vec<Option<(f32, f32)>>,
    /// Timings and counters.
    pub stats: RenderStats,
    /// Non-fatal problems (also meant for the report).
    pub warnings: Vec<String>,
}

struct PixelOut {
    rgb: [f32; 3],
    variance: f32,
    emitter: f32,
}

enum WorkOut {
    Tile {
        pixels: Vec<PixelOut>,
        rays: u64,
        nonfinite: u64,
        seconds: f64,
    },
    Diffusor {
        reading: Box<DiffusorReading>,
        rays: u64,
        seconds: f64,
    },
}

impl<Q: RayQuery> IrradianceEstimator for PathIntegrator<'_, Q> {
    type Scratch = BatchBuffers;

    fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32) {
        PathIntegrator::irradiance_sample(self, p, n, sampler)
    }

    fn irradiance_samples(
        &self,
        p: Vec3A,
        n: Vec3A,
        samplers: &mut Vec<Sampler>,
        out: &mut Vec<(Vec3A, u32)>,
        scratch: &mut Self::Scratch,
    ) {
        self.irradiance_batch(p, n, samplers, out, scratch)
    }
}

fn check_settings(s: &RenderSettings) -> crate::Result<()> {
    if s.spp == 0 || s.width == 0 || s.height == 0 {
        return Err(crate::Error::Config(format!(
            "spp ({}) and resolution ({}x{}) must be at least 1",
            s.spp, s.width, s.height
        )));
    }
    if s.max_depth == 0 {
        return Err(crate::Error::Config(
            "--max-depth must be at least 1".into(),
        ));
    }
    if let Some(r) = s.diffusor_rel_error {
        if !(r > 0.0 && r.is_finite()) {
            return Err(crate::Error::Config(format!(
                "--diffusor-rel-error must be a positive number, got {r}"
            )));
        }
    }
    Ok(())
}

/// Render `desc` (plus `extra_diffusors`, e.g. from the command line) in one pass.
pub fn render(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    progress: &dyn Progress,
) -> crate::Result<RenderOutput> {
    render_with(desc, extra_diffusors, settings, progress, |a| a).map(|(out, _)| out)
}

/// Render as [`render`] does and also return every ray the render pass traced (camera,
/// bounce and shadow rays, in issue order when `settings.threads` is 1) with the
/// accelerator they were traced against: the input of the `raw_embree` benchmark.
/// Recording takes a lock per ray; it is for benchmarks, not for timing.
pub fn record_rays(
    desc: &SceneDesc,
    settings: &RenderSettings,
) -> crate::Result<(RenderOutput, Accel, Vec<RecordedRay>)> {
    let (out, rec) = render_with(desc, &[], settings, &NoProgress, RayRecorder::new)?;
    let (accel, rays) = rec.into_parts();
    Ok((out, accel, rays))
}

fn render_with<Q: RayQuery>(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    progress: &dyn Progress,
    wrap: impl FnOnce(Accel) -> Q,
) -> crate::Result<(RenderOutput, Q)> {
    check_settings(settings)?;
    if settings.integrator == IntegratorKind::Path && !desc.has_light() {
        return Err(crate::Error::scene(
            &desc.source,
            "the scene has no lights, no emissive materials and no sky: nothing to render",
        ));
    }
    let mut warnings = Vec::new();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| crate::Error::Config(format!("thread pool: {e}")))?;
    let threads = pool.current_num_threads();

    let t_build = Instant::now();
    let query = wrap(Accel::build(desc, threads)?);
    let accel = query.accel();
    let build_s = t_build.elapsed().as_secs_f64();

    let scene_camera = match (&settings.camera, desc.camera(settings.camera.as_deref())) {
        (_, Some(c)) => c.clone(),
        (Some(name), None) => {
            let names: Vec<&str> = desc.cameras.iter().map(|c| c.name.as_str()).collect();
            return Err(crate::Error::scene(
                &desc.source,
                format!(
                    "no camera named '{name}' (cameras: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                ),
            ));
        }
        (None, None) => {
            warnings.push(format!(
                "{}: no camera in the scene; framing the bounding box from +Z",
                desc.source.display()
            ));
            PinholeCamera::framing(desc)
        }
    };
    let cam = PinholeCamera::new(&scene_camera, settings.width, settings.height);
    let (lo, hi) = camera::bounds(desc);
    let scene_radius = ((hi - lo).length() * 0.5).max(1e-3);
    let integ = PathIntegrator {
        accel: &query,
        shading: shading::ShadingScene::new(desc),
        lights: light::LightSet::new(desc, scene_radius),
        max_depth: settings.max_depth,
        rr_depth: settings.rr_depth.max(1),
    };

    let mut diffusors: Vec<Diffusor> = desc
        .diffusors
        .iter()
        .chain(extra_diffusors)
        .cloned()
        .collect();
    if let Some(n) = settings.auto_diffusors {
        diffusors.extend(auto_diffusors(
            &integ,
            &cam,
            n,
            settings.width,
            settings.height,
        ));
    }
    for d in &diffusors {
        if !(d.position.is_finite() && d.normal.is_finite() && d.normal.length() > 0.0) {
            return Err(crate::Error::Config(format!(
                "diffusor '{}': position and normal must be finite, normal non-zero",
                d.name
            )));
        }
    }
    let diffusor_warnings: Vec<Option<String>> = diffusors
        .iter()
        .enumerate()
        .map(|(i, d)| placement_warning(accel, i, d, settings.seed, scene_radius))
        .collect();

    let (w, h) = (settings.width, settings.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let n_tiles = (tiles_x * tiles_y) as usize;
    // Diffusors are spread over the first half of the work list: interleaved with tiles and
    // never left as a long tail at the end of the pass.
    let mut work: Vec<(bool, usize)> = (0..n_tiles).map(|t| (false, t)).collect();
    for i in (0..diffusors.len()).rev() {
        let at = (i * n_tiles / 2) / diffusors.len().max(1);
        work.insert(at.min(work.len()), (true, i));
    }
    let budget = MeterBudget {
        samples: if settings.integrator == IntegratorKind::Path {
            settings.diffusor_spp
        } else {
            0
        },
        rel_error: settings.diffusor_rel_error,
    };
    progress.start(
        w as u64 * h as u64 * settings.spp as u64 + diffusors.len() as u64 * budget.samples as u64,
    );

    let t_render = Instant::now();
    let outs: Vec<crate::Result<WorkOut>> = pool.install(|| {
        // One work item per rayon job: rayon's default splitting hands each thread a run of
        // ~n/4 items that it then works through alone, and on small renders one thread sat
        // idle for the last third of the pass (measured: 0.109 s vs 0.166 s busy).
        work.par_iter()
            .with_max_len(1)
            .map(|&(is_diffusor, index)| {
                if progress.cancelled() {
                    return Err(crate::Error::Interrupted);
                }
                let t0 = Instant::now();
                if is_diffusor {
                    let (reading, rays) =
                        meter::meter_one(index, &diffusors[index], &integ, budget, settings.seed);
                    progress.advance(reading.samples);
                    Ok(WorkOut::Diffusor {
                        reading: Box::new(reading),
                        rays,
                        seconds: t0.elapsed().as_secs_f64(),
                    })
                } else {
                    let out = render_tile(
                        &integ,
                        &cam,
                        settings,
                        index as u32 % tiles_x,
                        index as u32 / tiles_x,
                    );
                    if let WorkOut::Tile { pixels, .. } = &out {
                        progress.advance(pixels.len() as u64 * settings.spp as u64);
                    }
                    Ok(match out {
                        WorkOut::Tile {
                            pixels,
                            rays,
                            nonfinite,
                            ..
                        } => WorkOut::Tile {
                            pixels,
                            rays,
                            nonfinite,
                            seconds: t0.elapsed().as_secs_f64(),
                        },
                        other => other,
                    })
                }
            })
            .collect()
    });
    let render_s = t_render.elapsed().as_secs_f64();

    let mut image = RadianceImage::new(w as usize, h as usize);
    let mut emitter = vec![0.0f32; image.rgb.len()];
    let mut variance = vec![0.0f32; image.rgb.len()];
    let mut readings: Vec<Option<DiffusorReading>> = vec![None; diffusors.len()];
    let mut stats = RenderStats {
        build_s,
        render_s,
        threads,
        embree_version: accel.embree_version(),
        camera: scene_camera.name.clone(),
        ..Default::default()
    };
    for (&(is_diffusor, index), out) in work.iter().zip(outs) {
        match out? {
            WorkOut::Tile {
                pixels,
                rays,
                nonfinite,
                seconds,
            } => {
                debug_assert!(!is_diffusor);
                stats.rays += rays;
                stats.nonfinite_samples += nonfinite;
                stats.tile_thread_s += seconds;
                let (tx, ty) = (index as u32 % tiles_x, index as u32 / tiles_x);
                let (x0, y0) = (tx * TILE, ty * TILE);
                let tw = TILE.min(w - x0);
                for (k, px) in pixels.into_iter().enumerate() {
                    let (x, y) = (x0 + k as u32 % tw, y0 + k as u32 / tw);
                    let i = (y * w + x) as usize;
                    image.rgb[i] = px.rgb;
                    variance[i] = px.variance;
                    emitter[i] = px.emitter;
                }
            }
            WorkOut::Diffusor {
                mut reading,
                rays,
                seconds,
            } => {
                stats.rays += rays;
                stats.diffusor_thread_s += seconds;
                // The placement's warning first, then the estimate's own (non-finite samples).
                reading.warning = match (diffusor_warnings[index].clone(), reading.warning) {
                    (Some(a), Some(b)) => Some(format!("{a}; {b}")),
                    (a, b) => a.or(b),
                };
                readings[index] = Some(*reading);
            }
        }
    }
    let diffusor_readings: Vec<DiffusorReading> = readings.into_iter().flatten().collect();
    for r in &diffusor_readings {
        if let Some(wm) = &r.warning {
            warnings.push(format!("diffusor '{}': {wm}", r.name));
        }
    }
    if stats.nonfinite_samples > 0 {
        warnings.push(format!(
            "{} samples were NaN or infinite and were dropped",
            stats.nonfinite_samples
        ));
    }
    image.emitter_fraction = Some(emitter);
    image.variance = Some(variance);
    image.meta = ImageMeta {
        units: if settings.integrator == IntegratorKind::Path {
            Units::AbsoluteCdM2
        } else {
            Units::Relative
        },
        spp: Some(settings.spp),
        seed: Some(settings.seed),
        scene: Some(desc.source.display().to_string()),
        camera: Some(scene_camera.name.clone()),
        diffusors: diffusor_readings.clone(),
    };
    let diffusor_pixels = diffusors
        .iter()
        .map(|d| cam.project(Vec3A::from(d.position)))
        .collect();
    drop(integ);
    Ok((
        RenderOutput {
            image,
            diffusors: diffusor_readings,
            diffusor_pixels,
            stats,
            warnings,
        },
        query,
    ))
}

fn render_tile<Q: RayQuery>(
    integ: &PathIntegrator<Q>,
    cam: &PinholeCamera,
    s: &RenderSettings,
    tx: u32,
    ty: u32,
) -> WorkOut {
    let (x0, y0) = (tx * TILE, ty * TILE);
    let (x1, y1) = ((x0 + TILE).min(s.width), (y0 + TILE).min(s.height));
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    let (mut rays, mut nonfinite) = (0u64, 0u64);
    let origin = cam.origin();
    let spp = s.spp as u64;
    let tile_w = (x1 - x0) as u64;
    let n_samples = tile_w * (y1 - y0) as u64 * spp;
    let pixel_of = |j: u64| {
        let (x, y) = (
            x0 + (j / spp % tile_w) as u32,
            y0 + (j / spp / tile_w) as u32,
        );
        (x, y, y as u64 * s.width as u64 + x as u64)
    };
    let camera_start = |j: u64| {
        let (x, y, pixel_index) = pixel_of(j);
        let mut sampler = Sampler::new(s.seed, Stream::Pixel(pixel_index), j % spp);
        let (jx, jy) = sampler.next_2d();
        (cam.direction(x as f32 + jx, y as f32 + jy), sampler)
    };
    // Samples in (pixel, sample index) order; a pixel's accumulators are finished when its
    // last sample has been added, whatever batch it came in.
    let mut acc = PixelAccumulator::default();
    let mut add = |ps: &PathSample, j: u64| {
        rays += ps.rays as u64;
        if !acc.add(ps) {
            nonfinite += 1;
        }
        if j % spp == spp - 1 {
            pixels.push(std::mem::take(&mut acc).finish(s.spp));
        }
    };
    if s.integrator == IntegratorKind::Path {
        let (mut starts, mut out) = (Vec::with_capacity(BATCH), Vec::with_capacity(BATCH));
        let mut buf = BatchBuffers::default();
        for first in (0..n_samples).step_by(BATCH) {
            let last = (first + BATCH as u64).min(n_samples);
            starts.extend((first..last).map(camera_start));
            integ.camera_batch(origin, &mut starts, &mut out, &mut buf);
            for (ps, j) in out.iter().zip(first..last) {
                add(ps, j);
            }
        }
    } else {
        for j in 0..n_samples {
            let (dir, _) = camera_start(j);
            add(&integ.debug_sample(s.integrator, origin, dir), j);
        }
    }
    WorkOut::Tile {
        pixels,
        rays,
        nonfinite,
        seconds: 0.0,
    }
}

/// One pixel's running sums over its samples.
#[derive(Default)]
struct PixelAccumulator {
    sum: [f64; 3],
    sum_y2: f64,
    n: u32,
    emit: u32,
}

impl PixelAccumulator {
    /// Add a sample; false (and nothing added) if its radiance is not finite.
    fn add(&mut self, ps: &PathSample) -> bool {
        if !ps.radiance.is_finite() {
            return false;
        }
        self.n += 1;
        self.emit += ps.first_hit_emissive as u32;
        let rgb = ps.radiance.to_array();
        for (acc, &v) in self.sum.iter_mut().zip(&rgb) {
            *acc += v as f64;
        }
        let y = crate::color::luminance(rgb) as f64;
        self.sum_y2 += y * y;
        true
    }

    /// Mean, variance of the mean and emitter fraction over `spp` samples.
    fn finish(self, spp: u32) -> PixelOut {
        let nf = self.n.max(1) as f64;
        let mean = [self.sum[0] / nf, self.sum[1] / nf, self.sum[2] / nf];
        let my = crate::color::luminance([mean[0] as f32, mean[1] as f32, mean[2] as f32]) as f64;
        // Variance of the pixel mean: sample variance / n.
        let var = if self.n > 1 {
            ((self.sum_y2 / nf - my * my) * nf / (nf - 1.0)).max(0.0) / nf
        } else {
            0.0
        };
        PixelOut {
            rgb: [mean[0] as f32, mean[1] as f32, mean[2] as f32],
            variance: var as f32,
            emitter: self.emit as f32 / spp as f32,
        }
    }
}

/// The survey authors' default placement: an n×n grid through the image plane, a diffusor
/// at each first hit with the surface normal facing the camera, skipping misses and emitters.
fn auto_diffusors<Q: RayQuery>(
    integ: &PathIntegrator<Q>,
    cam: &PinholeCamera,
    n: u32,
    width: u32,
    height: u32,
) -> Vec<Diffusor> {
    let mut out = Vec::new();
    let org = cam.origin();
    for j in 0..n {
        for i in 0..n {
            let x = (i as f32 + 0.5) / n as f32 * width as f32;
            let y = (j as f32 + 0.5) / n as f32 * height as f32;
            let dir = cam.direction(x, y);
            // Not part of the render pass: not recorded.
            let Some(hit) = integ.accel.accel().intersect(org, dir, 0.0, f32::INFINITY) else {
                continue;
            };
            let sp = integ.shading.surface(org, dir, &hit);
            if integ.shading.is_emissive(&sp) {
                continue;
            }
            let ng = if sp.ng.dot(dir) < 0.0 { sp.ng } else { -sp.ng };
            let ns = if sp.ns.dot(ng) >= 0.0 { sp.ns } else { -sp.ns };
            out.push(Diffusor {
                name: format!("auto_{i}_{j}"),
                position: sp.p.into(),
                normal: ns.into(),
                source: DiffusorSource::Auto,
            });
        }
    }
    out
}

/// Rays that decide whether a diffusor sits inside geometry.
const PLACEMENT_RAYS: u64 = 64;

/// A warning when most of a diffusor's hemisphere is blocked within a tiny distance (it
/// faces into the surface it sits on, or is buried in it), or when nearly every ray hits
/// the back of a surface (it is inside a closed object). 90 % rather than 100 %: a closed
/// mesh can have small gaps; an open single-sided sheet above a diffusor (a table top)
/// covers far less of the hemisphere.
fn placement_warning(
    accel: &Accel,
    index: usize,
    d: &Diffusor,
    seed: u64,
    scene_radius: f32,
) -> Option<String> {
    let p = Vec3A::from(d.position);
    let n = Vec3A::from(d.normal).normalize_or(Vec3A::Y);
    let frame = sampling::Frame::new(n);
    let origin = p + n * integrator::ray_epsilon(p);
    let near = 1e-3 * scene_radius;
    let (mut blocked_near, mut back_faces) = (0u64, 0u64);
    for k in 0..PLACEMENT_RAYS {
        let mut s = Sampler::new(seed, Stream::DiffusorCheck(index as u64), k);
        let (u, v) = s.next_2d();
        let dir = frame.to_world(sampling::cosine_hemisphere(u, v));
        if let Some(hit) = accel.intersect(origin, dir, 0.0, f32::INFINITY) {
            blocked_near += (hit.t < near) as u64;
            back_faces += (hit.ng.dot(dir) > 0.0) as u64;
        }
    }
    if blocked_near * 2 > PLACEMENT_RAYS {
        Some(format!("{blocked_near} of {PLACEMENT_RAYS} hemisphere rays are blocked within {near:.2e} m: the diffusor faces into the surface it sits on or is buried in geometry"))
    } else if back_faces * 10 >= PLACEMENT_RAYS * 9 {
        Some(format!("{back_faces} of {PLACEMENT_RAYS} hemisphere rays hit the back of a surface: the diffusor is probably inside a closed object"))
    } else {
        None
    }
}
