//! The CIE standard general sky (ISO 15469:2004 / CIE S 011/E:2003): fifteen relative
//! luminance distributions, each the product of a gradation function of the zenith angle and
//! an indicatrix function of the angular distance from the sun, with the standard's table of
//! the parameters a–e; and the horizontal illuminance of such a sky by quadrature.
//!
//! L(Z, χ) / L_z = f(χ) φ(Z) / (f(Z_s) φ(0)), with φ(Z) = 1 + a exp(b / cos Z) (φ = 1 at the
//! horizon) and f(χ) = 1 + c [exp(d χ) − exp(d π/2)] + e cos²χ, where Z is the element's zenith
//! angle, Z_s the sun's and χ the angle between the element and the sun.

use glam::Vec3A;

/// The standard's gradation (a, b) and indicatrix (c, d, e) parameters of types 1 to 15
/// (ISO 15469:2004 / CIE S 011: its table of the fifteen types, six gradation and six
/// indicatrix groups combined).
pub const PARAMETERS: [[f64; 5]; 15] = [
    [4.0, -0.70, 0.0, -1.0, 0.00],
    [4.0, -0.70, 2.0, -1.5, 0.15],
    [1.1, -0.80, 0.0, -1.0, 0.00],
    [1.1, -0.80, 2.0, -1.5, 0.15],
    [0.0, -1.00, 0.0, -1.0, 0.00],
    [0.0, -1.00, 2.0, -1.5, 0.15],
    [0.0, -1.00, 5.0, -2.5, 0.30],
    [0.0, -1.00, 10.0, -3.0, 0.45],
    [-1.0, -0.55, 2.0, -1.5, 0.15],
    [-1.0, -0.55, 5.0, -2.5, 0.30],
    [-1.0, -0.55, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 24.0, -2.8, 0.15],
];

/// The parameters of type `sky_type` (1–15).
fn parameters(sky_type: u8) -> [f64; 5] {
    PARAMETERS[(sky_type.clamp(1, 15) - 1) as usize]
}

/// Whether the type's luminance depends on where the sun is (its indicatrix is not constant).
pub fn needs_sun(sky_type: u8) -> bool {
    let [_, _, c, _, e] = parameters(sky_type);
    c != 0.0 || e != 0.0
}

fn gradation(a: f64, b: f64, cos_z: f64) -> f64 {
    if cos_z <= 0.0 {
        1.0
    } else {
        1.0 + a * (b / cos_z).exp()
    }
}

fn indicatrix(c: f64, d: f64, e: f64, chi: f64) -> f64 {
    1.0 + c * ((d * chi).exp() - (d * std::f64::consts::FRAC_PI_2).exp()) + e * chi.cos().powi(2)
}

/// L/L_z of type `sky_type` in unit direction `dir` (+Y the zenith) with the sun in unit
/// direction `sun`; 0 below the horizon.
pub fn relative_luminance(sky_type: u8, sun: [f32; 3], dir: Vec3A) -> f64 {
    if dir.y <= 0.0 {
        return 0.0;
    }
    let [a, b, c, d, e] = parameters(sky_type);
    let sun = Vec3A::from(sun).as_dvec3();
    let dir = dir.as_dvec3();
    // atan2 of |a × b| and a · b keeps χ accurate near the sun, where acos loses it.
    let chi = dir.cross(sun).length().atan2(dir.dot(sun));
    let zs = sun.y.clamp(-1.0, 1.0).acos();
    indicatrix(c, d, e, chi) * gradation(a, b, dir.y)
        / (indicatrix(c, d, e, zs) * gradation(a, b, 1.0))
}

/// E_h / L_z of type `sky_type` with the sun at `sun`: ∫ (L/L_z) cos Z dω over the upper
/// hemisphere by the midpoint rule in u = cos²Z (so that dω cos Z = ½ du dα) and in the
/// azimuth α, on 256 × 512 cells; the integrand is smooth, so the rule converges fast (its
/// error is far below the renderer's noise).
pub fn horizontal_factor(sky_type: u8, sun: [f32; 3]) -> f64 {
    const NU: usize = 256;
    const NA: usize = 512;
    let mut sum = 0.0;
    for i in 0..NU {
        let u = (i as f64 + 0.5) / NU as f64;
        let cos_z = u.sqrt();
        let sin_z = (1.0 - u).sqrt();
        for j in 0..NA {
            let alpha = std::f64::consts::TAU * (j as f64 + 0.5) / NA as f64;
            let dir = Vec3A::new(
                (sin_z * alpha.cos()) as f32,
                cos_z as f32,
                (sin_z * alpha.sin()) as f32,
            );
            sum += relative_luminance(sky_type, sun, dir);
        }
    }
    // ∫∫ ½ du dα over [0,1] × [0, 2π] = π; each cell is ½ · (1/NU) · (2π/NA).
    sum * std::f64::consts::PI / (NU * NA) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_type_integrates_to_pi() {
        // Type 5 (a = 0, c = 0, e = 0) is uniform above the horizon: E_h / L_z = π.
        let f = horizontal_factor(5, [0.0, 1.0, 0.0]);
        assert!((f - std::f64::consts::PI).abs() < 1e-6, "{f}");
    }
}
