//! Time to error for two or more render settings (guiding off and on, say): each setting's
//! spp ladder over a few seeds against that setting's own long reference, as relative MSE
//! of luminance per pixel against render time, with the time each needs to reach a common
//! error. The renders themselves are the caller's (the CLI runs `tonemeter render`).

use super::chart::{time_to_reach, Estimate};
use super::plot::{Panel, Series};
use crate::image::RadianceImage;
use serde::Serialize;

/// The floor under a reference pixel's luminance in [`rel_mse_per_pixel`], as a fraction of
/// the reference's mean luminance: without it the darkest pixels' relative errors dominate.
pub const DARK_FLOOR: f64 = 0.01;

/// Relative MSE of luminance per pixel, mean over pixels of (Y − R)² / (R² + ε²) with
/// ε = [`DARK_FLOOR`] × mean R (dimensionless). Images must be the same size.
pub fn rel_mse_per_pixel(test: &RadianceImage, reference: &RadianceImage) -> crate::Result<f64> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(crate::Error::Config(format!(
            "image is {}x{}, its reference {}x{}",
            test.width, test.height, reference.width, reference.height
        )));
    }
    let (yt, yr) = (test.luminance(), reference.luminance());
    let n = yr.len().max(1) as f64;
    let eps = DARK_FLOOR * yr.iter().map(|&r| r as f64).sum::<f64>() / n;
    let sum: f64 = yt
        .iter()
        .zip(&yr)
        .map(|(&y, &r)| {
            let (y, r) = (y as f64, r as f64);
            (y - r).powi(2) / (r * r + eps * eps)
        })
        .sum();
    Ok(sum / n)
}

/// One rung of one setting: the mean over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Rung {
    /// Samples per pixel.
    pub spp: u32,
    /// Render time (mean over the seeds), s.
    pub render_s: f64,
    /// Relative MSE of luminance per pixel (mean over the seeds, with its standard error),
    /// the reference's own share removed (see [`Curve::push`]).
    pub rel_mse: Estimate,
}

/// One setting's curve.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    /// The setting's label.
    pub label: String,
    /// The render flags of the setting.
    pub flags: Vec<String>,
    /// Samples per pixel of its reference.
    pub reference_spp: u32,
    /// The rungs, spp ascending.
    pub rungs: Vec<Rung>,
}

impl Curve {
    /// Add a rung from its seeds' (render time s, relative MSE) pairs. The reference is an
    /// independent estimate whose variance is spp / reference_spp of the rung's, so the
    /// measured error is divided by 1 + spp / reference_spp to leave the rung's own.
    pub fn push(&mut self, spp: u32, seeds: &[(f64, f64)]) {
        let k = seeds.len().max(1) as f64;
        let share = 1.0 + spp as f64 / self.reference_spp.max(1) as f64;
        let errs: Vec<f64> = seeds.iter().map(|s| s.1 / share).collect();
        let spread = super::Spread::of(&errs);
        self.rungs.push(Rung {
            spp,
            render_s: seeds.iter().map(|s| s.0).sum::<f64>() / k,
            rel_mse: Estimate {
                value: spread.mean,
                std_error: spread.sd / k.sqrt(),
            },
        });
    }

    /// (render time s, relative MSE) per rung.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.rungs
            .iter()
            .map(|r| (r.render_s, r.rel_mse.value))
            .collect()
    }
}

/// All settings' curves of one scene.
#[derive(Debug, Clone, Serialize)]
pub struct TimeToError {
    /// Scene file.
    pub scene: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Seeds per rung.
    pub seeds: u32,
    /// The curves, in the order given.
    pub curves: Vec<Curve>,
}

impl TimeToError {
    /// The common error target: the largest of the curves' errors at their top rung, so that
    /// every curve reaches it.
    pub fn target(&self) -> Option<f64> {
        self.curves
            .iter()
            .filter_map(|c| c.rungs.last().map(|r| r.rel_mse.value))
            .reduce(f64::max)
    }

    /// Each curve's time to the target (None where it does not reach it), s.
    pub fn times_to_target(&self) -> Vec<(String, Option<f64>)> {
        let target = self.target().unwrap_or(0.0);
        self.curves
            .iter()
            .map(|c| (c.label.clone(), time_to_reach(&c.points(), target)))
            .collect()
    }

    /// The CSV: one row per setting and rung, units in the header.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "setting,flags,spp,seeds,render_time_s,rel_mse_per_pixel,std_error,reference_spp\n",
        );
        for c in &self.curves {
            for r in &c.rungs {
                s += &format!(
                    "{},\"{}\",{},{},{:.6},{:.6e},{:.3e},{}\n",
                    c.label,
                    c.flags.join(" ").replace('"', "'"),
                    r.spp,
                    self.seeds,
                    r.render_s,
                    r.rel_mse.value,
                    r.rel_mse.std_error,
                    c.reference_spp
                );
            }
        }
        s
    }

    /// One panel: relative MSE against render time, a curve per setting, the target as a
    /// guide line.
    pub fn panel(&self, stem: &str) -> Panel {
        Panel {
            title: format!(
                "{stem} {}x{}: time to error, {} seeds, each against its own reference",
                self.width, self.height, self.seeds
            ),
            x_label: "render time (s)".into(),
            y_label: "relative MSE of luminance per pixel (ratio)".into(),
            series: self
                .curves
                .iter()
                .map(|c| Series {
                    label: format!("{} ({})", c.label, c.flags.join(" ")),
                    points: c.points(),
                })
                .collect(),
            guide: self.target().map(|t| (t, format!("common target {t:.3e}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: usize, h: usize, v: f32) -> RadianceImage {
        let mut img = RadianceImage::new(w, h);
        img.rgb = vec![[v; 3]; w * h];
        img
    }

    #[test]
    fn rel_mse_per_pixel_is_the_squared_relative_difference() {
        // Y of grey (v, v, v) is v: 1.1 against 1.0 is a relative error of 0.1 per pixel,
        // and ε = 0.01 adds 1e-4 to the denominator.
        let e = rel_mse_per_pixel(&flat(4, 3, 1.1), &flat(4, 3, 1.0)).unwrap();
        let expected = 0.01 / (1.0 + 1e-4);
        assert!((e - expected).abs() < 1e-5 * expected, "{e} vs {expected}");
        assert!(rel_mse_per_pixel(&flat(4, 3, 1.0), &flat(3, 4, 1.0)).is_err());
    }

    #[test]
    fn the_reference_share_comes_off_and_the_target_is_the_worst_top_rung() {
        let curve = |label: &str, e: f64| {
            let mut c = Curve {
                label: label.into(),
                flags: vec![],
                reference_spp: 16,
                rungs: vec![],
            };
            c.push(
                1,
                &[(1.0, 2.0 * e * 17.0 / 16.0), (1.0, 2.0 * e * 17.0 / 16.0)],
            );
            c.push(4, &[(4.0, e * 20.0 / 16.0), (4.0, e * 20.0 / 16.0)]);
            c
        };
        let t = TimeToError {
            scene: "s".into(),
            width: 1,
            height: 1,
            seeds: 2,
            curves: vec![curve("a", 0.1), curve("b", 0.2)],
        };
        assert!((t.curves[0].rungs[1].rel_mse.value - 0.1).abs() < 1e-12);
        assert_eq!(t.target(), Some(0.2));
        let times = t.times_to_target();
        // "b" reaches 0.2 at its top rung (4 s); "a" falls from 0.2 at 1 s, so reaches it there.
        assert!((times[1].1.unwrap() - 4.0).abs() < 1e-9);
        assert!((times[0].1.unwrap() - 1.0).abs() < 1e-9);
    }
}
