//! Ferwerda, Pattanaik, Shirley & Greenberg 1996, model of visual adaptation (survey §3.4;
//! docs/operators.md): photopic and scotopic TVI scale factors, mesopic blend, optional
//! acuity blur and time course.

use crate::tonemap::{
    delta_se, positive, ColourMode, Curve, Derived, Display, ImageStats, Prepared, Requires,
    ToneMapper,
};
use crate::{Error, Result};
use rayon::prelude::*;
use serde_json::json;

/// Cone TVI: log10 ΔL at log10 La = x (cd/m²).
pub fn log_tvi_cones(x: f64) -> f64 {
    if x <= -2.6 {
        -0.72
    } else if x >= 1.9 {
        x - 1.255
    } else {
        (0.249 * x + 0.65).powf(2.7) - 0.72
    }
}

/// Rod TVI: log10 ΔL at log10 La = x (scotopic cd/m²).
pub fn log_tvi_rods(x: f64) -> f64 {
    if x <= -3.94 {
        -2.86
    } else if x >= -1.44 {
        x - 0.395
    } else {
        (0.405 * x + 1.6).powf(2.18) - 2.86
    }
}

/// Cone threshold ΔL(La), cd/m².
pub fn tp(la: f64) -> f64 {
    10f64.powf(log_tvi_cones(la.log10()))
}

/// Rod threshold ΔL(La), scotopic cd/m².
pub fn ts(la: f64) -> f64 {
    10f64.powf(log_tvi_rods(la.log10()))
}

/// Bottom/top of the mesopic range (pcond `BotMesopic`/`TopMesopic`), cd/m².
pub const MESOPIC_BOTTOM: f64 = 5.62e-3;
/// Top of the mesopic range, cd/m².
pub const MESOPIC_TOP: f64 = 5.62;

/// Mesopic k: 1 at the bottom of the mesopic range, 0 at the top, linear in log10 (our
/// choice: the paper only says k falls from 1 to 0 across the range).
pub fn mesopic_k(lwa: f64) -> f64 {
    ((MESOPIC_TOP.log10() - lwa.log10()) / (MESOPIC_TOP.log10() - MESOPIC_BOTTOM.log10()))
        .clamp(0.0, 1.0)
}

/// Highest resolvable spatial frequency at adaptation La (Shaler fit, pcond `hacuity`), cycles/degree.
pub fn acuity_cycles_per_degree(la: f64) -> f64 {
    17.25 * (1.4 * la.log10() + 0.35).atan() + 25.72
}

/// Gaussian σ in pixels whose response falls to ½ at the acuity cutoff (our choice):
/// `exp(−2π²σ²f²) = ½`, f in cycles/pixel. `None` when the cutoff is at or above Nyquist.
pub fn acuity_sigma_pixels(la: f64, pixels_per_degree: f64) -> Option<f64> {
    let f = acuity_cycles_per_degree(la) / pixels_per_degree;
    if !(f > 0.0) {
        return Some(f64::INFINITY);
    }
    if f >= 0.5 {
        return None;
    }
    Some((std::f64::consts::LN_2 / 2.0).sqrt() / (std::f64::consts::PI * f))
}

/// Default pixels per degree: a 50° horizontal field of view.
pub fn default_pixels_per_degree(width: usize) -> f64 {
    width as f64 / 50.0
}

/// Separable Gaussian blur of an RGB buffer (clamp-to-edge), σ in pixels.
pub fn gaussian_blur(width: usize, height: usize, rgb: &[[f32; 3]], sigma: f64) -> Vec<[f32; 3]> {
    let sigma = sigma.min((width.max(height) as f64) * 4.0);
    let r = (3.0 * sigma).ceil() as isize;
    let mut kernel: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let mut tmp = vec![[0.0f32; 3]; rgb.len()];
    tmp.par_chunks_mut(width)
        .zip(rgb.par_chunks(width))
        .for_each(|(out, row)| {
            // `x` is the kernel's centre as well as the output's index.
            #[allow(clippy::needless_range_loop)]
            for x in 0..width {
                let mut acc = [0.0f32; 3];
                for (j, &k) in kernel.iter().enumerate() {
                    let xi = (x as isize + j as isize - r).clamp(0, width as isize - 1) as usize;
                    for c in 0..3 {
                        acc[c] += k * row[xi][c];
                    }
                }
                out[x] = acc;
            }
        });
    let mut out = vec![[0.0f32; 3]; rgb.len()];
    out.par_chunks_mut(width).enumerate().for_each(|(y, orow)| {
        for (j, &k) in kernel.iter().enumerate() {
            let yi = (y as isize + j as isize - r).clamp(0, height as isize - 1) as usize;
            let srow = &tmp[yi * width..(yi + 1) * width];
            for x in 0..width {
                for c in 0..3 {
                    orow[x][c] += k * srow[x][c];
                }
            }
        }
    });
    out
}

/// State of the adaptation time course: the model of Pattanaik et al. 2000, standing in for
/// the paper's measured light- and dark-adaptation curves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptationState {
    /// Filtered cone adaptation luminance, cd/m² (feed as L_wa).
    pub cone: f64,
    /// Filtered rod adaptation luminance, scotopic cd/m² (feed as L_wa,s).
    pub rod: f64,
    /// Cone pigment fraction B ∈ (0, 1].
    pub cone_bleach: f64,
    /// Rod pigment fraction B ∈ (0, 1].
    pub rod_bleach: f64,
}

/// Time constants t0 of the fast adaptation, seconds (cones, rods).
pub const T0_CONES_S: f64 = 0.080;
/// Rod t0, seconds.
pub const T0_RODS_S: f64 = 0.150;

impl AdaptationState {
    /// Steady state at photopic `g` and scotopic `gs`.
    pub fn steady(g: f64, gs: f64) -> Self {
        AdaptationState {
            cone: g,
            rod: gs,
            cone_bleach: 2e6 / (2e6 + g),
            rod_bleach: 0.04 / (0.04 + gs),
        }
    }

    /// One step of length `dt` seconds towards the stimulus (g, gs).
    pub fn step(&self, g: f64, gs: f64, dt: f64) -> Self {
        let mut s = *self;
        s.cone += (1.0 - (-dt / T0_CONES_S).exp()) * (g - s.cone);
        s.rod += (1.0 - (-dt / T0_RODS_S).exp()) * (gs - s.rod);
        s.cone_bleach = (s.cone_bleach + dt * (1.0 - s.cone_bleach) / 110.0
            - dt * g * s.cone_bleach / 2.2e8)
            .clamp(0.0, 1.0);
        s.rod_bleach = (s.rod_bleach + dt * (1.0 - s.rod_bleach) / 400.0
            - dt * gs * s.rod_bleach / 16.0)
            .clamp(0.0, 1.0);
        s
    }
}

/// Filter a sequence of (photopic, scotopic) adaptation luminances sampled every `dt`
/// seconds, starting adapted to the first one; one state per input.
pub fn adaptation_time_course(seq: &[(f64, f64)], dt: f64) -> Vec<AdaptationState> {
    let mut out = Vec::with_capacity(seq.len());
    let Some(&(g0, gs0)) = seq.first() else {
        return out;
    };
    let mut s = AdaptationState::steady(g0, gs0);
    out.push(s);
    for &(g, gs) in &seq[1..] {
        s = s.step(g, gs, dt);
        out.push(s);
    }
    out
}

/// How the world adaptation L_wa is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Adaptation {
    /// The paper: L_wa = ½ max(Y), L_wa,s = ½ max(V).
    HalfMax,
    /// The log average; L_wa,s = 2.5729·L_wa (grey's V/Y, our choice).
    LogAverage,
    /// Given L_wa (cd/m²); L_wa,s = 2.5729·L_wa (grey's V/Y, our choice).
    Given(f64),
    /// Given photopic and scotopic (e.g. from [`adaptation_time_course`]).
    GivenBoth(f64, f64),
}

/// Ferwerda 1996.
#[derive(Debug, Clone, Copy)]
pub struct Ferwerda96 {
    /// World adaptation.
    pub adaptation: Adaptation,
    /// `ms = ts(L_da)/ts(L_wa,s)` (HDR Toolbox, RenderPark) instead of `tp(L_da)/ts(L_wa,s)`.
    pub ms_ts: bool,
    /// Acuity blur at this many pixels per degree (`Some(0)`: default from a 50° field).
    pub acuity_pixels_per_degree: Option<f64>,
    /// Colour mode override (only `None`/ferwerda is accepted).
    pub colour_mode_override: Option<ColourMode>,
}

impl Default for Ferwerda96 {
    fn default() -> Self {
        Ferwerda96 {
            adaptation: Adaptation::HalfMax,
            ms_ts: false,
            acuity_pixels_per_degree: None,
            colour_mode_override: None,
        }
    }
}

impl ToneMapper for Ferwerda96 {
    fn name(&self) -> &'static str {
        "ferwerda96"
    }
    fn requires(&self) -> Requires {
        Requires::ABSOLUTE_UNITS_AND_DISPLAY
    }
    fn derive(&self, stats: &ImageStats, display: &Display) -> Result<Prepared> {
        // Standard error of L_wa: only for the log average (½ max has no delta-method SE).
        let se = match self.adaptation {
            Adaptation::LogAverage => stats.log_average_std_error,
            _ => None,
        };
        let (lwa, lwas) = match self.adaptation {
            Adaptation::HalfMax => (0.5 * stats.max_luminance, 0.5 * stats.max_scotopic),
            Adaptation::LogAverage => (
                stats.log_average,
                stats.log_average * crate::color::grey_scotopic_ratio(),
            ),
            Adaptation::Given(l) => {
                let l = positive(self.name(), "adaptation luminance", l)?;
                (l, l * crate::color::grey_scotopic_ratio())
            }
            Adaptation::GivenBoth(l, s) => (
                positive(self.name(), "adaptation luminance", l)?,
                positive(self.name(), "scotopic adaptation", s)?,
            ),
        };
        if !(lwa > 0.0 && lwas > 0.0) {
            return Err(Error::Config(
                "ferwerda96: adaptation luminance is 0".into(),
            ));
        }
        let ldmax = display.max_luminance_cd_m2;
        let lda = ldmax / 2.0;
        let mp_of = |l: f64| tp(lda) / tp(l);
        // L_wa,s moves with L_wa (a fixed ratio) whenever se is Some.
        let ratio_s = lwas / lwa;
        let ms_of = |l: f64| {
            if self.ms_ts {
                ts(lda) / ts(l * ratio_s)
            } else {
                tp(lda) / ts(l * ratio_s)
            }
        };
        let mp = mp_of(lwa);
        let ms = ms_of(lwa);
        let k = mesopic_k(lwa);
        let curve = Curve::Ferwerda { mp, ms, k, ldmax };
        let mode = self.colour_mode_override.unwrap_or(ColourMode::Ferwerda);
        let prepared = Prepared::checked(self.name(), mode, curve)?;
        let mut derived = vec![
            Derived::with_se("Lwa", lwa, "cd/m²", se),
            Derived::with_se(
                "Lwa_scotopic",
                lwas,
                "scotopic cd/m²",
                se.map(|s| s * ratio_s),
            ),
            Derived::new("Lda", lda, "cd/m²"),
            Derived::with_se("mp", mp, "1", delta_se(lwa, se, mp_of)),
            Derived::with_se("ms", ms, "1", delta_se(lwa, se, ms_of)),
            Derived::with_se("k", k, "1", delta_se(lwa, se, mesopic_k)),
        ];
        let mut blur = None;
        if let Some(ppd) = self.acuity_pixels_per_degree {
            let ppd = if ppd == 0.0 {
                default_pixels_per_degree(stats.width)
            } else {
                positive(self.name(), "pixels per degree", ppd)?
            };
            derived.push(Derived::new(
                "acuity",
                acuity_cycles_per_degree(lwa),
                "cycles/degree",
            ));
            derived.push(Derived::new("pixels_per_degree", ppd, "pixels/degree"));
            blur = acuity_sigma_pixels(lwa, ppd);
            derived.push(Derived::new("blur_sigma", blur.unwrap_or(0.0), "pixels"));
        }
        Ok(Prepared {
            blur_sigma_px: blur,
            ..prepared.with(
                json!({ "ldmax_cd_m2": ldmax, "adaptation": format!("{:?}", self.adaptation),
                        "ms_mode": if self.ms_ts { "ts" } else { "tp" }, "acuity_pixels_per_degree": self.acuity_pixels_per_degree }),
                derived,
            )
        })
    }
}
