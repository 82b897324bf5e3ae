//! Photometric luminaires: the luminous intensity distribution of an IES LM-63 or EULUMDAT
//! file as one table over the whole sphere, looked up by direction.
//!
//! A distribution is tabulated in type C coordinates: the vertical angle γ from the nadir
//! (0° straight down the luminaire's axis, 180° straight up) and the horizontal angle C
//! about that axis (C0 along the luminaire's length, C90 across it). The parsers
//! ([`ies`], [`ldt`]) read the stored part of the table and its symmetry; [`Distribution`]
//! expands it to 0–360° once, so a lookup never folds angles. Between table angles the
//! intensity is bilinear in (C, γ); outside the vertical range it is 0. The luminous flux is
//! the exact integral of that bilinear surface over the sphere, so the flux used to choose
//! the light and the light rendered are one function.

pub mod ies;
pub mod ldt;

use std::f64::consts::TAU;
use std::path::Path;

/// Largest number of angles accepted in either direction (LM-63 and EULUMDAT tables have a
/// few hundred at most); checked before anything is allocated.
pub const MAX_ANGLES: usize = 100_000;

/// How the stored C planes extend to the full circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Symmetry {
    /// One C plane: the same in every direction about the axis.
    Rotational,
    /// C 0–90° stored; mirrored about the C0–C180 and the C90–C270 planes.
    Quadrant,
    /// C 0–180° stored; mirrored about the C0–C180 plane.
    Bilateral0,
    /// C 90–270° (IES) or 270–90° through 0° (EULUMDAT) stored; mirrored about the
    /// C90–C270 plane.
    Bilateral90,
    /// The whole circle stored.
    None,
}

/// A luminous intensity distribution in candela over the sphere of directions.
#[derive(Debug, Clone)]
pub struct Distribution {
    /// Horizontal angles, radians, ascending in [0, 2π); one angle for a rotationally
    /// symmetric table. The interval after the last wraps to the first + 2π.
    c_rad: Vec<f32>,
    /// Vertical angles, radians, strictly ascending in [0, π].
    gamma_rad: Vec<f32>,
    /// Intensity, cd: row `i` (C angle `i`) holds one value per vertical angle.
    cd: Vec<f32>,
    /// The integral of the interpolated table over the sphere, lm.
    flux_lm: f64,
    /// Largest tabulated intensity, cd.
    peak_cd: f64,
    /// The file format and version, e.g. `IES LM-63-2002`, `EULUMDAT`.
    pub format: String,
    /// Lamp flux the file declares for relative photometry (lamps × lumens per lamp for IES,
    /// the first lamp set's flux for EULUMDAT), lm; `None` for absolute photometry.
    pub declared_lamp_lm: Option<f64>,
}

impl Distribution {
    /// Build from a stored table: `gamma_deg` strictly ascending in [0, 180], `c_deg` the
    /// stored horizontal angles in file order (already checked against `symmetry`), `rows`
    /// one per C angle with one value per vertical angle, in candela.
    pub(crate) fn new(
        gamma_deg: &[f64],
        c_deg: &[f64],
        rows: &[&[f64]],
        symmetry: Symmetry,
        format: String,
        declared_lamp_lm: Option<f64>,
    ) -> Self {
        debug_assert_eq!(c_deg.len(), rows.len());
        // (angle in [0, 360), stored row) for every image of every stored plane.
        let mut planes: Vec<(f64, usize)> = Vec::new();
        if symmetry == Symmetry::Rotational {
            planes.push((0.0, 0));
        } else {
            let images: &[fn(f64) -> f64] = match symmetry {
                Symmetry::Quadrant => &[|c| c, |c| 360.0 - c, |c| 180.0 - c, |c| 180.0 + c],
                Symmetry::Bilateral0 => &[|c| c, |c| 360.0 - c],
                Symmetry::Bilateral90 => &[|c| c, |c| 180.0 - c],
                _ => &[|c| c],
            };
            for f in images {
                for (row, &c) in c_deg.iter().enumerate() {
                    planes.push((f(c).rem_euclid(360.0), row));
                }
            }
            // Stable: of two images at one angle (a plane on a mirror, or 0° and 360°) the
            // first listed, the stored plane itself, is kept.
            planes.sort_by(|a, b| a.0.total_cmp(&b.0));
            planes.dedup_by(|b, a| (b.0 - a.0).abs() < 1e-9);
            if planes.len() > 1 && (planes[planes.len() - 1].0 - 360.0).abs() < 1e-9 {
                planes.pop();
            }
        }
        let ng = gamma_deg.len();
        let mut cd = Vec::with_capacity(planes.len() * ng);
        for &(_, row) in &planes {
            cd.extend(rows[row].iter().map(|&v| v as f32));
        }
        let c: Vec<f64> = planes.iter().map(|p| p.0.to_radians()).collect();
        let g: Vec<f64> = gamma_deg.iter().map(|a| a.to_radians()).collect();
        let flux_lm = integrate(&c, &g, &cd);
        let peak_cd = cd.iter().fold(0.0f64, |m, &v| m.max(v as f64));
        Distribution {
            c_rad: c.iter().map(|&a| a as f32).collect(),
            gamma_rad: g.iter().map(|&a| a as f32).collect(),
            cd,
            flux_lm,
            peak_cd,
            format,
            declared_lamp_lm,
        }
    }

    /// Luminous flux of the distribution (the integral over the sphere of the interpolated
    /// intensity), lm.
    pub fn flux_lm(&self) -> f64 {
        self.flux_lm
    }

    /// Largest tabulated intensity, cd.
    pub fn peak_cd(&self) -> f64 {
        self.peak_cd
    }

    /// Intensity, cd, towards the unit direction (x, y, z) in the luminaire's frame: nadir
    /// (γ = 0) along −z, C0 along +x, C90 along +y.
    #[inline]
    pub fn intensity_cd(&self, x: f32, y: f32, z: f32) -> f32 {
        let g = (-z).clamp(-1.0, 1.0).acos();
        let gs = &self.gamma_rad;
        let ng = gs.len();
        // A direction on the table's last angle (γ = 90° of a downlight) stays on it despite
        // the rounding of acos.
        const EDGE_RAD: f32 = 1e-6;
        if !(g >= gs[0] - EDGE_RAD && g <= gs[ng - 1] + EDGE_RAD) {
            return 0.0;
        }
        let g = g.clamp(gs[0], gs[ng - 1]);
        let gi = (gs.partition_point(|&a| a <= g).max(1) - 1).min(ng - 2);
        let gt = (g - gs[gi]) / (gs[gi + 1] - gs[gi]);
        let row = |ci: usize| {
            let r = &self.cd[ci * ng + gi..ci * ng + gi + 2];
            r[0] + (r[1] - r[0]) * gt
        };
        let cs = &self.c_rad;
        let nc = cs.len();
        if nc == 1 {
            return row(0);
        }
        let mut c = y.atan2(x);
        if c < 0.0 {
            c += std::f32::consts::TAU;
        }
        let last = cs[nc - 1];
        let (i, j, t) = if c >= cs[0] && c < last {
            let i = cs.partition_point(|&a| a <= c) - 1;
            (i, i + 1, (c - cs[i]) / (cs[i + 1] - cs[i]))
        } else {
            // Between the last plane and the first one a turn later.
            let span = cs[0] + std::f32::consts::TAU - last;
            let off = if c >= last {
                c - last
            } else {
                c + std::f32::consts::TAU - last
            };
            (nc - 1, 0, (off / span).clamp(0.0, 1.0))
        };
        let (a, b) = (row(i), row(j));
        a + (b - a) * t
    }

    /// [`Self::intensity_cd`] at angles in degrees.
    pub fn intensity_at_deg(&self, c_deg: f64, gamma_deg: f64) -> f32 {
        let (c, g) = (c_deg.to_radians(), gamma_deg.to_radians());
        self.intensity_cd(
            (g.sin() * c.cos()) as f32,
            (g.sin() * c.sin()) as f32,
            -(g.cos()) as f32,
        )
    }
}

/// The integral over the sphere of the table interpolated bilinearly in (C, γ): per cell,
/// the C weights integrate to ΔC/2 each, and the γ weights against sin γ in closed form.
fn integrate(c: &[f64], g: &[f64], cd: &[f32]) -> f64 {
    let ng = g.len();
    let nc = c.len();
    // ∫ (1−t) sin γ dγ and ∫ t sin γ dγ over each γ interval, t = (γ − γ0)/Δγ.
    let weights: Vec<(f64, f64)> = g
        .windows(2)
        .map(|w| {
            let (g0, g1) = (w[0], w[1]);
            let dg = g1 - g0;
            let upper = (g1.sin() - g0.sin() - dg * g1.cos()) / dg;
            (g0.cos() - g1.cos() - upper, upper)
        })
        .collect();
    let plane = |ci: usize| -> f64 {
        let r = &cd[ci * ng..(ci + 1) * ng];
        weights
            .iter()
            .enumerate()
            .map(|(k, &(w0, w1))| w0 * r[k] as f64 + w1 * r[k + 1] as f64)
            .sum()
    };
    if nc == 1 {
        return TAU * plane(0);
    }
    let per_plane: Vec<f64> = (0..nc).map(plane).collect();
    (0..nc)
        .map(|i| {
            let j = (i + 1) % nc;
            let dc = if j == 0 {
                c[0] + TAU - c[i]
            } else {
                c[j] - c[i]
            };
            0.5 * dc * (per_plane[i] + per_plane[j])
        })
        .sum()
}

/// A photometric file read: the distribution and what the reader could not honour.
pub struct Loaded {
    /// The distribution, in candela.
    pub distribution: Distribution,
    /// Non-fatal problems, each starting with the file's name.
    pub warnings: Vec<String>,
}

/// Largest photometric file read, bytes (real ones are a few kB to a few hundred kB).
const MAX_FILE_BYTES: u64 = 64 << 20;

/// Read an `.ies` (LM-63) or `.ldt` (EULUMDAT) file, by its extension.
pub fn load(path: &Path) -> crate::Result<Loaded> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let size = std::fs::metadata(path)
        .map_err(|e| crate::Error::io(path, e))?
        .len();
    if size > MAX_FILE_BYTES {
        return Err(crate::Error::scene(
            path,
            format!("{size} bytes is too large for a photometric file (limit {MAX_FILE_BYTES})"),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    // Real files are ASCII or Latin-1 (EULUMDAT's µ and ², manufacturers' names).
    let text: String = match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => e.into_bytes().iter().map(|&b| b as char).collect(),
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let (distribution, warnings) =
        match ext.as_deref() {
            Some("ies") => ies::parse(text),
            Some("ldt") => ldt::parse(text),
            _ => return Err(crate::Error::scene(
                path,
                "unknown photometric format: expected an .ies (IES LM-63) or .ldt (EULUMDAT) file",
            )),
        }
        .map_err(|(line, msg)| match line {
            Some(l) => crate::Error::scene_at(path, format!("line {l}"), msg),
            None => crate::Error::scene(path, msg),
        })?;
    Ok(Loaded {
        distribution,
        warnings: warnings
            .into_iter()
            .map(|w| format!("{}: {w}", path.display()))
            .collect(),
    })
}

/// A parse failure: the 1-based line where known, and the problem.
pub(crate) type ParseError = (Option<usize>, String);

/// A number as read from a file, with its line.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Token<'a> {
    pub text: &'a str,
    pub line: usize,
}

/// Numbers from a token stream, each failure naming the line and what was expected.
pub(crate) struct Numbers<'a> {
    tokens: Vec<Token<'a>>,
    next: usize,
    /// Line of the last token (for "ends early" messages).
    end_line: usize,
}

impl<'a> Numbers<'a> {
    pub fn new(tokens: Vec<Token<'a>>, end_line: usize) -> Self {
        Numbers {
            tokens,
            next: 0,
            end_line,
        }
    }

    /// How many tokens are left.
    pub fn remaining(&self) -> usize {
        self.tokens.len() - self.next
    }

    /// The warning for values left after `table`, if any.
    pub fn leftover(&self, table: &str) -> Option<String> {
        let extra = &self.tokens[self.next..];
        extra.first().map(|t| {
            format!(
                "line {}: {} value(s) after the {table} ignored (starting with '{}')",
                t.line,
                extra.len(),
                t.text
            )
        })
    }

    /// The next finite number; `what` names it in messages.
    pub fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        let Some(t) = self.tokens.get(self.next).copied() else {
            return Err((Some(self.end_line), format!("the file ends before {what}")));
        };
        self.next += 1;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err((
                Some(t.line),
                format!("{what} is '{}', not a finite number", t.text),
            )),
            Err(_) => Err((
                Some(t.line),
                format!("{what}: '{}' is not a number", t.text),
            )),
        }
    }

    /// The next number as a count in 1..=`max`.
    pub fn count(&mut self, what: &str, max: usize) -> Result<usize, ParseError> {
        let line = self.tokens.get(self.next).map(|t| t.line);
        let v = self.number(what)?;
        if v.fract() != 0.0 || v < 1.0 {
            return Err((
                line,
                format!("{what} must be a positive whole number, got {v}"),
            ));
        }
        if v > max as f64 {
            return Err((line, format!("{what} is {v}; at most {max} are accepted")));
        }
        Ok(v as usize)
    }

    /// Fail unless `want` values remain, before a table of them is allocated; `needs` says
    /// what needs them (`"12 × 37 angles need"`).
    pub fn need(&self, want: usize, needs: &str) -> Result<(), ParseError> {
        if want > self.remaining() {
            return Err((
                Some(self.line()),
                format!(
                    "{needs} {want} values, but the file holds only {} (truncated table?)",
                    self.remaining()
                ),
            ));
        }
        Ok(())
    }

    /// The next `k` numbers, each named `what` in messages.
    pub fn list(&mut self, k: usize, what: &str) -> Result<Vec<f64>, ParseError> {
        (0..k).map(|_| self.number(what)).collect()
    }

    /// Line of the next token (or the end).
    pub fn line(&self) -> usize {
        self.tokens.get(self.next).map_or(self.end_line, |t| t.line)
    }
}

/// Check angles: finite, strictly ascending, within [lo, hi] degrees.
pub(crate) fn check_angles(
    a: &[f64],
    what: &str,
    lo: f64,
    hi: f64,
    line: usize,
) -> Result<(), ParseError> {
    if let Some(w) = a.windows(2).position(|w| w[1] <= w[0]) {
        return Err((
            Some(line),
            format!(
                "{what} are not in ascending order ({}° is followed by {}°)",
                a[w],
                a[w + 1]
            ),
        ));
    }
    if let Some(v) = a.iter().find(|&&v| v < lo - 1e-9 || v > hi + 1e-9) {
        return Err((Some(line), format!("{what}: {v}° is outside {lo}–{hi}°")));
    }
    Ok(())
}

/// Check candela values: non-negative (the number parser already refused NaN).
pub(crate) fn check_candela(v: &[f64], line: usize) -> Result<(), ParseError> {
    match v.iter().find(|&&x| x < 0.0) {
        Some(x) => Err((Some(line), format!("negative luminous intensity {x}"))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_flux_of_a_uniform_sphere_is_four_pi_i() {
        let g: Vec<f64> = (0..=18).map(|k| k as f64 * 10.0).collect();
        let row = vec![100.0; g.len()];
        let d = Distribution::new(&g, &[0.0], &[&row], Symmetry::Rotational, "t".into(), None);
        assert!((d.flux_lm() - 400.0 * std::f64::consts::PI).abs() < 1e-9 * d.flux_lm());
        assert_eq!(d.intensity_cd(0.3, 0.4, (1.0f32 - 0.25).sqrt()), 100.0);
    }

    #[test]
    fn quadrant_expands_to_the_full_circle() {
        let g = [0.0, 90.0];
        let c = [0.0, 45.0, 90.0];
        let rows: [&[f64]; 3] = [&[10.0, 1.0], &[20.0, 2.0], &[30.0, 3.0]];
        let d = Distribution::new(&g, &c, &rows, Symmetry::Quadrant, "t".into(), None);
        let deg: Vec<f64> = d.c_rad.iter().map(|&a| (a as f64).to_degrees()).collect();
        assert_eq!(deg.len(), 8, "{deg:?}");
        // C135 mirrors C45, C180 mirrors C0, C315 mirrors C45.
        for (c, want) in [(135.0, 2.0), (180.0, 1.0), (270.0, 3.0), (315.0, 2.0)] {
            let v = d.intensity_at_deg(c, 90.0);
            assert!((v - want).abs() < 1e-3, "C{c}: {v}");
        }
    }
}

/// The luminaire frame [C0, C90, zenith] from a zenith direction and a C0 hint: the hint
/// made perpendicular to the zenith; `mirrored` flips C90 (a node transform with a
/// negative determinant mirrors the table). `None` if the two are parallel or not finite.
pub fn frame(c0_hint: glam::Vec3, zenith: glam::Vec3, mirrored: bool) -> Option<[glam::Vec3; 3]> {
    let z = zenith.normalize_or_zero();
    let x = (c0_hint - c0_hint.dot(z) * z).normalize_or_zero();
    if z == glam::Vec3::ZERO || x == glam::Vec3::ZERO || !(x.is_finite() && z.is_finite()) {
        return None;
    }
    let y = z.cross(x);
    Some([x, if mirrored { -y } else { y }, z])
}

/// A photometric light for a file named in a scene (`rel`, relative to `folder`): the table
/// read, `colour` reduced to luminance 1 and times `multiplier`. Errors are the end of a
/// sentence naming the file (resolving) or the photometric file's own error (reading).
pub(crate) fn photometric_light(
    folder: &Path,
    rel: &str,
    name: String,
    position: glam::Vec3,
    frame: [glam::Vec3; 3],
    colour: [f32; 3],
    multiplier: f32,
    attached_to: &'static str,
) -> Result<(super::Light, Vec<String>), PhotometryError> {
    let file = super::files::resolve_in_folder(folder, rel)
        .map_err(|m| PhotometryError::Resolve(format!("photometry file '{rel}' {m}")))?;
    let loaded = load(&file).map_err(PhotometryError::Read)?;
    let y = crate::color::luminance(colour);
    let scale = if y > 0.0 {
        colour.map(|c| c / y * multiplier)
    } else {
        [0.0; 3]
    };
    Ok((
        super::Light::Photometric {
            name,
            position,
            frame,
            scale,
            distribution: std::sync::Arc::new(loaded.distribution),
            file,
            attached_to,
        },
        loaded.warnings,
    ))
}

/// Why a photometric light could not be made.
pub(crate) enum PhotometryError {
    /// The file name does not resolve (message to place at the scene's location).
    Resolve(String),
    /// The file does not read (its own error, naming it).
    Read(crate::Error),
}
