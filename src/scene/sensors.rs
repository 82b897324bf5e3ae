//! Sensor sets: many diffusors at once, as a lighting study places them — a regular grid
//! over a rectangle (sidecar `[[grid]]`, glTF node `extras.diffusor_grid`, `--grid`) or a
//! list of points read from a file (`--sensors`, the `rtrace -I` layout or a CSV) — and the
//! rule that puts a grid's points at the centres of its cells.
//!
//! The placement rule is EN 12464-1's: the rectangle, inset by `margin` on every side, is
//! divided into `nu × nv` equal cells, and one point sits at the centre of each cell. With
//! `spacing` s, n = ⌈L / s⌉ along a side of (inset) length L, so the actual spacing L / n is
//! at most s; with `counts` n is given. Point (i, j) (i along u, j along v) is at
//! `origin + û (margin + (i + ½) L_u / nu) + v̂ (margin + (j + ½) L_v / nv) + n̂ height`,
//! and its index in the set is `j · nu + i`.

use glam::{Mat4, Vec3};
use serde::Deserialize;

use super::names::hint;
use super::{Diffusor, DiffusorSource};

/// Most points one sensor set may have.
pub const MAX_SENSOR_POINTS: usize = 1_000_000;

/// How a grid divides its rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GridCells {
    /// Cells no wider than this, metres (the count per side is rounded up).
    Spacing(f32),
    /// This many cells along u and along v.
    Counts(u32, u32),
}

/// A grid as a file or the command line gives it, in world space and metres.
#[derive(Debug, Clone)]
pub struct GridSpec {
    /// The grid's name (its points are `<name>_<i>_<j>`).
    pub name: String,
    /// A corner of the rectangle.
    pub origin: Vec3,
    /// The edge from `origin` along which `i` counts.
    pub u: Vec3,
    /// The edge from `origin` along which `j` counts (perpendicular to `u`).
    pub v: Vec3,
    /// The division into cells.
    pub cells: GridCells,
    /// The sensors' normal; `None` = the rectangle's ([`plane_normal`]).
    pub normal: Option<Vec3>,
    /// How far above the rectangle the points are, metres, along the rectangle's normal on
    /// the side the sensors face.
    pub height_m: f32,
    /// Inset from every edge, metres.
    pub margin_m: f32,
}

/// Where a grid's points are, in the plane's own coordinates (for charts).
#[derive(Debug, Clone, PartialEq)]
pub struct GridLayout {
    /// Unit vector along the rectangle's u edge.
    pub u_axis: Vec3,
    /// Unit vector along the rectangle's v edge.
    pub v_axis: Vec3,
    /// Lengths of the u and v edges, metres (before the margin).
    pub size_m: [f32; 2],
    /// Cells along u and v.
    pub counts: [u32; 2],
    /// Distance between neighbouring points along u and v, metres.
    pub step_m: [f32; 2],
    /// Inset from every edge, metres.
    pub margin_m: f32,
}

impl GridLayout {
    /// Point `index`'s coordinates in the rectangle, metres from its origin along u and v.
    pub fn plane_coords(&self, index: usize) -> [f32; 2] {
        let nu = self.counts[0] as usize;
        let (i, j) = (index % nu, index / nu);
        [
            self.margin_m + (i as f32 + 0.5) * self.step_m[0],
            self.margin_m + (j as f32 + 0.5) * self.step_m[1],
        ]
    }
}

/// Many diffusors metered together and summarised together: a grid or a point file.
#[derive(Debug, Clone)]
pub struct SensorSet {
    /// The set's name (a grid's, or the point file's stem).
    pub name: String,
    /// The grid's layout; `None` for a list of points.
    pub grid: Option<GridLayout>,
    /// The points, in index order.
    pub points: Vec<Diffusor>,
}

/// The rectangle's default normal: û × v̂, turned over if it points down (−Y), so a
/// horizontal rectangle faces up whichever way round its edges are given. A vertical
/// rectangle keeps û × v̂.
pub fn plane_normal(u: Vec3, v: Vec3) -> Vec3 {
    let n = u.cross(v).normalize_or_zero();
    // + 0 makes a −0 component +0, which prints as 0.
    (if n.y < 0.0 { -n } else { n }) + Vec3::ZERO
}

/// The rectangle spanned by two opposite corners that share one coordinate (an axis-aligned
/// plane): its origin (the smaller corner) and its edges u, v. On a plane of constant y,
/// u runs along +X and v along +Z; constant x: u along +Y, v along +Z; constant z: u along
/// +X, v along +Y.
pub fn rectangle_from_corners(a: Vec3, b: Vec3) -> Result<(Vec3, Vec3, Vec3), String> {
    if !(a.is_finite() && b.is_finite()) {
        return Err("the corners must be finite".into());
    }
    let lo = a.min(b);
    let d = (b - a).abs();
    let flat: Vec<usize> = (0..3).filter(|&k| d[k] == 0.0).collect();
    let (u, v) = match flat[..] {
        [0] => (Vec3::Y * d.y, Vec3::Z * d.z),
        [1] => (Vec3::X * d.x, Vec3::Z * d.z),
        [2] => (Vec3::X * d.x, Vec3::Y * d.y),
        [] => {
            return Err(format!(
                "the corners {} and {} differ in x, y and z; they must share one coordinate (the rectangle lies on an axis-aligned plane)",
                fmt3(a), fmt3(b)
            ))
        }
        _ => {
            return Err(format!(
                "the corners {} and {} span a line or a point, not a rectangle",
                fmt3(a),
                fmt3(b)
            ))
        }
    };
    Ok((lo, u, v))
}

fn fmt3(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// Cells along a side of inset length `len`: ⌈len / spacing⌉, at least 1. A ratio within
/// 1e-4 of an integer counts as that integer, so 2 m at 0.5 m spacing is 4 cells, not 5.
fn cells_for(len: f32, spacing: f32) -> Result<u32, String> {
    let r = len as f64 / spacing as f64;
    if r > MAX_SENSOR_POINTS as f64 {
        return Err(format!(
            "a spacing of {spacing} m over {len} m gives more than {MAX_SENSOR_POINTS} points"
        ));
    }
    Ok(((r - 1e-4).ceil() as u32).max(1))
}

impl GridSpec {
    /// The grid's points (as `source` diffusors) and layout; an error (one line, without
    /// the file) says what is wrong: a degenerate rectangle, a zero or negative spacing, a
    /// margin that leaves nothing, more than [`MAX_SENSOR_POINTS`] points.
    pub fn build(&self, source: DiffusorSource) -> Result<SensorSet, String> {
        let name = &self.name;
        let msg = |m: String| format!("grid '{name}': {m}");
        if name.is_empty() {
            return Err("a grid's name must not be empty".into());
        }
        if !(self.origin.is_finite() && self.u.is_finite() && self.v.is_finite()) {
            return Err(msg("origin, u and v must be finite".into()));
        }
        let (lu, lv) = (self.u.length(), self.v.length());
        if !(lu > 0.0 && lv > 0.0) || self.u.cross(self.v).length() <= 1e-6 * lu * lv {
            return Err(msg(format!(
                "the rectangle is degenerate (edges u = {} and v = {} have zero length or are parallel)",
                fmt3(self.u),
                fmt3(self.v)
            )));
        }
        if self.u.dot(self.v).abs() > 1e-4 * lu * lv {
            return Err(msg(format!(
                "the edges u = {} and v = {} are not perpendicular; a grid needs a rectangle",
                fmt3(self.u),
                fmt3(self.v)
            )));
        }
        let m = self.margin_m;
        if !(m.is_finite() && m >= 0.0) {
            return Err(msg(format!(
                "margin must be a finite number ≥ 0 m, got {m}"
            )));
        }
        if !(2.0 * m < lu.min(lv)) {
            return Err(msg(format!(
                "a margin of {m} m on each side leaves nothing of a {lu} m × {lv} m rectangle"
            )));
        }
        if !self.height_m.is_finite() {
            return Err(msg("height must be finite".into()));
        }
        let (iu, iv) = (lu - 2.0 * m, lv - 2.0 * m);
        let (nu, nv) = match self.cells {
            GridCells::Spacing(s) => {
                if !(s.is_finite() && s > 0.0) {
                    return Err(msg(format!(
                        "spacing must be a positive number of metres, got {s}"
                    )));
                }
                (
                    cells_for(iu, s).map_err(msg)?,
                    cells_for(iv, s).map_err(msg)?,
                )
            }
            GridCells::Counts(a, b) => {
                if a == 0 || b == 0 {
                    return Err(msg(format!(
                        "counts must be at least 1 each, got [{a}, {b}]"
                    )));
                }
                (a, b)
            }
        };
        let total = nu as u64 * nv as u64;
        if total > MAX_SENSOR_POINTS as u64 {
            return Err(msg(format!(
                "{nu} × {nv} = {total} points, more than the limit of {MAX_SENSOR_POINTS}"
            )));
        }
        let plane_n = plane_normal(self.u, self.v);
        let normal = match self.normal {
            None => plane_n,
            Some(n) => {
                let n = n.normalize_or_zero();
                if n == Vec3::ZERO || !n.is_finite() {
                    return Err(msg("normal must be a non-zero finite vector".into()));
                }
                n
            }
        };
        let up = if normal.dot(plane_n) < 0.0 {
            -plane_n
        } else {
            plane_n
        };
        let layout = GridLayout {
            u_axis: self.u / lu,
            v_axis: self.v / lv,
            size_m: [lu, lv],
            counts: [nu, nv],
            step_m: [iu / nu as f32, iv / nv as f32],
            margin_m: m,
        };
        let lift = self.origin + up * self.height_m;
        let points = (0..total as usize)
            .map(|k| {
                let [a, b] = layout.plane_coords(k);
                Diffusor {
                    name: format!("{name}_{}_{}", k % nu as usize, k / nu as usize),
                    position: lift + layout.u_axis * a + layout.v_axis * b,
                    normal,
                    source,
                }
            })
            .collect();
        Ok(SensorSet {
            name: name.clone(),
            grid: Some(layout),
            points,
        })
    }
}

/// The fields of a grid in a scene file (sidecar `[[grid]]`, glTF `extras.diffusor_grid`).
#[derive(Debug, Deserialize, Default)]
pub(crate) struct GridFields {
    name: Option<String>,
    origin: Option<[f32; 3]>,
    u: Option<[f32; 3]>,
    v: Option<[f32; 3]>,
    min: Option<[f32; 3]>,
    max: Option<[f32; 3]>,
    spacing: Option<f32>,
    counts: Option<[u32; 2]>,
    normal: Option<[f32; 3]>,
    height: Option<f32>,
    margin: Option<f32>,
}

/// The keys [`GridFields`] reads.
pub(crate) const GRID_KEYS: &[&str] = &[
    "name", "origin", "u", "v", "min", "max", "spacing", "counts", "normal", "height", "margin",
];

/// ` (did you mean ...)` or ` (valid: ...)` for a key that is not a grid key.
pub(crate) fn grid_key_hint(key: &str) -> String {
    hint(key, GRID_KEYS)
}

impl GridFields {
    /// The grid these fields describe, their points and vectors taken through `to_world`
    /// (the identity for a sidecar; a glTF node's world matrix), its normal through the
    /// matrix's inverse transpose. Lengths (`spacing`, `height`, `margin`) are metres in
    /// the world, not scaled by the matrix. Without a `normal` the default one is the local
    /// rectangle's ([`plane_normal`] of the local edges) taken into the world, so a plane
    /// that faces up in its node faces the way the node turns it.
    pub(crate) fn spec(&self, default_name: &str, to_world: &Mat4) -> Result<GridSpec, String> {
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let fail = |m: &str| Err(format!("grid '{name}': {m}"));
        let v3 = Vec3::from_array;
        let (origin, u, v) = match (self.origin, self.u, self.v, self.min, self.max) {
            (Some(o), Some(u), Some(v), None, None) => (v3(o), v3(u), v3(v)),
            (None, None, None, Some(a), Some(b)) => {
                rectangle_from_corners(v3(a), v3(b)).map_err(|e| format!("grid '{name}': {e}"))?
            }
            _ => {
                return fail(
                    "give the rectangle either as origin, u and v, or as min and max corners",
                )
            }
        };
        let cells = match (self.spacing, self.counts) {
            (Some(s), None) => GridCells::Spacing(s),
            (None, Some([a, b])) => GridCells::Counts(a, b),
            _ => return fail("give either spacing (metres) or counts = [nu, nv]"),
        };
        let normal_matrix = to_world.inverse().transpose();
        let normal = match self.normal {
            None if *to_world == Mat4::IDENTITY => None,
            None => Some(normal_matrix.transform_vector3(plane_normal(u, v))),
            Some(n) if !to_world.determinant().is_finite() || to_world.determinant() == 0.0 => {
                return fail(&format!(
                    "the node's transform is singular; normal {:?} cannot be transformed",
                    n
                ))
            }
            Some(n) => Some(normal_matrix.transform_vector3(v3(n))),
        };
        Ok(GridSpec {
            name: name.clone(),
            origin: to_world.transform_point3(origin),
            u: to_world.transform_vector3(u),
            v: to_world.transform_vector3(v),
            cells,
            normal,
            height_m: self.height.unwrap_or(0.0),
            margin_m: self.margin.unwrap_or(0.0),
        })
    }
}

/// Read a point file: whitespace-separated `x y z nx ny nz` per line (the `rtrace -I`
/// layout), or a CSV whose first line is a header naming the columns `x, y, z, nx, ny, nz`
/// and optionally `name`. `#` starts a comment; blank lines and CRLF line ends are fine.
/// Positions are in scene units and multiplied by `metres_per_unit`; normals are
/// normalised. `label` names the file in messages (`label:line: problem`). Returns the set
/// (named `set_name`, points `<set_name>_<index>` unless the CSV names them) and warnings
/// (CSV columns that are not read).
pub fn parse_points(
    text: &str,
    label: &str,
    set_name: &str,
    metres_per_unit: f32,
) -> crate::Result<(SensorSet, Vec<String>)> {
    let err = |line: usize, m: String| crate::Error::Config(format!("{label}:{line}: {m}"));
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty())
        .peekable();
    let mut warnings = Vec::new();
    // A first line with a comma and a field that is not a number is a CSV header.
    let header: Option<Vec<String>> = match lines.peek() {
        Some((_, l))
            if l.contains(',') && l.split(',').any(|f| f.trim().parse::<f64>().is_err()) =>
        {
            Some(
                l.split(',')
                    .map(|f| f.trim().to_ascii_lowercase())
                    .collect(),
            )
        }
        _ => None,
    };
    const COLUMNS: &[&str] = &["name", "x", "y", "z", "nx", "ny", "nz"];
    let columns: Option<(Option<usize>, [usize; 6])> = match &header {
        None => None,
        Some(h) => {
            let (line, _) = lines.next().expect("peeked");
            let find = |c: &str| h.iter().position(|f| f == c);
            let mut idx = [0usize; 6];
            for (k, c) in COLUMNS[1..].iter().enumerate() {
                idx[k] = find(c).ok_or_else(|| {
                    err(line, format!("the CSV header has no column '{c}' (it needs x, y, z, nx, ny, nz and optionally name)"))
                })?;
            }
            for (k, f) in h.iter().enumerate() {
                if !COLUMNS.contains(&f.as_str()) {
                    warnings.push(format!(
                        "{label}:{line}: column {} '{f}' is not read{}",
                        k + 1,
                        hint(f, COLUMNS)
                    ));
                } else if h.iter().filter(|g| *g == f).count() > 1 {
                    return Err(err(
                        line,
                        format!("the CSV header names column '{f}' twice"),
                    ));
                }
            }
            Some((find("name"), idx))
        }
    };
    let mut points: Vec<Diffusor> = Vec::new();
    for (line, l) in lines {
        if points.len() >= MAX_SENSOR_POINTS {
            return Err(err(
                line,
                format!("more than the limit of {MAX_SENSOR_POINTS} points"),
            ));
        }
        let (name, values) = match &columns {
            None => {
                let f: Vec<&str> = l.split_whitespace().collect();
                if f.len() != 6 {
                    return Err(err(
                        line,
                        format!(
                            "expected 6 numbers 'x y z nx ny nz', got {} field{}",
                            f.len(),
                            if f.len() == 1 { "" } else { "s" }
                        ),
                    ));
                }
                (None, f)
            }
            Some((name_col, idx)) => {
                let f: Vec<&str> = l.split(',').map(str::trim).collect();
                let width = header.as_ref().map_or(0, Vec::len);
                if f.len() != width {
                    return Err(err(
                        line,
                        format!(
                            "expected {width} comma-separated fields as the header has, got {}",
                            f.len()
                        ),
                    ));
                }
                let name = name_col.map(|c| f[c]).filter(|n| !n.is_empty());
                (name, idx.iter().map(|&c| f[c]).collect())
            }
        };
        let mut xs = [0f32; 6];
        for (k, (x, s)) in xs.iter_mut().zip(&values).enumerate() {
            *x = s
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        format!("{} is '{s}', not a finite number", COLUMNS[k + 1]),
                    )
                })?;
        }
        let n = Vec3::new(xs[3], xs[4], xs[5]).normalize_or_zero();
        if n == Vec3::ZERO {
            return Err(err(line, "the normal (nx, ny, nz) is zero".into()));
        }
        let index = points.len();
        points.push(Diffusor {
            name: name.map_or_else(|| format!("{set_name}_{index}"), str::to_string),
            position: Vec3::new(xs[0], xs[1], xs[2]) * metres_per_unit,
            normal: n,
            source: DiffusorSource::File,
        });
    }
    if points.is_empty() {
        return Err(crate::Error::Config(format!(
            "{label}: no points in the file"
        )));
    }
    Ok((
        SensorSet {
            name: set_name.into(),
            grid: None,
            points,
        },
        warnings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(cells: GridCells, margin: f32) -> GridSpec {
        GridSpec {
            name: "g".into(),
            origin: Vec3::new(1.0, 0.5, 2.0),
            u: Vec3::new(0.0, 0.0, -2.0),
            v: Vec3::new(4.0, 0.0, 0.0),
            cells,
            normal: None,
            height_m: 0.25,
            margin_m: margin,
        }
    }

    /// Cell centres by the rule in the module doc, written out for a 2 m × 4 m rectangle.
    #[test]
    fn points_sit_at_cell_centres() {
        let set = spec(GridCells::Spacing(1.0), 0.5)
            .build(DiffusorSource::Cli)
            .unwrap();
        // Inset sides 1 m and 3 m at ≤ 1 m spacing: 1 × 3 cells of 1 m; x = 1 + 0.5 margin +
        // (j + ½) m, z = 2 − (0.5 margin + ½ m).
        assert_eq!(set.grid.as_ref().unwrap().counts, [1, 3]);
        // u × v = (0,0,-2) × (4,0,0) = (0,-8,0): turned up.
        let ys: Vec<Vec3> = set.points.iter().map(|p| p.position).collect();
        assert_eq!(
            ys,
            vec![
                Vec3::new(2.0, 0.75, 1.0),
                Vec3::new(3.0, 0.75, 1.0),
                Vec3::new(4.0, 0.75, 1.0)
            ]
        );
        assert!(set.points.iter().all(|p| p.normal == Vec3::Y));
        assert_eq!(set.points[2].name, "g_0_2");
    }

    #[test]
    fn spacing_rounds_up_but_not_for_exact_ratios() {
        let set = spec(GridCells::Spacing(0.5), 0.0)
            .build(DiffusorSource::Cli)
            .unwrap();
        assert_eq!(set.grid.unwrap().counts, [4, 8]);
        let set = spec(GridCells::Spacing(0.45), 0.0)
            .build(DiffusorSource::Cli)
            .unwrap();
        assert_eq!(set.grid.unwrap().counts, [5, 9]);
    }

    #[test]
    fn bad_grids_are_errors() {
        for (s, want) in [
            (
                spec(GridCells::Spacing(0.0), 0.0),
                "spacing must be a positive",
            ),
            (
                spec(GridCells::Counts(0, 3), 0.0),
                "counts must be at least 1",
            ),
            (spec(GridCells::Spacing(1.0), 1.0), "leaves nothing"),
            (
                spec(GridCells::Counts(2000, 2000), 0.0),
                "more than the limit",
            ),
            (
                GridSpec {
                    v: Vec3::new(0.0, 0.0, 1.0),
                    ..spec(GridCells::Spacing(1.0), 0.0)
                },
                "degenerate",
            ),
        ] {
            let e = s.build(DiffusorSource::Cli).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
    }

    #[test]
    fn corners_give_axis_aligned_rectangles() {
        let (o, u, v) =
            rectangle_from_corners(Vec3::new(2.0, 0.8, 3.0), Vec3::new(0.0, 0.8, 1.0)).unwrap();
        assert_eq!(
            (o, u, v),
            (Vec3::new(0.0, 0.8, 1.0), Vec3::X * 2.0, Vec3::Z * 2.0)
        );
        assert_eq!(plane_normal(u, v), Vec3::Y);
        assert!(rectangle_from_corners(Vec3::ZERO, Vec3::ONE)
            .unwrap_err()
            .contains("share one coordinate"));
        assert!(rectangle_from_corners(Vec3::ZERO, Vec3::X)
            .unwrap_err()
            .contains("not a rectangle"));
    }

    #[test]
    fn csv_and_rtrace_layouts() {
        let (set, w) = parse_points(
            "name,x,y,z,nx,ny,nz,room\r\na,1,2,3,0,0,2,k\r\n,4,5,6,1,0,0,k\r\n",
            "p.csv",
            "p",
            0.5,
        )
        .unwrap();
        assert_eq!(set.points.len(), 2);
        assert_eq!(set.points[0].name, "a");
        assert_eq!(set.points[1].name, "p_1");
        assert_eq!(set.points[0].position, Vec3::new(0.5, 1.0, 1.5));
        assert_eq!(set.points[0].normal, Vec3::Z);
        assert_eq!(w.len(), 1, "{w:?}");
        let e = parse_points("# c\n1 2 3 0 1 0\n\n1 2 3 0 1\n", "f", "f", 1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f:4: expected 6 numbers 'x y z nx ny nz', got 5 fields"
        );
    }
}
