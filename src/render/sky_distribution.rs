//! Importance sampling of a sky over directions: a piecewise-constant 2D distribution on
//! the equirectangular grid of [`crate::scene::envmap`] (+Y zenith), each cell chosen with
//! probability ∝ its luminance × its solid angle, the direction then uniform in solid angle
//! within the cell. For a map read nearest-texel the pdf is then exactly ∝ the luminance.
//!
//! Built from cell values (a map's texels) or from any luminance function over unit
//! directions (an analytic sky), so that every sky model can be sampled the same way.

use crate::scene::envmap::{cell_of, direction_at, direction_to_uv, row_cosines};
use glam::Vec3A;

/// A 2D distribution over the directions of a `width` × `height` equirectangular grid.
#[derive(Debug, Clone)]
pub struct SkyDistribution {
    width: u32,
    height: u32,
    /// Cumulative probability of rows 0..=r.
    row_cdf: Vec<f32>,
    /// Per row, the cumulative probability of columns 0..=c within the row.
    col_cdf: Vec<f32>,
    /// Per cell, the pdf in solid angle (sr⁻¹) of directions in it.
    cell_pdf: Vec<f32>,
    /// Per row, cos θ at its top and bottom.
    row_cos: Vec<(f32, f32)>,
}

/// Normalised prefix sums of `w` (f64, sequential: the same on every run); the entries from
/// the last positive weight on are exactly 1 so that no sample lands on a weightless tail.
fn cdf(w: &[f64]) -> Vec<f32> {
    let total: f64 = w.iter().sum();
    let mut acc = 0.0;
    let mut out: Vec<f32> = w
        .iter()
        .map(|&x| {
            acc += x;
            (acc / total) as f32
        })
        .collect();
    if let Some(last) = w.iter().rposition(|&x| x > 0.0) {
        for c in &mut out[last..] {
            *c = 1.0;
        }
    }
    out
}

/// The index `cdf` picks for `u` ∈ [0, 1) and `u` rescaled to [0, 1) within that entry.
#[inline(always)]
fn pick(cdf: &[f32], u: f32) -> (usize, f32) {
    let i = cdf.partition_point(|&c| c <= u).min(cdf.len() - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let width = cdf[i] - lo;
    let t = if width > 0.0 {
        ((u - lo) / width).clamp(0.0, 0.999_999_94)
    } else {
        0.5
    };
    (i, t)
}

impl SkyDistribution {
    /// The distribution of a sky whose luminance is `luminance(column, row)` (non-negative,
    /// constant over each cell of the grid); `None` if it is zero everywhere.
    pub fn from_cells(
        width: u32,
        height: u32,
        luminance: impl Fn(u32, u32) -> f32,
    ) -> Option<Self> {
        let dphi = 2.0 * std::f64::consts::PI / width as f64;
        let mut values = Vec::with_capacity((width * height) as usize);
        let mut row_w = Vec::with_capacity(height as usize);
        let mut row_cos = Vec::with_capacity(height as usize);
        let mut col_cdf = Vec::with_capacity((width * height) as usize);
        for r in 0..height {
            let (c0, c1) = row_cosines(r, height);
            row_cos.push((c0 as f32, c1 as f32));
            let omega = dphi * (c0 - c1);
            let row: Vec<f64> = (0..width)
                .map(|c| luminance(c, r).max(0.0) as f64)
                .collect();
            let sum: f64 = row.iter().sum();
            row_w.push(sum * omega);
            if sum > 0.0 {
                col_cdf.extend(cdf(&row));
            } else {
                col_cdf.extend((1..=width).map(|c| c as f32 / width as f32));
            }
            values.extend(row);
        }
        // ∫ L dω: each cell's luminance × its solid angle.
        let total: f64 = row_w.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        // pdf in solid angle = L / ∫ L dω, uniform within each cell.
        let cell_pdf = values.iter().map(|&l| (l / total) as f32).collect();
        Some(SkyDistribution {
            width,
            height,
            row_cdf: cdf(&row_w),
            col_cdf,
            cell_pdf,
            row_cos,
        })
    }

    /// The distribution of a sky of luminance `luminance(d)` at unit direction `d` (+Y
    /// zenith), on a `width` × `height` grid. Each cell is weighted by the largest value at
    /// its centre and corners, so a cell where the sky is positive anywhere is sampled
    /// (the estimate stays unbiased when the sky varies within a cell).
    pub fn from_function(
        width: u32,
        height: u32,
        luminance: impl Fn(Vec3A) -> f32,
    ) -> Option<Self> {
        let at = |u: f64, v: f64| {
            let d = direction_at(u as f32, (std::f64::consts::PI * v).cos() as f32);
            luminance(d).max(0.0)
        };
        let (w, h) = (width as f64, height as f64);
        Self::from_cells(width, height, |c, r| {
            let (u0, u1) = (c as f64 / w, (c + 1) as f64 / w);
            let (v0, v1) = (r as f64 / h, (r + 1) as f64 / h);
            [
                at(0.5 * (u0 + u1), 0.5 * (v0 + v1)),
                at(u0, v0),
                at(u1, v0),
                at(u0, v1),
                at(u1, v1),
            ]
            .into_iter()
            .fold(0.0, f32::max)
        })
    }

    /// A direction (in the grid's frame) from two uniform numbers, with its pdf in solid
    /// angle (sr⁻¹).
    #[inline(always)]
    pub fn sample(&self, u: (f32, f32)) -> (Vec3A, f32) {
        let (r, t_row) = pick(&self.row_cdf, u.0);
        let w = self.width as usize;
        let (c, t_col) = pick(&self.col_cdf[r * w..(r + 1) * w], u.1);
        // Uniform in solid angle within the cell: φ uniform, cos θ uniform.
        let (c0, c1) = self.row_cos[r];
        let cos_theta = c0 + (c1 - c0) * t_row;
        let d = direction_at((c as f32 + t_col) / self.width as f32, cos_theta);
        (d, self.cell_pdf[r * w + c])
    }

    /// The pdf in solid angle (sr⁻¹) of direction `d` (in the grid's frame).
    #[inline(always)]
    pub fn pdf(&self, d: Vec3A) -> f32 {
        let (u, v) = direction_to_uv(d);
        let (c, r) = cell_of(u, v, self.width, self.height);
        self.cell_pdf[(r * self.width + c) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SkyModel;

    /// ∫ pdf dω over the sphere by midpoint quadrature on a grid 12 times finer than the
    /// cells.
    fn integral(d: &SkyDistribution) -> f64 {
        let (nu, nv) = (12 * d.width, 12 * d.height);
        let mut s = 0.0;
        for j in 0..nv {
            let (c0, c1) = row_cosines(j, nv);
            let ct = 0.5 * (c0 + c1);
            for i in 0..nu {
                let dir = direction_at((i as f32 + 0.5) / nu as f32, ct as f32);
                s += d.pdf(dir) as f64 * (c0 - c1) * 2.0 * std::f64::consts::PI / nu as f64;
            }
        }
        s
    }

    #[test]
    fn pdf_integrates_to_one_and_samples_follow_it() {
        // A sky with one bright cell and a dim rest.
        let dist =
            SkyDistribution::from_cells(16, 8, |c, r| if (c, r) == (5, 2) { 1000.0 } else { 1.0 })
                .unwrap();
        assert!((integral(&dist) - 1.0).abs() < 1e-3);
        // The share of samples in the bright cell is its probability, L Ω / Σ L Ω.
        let (c0, c1) = row_cosines(2, 8);
        let dphi = 2.0 * std::f64::consts::PI / 16.0;
        let total: f64 = (0..8)
            .map(|r| {
                let (a, b) = row_cosines(r, 8);
                16.0 * dphi * (a - b)
            })
            .sum::<f64>()
            + 999.0 * dphi * (c0 - c1);
        let expected = 1000.0 * dphi * (c0 - c1) / total;
        let n = 100_000;
        let mut sampler =
            crate::render::sampler::Sampler::new(7, crate::render::sampler::Stream::Pixel(0), 0);
        let mut hits = 0;
        for _ in 0..n {
            let (d, pdf) = dist.sample(sampler.next_2d());
            assert!((pdf - dist.pdf(d)).abs() <= 1e-3 * pdf, "{d} {pdf}");
            let (u, v) = direction_to_uv(d);
            if cell_of(u, v, 16, 8) == (5, 2) {
                hits += 1;
            }
        }
        let p = hits as f64 / n as f64;
        let se = (expected * (1.0 - expected) / n as f64).sqrt();
        assert!((p - expected).abs() < 4.0 * se, "{p} vs {expected} ± {se}");
    }

    #[test]
    fn an_analytic_sky_is_sampled_wherever_it_shines() {
        // The overcast sky (nothing below the horizon) on an odd grid, whose middle row
        // straddles the horizon.
        let sky = |d: Vec3A| SkyModel::CieOvercast.relative_luminance(d);
        let dist = SkyDistribution::from_function(32, 15, sky).unwrap();
        assert!((integral(&dist) - 1.0).abs() < 1e-3);
        for j in 0..15 {
            let (c0, c1) = row_cosines(j, 15);
            let dir = direction_at(0.3, (0.5 * (c0 + c1)) as f32);
            if c0 > 0.0 {
                assert!(dist.pdf(dir) > 0.0, "row {j}");
            }
        }
        assert!(SkyDistribution::from_function(8, 4, |_| 0.0).is_none());
    }

    /// Standard error of the horizontal illuminance at a fixed sample count from a map with
    /// a small bright sun, importance-sampled against cosine-sampled (the sky's sampling
    /// before maps); prints both. `cargo test --release --lib sun_patch -- --nocapture`.
    #[test]
    fn sun_patch_standard_error_importance_against_cosine() {
        use crate::scene::envmap::EnvMap;
        let (w, h) = (512u32, 256u32);
        // A 1000 cd/m² sky and a 2 × 2 texel sun (1.4° across) of 2·10⁸ cd/m², 35° above
        // the horizon. Enough samples for the cosine-sampled estimate to find the sun.
        let sun = |c: u32, r: u32| (100..102).contains(&c) && (78..80).contains(&r);
        let texels = (0..w * h)
            .map(|i| {
                let (c, r) = (i % w, i / w);
                [if sun(c, r) { 2e8 } else { 1000.0 }; 3]
            })
            .collect();
        let map = EnvMap::new("sun".into(), "test", w, h, texels, 0.0);
        let expected = map.horizontal_illuminance_lux();
        let t = &map.texels_cd_m2;
        let dist = SkyDistribution::from_cells(w, h, |c, r| {
            crate::color::luminance(t[(r * w + c) as usize])
        })
        .unwrap();
        let n = 1u64 << 20;
        let estimate = |f: &dyn Fn(&mut crate::render::sampler::Sampler) -> f64| {
            let (mut s, mut s2) = (0.0, 0.0);
            for i in 0..n {
                let mut sampler = crate::render::sampler::Sampler::new(
                    3,
                    crate::render::sampler::Stream::Diffusor(0),
                    i,
                );
                let x = f(&mut sampler);
                s += x;
                s2 += x * x;
            }
            let mean = s / n as f64;
            let var = (s2 / n as f64 - mean * mean).max(0.0);
            (mean, (var / (n - 1) as f64).sqrt())
        };
        let lum = |d: Vec3A| crate::color::luminance(map.radiance_map_frame(d).into()) as f64;
        let (e_is, se_is) = estimate(&|s| {
            let (d, pdf) = dist.sample(s.next_2d());
            lum(d) * d.y.max(0.0) as f64 / pdf as f64
        });
        let (e_cos, se_cos) = estimate(&|s| {
            let (a, b) = s.next_2d();
            let d = crate::render::sampling::cosine_hemisphere(a, b);
            // The hemisphere about +Y: the local frame's +Z is the normal.
            let d = Vec3A::new(d.x, d.z, d.y);
            lum(d) * std::f64::consts::PI
        });
        eprintln!(
            "sun patch, {n} samples, horizontal illuminance (quadrature {expected:.1} lux): \
             importance {e_is:.1} ± {se_is:.1} lux, cosine {e_cos:.1} ± {se_cos:.1} lux, \
             standard error ratio {:.1}",
            se_cos / se_is
        );
        assert!((e_is - expected).abs() < 4.0 * se_is + 1e-6 * expected);
        assert!((e_cos - expected).abs() < 4.0 * se_cos + 1e-6 * expected);
        assert!(se_cos > 10.0 * se_is, "{se_cos} vs {se_is}");
    }
}
