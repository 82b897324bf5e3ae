//! `--update`: re-rendering a case's reference, compared with the old one first.

use std::path::PathBuf;
use std::time::Instant;

use super::{compare_rendered, render_case, Case, Comparison, Config, RegressOptions};
use super::{Rendered, Role};
use crate::output::staged::Staged;
use crate::Result;

/// The outcome of re-rendering one reference.
#[derive(Debug, Clone)]
pub struct UpdateReport {
    /// Case name.
    pub name: String,
    /// The new reference compared with the old one, if there was one (`Err` if the old one
    /// could not be compared, e.g. a different resolution).
    pub previous: Option<std::result::Result<Comparison, String>>,
    /// The files staged (in place once the caller commits).
    pub files: [PathBuf; 2],
    /// Wall time, s.
    pub seconds: f64,
    /// Renderer and loader warnings.
    pub warnings: Vec<String>,
}

/// Render the reference of a case at `reference_spp` and stage it for `config.refs_dir()`
/// in `staged`, after comparing it with the old reference if there is one. Nothing is in
/// place until the caller commits `staged` (all cases' references together, or none).
pub fn update_case(
    config: &Config,
    case: &Case,
    opts: &RegressOptions,
    staged: &mut Staged,
) -> Result<UpdateReport> {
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
    new.stage(staged, &dir, &case.name, "")?;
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
