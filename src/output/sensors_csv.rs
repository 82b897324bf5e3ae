//! `<stem>.sensors.csv`: every sensor point of a render, one row each, with its set, its
//! position and normal, its plane coordinates (grids) and its reading.

use std::fmt::Write as _;
use std::path::Path;

use crate::render::SensorSetOutput;

/// The header row; every column with a unit names it.
pub const HEADER: &str =
    "name,grid,index,x_m,y_m,z_m,nx,ny,nz,u_m,v_m,illuminance_lux,std_error_lux,samples";

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The CSV text for `sets`.
pub fn render(sets: &[SensorSetOutput]) -> String {
    let mut out = String::from(HEADER);
    out.push('\n');
    for set in sets {
        for (i, r) in set.readings.iter().enumerate() {
            let [x, y, z] = r.position;
            let [nx, ny, nz] = r.normal;
            let (u, v) = match &set.grid {
                Some(g) => {
                    let [u, v] = g.plane_coords(i);
                    (format!("{u}"), format!("{v}"))
                }
                None => (String::new(), String::new()),
            };
            let _ = writeln!(
                out,
                "{},{},{i},{x},{y},{z},{nx},{ny},{nz},{u},{v},{},{},{}",
                field(&r.name),
                field(&set.name),
                r.illuminance_lux,
                r.std_error_lux,
                r.samples
            );
        }
    }
    out
}

/// Write [`render`]'s text to `path` atomically.
pub fn write(path: &Path, sets: &[SensorSetOutput]) -> crate::Result<()> {
    crate::io::write_atomic(path, render(sets).as_bytes())
}
