//! Statistical comparison of a test render with a reference, after Mitsuba 3's
//! `src/render/tests/test_renders.py`.
//!
//! The first two tests work on luminance Y, each at level `alpha`:
//!
//! 1. **Per-pixel z-test** (Mitsuba's): z = (t − r) / sqrt(var_t + var_r), where var_t and
//!    var_r are the variances of the two pixel mean estimates. A pixel fails if its
//!    two-sided p-value `erfc(|z|/√2)` is below the Šidák-corrected level
//!    `1 − (1 − alpha)^(1/N)` (N = pixel count). Equivalently |z| exceeds the matching
//!    quantile, which is how it is evaluated. Pixels with var_t + var_r = 0 fail iff
//!    |t − r| > 1e-6·max(|t|, |r|). Pixels whose z is NaN (NaN input) fail. The image passes
//!    this test if the failing fraction is at most `max_fail_fraction` (default 0.0025:
//!    Mitsuba's "99.75 % of pixels pass").
//! 2. **Image-level mean test**: per-pixel Šidák misses small uniform shifts, so the mean
//!    difference D = Σ(t − r)/N is divided by its standard error sqrt(Σ(var_t + var_r))/N
//!    and compared, two-sided, with the uncorrected level `alpha`.
//!
//! 3. **Colour test** ([`ChannelTest`]): luminance alone passes an object recoloured at equal
//!    luminance, so the same two tests also run on each of R, G and B with each channel's
//!    own variance (the `variance.R/G/B` channels tonemeter writes, or the RGB of a
//!    Mitsuba-style reference variance image). The per-pixel test is Šidák-corrected over
//!    the 3N (pixel, channel) pairs and passes if at most `max_fail_fraction` of them fail;
//!    the image-level mean test is Šidák-corrected over the three channels. Without
//!    per-channel variances on both sides the colour test cannot run: the report says why
//!    (`channel_test_skipped`) and the verdict rests on luminance alone.
//!
//! The comparison passes only if every test that ran passed. The p-values use [`erfc`],
//! implemented here (series below 2, continued fraction above) to about 1e-13 relative
//! accuracy.

use std::path::Path;

use crate::image::{RadianceImage, Units};
use crate::{Error, Result};

/// Settings of [`compare`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareOptions {
    /// Significance level of both tests (per-pixel one is Šidák-corrected). Default 0.01.
    pub alpha: f64,
    /// Largest fraction of failing pixels that still passes. Default 0.0025.
    pub max_fail_fraction: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            alpha: 0.01,
            max_fail_fraction: 0.0025,
        }
    }
}

/// The outcome of [`compare`]. Serialises (without the per-pixel buffers) to the
/// `--json` report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CompareReport {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Units of both images.
    pub units: Units,
    /// Mean luminance of the test image (cd/m² when absolute).
    pub mean_luminance_test: f64,
    /// Mean luminance of the reference (cd/m² when absolute).
    pub mean_luminance_ref: f64,
    /// mean_luminance_test / mean_luminance_ref (ratio).
    pub mean_luminance_ratio: f64,
    /// Mean over pixels of (t − r)² / (r² + ε) on luminance (ratio).
    pub relative_mse: f64,
    /// The ε of `relative_mse`: 1e-2 · mean_luminance_ref² (1e-30 if that is 0), (cd/m²)².
    pub relative_mse_epsilon: f64,
    /// Mean of |t − r| on luminance (cd/m² when absolute).
    pub mean_abs_error: f64,
    /// Significance level.
    pub alpha: f64,
    /// Šidák-corrected per-pixel level 1 − (1 − alpha)^(1/N).
    pub pixel_alpha: f64,
    /// |z| above which a pixel fails (the two-sided quantile of `pixel_alpha`).
    pub pixel_z_threshold: f64,
    /// Number of failing pixels.
    pub failed_pixels: usize,
    /// failed_pixels / N (fraction).
    pub fail_fraction: f64,
    /// Allowed fail fraction.
    pub max_fail_fraction: f64,
    /// Pixels whose test or reference value or variance is NaN/inf (they count as failed).
    pub invalid_pixels: usize,
    /// Whether the per-pixel test passed.
    pub pixel_test_passed: bool,
    /// Mean luminance difference Σ(t − r)/N (cd/m² when absolute).
    pub mean_difference: f64,
    /// Standard error of `mean_difference`, sqrt(Σ(var_t + var_r))/N.
    pub mean_difference_std_error: f64,
    /// mean_difference / its standard error.
    pub image_z: f64,
    /// Two-sided p-value of `image_z`.
    pub image_p_value: f64,
    /// |z| above which the image-level test fails (quantile of `alpha`).
    pub image_z_threshold: f64,
    /// Whether the image-level mean test passed.
    pub image_test_passed: bool,
    /// The colour test (None when it could not run; see `channel_test_skipped`).
    pub channel_test: Option<ChannelTest>,
    /// Why the colour test did not run.
    pub channel_test_skipped: Option<String>,
    /// Every test that ran passed.
    pub passed: bool,
    /// Per-pixel signed z-scores, row-major (±inf for a zero-variance mismatch).
    #[serde(skip)]
    pub pixel_z: Vec<f32>,
    /// Per-pixel failure flags, row-major.
    #[serde(skip)]
    pub pixel_failed: Vec<bool>,
}

/// Channel names of [`ChannelTest`]'s arrays.
pub const CHANNEL_NAMES: [&str; 3] = ["R", "G", "B"];

/// The colour test of [`compare`]: the per-pixel and the image-level tests on each of R, G
/// and B. Arrays are per channel, in [`CHANNEL_NAMES`] order; values in the images' units.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelTest {
    /// Šidák-corrected level per (pixel, channel) pair, 1 − (1 − alpha)^(1/(3N)).
    pub pixel_alpha: f64,
    /// |z| above which a (pixel, channel) pair fails.
    pub pixel_z_threshold: f64,
    /// Failing pixels per channel (NaN input counts as failing).
    pub failed_pixels: [usize; 3],
    /// Failing (pixel, channel) pairs / 3N (fraction).
    pub fail_fraction: f64,
    /// Whether the per-pixel test passed (fail fraction at most `max_fail_fraction`).
    pub pixel_test_passed: bool,
    /// Mean difference Σ(t − r)/N per channel.
    pub mean_difference: [f64; 3],
    /// Standard error of `mean_difference` per channel.
    pub mean_difference_std_error: [f64; 3],
    /// mean_difference / its standard error, per channel.
    pub image_z: [f64; 3],
    /// Two-sided p-value of each `image_z`.
    pub image_p_value: [f64; 3],
    /// Šidák-corrected level per channel of the mean test, 1 − (1 − alpha)^(1/3).
    pub image_alpha: f64,
    /// |z| above which a channel's mean test fails.
    pub image_z_threshold: f64,
    /// Whether every channel's mean test passed.
    pub image_test_passed: bool,
    /// Both passed.
    pub passed: bool,
}

/// The z of a difference `d` with variance `var` (the per-pixel rule of the module docs:
/// zero variance fails iff |d| > 1e-6·`scale`; NaN input gives NaN).
fn z_score(d: f64, var: f64, scale: f64) -> f64 {
    if !(d.is_finite() && var.is_finite() && var >= 0.0) {
        f64::NAN
    } else if var > 0.0 {
        d / var.sqrt()
    } else if d.abs() <= 1e-6 * scale {
        0.0
    } else {
        d.signum() * f64::INFINITY
    }
}

/// The colour test on per-channel values and variances (see the module docs).
fn channel_test(
    test: &[[f32; 3]],
    test_var: &[[f32; 3]],
    reference: &[[f32; 3]],
    ref_var: &[[f32; 3]],
    opts: &CompareOptions,
) -> ChannelTest {
    let n = test.len();
    let pixel_alpha = sidak_alpha(opts.alpha, 3 * n);
    let pixel_z_threshold = two_sided_z_threshold(pixel_alpha);
    let image_alpha = sidak_alpha(opts.alpha, 3);
    let image_z_threshold = two_sided_z_threshold(image_alpha);
    let (mut failed, mut sum_d, mut sum_var, mut sum_t, mut sum_r) =
        ([0usize; 3], [0f64; 3], [0f64; 3], [0f64; 3], [0f64; 3]);
    for i in 0..n {
        for c in 0..3 {
            let (t, r) = (test[i][c] as f64, reference[i][c] as f64);
            let var = test_var[i][c] as f64 + ref_var[i][c] as f64;
            let z = z_score(t - r, var, t.abs().max(r.abs()));
            failed[c] += !(z.abs() <= pixel_z_threshold) as usize;
            sum_d[c] += t - r;
            sum_var[c] += var;
            sum_t[c] += t;
            sum_r[c] += r;
        }
    }
    let nf = n as f64;
    let mean_difference = sum_d.map(|d| d / nf);
    let mean_difference_std_error = sum_var.map(|v| v.max(0.0).sqrt() / nf);
    let image_z: [f64; 3] = [0, 1, 2].map(|c| {
        z_score(
            mean_difference[c],
            mean_difference_std_error[c].powi(2),
            (sum_t[c] / nf).abs().max((sum_r[c] / nf).abs()),
        )
    });
    let fail_fraction = failed.iter().sum::<usize>() as f64 / (3.0 * nf);
    let pixel_test_passed = fail_fraction <= opts.max_fail_fraction;
    let image_test_passed = image_z.iter().all(|z| z.abs() <= image_z_threshold);
    ChannelTest {
        pixel_alpha,
        pixel_z_threshold,
        failed_pixels: failed,
        fail_fraction,
        pixel_test_passed,
        mean_difference,
        mean_difference_std_error,
        image_z,
        image_p_value: image_z.map(two_sided_p),
        image_alpha,
        image_z_threshold,
        image_test_passed,
        passed: pixel_test_passed && image_test_passed,
    }
}

/// Complementary error function erfc(x) in f64, relative error about 1e-13.
///
/// |x| < 2: 1 − erf(x) with erf's Maclaurin series (cancellation costs at most e⁴ ≈ 55×
/// the f64 epsilon). |x| ≥ 2: the continued fraction
/// erfc x = e^(−x²)/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …)))), 80 terms, evaluated
/// backwards. Negative x: erfc(−x) = 2 − erfc(x).
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    const FRAC_1_SQRT_PI: f64 = 0.564_189_583_547_756_3;
    if x < 2.0 {
        // erf x = 2/√π Σ (−1)^n x^(2n+1) / (n! (2n+1))
        let x2 = x * x;
        let (mut term, mut sum) = (x, x);
        for n in 1..200 {
            term *= -x2 / n as f64;
            let add = term / (2 * n + 1) as f64;
            sum += add;
            if add.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        1.0 - 2.0 * FRAC_1_SQRT_PI * sum
    } else {
        if x > 27.3 {
            return 0.0; // below f64's smallest subnormal
        }
        let mut t = x;
        for n in (1..=80).rev() {
            t = x + (n as f64 * 0.5) / t;
        }
        (-x * x).exp() * FRAC_1_SQRT_PI / t
    }
}

/// Two-sided normal p-value of a z-score: P(|Z| ≥ |z|) = erfc(|z|/√2).
pub fn two_sided_p(z: f64) -> f64 {
    erfc(z.abs() / std::f64::consts::SQRT_2)
}

/// The |z| whose two-sided p-value is `p` (0 < p ≤ 1), by bisection on [`two_sided_p`].
pub fn two_sided_z_threshold(p: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 38.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if two_sided_p(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Šidák-corrected per-test level for `n` tests: 1 − (1 − alpha)^(1/n), computed without
/// cancellation.
pub fn sidak_alpha(alpha: f64, n: usize) -> f64 {
    -((-alpha).ln_1p() / n as f64).exp_m1()
}

fn check_size(what: &str, img: &RadianceImage, reference: &RadianceImage) -> Result<()> {
    if (img.width, img.height) != (reference.width, reference.height) {
        return Err(Error::Config(format!(
            "resolution differs: {what} is {}×{}, the reference is {}×{}",
            img.width, img.height, reference.width, reference.height
        )));
    }
    Ok(())
}

/// Compare `test` with `reference` (see the module docs for the tests).
///
/// The test variance is `test.variance`. The reference variance is, in this order: the
/// `variance` channel of `reference_variance`, else the luminance of `reference_variance`
/// (a Mitsuba-style variance EXR), else `reference.variance`. Errors: different
/// resolutions, a missing variance, different units, invalid options.
pub fn compare(
    test: &RadianceImage,
    reference: &RadianceImage,
    reference_variance: Option<&RadianceImage>,
    opts: &CompareOptions,
) -> Result<CompareReport> {
    if !(opts.alpha > 0.0 && opts.alpha < 1.0) {
        return Err(Error::Config(format!(
            "alpha must be in (0, 1), got {}",
            opts.alpha
        )));
    }
    if !(0.0..=1.0).contains(&opts.max_fail_fraction) {
        return Err(Error::Config(format!(
            "max fail fraction must be in [0, 1], got {}",
            opts.max_fail_fraction
        )));
    }
    check_size("the test image", test, reference)?;
    let n = test.width * test.height;
    if n == 0 {
        return Err(Error::Config("cannot compare empty images".into()));
    }
    if test.meta.units != reference.meta.units {
        return Err(Error::Config(format!(
            "units differ: the test image is {}, the reference is {}",
            test.meta.units, reference.meta.units
        )));
    }
    let var_t = test.variance.as_ref().ok_or_else(|| {
        Error::Config("the test image has no variance channel (needed for the z-test)".into())
    })?;
    let var_r: Vec<f32> = match reference_variance {
        Some(v) => {
            check_size("the reference variance image", v, reference)?;
            v.variance.clone().unwrap_or_else(|| v.luminance())
        }
        None => reference.variance.clone().ok_or_else(|| {
            Error::Config("the reference has no variance channel and no separate reference variance was given".into())
        })?,
    };
    // Per-channel variances: the test's own; the reference's from a Mitsuba-style variance
    // image (its RGB) or the reference's own channels.
    let ref_channel_var: Option<Vec<[f32; 3]>> = match reference_variance {
        Some(v) if v.variance.is_none() => Some(v.rgb.clone()),
        Some(v) => v.channel_variance.clone(),
        None => reference.channel_variance.clone(),
    };
    let channel_var = match (&test.channel_variance, &ref_channel_var) {
        (Some(t), Some(r)) => Ok((t, r)),
        (None, _) => Err("the test image has no per-channel variance (variance.R/G/B)"),
        (_, None) => Err(if reference_variance.is_some() {
            "the reference variance image has no per-channel variance (variance.R/G/B)"
        } else {
            "the reference has no per-channel variance (variance.R/G/B)"
        }),
    };
    for (what, len) in [
        ("test rgb", test.rgb.len()),
        ("test variance", var_t.len()),
        ("reference rgb", reference.rgb.len()),
        ("reference variance", var_r.len()),
    ] {
        if len != n {
            return Err(Error::Config(format!(
                "{what} buffer has {len} values for {n} pixels"
            )));
        }
    }
    if let Ok((t, r)) = channel_var {
        for (what, len) in [
            ("test per-channel variance", t.len()),
            ("reference per-channel variance", r.len()),
        ] {
            if len != n {
                return Err(Error::Config(format!(
                    "{what} buffer has {len} values for {n} pixels"
                )));
            }
        }
    }

    let (yt, yr) = (test.luminance(), reference.luminance());
    let pixel_alpha = sidak_alpha(opts.alpha, n);
    let pixel_z_threshold = two_sided_z_threshold(pixel_alpha);
    let image_z_threshold = two_sided_z_threshold(opts.alpha);

    // Sequential f64 sums: the result does not depend on thread count.
    let (mut sum_t, mut sum_r, mut sum_abs, mut sum_d, mut sum_var) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    let mut pixel_z = Vec::with_capacity(n);
    let mut pixel_failed = Vec::with_capacity(n);
    let (mut failed, mut invalid) = (0usize, 0usize);
    for i in 0..n {
        let (t, r) = (yt[i] as f64, yr[i] as f64);
        let var = var_t[i] as f64 + var_r[i] as f64;
        sum_t += t;
        sum_r += r;
        sum_abs += (t - r).abs();
        sum_d += t - r;
        sum_var += var;
        let z = z_score(t - r, var, t.abs().max(r.abs()));
        let fail = !(z.abs() <= pixel_z_threshold); // NaN input fails
        invalid += z.is_nan() as usize;
        failed += fail as usize;
        pixel_z.push(z as f32);
        pixel_failed.push(fail);
    }
    let nf = n as f64;
    let (mean_t, mean_r) = (sum_t / nf, sum_r / nf);
    let eps = {
        let e = 1e-2 * mean_r * mean_r;
        if e > 0.0 {
            e
        } else {
            1e-30
        }
    };
    let relative_mse = (0..n)
        .map(|i| (yt[i] as f64 - yr[i] as f64).powi(2) / ((yr[i] as f64).powi(2) + eps))
        .sum::<f64>()
        / nf;

    let mean_difference = sum_d / nf;
    let se = sum_var.max(0.0).sqrt() / nf;
    let image_z = z_score(mean_difference, se * se, mean_t.abs().max(mean_r.abs()));
    let image_test_passed = image_z.abs() <= image_z_threshold; // NaN fails
    let fail_fraction = failed as f64 / nf;
    let pixel_test_passed = fail_fraction <= opts.max_fail_fraction;
    let (channel_test, channel_test_skipped) = match channel_var {
        Ok((t, r)) => (
            Some(channel_test(&test.rgb, t, &reference.rgb, r, opts)),
            None,
        ),
        Err(why) => (None, Some(format!("{why}: colours were not compared"))),
    };
    let channels_passed = channel_test.as_ref().is_none_or(|c| c.passed);
    Ok(CompareReport {
        width: test.width,
        height: test.height,
        units: test.meta.units,
        mean_luminance_test: mean_t,
        mean_luminance_ref: mean_r,
        mean_luminance_ratio: mean_t / mean_r,
        relative_mse,
        relative_mse_epsilon: eps,
        mean_abs_error: sum_abs / nf,
        alpha: opts.alpha,
        pixel_alpha,
        pixel_z_threshold,
        failed_pixels: failed,
        fail_fraction,
        max_fail_fraction: opts.max_fail_fraction,
        invalid_pixels: invalid,
        pixel_test_passed,
        mean_difference,
        mean_difference_std_error: se,
        image_z,
        image_p_value: two_sided_p(image_z),
        image_z_threshold,
        image_test_passed,
        channel_test,
        channel_test_skipped,
        passed: pixel_test_passed && image_test_passed && channels_passed,
        pixel_z,
        pixel_failed,
    })
}

/// |z| at which the diff colour map saturates.
pub const DIFF_Z_SATURATION: f32 = 5.0;

/// The false-colour diff image of a report as 8-bit RGB, row-major: signed z per pixel,
/// blue (test darker) → white (z = 0) → red (test brighter), saturating at
/// |z| = [`DIFF_Z_SATURATION`]. Failing pixels are highlighted: yellow where the test is
/// brighter, cyan where it is darker, magenta where the input is invalid (NaN).
pub fn diff_rgb8(report: &CompareReport) -> Vec<[u8; 3]> {
    report
        .pixel_z
        .iter()
        .zip(&report.pixel_failed)
        .map(|(&z, &failed)| {
            if z.is_nan() {
                [255, 0, 255]
            } else if failed {
                if z > 0.0 {
                    [255, 230, 0]
                } else {
                    [0, 230, 255]
                }
            } else {
                let t = (z / DIFF_Z_SATURATION).clamp(-1.0, 1.0);
                let fade = (255.0 * (1.0 - t.abs())).round() as u8;
                if t >= 0.0 {
                    [255, fade, fade]
                } else {
                    [fade, fade, 255]
                }
            }
        })
        .collect()
}

/// Write [`diff_rgb8`] of `report` as an 8-bit PNG, atomically.
pub fn write_diff_png(path: &Path, report: &CompareReport) -> Result<()> {
    let (w, h) = (u32::try_from(report.width), u32::try_from(report.height));
    let (Ok(w), Ok(h)) = (w, h) else {
        return Err(Error::image(path, "image too large for PNG"));
    };
    let buf: Vec<u8> = diff_rgb8(report).into_iter().flatten().collect();
    let img = image::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| Error::image(path, "diff buffer size mismatch"))?;
    crate::io::write_atomic_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::image(path, format!("cannot write PNG: {e}")))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erfc_matches_reference_values() {
        // Values from Python 3 math.erfc (libm, accurate to about 1 ulp).
        let cases = [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (1.999, 0.004_698_443_348_629_488),
            (2.0, 0.004_677_734_981_047_266),
            (3.0, 2.209_049_699_858_544e-5),
            (5.0, 1.537_459_794_428_035e-12),
            (10.0, 2.088_487_583_762_545e-45),
            (-1.0, 1.842_700_792_949_715),
        ];
        for (x, want) in cases {
            let got = erfc(x);
            assert!(
                ((got - want) / want).abs() < 1e-11,
                "erfc({x}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn thresholds() {
        assert!((two_sided_z_threshold(0.01) - 2.575_829_303_548_9).abs() < 1e-9);
        assert!((two_sided_z_threshold(0.05) - 1.959_963_984_540_054).abs() < 1e-9);
        let a = sidak_alpha(0.01, 4096);
        assert!((1.0 - (1.0 - a).powi(4096) - 0.01).abs() < 1e-12);
    }
}
