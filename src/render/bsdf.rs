//! Reflection models: Lambertian plus one GGX microfacet lobe (glTF metallic-roughness, OBJ
//! Ks/Ns). Directions are in the local shading frame (normal = +z); reflection only.
//! The ideal cosine receiver of a virtual diffusor is a Lambertian lobe with f = 1.

use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};

use super::sampling::{
    concentric_disk_select, cosine_hemisphere, cosine_hemisphere_pdf, sin_cos_turns,
    sin_cos_turns_select,
};

/// Smallest GGX alpha: a perfect mirror (roughness 0) becomes a very sharp lobe, which keeps
/// every path a finite-pdf path (no delta special cases in MIS).
pub const MIN_ALPHA: f32 = 0.01;

/// A BSDF at one shading point.
#[derive(Debug, Clone, Copy)]
pub struct Bsdf {
    /// Lambertian albedo (already ×(1 − metallic)).
    pub diffuse: Vec3A,
    /// Specular reflectance at normal incidence (Schlick F0); zero = no glossy lobe.
    pub f0: Vec3A,
    /// GGX alpha (roughness²), ≥ [`MIN_ALPHA`].
    pub alpha: f32,
}

/// A sampled direction with its BSDF value and pdf (solid angle).
#[derive(Debug, Clone, Copy)]
pub struct BsdfSample {
    /// Incident direction, local frame.
    pub wi: Vec3A,
    /// BSDF value f(wo, wi) (not yet × cos).
    pub f: Vec3A,
    /// Pdf of `wi` under the combined sampling strategy.
    pub pdf: f32,
}

#[inline]
fn schlick(f0: Vec3A, cos: f32) -> Vec3A {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m5 = m * m * m * m * m;
    f0 + (Vec3A::ONE - f0) * m5
}

#[inline]
fn luminance(v: Vec3A) -> f32 {
    crate::color::luminance(v.to_array())
}

impl Bsdf {
    /// The ideal cosine receiver of a diffusor: f = 1, so the estimator integrates L·cos θ.
    pub fn cosine_receiver() -> Self {
        Bsdf {
            diffuse: Vec3A::splat(PI),
            f0: Vec3A::ZERO,
            alpha: 1.0,
        }
    }

    /// glTF metallic-roughness: diffuse = base·(1 − metallic), F0 = mix(0.04, base, metallic).
    pub fn metallic_roughness(base: Vec3A, metallic: f32, roughness: f32) -> Self {
        let m = metallic.clamp(0.0, 1.0);
        let f0 = Vec3A::splat(0.04).lerp(base, m);
        Bsdf {
            diffuse: base * (1.0 - m),
            f0,
            alpha: (roughness * roughness).max(MIN_ALPHA),
        }
    }

    /// OBJ Kd + Ks (Schlick F0 = Ks) with perceptual roughness.
    pub fn diffuse_specular(kd: Vec3A, ks: Vec3A, roughness: f32) -> Self {
        Bsdf {
            diffuse: kd,
            f0: ks,
            alpha: (roughness * roughness).max(MIN_ALPHA),
        }
    }

    fn has_specular(&self) -> bool {
        self.f0.max_element() > 0.0
    }

    /// Probability of sampling the glossy lobe, from the lobes' expected weights at `wo`.
    #[inline]
    fn specular_probability(&self, fresnel_o: Vec3A) -> f32 {
        if !self.has_specular() {
            return 0.0;
        }
        let ws = luminance(fresnel_o);
        let wd = luminance(self.diffuse) * (1.0 - ws).max(0.0);
        if wd <= 0.0 {
            1.0
        } else {
            (ws / (ws + wd)).clamp(0.1, 0.9)
        }
    }

    /// The BSDF with its outgoing direction `wo` (local frame) fixed: a path vertex
    /// evaluates it for the light sample and samples it for the next segment, and
    /// everything that depends on `wo` alone is computed once here.
    #[inline]
    pub fn at(&self, wo: Vec3A) -> BsdfAt {
        let cos_o = wo.z;
        let valid = cos_o > 0.0;
        let a2 = self.alpha * self.alpha;
        if !self.has_specular() || !valid {
            return BsdfAt {
                wo,
                valid,
                diffuse_f: self.diffuse * FRAC_1_PI,
                f0: self.f0,
                alpha: self.alpha,
                a2,
                ps: 0.0,
                smith_o: 0.0,
                specular_pdf_scale: 0.0,
            };
        }
        let fresnel_o = schlick(self.f0, cos_o);
        let ps = self.specular_probability(fresnel_o);
        let smith_o = smith_root(a2, cos_o);
        BsdfAt {
            wo,
            valid,
            // The diffuse base only receives what the coating does not reflect.
            diffuse_f: self.diffuse * FRAC_1_PI * (Vec3A::ONE - fresnel_o),
            f0: self.f0,
            alpha: self.alpha,
            a2,
            ps,
            smith_o,
            // Visible-normal sampling pdf G1(wo)·D(h)/(4·cos_o) with G1 = 2·cos_o/(cos_o + S_o):
            // cos_o cancels.
            specular_pdf_scale: ps / (2.0 * (cos_o + smith_o)),
        }
    }

    /// f(wo, wi) and the pdf of sampling wi (both zero below the surface).
    #[inline]
    pub fn eval(&self, wo: Vec3A, wi: Vec3A) -> (Vec3A, f32) {
        self.at(wo).eval(wi)
    }

    /// Sample an incident direction for `wo` from three uniform numbers.
    #[inline]
    pub fn sample(&self, wo: Vec3A, u_lobe: f32, u: f32, v: f32) -> Option<BsdfSample> {
        self.at(wo).sample(u_lobe, u, v)
    }
}

/// `S(c) = sqrt(α² + (1 − α²)·c²)`: Smith's Λ(c) = (S − c)/(2c), so the height-correlated
/// G2/(4·cos_o·cos_i) is 1/(2·(cos_i·S_o + cos_o·S_i)) — one root per direction and no
/// tangents (the same function as 1/(1 + Λo + Λi), with fewer roots and divisions).
#[inline]
fn smith_root(a2: f32, cos: f32) -> f32 {
    (a2 + (1.0 - a2) * cos * cos).max(0.0).sqrt()
}

/// A [`Bsdf`] with the outgoing direction fixed ([`Bsdf::at`]).
#[derive(Debug, Clone, Copy)]
pub struct BsdfAt {
    wo: Vec3A,
    /// wo is above the surface (otherwise everything is zero).
    valid: bool,
    /// Diffuse f (albedo/π, × (1 − F(cos_o)) under a coating).
    diffuse_f: Vec3A,
    f0: Vec3A,
    alpha: f32,
    a2: f32,
    /// Probability of sampling the glossy lobe (0 = no glossy lobe).
    ps: f32,
    /// [`smith_root`] at cos_o.
    smith_o: f32,
    /// ps · G1(wo)/(4·cos_o): the glossy sampling pdf is this × D(h).
    specular_pdf_scale: f32,
}

impl BsdfAt {
    /// f(wo, wi) and the pdf of sampling wi (both zero below the surface).
    #[inline]
    pub fn eval(&self, wi: Vec3A) -> (Vec3A, f32) {
        if !self.valid || wi.z <= 0.0 {
            return (Vec3A::ZERO, 0.0);
        }
        self.eval_above(wi)
    }

    /// `eval` for wi.z > 0.
    #[inline]
    fn eval_above(&self, wi: Vec3A) -> (Vec3A, f32) {
        let mut f = self.diffuse_f;
        let mut pdf = (1.0 - self.ps) * cosine_hemisphere_pdf(wi.z);
        if self.ps > 0.0 {
            // With s = wo + wi (unit wo, wi; h = s/|s|): cos(wo, h) = |s|/2, and
            // D = α²/(π·(1 + (α² − 1)·h_z²)²) = α²·|s|⁴/(π·N²), N = |s|² + (α² − 1)·s_z²;
            // G2/(4·cos_o·cos_i) = 1/(2·q), q = cos_i·S_o + cos_o·S_i. One division for D
            // and D·G2/(4·cos_o·cos_i) together, instead of a normalisation and three.
            let (cos_o, cos_i) = (self.wo.z, wi.z);
            let s = self.wo + wi;
            let s2 = s.length_squared();
            let n = s2 + (self.a2 - 1.0) * s.z * s.z;
            let q = cos_i * self.smith_o + cos_o * smith_root(self.a2, cos_i);
            let a2_s4 = self.a2 * s2 * s2;
            let inv = 1.0 / (PI * n * n * q);
            let fres = schlick(self.f0, (0.5 * s2.sqrt()).min(1.0));
            f += fres * (0.5 * a2_s4 * inv);
            pdf += self.specular_pdf_scale * (a2_s4 * q * inv);
        }
        (f, pdf)
    }

    /// Sample an incident direction from three uniform numbers.
    #[inline]
    pub fn sample(&self, u_lobe: f32, u: f32, v: f32) -> Option<BsdfSample> {
        self.evaluate_sampled(self.sample_direction(u_lobe, u, v)?)
    }

    /// The first half of [`Self::sample`]: the direction alone (None below the surface).
    #[inline]
    pub fn sample_direction(&self, u_lobe: f32, u: f32, v: f32) -> Option<Vec3A> {
        if !self.valid {
            return None;
        }
        let wi = if u_lobe < self.ps {
            reflect(self.wo, sample_ggx_vndf(self.wo, self.alpha, u, v))
        } else {
            cosine_hemisphere(u, v)
        };
        if wi.z <= 0.0 {
            return None;
        }
        Some(wi)
    }

    /// The second half of [`Self::sample`]: value and pdf of a direction from
    /// [`Self::sample_direction`].
    #[inline]
    pub fn evaluate_sampled(&self, wi: Vec3A) -> Option<BsdfSample> {
        let (f, pdf) = self.eval_above(wi);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wi, f, pdf })
    }
}

#[inline]
fn reflect(wo: Vec3A, h: Vec3A) -> Vec3A {
    2.0 * wo.dot(h) * h - wo
}

/// Heitz 2018, "Sampling the GGX Distribution of Visible Normals" (isotropic case).
#[inline]
fn sample_ggx_vndf(wo: Vec3A, alpha: f32, u1: f32, u2: f32) -> Vec3A {
    let vh = Vec3A::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        Vec3A::new(-vh.y, vh.x, 0.0) * lensq.sqrt().recip()
    } else {
        Vec3A::X
    };
    let t2 = vh.cross(t1);
    let r = u1.sqrt();
    let (sin_phi, cos_phi) = sin_cos_turns(u2);
    let p1 = r * cos_phi;
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin_phi;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    Vec3A::new(alpha * nh.x, alpha * nh.y, nh.z.max(0.0)).normalize()
}

/// Paths per set of lanes ([`super::wavefront::BATCH`]).
pub(crate) const LANES: usize = super::wavefront::BATCH;

/// [`BsdfAt`] for a batch of paths in structure-of-arrays form, so that evaluation and
/// sampling run over all of them in a loop the compiler turns into SIMD instructions. Each
/// lane computes exactly what the scalar methods compute, with branches turned into
/// selects (tested bit for bit).
#[derive(Clone)]
pub(crate) struct BsdfLanes {
    wo: [[f32; LANES]; 3],
    valid: [bool; LANES],
    diffuse_f: [[f32; LANES]; 3],
    f0: [[f32; LANES]; 3],
    alpha: [f32; LANES],
    a2: [f32; LANES],
    ps: [f32; LANES],
    smith_o: [f32; LANES],
    specular_pdf_scale: [f32; LANES],
}

impl Default for BsdfLanes {
    fn default() -> Self {
        let z = [0.0; LANES];
        BsdfLanes {
            wo: [z; 3],
            valid: [false; LANES],
            diffuse_f: [z; 3],
            f0: [z; 3],
            alpha: z,
            a2: z,
            ps: z,
            smith_o: z,
            specular_pdf_scale: z,
        }
    }
}

/// [`schlick`] on plain floats.
#[inline(always)]
fn schlick_lane(f0: [f32; 3], cos: f32) -> [f32; 3] {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m5 = m * m * m * m * m;
    [
        f0[0] + (1.0 - f0[0]) * m5,
        f0[1] + (1.0 - f0[1]) * m5,
        f0[2] + (1.0 - f0[2]) * m5,
    ]
}

/// A lane's (f, pdf) from [`BsdfLanes::eval_above`].
#[inline(always)]
fn eval_above_lane(b: &BsdfLanes, i: usize, wi: [f32; 3]) -> ([f32; 3], f32) {
    // The same operations in the same order as `BsdfAt::eval_above` (glam's dot is
    // (x·x' + y·y') + z·z'), with the glossy `if` as a select.
    let (cos_o, cos_i) = (b.wo[2][i], wi[2]);
    let a2 = b.a2[i];
    let pdf_d = (1.0 - b.ps[i]) * cosine_hemisphere_pdf(cos_i);
    let s = [b.wo[0][i] + wi[0], b.wo[1][i] + wi[1], cos_o + cos_i];
    let s2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    let n = s2 + (a2 - 1.0) * s[2] * s[2];
    let q = cos_i * b.smith_o[i] + cos_o * smith_root(a2, cos_i);
    let a2_s4 = a2 * s2 * s2;
    let inv = 1.0 / (PI * n * n * q);
    let k = 0.5 * a2_s4 * inv;
    let glossy = b.ps[i] > 0.0;
    let f0 = [b.f0[0][i], b.f0[1][i], b.f0[2][i]];
    let fres = schlick_lane(f0, (0.5 * s2.sqrt()).min(1.0));
    let d = [b.diffuse_f[0][i], b.diffuse_f[1][i], b.diffuse_f[2][i]];
    let f = [
        if glossy { d[0] + fres[0] * k } else { d[0] },
        if glossy { d[1] + fres[1] * k } else { d[1] },
        if glossy { d[2] + fres[2] * k } else { d[2] },
    ];
    let pdf = if glossy {
        pdf_d + b.specular_pdf_scale[i] * (a2_s4 * q * inv)
    } else {
        pdf_d
    };
    (f, pdf)
}

impl BsdfLanes {
    /// Every field of lane `i`, as bits.
    #[cfg(test)]
    fn bits(&self, i: usize) -> Vec<u32> {
        let mut v: Vec<u32> = (0..3)
            .flat_map(|c| [self.wo[c][i], self.diffuse_f[c][i], self.f0[c][i]])
            .map(f32::to_bits)
            .collect();
        v.extend(
            [
                self.alpha[i],
                self.a2[i],
                self.ps[i],
                self.smith_o[i],
                self.specular_pdf_scale[i],
            ]
            .map(f32::to_bits),
        );
        v.push(self.valid[i] as u32);
        v
    }

    /// Lane `i` takes `b`.
    #[inline(always)]
    pub(crate) fn set(&mut self, i: usize, b: &BsdfAt) {
        for c in 0..3 {
            self.wo[c][i] = b.wo[c];
            self.diffuse_f[c][i] = b.diffuse_f[c];
            self.f0[c][i] = b.f0[c];
        }
        self.valid[i] = b.valid;
        self.alpha[i] = b.alpha;
        self.a2[i] = b.a2;
        self.ps[i] = b.ps;
        self.smith_o[i] = b.smith_o;
        self.specular_pdf_scale[i] = b.specular_pdf_scale;
    }

    /// Lane `i` takes [`Bsdf::at`] of the BSDF (`diffuse`, `f0`, `alpha`) at `wo` (local
    /// frame): both of its cases computed, one selected.
    #[inline(always)]
    pub(crate) fn set_at(
        &mut self,
        i: usize,
        diffuse: [f32; 3],
        f0: [f32; 3],
        alpha: f32,
        wo: [f32; 3],
    ) {
        use crate::color::{LUMA_B, LUMA_G, LUMA_R};
        let cos_o = wo[2];
        let valid = cos_o > 0.0;
        let a2 = alpha * alpha;
        let has_specular = maxps(maxps(f0[0], f0[1]), f0[2]) > 0.0;
        let fresnel = schlick_lane(f0, cos_o);
        // `Bsdf::specular_probability`
        let ws = LUMA_R * fresnel[0] + LUMA_G * fresnel[1] + LUMA_B * fresnel[2];
        let wd =
            (LUMA_R * diffuse[0] + LUMA_G * diffuse[1] + LUMA_B * diffuse[2]) * (1.0 - ws).max(0.0);
        let ratio = (ws / (ws + wd)).clamp(0.1, 0.9);
        let ps = if wd <= 0.0 { 1.0 } else { ratio };
        let smith_o = smith_root(a2, cos_o);
        let specular_pdf_scale = ps / (2.0 * (cos_o + smith_o));
        let glossy = has_specular & valid;
        for c in 0..3 {
            self.wo[c][i] = wo[c];
            self.f0[c][i] = f0[c];
            let d = diffuse[c] * FRAC_1_PI;
            self.diffuse_f[c][i] = if glossy { d * (1.0 - fresnel[c]) } else { d };
        }
        self.valid[i] = valid;
        self.alpha[i] = alpha;
        self.a2[i] = a2;
        self.ps[i] = if glossy { ps } else { 0.0 };
        self.smith_o[i] = if glossy { smith_o } else { 0.0 };
        self.specular_pdf_scale[i] = if glossy { specular_pdf_scale } else { 0.0 };
    }

    /// [`BsdfAt::eval`] of lane `i` at `wi` (local frame).
    #[inline(always)]
    pub(crate) fn eval(&self, i: usize, wi: [f32; 3]) -> ([f32; 3], f32) {
        let (f, pdf) = eval_above_lane(self, i, wi);
        let zero = !self.valid[i] | (wi[2] <= 0.0);
        let keep = |v: f32| if zero { 0.0 } else { v };
        ([keep(f[0]), keep(f[1]), keep(f[2])], keep(pdf))
    }

    /// [`BsdfAt::eval_above`] of lane `i` (for directions from [`Self::sample_direction`]).
    #[inline(always)]
    pub(crate) fn eval_above(&self, i: usize, wi: [f32; 3]) -> ([f32; 3], f32) {
        eval_above_lane(self, i, wi)
    }

    /// [`BsdfAt::sample_direction`] of lane `i`: the direction, and whether there is one.
    /// Both lobes are sampled and one is selected.
    #[inline(always)]
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the scalar `wi.z <= 0.0` test, NaN included
    pub(crate) fn sample_direction(
        &self,
        i: usize,
        u_lobe: f32,
        u: f32,
        v: f32,
    ) -> ([f32; 3], bool) {
        let wo = [self.wo[0][i], self.wo[1][i], self.wo[2][i]];
        let h = sample_ggx_vndf_lane(wo, self.alpha[i], u, v);
        // reflect: 2·(wo·h)·h − wo
        let d2 = 2.0 * (wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2]);
        let glossy = [d2 * h[0] - wo[0], d2 * h[1] - wo[1], d2 * h[2] - wo[2]];
        let diffuse = cosine_hemisphere_lane(u, v);
        let pick = u_lobe < self.ps[i];
        let wi = [
            if pick { glossy[0] } else { diffuse[0] },
            if pick { glossy[1] } else { diffuse[1] },
            if pick { glossy[2] } else { diffuse[2] },
        ];
        let ok = self.valid[i] & !(wi[2] <= 0.0);
        (wi, ok)
    }
}

/// The x86 `maxps` rule that glam's `max_element` uses: `b` unless `a > b`.
#[inline(always)]
pub(crate) fn maxps(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// [`sample_ggx_vndf`] on plain floats, glam's operation order kept (normalize divides by
/// the root of the dot product; cross is (a.y·b.z − b.y·a.z, a.z·b.x − b.z·a.x,
/// a.x·b.y − b.x·a.y)).
#[inline(always)]
fn sample_ggx_vndf_lane(wo: [f32; 3], alpha: f32, u1: f32, u2: f32) -> [f32; 3] {
    let v = [alpha * wo[0], alpha * wo[1], wo[2]];
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let vh = [v[0] / len, v[1] / len, v[2] / len];
    let lensq = vh[0] * vh[0] + vh[1] * vh[1];
    let r_inv = lensq.sqrt().recip();
    let some = lensq > 0.0;
    let t1 = [
        if some { -vh[1] * r_inv } else { 1.0 },
        if some { vh[0] * r_inv } else { 0.0 },
        if some { 0.0 * r_inv } else { 0.0 },
    ];
    let t2 = [
        vh[1] * t1[2] - t1[1] * vh[2],
        vh[2] * t1[0] - t1[2] * vh[0],
        vh[0] * t1[1] - t1[0] * vh[1],
    ];
    let r = u1.sqrt();
    let (sin_phi, cos_phi) = sin_cos_turns_select(u2);
    let p1 = r * cos_phi;
    let s = 0.5 * (1.0 + vh[2]);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin_phi;
    let w = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let nh = [
        p1 * t1[0] + p2 * t2[0] + w * vh[0],
        p1 * t1[1] + p2 * t2[1] + w * vh[1],
        p1 * t1[2] + p2 * t2[2] + w * vh[2],
    ];
    let m = [alpha * nh[0], alpha * nh[1], nh[2].max(0.0)];
    let len = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    [m[0] / len, m[1] / len, m[2] / len]
}

/// [`cosine_hemisphere`] on plain floats.
#[inline(always)]
fn cosine_hemisphere_lane(u: f32, v: f32) -> [f32; 3] {
    let (dx, dy) = concentric_disk_select(u, v);
    [dx, dy, (1.0 - dx * dx - dy * dy).max(0.0).sqrt()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampler::{Sampler, Stream};

    /// Every lane of [`BsdfLanes`] gives the bits of the scalar [`BsdfAt`] methods, for
    /// random materials (dielectric, metal, untextured Lambert, the diffusor's receiver),
    /// views above and below the surface, and directions on and off the hemisphere.
    #[test]
    fn lanes_match_scalar_bit_for_bit() {
        let mut s = Sampler::new(5, Stream::Pixel(0), 0);
        let bits3 = |v: [f32; 3]| v.map(f32::to_bits);
        let (mut glossy_picked, mut sampled) = (0, 0);
        for round in 0..400 {
            let mut lanes = BsdfLanes::default();
            let mut scalar = Vec::new();
            for i in 0..LANES {
                let base = Vec3A::new(s.next_f32(), s.next_f32(), s.next_f32());
                let b = match (round + i) % 4 {
                    0 => Bsdf::metallic_roughness(base, 0.0, s.next_f32()),
                    1 => Bsdf::metallic_roughness(base, 1.0, s.next_f32() * 0.3),
                    2 => Bsdf::diffuse_specular(base, Vec3A::ZERO, 1.0),
                    _ => Bsdf::cosine_receiver(),
                };
                let (x, y) = s.next_2d();
                let wo = Vec3A::new(x - 0.5, y - 0.5, s.next_f32() - 0.15).normalize();
                let at = b.at(wo);
                lanes.set(i, &at);
                let mut direct = BsdfLanes::default();
                let wo_l = wo.to_array();
                direct.set_at(i, b.diffuse.to_array(), b.f0.to_array(), b.alpha, wo_l);
                assert_eq!(direct.bits(i), lanes.bits(i), "set_at, lane {i}");
                scalar.push(at);
            }
            for (i, at) in scalar.iter().enumerate() {
                let (x, y) = s.next_2d();
                let wi = Vec3A::new(x - 0.5, y - 0.5, s.next_f32() - 0.2).normalize();
                let (f, pdf) = at.eval(wi);
                let (lf, lpdf) = lanes.eval(i, wi.to_array());
                assert_eq!(bits3(lf), bits3(f.to_array()), "eval f, lane {i}");
                assert_eq!(lpdf.to_bits(), pdf.to_bits(), "eval pdf, lane {i}");
                let (u_lobe, (u, v)) = (s.next_f32(), s.next_2d());
                let want = at.sample_direction(u_lobe, u, v);
                let (wi_l, ok) = lanes.sample_direction(i, u_lobe, u, v);
                assert_eq!(ok, want.is_some(), "sample, lane {i}");
                if let Some(w) = want {
                    assert_eq!(bits3(wi_l), bits3(w.to_array()), "sample wi, lane {i}");
                    let (f, pdf) = at.eval_above(w);
                    let (lf, lpdf) = lanes.eval_above(i, wi_l);
                    assert_eq!(bits3(lf), bits3(f.to_array()), "eval_above f, lane {i}");
                    assert_eq!(lpdf.to_bits(), pdf.to_bits(), "eval_above pdf, lane {i}");
                    sampled += 1;
                    glossy_picked += (u_lobe < at.ps) as u32;
                }
            }
        }
        assert!(
            sampled > 10_000 && glossy_picked > 2_000,
            "{sampled} sampled, {glossy_picked} glossy"
        );
    }

    /// The estimator mean of f·cos/pdf is the directional albedo; it must match a
    /// brute-force quadrature of the same f, which checks sample() against eval()'s pdf.
    fn albedo_by_sampling(b: &Bsdf, wo: Vec3A) -> f64 {
        let mut s = Sampler::new(3, Stream::Pixel(0), 0);
        let n = 400_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let (a, c) = s.next_2d();
            if let Some(bs) = b.sample(wo, s.next_f32(), a, c) {
                sum += (luminance(bs.f) * bs.wi.z / bs.pdf) as f64;
            }
        }
        sum / n as f64
    }

    fn albedo_by_quadrature(b: &Bsdf, wo: Vec3A) -> f64 {
        let (nt, np) = (800, 800);
        let mut sum = 0.0f64;
        for i in 0..nt {
            let ct = (i as f64 + 0.5) / nt as f64; // uniform in cos θ
            let st = (1.0 - ct * ct).sqrt();
            for j in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                let wi = Vec3A::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
                sum += luminance(b.eval(wo, wi).0) as f64 * ct;
            }
        }
        sum * 2.0 * std::f64::consts::PI / (nt * np) as f64
    }

    #[test]
    fn lambert_albedo_is_exact() {
        let b = Bsdf::metallic_roughness(Vec3A::splat(0.5), 0.0, 1.0);
        let wo = Vec3A::new(0.3, 0.0, 0.954).normalize();
        // Lambert part is 0.5 × (1 − F(cos)) plus a small rough specular: check by quadrature.
        let q = albedo_by_quadrature(&b, wo);
        let s = albedo_by_sampling(&b, wo);
        assert!((q - s).abs() < 0.01 * q, "quadrature {q} vs sampling {s}");
        let r = Bsdf::cosine_receiver();
        assert!((albedo_by_sampling(&r, wo) - PI as f64).abs() < 1e-3);
    }

    /// The textbook form in f64, with Smith's Λ via tan²θ, a normalised half vector and
    /// the VNDF pdf G1·D/(4 cos_o): the reference for the per-vertex form in `BsdfAt`.
    fn reference_eval(b: &Bsdf, wo: Vec3A, wi: Vec3A) -> ([f64; 3], f64) {
        let v = |x: Vec3A| [x.x as f64, x.y as f64, x.z as f64];
        let (o, i) = (v(wo), v(wi));
        let (f0, kd) = (v(b.f0), v(b.diffuse));
        let a2 = (b.alpha as f64).powi(2);
        let lum = |c: [f64; 3]| {
            use crate::color::{LUMA_B, LUMA_G, LUMA_R};
            LUMA_R as f64 * c[0] + LUMA_G as f64 * c[1] + LUMA_B as f64 * c[2]
        };
        let schlick = |c: f64| f0.map(|f| f + (1.0 - f) * (1.0 - c).clamp(0.0, 1.0).powi(5));
        let lambda = |c: f64| 0.5 * (-1.0 + (1.0 + a2 * (1.0 - c * c) / (c * c)).sqrt());
        let fo = schlick(o[2]);
        let ws = lum(fo);
        let wd = lum(kd) * (1.0 - ws);
        let ps = if wd > 0.0 {
            (ws / (ws + wd)).clamp(0.1, 0.9)
        } else {
            1.0
        };
        let s = [o[0] + i[0], o[1] + i[1], o[2] + i[2]];
        let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        let h = s.map(|x| x / len);
        let dd = h[2] * h[2] * (a2 - 1.0) + 1.0;
        let d = a2 / (std::f64::consts::PI * dd * dd);
        let g2 = 1.0 / (1.0 + lambda(o[2]) + lambda(i[2]));
        let fh = schlick(o[0] * h[0] + o[1] * h[1] + o[2] * h[2]);
        let f = [0, 1, 2].map(|c| {
            kd[c] / std::f64::consts::PI * (1.0 - fo[c]) + fh[c] * d * g2 / (4.0 * o[2] * i[2])
        });
        let pdf =
            (1.0 - ps) * i[2] / std::f64::consts::PI + ps * d / (1.0 + lambda(o[2])) / (4.0 * o[2]);
        (f, pdf)
    }

    #[test]
    fn prepared_eval_matches_textbook_form() {
        let mut s = Sampler::new(5, Stream::Pixel(1), 0);
        for (rough, metal) in [(1.0, 0.0), (0.2, 1.0), (0.5, 0.3), (0.05, 0.0)] {
            let b = Bsdf::metallic_roughness(Vec3A::new(0.8, 0.5, 0.2), metal, rough);
            for _ in 0..2000 {
                let (u, v) = s.next_2d();
                let wo = cosine_hemisphere(u, v).normalize();
                let (u, v) = s.next_2d();
                let wi = cosine_hemisphere(u, v).normalize();
                if wo.z < 1e-3 || wi.z < 1e-3 {
                    continue;
                }
                let (f, pdf) = b.eval(wo, wi);
                let (fr, pdfr) = reference_eval(&b, wo, wi);
                // f32 evaluation of D near the specular peak loses ~ε/α² (1 − h_z² cancels),
                // the same for any form: allow that on top of 1e-4.
                let tol = 1e-4 + 1e-7 / (b.alpha as f64).powi(2);
                let rel = |a: f32, r: f64| (a as f64 - r).abs() / r.abs().max(1e-6);
                assert!(
                    (0..3).all(|c| rel(f[c], fr[c]) < tol) && rel(pdf, pdfr) < tol,
                    "rough {rough} metal {metal} wo {wo} wi {wi}: {f} {pdf} vs {fr:?} {pdfr}"
                );
            }
        }
    }

    #[test]
    fn glossy_sampling_matches_pdf() {
        for (rough, metal) in [(0.3, 1.0), (0.5, 0.0), (0.8, 0.5)] {
            let b = Bsdf::metallic_roughness(Vec3A::new(0.9, 0.6, 0.3), metal, rough);
            for wo in [
                Vec3A::new(0.0, 0.0, 1.0),
                Vec3A::new(0.7, 0.1, 0.3).normalize(),
            ] {
                let q = albedo_by_quadrature(&b, wo);
                let s = albedo_by_sampling(&b, wo);
                assert!(
                    (q - s).abs() < 0.02 * q.max(0.05),
                    "rough {rough} metal {metal} wo {wo}: quadrature {q} vs sampling {s}"
                );
                assert!(q <= 1.001, "energy gain {q}");
            }
        }
    }
}
