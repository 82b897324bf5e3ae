//! The figures a lighting study reads off a sensor grid (EN 12464-1's): the least, mean
//! and greatest illuminance and the uniformities U₀ = E_min / Ē and E_min / E_max, each
//! with a standard error propagated from the points' own (the delta method; the points are
//! independent, each metered with its own random streams).
//!
//! E_min's and E_max's standard errors are those of the point where the minimum (maximum)
//! was read. That is the error of that point's reading, not of the minimum over the grid as
//! a random variable: where several points read nearly the same least value, the noisy
//! minimum is biased low by up to about one standard error, which this does not include.

use serde::Serialize;

use crate::image::DiffusorReading;

/// A Monte Carlo estimate and its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Its standard error, same units.
    pub std_error: f64,
}

/// The summary of one sensor grid or point file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridSummary {
    /// Number of points.
    pub points: usize,
    /// Least illuminance, lux (the standard error of the point that read it).
    #[serde(rename = "E_min_lux")]
    pub e_min_lux: Estimate,
    /// Mean illuminance Ē over the points, lux.
    #[serde(rename = "E_mean_lux")]
    pub e_mean_lux: Estimate,
    /// Greatest illuminance, lux (the standard error of the point that read it).
    #[serde(rename = "E_max_lux")]
    pub e_max_lux: Estimate,
    /// U₀ = E_min / Ē (dimensionless; null when Ē is 0).
    #[serde(rename = "U0")]
    pub u0: Option<Estimate>,
    /// E_min / E_max (dimensionless; null when E_max is 0).
    #[serde(rename = "E_min_over_E_max")]
    pub min_over_max: Option<Estimate>,
    /// The point that read E_min.
    pub min_point: String,
    /// The point that read E_max.
    pub max_point: String,
}

/// The summary of `readings`; `None` when there are none.
pub fn summarise(readings: &[DiffusorReading]) -> Option<GridSummary> {
    let first = readings.first()?;
    let n = readings.len() as f64;
    let (mut lo, mut hi) = (first, first);
    for r in readings {
        if r.illuminance_lux < lo.illuminance_lux {
            lo = r;
        }
        if r.illuminance_lux > hi.illuminance_lux {
            hi = r;
        }
    }
    let mean = readings.iter().map(|r| r.illuminance_lux).sum::<f64>() / n;
    let var_mean = readings
        .iter()
        .map(|r| r.std_error_lux.powi(2))
        .sum::<f64>()
        / (n * n);
    let (e_min, var_min) = (lo.illuminance_lux, lo.std_error_lux.powi(2));
    let (e_max, var_max) = (hi.illuminance_lux, hi.std_error_lux.powi(2));
    // U₀ = E_a / Ē with Ē = (E_a + Σ_others) / N, so cov(E_a, Ē) = var(E_a) / N.
    let u0 = (mean > 0.0).then(|| {
        let r = e_min / mean;
        let rel_var = if e_min > 0.0 {
            var_min / (e_min * e_min) + var_mean / (mean * mean)
                - 2.0 * var_min / (n * e_min * mean)
        } else {
            // r = 0: the linear term alone, d(E_a/Ē)/dE_a = 1/Ē.
            0.0
        };
        let var = if e_min > 0.0 {
            r * r * rel_var.max(0.0)
        } else {
            var_min / (mean * mean)
        };
        Estimate {
            value: r,
            std_error: var.sqrt(),
        }
    });
    let min_over_max = (e_max > 0.0).then(|| {
        let r = e_min / e_max;
        let var = if std::ptr::eq(lo, hi) {
            0.0
        } else if e_min > 0.0 {
            r * r * (var_min / (e_min * e_min) + var_max / (e_max * e_max))
        } else {
            var_min / (e_max * e_max)
        };
        Estimate {
            value: r,
            std_error: var.sqrt(),
        }
    });
    Some(GridSummary {
        points: readings.len(),
        e_min_lux: Estimate {
            value: e_min,
            std_error: var_min.sqrt(),
        },
        e_mean_lux: Estimate {
            value: mean,
            std_error: var_mean.sqrt(),
        },
        e_max_lux: Estimate {
            value: e_max,
            std_error: var_max.sqrt(),
        },
        u0,
        min_over_max,
        min_point: lo.name.clone(),
        max_point: hi.name.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(name: &str, e: f64, se: f64) -> DiffusorReading {
        DiffusorReading::for_test(name, e, se)
    }

    /// The delta-method errors against a Monte Carlo over the points' own normal errors.
    #[test]
    fn propagated_errors_match_a_simulation() {
        let pts = [(100.0, 2.0), (150.0, 3.0), (200.0, 4.0), (400.0, 5.0)];
        let rs: Vec<DiffusorReading> = pts.iter().map(|&(e, s)| reading("p", e, s)).collect();
        let s = summarise(&rs).unwrap();
        assert_eq!(s.e_min_lux.value, 100.0);
        assert_eq!(s.e_mean_lux.value, 212.5);
        // Simulate with the argmin and argmax fixed (their points are well separated).
        let mut rng =
            crate::render::sampler::Sampler::new(3, crate::render::sampler::Stream::Pixel(0), 0);
        let mut gauss = || {
            let (u, v) = rng.next_2d();
            let u = (u as f64).max(1e-12);
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v as f64).cos()
        };
        let (mut u0s, mut mms) = (Vec::new(), Vec::new());
        for _ in 0..200_000 {
            let e: Vec<f64> = pts.iter().map(|&(e, s)| e + s * gauss()).collect();
            let m = e.iter().sum::<f64>() / 4.0;
            u0s.push(e[0] / m);
            mms.push(e[0] / e[3]);
        }
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        let (u0, mm) = (s.u0.unwrap(), s.min_over_max.unwrap());
        assert!(
            (u0.std_error / sd(&u0s) - 1.0).abs() < 0.02,
            "{u0:?} {}",
            sd(&u0s)
        );
        assert!(
            (mm.std_error / sd(&mms) - 1.0).abs() < 0.02,
            "{mm:?} {}",
            sd(&mms)
        );
    }

    #[test]
    fn one_point_and_dark_grids() {
        let s = summarise(&[reading("a", 5.0, 1.0)]).unwrap();
        assert_eq!(s.min_over_max.unwrap().std_error, 0.0);
        assert_eq!(s.u0.unwrap().value, 1.0);
        let s = summarise(&[reading("a", 0.0, 0.0), reading("b", 0.0, 0.0)]).unwrap();
        assert_eq!((s.u0, s.min_over_max), (None, None));
        assert!(summarise(&[]).is_none());
    }
}
