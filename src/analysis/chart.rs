//! Speed against accuracy: render an spp ladder and a high-spp reference (cached), and
//! measure for each rung the render time and the error of the radiance image, of each
//! diffusor and of each operator's display image against the reference.

use super::{map_many, render_at};
use crate::image::RadianceImage;
use crate::scene::SceneDesc;
use crate::tonemap::Mapped;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What to render.
#[derive(Debug, Clone, Serialize)]
pub struct ChartSettings {
    /// The ladder of samples per pixel.
    pub spp: Vec<u32>,
    /// Samples per pixel of the reference.
    pub reference_spp: u32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Diffusor samples per pixel sample: a rung of `spp` meters with `spp × this` samples,
    /// so image and diffusors refine together.
    pub diffusor_factor: u32,
    /// Seed of the ladder renders (the reference uses a different one).
    pub seed: u64,
    /// Render threads (0 = all cores).
    pub threads: usize,
    /// Operators whose display error is measured.
    pub operators: Vec<String>,
}

/// A mean of per-pixel (or per-reading) values with its standard error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub std_error: f64,
}

/// One rung of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct Rung {
    /// Samples per pixel.
    pub spp: u32,
    /// Render wall time (image and diffusors, one pass), s.
    pub render_s: f64,
    /// Relative MSE of the luminance image, Σ(Y − Y_ref)² / ΣY_ref² (dimensionless).
    pub image_rel_mse: Estimate,
    /// Relative error |E − E_ref| / E_ref of each diffusor, by name (dimensionless).
    pub diffusor_rel_error: Vec<(String, Estimate)>,
    /// RMSE of the linear display values (all channels, 0..1 display units) against the
    /// reference mapped by the same operator, by operator.
    pub display_rmse: Vec<(String, Estimate)>,
}

/// The whole chart.
#[derive(Debug, Clone, Serialize)]
pub struct ChartResult {
    /// Scene file.
    pub scene: String,
    /// Settings.
    pub settings: ChartSettings,
    /// The reference's own expected relative MSE, Σ var(Y_ref) / ΣY_ref² (from its variance
    /// channel): errors near this floor are the reference's noise, not the rung's.
    pub reference_rel_mse_floor: f64,
    /// The reference's render time, s (0 if loaded from the cache and not recorded).
    pub reference_render_s: f64,
    /// Whether the reference came from the cache.
    pub reference_cached: bool,
    /// Path of the cached reference EXR.
    pub reference_path: PathBuf,
    /// The rungs, spp ascending.
    pub rungs: Vec<Rung>,
}

/// FNV-1a over `bytes`, continuing from `h` (the cache keys of references).
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Diffusor samples of the reference: at least 16× those of the largest ladder rung, so the
/// reference's own standard error (¼ of the rung's) does not set a floor under the measured
/// diffusor errors. Diffusors are cheap next to the image, so this costs little.
pub fn reference_diffusor_spp(settings: &ChartSettings) -> u32 {
    let max_spp = settings.spp.iter().copied().max().unwrap_or(1);
    let d = |spp: u32| spp.saturating_mul(settings.diffusor_factor).max(1);
    d(settings.reference_spp).max(d(max_spp).saturating_mul(16))
}

/// The cache file of the reference: `DIR/<stem>.reference-<key>.exr`, the key a hash of the
/// scene file's bytes and every setting that changes the reference's pixels.
pub fn reference_path(
    scene: &Path,
    settings: &ChartSettings,
    dir: &Path,
) -> crate::Result<PathBuf> {
    let bytes = std::fs::read(scene).map_err(|e| crate::Error::io(scene, e))?;
    let key = format!(
        "{}x{} spp {} dfac {} dref {} seed {} v2",
        settings.width,
        settings.height,
        settings.reference_spp,
        settings.diffusor_factor,
        reference_diffusor_spp(settings),
        reference_seed(settings.seed)
    );
    let h = fnv1a(key.as_bytes(), fnv1a(&bytes, 0xcbf29ce484222325));
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    Ok(dir.join(format!("{stem}.reference-{h:016x}.exr")))
}

// "5eed 0f 7e fe 7e 0ce": "seed of reference", grouped as words, not nibbles.
#[allow(clippy::unusual_byte_groupings)]
fn reference_seed(seed: u64) -> u64 {
    seed ^ 0x5eed_0f_7e_fe_7e_0ce
}

/// Relative MSE of luminance with its standard error (per-pixel squared errors treated as
/// independent draws).
fn rel_mse(test: &RadianceImage, reference: &RadianceImage) -> Estimate {
    let (yt, yr) = (test.luminance(), reference.luminance());
    let n = yt.len().max(1) as f64;
    let e2: Vec<f64> = yt
        .iter()
        .zip(&yr)
        .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
        .collect();
    let denom: f64 = yr.iter().map(|&b| (b as f64).powi(2)).sum();
    mean_ratio_estimate(&e2, denom / n)
}

/// mean(xs)/d with the standard error of the mean of xs divided by d.
fn mean_ratio_estimate(xs: &[f64], d: f64) -> Estimate {
    let s = super::Spread::of(xs);
    let n = xs.len().max(1) as f64;
    Estimate {
        value: s.mean / d,
        std_error: s.sd / n.sqrt() / d,
    }
}

fn display_rmse(test: &Mapped, reference: &Mapped) -> Estimate {
    let e2: Vec<f64> = test
        .display_linear
        .iter()
        .zip(&reference.display_linear)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] as f64 - b[k] as f64).powi(2)))
        .collect();
    let mse = mean_ratio_estimate(&e2, 1.0);
    let rmse = mse.value.sqrt();
    Estimate {
        value: rmse,
        std_error: if rmse > 0.0 {
            mse.std_error / (2.0 * rmse)
        } else {
            0.0
        },
    }
}

impl ChartSettings {
    /// Check the settings before any render: a non-empty ladder, every spp at least 1, and a
    /// reference at least 4× the largest rung.
    pub fn validate(&self) -> crate::Result<()> {
        if self.spp.is_empty() || self.spp.contains(&0) || self.reference_spp == 0 {
            return Err(crate::Error::Config(
                "chart needs a non-empty spp ladder and a reference spp, each at least 1".into(),
            ));
        }
        let max_spp = *self.spp.iter().max().unwrap_or(&1);
        if self.reference_spp < 4 * max_spp {
            return Err(crate::Error::Config(format!(
                "the reference spp ({}) must be at least 4 x the largest ladder spp ({max_spp}), or its own noise dominates the error",
                self.reference_spp
            )));
        }
        Ok(())
    }
}

/// Render (or load from `dir`) the reference, then the ladder. `progress(spp)` is called
/// before each render (`reference_spp` for the reference).
pub fn run(
    desc: &SceneDesc,
    scene: &Path,
    settings: &ChartSettings,
    dir: &Path,
    progress: &mut dyn FnMut(u32),
) -> crate::Result<ChartResult> {
    settings.validate()?;
    let dspp = |spp: u32| spp.saturating_mul(settings.diffusor_factor).max(1);
    let ref_path = reference_path(scene, settings, dir)?;
    let (reference, reference_cached, reference_render_s) = if ref_path.is_file() {
        (crate::image::exr::read(&ref_path)?, true, 0.0)
    } else {
        progress(settings.reference_spp);
        let out = render_at(
            desc,
            settings.width,
            settings.height,
            settings.reference_spp,
            reference_seed(settings.seed),
            reference_diffusor_spp(settings),
            settings.threads,
        )?;
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
        crate::image::exr::write(&ref_path, &out.image)?;
        (out.image, false, out.stats.render_s)
    };
    if (reference.width, reference.height) != (settings.width as usize, settings.height as usize) {
        return Err(crate::Error::Config(format!(
            "{}: cached reference is {}x{}, expected {}x{}; delete it",
            ref_path.display(),
            reference.width,
            reference.height,
            settings.width,
            settings.height
        )));
    }
    let yr = reference.luminance();
    let denom: f64 = yr.iter().map(|&b| (b as f64).powi(2)).sum();
    let reference_rel_mse_floor = match &reference.variance {
        Some(v) if denom > 0.0 => v.iter().map(|&x| x as f64).sum::<f64>() / denom,
        _ => 0.0,
    };
    let names: Vec<&str> = settings.operators.iter().map(String::as_str).collect();
    let ref_mapped: Vec<(String, Mapped)> = map_many(&reference, &names)?
        .into_iter()
        .filter_map(|(n, r)| r.ok().map(|m| (n, m)))
        .collect();
    let mut spp = settings.spp.clone();
    spp.sort_unstable();
    spp.dedup();
    let mut rungs = Vec::new();
    for &s in &spp {
        progress(s);
        let out = render_at(
            desc,
            settings.width,
            settings.height,
            s,
            settings.seed,
            dspp(s),
            settings.threads,
        )?;
        let diffusor_rel_error = out
            .diffusors
            .iter()
            .filter_map(|d| {
                let r = reference.meta.diffusors.iter().find(|r| r.name == d.name)?;
                (r.illuminance_lux > 0.0).then(|| {
                    (
                        d.name.clone(),
                        Estimate {
                            value: (d.illuminance_lux - r.illuminance_lux).abs()
                                / r.illuminance_lux,
                            std_error: d.std_error_lux.hypot(r.std_error_lux) / r.illuminance_lux,
                        },
                    )
                })
            })
            .collect();
        let mapped = map_many(&out.image, &names)?;
        let display_rmse = mapped
            .iter()
            .filter_map(|(n, r)| {
                let m = r.as_ref().ok()?;
                let (_, rm) = ref_mapped.iter().find(|(rn, _)| rn == n)?;
                Some((n.clone(), display_rmse(m, rm)))
            })
            .collect();
        rungs.push(Rung {
            spp: s,
            render_s: out.stats.render_s,
            image_rel_mse: rel_mse(&out.image, &reference),
            diffusor_rel_error,
            display_rmse,
        });
    }
    Ok(ChartResult {
        scene: scene.display().to_string(),
        settings: ChartSettings {
            spp,
            ..settings.clone()
        },
        reference_rel_mse_floor,
        reference_render_s,
        reference_cached,
        reference_path: ref_path,
        rungs,
    })
}

/// The time at which a curve of (time, error) points first reaches `target`, interpolated
/// linearly in log time and log error between the rungs that bracket it (None if it never
/// does; the first point's time if it starts below).
pub fn time_to_reach(points: &[(f64, f64)], target: f64) -> Option<f64> {
    let first = points.first()?;
    if first.1 <= target {
        return Some(first.0);
    }
    points.windows(2).find_map(|w| {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        (e1 <= target && e0 > target && t0 > 0.0 && t1 > 0.0 && e1 > 0.0).then(|| {
            let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            (t0.ln() + f * (t1.ln() - t0.ln())).exp()
        })
    })
}

impl ChartResult {
    /// (render time s, image relative MSE) per rung.
    pub fn image_curve(&self) -> Vec<(f64, f64)> {
        self.rungs
            .iter()
            .map(|r| (r.render_s, r.image_rel_mse.value))
            .collect()
    }

    /// The CSV: one row per rung and quantity, with units in the header.
    pub fn csv(&self) -> String {
        let mut s = String::from("spp,render_time_s,quantity,name,error,std_error,error_unit\n");
        for r in &self.rungs {
            s += &format!(
                "{},{:.6},image_rel_mse,luminance,{:.6e},{:.3e},ratio\n",
                r.spp, r.render_s, r.image_rel_mse.value, r.image_rel_mse.std_error
            );
            for (n, e) in &r.diffusor_rel_error {
                s += &format!(
                    "{},{:.6},diffusor_rel_error,{},{:.6e},{:.3e},ratio\n",
                    r.spp, r.render_s, n, e.value, e.std_error
                );
            }
            for (n, e) in &r.display_rmse {
                s += &format!(
                    "{},{:.6},display_rmse,{},{:.6e},{:.3e},display value (0..1)\n",
                    r.spp, r.render_s, n, e.value, e.std_error
                );
            }
        }
        s
    }

    /// (render time, value) of the estimate named `name` in each rung's list `of`.
    fn named_curve(
        &self,
        name: &str,
        of: impl Fn(&Rung) -> &[(String, Estimate)],
    ) -> Vec<(f64, f64)> {
        self.rungs
            .iter()
            .filter_map(|r| {
                let e = of(r).iter().find(|(m, _)| m == name)?;
                Some((r.render_s, e.1.value))
            })
            .collect()
    }

    /// Chart panels: image and diffusor errors (left), display errors per operator (right).
    pub fn panels(&self) -> Vec<super::plot::Panel> {
        use super::plot::{Panel, Series};
        let stem = Path::new(&self.scene)
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut left = vec![Series {
            label: "image: relative MSE of luminance".into(),
            points: self.image_curve(),
        }];
        let mut right = Vec::new();
        if let Some(r0) = self.rungs.first() {
            for (n, _) in &r0.diffusor_rel_error {
                left.push(Series {
                    label: format!("diffusor {n}: |E - E_ref| / E_ref"),
                    points: self.named_curve(n, |r| &r.diffusor_rel_error),
                });
            }
            for (n, _) in &r0.display_rmse {
                right.push(Series {
                    label: n.clone(),
                    points: self.named_curve(n, |r| &r.display_rmse),
                });
            }
        }
        vec![
            Panel {
                title: format!(
                    "{stem} {}x{}: radiance and diffusors vs {} spp reference",
                    self.settings.width, self.settings.height, self.settings.reference_spp
                ),
                x_label: "render time (s)".into(),
                y_label: "relative error (ratio; image: relative MSE)".into(),
                series: left,
                guide: Some((0.01, "1 % image relative MSE".into())),
            },
            Panel {
                title: format!("{stem}: display image error per operator"),
                x_label: "render time (s)".into(),
                y_label: "RMSE of display values (display units 0..1)".into(),
                series: right,
                guide: None,
            },
        ]
    }
}
