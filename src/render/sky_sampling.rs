//! How the light samples of an analytic sky ([`SkyModel`]) are drawn. A CIE sky with a sun
//! (a circumsolar peak, a dark region opposite it) is sampled by its relative luminance (a
//! [`SkyDistribution`] built once per light set), mixed with a share of samples ∝ the cosine
//! about the receiver's normal: the distribution knows nothing of the receiver, so a
//! receiver facing away from the sun would get few useful samples from it alone.
//!
//! The skies that vary only gently with the zenith angle (uniform, overcast, the CIE types
//! without a sun) stay on the cosine alone: for a uniform sky over a flat receiver it is
//! exact (every sample gives the same estimate), and for the overcast skies it measures
//! better than the luminance, which spends half its samples behind a vertical receiver and,
//! for an upward one, too many near the horizon, where its cosine makes them count little.

use super::sampling::{cosine_hemisphere, Frame};
use super::sky_distribution::SkyDistribution;
use crate::scene::{cie_sky, SkyModel};
use glam::Vec3A;
use std::f32::consts::PI;

/// Columns of the distribution's grid (azimuth, 360°).
///
/// The sharpest feature of the CIE skies is the circumsolar peak, whose indicatrix falls as
/// e^(dχ) with |d| ≤ 3 (a factor e every 20°); the bright band at the horizon of the types
/// with a gradation b near 0 is as narrow. Cells under 3° across resolve both: a finer grid
/// lowers the error only a little more while its construction (five luminance evaluations a
/// cell, on every render) grows with the cell count; a coarser one smears the peak.
const COLUMNS: u32 = 128;

/// Rows of the grid (zenith angle, 180°): square cells. The grid covers the sphere, but the
/// CIE skies are dark below the horizon, so the lower rows get no weight and no samples (the
/// even count puts the horizon on a row boundary).
const ROWS: u32 = 64;

/// The share of the light samples drawn ∝ the cosine about the receiver's normal rather
/// than from the distribution: it bounds the loss for receivers facing away from the sun
/// at a small cost to those facing it.
const COSINE_SHARE: f32 = 0.25;

/// How the sky's light samples are drawn, as the report names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkySampling {
    /// ∝ the cosine about the receiver's normal.
    Cosine,
    /// ∝ the sky's luminance, mixed with a share ∝ the cosine.
    Luminance,
}

impl SkySampling {
    /// How a sky of `model` is sampled.
    pub fn of(model: SkyModel) -> Self {
        match model {
            SkyModel::CieGeneral { sky_type, .. } if cie_sky::needs_sun(sky_type) => {
                SkySampling::Luminance
            }
            _ => SkySampling::Cosine,
        }
    }

    /// The name in the report: `cosine` or `luminance`.
    pub fn name(self) -> &'static str {
        match self {
            SkySampling::Cosine => "cosine",
            SkySampling::Luminance => "luminance",
        }
    }
}

/// The luminance sampling of a sky ([`SkySampling::Luminance`]), in world directions (+Y the
/// zenith, the grid's frame).
#[derive(Debug, Clone)]
pub struct SkyLuminanceSampler {
    distribution: SkyDistribution,
}

impl SkyLuminanceSampler {
    /// The sampler of a sky of `model`; `None` if it is sampled by the cosine alone.
    pub fn new(model: SkyModel) -> Option<Self> {
        Self::on_grid(model, COLUMNS, ROWS)
    }

    /// [`Self::new`] on a grid of `columns` × `rows`.
    fn on_grid(model: SkyModel, columns: u32, rows: u32) -> Option<Self> {
        if SkySampling::of(model) != SkySampling::Luminance {
            return None;
        }
        // The grid's corners on the horizon come out a hair above it (cos π/2 in floating
        // point), which would give the row below the horizon weight: there the sky is dark.
        let distribution = SkyDistribution::from_function(columns, rows, |d| {
            if d.y > 1e-6 {
                model.relative_luminance(d)
            } else {
                0.0
            }
        })?;
        Some(SkyLuminanceSampler { distribution })
    }

    /// A direction for a receiver with unit normal `n` from two uniform numbers `u`, and its
    /// pdf in solid angle (sr⁻¹, the mixture's).
    #[inline(always)]
    pub fn sample(&self, n: Vec3A, u: (f32, f32)) -> (Vec3A, f32) {
        let wi = if u.0 < COSINE_SHARE {
            Frame::new(n).to_world(cosine_hemisphere(u.0 / COSINE_SHARE, u.1))
        } else {
            let t = (u.0 - COSINE_SHARE) / (1.0 - COSINE_SHARE);
            self.distribution.sample((t, u.1)).0
        };
        (wi, self.pdf(n, wi))
    }

    /// The pdf in solid angle (sr⁻¹) with which [`Self::sample`] picks unit direction `dir`
    /// for a receiver with unit normal `n`.
    #[inline(always)]
    pub fn pdf(&self, n: Vec3A, dir: Vec3A) -> f32 {
        (1.0 - COSINE_SHARE) * self.distribution.pdf(dir) + COSINE_SHARE * dir.dot(n).max(0.0) / PI
    }
}

#[cfg(test)]
mod tests;
