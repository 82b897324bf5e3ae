//! Path guiding: a learned estimate of where light arrives from, and sampling from it.
//!
//! The guide is a spatial-directional histogram: a uniform grid over the scene's bounds
//! with at most [`MAX_CELLS`] cells, each holding a distribution over [`BINS`] directional
//! bins of the equal-area cylindrical square (cos θ against φ, as in Müller et al.'s
//! practical path guiding; a bin of the square is a patch of equal solid angle on the
//! sphere). It is trained (`guide_training::train`) from the radiance that paths carry over a fixed
//! schedule of training passes, and then each diffuse or rough vertex samples its next
//! direction from the one-sample mix α·guide + (1 − α)·BSDF ([`Guide::bounce`]); the mixed
//! pdf is the pdf of the continuation everywhere it enters MIS, so the estimate stays
//! unbiased whatever the guide learned. Cells that learned too little have α = 0 (the
//! plain BSDF sample, the same numbers and bits as without a guide).
//!
//! Memory is capped: [`Guide::bytes`] is at most [`MAX_BYTES`] (2.0 MiB), the training
//! sums as much again in f64 while the passes run.

use glam::Vec3A;
use std::f32::consts::PI;

/// Most spatial cells of a guide (the grid's resolution is chosen to stay within this).
pub const MAX_CELLS: usize = 4096;

/// Directional bins per axis of the equal-area square.
pub(crate) const BINS_1D: usize = 8;

/// Directional bins per cell.
pub const BINS: usize = BINS_1D * BINS_1D;

/// The most memory a guide holds, bytes: per cell a probability and a cumulative sum per
/// bin, and a flag.
pub const MAX_BYTES: usize = MAX_CELLS * (BINS * 8 + 1);

/// Probability of sampling the guide rather than the BSDF at a guided vertex.
const ALPHA: f32 = 0.5;

/// Weight of the uniform distribution mixed into each cell's histogram, so that no
/// direction's guide pdf is zero where a noisy histogram missed it.
const UNIFORM_SHARE: f32 = 0.1;

/// Fewest training splats a cell needs before it guides.
const MIN_SPLATS: u32 = 32;

/// The spatial grid over the scene's bounds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grid {
    lo: Vec3A,
    /// Cells per metre along each axis.
    scale: Vec3A,
    dims: [u32; 3],
}

impl Grid {
    /// The grid over the box `lo..hi` with cells as close to cubes as at most
    /// `max_cells` (≤ [`MAX_CELLS`]) cells allow.
    pub(crate) fn new(lo: Vec3A, hi: Vec3A, max_cells: usize) -> Grid {
        let max_cells = max_cells.clamp(1, MAX_CELLS);
        let ext = (hi - lo).max(Vec3A::splat(1e-6));
        // Cubes of the box's volume over the cap first; grown until the count fits.
        let mut h = (ext.x * ext.y * ext.z / max_cells as f32).cbrt();
        let dims = loop {
            let d = [0, 1, 2].map(|a| ((ext[a] / h).ceil() as u32).max(1));
            if d.iter().map(|&x| x as usize).product::<usize>() <= max_cells {
                break d;
            }
            h *= 1.05;
        };
        Grid {
            lo,
            scale: Vec3A::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) / ext,
            dims,
        }
    }

    /// Cells in the grid.
    pub(crate) fn len(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// The cell holding `p` (points outside the bounds go to the nearest cell).
    #[inline]
    pub(crate) fn cell(&self, p: Vec3A) -> usize {
        let q = (p - self.lo) * self.scale;
        let c = |a: usize| (q[a].max(0.0) as u32).min(self.dims[a] - 1) as usize;
        c(0) + self.dims[0] as usize * (c(1) + self.dims[1] as usize * c(2))
    }
}

/// The directional bin of unit direction `d` on the equal-area square.
#[inline]
pub(crate) fn bin_of(d: Vec3A) -> usize {
    let u = ((d.z + 1.0) * 0.5).clamp(0.0, 1.0);
    let phi = d.y.atan2(d.x);
    let v = (phi * (0.5 / PI) + 0.5).clamp(0.0, 1.0);
    let b = |x: f32| ((x * BINS_1D as f32) as usize).min(BINS_1D - 1);
    b(u) + BINS_1D * b(v)
}

/// The unit direction at position (`u`, `v`) in [0, 1)² of bin `bin` of the square.
#[inline]
fn direction_in_bin(bin: usize, u: f32, v: f32) -> Vec3A {
    let n = BINS_1D as f32;
    let su = ((bin % BINS_1D) as f32 + u) / n;
    let sv = ((bin / BINS_1D) as f32 + v) / n;
    let z = (2.0 * su - 1.0).clamp(-1.0, 1.0);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = (sv - 0.5) * (2.0 * PI);
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Solid angle of one bin, sr.
const BIN_SR: f32 = 4.0 * PI / BINS as f32;

/// A trained guide: per cell, its directional distribution as a cumulative table (empty
/// for a cell that does not guide).
#[derive(Debug, Clone)]
pub struct Guide {
    grid: Grid,
    /// Per cell: whether it guides.
    guides: Vec<bool>,
    /// Per cell, `BINS` probabilities, then `BINS` cumulative sums (the last one is 1).
    tables: Vec<f32>,
}

impl Guide {
    /// The guide of a grid from each cell's binned radiance estimates `sums`
    /// (`BINS` per cell) and splat counts.
    pub(crate) fn from_sums(grid: Grid, sums: &[f32], counts: &[u32]) -> Guide {
        let cells = grid.len();
        let mut guides = vec![false; cells];
        let mut tables = vec![0.0f32; cells * 2 * BINS];
        for c in 0..cells {
            let s = &sums[c * BINS..(c + 1) * BINS];
            let total: f32 = s.iter().sum();
            if counts[c] < MIN_SPLATS || !(total > 0.0 && total.is_finite()) {
                continue;
            }
            guides[c] = true;
            let t = &mut tables[c * 2 * BINS..(c + 1) * 2 * BINS];
            let mut acc = 0.0;
            for b in 0..BINS {
                let p = (1.0 - UNIFORM_SHARE) * s[b] / total + UNIFORM_SHARE / BINS as f32;
                t[b] = p;
                acc += p;
                t[BINS + b] = acc;
            }
            // Normalise the rounding away: the cumulative table ends at exactly 1.
            for b in 0..BINS {
                t[b] /= acc;
                t[BINS + b] /= acc;
            }
            t[2 * BINS - 1] = 1.0;
        }
        Guide {
            grid,
            guides,
            tables,
        }
    }

    /// Memory the guide holds, bytes.
    pub fn bytes(&self) -> usize {
        self.tables.len() * 4 + self.guides.len()
    }

    /// Spatial cells, and how many of them guide.
    pub fn cells(&self) -> (usize, usize) {
        (
            self.guides.len(),
            self.guides.iter().filter(|&&g| g).count(),
        )
    }

    /// The guiding cell of point `p`, if it guides.
    #[inline]
    fn guiding_cell(&self, p: Vec3A) -> Option<usize> {
        let c = self.grid.cell(p);
        self.guides[c].then_some(c)
    }

    /// A direction of cell `c` from `u` (choosing the bin) and `(u1, u2)` (the position
    /// inside it), with its solid-angle pdf.
    #[inline]
    pub(crate) fn sample(&self, c: usize, u: f32, u1: f32, u2: f32) -> (Vec3A, f32) {
        let t = &self.tables[c * 2 * BINS..(c + 1) * 2 * BINS];
        let cdf = &t[BINS..];
        let bin = cdf.partition_point(|&x| x <= u).min(BINS - 1);
        (direction_in_bin(bin, u1, u2), t[bin] / BIN_SR)
    }

    /// Solid-angle pdf of direction `d` in cell `c`.
    #[inline]
    fn pdf(&self, c: usize, d: Vec3A) -> f32 {
        self.tables[c * 2 * BINS + bin_of(d)] / BIN_SR
    }

    /// The share α of guided samples at point `p`, and its cell (None: its cell learned
    /// too little to guide).
    #[inline]
    pub(crate) fn at_point(&self, p: Vec3A) -> Option<(f32, usize)> {
        self.guiding_cell(p).map(|c| (ALPHA, c))
    }

    /// The mixed pdf, at a point guided as `(alpha, cell)`, of world direction `dir`
    /// whose BSDF pdf is `pdf_bsdf`.
    #[inline]
    pub(crate) fn mixed_pdf(&self, (alpha, c): (f32, usize), dir: Vec3A, pdf_bsdf: f32) -> f32 {
        alpha * self.pdf(c, dir) + (1.0 - alpha) * pdf_bsdf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampler::{Sampler, Stream};

    /// Each bin's directions map back to it, and the bins cover equal solid angles: the
    /// sample mean of a uniform-over-the-sphere quantity (z², mean 1/3) over directions
    /// drawn uniformly over the square is 1/3.
    #[test]
    fn bins_are_equal_area_and_invertible() {
        let mut s = Sampler::new(3, Stream::Pixel(0), 0);
        let n = 200_000;
        let mut z2 = 0.0f64;
        for _ in 0..n {
            let bin = (s.next_f32() * BINS as f32) as usize;
            let (u, v) = s.next_2d();
            let d = direction_in_bin(bin, u, v);
            assert!((d.length() - 1.0).abs() < 1e-5);
            // (On a bin's edge rounding may pick the neighbour.)
            let inside = |x: f32| (1e-3..1.0 - 1e-3).contains(&x);
            if inside(u) && inside(v) {
                assert_eq!(bin_of(d), bin, "{d:?}");
            }
            z2 += (d.z * d.z) as f64;
        }
        let mean = z2 / n as f64;
        // Var(z²) = 1/5 − 1/9 over the sphere: SE = 0.3/√n.
        assert!(
            (mean - 1.0 / 3.0).abs() < 4.0 * 0.3 / (n as f64).sqrt(),
            "{mean}"
        );
    }

    /// A cell's pdf integrates to 1 over the sphere (by uniform sphere sampling).
    #[test]
    fn cell_pdf_integrates_to_one() {
        let grid = Grid::new(Vec3A::ZERO, Vec3A::ONE, MAX_CELLS);
        let mut sums = vec![0.0; grid.len() * BINS];
        for (b, s) in sums[..BINS].iter_mut().enumerate() {
            *s = (b * b % 7) as f32;
        }
        let mut counts = vec![0; grid.len()];
        counts[0] = MIN_SPLATS;
        let g = Guide::from_sums(grid, &sums, &counts);
        assert_eq!(g.cells().1, 1);
        assert!(g.bytes() <= MAX_BYTES);
        let mut s = Sampler::new(4, Stream::Pixel(0), 0);
        let n = 100_000;
        let mut acc = 0.0f64;
        for _ in 0..n {
            let (u, v) = s.next_2d();
            let z = 1.0 - 2.0 * u;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * v;
            let d = Vec3A::new(r * phi.cos(), r * phi.sin(), z);
            acc += (g.pdf(0, d) * 4.0 * PI) as f64;
        }
        let mean = acc / n as f64;
        assert!((mean - 1.0).abs() < 0.02, "{mean}");
        // And sampling returns each direction's own pdf.
        for k in 0..1000 {
            let (d, pdf) = g.sample(0, (k as f32 + 0.5) / 1000.0, 0.3, 0.7);
            assert_eq!(pdf, g.pdf(0, d));
        }
    }

    #[test]
    fn grid_respects_the_cap() {
        for hi in [
            Vec3A::new(10.0, 1.0, 0.0),
            Vec3A::new(100.0, 0.01, 3.0),
            Vec3A::ONE,
        ] {
            let g = Grid::new(Vec3A::ZERO, hi, MAX_CELLS);
            assert!(
                g.len() <= MAX_CELLS && g.len() > MAX_CELLS / 4,
                "{hi:?} {g:?}"
            );
        }
    }
}
