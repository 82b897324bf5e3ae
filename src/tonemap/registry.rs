//! The operator registry: one table row per operator name, from which [`by_name`] and
//! [`ALL_OPERATOR_NAMES`] both come.
//!
//! An operator's defaults are its struct's `Default` (docs/operators.md lists them), and a
//! row only says which of its fields the user's [`Params`] set; mean-value, whose struct
//! has no `Default`, has its defaults in its row. `tonemap/mod.rs` re-exports
//! the public items, which are the crate's interface to the table.

use super::ops::{
    exponential::Exponential,
    ferwerda96::{Adaptation, Ferwerda96},
    incident::Incident,
    interactive::Interactive,
    linear_max::LinearMax,
    mean_value::MeanValue,
    min_info_loss::{MinInfoLoss, Unit},
    schlick94::Schlick94,
    tumblin_rushmeier93::TumblinRushmeier93,
    tumblin_rushmeier99::TumblinRushmeier99,
    ward94::Ward94,
};
use super::{ColourMode, ToneMapper};
use crate::{Error, Result};

/// Operator parameters for [`by_name`]; `None` (or `false`) = the operator's default.
/// Parameters an operator does not use are ignored (so one set can drive `--op all`).
#[derive(Debug, Clone, Default)]
pub struct Params {
    /// Colour mode override.
    pub colour_mode: Option<ColourMode>,
    /// Interactive: aperture a (log2 steps).
    pub aperture: Option<f64>,
    /// Interactive / min-info-loss: contrast c (default: display contrast).
    pub contrast: Option<f64>,
    /// Interactive: exponent x of the non-linear form (none: linear).
    pub exponent: Option<f64>,
    /// Interactive: thesis affine form instead of the survey's `n^x`.
    pub thesis_affine: bool,
    /// Min-info-loss: unit `component` | `pixel`.
    pub unit: Option<String>,
    /// Incident: atmosphere factor c_atm.
    pub atmosphere: Option<f64>,
    /// Schlick: given p.
    pub p: Option<f64>,
    /// Schlick: darkest visible level M.
    pub m: Option<f64>,
    /// Schlick: number of levels N.
    pub n: Option<f64>,
    /// Schlick: non-uniform k.
    pub nonuniform_k: Option<f64>,
    /// Mean value: average only `0 < Y < hot` (the stats' hot).
    pub hot: bool,
    /// Exponential: use the log average.
    pub log_average: bool,
    /// Tumblin–Rushmeier 1993: tumblin.cal variant.
    pub tumblin_cal: bool,
    /// Tumblin–Rushmeier 1999: natural log in γ_wd (colour-hdri).
    pub ln: bool,
    /// World adaptation override L_wa, cd/m² (T-R, Ferwerda).
    pub adaptation_cd_m2: Option<f64>,
    /// Ferwerda: adaptation from the log average instead of ½ max.
    pub adaptation_log_average: bool,
    /// Ferwerda: `ts` ms mode.
    pub ms_ts: bool,
    /// Ferwerda: acuity blur with pixels per degree (None: no blur).
    pub acuity_pixels_per_degree: Option<f64>,
}

/// One operator of the registry.
struct Operator {
    /// The name users select it by (CLI `--op`, view parameters, reports).
    name: &'static str,
    /// The operator with `params` set over its defaults.
    build: fn(&Params) -> Result<Box<dyn ToneMapper>>,
}

/// Every operator, in the order `--op all` runs them.
const OPERATORS: [Operator; 12] = [
    Operator {
        name: "linear-max",
        build: |p| {
            let d = LinearMax::default();
            boxed(LinearMax {
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
                ..d
            })
        },
    },
    Operator {
        name: "linear-max-nonemitting",
        build: |p| {
            let d = LinearMax {
                non_emitting: true,
                ..LinearMax::default()
            };
            boxed(LinearMax {
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
                ..d
            })
        },
    },
    Operator {
        name: "mean-value",
        // The one operator without a `Default`: its defaults (the plain mean, scale) are here.
        build: |p| {
            boxed(MeanValue {
                hot: p.hot,
                colour_mode: p.colour_mode.unwrap_or(ColourMode::Scale),
            })
        },
    },
    Operator {
        name: "interactive",
        build: |p| {
            let d = Interactive::default();
            boxed(Interactive {
                aperture: p.aperture.unwrap_or(d.aperture),
                contrast: p.contrast.or(d.contrast),
                exponent: p.exponent.or(d.exponent),
                thesis_affine: p.thesis_affine || d.thesis_affine,
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
            })
        },
    },
    Operator {
        name: "min-info-loss",
        build: |p| {
            let d = MinInfoLoss::default();
            boxed(MinInfoLoss {
                contrast: p.contrast.or(d.contrast),
                unit: p.unit.as_deref().map_or(Ok(d.unit), Unit::parse)?,
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
                ..d
            })
        },
    },
    Operator {
        name: "incident",
        build: |p| {
            let d = Incident::default();
            boxed(Incident {
                atmosphere: p.atmosphere.unwrap_or(d.atmosphere),
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
            })
        },
    },
    Operator {
        name: "ward94",
        build: |p| {
            let d = Ward94::default();
            boxed(Ward94 {
                adaptation_cd_m2: p.adaptation_cd_m2.or(d.adaptation_cd_m2),
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
            })
        },
    },
    Operator {
        name: "schlick94",
        build: |p| {
            let d = Schlick94::default();
            boxed(Schlick94 {
                p: p.p.or(d.p),
                m: p.m.unwrap_or(d.m),
                n: p.n.unwrap_or(d.n),
                nonuniform_k: p.nonuniform_k.unwrap_or(d.nonuniform_k),
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
            })
        },
    },
    Operator {
        name: "exponential",
        build: |p| {
            let d = Exponential::default();
            boxed(Exponential {
                log_average: p.log_average || d.log_average,
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
            })
        },
    },
    Operator {
        name: "tumblin-rushmeier93",
        build: |p| {
            let d = TumblinRushmeier93::default();
            boxed(TumblinRushmeier93 {
                adaptation_cd_m2: p.adaptation_cd_m2.or(d.adaptation_cd_m2),
                tumblin_cal: p.tumblin_cal || d.tumblin_cal,
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
                ..d
            })
        },
    },
    Operator {
        name: "tumblin-rushmeier99",
        build: |p| {
            let d = TumblinRushmeier99::default();
            boxed(TumblinRushmeier99 {
                adaptation_cd_m2: p.adaptation_cd_m2.or(d.adaptation_cd_m2),
                natural_log: p.ln || d.natural_log,
                colour_mode: p.colour_mode.unwrap_or(d.colour_mode),
                ..d
            })
        },
    },
    Operator {
        name: "ferwerda96",
        build: |p| {
            let d = Ferwerda96::default();
            boxed(Ferwerda96 {
                adaptation: match (p.adaptation_cd_m2, p.adaptation_log_average) {
                    (Some(l), _) => Adaptation::Given(l),
                    (None, true) => Adaptation::LogAverage,
                    (None, false) => d.adaptation,
                },
                ms_ts: p.ms_ts || d.ms_ts,
                acuity_pixels_per_degree: p.acuity_pixels_per_degree.or(d.acuity_pixels_per_degree),
                colour_mode_override: p.colour_mode.or(d.colour_mode_override),
            })
        },
    },
];

fn boxed(op: impl ToneMapper + 'static) -> Result<Box<dyn ToneMapper>> {
    Ok(Box::new(op))
}

/// Every operator name [`by_name`] knows, in the registry's order.
pub const ALL_OPERATOR_NAMES: &[&str] = &{
    let mut names = [""; OPERATORS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = OPERATORS[i].name;
        i += 1;
    }
    names
};

/// Build an operator by name with `params` (unset fields take the defaults of
/// docs/operators.md).
pub fn by_name(name: &str, params: &Params) -> Result<Box<dyn ToneMapper>> {
    match OPERATORS.iter().find(|op| op.name == name) {
        Some(op) => (op.build)(params),
        None => Err(Error::Config(format!(
            "unknown tone mapping operator {name:?}; valid: {}",
            ALL_OPERATOR_NAMES.join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each row builds the operator it is named for (its `ToneMapper::name`), and no name
    /// is listed twice.
    #[test]
    fn rows_build_their_operator() {
        for (i, name) in ALL_OPERATOR_NAMES.iter().enumerate() {
            let op = by_name(name, &Params::default()).unwrap();
            assert_eq!(op.name(), *name);
            assert!(!ALL_OPERATOR_NAMES[..i].contains(name), "{name} twice");
        }
    }
}
