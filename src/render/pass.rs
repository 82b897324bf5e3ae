//! The render pass: builds the accelerator, the camera, the path tracer and the diffusor
//! list, then runs ONE rayon pass over every sensor's work — the film's tiles and the
//! diffusors, interleaved — sharing the BVH, the lights, the path tracer and the thread
//! pool. Results are collected by work item and assembled in order, so images and readings
//! are identical for any thread count.

use glam::Vec3A;
use rayon::prelude::*;
use std::time::Instant;

use super::camera::{self, PinholeCamera};
use super::path::PathIntegrator;
use super::sensor::film::TILE;
use super::sensor::film::{finish_pixel, Film};
use super::sensor::meter::{meter_sums, reading, MeterBudget};
use super::sensor::placement;
use super::sensor::sums::ElementSums;
use super::settings::{IntegratorKind, RenderSettings};
use super::shard::{PartialSums, Share};
use super::vertex::Stages;
use crate::accel::{Accel, RayQuery, RayRecorder, RecordedRay};
use crate::image::{DiffusorReading, ImageMeta, RadianceImage, Units};
use crate::scene::{Diffusor, GridLayout, SceneDesc};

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
    /// Camera samples taken (pixels × spp).
    pub pixel_samples: u64,
    /// Hemisphere samples taken by the diffusors and sensor points together.
    pub diffusor_samples: u64,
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
    /// Path guiding's training passes (None: the render did not guide).
    pub guiding: Option<GuidingStats>,
}

/// What path guiding cost and holds.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct GuidingStats {
    /// Wall time of the training passes, s (not in `render_s`).
    pub train_s: f64,
    /// Training paths traced (their estimates are discarded).
    pub training_paths: u64,
    /// Rays the training paths traced (not in `rays`).
    pub training_rays: u64,
    /// Memory the guide holds, bytes (at most [`super::guiding::MAX_BYTES`]).
    pub bytes: u64,
    /// Spatial cells of the guide, and how many of them guide.
    pub cells: u64,
    /// Cells that learned enough to guide.
    pub guiding_cells: u64,
}

/// What a render produces.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    /// The image, cd/m² per channel, with emitter fraction and variance.
    pub image: RadianceImage,
    /// One reading per diffusor, in order: scene file, extra (CLI), auto.
    pub diffusors: Vec<DiffusorReading>,
    /// The readings of each sensor grid and point file ([`SceneDesc::sensor_sets`]).
    pub sensor_sets: Vec<SensorSetOutput>,
    /// How the diffusors and sensor points fared against `diffusor_rel_error`, if set.
    pub rel_error: Option<RelErrorCheck>,
    /// Each diffusor's position in the image, pixels (None = behind the camera).
    pub diffusor_pixels: Vec<Option<(f32, f32)>>,
    /// Timings and counters.
    pub stats: RenderStats,
    /// Non-fatal problems (also meant for the report).
    pub warnings: Vec<String>,
}

/// The readings of one sensor grid or point file.
#[derive(Debug, Clone)]
pub struct SensorSetOutput {
    /// The set's name.
    pub name: String,
    /// The grid's layout (None for a point file).
    pub grid: Option<GridLayout>,
    /// The most samples each point was allowed (the per-point and total budgets).
    pub samples_per_point: u32,
    /// One reading per point, in index order.
    pub readings: Vec<DiffusorReading>,
}

/// Diffusors and sensor points whose relative standard error stayed above the target.
#[derive(Debug, Clone)]
pub struct RelErrorCheck {
    /// The target relative standard error.
    pub target: f64,
    /// Diffusors and sensor points metered.
    pub checked: usize,
    /// How many ended above the target (their sample budget ran out first).
    pub unreached: usize,
    /// The one with the largest relative error (infinite for a zero reading), if any
    /// missed the target, with that relative error.
    pub worst: Option<(DiffusorReading, f64)>,
}

impl RelErrorCheck {
    fn new(target: f64, readings: &[&DiffusorReading]) -> Self {
        let rel = |r: &DiffusorReading| {
            if r.illuminance_lux > 0.0 {
                r.std_error_lux / r.illuminance_lux
            } else {
                f64::INFINITY
            }
        };
        let missed: Vec<&&DiffusorReading> =
            readings.iter().filter(|r| !(rel(r) <= target)).collect();
        let worst = missed
            .iter()
            .copied()
            .fold(None::<&DiffusorReading>, |w, r| match w {
                Some(w) if rel(w) >= rel(r) => Some(w),
                _ => Some(r),
            })
            .map(|r| (r.clone(), rel(r)));
        RelErrorCheck {
            target,
            checked: readings.len(),
            unreached: missed.len(),
            worst,
        }
    }

    /// The warning the render gives when the target was missed.
    pub fn warning(&self) -> Option<String> {
        let (w, rel) = self.worst.as_ref()?;
        let rel = if rel.is_finite() {
            format!("{:.2} %", rel * 100.0)
        } else {
            "undefined (0 lux)".into()
        };
        Some(format!(
            "the target relative error {:.2} % was not reached for {} of {} diffusors and sensor points (their sample budget ran out first; raise --diffusor-spp, --sensor-spp or --sensor-budget); worst: '{}' at {rel}, E = {:.4} ± {:.4} lux after {} samples",
            self.target * 100.0,
            self.unreached,
            self.checked,
            w.name,
            w.illuminance_lux,
            w.std_error_lux,
            w.samples
        ))
    }
}

/// Render `desc` (plus `extra_diffusors`, e.g. from the command line) in one pass.
pub fn render(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    progress: &dyn Progress,
) -> crate::Result<RenderOutput> {
    render_with(
        desc,
        extra_diffusors,
        settings,
        progress,
        |a| a,
        Plan::Whole,
    )
    .map(|(out, _, _)| out)
}

/// Render only `share` of every pixel's, diffusor's and sensor point's samples (see
/// [`Share`]) and return their sums: one shard of the render [`render`] would make.
/// A target relative error cannot be sharded (where to stop depends on all the samples).
pub fn render_share(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    share: Share,
    progress: &dyn Progress,
) -> crate::Result<PartialSums> {
    if settings.diffusor_rel_error.is_some() {
        return Err(crate::Error::Config(
            "a target relative error (--diffusor-rel-error) cannot be sharded: where a diffusor stops depends on all its samples".into(),
        ));
    }
    let plan = Plan::Share(share);
    let (_, sums, _) = render_with(desc, extra_diffusors, settings, progress, |a| a, plan)?;
    Ok(sums.unwrap_or_default())
}

/// The output [`render`] would make, finished from `sums`: the merged sums of shards that
/// together cover every sample (no samples are taken; the scene is set up for the
/// diffusors' placement and the camera's projection). An error when the sums do not fit
/// the settings' image size or the render's diffusor count.
pub fn finish_merged(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    sums: &PartialSums,
    progress: &dyn Progress,
) -> crate::Result<RenderOutput> {
    let plan = Plan::Merged(sums);
    render_with(desc, extra_diffusors, settings, progress, |a| a, plan).map(|(out, _, _)| out)
}

/// Which samples a render takes.
enum Plan<'a> {
    /// All of them.
    Whole,
    /// A share of them, returning the sums.
    Share(Share),
    /// None: finish these merged sums.
    Merged(&'a PartialSums),
}

/// Render as [`render`] does and also return every ray the render pass traced (camera,
/// bounce and shadow rays, in issue order when `settings.threads` is 1) with the
/// accelerator they were traced against: the input of the `raw_embree` benchmark.
/// Recording takes a lock per ray; it is for benchmarks, not for timing.
pub fn record_rays(
    desc: &SceneDesc,
    settings: &RenderSettings,
) -> crate::Result<(RenderOutput, Accel, Vec<RecordedRay>)> {
    let (out, _, rec) = render_with(
        desc,
        &[],
        settings,
        &NoProgress,
        RayRecorder::new,
        Plan::Whole,
    )?;
    let (accel, rays) = rec.into_parts();
    Ok((out, accel, rays))
}

/// One unit of the pass's work.
#[derive(Debug, Clone, Copy)]
enum WorkItem {
    /// A tile of the film, by index.
    Tile(usize),
    /// A run of diffusors `start..end`, by index in the render's diffusor list.
    Diffusors(usize, usize),
}

/// What a work item produced, with the rays it traced and the thread time it took (s).
enum WorkOut {
    Tile {
        index: usize,
        pixels: Vec<ElementSums>,
        rays: u64,
        seconds: f64,
    },
    Diffusors {
        start: usize,
        sums: Vec<ElementSums>,
        rays: u64,
        seconds: f64,
    },
}

/// The work list: every tile, with the runs of diffusors spread over its first half —
/// interleaved with tiles, and never left as a long tail at the end of the pass.
fn work_list(n_tiles: usize, runs: &[(usize, usize)]) -> Vec<WorkItem> {
    let mut work = Vec::with_capacity(n_tiles + runs.len());
    let mut next = runs.iter().enumerate().peekable();
    for t in 0..n_tiles {
        while let Some((_, &(a, b))) = next.next_if(|&(i, _)| (i * n_tiles / 2) / runs.len() <= t) {
            work.push(WorkItem::Diffusors(a, b));
        }
        work.push(WorkItem::Tile(t));
    }
    work.extend(next.map(|(_, &(a, b))| WorkItem::Diffusors(a, b)));
    work
}

/// The runs of diffusors the pass meters, one work item each: every individual diffusor
/// alone (as many samples as a few tiles), and the sensor points `n_individual..n_all` in
/// runs of about one tile's camera samples, so that thousands of cheap points do not each
/// cost a work item's overhead.
fn diffusor_runs(
    n_individual: usize,
    n_all: usize,
    samples_per_point: u32,
    tile_samples: u64,
) -> Vec<(usize, usize)> {
    let per_run = (tile_samples / u64::from(samples_per_point.max(1))).clamp(1, 4096) as usize;
    let mut runs: Vec<(usize, usize)> = (0..n_individual).map(|i| (i, i + 1)).collect();
    let mut a = n_individual;
    while a < n_all {
        let b = (a + per_run).min(n_all);
        runs.push((a, b));
        a = b;
    }
    runs
}

fn render_with<Q: RayQuery>(
    desc: &SceneDesc,
    extra_diffusors: &[Diffusor],
    settings: &RenderSettings,
    progress: &dyn Progress,
    wrap: impl FnOnce(Accel) -> Q,
    plan: Plan,
) -> crate::Result<(RenderOutput, Option<PartialSums>, Q)> {
    settings.check()?;
    if settings.integrator.measures_light() && !desc.has_light() {
        return Err(crate::Error::scene(
            &desc.source,
            format!(
                "the scene has no lights, no emissive materials and no sky: nothing to render{}",
                desc.missing_light_advice()
            ),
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
            let auto = crate::render::framing::camera(desc);
            let eye = auto.world_from_camera.transform_point3(glam::Vec3::ZERO);
            warnings.push(format!(
                "{}: the file has no camera{}; rendering with an automatic camera 'auto' at ({:.3}, {:.3}, {:.3}) m looking at the centre of the scene's bounding box from the diagonal that sees the most lit surface",
                desc.source.display(),
                desc.missing_camera_advice(),
                eye.x,
                eye.y,
                eye.z
            ));
            auto
        }
    };
    let (w, h) = (settings.width, settings.height);
    let cam = PinholeCamera::new(&scene_camera, w, h);
    let (lo, hi) = camera::bounds(desc);
    let scene_radius = ((hi - lo).length() * 0.5).max(1e-3);
    let mut stages = Stages::new(
        desc,
        scene_radius,
        settings.max_depth,
        settings.rr_depth.max(1),
    );
    stages.lights.set_selection(settings.light_selection);
    let mut integ = PathIntegrator {
        accel: &query,
        stages,
    };

    let mut diffusors = placement::diffusors(
        desc,
        extra_diffusors,
        settings.auto_diffusors,
        &integ,
        &cam,
        (w, h),
    )?;
    let extent = placement::extent(desc);
    // The sensor points follow the individual diffusors, so those keep their indices (and
    // random streams) whether or not a scene has grids.
    let n_individual = diffusors.len();
    for set in &desc.sensor_sets {
        diffusors.extend(set.points.iter().cloned());
    }
    let measures_light = settings.integrator.measures_light();
    let sensor_spp = settings.sensor_samples(diffusors.len() - n_individual)?;
    let budget_samples = |i: usize| match (measures_light, i < n_individual) {
        (false, _) => 0,
        (true, true) => settings.diffusor_spp,
        (true, false) => sensor_spp,
    };
    let placement_warnings: Vec<Option<String>> = pool.install(|| {
        diffusors
            .par_iter()
            .enumerate()
            .map(|(i, d)| placement::warning(accel, i, d, settings.seed, scene_radius, extent))
            .collect()
    });

    let guiding = (settings.guiding && measures_light).then(|| {
        let receivers: Vec<_> = diffusors
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let n = Vec3A::from(d.normal).normalize_or(Vec3A::Y);
                (Vec3A::from(d.position), n, budget_samples(i))
            })
            .collect();
        let t0 = Instant::now();
        let t = super::guide_training::train(
            &mut integ,
            lo,
            hi,
            &cam,
            (w, h),
            settings.spp,
            &receivers,
            settings.seed,
            &pool,
        );
        let guide = integ.stages.guide.as_ref();
        let (cells, guiding_cells) = guide.map_or((0, 0), |g| g.cells());
        GuidingStats {
            train_s: t0.elapsed().as_secs_f64(),
            training_paths: t.paths,
            training_rays: t.rays,
            bytes: guide.map_or(0, |g| g.bytes()) as u64,
            cells: cells as u64,
            guiding_cells: guiding_cells as u64,
        }
    });
    let integ = integ;

    let mut film = Film::new(w, h);
    let budget_of = |i: usize| MeterBudget {
        samples: budget_samples(i),
        rel_error: settings.diffusor_rel_error,
    };
    let runs = diffusor_runs(
        n_individual,
        diffusors.len(),
        sensor_spp,
        u64::from(TILE * TILE) * u64::from(settings.spp),
    );
    let share = match plan {
        Plan::Share(share) => share,
        _ => Share::WHOLE,
    };
    let work = match plan {
        Plan::Merged(_) => Vec::new(),
        _ => work_list(film.tile_count(), &runs),
    };
    let most_samples: u64 = (0..diffusors.len())
        .map(|i| u64::from(budget_of(i).samples))
        .sum();
    progress.start(w as u64 * h as u64 * settings.spp as u64 + most_samples);

    let t_render = Instant::now();
    let outs: Vec<crate::Result<WorkOut>> = pool.install(|| {
        // One work item per rayon job: rayon's default splitting hands each thread a run of
        // about a quarter of the items that it then works through alone, and on small
        // renders one thread would sit idle for the end of the pass.
        work.par_iter()
            .with_max_len(1)
            .map(|&item| {
                if progress.cancelled() {
                    return Err(crate::Error::Interrupted);
                }
                let t0 = Instant::now();
                Ok(match item {
                    WorkItem::Diffusors(a, b) => {
                        let mut scratch = Default::default();
                        let mut rays = 0;
                        let mut sums = Vec::with_capacity(b - a);
                        for i in a..b {
                            let budget = budget_of(i);
                            let (s, r) = meter_sums(
                                i,
                                &diffusors[i],
                                &integ,
                                budget,
                                settings.seed,
                                &mut scratch,
                                share.range(budget.samples),
                            );
                            progress.advance(s.samples());
                            rays += r;
                            sums.push(s);
                        }
                        WorkOut::Diffusors {
                            start: a,
                            sums,
                            rays,
                            seconds: t0.elapsed().as_secs_f64(),
                        }
                    }
                    WorkItem::Tile(t) => {
                        let samples = share.range(settings.spp);
                        let n = samples.len() as u64;
                        let tile = film.render_tile(t, &integ, &cam, settings, samples);
                        progress.advance(tile.pixels.len() as u64 * n);
                        WorkOut::Tile {
                            index: t,
                            pixels: tile.pixels,
                            rays: tile.rays,
                            seconds: t0.elapsed().as_secs_f64(),
                        }
                    }
                })
            })
            .collect()
    });
    let render_s = t_render.elapsed().as_secs_f64();
    // The merged sums stand in for the pass's output, work item by work item.
    let (outs, rays_before, render_s) = match plan {
        Plan::Merged(m) => {
            if m.pixels.len() != (w * h) as usize || m.diffusors.len() != diffusors.len() {
                return Err(crate::Error::Config(format!(
                    "the merged sums are for a {}x{} image with {} diffusors and sensor points, the render has {w}x{h} and {}",
                    m.width, m.height, m.diffusors.len(), diffusors.len()
                )));
            }
            let tiles = (0..film.tile_count()).map(|t| {
                Ok(WorkOut::Tile {
                    index: t,
                    pixels: film.tile_pixels(t).map(|i| m.pixels[i]).collect(),
                    rays: 0,
                    seconds: 0.0,
                })
            });
            let runs = runs.iter().map(|&(a, b)| {
                Ok(WorkOut::Diffusors {
                    start: a,
                    sums: m.diffusors[a..b].to_vec(),
                    rays: 0,
                    seconds: 0.0,
                })
            });
            (tiles.chain(runs).collect(), m.rays, m.render_s)
        }
        _ => (outs, 0, render_s),
    };
    let mut partial =
        matches!(plan, Plan::Share(_)).then(|| PartialSums::zero(w, h, diffusors.len()));

    let mut readings: Vec<Option<DiffusorReading>> = vec![None; diffusors.len()];
    let mut stats = RenderStats {
        build_s,
        render_s,
        rays: rays_before,
        threads,
        embree_version: accel.embree_version(),
        camera: scene_camera.name.clone(),
        guiding,
        ..Default::default()
    };
    for out in outs {
        match out? {
            WorkOut::Tile {
                index,
                pixels,
                rays,
                seconds,
            } => {
                stats.rays += rays;
                stats.tile_thread_s += seconds;
                for p in &pixels {
                    stats.nonfinite_samples += p.nonfinite();
                    stats.pixel_samples += p.samples() + p.nonfinite();
                }
                if let Some(part) = &mut partial {
                    for (i, p) in film.tile_pixels(index).zip(&pixels) {
                        part.pixels[i] = *p;
                    }
                }
                let finished = pixels.iter().map(|p| finish_pixel(p, settings.spp));
                film.add_tile(index, finished.collect());
            }
            WorkOut::Diffusors {
                start,
                sums,
                rays,
                seconds,
            } => {
                stats.rays += rays;
                stats.diffusor_thread_s += seconds;
                for (k, s) in sums.iter().enumerate() {
                    let index = start + k;
                    if let Some(part) = &mut partial {
                        part.diffusors[index] = *s;
                    }
                    let mut reading = reading(&diffusors[index], s);
                    stats.diffusor_samples += reading.samples;
                    // The placement's warning first, then the estimate's own (non-finite
                    // samples), then a reading of exactly nothing: no sample found light.
                    let nothing = (reading.samples > 0
                        && reading.illuminance_lux == 0.0
                        && reading.std_error_lux == 0.0)
                        .then(|| format!("it reads exactly 0 lux with zero standard error: none of its {} samples reached any light (does its normal face away from the lit side, or is it outside the scene or inside an object?)", reading.samples));
                    let parts: Vec<String> = [
                        placement_warnings[index].clone(),
                        reading.warning.take(),
                        nothing,
                    ]
                    .into_iter()
                    .flatten()
                    .collect();
                    reading.warning = (!parts.is_empty()).then(|| parts.join("; "));
                    readings[index] = Some(reading);
                }
            }
        }
    }
    let mut all: Vec<DiffusorReading> = readings.into_iter().flatten().collect();
    let rel_error = settings
        .diffusor_rel_error
        .filter(|_| measures_light)
        .map(|t| {
            let check = RelErrorCheck::new(t, &all.iter().collect::<Vec<_>>());
            warnings.extend(check.warning());
            check
        });
    let mut sensor_sets = Vec::with_capacity(desc.sensor_sets.len());
    let mut rest = all.split_off(n_individual);
    for set in &desc.sensor_sets {
        let tail = rest.split_off(set.points.len());
        let readings = std::mem::replace(&mut rest, tail);
        let warned: Vec<&DiffusorReading> =
            readings.iter().filter(|r| r.warning.is_some()).collect();
        if let Some(first) = warned.first() {
            warnings.push(format!(
                "sensor set '{}': {} of {} points have warnings; the first, '{}': {}",
                set.name,
                warned.len(),
                readings.len(),
                first.name,
                first.warning.as_deref().unwrap_or_default()
            ));
        }
        sensor_sets.push(SensorSetOutput {
            name: set.name.clone(),
            grid: set.grid.clone(),
            samples_per_point: if measures_light { sensor_spp } else { 0 },
            readings,
        });
    }
    let diffusor_readings = all;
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
    let mut image = film.into_image();
    image.meta = ImageMeta {
        units: match settings.integrator {
            IntegratorKind::Path => Units::AbsoluteCdM2,
            IntegratorKind::Illuminance => Units::IlluminanceLux,
            IntegratorKind::Debug | IntegratorKind::Normals => Units::Relative,
        },
        spp: Some(settings.spp),
        seed: Some(settings.seed),
        scene: Some(desc.source.display().to_string()),
        camera: Some(scene_camera.name.clone()),
        diffusors: diffusor_readings.clone(),
    };
    let diffusor_pixels = diffusors[..n_individual]
        .iter()
        .map(|d| cam.project(Vec3A::from(d.position)))
        .collect();
    drop(integ);
    if let Some(part) = &mut partial {
        part.rays = stats.rays;
        part.render_s = render_s;
    }
    Ok((
        RenderOutput {
            image,
            diffusors: diffusor_readings,
            sensor_sets,
            rel_error,
            diffusor_pixels,
            stats,
            warnings,
        },
        partial,
        query,
    ))
}
