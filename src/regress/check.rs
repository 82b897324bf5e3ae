//! Checking a case against its committed reference, with the failure artefacts (test and
//! reference EXR, difference PNG, the comparison as JSON) written for a failed case.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::rendered::to_json;
use super::{compare_rendered, render_case, Case, CaseData, Comparison, Config, RegressOptions};
use super::{Rendered, Role};
use crate::compare;
use crate::image::exr;
use crate::{Error, Result};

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

/// Write `<out>/<name>.test.exr`, `<name>.ref.exr`, `<name>.diff.png` and `<name>.json`, all
/// or nothing.
pub fn write_artefacts(
    case: &Case,
    test: &Rendered,
    reference: &Rendered,
    comparison: &Comparison,
    out_dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let name = &case.name;
    let mut staged = crate::output::staged::Staged::new();
    staged.write_with(&out_dir.join(format!("{name}.test.exr")), |p| {
        exr::write(p, &test.image)
    })?;
    staged.write_with(&out_dir.join(format!("{name}.ref.exr")), |p| {
        exr::write(p, &reference.image)
    })?;
    staged.write_with(&out_dir.join(format!("{name}.diff.png")), |p| {
        compare::write_diff_png(p, &comparison.image)
    })?;
    let json = to_json(&FailureJson {
        case,
        comparison,
        test: &test.data,
        reference: &reference.data,
    })?;
    staged.write_bytes(&out_dir.join(format!("{name}.json")), &json)?;
    staged.commit().map(drop)
}
