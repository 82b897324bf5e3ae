//! Where the sun is: NOAA's solar-position algorithm (the equations of its Solar Calculator
//! and of its spreadsheet `NOAA_Solar_Calculations_day.xls`, after Meeus, *Astronomical
//! Algorithms*), from a civil date and local time, the time zone and the place, to the
//! apparent (refraction-corrected) elevation and the azimuth clockwise from north.

/// A civil date and local clock time at a place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct When {
    /// Year, month (1–12) and day (1–31).
    pub date: (i32, u32, u32),
    /// Local clock time in hours since midnight (12.5 = 12:30).
    pub hours: f64,
    /// The time zone, hours east of UTC (Central European Time +1, US Mountain −7).
    pub timezone_h: f64,
    /// Latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
}

/// The sun as seen from a place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunAngles {
    /// Apparent elevation above the horizon, degrees (with NOAA's refraction correction).
    pub elevation_deg: f64,
    /// Azimuth clockwise from north, degrees in [0, 360).
    pub azimuth_deg: f64,
}

impl SunAngles {
    /// The unit direction towards the sun in tonemeter's world axes: +Y up, −Z north, +X
    /// east.
    pub fn direction(&self) -> [f32; 3] {
        let (el, az) = (
            self.elevation_deg.to_radians(),
            self.azimuth_deg.to_radians(),
        );
        [
            (az.sin() * el.cos()) as f32,
            el.sin() as f32,
            (-az.cos() * el.cos()) as f32,
        ]
    }

    /// The angles of a unit direction towards the sun (+Y up, −Z north, +X east).
    pub fn of_direction(d: [f32; 3]) -> SunAngles {
        let [x, y, z] = d.map(|c| c as f64);
        SunAngles {
            elevation_deg: y.clamp(-1.0, 1.0).asin().to_degrees(),
            azimuth_deg: x.atan2(-z).to_degrees().rem_euclid(360.0),
        }
    }
}

/// The Julian day of a civil date at 0 h UT (Meeus, chapter 7; Gregorian calendar).
fn julian_day(year: i32, month: u32, day: u32) -> f64 {
    let (y, m) = if month <= 2 {
        (year - 1, month + 12)
    } else {
        (year, month)
    };
    let a = (y as f64 / 100.0).floor();
    let b = 2.0 - a + (a / 4.0).floor();
    (365.25 * (y as f64 + 4716.0)).floor() + (30.6001 * (m as f64 + 1.0)).floor() + day as f64 + b
        - 1524.5
}

/// NOAA's refraction correction (degrees) for a true elevation `e` (degrees).
fn refraction_deg(e: f64) -> f64 {
    let t = e.to_radians().tan();
    let arcsec = if e > 85.0 {
        0.0
    } else if e > 5.0 {
        58.1 / t - 0.07 / t.powi(3) + 0.000086 / t.powi(5)
    } else if e > -0.575 {
        1735.0 + e * (-518.2 + e * (103.4 + e * (-12.79 + e * 0.711)))
    } else {
        -20.772 / t
    };
    arcsec / 3600.0
}

/// The sun's apparent elevation and azimuth at `w`.
pub fn sun_angles(w: &When) -> SunAngles {
    let (sin, cos) = (|d: f64| d.to_radians().sin(), |d: f64| d.to_radians().cos());
    let day_fraction = w.hours / 24.0;
    let jd = julian_day(w.date.0, w.date.1, w.date.2) + day_fraction - w.timezone_h / 24.0;
    let t = (jd - 2451545.0) / 36525.0;
    let l0 = (280.46646 + t * (36000.76983 + t * 0.0003032)).rem_euclid(360.0);
    let m = 357.52911 + t * (35999.05029 - 0.0001537 * t);
    let e = 0.016708634 - t * (0.000042037 + 0.0000001267 * t);
    let c = sin(m) * (1.914602 - t * (0.004817 + 0.000014 * t))
        + sin(2.0 * m) * (0.019993 - 0.000101 * t)
        + sin(3.0 * m) * 0.000289;
    let omega = 125.04 - 1934.136 * t;
    let apparent_long = l0 + c - 0.00569 - 0.00478 * sin(omega);
    let mean_obliquity =
        23.0 + (26.0 + (21.448 - t * (46.815 + t * (0.00059 - t * 0.001813))) / 60.0) / 60.0;
    let obliquity = mean_obliquity + 0.00256 * cos(omega);
    let declination = (sin(obliquity) * sin(apparent_long)).asin();
    let y = (obliquity.to_radians() / 2.0).tan().powi(2);
    let (l0r, mr) = (l0.to_radians(), m.to_radians());
    let eq_of_time_min = 4.0
        * (y * (2.0 * l0r).sin() - 2.0 * e * mr.sin() + 4.0 * e * y * mr.sin() * (2.0 * l0r).cos()
            - 0.5 * y * y * (4.0 * l0r).sin()
            - 1.25 * e * e * (2.0 * mr).sin())
        .to_degrees();
    let true_solar_min = (day_fraction * 1440.0 + eq_of_time_min + 4.0 * w.longitude_deg
        - 60.0 * w.timezone_h)
        .rem_euclid(1440.0);
    let hour_angle = if true_solar_min / 4.0 < 0.0 {
        true_solar_min / 4.0 + 180.0
    } else {
        true_solar_min / 4.0 - 180.0
    };
    let lat = w.latitude_deg.to_radians();
    let cos_zenith = (lat.sin() * declination.sin()
        + lat.cos() * declination.cos() * hour_angle.to_radians().cos())
    .clamp(-1.0, 1.0);
    let zenith = cos_zenith.acos();
    let elevation = 90.0 - zenith.to_degrees();
    let cos_az = ((lat.sin() * zenith.cos() - declination.sin()) / (lat.cos() * zenith.sin()))
        .clamp(-1.0, 1.0);
    let a = cos_az.acos().to_degrees();
    let azimuth = if hour_angle > 0.0 {
        (a + 180.0).rem_euclid(360.0)
    } else {
        (540.0 - a).rem_euclid(360.0)
    };
    SunAngles {
        elevation_deg: elevation + refraction_deg(elevation),
        azimuth_deg: azimuth,
    }
}

/// A date `YYYY-MM-DD` as (year, month, day), checked against the calendar.
pub fn parse_date(s: &str) -> Result<(i32, u32, u32), String> {
    let bad = || format!("date {s:?} is not a date YYYY-MM-DD");
    let mut it = s.trim().splitn(3, '-');
    let (Some(y), Some(m), Some(d)) = (it.next(), it.next(), it.next()) else {
        return Err(bad());
    };
    let (y, m, d): (i32, u32, u32) = (
        y.parse().map_err(|_| bad())?,
        m.parse().map_err(|_| bad())?,
        d.parse().map_err(|_| bad())?,
    );
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return Err(format!("date {s:?}: month {m} is not 1–12")),
    };
    if !(1..=days).contains(&d) {
        return Err(format!("date {s:?}: day {d} is not in 1–{days}"));
    }
    Ok((y, m, d))
}

/// A clock time `HH:MM` or `HH:MM:SS` as hours since midnight.
pub fn parse_time(s: &str) -> Result<f64, String> {
    let bad = || format!("time {s:?} is not a clock time HH:MM or HH:MM:SS");
    let parts: Vec<&str> = s.trim().split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(bad());
    }
    let h: u32 = parts[0].parse().map_err(|_| bad())?;
    let m: u32 = parts[1].parse().map_err(|_| bad())?;
    let sec: f64 = match parts.get(2) {
        Some(p) => p.parse().map_err(|_| bad())?,
        None => 0.0,
    };
    if h > 23 || m > 59 || !(0.0..60.0).contains(&sec) {
        return Err(bad());
    }
    Ok(h as f64 + m as f64 / 60.0 + sec / 3600.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published outputs of NOAA's spreadsheet `NOAA_Solar_Calculations_day.xls` (columns
    /// "Solar Elevation corrected for atm refraction" and "Solar Azimuth Angle (deg cw from
    /// N)"), as saved in the pysunNOAA project's tests (tests/test_noaa.py): Boulder-like
    /// 40° N, 105° W, UTC−6 on 2010-06-21, and 37.4219444° N, 122.0795833° W, UTC−8 on
    /// 2023-09-21.
    const NOAA: [((i32, u32, u32), &str, f64, f64, f64, f64, f64); 6] = [
        (
            (2010, 6, 21),
            "00:06",
            -6.0,
            40.0,
            -105.0,
            -25.2334819743467,
            345.86910228316,
        ),
        (
            (2010, 6, 21),
            "01:06",
            -6.0,
            40.0,
            -105.0,
            -26.5422164325894,
            1.09867118388445,
        ),
        (
            (2023, 9, 21),
            "05:33",
            -8.0,
            37.4219444444444,
            -122.079583333333,
            -5.17796026715717,
            85.1264242410581,
        ),
        (
            (2023, 9, 21),
            "05:35",
            -8.0,
            37.4219444444444,
            -122.079583333333,
            -4.77728643338201,
            85.4336534862891,
        ),
        (
            (2010, 6, 21),
            "13:00",
            -6.0,
            40.0,
            -105.0,
            73.4384793439627,
            178.533230037882,
        ),
        (
            (2010, 6, 21),
            "09:00",
            -6.0,
            40.0,
            -105.0,
            37.0589536901349,
            89.0079648832434,
        ),
    ];

    #[test]
    fn matches_noaa_spreadsheet_to_a_tenth_of_a_degree() {
        for (date, time, tz, lat, lon, el, az) in NOAA {
            let s = sun_angles(&When {
                date,
                hours: parse_time(time).unwrap(),
                timezone_h: tz,
                latitude_deg: lat,
                longitude_deg: lon,
            });
            eprintln!(
                "{date:?} {time}: {:.6}° {:.6}° (NOAA {el}° {az}°)",
                s.elevation_deg, s.azimuth_deg
            );
            assert!(
                (s.elevation_deg - el).abs() < 0.1,
                "{date:?} {time} elevation"
            );
            let daz = (s.azimuth_deg - az + 540.0).rem_euclid(360.0) - 180.0;
            assert!(daz.abs() < 0.1, "{date:?} {time} azimuth");
        }
    }

    #[test]
    fn direction_axes() {
        let east = SunAngles {
            elevation_deg: 0.0,
            azimuth_deg: 90.0,
        };
        let d = east.direction();
        assert!((d[0] - 1.0).abs() < 1e-6 && d[1].abs() < 1e-6 && d[2].abs() < 1e-6);
        let back = SunAngles::of_direction(
            SunAngles {
                elevation_deg: 30.0,
                azimuth_deg: 200.0,
            }
            .direction(),
        );
        assert!((back.elevation_deg - 30.0).abs() < 1e-4);
        assert!((back.azimuth_deg - 200.0).abs() < 1e-4);
    }

    #[test]
    fn bad_dates_and_times() {
        assert!(parse_date("2023-02-29").is_err());
        assert!(parse_date("2024-02-29").is_ok());
        assert!(parse_date("21.06.2025").is_err());
        assert!(parse_time("24:00").is_err());
        assert_eq!(parse_time("12:30").unwrap(), 12.5);
    }
}
