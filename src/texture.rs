//! Texture addressing as glTF samplers define it: the `KHR_texture_transform` of a texture
//! reference, the wrap mode of each axis, and the texels a bilinear (or nearest) lookup
//! reads. Shading and the accelerator's alpha test both address textures through here, so
//! they read the same texels.

use crate::scene::{TextureRef, TextureSampling, Wrap};
use glam::Vec2;

/// The texture coordinate a reference reads at the mesh's coordinate `uv`.
#[inline(always)]
pub fn transformed_uv(t: &TextureRef, uv: Vec2) -> Vec2 {
    match &t.transform {
        Some(a) => a.transform_point2(uv),
        None => uv,
    }
}

/// The four texels around a texture coordinate (column pair `xs`, row pair `ys`, already
/// wrapped into the image) and the bilinear weights of the second of each pair.
#[derive(Debug, Clone, Copy)]
pub struct Footprint {
    /// Columns.
    pub xs: [usize; 2],
    /// Rows.
    pub ys: [usize; 2],
    /// Weight of `xs[1]`.
    pub fx: f32,
    /// Weight of `ys[1]`.
    pub fy: f32,
}

impl Footprint {
    /// The footprint at texture coordinate `uv` (after any transform) of a `width` ×
    /// `height` image; None for an empty image. With `sampling.nearest` both weights are
    /// zero: the first texel of each pair is the one under `uv`.
    #[inline(always)]
    pub fn new(width: u32, height: u32, uv: Vec2, sampling: TextureSampling) -> Option<Self> {
        let (w, h) = (width as usize, height as usize);
        if w == 0 || h == 0 {
            return None;
        }
        let (xs, fx) = axis(uv.x, w, sampling.wrap_s, sampling.nearest);
        let (ys, fy) = axis(uv.y, h, sampling.wrap_t, sampling.nearest);
        Some(Footprint { xs, ys, fx, fy })
    }

    /// Index into a row-major texel array of width `width` of texel (`dx`, `dy`) ∈ {0, 1}².
    #[inline(always)]
    pub fn index(&self, width: u32, dx: usize, dy: usize) -> usize {
        self.ys[dy] * width as usize + self.xs[dx]
    }
}

/// One axis of a footprint: the texel pair around coordinate `c` of an `n`-texel axis and
/// the weight of the second. Texel `i`'s centre is at (i + ½)/n.
#[inline(always)]
fn axis(c: f32, n: usize, wrap: Wrap, nearest: bool) -> ([usize; 2], f32) {
    let x = if nearest {
        c * n as f32
    } else {
        c * n as f32 - 0.5
    };
    let floor = x.floor();
    let frac = if nearest { 0.0 } else { x - floor };
    let i = floor as i64;
    let pair = match wrap {
        Wrap::Repeat => {
            // Wrap once; the +1 neighbour wraps to 0.
            let a = repeat(i, n);
            [a, if a + 1 == n { 0 } else { a + 1 }]
        }
        Wrap::ClampToEdge => [clamp(i, n), clamp(i.saturating_add(1), n)],
        Wrap::MirroredRepeat => [mirror(i, n), mirror(i.saturating_add(1), n)],
    };
    (pair, frac)
}

/// `i` repeat-wrapped into `0..n`: a texel index inside the texture (the common case)
/// needs no integer division.
#[inline(always)]
fn repeat(i: i64, n: usize) -> usize {
    if (0..n as i64).contains(&i) {
        i as usize
    } else {
        i.rem_euclid(n as i64) as usize
    }
}

#[inline(always)]
fn clamp(i: i64, n: usize) -> usize {
    i.clamp(0, n as i64 - 1) as usize
}

/// OpenGL's MIRRORED_REPEAT of texel index `i`: tiles of `n` texels, odd tiles reversed.
#[inline(always)]
fn mirror(i: i64, n: usize) -> usize {
    let n = n as i64;
    let m = i.rem_euclid(2 * n);
    (if m < n { m } else { 2 * n - 1 - m }) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampling(wrap: Wrap) -> TextureSampling {
        TextureSampling {
            wrap_s: wrap,
            wrap_t: wrap,
            nearest: false,
        }
    }

    /// Texel indices of each mode at and beyond the edges of a 4-texel axis, written out
    /// from the OpenGL definitions.
    #[test]
    fn wrap_modes_index_texels_as_opengl_defines() {
        // Coordinates at texel centres, so the footprint's first texel is the one there.
        let centre = |i: i32| (i as f32 + 0.5) / 4.0;
        let cases: [(Wrap, [(i32, usize); 6]); 3] = [
            (
                Wrap::Repeat,
                [(-5, 3), (-1, 3), (0, 0), (3, 3), (4, 0), (9, 1)],
            ),
            (
                Wrap::ClampToEdge,
                [(-5, 0), (-1, 0), (0, 0), (3, 3), (4, 3), (9, 3)],
            ),
            (
                Wrap::MirroredRepeat,
                [(-5, 3), (-1, 0), (0, 0), (3, 3), (4, 3), (9, 1)],
            ),
        ];
        for (wrap, expect) in cases {
            for (i, want) in expect {
                let f = Footprint::new(4, 1, Vec2::new(centre(i), 0.5), sampling(wrap)).unwrap();
                assert_eq!((f.xs[0], f.fx), (want, 0.0), "{wrap:?} texel {i}");
            }
        }
    }

    #[test]
    fn nearest_reads_the_texel_under_the_coordinate() {
        let s = TextureSampling {
            nearest: true,
            ..TextureSampling::default()
        };
        let f = Footprint::new(4, 2, Vec2::new(0.49, 0.51), s).unwrap();
        assert_eq!((f.xs[0], f.ys[0], f.fx, f.fy), (1, 1, 0.0, 0.0));
    }
}
