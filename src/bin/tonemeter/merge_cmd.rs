//! `tonemeter merge PART... --out DIR`: checks that shards (`shard_cmd`) belong together and
//! cover every sample exactly once, adds their sums one file at a time, and writes what a
//! single render to DIR writes.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

use crate::render_cmd::RenderArgs;
use crate::shard_cmd::{fnv1a, scene_hash, Manifest, FNV_OFFSET, FORMAT};
use tonemeter::render::shard::{PartialSums, Share};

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
    // Absolute: `merge` reads the sums after changing into the render's folder.
    let exr_path = std::path::absolute(manifest_path.with_file_name(&manifest.exr))?;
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
    let now = scene_hash(&crate::render_cmd::shard_request(&render_args))?;
    if now != m.scene_hash {
        bail!("{}: the scene's files changed since the shards were rendered (content {now}, the shards' {})", m.scene, m.scene_hash);
    }
    let mut total = PartialSums::zero(m.width, m.height, m.elements);
    // One buffer for every part's bytes: a fresh one per part would be mapped and faulted
    // in again each time.
    let mut bytes = Vec::new();
    for p in &parts {
        bytes.clear();
        bytes.reserve(p.manifest.exr_bytes as usize);
        std::fs::File::open(&p.exr_path)
            .and_then(|mut f| std::io::Read::read_to_end(&mut f, &mut bytes))
            .with_context(|| format!("cannot read {}", p.exr_path.display()))?;
        let hash = format!("{:016x}", fnv1a(&bytes, FNV_OFFSET));
        if bytes.len() as u64 != p.manifest.exr_bytes || hash != p.manifest.exr_hash {
            bail!("{}: its contents do not match its manifest {} (truncated or changed since it was written)", p.exr_path.display(), name(p));
        }
        tonemeter::output::partial::add_from_bytes(&p.exr_path, &bytes, &mut total)?;
        total.rays += p.manifest.rays;
        total.render_s += p.manifest.render_s;
    }
    drop(bytes);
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
