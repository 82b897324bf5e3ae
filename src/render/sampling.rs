//! Monte Carlo warps and an orthonormal frame; no random state here.

use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};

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

/// Pdf of [`cosine_hemisphere`] w.r.t. solid angle.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Shirley–Chiu concentric map of the unit square to the unit disk.
#[inline]
pub fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    let a = 2.0 * u - 1.0;
    let b = 2.0 * v - 1.0;
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, (PI / 4.0) * (b / a))
    } else {
        (b, PI / 2.0 - (PI / 4.0) * (a / b))
    };
    (r * phi.cos(), r * phi.sin())
}

/// Uniform point on a triangle as barycentrics (b1, b2) of vertices 1 and 2.
#[inline]
pub fn uniform_triangle(u: f32, v: f32) -> (f32, f32) {
    // Square-root parameterisation: b0 = 1 − √u.
    let su = u.sqrt();
    (su * (1.0 - v), su * v)
}

/// Uniform direction on the unit sphere.
#[inline]
pub fn uniform_sphere(u: f32, v: f32) -> Vec3A {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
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

#[cfg(test)]
mod tests {
    use super::*;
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
