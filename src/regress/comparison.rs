//! The statistical comparison of two renders of a case: the image by [`compare::compare`]
//! (luminance and colour; a reference without per-channel variances fails),
//! the diffusor readings by Šidák-corrected z-tests, the tone mapping values by relative
//! tolerance.

use std::collections::BTreeMap;

use super::{RegressOptions, Rendered};
use crate::compare::{self, CompareReport};
use crate::image::DiffusorReading;
use crate::Result;

/// One diffusor's test against its reference reading.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiffusorCheck {
    /// Name.
    pub name: String,
    /// Test E, lux.
    pub test_lux: f64,
    /// Standard error of the test E, lux (the reading's own).
    pub test_std_error_lux: f64,
    /// Standard error of the test E used in z, lux: the larger of the reading's own and the
    /// reference's scaled to the test's sample count (see [`compare_diffusors`]).
    pub test_std_error_used_lux: f64,
    /// Reference E, lux.
    pub ref_lux: f64,
    /// Standard error of the reference E, lux.
    pub ref_std_error_lux: f64,
    /// (E_t − E_r) / sqrt(se_t² + se_r²) with se_t the one used; ±inf for a zero-error
    /// mismatch, NaN for NaN input.
    pub z: f64,
    /// |z| above the threshold (or NaN).
    pub failed: bool,
}

/// The diffusor part of a comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DiffusorReport {
    /// Per reading present in both, in reference order.
    pub checks: Vec<DiffusorCheck>,
    /// Readings in the reference only.
    pub missing: Vec<String>,
    /// Readings in the test only.
    pub extra: Vec<String>,
    /// Šidák-corrected level per reading.
    pub reading_alpha: f64,
    /// |z| above which a reading fails.
    pub z_threshold: f64,
    /// The largest |z| (None without readings).
    pub worst_abs_z: Option<f64>,
    /// No reading failed, none missing or extra.
    pub passed: bool,
}

/// z-test every diffusor reading of `test` against `reference` (matched by name), with a
/// Šidák correction at level `alpha` over the readings.
///
/// The test's standard error is the larger of its own and the reference's scaled by
/// √(reference samples / test samples). A reading whose samples are heavy-tailed (light
/// reaching the probe only by rare paths, such as the default scene's floor_centre seeing
/// the ceiling light in the glossy metal sphere) underestimates its own error at the test's
/// budget, while the reference's, from many more samples of the same estimator, sees the
/// tail: without the scaled error such a reading gave false alarms.
pub fn compare_diffusors(
    test: &[DiffusorReading],
    reference: &[DiffusorReading],
    alpha: f64,
) -> DiffusorReport {
    let find = |set: &[DiffusorReading], name: &str| set.iter().position(|r| r.name == name);
    let missing: Vec<String> = reference
        .iter()
        .filter(|r| find(test, &r.name).is_none())
        .map(|r| r.name.clone())
        .collect();
    let extra: Vec<String> = test
        .iter()
        .filter(|r| find(reference, &r.name).is_none())
        .map(|r| r.name.clone())
        .collect();
    let n = reference.len().max(1);
    let reading_alpha = compare::sidak_alpha(alpha, n);
    let z_threshold = compare::two_sided_z_threshold(reading_alpha);
    let checks: Vec<DiffusorCheck> = reference
        .iter()
        .filter_map(|r| find(test, &r.name).map(|i| (&test[i], r)))
        .map(|(t, r)| {
            let d = t.illuminance_lux - r.illuminance_lux;
            let scaled_ref = if t.samples > 0 && r.samples > 0 {
                r.std_error_lux * (r.samples as f64 / t.samples as f64).sqrt()
            } else {
                0.0
            };
            let se_test = t.std_error_lux.max(scaled_ref);
            let se = se_test.hypot(r.std_error_lux);
            let z = if se > 0.0 {
                d / se
            } else if d.abs() <= 1e-9 * t.illuminance_lux.abs().max(r.illuminance_lux.abs()) {
                0.0
            } else {
                d.signum() * f64::INFINITY
            };
            DiffusorCheck {
                name: r.name.clone(),
                test_lux: t.illuminance_lux,
                test_std_error_lux: t.std_error_lux,
                test_std_error_used_lux: se_test,
                ref_lux: r.illuminance_lux,
                ref_std_error_lux: r.std_error_lux,
                z,
                failed: !(z.abs() <= z_threshold),
            }
        })
        .collect();
    let worst_abs_z = checks
        .iter()
        .map(|c| {
            if c.z.is_nan() {
                f64::INFINITY
            } else {
                c.z.abs()
            }
        })
        .reduce(f64::max);
    let passed = missing.is_empty() && extra.is_empty() && checks.iter().all(|c| !c.failed);
    DiffusorReport {
        checks,
        missing,
        extra,
        reading_alpha,
        z_threshold,
        worst_abs_z,
        passed,
    }
}

/// One tone mapping value against its reference.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TonemapCheck {
    /// Operator name.
    pub operator: String,
    /// Key inside the operator (e.g. `scalefactor`).
    pub key: String,
    /// Test value.
    pub test: Option<f64>,
    /// Reference value.
    pub reference: Option<f64>,
    /// |t − r| / |r| (fraction; inf if one side is missing).
    pub rel_diff: f64,
    /// Above the tolerance or missing on one side.
    pub failed: bool,
}

/// The tone mapping part of a comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TonemapReport {
    /// Every key of either side.
    pub checks: Vec<TonemapCheck>,
    /// Relative tolerance (fraction).
    pub rel_tol: f64,
    /// No check failed.
    pub passed: bool,
}

/// Compare tone mapping values by relative tolerance (every key of either side).
pub fn compare_tonemap(
    test: &BTreeMap<String, BTreeMap<String, f64>>,
    reference: &BTreeMap<String, BTreeMap<String, f64>>,
    rel_tol: f64,
) -> TonemapReport {
    let mut keys = std::collections::BTreeSet::new();
    for side in [test, reference] {
        for (op, kv) in side {
            for k in kv.keys() {
                keys.insert((op.clone(), k.clone()));
            }
        }
    }
    let get = |side: &BTreeMap<String, BTreeMap<String, f64>>, op: &str, k: &str| {
        side.get(op).and_then(|kv| kv.get(k)).copied()
    };
    let checks: Vec<TonemapCheck> = keys
        .into_iter()
        .map(|(op, key)| {
            let (t, r) = (get(test, &op, &key), get(reference, &op, &key));
            let rel_diff = match (t, r) {
                (Some(t), Some(r)) if t == r => 0.0,
                (Some(t), Some(r)) => (t - r).abs() / r.abs(),
                _ => f64::INFINITY,
            };
            TonemapCheck {
                operator: op,
                key,
                test: t,
                reference: r,
                rel_diff,
                failed: !(rel_diff <= rel_tol),
            }
        })
        .collect();
    let passed = checks.iter().all(|c| !c.failed);
    TonemapReport {
        checks,
        rel_tol,
        passed,
    }
}

/// A full comparison of one render with another (image, diffusors, tone mapping).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Comparison {
    /// The image z-tests (luminance and colour) and metrics.
    pub image: CompareReport,
    /// The diffusor z-tests.
    pub diffusors: DiffusorReport,
    /// The tone mapping values.
    pub tonemap: TonemapReport,
    /// All three passed.
    pub passed: bool,
}

/// Compare `test` with `reference`.
pub fn compare_rendered(
    test: &Rendered,
    reference: &Rendered,
    opts: &RegressOptions,
) -> Result<Comparison> {
    let image = compare::compare(&test.image, &reference.image, None, &opts.compare)?;
    let diffusors = compare_diffusors(
        &test.data.diffusors,
        &reference.data.diffusors,
        opts.compare.alpha,
    );
    let tonemap = compare_tonemap(
        &test.data.tonemap,
        &reference.data.tonemap,
        opts.tonemap_rel_tol,
    );
    // A reference without per-channel variances (written before the colour test existed)
    // fails: it could not see a recoloured object. `--update` writes them.
    let passed = image.passed && image.channel_test.is_some() && diffusors.passed && tonemap.passed;
    Ok(Comparison {
        image,
        diffusors,
        tonemap,
        passed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(name: &str, e: f64, se: f64) -> DiffusorReading {
        DiffusorReading::for_test(name, e, se)
    }

    #[test]
    fn diffusor_z_uses_both_errors_and_sidak() {
        let r = compare_diffusors(
            &[reading("a", 103.0, 1.0), reading("b", 50.0, 0.0)],
            &[reading("a", 100.0, 1.0), reading("b", 50.0, 0.0)],
            0.01,
        );
        assert!((r.checks[0].z - 3.0 / 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(r.checks[1].z, 0.0);
        assert!((r.reading_alpha - compare::sidak_alpha(0.01, 2)).abs() < 1e-15);
        assert!(r.passed, "z = 2.12 is below the Šidák threshold 2.81");
        let r = compare_diffusors(
            &[reading("a", 105.0, 1.0)],
            &[reading("a", 100.0, 1.0)],
            0.01,
        );
        assert!(!r.passed && r.checks[0].failed, "z = 3.54 fails");
        let r = compare_diffusors(&[reading("x", 1.0, 1.0)], &[reading("a", 1.0, 1.0)], 0.01);
        assert!(!r.passed);
        assert_eq!((r.missing.len(), r.extra.len()), (1, 1));
    }

    #[test]
    fn test_error_is_at_least_the_scaled_reference_error() {
        // The reference took 16× the samples: its error 1.0 predicts 4.0 at the test's
        // budget, larger than the test's own 1.5 (a heavy tail the test did not sample).
        let mut reference = reading("a", 100.0, 1.0);
        reference.samples = 1600;
        let r = compare_diffusors(&[reading("a", 110.0, 1.5)], &[reference.clone()], 0.01);
        assert_eq!(r.checks[0].test_std_error_used_lux, 4.0);
        assert!((r.checks[0].z - 10.0 / 17f64.sqrt()).abs() < 1e-12);
        assert!(
            r.passed,
            "z = 2.43 passes; with the test's own error it was 5.55"
        );
        // A test whose own error is larger keeps it.
        let r = compare_diffusors(&[reading("a", 110.0, 9.0)], &[reference], 0.01);
        assert_eq!(r.checks[0].test_std_error_used_lux, 9.0);
    }

    #[test]
    fn tonemap_values_by_relative_tolerance() {
        let m = |v: f64| {
            BTreeMap::from([("ward94".to_string(), BTreeMap::from([("m".to_string(), v)]))])
        };
        assert!(compare_tonemap(&m(1.01), &m(1.0), 0.02).passed);
        assert!(!compare_tonemap(&m(1.03), &m(1.0), 0.02).passed);
        assert!(!compare_tonemap(&BTreeMap::new(), &m(1.0), 0.02).passed);
    }
}
