//! The light meter: incident light at virtual diffusors, usable with any renderer.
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

use crate::accel::RayQuery;
use crate::image::DiffusorReading;
use crate::render::batch::Batch;
use crate::render::path::PathIntegrator;
use crate::render::sampler::{Sampler, Stream};
use crate::render::sampling::{cosine_hemisphere, Frame};
use crate::scene::Diffusor;

use super::accumulator::Accumulator;
use super::sums::ElementSums;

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

/// The path tracer meters a diffusor as a path vertex at depth 1, its samples in batches.
impl<Q: RayQuery> IrradianceEstimator for PathIntegrator<'_, Q> {
    type Scratch = Batch;

    fn irradiance_sample(&self, p: Vec3A, n: Vec3A, sampler: &mut Sampler) -> (Vec3A, u32) {
        PathIntegrator::irradiance_sample(self, p, n, sampler)
    }

    fn irradiance_samples(
        &self,
        p: Vec3A,
        n: Vec3A,
        samplers: &mut Vec<Sampler>,
        out: &mut Vec<(Vec3A, u32)>,
        batch: &mut Batch,
    ) {
        batch.irradiance(self, p, n, samplers, out)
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

/// Meter one diffusor (index `index` selects its random stream); the reading and the rays
/// traced.
pub fn meter_one<E: IrradianceEstimator>(
    index: usize,
    diffusor: &Diffusor,
    estimator: &E,
    budget: MeterBudget,
    seed: u64,
) -> (DiffusorReading, u64) {
    let mut scratch = E::Scratch::default();
    let (sums, rays) = meter_sums(
        index,
        diffusor,
        estimator,
        budget,
        seed,
        &mut scratch,
        0..budget.samples,
    );
    (reading(diffusor, &sums), rays)
}

/// The sums of the samples `samples` (a range of `0..budget.samples`) of diffusor `index`,
/// and the rays traced. With `budget.rel_error` the samples stop early at the target (only
/// meaningful for the whole range, which is why a sharded render refuses a target).
pub(crate) fn meter_sums<E: IrradianceEstimator>(
    index: usize,
    diffusor: &Diffusor,
    estimator: &E,
    budget: MeterBudget,
    seed: u64,
    scratch: &mut E::Scratch,
    samples: std::ops::Range<u32>,
) -> (ElementSums, u64) {
    let p = Vec3A::from(diffusor.position);
    let n = Vec3A::from(diffusor.normal).normalize_or(Vec3A::Y);
    let mut sums = ElementSums::default();
    let mut rays = 0u64;
    let mut taken = samples.start;
    let (mut samplers, mut estimates) = (Vec::new(), Vec::new());
    while taken < samples.end {
        let end = (taken + BATCH).min(samples.end);
        samplers.extend(
            (taken..end).map(|k| Sampler::new(seed, Stream::Diffusor(index as u64), k as u64)),
        );
        estimator.irradiance_samples(p, n, &mut samplers, &mut estimates, scratch);
        for &(e, r) in &estimates {
            rays += r as u64;
            // Samples that were NaN or infinite: dropped from the estimate, as a pixel's are.
            if !sums.radiance.add(e) {
                sums.nonfinite += 1;
            }
        }
        taken = end;
        if let Some(target) = budget.rel_error {
            if taken >= 1024 {
                let (mean, se) = illuminance_and_error(&sums.radiance);
                if mean > 0.0 && se / mean <= target {
                    break;
                }
            }
        }
    }
    (sums, rays)
}

/// The reading of `diffusor` from its sums over all the samples it took: a pure function
/// of the sums, so a reading merged from shards is the same as one metered whole.
pub(crate) fn reading(diffusor: &Diffusor, sums: &ElementSums) -> DiffusorReading {
    let n = Vec3A::from(diffusor.normal).normalize_or(Vec3A::Y);
    let irradiance = &sums.radiance;
    let (illuminance, se) = illuminance_and_error(irradiance);
    let nonfinite = sums.nonfinite;
    let taken = irradiance.count() + nonfinite;
    DiffusorReading {
        name: diffusor.name.clone(),
        position: diffusor.position.to_array(),
        normal: n.to_array(),
        illuminance_lux: illuminance,
        std_error_lux: se,
        irradiance_rgb: irradiance.mean(),
        samples: irradiance.count(),
        source: format!("{:?}", diffusor.source).to_lowercase(),
        warning: (nonfinite > 0).then(|| {
            format!("{nonfinite} of {taken} samples were NaN or infinite and were dropped")
        }),
    }
}

/// The illuminance (lux: the luminance of the mean irradiance) and its standard error.
fn illuminance_and_error(irradiance: &Accumulator) -> (f64, f64) {
    let mean = irradiance.mean_luminance();
    (mean, irradiance.variance_of_mean(mean).sqrt())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DiffusorSource;

    fn diffusor() -> Diffusor {
        Diffusor {
            name: "d".into(),
            position: glam::Vec3::ZERO,
            normal: glam::Vec3::Y,
            source: DiffusorSource::Cli,
        }
    }

    #[test]
    fn uniform_radiance_gives_pi_l_with_closure_source() {
        let src = RaySource(|_p: Vec3A, _d: Vec3A, _s: &mut Sampler| [2.0f32, 2.0, 2.0]);
        let r = &meter(
            &[diffusor()],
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
        let r = &meter(&[diffusor()], &src, budget, 1)[0];
        assert!((r.illuminance_lux - 2.0 * std::f64::consts::PI).abs() < 1e-4);
        let dropped = 1000 - r.samples;
        assert!((400..600).contains(&dropped), "{dropped}");
        assert_eq!(
            r.warning.as_deref(),
            Some(
                format!("{dropped} of 1000 samples were NaN or infinite and were dropped").as_str()
            )
        );
    }
}
