//! Shards: `tonemeter render --shard I/N` (or `--samples A..B`) renders a share of every
//! element's samples into `<stem>.shard-I-of-N.exr` (the exact sums, see
//! `tonemeter::output::partial`) and its manifest `<stem>.shard-I-of-N.json`;
//! `tonemeter merge PART... --out DIR` checks that the parts belong together and cover
//! every sample exactly once, adds their sums one file at a time, and writes what a single
//! render to DIR writes.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

use tonemeter::output::staged::Staged;
use tonemeter::render::shard::{PartialSums, Share};
use tonemeter::render::{self, RenderSettings};

use crate::render_cmd::RenderArgs;

/// `--shard`: an index of a count, or taken from the environment.
#[derive(Debug, Clone, Copy)]
pub enum ShardArg {
    /// `I/N`.
    Fixed(u64, u64),
    /// `auto` or `auto/N`.
    Auto(Option<u64>),
}

/// Parse `I/N`, `auto` or `auto/N`.
pub fn parse_shard(s: &str) -> Result<ShardArg, String> {
    let form = "expected I/N (0 <= I < N), auto or auto/N";
    let (i, n) = match s.split_once('/') {
        Some((i, n)) => (i, Some(n)),
        None => (s, None),
    };
    let n = n
        .map(|n| {
            n.trim()
                .parse::<u64>()
                .map_err(|_| format!("{form}, got '{s}'"))
        })
        .transpose()?;
    if n == Some(0) {
        return Err(format!("the shard count must be at least 1, got '{s}'"));
    }
    if i == "auto" {
        return Ok(ShardArg::Auto(n));
    }
    let (Ok(i), Some(n)) = (i.trim().parse::<u64>(), n) else {
        return Err(format!("{form}, got '{s}'"));
    };
    if i >= n {
        return Err(format!(
            "shard index {i} is not below the count {n} (indices are 0-based)"
        ));
    }
    Ok(ShardArg::Fixed(i, n))
}

/// Parse `A..B` (camera sample indices, A < B).
pub fn parse_samples(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected a sample range A..B with A < B, got '{s}'");
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b) = (a.trim().parse::<u32>(), b.trim().parse::<u32>());
    match (a, b) {
        (Ok(a), Ok(b)) if a < b => Ok((a, b)),
        _ => Err(bad()),
    }
}

/// The shard index and count of `--shard auto[/N]` from the environment: Slurm's array
/// (`SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`), else
/// Kubernetes' indexed Job (`JOB_COMPLETION_INDEX`, of N).
fn shard_from_env(count: Option<u64>) -> anyhow::Result<(u64, u64)> {
    let var = |name: &str| -> anyhow::Result<Option<u64>> {
        match std::env::var(name) {
            Ok(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
                crate::usage(format!("--shard auto: {name}='{v}' is not a whole number"))
            }),
            Err(_) => Ok(None),
        }
    };
    let (index, n) = if let Some(id) = var("SLURM_ARRAY_TASK_ID")? {
        let min = var("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let Some(n) = var("SLURM_ARRAY_TASK_COUNT")? else {
            return Err(crate::usage(
                "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not",
            ));
        };
        if let Some(c) = count.filter(|&c| c != n) {
            return Err(crate::usage(format!(
                "--shard auto/{c}: the Slurm array has {n} tasks (SLURM_ARRAY_TASK_COUNT)"
            )));
        }
        let index = id.checked_sub(min).ok_or_else(|| {
            crate::usage(format!(
                "--shard auto: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
            ))
        })?;
        (index, n)
    } else if let Some(index) = var("JOB_COMPLETION_INDEX")? {
        let Some(n) = count else {
            return Err(crate::usage("--shard auto: JOB_COMPLETION_INDEX gives the index but not the count; use --shard auto/N with N the Job's completions"));
        };
        (index, n)
    } else {
        return Err(crate::usage("--shard auto: neither SLURM_ARRAY_TASK_ID (with SLURM_ARRAY_TASK_COUNT) nor JOB_COMPLETION_INDEX is set"));
    };
    if n == 0 || index >= n {
        return Err(crate::usage(format!("--shard auto: index {index} is not below the count {n} (a Slurm array must be contiguous, e.g. --array=0-{})", n.max(1) - 1)));
    }
    Ok((index, n))
}

/// The options a shard cannot honour, as usage errors (checked before any file is read).
pub fn check_usage(args: &RenderArgs) -> anyhow::Result<()> {
    if args.shard.is_none() && args.samples.is_none() {
        return Ok(());
    }
    if args.diffusor_rel_error.is_some() {
        return Err(crate::usage("--diffusor-rel-error cannot be sharded: where a diffusor stops depends on all of its samples; give fixed budgets (--diffusor-spp, --sensor-spp)"));
    }
    if args.sensors.iter().any(|f| f.as_os_str() == "-") {
        return Err(crate::usage(
            "--sensors - cannot be sharded: `merge` reads the points again; give a file",
        ));
    }
    Ok(())
}

/// One part to render: its share, and its file names' middle (`shard-I-of-N`).
pub struct Part {
    share: Share,
    label: String,
}

/// The part `--shard` or `--samples` asks for, if any (`settings.spp` resolved).
pub fn requested(args: &RenderArgs, settings: &RenderSettings) -> anyhow::Result<Option<Part>> {
    let (i, n) = match (args.shard, args.samples) {
        (Some(ShardArg::Fixed(i, n)), _) => (i, n),
        (Some(ShardArg::Auto(count)), _) => shard_from_env(count)?,
        (None, Some((a, b))) => {
            if b > settings.spp {
                return Err(crate::usage(format!(
                    "--samples {a}..{b}: the render has {} samples per pixel (indices 0..{})",
                    settings.spp, settings.spp
                )));
            }
            let share = Share {
                start: a.into(),
                end: b.into(),
                of: settings.spp.into(),
            };
            let label = format!("samples-{a}-{b}-of-{}", settings.spp);
            return Ok(Some(Part { share, label }));
        }
        (None, None) => return Ok(None),
    };
    Ok(Some(Part {
        share: Share::shard(i, n),
        label: format!("shard-{i}-of-{n}"),
    }))
}

/// What a shard's manifest records.
#[derive(serde::Serialize, serde::Deserialize, Clone)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// The tonemeter version that rendered it.
    pub tonemeter_version: String,
    /// The scene file, as given on the command line.
    pub scene: String,
    /// FNV-1a 64 of the scene's files ([`scene_hash`]), hex.
    pub scene_hash: String,
    /// The folder the render ran in (relative paths in `args` are relative to it).
    pub cwd: String,
    /// The render's arguments after `render`, without `--shard`, `--samples`, `--out`
    /// and `--threads`: what decides the result.
    pub args: Vec<String>,
    /// Samples per pixel, seed, image size (informative; `args` decides).
    pub spp: u32,
    pub seed: String,
    pub width: u32,
    pub height: u32,
    /// Diffusors and sensor points.
    pub elements: usize,
    /// The share of every element's samples.
    pub share: Share,
    /// The camera sample indices of each pixel, [start, end).
    pub pixel_samples: [u32; 2],
    /// The sums' file (beside the manifest), its size and FNV-1a 64 hash.
    pub exr: String,
    pub exr_bytes: u64,
    pub exr_hash: String,
    /// Rays traced, and the render pass's wall time (s) and BVH build time (s).
    pub rays: u64,
    pub render_s: f64,
}

/// The manifest's `format`.
pub const FORMAT: &str = "tonemeter-shard-1";

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The hash of what the scene is read from: the scene file, every file beside it with the
/// same stem (its sidecar, an OBJ's .mtl, a glTF's .bin) and the `--sensors` files.
fn scene_hash(args: &RenderArgs) -> anyhow::Result<String> {
    let mut files = vec![args.scene.clone()];
    let folder = args
        .scene
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = args.scene.file_stem().map(|s| s.to_os_string());
    let mut beside: Vec<PathBuf> = std::fs::read_dir(folder)
        .with_context(|| format!("cannot list {}", folder.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.file_stem().map(|s| s.to_os_string()) == stem
                && p.file_name() != args.scene.file_name()
        })
        .collect();
    beside.sort();
    files.extend(beside);
    files.extend(args.sensors.iter().cloned());
    let mut h = FNV_OFFSET;
    for f in files {
        let bytes = std::fs::read(&f).with_context(|| format!("cannot read {}", f.display()))?;
        h = fnv1a(
            f.file_name()
                .map(|n| n.as_encoded_bytes())
                .unwrap_or_default(),
            h,
        );
        h = fnv1a(&(bytes.len() as u64).to_le_bytes(), h);
        h = fnv1a(&bytes, h);
    }
    Ok(format!("{h:016x}"))
}

/// The `render` arguments of this process that decide the result.
fn deciding_args() -> Vec<String> {
    let all: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let start = all
        .iter()
        .position(|a| a == "render")
        .map_or(all.len(), |i| i + 1);
    let skip = ["--shard", "--samples", "--out", "--threads"];
    let mut out = Vec::new();
    let mut it = all[start..].iter();
    while let Some(a) = it.next() {
        if skip.contains(&a.as_str()) {
            it.next();
        } else if !skip.iter().any(|s| a.starts_with(&format!("{s}="))) {
            out.push(a.clone());
        }
    }
    out
}

/// Render `part` and write its sums and manifest to `--out`, all or nothing.
pub fn render_part(
    args: &RenderArgs,
    desc: &tonemeter::scene::SceneDesc,
    settings: &RenderSettings,
    part: Part,
) -> anyhow::Result<u8> {
    let stem = crate::stem(&args.scene);
    let exr_path = args.out.join(format!("{stem}.{}.exr", part.label));
    let json_path = exr_path.with_extension("json");
    tonemeter::output::staged::check_targets([&exr_path, &json_path])?;
    let scene_hash = scene_hash(args)?;
    let sums = render::render_share(
        desc,
        &args.diffusor,
        settings,
        part.share,
        &render::NoProgress,
    )?;
    crate::create_output_folder(&args.out)?;
    let mut staged = Staged::new();
    let mut exr_bytes = Vec::new();
    staged.write_with(&exr_path, |p| {
        tonemeter::output::partial::write(p, &sums)?;
        exr_bytes = std::fs::read(p).map_err(|e| tonemeter::Error::io(p, e))?;
        Ok(())
    })?;
    let manifest = Manifest {
        format: FORMAT.into(),
        tonemeter_version: env!("CARGO_PKG_VERSION").into(),
        scene: args.scene.display().to_string(),
        scene_hash,
        cwd: std::env::current_dir()?.display().to_string(),
        args: deciding_args(),
        spp: settings.spp,
        seed: settings.seed.to_string(),
        width: settings.width,
        height: settings.height,
        elements: sums.diffusors.len(),
        share: part.share,
        pixel_samples: {
            let r = part.share.range(settings.spp);
            [r.start, r.end]
        },
        exr: exr_path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned(),
        exr_bytes: exr_bytes.len() as u64,
        exr_hash: format!("{:016x}", fnv1a(&exr_bytes, FNV_OFFSET)),
        rays: sums.rays,
        render_s: sums.render_s,
    };
    staged.write_bytes(&json_path, &serde_json::to_vec_pretty(&manifest)?)?;
    let written = staged.commit()?;
    let r = part.share.range(settings.spp);
    println!(
        "rendered {} {}: camera samples {}..{} of {} per pixel, {} diffusors and sensor points, {} rays in {:.3} s",
        args.scene.display(),
        part.label,
        r.start,
        r.end,
        settings.spp,
        sums.diffusors.len(),
        sums.rays,
        sums.render_s
    );
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(0)
}

/// Arguments of `tonemeter merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The shards' sums files (`.exr`) or manifests (`.json`).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder: gets what a single render with every sample writes there.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// A part as `merge` reads it.
#[derive(Clone)]
struct Loaded {
    manifest: Manifest,
    manifest_path: PathBuf,
    exr_path: PathBuf,
}

fn load_part(p: &Path) -> anyhow::Result<Loaded> {
    let manifest_path = p.with_extension("json");
    let text = std::fs::read_to_string(&manifest_path).with_context(|| {
        format!(
            "{}: cannot read the shard's manifest {}",
            p.display(),
            manifest_path.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: truncated or malformed shard manifest: {e}",
            manifest_path.display()
        )
    })?;
    if manifest.format != FORMAT {
        bail!(
            "{}: not a tonemeter shard manifest (format '{}', expected '{FORMAT}')",
            manifest_path.display(),
            manifest.format
        );
    }
    let exr_path = manifest_path.with_file_name(&manifest.exr);
    Ok(Loaded {
        manifest,
        manifest_path,
        exr_path,
    })
}

fn fraction(a: u64, b: u64) -> String {
    format!("{a}/{b}")
}

/// Run `tonemeter merge`.
pub fn run(args: MergeArgs) -> anyhow::Result<u8> {
    let mut parts = Vec::new();
    for p in &args.parts {
        parts.push(load_part(p)?);
    }
    // Same scene, settings and version: one message each, naming two parts that differ.
    let first = &parts[0].clone();
    let name = |l: &Loaded| l.manifest_path.display().to_string();
    for p in &parts[1..] {
        let (a, b) = (&first.manifest, &p.manifest);
        if a.tonemeter_version != b.tonemeter_version {
            bail!(
                "the parts were made by different tonemeter versions: {} by {}, {} by {}",
                name(first),
                a.tonemeter_version,
                name(p),
                b.tonemeter_version
            );
        }
        if a.scene_hash != b.scene_hash || a.scene != b.scene {
            bail!("the parts are from different scenes: {} from {} (content {}), {} from {} (content {})", name(first), a.scene, a.scene_hash, name(p), b.scene, b.scene_hash);
        }
        if a.args != b.args {
            bail!(
                "the parts were rendered with different settings: {} with `{}`, {} with `{}`",
                name(first),
                a.args.join(" "),
                name(p),
                b.args.join(" ")
            );
        }
    }
    if first.manifest.tonemeter_version != env!("CARGO_PKG_VERSION") {
        bail!("the parts were made by tonemeter {}, this is {}: merge them with the version that rendered them", first.manifest.tonemeter_version, env!("CARGO_PKG_VERSION"));
    }
    // The same part given twice is one part (merging is idempotent); different parts must
    // tile [0, 1) exactly.
    parts.sort_by(|x, y| {
        let (a, b) = (x.manifest.share, y.manifest.share);
        Share::cmp_fractions(a.start, a.of, b.start, b.of)
            .then(Share::cmp_fractions(a.end, a.of, b.end, b.of))
    });
    parts.dedup_by(|x, y| {
        x.manifest.share == y.manifest.share && x.manifest.exr_hash == y.manifest.exr_hash
    });
    let (mut overlaps, mut gaps) = (Vec::new(), Vec::new());
    let (mut at, mut of) = (0u64, 1u64);
    let mut last: Option<&Loaded> = None;
    for p in &parts {
        let s = p.manifest.share;
        match Share::cmp_fractions(s.start, s.of, at, of) {
            std::cmp::Ordering::Less => overlaps.push(format!(
                "{} [{}, {}) overlaps {}",
                name(p),
                fraction(s.start, s.of),
                fraction(s.end, s.of),
                last.map(name).unwrap_or_default()
            )),
            std::cmp::Ordering::Greater => gaps.push(format!(
                "[{}, {})",
                fraction(at, of),
                fraction(s.start, s.of)
            )),
            std::cmp::Ordering::Equal => {}
        }
        if Share::cmp_fractions(s.end, s.of, at, of).is_gt() {
            (at, of) = (s.end, s.of);
            last = Some(p);
        }
    }
    if at != of {
        gaps.push(format!("[{}, 1)", fraction(at, of)));
    }
    if !overlaps.is_empty() {
        bail!(
            "the parts' sample ranges overlap (each sample must come from one part): {}",
            overlaps.join("; ")
        );
    }
    if !gaps.is_empty() {
        bail!(
            "the parts do not cover every sample: missing the shares {} of every element's samples",
            gaps.join(", ")
        );
    }
    for p in &parts {
        let size = std::fs::metadata(&p.exr_path)
            .with_context(|| {
                format!(
                    "{}: cannot read the shard's sums {}",
                    name(p),
                    p.exr_path.display()
                )
            })?
            .len();
        if size != p.manifest.exr_bytes {
            bail!(
                "{}: truncated: {size} of {} bytes (the file was not completely written or copied)",
                p.exr_path.display(),
                p.manifest.exr_bytes
            );
        }
    }

    // The render the parts belong to, as its shards were asked for it.
    let m = &first.manifest;
    let out = std::path::absolute(&args.out)?;
    let cwd = PathBuf::from(&m.cwd);
    std::env::set_current_dir(&cwd).with_context(|| format!("the shards were rendered in {}, which is not a folder here (relative paths in their command line are relative to it)", cwd.display()))?;
    let mut render_args = Replay::parse_render(&m.args)?;
    render_args.out = out;
    render_args.threads = args.threads;
    let now = scene_hash(&render_args)?;
    if now != m.scene_hash {
        bail!("{}: the scene's files changed since the shards were rendered (content {now}, the shards' {})", m.scene, m.scene_hash);
    }
    let mut total = PartialSums::zero(m.width, m.height, m.elements);
    for p in &parts {
        let bytes = std::fs::read(&p.exr_path)
            .with_context(|| format!("cannot read {}", p.exr_path.display()))?;
        let hash = format!("{:016x}", fnv1a(&bytes, FNV_OFFSET));
        if bytes.len() as u64 != p.manifest.exr_bytes || hash != p.manifest.exr_hash {
            bail!("{}: its contents do not match its manifest {} (truncated or changed since it was written)", p.exr_path.display(), name(p));
        }
        tonemeter::output::partial::add_from_bytes(&p.exr_path, &bytes, &mut total)?;
        total.rays += p.manifest.rays;
        total.render_s += p.manifest.render_s;
    }
    crate::render_cmd::run_with(render_args, Some(total))
}

/// The render's arguments parsed again, as `render` parsed them.
#[derive(clap::Parser)]
#[command(name = "tonemeter render")]
struct Replay {
    #[command(flatten)]
    render: RenderArgs,
}

impl Replay {
    fn parse_render(args: &[String]) -> anyhow::Result<RenderArgs> {
        use clap::Parser;
        let r = Replay::try_parse_from(
            std::iter::once("render".to_string()).chain(args.iter().cloned()),
        )
        .map_err(|e| anyhow::anyhow!("the shards' command line does not parse: {e}"))?;
        Ok(r.render)
    }
}
