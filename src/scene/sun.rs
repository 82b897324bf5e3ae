//! The `[sun]` table (sidecar or `--sun`): where the sun is — from a date, a local time, the
//! time zone and the place by [`super::sun_position`], or given as angles or a direction — and
//! its direct normal illuminance, given or from a simple clear-sky model.

use super::names::did_you_mean;
use super::sun_position::{parse_date, parse_time, sun_angles, SunAngles, When};

/// The keys a `[sun]` table may have.
pub const KEYS: [&str; 11] = [
    "name",
    "date",
    "time",
    "timezone",
    "latitude",
    "longitude",
    "elevation_deg",
    "azimuth_deg",
    "direction",
    "direct_normal_illuminance_lux",
    "color",
];

/// Extraterrestrial solar illuminance of the clear-sky model, lux.
pub const EXTRATERRESTRIAL_LUX: f64 = 127_500.0;
/// Atmospheric extinction coefficient of the clear-sky model (clear air).
pub const CLEAR_SKY_EXTINCTION: f64 = 0.21;

/// The clear-sky model's direct normal illuminance at solar elevation `elevation_deg`: the
/// exponential attenuation of the IES daylight-availability model,
/// E_dn = E_xt · exp(−c · m) with E_xt = 127.5 klx, c = 0.21 and the air mass m = 1/sin h.
/// Zero with the sun at or below the horizon.
pub fn clear_sky_normal_illuminance_lux(elevation_deg: f64) -> f64 {
    let s = elevation_deg.to_radians().sin();
    if s <= 0.0 {
        0.0
    } else {
        EXTRATERRESTRIAL_LUX * (-CLEAR_SKY_EXTINCTION / s).exp()
    }
}

/// A `[sun]` table read.
#[derive(Debug, Clone)]
pub struct SunSpec {
    /// Name for messages and the report.
    pub name: String,
    /// Where the sun is.
    pub angles: SunAngles,
    /// Unit direction towards the sun (+Y up, −Z north, +X east).
    pub to_sun: [f32; 3],
    /// Direct normal illuminance, lux (given, or the clear-sky model's).
    pub normal_illuminance_lux: f64,
    /// Whether the illuminance came from the clear-sky model.
    pub modelled: bool,
    /// Colour (linear RGB, scaled to the illuminance).
    pub color: Option<[f32; 3]>,
    /// How the position was given, for messages: `2025-06-21 12:00 UTC+2 at 48.14° N 11.58° E`.
    pub given_as: String,
}

fn number(t: &toml::Table, key: &str) -> Result<Option<f64>, String> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::Float(v)) if v.is_finite() => Ok(Some(*v)),
        Some(toml::Value::Integer(v)) => Ok(Some(*v as f64)),
        Some(v) => Err(format!("sun.{key} must be a finite number, got {v}")),
    }
}

fn string<'a>(t: &'a toml::Table, key: &str) -> Result<Option<&'a str>, String> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(format!("sun.{key} must be a string, got {v}")),
    }
}

fn triple(t: &toml::Table, key: &str) -> Result<Option<[f64; 3]>, String> {
    let Some(v) = t.get(key) else {
        return Ok(None);
    };
    let bad = || format!("sun.{key} must be an array of three numbers, got {v}");
    let a = v.as_array().ok_or_else(bad)?;
    if a.len() != 3 {
        return Err(bad());
    }
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = match x {
            toml::Value::Float(f) if f.is_finite() => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => return Err(bad()),
        };
    }
    Ok(Some(out))
}

/// Read a `[sun]` table: exactly one way of placing the sun (`date` + `time` + `timezone` +
/// `latitude` + `longitude`; `elevation_deg` + `azimuth_deg`; or `direction`, the way the
/// light travels), and optionally `direct_normal_illuminance_lux`, `color` and `name`.
pub fn read(t: &toml::Table) -> Result<SunSpec, String> {
    for k in t.keys() {
        if !KEYS.contains(&k.as_str()) {
            return Err(format!(
                "sun.{k} is not a [sun] key{}",
                did_you_mean(k, &KEYS)
            ));
        }
    }
    let has = |k: &str| t.contains_key(k);
    let by_time = ["date", "time", "timezone", "latitude", "longitude"];
    let by_angles = ["elevation_deg", "azimuth_deg"];
    let ways = [
        by_time.iter().any(|k| has(k)),
        by_angles.iter().any(|k| has(k)),
        has("direction"),
    ];
    if ways.iter().filter(|&&w| w).count() != 1 {
        return Err(
            "[sun] needs exactly one of: date, time, timezone, latitude and longitude; \
                    elevation_deg and azimuth_deg; or direction"
                .to_string(),
        );
    }
    let (angles, given_as) = if ways[0] {
        if let Some(missing) = by_time.iter().find(|k| !has(k)) {
            return Err(format!(
                "[sun] placed by date and time also needs {missing} (date, time, timezone, \
                 latitude, longitude)"
            ));
        }
        let date_s = string(t, "date")?.ok_or("sun.date must be a string \"YYYY-MM-DD\"")?;
        let time_s = string(t, "time")?.ok_or("sun.time must be a string \"HH:MM\"")?;
        let date = parse_date(date_s).map_err(|e| format!("sun.{e}"))?;
        let hours = parse_time(time_s).map_err(|e| format!("sun.{e}"))?;
        let tz = number(t, "timezone")?.unwrap_or(0.0);
        let lat = number(t, "latitude")?.unwrap_or(0.0);
        let lon = number(t, "longitude")?.unwrap_or(0.0);
        if !(-14.0..=14.0).contains(&tz) {
            return Err(format!(
                "sun.timezone must be hours east of UTC in −14…14, got {tz}"
            ));
        }
        if !(-90.0..=90.0).contains(&lat) {
            return Err(format!("sun.latitude must be in −90…90 degrees, got {lat}"));
        }
        if !(-180.0..=180.0).contains(&lon) {
            return Err(format!(
                "sun.longitude must be in −180…180 degrees (east positive), got {lon}"
            ));
        }
        let angles = sun_angles(&When {
            date,
            hours,
            timezone_h: tz,
            latitude_deg: lat,
            longitude_deg: lon,
        });
        let (ns, ew) = (
            if lat >= 0.0 { 'N' } else { 'S' },
            if lon >= 0.0 { 'E' } else { 'W' },
        );
        (
            angles,
            format!(
                "{date_s} {time_s} UTC{tz:+} at {:.4}° {ns} {:.4}° {ew}",
                lat.abs(),
                lon.abs()
            ),
        )
    } else if ways[1] {
        let (Some(el), Some(az)) = (number(t, "elevation_deg")?, number(t, "azimuth_deg")?) else {
            return Err("[sun] placed by angles needs both elevation_deg and azimuth_deg".into());
        };
        if !(-90.0..=90.0).contains(&el) {
            return Err(format!("sun.elevation_deg must be in −90…90, got {el}"));
        }
        let angles = SunAngles {
            elevation_deg: el,
            azimuth_deg: az.rem_euclid(360.0),
        };
        (angles, format!("elevation {el}°, azimuth {az}°"))
    } else {
        let d = triple(t, "direction")?.unwrap_or_default();
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if len == 0.0 {
            return Err("sun.direction must not be zero".into());
        }
        let to_sun = d.map(|c| (-c / len) as f32);
        (SunAngles::of_direction(to_sun), format!("direction {d:?}"))
    };
    let to_sun = angles.direction();
    let (normal_illuminance_lux, modelled) = match number(t, "direct_normal_illuminance_lux")? {
        Some(e) if e >= 0.0 => (e, false),
        Some(e) => {
            return Err(format!(
                "sun.direct_normal_illuminance_lux must be non-negative, got {e}"
            ))
        }
        None => (clear_sky_normal_illuminance_lux(angles.elevation_deg), true),
    };
    let color = match triple(t, "color")? {
        Some(c) if c.iter().all(|&x| x >= 0.0) && c.iter().any(|&x| x > 0.0) => {
            Some(c.map(|x| x as f32))
        }
        Some(_) => return Err("sun.color must be non-negative and not black".into()),
        None => None,
    };
    let name = string(t, "name")?.unwrap_or("sun").to_string();
    Ok(SunSpec {
        name,
        angles,
        to_sun,
        normal_illuminance_lux,
        modelled,
        color,
        given_as,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clear_sky_model() {
        // At the zenith the air mass is 1: 127.5 klx · e^−0.21.
        let e = clear_sky_normal_illuminance_lux(90.0);
        assert!((e - 127_500.0 * (-0.21f64).exp()).abs() < 1e-6);
        assert_eq!(clear_sky_normal_illuminance_lux(-1.0), 0.0);
    }
}
