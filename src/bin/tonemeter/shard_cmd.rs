//! Shards: `tonemeter render --shard I/N` (or `--samples A..B`) renders a share of every
//! element's samples into `<stem>.shard-I-of-N.exr` (the exact sums, see
//! `tonemeter::output::partial`) and its manifest `<stem>.shard-I-of-N.json`
//! (`merge_cmd` puts them together).

use anyhow::Context;
use std::path::{Path, PathBuf};

use tonemeter::output::staged::Staged;
use tonemeter::render::shard::Share;
use tonemeter::render::{self, RenderSettings};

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

/// The index and count of `--shard` (from the environment for `auto`).
pub fn resolve(shard: ShardArg) -> anyhow::Result<(u64, u64)> {
    match shard {
        ShardArg::Fixed(i, n) => Ok((i, n)),
        ShardArg::Auto(count) => shard_from_env(count),
    }
}

/// What a shard needs of `render`'s command line.
pub struct ShardRequest<'a> {
    /// The scene file, as given.
    pub scene: &'a Path,
    /// The output folder.
    pub out: &'a Path,
    /// `--sensors` files.
    pub sensors: &'a [PathBuf],
    /// `--diffusor` probes.
    pub diffusor: &'a [tonemeter::scene::Diffusor],
    /// `--shard`, `--samples`.
    pub shard: Option<ShardArg>,
    pub samples: Option<(u32, u32)>,
    /// Whether `--diffusor-rel-error` or `--guiding on` was given.
    pub diffusor_rel_error: bool,
    pub guiding: bool,
}

/// The options a shard cannot honour, as usage errors (checked before any file is read).
pub fn check_usage(args: &ShardRequest) -> anyhow::Result<()> {
    if args.shard.is_none() && args.samples.is_none() {
        return Ok(());
    }
    if args.guiding {
        return Err(crate::usage("--guiding on cannot be sharded yet: each shard would train its own guide from its own samples, so the merge would not be the single render"));
    }
    if args.diffusor_rel_error {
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
pub fn requested(args: &ShardRequest, settings: &RenderSettings) -> anyhow::Result<Option<Part>> {
    let (i, n) = match (args.shard, args.samples) {
        (Some(shard), _) => resolve(shard)?,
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
pub(crate) fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}
pub(crate) const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The hash of what the scene is read from: the scene file, every file beside it with the
/// same stem (its sidecar, an OBJ's .mtl, a glTF's .bin) and the `--sensors` files.
pub(crate) fn scene_hash(args: &ShardRequest) -> anyhow::Result<String> {
    let mut files = vec![args.scene.to_path_buf()];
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
    args: &ShardRequest,
    desc: &tonemeter::scene::SceneDesc,
    settings: &RenderSettings,
    part: Part,
) -> anyhow::Result<u8> {
    let stem = crate::stem(args.scene);
    let exr_path = args.out.join(format!("{stem}.{}.exr", part.label));
    let json_path = exr_path.with_extension("json");
    tonemeter::output::staged::check_targets([&exr_path, &json_path])?;
    let scene_hash = scene_hash(args)?;
    let sums = render::render_share(
        desc,
        args.diffusor,
        settings,
        part.share,
        &render::NoProgress,
    )?;
    crate::create_output_folder(args.out)?;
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
