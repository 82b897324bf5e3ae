//! `tonemeter render`: load a scene, render image and diffusors in one pass, write
//! `<out>/<stem>.exr`, `.json` and `.png` previews atomically.

use anyhow::bail;
use clap::ValueEnum;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use tonemeter::render::{self, IntegratorKind, Progress, RenderOverrides, RenderSettings};
use tonemeter::scene::{self, Diffusor, DiffusorSource};

/// Estimator choice on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum IntegratorArg {
    /// Path tracer, absolute cd/m².
    Path,
    /// Albedo shaded by view angle (checks materials and textures).
    Debug,
    /// Shading normals.
    Normals,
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
    /// Camera name (glTF camera or node name) [default: the first].
    #[arg(long)]
    pub camera: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Estimator.
    #[arg(long, value_enum, default_value = "path")]
    pub integrator: IntegratorArg,
    /// Add a diffusor: NAME@x,y,z[/nx,ny,nz] (metres; normal default +Y). Repeatable.
    #[arg(long = "diffusor", value_parser = parse_diffusor)]
    pub diffusor: Vec<Diffusor>,
    /// Place diffusors automatically: `auto` (16×16 grid) or `auto=N` (N×N).
    #[arg(long, value_parser = parse_auto)]
    pub diffusors: Option<u32>,
    /// Hemisphere samples per diffusor.
    #[arg(long, default_value_t = 8192)]
    pub diffusor_spp: u32,
    /// Stop a diffusor early at this relative standard error (e.g. 0.01).
    #[arg(long)]
    pub diffusor_rel_error: Option<f64>,
    /// Tone map with these operators (comma-separated, or `all`): writes
    /// `<stem>.<operator>.png`, a contact sheet and the histogram, and adds a `tonemap`
    /// section to the report. Operator defaults are those of docs/operators.md.
    #[arg(long, value_delimiter = ',')]
    pub tonemap: Vec<String>,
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

    let t_load = Instant::now();
    let limits = scene::LoadLimits {
        max_texture_texels: args.max_texture_pixels,
    };
    let desc = scene::load_with(&args.scene, &limits)?;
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
    let settings = RenderSettings {
        threads: args.threads,
        integrator: match args.integrator {
            IntegratorArg::Path => IntegratorKind::Path,
            IntegratorArg::Debug => IntegratorKind::Debug,
            IntegratorArg::Normals => IntegratorKind::Normals,
        },
        diffusor_spp: args.diffusor_spp,
        diffusor_rel_error: args.diffusor_rel_error,
        auto_diffusors: args.diffusors,
        ..RenderSettings::resolve(&desc, &overrides)
    };
    if settings.diffusor_spp == 0 {
        bail!("--diffusor-spp must be at least 1");
    }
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
    let result = render::render(&desc, &args.diffusor, &settings, &progress);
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

    let stem = crate::output_stem(&args.out, &args.scene)?;
    let path = |ext: &str| args.out.join(format!("{stem}.{ext}"));
    tonemeter::image::exr::write(&path("exr"), &out.image)?;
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
    let written = write_display_images(&args, &out, &stem, &mut report)?;
    report.timing_s.total = t_total.elapsed().as_secs_f64();
    let json = serde_json::to_vec_pretty(&report)?;
    tonemeter::io::write_atomic(&path("json"), &json)?;

    print_summary(&args.scene, &report, &args.out, &stem);
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}

/// The preview (mean value mapping), the diffusor overlay, and with `--tonemap` one PNG
/// per operator plus the contact sheet and histogram. Statistics are computed once.
fn write_display_images(
    args: &RenderArgs,
    out: &tonemeter::render::RenderOutput,
    stem: &str,
    report: &mut tonemeter::report::RenderReport,
) -> anyhow::Result<Vec<PathBuf>> {
    use tonemeter::output::{histogram, map_operators, markers, sheet, sheet_label};
    use tonemeter::tonemap::{Display, ImageStats, Params};
    let path = |ext: &str| args.out.join(format!("{stem}.{ext}"));
    let img = &out.image;
    let stats = ImageStats::from_image(img)?;
    let display = Display::default();
    let encoding = display.encoding;
    let mut written = Vec::new();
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
        return Ok(written);
    }
    let params = Params::default();
    let mut names: Vec<&str> = if args.tonemap.iter().any(|t| t == "all") {
        tonemeter::tonemap::ALL_OPERATOR_NAMES.to_vec()
    } else {
        args.tonemap.iter().map(String::as_str).collect()
    };
    for n in &names {
        tonemeter::tonemap::by_name(n, &params)?; // unknown names fail before anything is written
    }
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
                    let p = path(&format!("{name}.png"));
                    tonemeter::image::png::write_srgb8(
                        &p,
                        m.width,
                        m.height,
                        &m.display_linear,
                        encoding,
                    )?;
                    written.push(p);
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
    tonemeter::image::png::write_srgb8(
        &path("png"),
        preview.width,
        preview.height,
        &preview.display_linear,
        encoding,
    )?;
    written.insert(0, path("png"));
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
        let p = path("diffusors.png");
        markers::write(
            &p,
            preview.width,
            preview.height,
            &preview.display_linear,
            &marks,
            encoding,
        )?;
        written.push(p);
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
            let p = path("sheet.png");
            sheet::write(&p, &tiles, 4, img.width.min(320), encoding)?;
            written.push(p);
        }
        let p = path("histogram.png");
        let mil = tonemeter::output::min_info_loss_interval(&mapped);
        histogram::write(
            &p,
            &stats,
            &histogram::Marks { min_info_loss: mil },
            900,
            500,
        )?;
        written.push(p);
    }
    Ok(written)
}

fn print_summary(scene: &Path, r: &tonemeter::report::RenderReport, out: &Path, stem: &str) {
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
    // The PNGs, the preview among them, are listed by the caller as they were written: a
    // black image has none.
    println!("wrote {0}/{1}.exr, {0}/{1}.json", out.display(), stem);
}
