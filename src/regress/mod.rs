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
//! * the image by [`compare::compare`] (per-pixel Šidák z-test + image-level mean test, on
//!   luminance and on each of R, G, B), with the reference's own `variance` and
//!   `variance.R/G/B` channels (a reference without the latter fails: `--update` it);
//! * every diffusor reading by a two-sided z-test on E with both standard errors,
//!   z = (E_t − E_r) / sqrt(se_t² + se_r²), Šidák-corrected over the readings of the case;
//! * every operator's derived values (scalefactors, curve parameters) by relative
//!   tolerance. The reference JSON holds them:
//!   `{"diffusors": [...], "tonemap": {"op-name": {"key": value}}, "render": {...}}`.
//!
//! The library never prints: [`check_case`] and [`update_case`] return reports that the
//! `tonemeter regress` command prints.
//!
//! One submodule per job: `config` (the file and its cases), `builtin` (the scenes built in
//! code that a case can name), `rendered` (a render of a case as data and as reference
//! files), `run` (rendering a case in either role), `comparison` (the statistical comparison
//! of two renders), `check` (a case against its reference, with failure artefacts) and
//! `update` (re-rendering a reference).

mod builtin;
mod check;
mod comparison;
mod config;
mod rendered;
mod run;
pub mod shard;
mod update;

pub use builtin::builtin_scene;
pub use check::{check_case, write_artefacts, CaseReport};
pub use comparison::{
    compare_diffusors, compare_rendered, compare_tonemap, Comparison, DiffusorCheck,
    DiffusorReport, TonemapCheck, TonemapReport,
};
pub use config::{Case, Config, BUILTIN_PREFIX};
pub use rendered::{CaseData, RenderRecord, Rendered};
pub use run::{render_case, settings, tonemap_values, Role};
pub use update::{update_case, UpdateReport};

use std::path::PathBuf;

use crate::compare::CompareOptions;

/// Samples per diffusor of a check when the case does not say.
pub const DEFAULT_DIFFUSOR_SPP: u32 = 2048;

/// Added to a case's seed for its reference render, so that the reference's first `spp`
/// samples are not the test's own samples (which would make the z-tests meaningless).
#[allow(clippy::unusual_byte_groupings)] // "5EED 0F": "seed of", grouped as words
pub const REFERENCE_SEED_OFFSET: u64 = 0x5EED_0F_0000_0000;

/// Default relative tolerance of tone mapping scalefactors (fraction).
pub const DEFAULT_TONEMAP_REL_TOL: f64 = 0.02;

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
