//! The first pass over an image: its largest channel value (the histogram's top) and
//! where its first non-finite pixel is, if any.

use super::CHUNK;
use crate::tonemap::select::max_sel;
use rayon::prelude::*;

/// Largest channel value (negatives count as 0), or the index of the first non-finite
/// pixel. One bandwidth-bound pass; max and "any non-finite" are order-free.
pub(super) fn max_component_checked(rgb: &[[f32; 3]]) -> std::result::Result<f64, usize> {
    let arch = pulp::Arch::new();
    let (m, bad) = rgb
        .par_chunks(CHUNK)
        .map(|ch| arch.dispatch(MaxAndFinite(ch.as_flattened())))
        .reduce(|| (0.0f32, false), |a, b| (max_sel(a.0, b.0), a.1 | b.1));
    if bad {
        // Error path only: the exact first position.
        Err(rgb
            .par_iter()
            .position_first(|c| c.iter().any(|v| !v.is_finite()))
            .unwrap_or(0))
    } else {
        Ok(m as f64)
    }
}

/// The largest of some values (at least 0) and whether any is non-finite, in [`LANES`]
/// independent lanes, compiled for the widest vector ISA by pulp's dispatch. One running
/// maximum would be a chain of dependent `maxss`, three a pixel, which runs at a fraction of
/// the memory bandwidth (docs/performance.md).
struct MaxAndFinite<'a>(&'a [f32]);

/// Lanes of [`MaxAndFinite`] (one AVX-512 vector).
const LANES: usize = 16;

impl pulp::WithSimd for MaxAndFinite<'_> {
    type Output = (f32, bool);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> (f32, bool) {
        let (body, tail) = self.0.as_chunks::<LANES>();
        let mut top = [0.0f32; LANES];
        // x·0 is ±0 for a finite x and NaN for ±∞ or NaN, and NaN survives the sum.
        let mut nonfinite = [0.0f32; LANES];
        for c in body {
            for i in 0..LANES {
                top[i] = max_sel(top[i], c[i]);
                nonfinite[i] += c[i] * 0.0;
            }
        }
        for &x in tail {
            top[0] = max_sel(top[0], x);
            nonfinite[0] += x * 0.0;
        }
        let m = top.iter().fold(0.0f32, |a, &b| max_sel(a, b));
        (m, nonfinite.iter().any(|&z| z != 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::RadianceImage;
    use crate::tonemap::ImageStats;

    /// The lane-parallel maximum equals a plain one, and every non-finite value is caught
    /// wherever it sits (in the vector body, in a chunk's short tail, in the last chunk),
    /// with the exact first pixel reported.
    #[test]
    fn max_component_and_nonfinite_pixels() {
        let n = 2 * CHUNK + 7; // the last chunk's 21 values leave a 5-value tail
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let v = ((i * 7919) % 1013) as f32 * 0.37 - 40.0;
                [v, -v, 0.5 * v]
            })
            .collect();
        let plain = rgb.iter().flatten().fold(0.0f32, |a, &b| a.max(b));
        assert_eq!(max_component_checked(&rgb), Ok(plain as f64));
        assert_eq!(max_component_checked(&[[-1.0, -2.0, -0.0]]), Ok(0.0));
        let first_bad = |rgb: &[[f32; 3]]| max_component_checked(rgb).err();
        for at in [0, 5, CHUNK - 1, CHUNK, n - 2, n - 1] {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for channel in 0..3 {
                    let mut img = RadianceImage::new(n, 1);
                    img.rgb.clone_from(&rgb);
                    img.rgb[at][channel] = bad;
                    assert_eq!(first_bad(&img.rgb), Some(at), "{bad} at {at}.{channel}");
                    // A second one later does not change which pixel is reported.
                    img.rgb[n - 1][2 - channel] = f32::NAN;
                    assert_eq!(first_bad(&img.rgb), Some(at), "{bad} at {at}.{channel}");
                    let err = ImageStats::from_image(&img).unwrap_err().to_string();
                    assert!(
                        err.contains(&format!("pixel ({at}, 0) is not finite")),
                        "{err}"
                    );
                }
            }
        }
    }
}
