//! Statistical regression renders (after Mitsuba 3's `src/render/tests/test_renders.py`).
//!
//! A config file (`scenes/regress.toml`) lists cases:
//!
//! ```toml
//! [[case]]
//! name = "room"               # file stem of the references: refs/room.exr, refs/room.json
//! scene = "builtin:room"      # a path relative to the toml, or a scene built in code
//! spp = 32                    # the small budget of every check
//! resolution = [64, 48]
//! seed = 1
//! reference_spp = 1024        # the budget of the reference render (`--update`)
//! operators = []              # tone mapping operators whose scalefactors are compared
//! # diffusor_spp = 2048       # optional: samples per diffusor at `spp` (scaled for the reference)
//! # max_depth = 16           # optional
//! ```
//!
//! A check renders the case at `spp` and compares it with the committed reference, rendered
//! at `reference_spp` with a different seed (so the two estimates are independent):
//!
//! * the image by [`compare::compare`] (per-pixel Šidák z-test + image-level mean test), with
//!   the reference's own `variance` channel;
//! * every diffusor reading by a two-sided z-test on E with both standard errors,
//!   z = (E_t − E_r) / sqrt(se_t² + se_r²), Šidák-corrected over the readings of the case;
//! * (once the tone mapping library exists) every operator's scalefactors by relative
//!   tolerance. The reference JSON already has the slot:
//!   `{"diffusors": [...], "tonemap": {"op-name": {"key": value}}, "render": {...}}`.
//!
//! The library never prints: [`check_case`] and [`update_case`] return reports that the
//! `tonemeter regress` command prints.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;

use crate::compare::{self, CompareOptions, CompareReport};
use crate::image::{exr, DiffusorReading, RadianceImage};
use crate::render::{self, NoProgress, RenderOutput, RenderSettings};
use crate::scene::{Camera, Diffusor, DiffusorSource, Material, Mesh, SceneDesc};
use crate::{Error, Result};

/// Samples per diffusor of a check when the case does not say.
pub const DEFAULT_DIFFUSOR_SPP: u32 = 2048;

/// Added to a case's seed for its reference render, so that the reference's first `spp`
/// samples are not the test's own samples (which would make the z-tests meaningless).
#[allow(clippy::unusual_byte_groupings)] // "5EED 0F": "seed of", grouped as words
pub const REFERENCE_SEED_OFFSET: u64 = 0x5EED_0F_0000_0000;

/// Default relative tolerance of tone mapping scalefactors (fraction).
pub const DEFAULT_TONEMAP_REL_TOL: f64 = 0.02;

/// Prefix of scenes built in code instead of loaded from a file.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// The `[[case]]` tables of a config file.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default, rename = "case")]
    cases: Vec<Case>,
}

/// One regression case.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name, also the file stem of the references (letters, digits, `_`, `-`).
    pub name: String,
    /// Scene file relative to the config, or `builtin:<name>` (see [`builtin_scene`]).
    pub scene: String,
    /// Samples per pixel of a check.
    pub spp: u32,
    /// Image resolution `[width, height]` in pixels.
    pub resolution: [u32; 2],
    /// Seed of a check (the reference uses `seed + REFERENCE_SEED_OFFSET`).
    pub seed: u64,
    /// Samples per pixel of the reference.
    pub reference_spp: u32,
    /// Tone mapping operators whose scalefactors are compared.
    #[serde(default)]
    pub operators: Vec<String>,
    /// Samples per diffusor of a check (default [`DEFAULT_DIFFUSOR_SPP`]); the reference
    /// takes `diffusor_spp · reference_spp / spp`.
    #[serde(default)]
    pub diffusor_spp: Option<u32>,
    /// Maximum path length (default: the renderer's).
    #[serde(default)]
    pub max_depth: Option<u32>,
}

/// A parsed config: its cases and where the scenes and references are.
#[derive(Debug, Clone)]
pub struct Config {
    /// The config file.
    pub path: PathBuf,
    /// The folder scene paths are relative to.
    pub dir: PathBuf,
    /// The cases, in file order.
    pub cases: Vec<Case>,
}

impl Config {
    /// Read and check a config file (unknown keys, duplicate or unsafe names, budgets).
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Config::parse(path, &text)
    }

    /// Parse config text; `path` names the file in messages and anchors relative paths.
    pub fn parse(path: &Path, text: &str) -> Result<Config> {
        let file: ConfigFile =
            toml::from_str(text).map_err(|e| Error::scene(path, e.to_string()))?;
        let mut seen = std::collections::BTreeSet::new();
        for c in &file.cases {
            let bad = |msg: String| Error::scene_at(path, format!("case '{}'", c.name), msg);
            if c.name.is_empty()
                || !c
                    .name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
            {
                return Err(bad(
                    "name must be non-empty and use only letters, digits, '_' and '-'".into(),
                ));
            }
            if !seen.insert(c.name.clone()) {
                return Err(bad("duplicate case name".into()));
            }
            if c.spp == 0 || c.resolution[0] == 0 || c.resolution[1] == 0 {
                return Err(bad("spp and resolution must be at least 1".into()));
            }
            if c.reference_spp < c.spp {
                return Err(bad(format!(
                    "reference_spp ({}) must be at least spp ({})",
                    c.reference_spp, c.spp
                )));
            }
            if c.diffusor_spp == Some(0) {
                return Err(bad("diffusor_spp must be at least 1".into()));
            }
        }
        Ok(Config {
            path: path.to_path_buf(),
            dir: path
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_else(|| PathBuf::from(".")),
            cases: file.cases,
        })
    }

    /// The folder of the references: `<config dir>/refs`.
    pub fn refs_dir(&self) -> PathBuf {
        self.dir.join("refs")
    }

    /// Load (or build) the scene of a case.
    pub fn scene(&self, case: &Case) -> Result<SceneDesc> {
        match case.scene.strip_prefix(BUILTIN_PREFIX) {
            Some(name) => builtin_scene(name).ok_or_else(|| {
                Error::scene_at(
                    &self.path,
                    format!("case '{}'", case.name),
                    format!("unknown built-in scene '{name}' (built-in scenes: room)"),
                )
            }),
            None => crate::scene::load(&self.dir.join(&case.scene)),
        }
    }
}

/// Which of the two renders of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The small-budget check.
    Test,
    /// The reference (`reference_spp`, offset seed).
    Reference,
}

/// The render settings of a case.
pub fn settings(case: &Case, role: Role, threads: usize) -> RenderSettings {
    let d_spp = case.diffusor_spp.unwrap_or(DEFAULT_DIFFUSOR_SPP);
    let defaults = RenderSettings::default();
    let (spp, seed, diffusor_spp) = match role {
        Role::Test => (case.spp, case.seed, d_spp),
        Role::Reference => (
            case.reference_spp,
            case.seed.wrapping_add(REFERENCE_SEED_OFFSET),
            (d_spp as u64 * case.reference_spp as u64 / case.spp as u64).min(u32::MAX as u64)
                as u32,
        ),
    };
    RenderSettings {
        spp,
        seed,
        threads,
        width: case.resolution[0],
        height: case.resolution[1],
        max_depth: case.max_depth.unwrap_or(defaults.max_depth),
        diffusor_spp,
        ..defaults
    }
}

/// The render settings recorded in a reference JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderRecord {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// `[width, height]` in pixels.
    pub resolution: [u32; 2],
    /// Samples per diffusor.
    pub diffusor_spp: u32,
}

/// Everything a render of a case is compared on besides its image: the JSON next to the
/// reference EXR (and the `<name>.json` failure artefact's `test` part).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaseData {
    /// Diffusor readings (lux), in render order.
    pub diffusors: Vec<DiffusorReading>,
    /// Per operator, its scalefactor-like values by key (e.g. `{"ward94": {"m": 0.013}}`).
    #[serde(default)]
    pub tonemap: BTreeMap<String, BTreeMap<String, f64>>,
    /// How it was rendered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub render: Option<RenderRecord>,
}

/// A render of a case: the image (with its variance channel) and the data.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The image, cd/m², with `variance`.
    pub image: RadianceImage,
    /// Diffusors and tone mapping values.
    pub data: CaseData,
}

impl Rendered {
    /// The path of `<dir>/<name>.exr` and `.json`.
    pub fn paths(dir: &Path, name: &str, infix: &str) -> (PathBuf, PathBuf) {
        (
            dir.join(format!("{name}{infix}.exr")),
            dir.join(format!("{name}{infix}.json")),
        )
    }

    /// Read a reference pair `<dir>/<name>.exr` + `.json`. A missing file is an
    /// [`Error::Config`] that tells the user to run `tonemeter regress --update`.
    pub fn read(dir: &Path, name: &str) -> Result<Rendered> {
        let (exr_path, json_path) = Rendered::paths(dir, name, "");
        for p in [&exr_path, &json_path] {
            if !p.is_file() {
                return Err(Error::Config(format!(
                    "{}: no reference for case '{name}'; run `tonemeter regress --update` to render it",
                    p.display()
                )));
            }
        }
        let image = exr::read(&exr_path)?;
        let bytes = std::fs::read(&json_path).map_err(|e| Error::io(&json_path, e))?;
        let data: CaseData = serde_json::from_slice(&bytes)
            .map_err(|e| Error::scene(&json_path, format!("bad reference JSON: {e}")))?;
        Ok(Rendered { image, data })
    }

    /// Write `<dir>/<name><infix>.exr` and `.json`, each atomically.
    pub fn write(&self, dir: &Path, name: &str, infix: &str) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let (exr_path, json_path) = Rendered::paths(dir, name, infix);
        exr::write(&exr_path, &self.image)?;
        crate::io::write_atomic(&json_path, &to_json(&self.data)?)
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut bytes = serde_json::to_vec_pretty(v)
        .map_err(|e| Error::Config(format!("cannot encode JSON: {e}")))?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// Tone mapping values (scalefactors, curve parameters: every derived value of each of the
/// case's operators, with the operator defaults of docs/operators.md and the default display).
/// Statistics are computed once for all operators.
pub fn tonemap_values(
    case: &Case,
    image: &RadianceImage,
    _diffusors: &[DiffusorReading],
) -> Result<BTreeMap<String, BTreeMap<String, f64>>> {
    let mut out = BTreeMap::new();
    if case.operators.is_empty() {
        return Ok(out);
    }
    let stats = crate::tonemap::ImageStats::from_image(image)?;
    let display = crate::tonemap::Display::default();
    let params = crate::tonemap::Params::default();
    for name in &case.operators {
        let prepared = crate::tonemap::by_name(name, &params)?
            .prepare(&stats, &display)
            .map_err(|e| Error::Config(format!("case '{}': operator '{name}': {e}", case.name)))?;
        let values = prepared
            .derived
            .iter()
            .map(|d| (d.name.clone(), d.value))
            .collect();
        out.insert(name.clone(), values);
    }
    Ok(out)
}

/// Render a case in the given role.
pub fn render_case(
    desc: &SceneDesc,
    case: &Case,
    role: Role,
    threads: usize,
) -> Result<(Rendered, RenderOutput)> {
    let s = settings(case, role, threads);
    let out = render::render(desc, &[], &s, &NoProgress)?;
    let tonemap = tonemap_values(case, &out.image, &out.diffusors)?;
    let rendered = Rendered {
        image: out.image.clone(),
        data: CaseData {
            diffusors: out.diffusors.clone(),
            tonemap,
            render: Some(RenderRecord {
                spp: s.spp,
                seed: s.seed,
                resolution: case.resolution,
                diffusor_spp: s.diffusor_spp,
            }),
        },
    };
    Ok((rendered, out))
}

/// One diffusor's test against its reference reading.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiffusorCheck {
    /// Name.
    pub name: String,
    /// Test E, lux.
    pub test_lux: f64,
    /// Standard error of the test E, lux (the reading's own).
    pub test_std_error_lux: f64,
    /// Standard error of the test E used in z, lux: the larger of the reading's own and the
    /// reference's scaled to the test's sample count (see [`compare_diffusors`]).
    pub test_std_error_used_lux: f64,
    /// Reference E, lux.
    pub ref_lux: f64,
    /// Standard error of the reference E, lux.
    pub ref_std_error_lux: f64,
    /// (E_t − E_r) / sqrt(se_t² + se_r²) with se_t the one used; ±inf for a zero-error
    /// mismatch, NaN for NaN input.
    pub z: f64,
    /// |z| above the threshold (or NaN).
    pub failed: bool,
}

/// The diffusor part of a comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiffusorReport {
    /// Per reading present in both, in reference order.
    pub checks: Vec<DiffusorCheck>,
    /// Readings in the reference only.
    pub missing: Vec<String>,
    /// Readings in the test only.
    pub extra: Vec<String>,
    /// Šidák-corrected level per reading.
    pub reading_alpha: f64,
    /// |z| above which a reading fails.
    pub z_threshold: f64,
    /// The largest |z| (None without readings).
    pub worst_abs_z: Option<f64>,
    /// No reading failed, none missing or extra.
    pub passed: bool,
}

/// z-test every diffusor reading of `test` against `reference` (matched by name), with a
/// Šidák correction at level `alpha` over the readings.
///
/// The test's standard error is the larger of its own and the reference's scaled by
/// √(reference samples / test samples). A reading whose samples are heavy-tailed (light
/// reaching the probe only by rare paths, such as the default scene's floor_centre seeing
/// the ceiling light in the glossy metal sphere) underestimates its own error at the test's
/// budget: there the reference's error, from 32× the samples of the same estimator, scaled
/// to 8192 samples was 6.7 lux where the reading's own said 3.0, and one seed stream gave a
/// false alarm at z = −3.75 while 262,144 samples agreed with the reference.
pub fn compare_diffusors(
    test: &[DiffusorReading],
    reference: &[DiffusorReading],
    alpha: f64,
) -> DiffusorReport {
    let find = |set: &[DiffusorReading], name: &str| set.iter().position(|r| r.name == name);
    let missing: Vec<String> = reference
        .iter()
        .filter(|r| find(test, &r.name).is_none())
        .map(|r| r.name.clone())
        .collect();
    let extra: Vec<String> = test
        .iter()
        .filter(|r| find(reference, &r.name).is_none())
        .map(|r| r.name.clone())
        .collect();
    let n = reference.len().max(1);
    let reading_alpha = compare::sidak_alpha(alpha, n);
    let z_threshold = compare::two_sided_z_threshold(reading_alpha);
    let checks: Vec<DiffusorCheck> = reference
        .iter()
        .filter_map(|r| find(test, &r.name).map(|i| (&test[i], r)))
        .map(|(t, r)| {
            let d = t.illuminance_lux - r.illuminance_lux;
            let scaled_ref = if t.samples > 0 && r.samples > 0 {
                r.std_error_lux * (r.samples as f64 / t.samples as f64).sqrt()
            } else {
                0.0
            };
            let se_test = t.std_error_lux.max(scaled_ref);
            let se = se_test.hypot(r.std_error_lux);
            let z = if se > 0.0 {
                d / se
            } else if d.abs() <= 1e-9 * t.illuminance_lux.abs().max(r.illuminance_lux.abs()) {
                0.0
            } else {
                d.signum() * f64::INFINITY
            };
            DiffusorCheck {
                name: r.name.clone(),
                test_lux: t.illuminance_lux,
                test_std_error_lux: t.std_error_lux,
                test_std_error_used_lux: se_test,
                ref_lux: r.illuminance_lux,
                ref_std_error_lux: r.std_error_lux,
                z,
                failed: !(z.abs() <= z_threshold),
            }
        })
        .collect();
    let worst_abs_z = checks
        .iter()
        .map(|c| {
            if c.z.is_nan() {
                f64::INFINITY
            } else {
                c.z.abs()
            }
        })
        .reduce(f64::max);
    let passed = missing.is_empty() && extra.is_empty() && checks.iter().all(|c| !c.failed);
    DiffusorReport {
        checks,
        missing,
        extra,
        reading_alpha,
        z_threshold,
        worst_abs_z,
        passed,
    }
}

/// One tone mapping value against its reference.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TonemapCheck {
    /// Operator name.
    pub operator: String,
    /// Key inside the operator (e.g. `scalefactor`).
    pub key: String,
    /// Test value.
    pub test: Option<f64>,
    /// Reference value.
    pub reference: Option<f64>,
    /// |t − r| / |r| (fraction; inf if one side is missing).
    pub rel_diff: f64,
    /// Above the tolerance or missing on one side.
    pub failed: bool,
}

/// The tone mapping part of a comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TonemapReport {
    /// Every key of either side.
    pub checks: Vec<TonemapCheck>,
    /// Relative tolerance (fraction).
    pub rel_tol: f64,
    /// No check failed.
    pub passed: bool,
}

/// Compare tone mapping values by relative tolerance (every key of either side).
pub fn compare_tonemap(
    test: &BTreeMap<String, BTreeMap<String, f64>>,
    reference: &BTreeMap<String, BTreeMap<String, f64>>,
    rel_tol: f64,
) -> TonemapReport {
    let mut keys = std::collections::BTreeSet::new();
    for side in [test, reference] {
        for (op, kv) in side {
            for k in kv.keys() {
                keys.insert((op.clone(), k.clone()));
            }
        }
    }
    let get = |side: &BTreeMap<String, BTreeMap<String, f64>>, op: &str, k: &str| {
        side.get(op).and_then(|kv| kv.get(k)).copied()
    };
    let checks: Vec<TonemapCheck> = keys
        .into_iter()
        .map(|(op, key)| {
            let (t, r) = (get(test, &op, &key), get(reference, &op, &key));
            let rel_diff = match (t, r) {
                (Some(t), Some(r)) if t == r => 0.0,
                (Some(t), Some(r)) => (t - r).abs() / r.abs(),
                _ => f64::INFINITY,
            };
            TonemapCheck {
                operator: op,
                key,
                test: t,
                reference: r,
                rel_diff,
                failed: !(rel_diff <= rel_tol),
            }
        })
        .collect();
    let passed = checks.iter().all(|c| !c.failed);
    TonemapReport {
        checks,
        rel_tol,
        passed,
    }
}

/// A full comparison of one render with another (image, diffusors, tone mapping).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Comparison {
    /// The image z-tests and metrics.
    pub image: CompareReport,
    /// The diffusor z-tests.
    pub diffusors: DiffusorReport,
    /// The tone mapping values.
    pub tonemap: TonemapReport,
    /// All three passed.
    pub passed: bool,
}

/// Options of [`check_case`] / [`update_case`].
#[derive(Debug, Clone)]
pub struct RegressOptions {
    /// Where failure artefacts go.
    pub out_dir: PathBuf,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Image and diffusor test levels.
    pub compare: CompareOptions,
    /// Relative tolerance of tone mapping values (fraction).
    pub tonemap_rel_tol: f64,
}

impl Default for RegressOptions {
    fn default() -> Self {
        RegressOptions {
            out_dir: PathBuf::from("target/regress-out"),
            threads: 0,
            compare: CompareOptions::default(),
            tonemap_rel_tol: DEFAULT_TONEMAP_REL_TOL,
        }
    }
}

/// Compare `test` with `reference`.
pub fn compare_rendered(
    test: &Rendered,
    reference: &Rendered,
    opts: &RegressOptions,
) -> Result<Comparison> {
    let image = compare::compare(&test.image, &reference.image, None, &opts.compare)?;
    let diffusors = compare_diffusors(
        &test.data.diffusors,
        &reference.data.diffusors,
        opts.compare.alpha,
    );
    let tonemap = compare_tonemap(
        &test.data.tonemap,
        &reference.data.tonemap,
        opts.tonemap_rel_tol,
    );
    let passed = image.passed && diffusors.passed && tonemap.passed;
    Ok(Comparison {
        image,
        diffusors,
        tonemap,
        passed,
    })
}

/// The outcome of checking one case.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CaseReport {
    /// Case name.
    pub name: String,
    /// The comparison with the reference.
    pub comparison: Comparison,
    /// Wall time of load + render + compare, s.
    pub seconds: f64,
    /// The folder with `<name>.test.exr`, `.ref.exr`, `.diff.png`, `.json` (failures only).
    pub artefacts: Option<PathBuf>,
    /// Renderer and loader warnings.
    pub warnings: Vec<String>,
}

impl CaseReport {
    /// Whether the case passed.
    pub fn passed(&self) -> bool {
        self.comparison.passed
    }
}

#[derive(serde::Serialize)]
struct FailureJson<'a> {
    case: &'a Case,
    comparison: &'a Comparison,
    test: &'a CaseData,
    reference: &'a CaseData,
}

/// Check one case against its reference in `config.refs_dir()`; on failure write the
/// artefacts to `opts.out_dir`.
pub fn check_case(config: &Config, case: &Case, opts: &RegressOptions) -> Result<CaseReport> {
    let t0 = Instant::now();
    let reference = Rendered::read(&config.refs_dir(), &case.name)?;
    let desc = config.scene(case)?;
    let (test, out) = render_case(&desc, case, Role::Test, opts.threads)?;
    let comparison = compare_rendered(&test, &reference, opts)?;
    let artefacts = if comparison.passed {
        None
    } else {
        write_artefacts(case, &test, &reference, &comparison, &opts.out_dir)?;
        Some(opts.out_dir.clone())
    };
    let mut warnings = desc.warnings.clone();
    warnings.extend(out.warnings);
    Ok(CaseReport {
        name: case.name.clone(),
        comparison,
        seconds: t0.elapsed().as_secs_f64(),
        artefacts,
        warnings,
    })
}

/// Write `<out>/<name>.test.exr`, `<name>.ref.exr`, `<name>.diff.png` and `<name>.json`.
pub fn write_artefacts(
    case: &Case,
    test: &Rendered,
    reference: &Rendered,
    comparison: &Comparison,
    out_dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let name = &case.name;
    exr::write(&out_dir.join(format!("{name}.test.exr")), &test.image)?;
    exr::write(&out_dir.join(format!("{name}.ref.exr")), &reference.image)?;
    compare::write_diff_png(&out_dir.join(format!("{name}.diff.png")), &comparison.image)?;
    let json = to_json(&FailureJson {
        case,
        comparison,
        test: &test.data,
        reference: &reference.data,
    })?;
    crate::io::write_atomic(&out_dir.join(format!("{name}.json")), &json)
}

/// The outcome of re-rendering one reference.
#[derive(Debug, Clone)]
pub struct UpdateReport {
    /// Case name.
    pub name: String,
    /// The new reference compared with the old one, if there was one (`Err` if the old one
    /// could not be compared, e.g. a different resolution).
    pub previous: Option<std::result::Result<Comparison, String>>,
    /// The files written.
    pub files: [PathBuf; 2],
    /// Wall time, s.
    pub seconds: f64,
    /// Renderer and loader warnings.
    pub warnings: Vec<String>,
}

/// Render the reference of a case at `reference_spp` and write it to `config.refs_dir()`,
/// after comparing it with the old reference if there is one.
pub fn update_case(config: &Config, case: &Case, opts: &RegressOptions) -> Result<UpdateReport> {
    let t0 = Instant::now();
    let dir = config.refs_dir();
    let desc = config.scene(case)?;
    let (new, out) = render_case(&desc, case, Role::Reference, opts.threads)?;
    let (exr_path, json_path) = Rendered::paths(&dir, &case.name, "");
    let previous = if exr_path.is_file() || json_path.is_file() {
        Some(
            Rendered::read(&dir, &case.name)
                .and_then(|old| compare_rendered(&new, &old, opts))
                .map_err(|e| e.to_string()),
        )
    } else {
        None
    };
    new.write(&dir, &case.name, "")?;
    let mut warnings = desc.warnings.clone();
    warnings.extend(out.warnings);
    Ok(UpdateReport {
        name: case.name.clone(),
        previous,
        files: [exr_path, json_path],
        seconds: t0.elapsed().as_secs_f64(),
        warnings,
    })
}

/// The scenes built in code that a case can name as `builtin:<name>`:
/// `room`, a closed 2 m room with a ceiling area light and two boxes (see [`room`]).
pub fn builtin_scene(name: &str) -> Option<SceneDesc> {
    match name {
        "room" => Some(room()),
        _ => None,
    }
}

/// Luminance of the room's ceiling light, cd/m².
pub const ROOM_LIGHT_CD_M2: f32 = 2000.0;

fn lambert(name: &str, albedo: [f32; 3], emission: f32) -> Material {
    Material {
        name: name.into(),
        base_color: albedo,
        specular: crate::scene::Specular::NONE,
        emission_cd_m2: [emission; 3],
        ..Material::default()
    }
}

fn quad(name: &str, c: [Vec3; 4], material: usize) -> Mesh {
    Mesh {
        name: name.into(),
        positions: c.to_vec(),
        normals: None,
        uvs: None,
        colors: None,
        tangents: None,
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material,
    }
}

/// The faces of the axis-aligned box from `lo` to `hi`, in the order −y, +y, −z, +z, −x, +x.
/// Reflection is two-sided, so only emitters care about the winding (see the light below).
fn box_faces(lo: Vec3, hi: Vec3) -> [[Vec3; 4]; 6] {
    let p = |corner: [bool; 3]| Vec3::select(glam::BVec3::from(corner), hi, lo);
    let face = |axis: usize, side: bool| {
        // The other two axes, walked around the face.
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        [(false, false), (true, false), (true, true), (false, true)].map(|(a, b)| {
            let mut c = [false; 3];
            c[axis] = side;
            c[u] = a;
            c[v] = b;
            p(c)
        })
    };
    [
        face(1, false),
        face(1, true),
        face(2, false),
        face(2, true),
        face(0, false),
        face(0, true),
    ]
}

/// An axis-aligned box standing on the floor: all faces but the bottom, as one mesh.
fn standing_box(name: &str, lo: Vec3, hi: Vec3, material: usize) -> Mesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for f in &box_faces(lo, hi)[1..] {
        let b = positions.len() as u32;
        positions.extend(f);
        indices.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    }
    Mesh {
        name: name.into(),
        positions,
        normals: None,
        uvs: None,
        colors: None,
        tangents: None,
        indices,
        material,
    }
}

/// A closed room [-1, 1]³ m: white floor, ceiling, back and front wall (the front one is
/// behind the camera), red left and green right wall, a 0.6 m square ceiling light of
/// [`ROOM_LIGHT_CD_M2`] facing down (mesh `light`, material 3), a tall grey box (mesh
/// `tall_box`, material 4) and a short blue box (mesh `short_box`, material 5).
/// Two diffusors: `floor` (on the floor in front of the boxes, facing up) and `back_wall`.
pub fn room() -> SceneDesc {
    let v = Vec3::new;
    let materials = vec![
        lambert("white", [0.75; 3], 0.0),
        lambert("red", [0.7, 0.12, 0.1], 0.0),
        lambert("green", [0.12, 0.6, 0.15], 0.0),
        lambert("light", [0.0; 3], ROOM_LIGHT_CD_M2),
        lambert("grey", [0.5; 3], 0.0),
        lambert("blue", [0.15, 0.25, 0.7], 0.0),
    ];
    let walls = ["floor", "ceiling", "back", "front", "left", "right"];
    let wall_material = [0, 0, 0, 0, 1, 2];
    let mut meshes: Vec<Mesh> = box_faces(Vec3::splat(-1.0), Vec3::splat(1.0))
        .into_iter()
        .zip(walls.iter().zip(wall_material))
        .map(|(corners, (name, m))| quad(name, corners, m))
        .collect();
    let (l, y) = (0.3, 0.999);
    // Counter-clockwise seen from below: the light faces −y.
    meshes.push(quad(
        "light",
        [v(-l, y, -l), v(l, y, -l), v(l, y, l), v(-l, y, l)],
        3,
    ));
    meshes.push(standing_box(
        "tall_box",
        v(-0.65, -1.0, -0.7),
        v(-0.15, 0.2, -0.2),
        4,
    ));
    meshes.push(standing_box(
        "short_box",
        v(0.15, -1.0, -0.35),
        v(0.65, -0.45, 0.15),
        5,
    ));
    let eye = v(0.0, 0.0, 0.97);
    let camera = Camera {
        name: "room".into(),
        world_from_camera: render::camera::world_from_look_at(eye, v(0.0, -0.05, -1.0), Vec3::Y),
        yfov_rad: 62f32.to_radians(),
        aspect_ratio: None,
    };
    let diffusor = |name: &str, p: Vec3, n: Vec3| Diffusor {
        name: name.into(),
        position: p,
        normal: n,
        source: DiffusorSource::Sidecar,
    };
    SceneDesc {
        source: PathBuf::from("builtin:room"),
        meshes,
        materials,
        cameras: vec![camera],
        diffusors: vec![
            diffusor("floor", v(0.0, -0.999, 0.5), Vec3::Y),
            diffusor("back_wall", v(0.3, 0.0, -0.999), Vec3::Z),
        ],
        ..SceneDesc::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(name: &str, e: f64, se: f64) -> DiffusorReading {
        DiffusorReading {
            name: name.into(),
            position: [0.0; 3],
            normal: [0.0, 1.0, 0.0],
            illuminance_lux: e,
            std_error_lux: se,
            irradiance_rgb: [e; 3],
            samples: 100,
            source: "cli".into(),
            warning: None,
        }
    }

    #[test]
    fn diffusor_z_uses_both_errors_and_sidak() {
        let r = compare_diffusors(
            &[reading("a", 103.0, 1.0), reading("b", 50.0, 0.0)],
            &[reading("a", 100.0, 1.0), reading("b", 50.0, 0.0)],
            0.01,
        );
        assert!((r.checks[0].z - 3.0 / 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(r.checks[1].z, 0.0);
        assert!((r.reading_alpha - compare::sidak_alpha(0.01, 2)).abs() < 1e-15);
        assert!(r.passed, "z = 2.12 is below the Šidák threshold 2.81");
        let r = compare_diffusors(
            &[reading("a", 105.0, 1.0)],
            &[reading("a", 100.0, 1.0)],
            0.01,
        );
        assert!(!r.passed && r.checks[0].failed, "z = 3.54 fails");
        let r = compare_diffusors(&[reading("x", 1.0, 1.0)], &[reading("a", 1.0, 1.0)], 0.01);
        assert!(!r.passed);
        assert_eq!((r.missing.len(), r.extra.len()), (1, 1));
    }

    #[test]
    fn test_error_is_at_least_the_scaled_reference_error() {
        // The reference took 16× the samples: its error 1.0 predicts 4.0 at the test's
        // budget, larger than the test's own 1.5 (a heavy tail the test did not sample).
        let mut reference = reading("a", 100.0, 1.0);
        reference.samples = 1600;
        let r = compare_diffusors(&[reading("a", 110.0, 1.5)], &[reference.clone()], 0.01);
        assert_eq!(r.checks[0].test_std_error_used_lux, 4.0);
        assert!((r.checks[0].z - 10.0 / 17f64.sqrt()).abs() < 1e-12);
        assert!(
            r.passed,
            "z = 2.43 passes; with the test's own error it was 5.55"
        );
        // A test whose own error is larger keeps it.
        let r = compare_diffusors(&[reading("a", 110.0, 9.0)], &[reference], 0.01);
        assert_eq!(r.checks[0].test_std_error_used_lux, 9.0);
    }

    #[test]
    fn tonemap_values_by_relative_tolerance() {
        let m = |v: f64| {
            BTreeMap::from([("ward94".to_string(), BTreeMap::from([("m".to_string(), v)]))])
        };
        assert!(compare_tonemap(&m(1.01), &m(1.0), 0.02).passed);
        assert!(!compare_tonemap(&m(1.03), &m(1.0), 0.02).passed);
        assert!(!compare_tonemap(&BTreeMap::new(), &m(1.0), 0.02).passed);
    }

    #[test]
    fn config_rejects_unknown_keys_and_bad_names() {
        let p = Path::new("scenes/regress.toml");
        let ok = "[[case]]\nname='a'\nscene='builtin:room'\nspp=4\nresolution=[8,6]\nseed=1\nreference_spp=16\n";
        let c = Config::parse(p, ok).unwrap();
        assert_eq!(c.cases[0].operators, Vec::<String>::new());
        assert_eq!(c.refs_dir(), Path::new("scenes/refs"));
        assert!(Config::parse(p, &format!("{ok}colour=1\n")).is_err());
        assert!(Config::parse(p, &ok.replace("'a'", "'../a'")).is_err());
        assert!(Config::parse(p, &ok.replace("reference_spp=16", "reference_spp=2")).is_err());
        assert!(
            Config::parse(p, &format!("{ok}{ok}")).is_err(),
            "duplicate name"
        );
    }
}
