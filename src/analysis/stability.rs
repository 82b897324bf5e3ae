//! Stability under Monte Carlo noise: render each spp with several seeds, tone map each
//! render with every operator, and measure across seeds the coefficient of variation of the
//! operator's key parameter (scalefactor or curve parameter) and of its mean display value.

use super::{key_parameter, map_many, mean_display, render_at, Spread};
use crate::scene::SceneDesc;
use serde::Serialize;

/// What to render.
#[derive(Debug, Clone, Serialize)]
pub struct StabilitySettings {
    /// Samples per pixel, one group of renders each.
    pub spp: Vec<u32>,
    /// Seeds per spp (seeds 1..=seeds).
    pub seeds: u32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per diffusor (the same at every spp: diffusors have their own budget).
    pub diffusor_spp: u32,
    /// Render threads (0 = all cores).
    pub threads: usize,
    /// Operators to measure.
    pub operators: Vec<String>,
}

/// One operator at one spp.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityRow {
    /// Operator name.
    pub operator: String,
    /// Samples per pixel.
    pub spp: u32,
    /// Name of the key parameter (`sf`, `p`, `A`, …; see [`super::key_parameter`]).
    pub parameter: String,
    /// Its unit.
    pub parameter_unit: String,
    /// Spread of the key parameter across seeds (cv dimensionless).
    pub parameter_spread: Spread,
    /// Spread of the mean display value (linear display luminance, 0..1) across seeds.
    pub mean_display_spread: Spread,
}

/// The whole measurement.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityResult {
    /// Scene file.
    pub scene: String,
    /// Settings used.
    pub settings: StabilitySettings,
    /// One row per (operator, spp), operators in the order given, spp ascending.
    pub rows: Vec<StabilityRow>,
    /// Operators that could not run on this scene, with the reason.
    pub skipped: Vec<(String, String)>,
    /// Total render wall time, s.
    pub render_time_s: f64,
}

impl StabilityResult {
    /// The row for `operator` at `spp`.
    pub fn row(&self, operator: &str, spp: u32) -> Option<&StabilityRow> {
        self.rows
            .iter()
            .find(|r| r.operator == operator && r.spp == spp)
    }
}

impl StabilitySettings {
    /// Check the settings before any render: at least 2 seeds, spp values each at least 1.
    pub fn validate(&self) -> crate::Result<()> {
        if self.seeds < 2 {
            return Err(crate::Error::Config(
                "stability needs at least 2 seeds to measure a spread".into(),
            ));
        }
        if self.spp.is_empty() || self.spp.contains(&0) {
            return Err(crate::Error::Config(
                "stability needs a non-empty list of spp values, each at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// Run the measurement; `progress(spp, seed)` is called before each render.
pub fn run(
    desc: &SceneDesc,
    settings: &StabilitySettings,
    progress: &mut dyn FnMut(u32, u64),
) -> crate::Result<StabilityResult> {
    settings.validate()?;
    let names: Vec<&str> = settings.operators.iter().map(String::as_str).collect();
    let mut spp = settings.spp.clone();
    spp.sort_unstable();
    spp.dedup();
    // values[op][spp index] = (parameter per seed, mean display per seed)
    let mut values: Vec<Vec<(Vec<f64>, Vec<f64>)>> =
        vec![vec![(Vec::new(), Vec::new()); spp.len()]; names.len()];
    let mut param_names: Vec<Option<(String, String)>> = vec![None; names.len()];
    let mut skipped: Vec<(String, String)> = Vec::new();
    let mut render_time_s = 0.0;
    for (si, &s) in spp.iter().enumerate() {
        for seed in 1..=settings.seeds as u64 {
            progress(s, seed);
            let out = render_at(
                desc,
                settings.width,
                settings.height,
                s,
                seed,
                settings.diffusor_spp,
                settings.threads,
            )?;
            render_time_s += out.stats.render_s;
            for (oi, (name, r)) in map_many(&out.image, &names)?.into_iter().enumerate() {
                match r {
                    Ok(m) => {
                        let (pname, punit, pval) = match key_parameter(&m.report) {
                            Some(d) => (d.name.clone(), d.unit.clone(), d.value),
                            None => ("mean display".into(), "1".into(), mean_display(&m)),
                        };
                        param_names[oi].get_or_insert((pname, punit));
                        values[oi][si].0.push(pval);
                        values[oi][si].1.push(mean_display(&m));
                    }
                    Err(e) => {
                        if !skipped.iter().any(|(n, _)| *n == name) {
                            skipped.push((name, e.to_string()));
                        }
                    }
                }
            }
        }
    }
    let mut rows = Vec::new();
    for (oi, name) in names.iter().enumerate() {
        let Some((pname, punit)) = &param_names[oi] else {
            continue;
        };
        for (si, &s) in spp.iter().enumerate() {
            let (p, d) = &values[oi][si];
            if p.len() < 2 {
                continue;
            }
            rows.push(StabilityRow {
                operator: name.to_string(),
                spp: s,
                parameter: pname.clone(),
                parameter_unit: punit.clone(),
                parameter_spread: Spread::of(p),
                mean_display_spread: Spread::of(d),
            });
        }
    }
    Ok(StabilityResult {
        scene: desc.source.display().to_string(),
        settings: StabilitySettings {
            spp,
            ..settings.clone()
        },
        rows,
        skipped,
        render_time_s,
    })
}

/// The chart: CV of the key parameter (left) and of the mean display value (right) against
/// spp, one curve per operator.
pub fn panels(result: &StabilityResult) -> Vec<super::plot::Panel> {
    use super::plot::{Panel, Series};
    let mut ops: Vec<&str> = Vec::new();
    for r in &result.rows {
        if !ops.contains(&r.operator.as_str()) {
            ops.push(&r.operator);
        }
    }
    let series = |f: &dyn Fn(&StabilityRow) -> f64| -> Vec<Series> {
        ops.iter()
            .map(|op| Series {
                label: op.to_string(),
                points: result
                    .rows
                    .iter()
                    .filter(|r| r.operator == *op)
                    .map(|r| (r.spp as f64, f(r)))
                    .collect(),
            })
            .collect()
    };
    let stem = std::path::Path::new(&result.scene)
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    vec![
        Panel {
            title: format!(
                "{stem}: key parameter across {} seeds",
                result.settings.seeds
            ),
            x_label: "samples per pixel (spp)".into(),
            y_label: "coefficient of variation of sf / p / A / s / Lave / Lwa (ratio)".into(),
            series: series(&|r| r.parameter_spread.cv),
            guide: None,
        },
        Panel {
            title: format!("{stem}: mean display value across seeds"),
            x_label: "samples per pixel (spp)".into(),
            y_label: "coefficient of variation of mean display value (ratio)".into(),
            series: series(&|r| r.mean_display_spread.cv),
            guide: None,
        },
    ]
}
