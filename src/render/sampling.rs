//! Monte Carlo warps and an orthonormal frame; no random state here.

use glam::Vec3A;
use std::f32::consts::PI;

/// An orthonormal basis with `n` as local +z.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Tangent (local x).
    pub s: Vec3A,
    /// Bitangent (local y).
    pub t: Vec3A,
    /// Normal (local z).
    pub n: Vec3A,
}

impl Frame {
    /// Frame around a unit normal (Duff et al. 2017, branchless ONB).
    #[inline]
    pub fn new(n: Vec3A) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        Frame {
            s: Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
            t: Vec3A::new(b, sign + n.y * n.y * a, -n.y),
            n,
        }
    }
    /// World → local.
    #[inline]
    pub fn to_local(&self, v: Vec3A) -> Vec3A {
        Vec3A::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
    /// Local → world.
    #[inline]
    pub fn to_world(&self, v: Vec3A) -> Vec3A {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Cosine-weighted direction on the +z hemisphere (Malley's method, concentric disk).
#[inline]
pub fn cosine_hemisphere(u: f32, v: f32) -> Vec3A {
    let (dx, dy) = concentric_disk(u, v);
    let z = (1.0 - dx * dx - dy * dy).max(0.0).sqrt();
    Vec3A::new(dx, dy, z)
}

/// (sin x, cos x) for |x| ≤ π/4 by Taylor polynomials (errors below 3e-7 and 3e-8 at
/// the ends): the warps only ever need this range, and libm's general `sincosf` pays for
/// a range reduction they do not need.
#[inline]
pub fn sin_cos_eighth(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let sin = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0))));
    let cos = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0))));
    (sin, cos)
}

/// (sin 2πu, cos 2πu) for u in [0, 1): reduced to the nearest quarter turn, then
/// [`sin_cos_eighth`]. The reference of [`sin_cos_turns_select`].
#[cfg(test)]
pub fn sin_cos_turns(u: f32) -> (f32, f32) {
    let t = 4.0 * u;
    let q = (t + 0.5).floor();
    let (s, c) = sin_cos_eighth((t - q) * (PI / 2.0));
    match (q as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Shirley–Chiu concentric map of the unit square to the unit disk.
#[inline]
pub fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    let a = 2.0 * u - 1.0;
    let b = 2.0 * v - 1.0;
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    if a.abs() > b.abs() {
        // φ = π/4 · b/a
        let (s, c) = sin_cos_eighth((PI / 4.0) * (b / a));
        (a * c, a * s)
    } else {
        // φ = π/2 − θ with θ = π/4 · a/b: cos φ = sin θ, sin φ = cos θ.
        let (s, c) = sin_cos_eighth((PI / 4.0) * (a / b));
        (b * s, b * c)
    }
}

/// [`sin_cos_turns`] with the quadrant chosen by selects instead of a `match`, for SIMD
/// lanes (the same bits; tested).
#[inline(always)]
pub fn sin_cos_turns_select(u: f32) -> (f32, f32) {
    let t = 4.0 * u;
    let q = (t + 0.5).floor();
    let (s, c) = sin_cos_eighth((t - q) * (PI / 2.0));
    // q is a whole number in [0, 4]; its quadrant q mod 4, exactly, in floats (an
    // integer conversion kept the compiler from vectorising the callers' loops).
    let q = q - 4.0 * (0.25 * q).floor();
    let sin = if q == 0.0 {
        s
    } else if q == 1.0 {
        c
    } else if q == 2.0 {
        -s
    } else {
        -c
    };
    let cos = if q == 0.0 {
        c
    } else if q == 1.0 {
        -s
    } else if q == 2.0 {
        -c
    } else {
        s
    };
    (sin, cos)
}

/// [`concentric_disk`] with both cases as one computation and selects, for SIMD lanes (the
/// same bits; tested).
#[inline(always)]
pub fn concentric_disk_select(u: f32, v: f32) -> (f32, f32) {
    let a = 2.0 * u - 1.0;
    let b = 2.0 * v - 1.0;
    let a_major = a.abs() > b.abs();
    let (major, minor) = if a_major { (a, b) } else { (b, a) };
    let (s, c) = sin_cos_eighth((PI / 4.0) * (minor / major));
    let (along, across) = (major * c, major * s);
    let centre = (a == 0.0) & (b == 0.0);
    let x = if a_major { along } else { across };
    let y = if a_major { across } else { along };
    (if centre { 0.0 } else { x }, if centre { 0.0 } else { y })
}

/// Uniform point on a triangle as barycentrics (b1, b2) of vertices 1 and 2.
#[inline]
pub fn uniform_triangle(u: f32, v: f32) -> (f32, f32) {
    // Square-root parameterisation: b0 = 1 − √u.
    let su = u.sqrt();
    (su * (1.0 - v), su * v)
}

/// Power heuristic (β = 2) weight of strategy `a` against `b`.
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let a2 = pdf_a * pdf_a;
    let b2 = pdf_b * pdf_b;
    if a2 + b2 == 0.0 {
        0.0
    } else if a2.is_infinite() {
        1.0
    } else {
        a2 / (a2 + b2)
    }
}

/// [`power_heuristic`]`(pdf_a, pdf_b) / pdf_a` (the MIS weight of a light sample divided
/// by its pdf) with one division: `pdf_a / (pdf_a² + pdf_b²)`; 0 where either is not
/// finite or both are 0, as the quotient's limit.
#[inline]
pub fn power_heuristic_over_pdf(pdf_a: f32, pdf_b: f32) -> f32 {
    let d = pdf_a * pdf_a + pdf_b * pdf_b;
    if d > 0.0 && d.is_finite() {
        pdf_a / d
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The select forms give the bits of the branching forms, on a grid that includes the
    /// quadrant and octant boundaries, the centre and the ends of [0, 1).
    #[test]
    fn select_forms_match_branching_forms() {
        let n = 4096;
        let mut us: Vec<f32> = (0..=n).map(|i| i as f32 / n as f32).collect();
        us.extend([
            0.5,
            0.125,
            0.375,
            0.625,
            0.875,
            1.0 - f32::EPSILON / 2.0,
            1e-9,
        ]);
        let bits = |(a, b): (f32, f32)| (a.to_bits(), b.to_bits());
        for &u in &us {
            assert_eq!(
                bits(sin_cos_turns_select(u)),
                bits(sin_cos_turns(u)),
                "u {u}"
            );
        }
        for (i, &u) in us.iter().enumerate().step_by(7) {
            for &v in us.iter().skip(i % 5).step_by(5) {
                let got = bits(concentric_disk_select(u, v));
                assert_eq!(got, bits(concentric_disk(u, v)), "({u}, {v})");
            }
        }
    }
    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3A::Z,
            -Vec3A::Z,
            Vec3A::new(0.3, -0.5, 0.2).normalize(),
            Vec3A::X,
        ] {
            let f = Frame::new(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5 && (f.t.length() - 1.0).abs() < 1e-5);
            assert!(
                f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5
            );
            let v = Vec3A::new(0.1, 0.7, -0.2);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }
    #[test]
    fn fast_sin_cos_match_std() {
        for i in 0..=20_000 {
            let x = (i as f32 / 20_000.0 - 0.5) * (PI / 2.0);
            let (s, c) = sin_cos_eighth(x);
            assert!(
                (s - x.sin()).abs() < 4e-7 && (c - x.cos()).abs() < 2e-7,
                "x = {x}"
            );
        }
        for i in 0..100_000 {
            let u = i as f32 / 100_000.0;
            let (s, c) = sin_cos_turns(u);
            let phi = 2.0 * std::f64::consts::PI * u as f64;
            assert!(
                (s as f64 - phi.sin()).abs() < 1e-6 && (c as f64 - phi.cos()).abs() < 1e-6,
                "u = {u}: {s} {c}"
            );
        }
        // The concentric map equals Shirley–Chiu's with libm's sin/cos.
        for i in 0..200 {
            for j in 0..200 {
                let (u, v) = ((i as f32 + 0.5) / 200.0, (j as f32 + 0.5) / 200.0);
                let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
                let (r, phi) = if a.abs() > b.abs() {
                    (a, (PI / 4.0) * (b / a))
                } else {
                    (b, PI / 2.0 - (PI / 4.0) * (a / b))
                };
                let (x, y) = concentric_disk(u, v);
                assert!((x - r * phi.cos()).abs() < 1e-6 && (y - r * phi.sin()).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn power_heuristic_over_pdf_is_the_quotient() {
        for (a, b) in [(1.0f32, 0.0f32), (0.3, 2.0), (5e3, 1e-4), (1e-6, 3e-6)] {
            let q = power_heuristic(a, b) / a;
            assert!(
                (power_heuristic_over_pdf(a, b) - q).abs() <= 1e-6 * q,
                "{a} {b}"
            );
        }
        assert_eq!(power_heuristic_over_pdf(0.0, 0.0), 0.0);
        assert_eq!(power_heuristic_over_pdf(f32::INFINITY, 1.0), 0.0);
    }

    #[test]
    fn cosine_hemisphere_mean_cos() {
        // E[cos θ] under the cosine density is 2/3.
        let n = 256;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let d = cosine_hemisphere((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                assert!((d.length() - 1.0).abs() < 1e-4 && d.z >= 0.0);
                sum += d.z as f64;
            }
        }
        assert!((sum / (n * n) as f64 - 2.0 / 3.0).abs() < 1e-3);
    }
}
