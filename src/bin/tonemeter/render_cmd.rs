//! `tonemeter render`: load a scene, render image and diffusors in one pass, write
//! `<out>/<stem>.exr`, `.json` and `.png` previews, all or nothing.

use anyhow::bail;
use clap::ValueEnum;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use tonemeter::output::staged::Staged;
use tonemeter::render::{self, IntegratorKind, Progress, RenderOverrides, RenderSettings};
use tonemeter::scene::{self, Diffusor, DiffusorSource, GridCells, GridSpec, SensorSet};

/// Light selection on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum LightSelectionArg {
    /// ∝ an estimate of each light's illuminance at the shading point.
    Contribution,
    /// ∝ each light's power.
    Power,
}

/// Estimator choice on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum IntegratorArg {
    /// Path tracer, absolute cd/m².
    Path,
    /// Albedo shaded by view angle (checks materials and textures).
    Debug,
    /// Shading normals.
    Normals,
    /// Illuminance image: lux on the camera-facing side of the first surface seen.
    Illuminance,
}

/// Arguments of `tonemeter render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file: .gltf, .glb, .obj (with an optional same-stem .toml sidecar) or .toml sidecar.
    pub scene: PathBuf,
    /// Samples per pixel [default: the scene's, else 64].
    #[arg(long)]
    pub spp: Option<u32>,
    /// Seed of all random streams [default: the scene's, else 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Image size WxH in pixels [default: the scene's, else 512 wide at the camera's aspect].
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Maximum path length in segments [default: the scene's, else 16].
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Path length in segments from which Russian roulette may end a path (survival
    /// probability min(max throughput, 0.95)); at or above --max-depth none is played
    /// [default: 6].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub rr_depth: Option<u32>,
    /// Camera name (glTF camera or node name) [default: the first].
    #[arg(long)]
    pub camera: Option<String>,
    /// Multiply every emission of the geometry file by this (a number, or `blender` = 683
    /// for a glTF from Blender's exporter, whose Emission Strength is in W/(m²·sr) while its
    /// lights are in candela); replaces a sidecar's `emission_scale` [default: the
    /// sidecar's, else 1].
    #[arg(long, value_parser = tonemeter::scene::emission::parse)]
    pub emission_scale: Option<f32>,
    /// Replace the sky: MODEL[,key=value...] with the sidecar's [sky] keys, e.g.
    /// `cie-clear,horizontal_illuminance_lux=20000` or `cie-overcast,zenith_luminance_cd_m2=3000`
    /// (models: uniform, cie-overcast, cie-clear, cie-type-1 … cie-type-15).
    #[arg(long, value_parser = crate::daylight_args::parse_sky)]
    pub sky: Option<String>,
    /// Replace the sun: key=value,... with the sidecar's [sun] keys, e.g.
    /// `date=2025-06-21,time=12:00,timezone=2,latitude=48.14,longitude=11.58` or
    /// `elevation_deg=40,azimuth_deg=180,direct_normal_illuminance_lux=80000`.
    #[arg(long, value_parser = crate::daylight_args::parse_sun)]
    pub sun: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Estimator.
    #[arg(long, value_enum, default_value = "path")]
    pub integrator: IntegratorArg,
    /// How each next-event estimate chooses its light: `contribution` (∝ an estimate of
    /// each light's illuminance at the shading point) or `power` (∝ each light's power).
    #[arg(long, value_enum, default_value = "contribution")]
    pub light_selection: LightSelectionArg,
    /// Add a diffusor: NAME@x,y,z[/nx,ny,nz] (metres; normal default +Y). Repeatable.
    #[arg(long = "diffusor", value_parser = parse_diffusor)]
    pub diffusor: Vec<Diffusor>,
    /// Place diffusors automatically: `auto` (16×16 grid) or `auto=N` (N×N).
    #[arg(long, value_parser = parse_auto)]
    pub diffusors: Option<u32>,
    /// Hemisphere samples per diffusor.
    #[arg(long, default_value_t = 8192)]
    pub diffusor_spp: u32,
    /// Stop a diffusor or sensor point early at this relative standard error (e.g. 0.01);
    /// render warns about those that did not reach it.
    #[arg(long)]
    pub diffusor_rel_error: Option<f64>,
    /// Add a sensor grid: NAME@x0,y0,z0:x1,y1,z1/SPACING[/nx,ny,nz] — opposite corners of an
    /// axis-aligned rectangle (metres; they share one coordinate), points at the centres of
    /// cells at most SPACING metres wide, normal default the plane's (facing up). Repeatable.
    #[arg(long = "grid", value_parser = parse_grid)]
    pub grid: Vec<SensorSet>,
    /// Add the sensor points of a file (`-` = standard input): `x y z nx ny nz` per line
    /// (rtrace -I) or a CSV with a header `name,x,y,z,nx,ny,nz`; in scene units
    /// (the sidecar's metres_per_unit). Repeatable.
    #[arg(long = "sensors")]
    pub sensors: Vec<PathBuf>,
    /// Most hemisphere samples per sensor point (grids and point files).
    #[arg(long, default_value_t = 1024)]
    pub sensor_spp: u32,
    /// Most hemisphere samples over all sensor points together [default: the image's camera
    /// samples, width × height × spp, or 64 per point if that is more]; each point gets at
    /// most this over the point count.
    #[arg(long)]
    pub sensor_budget: Option<u64>,
    /// Tone map with these operators (comma-separated, or `all`): writes
    /// `<stem>.<operator>.png`, a contact sheet and the histogram, and adds a `tonemap`
    /// section to the report. Operator defaults are those of docs/operators.md.
    #[arg(long, value_delimiter = ',')]
    pub tonemap: Vec<String>,
    /// Also write `<stem>.falsecolor.png`: the image in stepped false colours with a legend
    /// (log scale fitted to the image; `tonemeter falsecolor` chooses the scale).
    #[arg(long)]
    pub falsecolor: bool,
    /// Refuse scenes with more triangles than this (Embree's BVH needs ~100 bytes each).
    #[arg(long, default_value_t = 20_000_000)]
    pub max_triangles: u64,
    /// Refuse textures larger than this many texels (width × height), checked on the image
    /// header before decoding; RGBA8, so 4 bytes each.
    #[arg(long, default_value_t = tonemeter::scene::MAX_TEXTURE_TEXELS)]
    pub max_texture_pixels: u64,
    /// Refuse images with more pixels than this (width × height; the film keeps ~40 bytes each).
    #[arg(long, default_value_t = 8192 * 8192)]
    pub max_pixels: u64,
    /// Refuse renders with more camera samples than this (spp × pixels).
    #[arg(long, default_value_t = 100_000_000_000)]
    pub max_samples: u64,
    /// Render only shard I of N (0-based) of every pixel's, diffusor's and sensor point's
    /// samples into `<stem>.shard-I-of-N.exr` (exact sums) and `.json` (manifest), for
    /// `tonemeter merge`; `auto` takes I and N from a Slurm array, `auto/N` I from
    /// Kubernetes' JOB_COMPLETION_INDEX (README "Shards").
    #[arg(long, value_parser = crate::shard_cmd::parse_shard)]
    pub shard: Option<crate::shard_cmd::ShardArg>,
    /// Render only the camera samples A..B (0-based, B exclusive) of each pixel, and the same
    /// fraction of every diffusor's and sensor point's, as a shard
    /// (`<stem>.samples-A-B-of-SPP.exr`).
    #[arg(long, value_parser = crate::shard_cmd::parse_samples, conflicts_with = "shard")]
    pub samples: Option<(u32, u32)>,
    /// Path guiding: learn where light arrives from in short training passes, then sample
    /// diffuse and rough bounces (camera and diffusor paths) from a mix of that guide and
    /// the BSDF, with MIS (unbiased either way) [default: off].
    #[arg(long, value_enum)]
    pub guiding: Option<OnOff>,
}

/// A switch on the command line.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// What `--shard`/`--samples` need of the command line.
pub(crate) fn shard_request(args: &RenderArgs) -> crate::shard_cmd::ShardRequest<'_> {
    crate::shard_cmd::ShardRequest {
        scene: &args.scene,
        out: &args.out,
        sensors: &args.sensors,
        diffusor: &args.diffusor,
        shard: args.shard,
        samples: args.samples,
        diffusor_rel_error: args.diffusor_rel_error.is_some(),
        guiding: args.guiding == Some(OnOff::On),
    }
}

/// Check the user-raisable limits on a loaded scene and the final settings, before the BVH or
/// the film is allocated. Each error names the limit and the flag that raises it.
fn check_limits(
    args: &RenderArgs,
    desc: &scene::SceneDesc,
    s: &RenderSettings,
) -> anyhow::Result<()> {
    let src = args.scene.display();
    let tris = desc.triangle_count() as u64;
    if tris > args.max_triangles {
        bail!("{src}: the scene has {tris} triangles, more than the limit of {} triangles (raise it with --max-triangles)", args.max_triangles);
    }
    let pixels = u64::from(s.width) * u64::from(s.height);
    if pixels > args.max_pixels {
        bail!("{src}: the image would be {}x{} = {pixels} pixels, more than the limit of {} pixels (raise it with --max-pixels)", s.width, s.height, args.max_pixels);
    }
    let samples = pixels.saturating_mul(u64::from(s.spp));
    if samples > args.max_samples {
        bail!("{src}: {} spp × {pixels} pixels = {samples} samples, more than the limit of {} samples (raise it with --max-samples)", s.spp, args.max_samples);
    }
    Ok(())
}

pub(crate) fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, e.g. 640x480, got '{s}'"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in '{s}'"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in '{s}'"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!(
            "resolution {w}x{h} out of range (1..=16384 per side)"
        ));
    }
    Ok((w, h))
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| {
            c.trim()
                .parse::<f32>()
                .map_err(|_| format!("bad number '{c}'"))
        })
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("expected three finite numbers x,y,z, got '{s}'")),
    }
}

fn parse_diffusor(s: &str) -> Result<Diffusor, String> {
    let (name, rest) = s
        .split_once('@')
        .ok_or_else(|| format!("expected NAME@x,y,z[/nx,ny,nz], got '{s}'"))?;
    if name.is_empty() {
        return Err("diffusor name is empty".into());
    }
    let (pos, normal) = match rest.split_once('/') {
        Some((p, n)) => (parse_vec3(p)?, parse_vec3(n)?),
        None => (parse_vec3(rest)?, Vec3::Y),
    };
    if normal.length() == 0.0 {
        return Err(format!("diffusor '{name}': the normal must not be zero"));
    }
    Ok(Diffusor {
        name: name.into(),
        position: pos,
        normal: normal.normalize(),
        source: DiffusorSource::Cli,
    })
}

fn parse_grid(s: &str) -> Result<SensorSet, String> {
    let form = "expected NAME@x0,y0,z0:x1,y1,z1/SPACING[/nx,ny,nz]";
    let (name, rest) = s
        .split_once('@')
        .ok_or_else(|| format!("{form}, got '{s}'"))?;
    let parts: Vec<&str> = rest.split('/').collect();
    let (corners, spacing, normal) = match parts[..] {
        [c, sp] => (c, sp, None),
        [c, sp, n] => (c, sp, Some(parse_vec3(n)?)),
        _ => return Err(format!("{form}, got '{s}'")),
    };
    let (a, b) = corners
        .split_once(':')
        .ok_or_else(|| format!("{form}: the corners are separated by ':', got '{corners}'"))?;
    let spacing: f32 = spacing
        .trim()
        .parse()
        .map_err(|_| format!("grid '{name}': spacing '{spacing}' is not a number of metres"))?;
    let (origin, u, v) = scene::sensors::rectangle_from_corners(parse_vec3(a)?, parse_vec3(b)?)
        .map_err(|e| format!("grid '{name}': {e}"))?;
    GridSpec {
        name: name.into(),
        origin,
        u,
        v,
        cells: GridCells::Spacing(spacing),
        normal,
        height_m: 0.0,
        margin_m: 0.0,
    }
    .build(DiffusorSource::Cli)
}

/// The sensor sets of `--sensors` files, in `metres_per_unit`, with the files' warnings.
fn read_point_files(
    files: &[PathBuf],
    metres_per_unit: f32,
) -> anyhow::Result<(Vec<SensorSet>, Vec<String>)> {
    use anyhow::Context;
    use std::io::Read;
    let (mut sets, mut warnings) = (Vec::new(), Vec::new());
    for f in files {
        let (text, label, name) = if f.as_os_str() == "-" {
            let mut t = String::new();
            std::io::stdin()
                .read_to_string(&mut t)
                .context("cannot read sensor points from standard input")?;
            (t, "<stdin>".to_string(), "stdin".to_string())
        } else {
            let t = std::fs::read_to_string(f)
                .with_context(|| format!("cannot read sensor points from {}", f.display()))?;
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sensors".into());
            (t, f.display().to_string(), stem)
        };
        let (set, w) = scene::sensors::parse_points(&text, &label, &name, metres_per_unit)?;
        sets.push(set);
        warnings.extend(w);
    }
    Ok((sets, warnings))
}

fn parse_auto(s: &str) -> Result<u32, String> {
    match s.split_once('=') {
        None if s == "auto" => Ok(16),
        Some(("auto", n)) => match n.parse::<u32>() {
            Ok(n) if (1..=64).contains(&n) => Ok(n),
            _ => Err(format!("auto=N needs N in 1..=64, got '{n}'")),
        },
        _ => Err(format!("expected 'auto' or 'auto=N', got '{s}'")),
    }
}

/// indicatif progress on stderr (drawn only on a terminal) plus Ctrl-C cancellation.
struct BarProgress {
    bar: ProgressBar,
    cancel: Arc<AtomicBool>,
}

impl Progress for BarProgress {
    fn start(&self, total: u64) {
        self.bar.set_length(total);
    }
    fn advance(&self, n: u64) {
        self.bar.inc(n);
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Run `tonemeter render`.
pub fn run(args: RenderArgs) -> anyhow::Result<u8> {
    run_with(args, None)
}

/// Run `tonemeter render`, or with `merged` finish those sums of shards instead of
/// rendering (`tonemeter merge`).
pub(crate) fn run_with(
    args: RenderArgs,
    merged: Option<tonemeter::render::shard::PartialSums>,
) -> anyhow::Result<u8> {
    let t_total = Instant::now();
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // A second Ctrl-C falls back to the default behaviour (the process ends).
        let _ = ctrlc::set_handler(move || {
            if c.swap(true, Ordering::Relaxed) {
                std::process::exit(130);
            }
        });
    }

    // The values of the command line first (usage errors, exit 2), before any file is read.
    if args.diffusor_spp == 0 {
        return Err(crate::usage("--diffusor-spp must be at least 1"));
    }
    if args.spp == Some(0) {
        return Err(crate::usage("--spp must be at least 1"));
    }
    crate::shard_cmd::check_usage(&shard_request(&args))?;
    let names = operator_names(&args)?;
    if matches!(args.integrator, IntegratorArg::Illuminance) && !args.tonemap.is_empty() {
        return Err(crate::usage("--tonemap maps luminance, but --integrator illuminance makes an image in lux; its preview is in false colour (see `tonemeter falsecolor`)"));
    }

    let t_load = Instant::now();
    let limits = scene::LoadLimits {
        max_texture_texels: args.max_texture_pixels,
        emission_scale: args.emission_scale,
    };
    let mut desc = scene::load_with(&args.scene, &limits)?;
    if args.sky.is_some() || args.sun.is_some() {
        let text = format!(
            "{}{}",
            args.sky.as_deref().unwrap_or(""),
            args.sun.as_deref().unwrap_or("")
        );
        let label = std::path::Path::new("--sky/--sun");
        scene::sidecar::apply_daylight(&text, label, &mut desc)?;
    }
    let (point_sets, point_warnings) =
        read_point_files(&args.sensors, desc.metres_per_unit.unwrap_or(1.0))?;
    desc.warnings.extend(point_warnings);
    desc.sensor_sets
        .extend(args.grid.iter().cloned().chain(point_sets));
    desc.validate()?;
    let load_s = t_load.elapsed().as_secs_f64();
    for w in &desc.warnings {
        eprintln!("tonemeter: warning: {w}");
    }

    let overrides = RenderOverrides {
        spp: args.spp,
        seed: args.seed,
        resolution: args.resolution,
        max_depth: args.max_depth,
        camera: args.camera.clone(),
    };
    let resolved = RenderSettings::resolve(&desc, &overrides);
    let settings = RenderSettings {
        threads: args.threads,
        rr_depth: args.rr_depth.unwrap_or(resolved.rr_depth),
        integrator: match args.integrator {
            IntegratorArg::Path => IntegratorKind::Path,
            IntegratorArg::Debug => IntegratorKind::Debug,
            IntegratorArg::Normals => IntegratorKind::Normals,
            IntegratorArg::Illuminance => IntegratorKind::Illuminance,
        },
        diffusor_spp: args.diffusor_spp,
        diffusor_rel_error: args.diffusor_rel_error,
        sensor_spp: args.sensor_spp,
        sensor_budget: args.sensor_budget,
        auto_diffusors: args.diffusors,
        light_selection: match args.light_selection {
            LightSelectionArg::Contribution => render::LightSelection::Contribution,
            LightSelectionArg::Power => render::LightSelection::Power,
        },
        guiding: args
            .guiding
            .map_or(render::DEFAULT_GUIDING, |g| g == OnOff::On),
        ..resolved
    };
    if settings.width == 0 || settings.height == 0 || settings.spp == 0 {
        bail!(
            "{}: the resolution and spp must be at least 1 (got {}x{} px, {} spp)",
            args.scene.display(),
            settings.width,
            settings.height,
            settings.spp
        );
    }
    check_limits(&args, &desc, &settings)?;
    let shard = shard_request(&args);
    if let Some(part) = crate::shard_cmd::requested(&shard, &settings)? {
        return crate::shard_cmd::render_part(&shard, &desc, &settings, part);
    }
    let stem = crate::stem(&args.scene);
    let path = |ext: &str| args.out.join(format!("{stem}.{ext}"));
    // Every file this render may write, checked before the render spends its time.
    let mut targets: Vec<PathBuf> = ["exr", "json", "png", "diffusors.png", "sheet.png"]
        .iter()
        .map(|e| path(e))
        .collect();
    targets.push(path("histogram.png"));
    targets.push(path("falsecolor.png"));
    targets.push(path("sensors.csv"));
    targets.extend(names.iter().map(|n| path(&format!("{n}.png"))));
    targets.extend(
        desc.sensor_sets
            .iter()
            .filter(|s| s.grid.is_some())
            .map(|s| path(&grid_chart_ext(&s.name))),
    );
    tonemeter::output::staged::check_targets(&targets)?;

    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {percent}% {per_sec} samples, ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = BarProgress {
        bar,
        cancel: cancel.clone(),
    };
    let result = match &merged {
        None => render::render(&desc, &args.diffusor, &settings, &progress),
        Some(sums) => render::finish_merged(&desc, &args.diffusor, &settings, sums, &progress),
    };
    let (done, total) = (progress.bar.position(), progress.bar.length().unwrap_or(0));
    progress.bar.finish_and_clear();
    let out = match result {
        Ok(o) => o,
        Err(tonemeter::Error::Interrupted) => {
            eprintln!("tonemeter: interrupted: the render of {} did not finish ({done} of {total} samples done); no output was written and earlier files in {} are untouched", args.scene.display(), args.out.display());
            return Ok(130);
        }
        Err(e) => return Err(e.into()),
    };
    for w in &out.warnings {
        eprintln!("tonemeter: warning: {w}");
    }
    if let Some(i) = out.image.first_invalid_pixel() {
        bail!("{}: the render produced a NaN, infinite or negative pixel at ({}, {}); nothing was written", args.scene.display(), i % out.image.width, i / out.image.width);
    }

    crate::create_output_folder(&args.out)?;
    // All or nothing: every file is staged and renamed into place only when all were written.
    let mut staged = Staged::new();
    staged.write_with(&path("exr"), |p| {
        tonemeter::image::exr::write(p, &out.image)
    })?;
    let mut report = tonemeter::report::RenderReport::new(
        &args.scene.display().to_string(),
        desc.triangle_count(),
        &settings,
        &out,
        load_s,
        0.0,
        &desc.warnings,
    );
    report.lights = tonemeter::report::lights(&desc);
    write_display_images(&args, &names, &out, &stem, &mut report, &mut staged)?;
    if !out.sensor_sets.is_empty() {
        staged.write_with(&path("sensors.csv"), |p| {
            tonemeter::output::sensors_csv::write(p, &out.sensor_sets)
        })?;
    }
    for set in out.sensor_sets.iter().filter(|s| s.grid.is_some()) {
        staged.write_with(&path(&grid_chart_ext(&set.name)), |p| {
            tonemeter::output::grid_chart::write(p, set)
        })?;
    }
    report.timing_s.total = t_total.elapsed().as_secs_f64();
    let json = serde_json::to_vec_pretty(&report)?;
    staged.write_bytes(&path("json"), &json)?;
    let written = staged.commit()?;

    print_summary(&args.scene, &report);
    // Only what was renamed into place: a black image has no PNGs.
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}

/// The file name after the stem of a grid's value chart: `<grid>.png`, with the characters
/// a file name should not hold replaced.
fn grid_chart_ext(grid: &str) -> String {
    let safe: String = grid
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{safe}.png")
}

/// The operators `--tonemap` asks for (`all` expanded), each checked to exist: an unknown
/// name is a usage error, found before the render.
fn operator_names(args: &RenderArgs) -> anyhow::Result<Vec<&str>> {
    let names: Vec<&str> = if args.tonemap.iter().any(|t| t == "all") {
        tonemeter::tonemap::ALL_OPERATOR_NAMES.to_vec()
    } else {
        args.tonemap.iter().map(String::as_str).collect()
    };
    let params = tonemeter::tonemap::Params::default();
    for n in &names {
        tonemeter::tonemap::by_name(n, &params)
            .map_err(|e| crate::usage(format!("--tonemap: {e}")))?;
    }
    Ok(names)
}

/// The preview (mean value mapping), the diffusor overlay, and with `--tonemap` one PNG
/// per operator plus the contact sheet and histogram. Statistics are computed once.
fn write_display_images(
    args: &RenderArgs,
    names: &[&str],
    out: &tonemeter::render::RenderOutput,
    stem: &str,
    report: &mut tonemeter::report::RenderReport,
    staged: &mut Staged,
) -> anyhow::Result<()> {
    use tonemeter::output::{histogram, map_operators, markers, sheet, sheet_label};
    use tonemeter::tonemap::{Display, ImageStats, Params};
    let path = |ext: &str| args.out.join(format!("{stem}.{ext}"));
    let img = &out.image;
    let stats = ImageStats::from_image(img)?;
    let display = Display::default();
    let encoding = display.encoding;
    // A warning here is printed and kept in the report, like the loader's and the render's.
    let warn = |report: &mut tonemeter::report::RenderReport, w: String| {
        eprintln!("tonemeter: warning: {w}");
        report.warnings.push(w);
        report.warning_count = report.warnings.len();
    };
    if stats.max_luminance <= 0.0 {
        warn(
            report,
            "the image is black; no PNG previews were written".into(),
        );
        return Ok(());
    }
    let mut falsecolor = |target: PathBuf, quantity| -> anyhow::Result<()> {
        let values = img.luminance();
        let scale = crate::falsecolor_cmd::fit_scale(&values, "log", 8, None, None)?;
        let options = tonemeter::output::falsecolor::Options {
            contours: false,
            legend: true,
        };
        let picture = tonemeter::output::falsecolor::render(
            img.width, img.height, &values, &scale, quantity, options,
        )?;
        staged.write_with(&target, |p| picture.write(p))?;
        Ok(())
    };
    if img.meta.units == tonemeter::image::Units::IlluminanceLux {
        // Lux is not a luminance to tone map: the preview shows the values themselves.
        return falsecolor(
            path("png"),
            tonemeter::output::falsecolor::Quantity::Illuminance,
        );
    }
    if args.falsecolor && img.meta.units == tonemeter::image::Units::AbsoluteCdM2 {
        falsecolor(
            path("falsecolor.png"),
            tonemeter::output::falsecolor::Quantity::Luminance,
        )?;
    }
    let params = Params::default();
    let mut names = names.to_vec();
    if !names.contains(&"mean-value") {
        names.insert(0, "mean-value");
    }
    let runs = map_operators(img, &stats, &display, &params, &names);
    let mut mapped = Vec::new();
    for (name, r) in runs {
        match r {
            Ok(m) => {
                if name != "mean-value"
                    || args.tonemap.iter().any(|t| t == "mean-value" || t == "all")
                {
                    staged.write_with(&path(&format!("{name}.png")), |p| {
                        tonemeter::image::png::write_srgb8(
                            p,
                            m.width,
                            m.height,
                            &m.display_linear,
                            encoding,
                        )
                    })?;
                    report
                        .tonemap
                        .insert(name.clone(), serde_json::to_value(&m.report)?);
                }
                mapped.push(m);
            }
            Err(e) => warn(report, format!("tone mapping with {name} skipped: {e}")),
        }
    }
    let Some(preview) = mapped.iter().find(|m| m.report.name == "mean-value") else {
        anyhow::bail!("the mean value preview could not be made");
    };
    staged.write_with(&path("png"), |p| {
        tonemeter::image::png::write_srgb8(
            p,
            preview.width,
            preview.height,
            &preview.display_linear,
            encoding,
        )
    })?;
    if !out.diffusors.is_empty() {
        let marks: Vec<markers::Marker> = out
            .diffusors
            .iter()
            .zip(&out.diffusor_pixels)
            .map(|(d, &pixel)| markers::Marker {
                pixel,
                label: format!("{}: {:.3} lux", d.name, d.illuminance_lux),
            })
            .collect();
        staged.write_with(&path("diffusors.png"), |p| {
            markers::write(
                p,
                preview.width,
                preview.height,
                &preview.display_linear,
                &marks,
                encoding,
            )
        })?;
    }
    if !args.tonemap.is_empty() {
        let tiles: Vec<sheet::Tile> = mapped
            .iter()
            .filter(|m| {
                m.report.name != "mean-value"
                    || names.len() == 1
                    || args.tonemap.iter().any(|t| t == "mean-value" || t == "all")
            })
            .map(|m| sheet::Tile {
                label: sheet_label(m),
                width: m.width,
                height: m.height,
                display_linear: &m.display_linear,
            })
            .collect();
        if tiles.is_empty() {
            warn(
                report,
                "no operator asked for could tone map the image; no contact sheet was written"
                    .into(),
            );
        } else {
            staged.write_with(&path("sheet.png"), |p| {
                sheet::write(p, &tiles, 4, img.width.min(320), encoding)
            })?;
        }
        let mil = tonemeter::output::min_info_loss_interval(&mapped);
        staged.write_with(&path("histogram.png"), |p| {
            histogram::write_standard(p, &stats, mil)
        })?;
    }
    Ok(())
}

fn print_summary(scene: &Path, r: &tonemeter::report::RenderReport) {
    println!(
        "rendered {}: {}x{} px, {} spp, {}, camera '{}'",
        scene.display(),
        r.resolution[0],
        r.resolution[1],
        r.spp,
        crate::count(r.threads, "thread"),
        r.camera
    );
    println!(
        "time: load {:.3} s, BVH build {:.3} s, render {:.3} s (diffusors {:.3} s), total {:.3} s",
        r.timing_s.load,
        r.timing_s.build,
        r.timing_s.render,
        r.timing_s.diffusors,
        r.timing_s.total
    );
    println!(
        "rays: {} total, {:.3} M rays/s",
        r.rays.total,
        r.rays.per_s / 1e6
    );
    let l = &r.image.luminance_cd_m2;
    println!(
        "luminance: mean {:.4} cd/m², log-mean {:.4} cd/m², median {:.4} cd/m², max {:.4} cd/m², min non-zero {:.4e} cd/m²",
        l.mean, l.log_mean, l.median, l.max, l.min_nonzero
    );
    for d in &r.diffusors {
        println!(
            "diffusor '{}' ({}): E = {:.4} ± {:.4} lux ({} samples){}",
            d.name,
            d.source,
            d.illuminance_lux,
            d.std_error_lux,
            d.samples,
            d.warning
                .as_ref()
                .map(|w| format!(" WARNING: {w}"))
                .unwrap_or_default()
        );
    }
    if let Some(m) = r.median_illuminance_lux {
        println!("median diffusor illuminance: {m:.4} lux");
    }
    // One line per grid or point file, never one per point: the CSV has those.
    for g in &r.grids {
        let s = &g.summary;
        let layout = match (g.counts, g.spacing_m) {
            (Some([nu, nv]), Some([du, dv])) => {
                format!("{nu} × {nv} points at {du:.4} m × {dv:.4} m")
            }
            _ => crate::count(s.points, "point"),
        };
        let ratio = |e: &Option<tonemeter::uniformity::Estimate>| match e {
            Some(e) => format!("{:.4} ± {:.4}", e.value, e.std_error),
            None => "undefined (no light)".into(),
        };
        println!(
            "{} '{}' ({layout}, ≤ {} samples each): E_min {:.4} ± {:.4} lux, E_mean {:.4} ± {:.4} lux, E_max {:.4} ± {:.4} lux, U0 = E_min/E_mean {}, E_min/E_max {}",
            g.kind,
            g.name,
            g.samples_per_point,
            s.e_min_lux.value,
            s.e_min_lux.std_error,
            s.e_mean_lux.value,
            s.e_mean_lux.std_error,
            s.e_max_lux.value,
            s.e_max_lux.std_error,
            ratio(&s.u0),
            ratio(&s.min_over_max)
        );
    }
    if let Some(c) = &r.diffusor_rel_error {
        match &c.worst {
            None => println!(
                "target relative error {:.2} % reached by all {} diffusors and sensor points",
                c.target * 100.0,
                c.checked
            ),
            Some(w) => println!(
                "target relative error {:.2} % NOT reached for {} of {} diffusors and sensor points; worst: '{}' at {}",
                c.target * 100.0,
                c.unreached,
                c.checked,
                w.name,
                w.rel_error
                    .map(|e| format!("{:.2} %", e * 100.0))
                    .unwrap_or_else(|| "undefined (0 lux)".into())
            ),
        }
    }
    if let Some(g) = &r.guiding {
        println!(
            "guiding: {} of {} cells guide, {:.2} MiB; training {} paths in {:.3} s",
            g.guiding_cells,
            g.cells,
            g.bytes as f64 / (1024.0 * 1024.0),
            g.training_paths,
            g.train_s
        );
    }
    let t = &r.throughput;
    if let Some(d) = t.diffusor_samples_per_thread_s {
        println!(
            "throughput: image {:.3} M samples per thread-second, diffusors {:.3} M samples per thread-second ({:.2} of the image's)",
            t.image_samples_per_thread_s / 1e6,
            d / 1e6,
            t.diffusor_over_image.unwrap_or(0.0)
        );
    }
}
