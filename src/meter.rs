//! Incident-light metering at virtual diffusors, usable with any renderer.
//!
//! A diffusor is an ideal, infinitesimal, one-sided cosine receiver: it measures
//! E = ∫ L(ω) cos θ dω over the hemisphere around its normal, in lux when L is in cd/m²
//! (the Y of the RGB irradiance). It does not occlude and is not visible. Given any
//! [`IrradianceEstimator`] — tonemeter's path tracer, or [`RaySource`] wrapping a closure
//! that traces one ray and returns its radiance — [`meter_one`] and [`meter`] produce
//! readings with standard errors, deterministically (sample k of diffusor i always uses
//! the same random stream).

use glam::Vec3A;
use rayon::prelude::*;

use crate::color::luminance;
use crate::image::DiffusorReading;
use crate::render::sampler::{Sampler, Stream};
use crate::render::sampling::{cosine_hemisphere, Frame};
use crate::scene::Diffusor;

/// Something that returns unbiased single-sample estimates of RGB irradiance.
pub trait IrradianceEstimator: Sync {
    /// What [`Self::irradiance_samples`] reuses from one call to the next (one per task);
    /// `()` for an estimator that keeps the default one-by-one method.
    type Scratch: Default;

    /// One estimate of the RGB irradiance (lux per channel) at `p` on a receiver with unit
    /// normal `n`, and the number of rays it traced.
    fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32);

    /// [`Self::irradiance_sample`] for each sampler of `samplers` (which is emptied), in
    /// order, into `out`. An estimator that traces many samples at once (tonemeter's path
    /// tracer, in batches) overrides it; the results must be the same.
    fn irradiance_samples(
        &self,
        p: Vec3A,
        n: Vec3A,
        samplers: &mut Vec<Sampler>,
        out: &mut Vec<(Vec3A, u32)>,
        _scratch: &mut Self::Scratch,
    ) {
        out.clear();
        out.extend(
            samplers
                .drain(..)
                .map(|mut s| self.irradiance_sample(p, n, &mut s)),
        );
    }
}

/// Adapts a radiance closure `(origin, unit direction, sampler) -> RGB radiance (cd/m²)` to an
/// [`IrradianceEstimator`] by cosine-weighted hemisphere sampling (estimate π·L).
pub struct RaySource<F>(pub F);

impl<F> IrradianceEstimator for RaySource<F>
where
    F: Fn(Vec3A, Vec3A, &mut Sampler) -> [f32; 3] + Sync,
{
    type Scratch = ();

    fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32) {
        let (u, v) = sampler.next_2d();
        let dir = Frame::new(n).to_world(cosine_hemisphere(u, v));
        (
            Vec3A::from(self.0(p, dir, sampler)) * std::f32::consts::PI,
            1,
        )
    }
}

/// How many samples a diffusor takes.
#[derive(Debug, Clone, Copy)]
pub struct MeterBudget {
    /// Maximum samples per diffusor.
    pub samples: u32,
    /// Stop early once the relative standard error of E falls to this (checked after every
    /// batch, from 1024 samples on).
    pub rel_error: Option<f64>,
}

/// Samples between stopping checks (fixed, so the stopping point is deterministic).
pub const BATCH: u32 = 256;

/// Meter one diffusor (index `index` selects its random stream).
pub fn meter_one<E: IrradianceEstimator>(
    index: usize,
    diffusor: &Diffusor,
    estimator: &E,
    budget: MeterBudget,
    seed: u64,
) -> (DiffusorReading, u64) {
    let p = Vec3A::from(diffusor.position);
    let n = Vec3A::from(diffusor.normal).normalize_or(Vec3A::Y);
    let (mut sum, mut sum_y2) = ([0.0f64; 3], 0.0f64);
    let mut rays = 0u64;
    let mut taken = 0u32;
    // Samples that were NaN or infinite: dropped from the estimate, as a pixel's are.
    let mut nonfinite = 0u32;
    let (mut samplers, mut estimates) = (Vec::new(), Vec::new());
    let mut scratch = E::Scratch::default();
    while taken < budget.samples {
        let end = (taken + BATCH).min(budget.samples);
        samplers.extend(
            (taken..end).map(|k| Sampler::new(seed, Stream::Diffusor(index as u64), k as u64)),
        );
        estimator.irradiance_samples(p, n, &mut samplers, &mut estimates, &mut scratch);
        // Summed in sample order, so the reading does not depend on how they were traced.
        for &(e, r) in &estimates {
            rays += r as u64;
            if !e.is_finite() {
                nonfinite += 1;
                continue;
            }
            for c in 0..3 {
                sum[c] += e[c] as f64;
            }
            let y = luminance(e.to_array()) as f64;
            sum_y2 += y * y;
        }
        taken = end;
        if let Some(target) = budget.rel_error {
            if taken >= 1024 {
                let (mean, se) = mean_and_error(sum, sum_y2, taken - nonfinite);
                if mean > 0.0 && se / mean <= target {
                    break;
                }
            }
        }
    }
    let kept = taken - nonfinite;
    let (illuminance, se) = mean_and_error(sum, sum_y2, kept);
    let nf = kept.max(1) as f64;
    let reading = DiffusorReading {
        name: diffusor.name.clone(),
        position: diffusor.position.to_array(),
        normal: n.to_array(),
        illuminance_lux: illuminance,
        std_error_lux: se,
        irradiance_rgb: [sum[0] / nf, sum[1] / nf, sum[2] / nf],
        samples: kept as u64,
        source: format!("{:?}", diffusor.source).to_lowercase(),
        warning: (nonfinite > 0).then(|| {
            format!("{nonfinite} of {taken} samples were NaN or infinite and were dropped")
        }),
    };
    (reading, rays)
}

fn mean_and_error(sum: [f64; 3], sum_y2: f64, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 0.0);
    }
    let nf = n as f64;
    let mean = crate::color::LUMA_R as f64 * sum[0]
        + crate::color::LUMA_G as f64 * sum[1]
        + crate::color::LUMA_B as f64 * sum[2];
    let mean = mean / nf;
    let var = if n > 1 {
        ((sum_y2 / nf - mean * mean) * nf / (nf - 1.0)).max(0.0)
    } else {
        0.0
    };
    (mean, (var / nf).sqrt())
}

/// Meter many diffusors in parallel (one task per diffusor; results in input order).
pub fn meter(
    diffusors: &[Diffusor],
    estimator: &impl IrradianceEstimator,
    budget: MeterBudget,
    seed: u64,
) -> Vec<DiffusorReading> {
    diffusors
        .par_iter()
        .enumerate()
        .map(|(i, d)| meter_one(i, d, estimator, budget, seed).0)
        .collect()
}

/// Largest diffusor JSON file [`parse_diffusor_json`] accepts, in bytes. A render report with
/// a 64×64 automatic grid is well under 10 MB; this bounds serde_json's `Value` tree.
pub const MAX_DIFFUSOR_JSON_BYTES: usize = 64 << 20;

/// Parse diffusor readings for `tonemeter tonemap --diffusors`: a render report (an object
/// whose key `diffusors` is an array), or an array whose entries are numbers (lux) or objects
/// with a numeric `illuminance_lux`. Every reading must be finite and ≥ 0 lux, and there must
/// be at least one. `path` is only used in error messages.
pub fn parse_diffusor_json(path: &std::path::Path, bytes: &[u8]) -> crate::Result<Vec<f64>> {
    use serde_json::Value;
    let err = |m: String| crate::Error::Config(format!("{}: {m}", path.display()));
    if bytes.len() > MAX_DIFFUSOR_JSON_BYTES {
        return Err(err(format!(
            "diffusor file is {} bytes, more than the limit of {MAX_DIFFUSOR_JSON_BYTES} bytes",
            bytes.len()
        )));
    }
    // serde_json stops at 128 levels of nesting by default, so deep input is an error, not a
    // stack overflow.
    let v: Value =
        serde_json::from_slice(bytes).map_err(|e| err(format!("not valid diffusor JSON: {e}")))?;
    let arr = match &v {
        Value::Array(a) => a,
        Value::Object(o) => match o.get("diffusors") {
            Some(Value::Array(a)) => a,
            _ => return Err(err("expected a key \"diffusors\" with an array".into())),
        },
        _ => {
            return Err(err(
                "expected an array or an object with \"diffusors\"".into()
            ))
        }
    };
    if arr.is_empty() {
        return Err(err("the diffusor list is empty".into()));
    }
    arr.iter()
        .enumerate()
        .map(|(i, e)| {
            let lux = match e {
                Value::Number(n) => n.as_f64(),
                Value::Object(o) => match o.get("illuminance_lux") {
                    Some(Value::Number(n)) => n.as_f64(),
                    _ => return Err(err(format!("diffusor {i} has no numeric illuminance_lux"))),
                },
                _ => {
                    return Err(err(format!(
                    "diffusor {i}: entries must be numbers (lux) or objects with illuminance_lux"
                )))
                }
            };
            match lux {
                Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
                _ => Err(err(format!(
                    "diffusor {i}: illuminance must be a finite number ≥ 0 lux, got {e}"
                ))),
            }
        })
        .collect()
}

/// Median illuminance over readings (mean of the two middle values for an even count).
pub fn median_illuminance_lux(readings: &[DiffusorReading]) -> Option<f64> {
    let mut e: Vec<f64> = readings.iter().map(|r| r.illuminance_lux).collect();
    if e.is_empty() {
        return None;
    }
    e.sort_by(f64::total_cmp);
    let n = e.len();
    Some(if n % 2 == 1 {
        e[n / 2]
    } else {
        0.5 * (e[n / 2 - 1] + e[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DiffusorSource;

    #[test]
    fn uniform_radiance_gives_pi_l_with_closure_source() {
        let d = Diffusor {
            name: "d".into(),
            position: glam::Vec3::ZERO,
            normal: glam::Vec3::Y,
            source: DiffusorSource::Cli,
        };
        let src = RaySource(|_p: Vec3A, _d: Vec3A, _s: &mut Sampler| [2.0f32, 2.0, 2.0]);
        let r = &meter(
            &[d],
            &src,
            MeterBudget {
                samples: 512,
                rel_error: None,
            },
            1,
        )[0];
        assert!((r.illuminance_lux - 2.0 * std::f64::consts::PI).abs() < 1e-4);
        assert!(r.std_error_lux < 1e-4);
    }

    /// Non-finite samples are dropped from the estimate (not averaged in as zeros) and
    /// counted in the reading's warning.
    #[test]
    fn nonfinite_samples_are_dropped_and_reported() {
        let d = Diffusor {
            name: "d".into(),
            position: glam::Vec3::ZERO,
            normal: glam::Vec3::Y,
            source: DiffusorSource::Cli,
        };
        // Every direction with a positive x component returns NaN: about half the samples.
        let src = RaySource(|_p: Vec3A, dir: Vec3A, _s: &mut Sampler| {
            if dir.x > 0.0 {
                [f32::NAN; 3]
            } else {
                [2.0f32; 3]
            }
        });
        let budget = MeterBudget {
            samples: 1000,
            rel_error: None,
        };
        let r = &meter(&[d], &src, budget, 1)[0];
        assert!((r.illuminance_lux - 2.0 * std::f64::consts::PI).abs() < 1e-4);
        let dropped = 1000 - r.samples;
        assert!((400..600).contains(&dropped), "{dropped}");
        assert_eq!(
            r.warning.as_deref(),
            Some(
                format!("{dropped} of 1000 samples were NaN or infinite and were dropped")
                    .as_str()
            )
        );
    }

    #[test]
    fn median_even_and_odd() {
        let mk = |e: f64| DiffusorReading {
            name: String::new(),
            position: [0.0; 3],
            normal: [0.0; 3],
            illuminance_lux: e,
            std_error_lux: 0.0,
            irradiance_rgb: [e; 3],
            samples: 1,
            source: "cli".into(),
            warning: None,
        };
        assert_eq!(
            median_illuminance_lux(&[mk(3.0), mk(1.0), mk(2.0)]),
            Some(2.0)
        );
        assert_eq!(
            median_illuminance_lux(&[mk(4.0), mk(1.0), mk(2.0), mk(3.0)]),
            Some(2.5)
        );
    }
}
