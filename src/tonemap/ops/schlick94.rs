//! Schlick 1994 rational quantisation (survey §3.1; docs/operators.md): `n = p t/((p−1)t + 1)`,
//! t = L/Lmax.
//!
//! Standard errors: none. The automatic p rests on Lmax and Lmin (extremes of noisy
//! pixels), which have no delta-method estimate, so `std_error` is `None`; the
//! `stability` command measures the seed-to-seed spread.

use crate::tonemap::{ColourMode, Curve, Derived, Display, ImageStats, Prepared, ToneMapper};
use crate::{Error, Result};
use serde_json::json;

/// Schlick's mapping.
#[derive(Debug, Clone, Copy)]
pub struct Schlick94 {
    /// Given p ≥ 1 (None: automatic from M and N).
    pub p: Option<f64>,
    /// Darkest visible non-black level M (default 1).
    pub m: f64,
    /// Number of levels N (default 256).
    pub n: f64,
    /// Non-uniform k ∈ [0, 1] (0: uniform; HDR Toolbox uses 0.5).
    pub nonuniform_k: f64,
    /// Colour mode (default ratio).
    pub colour_mode: ColourMode,
}

impl Default for Schlick94 {
    fn default() -> Self {
        Schlick94 {
            p: None,
            m: 1.0,
            n: 256.0,
            nonuniform_k: 0.0,
            colour_mode: ColourMode::Ratio,
        }
    }
}

/// Automatic p = M(Lmax − Lmin)/(Lmin(N − M)), clamped to ≥ 1.
pub fn auto_p(m: f64, n: f64, lmin: f64, lmax: f64) -> f64 {
    (m * (lmax - lmin) / (lmin * (n - m))).max(1.0)
}

impl ToneMapper for Schlick94 {
    fn name(&self) -> &'static str {
        "schlick94"
    }
    fn derive(&self, stats: &ImageStats, _display: &Display) -> Result<Prepared> {
        let (lmin, lmax) = if self.colour_mode == ColourMode::Channel {
            (stats.min_nonzero_component, stats.max_component)
        } else {
            (stats.min_nonzero_luminance, stats.max_luminance)
        };
        if !(0.0..=1.0).contains(&self.nonuniform_k) {
            return Err(Error::Config(format!(
                "schlick94: non-uniform k must be in [0, 1], got {}",
                self.nonuniform_k
            )));
        }
        let p = match self.p {
            Some(p) if p.is_finite() && p >= 1.0 => p,
            Some(p) => {
                return Err(Error::Config(format!(
                    "schlick94: p must be a finite number ≥ 1, got {p}"
                )))
            }
            None => {
                if !(self.m > 0.0 && self.n.is_finite() && self.m.is_finite()) || self.m >= self.n {
                    return Err(Error::Config(format!(
                        "schlick94: need 0 < M < N (darkest visible level of N), got M = {}, N = {}",
                        self.m, self.n
                    )));
                }
                auto_p(self.m, self.n, lmin, lmax)
            }
        };
        let curve = Curve::Schlick {
            p,
            lmax,
            k: self.nonuniform_k,
            geo_mean: (lmin * lmax).sqrt(),
        };
        let prepared = Prepared::checked(self.name(), self.colour_mode, curve)?;
        Ok(prepared.with(
            json!({ "p": self.p, "M": self.m, "N": self.n, "nonuniform_k": self.nonuniform_k }),
            vec![
                Derived::new("p", p, "1"),
                Derived::new("Lmin", lmin, "cd/m²"),
                Derived::new("Lmax", lmax, "cd/m²"),
            ],
        ))
    }
}
