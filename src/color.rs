//! Colour science, defined once for the crate: linear Rec.709 RGB in absolute photometric
//! units, its luminance weights, the RGB → CIE XYZ matrix and the scotopic luminance it
//! feeds, the sRGB transfer function, and the display encodings (sRGB or a power law) with
//! their 8-bit codes.
//!
//! Convention (the render issue): every RGB channel is in cd/m² and
//! Y = 0.2126 R + 0.7152 G + 0.0722 B is luminance in cd/m². [`LUMA`] holds the exact
//! weights colour science derives for the Rec.709 primaries and the D65 white
//! (docs/operators.md), to eight digits; they round to the four-digit ones above.

/// Rec.709/D65 luminance weights of R, G, B, in f64: Y in f64 arithmetic with them gives a
/// grey pixel Y = L (f32 weights would not sum to 1 in f32 arithmetic).
pub const LUMA: [f64; 3] = [0.212_639_01, 0.715_168_68, 0.072_192_32];
/// The luminance weights as ITU-R BT.709 publishes them (item 3.2, four digits), which
/// [`LUMA`] rounds to. The display luminance of the tone-mapped-image analysis
/// (`analysis::display_y`) uses them, so its figures keep the digits they were made with.
pub const LUMA_BT709_PUBLISHED: [f64; 3] = [0.2126, 0.7152, 0.0722];
/// Rec.709 luminance weight of red, in f32 (the nearest f32 to [`LUMA`]`[0]`).
pub const LUMA_R: f32 = LUMA[0] as f32;
/// Rec.709 luminance weight of green, in f32.
pub const LUMA_G: f32 = LUMA[1] as f32;
/// Rec.709 luminance weight of blue, in f32.
pub const LUMA_B: f32 = LUMA[2] as f32;

/// Luminance Y of a linear Rec.709 RGB triple in f32 arithmetic (same unit as the input).
#[inline]
pub fn luminance(rgb: [f32; 3]) -> f32 {
    LUMA_R * rgb[0] + LUMA_G * rgb[1] + LUMA_B * rgb[2]
}

/// Luminance Y of a linear Rec.709 RGB triple in f64 arithmetic with the f64 weights
/// [`LUMA`] (same unit as the input): for sums over many pixels and the tone mapping's
/// reference path.
#[inline]
pub fn luminance_f64(rgb: [f32; 3]) -> f64 {
    LUMA[0] * rgb[0] as f64 + LUMA[1] * rgb[1] as f64 + LUMA[2] * rgb[2] as f64
}

/// Scale `color` (any linear RGB) so that its luminance is `y`; a black colour gives grey.
pub fn with_luminance(color: [f32; 3], y: f32) -> [f32; 3] {
    let yc = luminance(color);
    if yc <= 0.0 {
        [y, y, y]
    } else {
        let k = y / yc;
        [color[0] * k, color[1] * k, color[2] * k]
    }
}

/// Rec.709 (sRGB primaries) RGB → CIE XYZ for the D65 white, row by row (X, Y, Z), as
/// Lindbloom publishes it. Its Y row is his rounding of the luminance weights, not
/// [`LUMA`] (they differ in the fifth digit); only the scotopic luminance uses the matrix,
/// and the tone mapping's outputs are fixed by these digits.
pub const RGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.412_456_4, 0.357_576_1, 0.180_437_5],
    [0.212_672_9, 0.715_152_2, 0.072_175_0],
    [0.019_333_9, 0.119_192_0, 0.950_304_1],
];

/// Rec.709 RGB → CIE XYZ (D65) with [`RGB_TO_XYZ`].
#[inline]
pub fn rgb_to_xyz(c: [f32; 3]) -> [f64; 3] {
    let (r, g, b) = (c[0] as f64, c[1] as f64, c[2] as f64);
    let [mx, my, mz] = RGB_TO_XYZ;
    // Written out: the statistics pass calls this per pixel, and `array::map` can stay an
    // out-of-line call there.
    [
        mx[0] * r + mx[1] * g + mx[2] * b,
        my[0] * r + my[1] * g + my[2] * b,
        mz[0] * r + mz[1] * g + mz[2] * b,
    ]
}

/// Scotopic luminance `V = Y·[1.33·(1 + (Y+Z)/X) − 1.68]` (docs/operators.md, ferwerda96),
/// scotopic cd/m² for RGB in cd/m²; 0 if X ≤ 0.
#[inline]
pub fn scotopic_luminance(c: [f32; 3]) -> f64 {
    let [x, y, z] = rgb_to_xyz(c);
    if x <= 0.0 {
        0.0
    } else {
        (y * (1.33 * (1.0 + (y + z) / x) - 1.68)).max(0.0)
    }
}

/// V/Y of a grey pixel (≈ 2.5729 for the D65 white): scotopic per photopic luminance.
pub fn grey_scotopic_ratio() -> f64 {
    scotopic_luminance([1.0, 1.0, 1.0]) / luminance_f64([1.0, 1.0, 1.0])
}

/// sRGB electro-optical decoding of one 8-bit code value to linear [0, 1].
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encoding (IEC 61966-2-1) of a linear display value in [0, 1].
pub fn linear_to_srgb(n: f32) -> f32 {
    let n = n.clamp(0.0, 1.0);
    if n <= 0.003_130_8 {
        12.92 * n
    } else {
        1.055 * n.powf(1.0 / 2.4) - 0.055
    }
}

/// How linear display values n ∈ [0, 1] are encoded for the file.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Encoding {
    /// IEC 61966-2-1 sRGB transfer function.
    Srgb,
    /// Pure power law `n^(1/γ)`.
    Gamma(f64),
}

/// Encode a linear value with `encoding` (clipped to [0, 1] first; NaN → 0).
#[inline]
pub fn encode(encoding: Encoding, n: f32) -> f32 {
    let n = if n > 0.0 { n.min(1.0) } else { 0.0 };
    match encoding {
        Encoding::Srgb => linear_to_srgb(n),
        Encoding::Gamma(g) => n.powf((1.0 / g) as f32),
    }
}

/// 8-bit code `round(255 V)`.
#[inline]
pub fn encode_8bit(encoding: Encoding, n: f32) -> u8 {
    (encode(encoding, n) * 255.0).round().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn weights_sum_to_one_and_round_to_issue_values() {
        assert!((LUMA_R + LUMA_G + LUMA_B - 1.0).abs() < 1e-6);
        assert!((LUMA.iter().sum::<f64>() - 1.0).abs() < 1e-7);
        for (l, p) in LUMA.iter().zip(LUMA_BT709_PUBLISHED) {
            assert!((l - p).abs() < 5e-5, "{l} does not round to {p}");
        }
    }
    #[test]
    fn with_luminance_hits_target() {
        let c = with_luminance([1.0, 0.5, 0.25], 10.0);
        assert!((luminance(c) - 10.0).abs() < 1e-4);
    }
    /// The matrix's white (RGB 1, 1, 1) is D65, XYZ (0.95047, 1, 1.08883) to the matrix's
    /// digits, and its Y row agrees with the luminance weights to 1e-4.
    #[test]
    fn xyz_white_is_d65() {
        let [x, y, z] = rgb_to_xyz([1.0; 3]);
        assert!(
            (x - 0.95047).abs() < 1e-6 && (y - 1.0).abs() < 1e-6,
            "{x} {y}"
        );
        assert!((z - 1.08883).abs() < 1e-5, "{z}");
        for (w, l) in RGB_TO_XYZ[1].iter().zip(LUMA) {
            assert!((w - l).abs() < 1e-4);
        }
    }
}
