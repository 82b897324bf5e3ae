//! The light meter's public face: metering with any renderer — the estimator trait, the
//! closure adapter and the metering functions, re-exported on purpose from the sensor that
//! the render pass uses ([`crate::render`]'s `sensor::meter`), with the random numbers
//! their estimators draw — and the readings afterwards: their median, and reading them
//! back from a file (`tonemap --diffusors`).

pub use crate::render::sampler::{Sampler, Stream};
pub use crate::render::sensor::meter::{
    meter, meter_one, IrradianceEstimator, MeterBudget, RaySource, BATCH,
};

use crate::image::DiffusorReading;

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
    let e: Vec<f64> = readings.iter().map(|r| r.illuminance_lux).collect();
    crate::tonemap::stats::median(&e)
}

#[cfg(test)]
mod tests {
    use super::*;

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
