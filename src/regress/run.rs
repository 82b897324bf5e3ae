//! Rendering a case: its settings as a check (`spp`, `seed`) or as a reference
//! (`reference_spp`, offset seed), and the tone mapping values recorded with the image.

use std::collections::BTreeMap;

use super::{Case, CaseData, RenderRecord, Rendered, DEFAULT_DIFFUSOR_SPP, REFERENCE_SEED_OFFSET};
use crate::image::{DiffusorReading, RadianceImage};
use crate::render::{self, NoProgress, RenderOutput, RenderSettings};
use crate::scene::SceneDesc;
use crate::{Error, Result};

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
