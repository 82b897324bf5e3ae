//! Linear Rec.709 RGB in absolute photometric units and the luminance weights.
//!
//! Convention (the render issue): every RGB channel is in cd/m² and
//! Y = 0.2126 R + 0.7152 G + 0.0722 B is luminance in cd/m². The weights below are the
//! exact ones colour science derives for Rec.709/D65 (docs/operators.md); they round to the
//! four-digit ones.

/// Rec.709 luminance weight of red.
pub const LUMA_R: f32 = 0.212_639;
/// Rec.709 luminance weight of green.
pub const LUMA_G: f32 = 0.715_168_68;
/// Rec.709 luminance weight of blue.
pub const LUMA_B: f32 = 0.072_192_32;

/// Luminance Y of a linear Rec.709 RGB triple (same unit as the input).
#[inline]
pub fn luminance(rgb: [f32; 3]) -> f32 {
    LUMA_R * rgb[0] + LUMA_G * rgb[1] + LUMA_B * rgb[2]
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

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn weights_sum_to_one_and_round_to_issue_values() {
        assert!((LUMA_R + LUMA_G + LUMA_B - 1.0).abs() < 1e-6);
        assert!((LUMA_R - 0.2126).abs() < 1e-4 && (LUMA_G - 0.7152).abs() < 1e-4);
    }
    #[test]
    fn with_luminance_hits_target() {
        let c = with_luminance([1.0, 0.5, 0.25], 10.0);
        assert!((luminance(c) - 10.0).abs() < 1e-4);
    }
}
