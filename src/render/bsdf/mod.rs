//! Reflection and transmission at a surface point, in the local shading frame (normal = +z):
//! glTF 2.0's metallic-roughness BRDF exactly as Appendix B of the specification composes it,
//! with `KHR_materials_specular`, `KHR_materials_ior` and the thin-walled BTDF of
//! `KHR_materials_transmission`, and MTL's Lambert plus a lobe of constant reflectance.
//!
//! With wo and wi above the surface and h their half vector, every material here is
//!
//! ```text
//! f(wo, wi) = diffuse/π · (1 − Fd(v·h)) + F(v·h) · D(h) · V(wo, wi)
//! ```
//!
//! and, with wi below the surface and wi' = wi mirrored through the tangent plane (the
//! thin-walled BTDF: the specular lobe "sampled along the line of sight through the
//! surface", h' the half vector of wo and wi'),
//!
//! ```text
//! f(wo, wi) = T · (1 − Fd(v·h')) · D(h') · V(wo, wi')
//! ```
//!
//! * D is GGX (Trowbridge–Reitz) with α = roughness²; V = G/(4·cos_o·cos_i) with Smith's
//!   **separable** masking-shadowing G = G1(wo)·G1(wi), G1(w) = 2·cos/(cos + √(α² + (1 − α²)·cos²)),
//!   the form Appendix B writes out (not the height-correlated one).
//! * F = F0 + (F90 − F0)·(1 − v·h)⁵ per channel. For glTF, `mix(dielectric, metal, metallic)`
//!   makes F0 = mix(dielectric F0, base colour, metallic) and F90 = mix(dielectric F90, 1,
//!   metallic), because the metal's `conductor_fresnel` and the dielectric's `fresnel_mix`
//!   share one `specular_brdf`.
//! * Fd is the dielectric layer's Fresnel term reduced to its largest channel
//!   (`KHR_materials_specular`'s `max_value`): Fd = Fd0 + (Fd90 − Fd0)·(1 − v·h)⁵. This is
//!   `fresnel_mix` with the half vector — the energy the layer reflects at that microfacet
//!   is what the base does not get.
//! * diffuse = (1 − metallic)·(1 − transmission)·base and T = (1 − metallic)·transmission·base.
//! * MTL: diffuse = Kd, F0 = F90 = Ks (Phong's constant specular reflectance), Fd = 0.
//!
//! A transmitting surface that bounds a volume (`KHR_materials_volume` with a thickness)
//! refracts instead: the transmission lobe is Walter et al.'s rough dielectric BTDF with the
//! same D and separable G, around the generalised half vector m ∝ wo + η'·wi, where η' is the
//! index of the side wi is on over the side wo is on:
//!
//! ```text
//! f(wo, wi) = T · (1 − Fd(wo·m)) · D(m) · G(wo, wi) · |wi·m|·|wo·m| / (|cos_i|·cos_o·(wi·m + wo·m/η')²) / η'²
//! ```
//!
//! (the 1/η'² is the change of radiance across the interface).
//!
//! Sampling picks one lobe (specular by the GGX distribution of visible normals, the
//! transmission lobe by the same then mirrored, diffuse by the cosine) with probabilities
//! from the lobes' expected weights at wo; the pdf that [`BsdfAt::eval`] returns is the
//! mixture's, which is what MIS needs. The ideal cosine receiver of a virtual diffusor is
//! a Lambertian lobe with f = 1.
//!
//! The scalar methods and the batch's lanes ([`lanes::BsdfLanes`]) run the same `#[inline(always)]`
//! functions on plain floats, so they give the same bits by construction.

use std::f32::consts::{FRAC_1_PI, PI};

pub(crate) mod lanes;

use super::sampling::{concentric_disk_select, sin_cos_turns_select};
use super::simd::{max3, maxps};
use crate::color::luminance;

/// Smallest GGX alpha: a perfect mirror (roughness 0) becomes a very sharp lobe, which keeps
/// every path a finite-pdf path (no delta special cases in MIS).
pub const MIN_ALPHA: f32 = 0.01;

/// Smallest probability of sampling a lobe that is present, so that no lobe is starved at
/// views where its expected weight is small.
const MIN_LOBE_PROBABILITY: f32 = 0.1;

/// The reflection model at one shading point, before a view direction is fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bsdf {
    /// Lambertian albedo: (1 − metallic)·(1 − transmission)·base (MTL: Kd).
    pub diffuse: [f32; 3],
    /// The specular lobe's Fresnel term at normal incidence, per channel.
    pub f0: [f32; 3],
    /// The specular lobe's Fresnel term at grazing incidence, per channel.
    pub f90: [f32; 3],
    /// The dielectric layer's largest-channel Fresnel term at normal incidence (Fd0).
    pub fd0: f32,
    /// Fd90 − Fd0: the rise of the dielectric layer's Fresnel term towards grazing.
    pub fd_rise: f32,
    /// Transmission: (1 − metallic)·transmission·base.
    pub transmission: [f32; 3],
    /// GGX alpha (roughness²), ≥ [`MIN_ALPHA`].
    pub alpha: f32,
    /// Index of refraction of the volume the surface bounds (against air outside), or 0 for
    /// a thin-walled surface, whose transmission lobe is the mirrored specular lobe.
    pub volume_ior: f32,
}

/// A sampled direction with its BSDF value and pdf (solid angle).
#[derive(Debug, Clone, Copy)]
pub struct BsdfSample {
    /// Incident direction, local frame.
    pub wi: [f32; 3],
    /// BSDF value f(wo, wi) (not yet × |cos|).
    pub f: [f32; 3],
    /// Pdf of `wi` under the combined sampling strategy.
    pub pdf: f32,
}

/// F0 of a dielectric of index `ior` against air: ((ior − 1)/(ior + 1))², with
/// `KHR_materials_ior`'s special value 0 (and infinity) giving 1.
pub fn ior_f0(ior: f32) -> f32 {
    if ior == 0.0 || ior.is_infinite() {
        return 1.0;
    }
    let r = (ior - 1.0) / (ior + 1.0);
    r * r
}

impl Bsdf {
    /// The ideal cosine receiver of a diffusor: f = 1, so the estimator integrates L·cos θ.
    pub fn cosine_receiver() -> Self {
        Bsdf {
            diffuse: [PI; 3],
            f0: [0.0; 3],
            f90: [0.0; 3],
            fd0: 0.0,
            fd_rise: 0.0,
            transmission: [0.0; 3],
            alpha: 1.0,
            volume_ior: 0.0,
        }
    }

    /// glTF metallic-roughness with the dielectric layer's F0 (already
    /// min(F0(ior)·specular colour, 1)·specular factor) and F90 (the specular factor), the
    /// transmission factor, and the index of refraction of the volume behind the surface
    /// (0: thin-walled).
    pub fn gltf(
        base: [f32; 3],
        metallic: f32,
        roughness: f32,
        dielectric_f0: [f32; 3],
        dielectric_f90: f32,
        transmission: f32,
        volume_ior: f32,
    ) -> Self {
        let m = metallic.clamp(0.0, 1.0);
        let t = transmission.clamp(0.0, 1.0);
        let mix = |a: f32, b: f32| a + (b - a) * m;
        let fd0 = dielectric_f0[0].max(dielectric_f0[1]).max(dielectric_f0[2]);
        Bsdf {
            diffuse: base.map(|c| c * (1.0 - m) * (1.0 - t)),
            f0: [0, 1, 2].map(|c| mix(dielectric_f0[c], base[c])),
            f90: [mix(dielectric_f90, 1.0); 3],
            fd0,
            fd_rise: dielectric_f90 - fd0,
            transmission: base.map(|c| c * (1.0 - m) * t),
            alpha: (roughness * roughness).max(MIN_ALPHA),
            // An index of 1 (or infinity, ior 0) bends nothing: the thin wall's lobe.
            volume_ior: if volume_ior > 1.0 && volume_ior.is_finite() {
                volume_ior
            } else {
                0.0
            },
        }
    }

    /// The dielectric layer's (F0, F90) from `KHR_materials_ior` and `KHR_materials_specular`
    /// values (the defaults 1.5, 1 and white give (0.04, 1)).
    pub fn dielectric_fresnel(ior: f32, factor: f32, color: [f32; 3]) -> ([f32; 3], f32) {
        let f = ior_f0(ior);
        (color.map(|c| (f * c).min(1.0) * factor), factor)
    }

    /// MTL: Lambertian `kd` plus a GGX lobe of constant reflectance `ks` (Ks = 0: Lambertian).
    pub fn constant(kd: [f32; 3], ks: [f32; 3], roughness: f32) -> Self {
        Bsdf {
            diffuse: kd,
            f0: ks,
            f90: ks,
            fd0: 0.0,
            fd_rise: 0.0,
            transmission: [0.0; 3],
            alpha: (roughness * roughness).max(MIN_ALPHA),
            volume_ior: 0.0,
        }
    }

    /// Whether the material has a specular lobe.
    #[cfg(test)]
    pub fn has_specular(&self) -> bool {
        max3(self.f0) > 0.0 || max3(self.f90) > 0.0
    }

    /// The BSDF with its outgoing direction `wo` (local frame) fixed: a path vertex
    /// evaluates it for the light sample and samples it for the next segment, and
    /// everything that depends on `wo` alone is computed once here. `outside`: wo is on the
    /// surface's front (outer) side, which decides the direction of refraction.
    #[inline(always)]
    pub fn at(&self, wo: [f32; 3], outside: bool) -> BsdfAt {
        prepare(self, wo, outside)
    }

    /// f(wo, wi) and the pdf of sampling wi, with wo on the front side.
    #[cfg(test)]
    pub fn eval(&self, wo: [f32; 3], wi: [f32; 3]) -> ([f32; 3], f32) {
        self.at(wo, true).eval(wi)
    }

    /// Sample an incident direction for `wo` (on the front side) from three uniform numbers.
    #[cfg(test)]
    pub fn sample(&self, wo: [f32; 3], u_lobe: f32, u: f32, v: f32) -> Option<BsdfSample> {
        self.at(wo, true).sample(u_lobe, u, v)
    }
}

/// A [`Bsdf`] with the outgoing direction fixed ([`Bsdf::at`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct BsdfAt {
    wo: [f32; 3],
    /// wo is above the surface (otherwise everything is zero).
    valid: bool,
    /// diffuse/π.
    diffuse_f: [f32; 3],
    f0: [f32; 3],
    f90: [f32; 3],
    fd0: f32,
    fd_rise: f32,
    transmission: [f32; 3],
    alpha: f32,
    a2: f32,
    /// Probability of sampling the specular lobe.
    ps: f32,
    /// Probability of sampling the transmission lobe.
    pt: f32,
    /// 1/(cos_o + S(cos_o)): G1(wo)/(2·cos_o). Zero when there is no microfacet lobe.
    k_o: f32,
    /// η': the index of refraction of the side below over the side of wo; 0 for a
    /// thin-walled surface.
    etap: f32,
}

/// `S(c) = √(α² + (1 − α²)·c²)`, so that G1 = 2c/(c + S) and the separable
/// V = G1(wo)·G1(wi)/(4·cos_o·cos_i) = 1/((cos_o + S_o)·(cos_i + S_i)).
#[inline(always)]
fn smith_root(a2: f32, cos: f32) -> f32 {
    (a2 + (1.0 - a2) * cos * cos).max(0.0).sqrt()
}

/// `[f(0), f(1), f(2)]`, always inlined: `array::map` in the batch's kernels was left as
/// a call per lane, which kept them from being vectorised.
#[inline(always)]
fn each3(f: impl Fn(usize) -> f32) -> [f32; 3] {
    [f(0), f(1), f(2)]
}

/// (1 − c)⁵ for c in [0, 1] (clamped).
#[inline(always)]
fn schlick_weight(c: f32) -> f32 {
    let m = (1.0 - c).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

/// [`Bsdf::at`], with every branch a select so that it runs in SIMD lanes.
#[inline(always)]
fn prepare(b: &Bsdf, wo: [f32; 3], outside: bool) -> BsdfAt {
    let cos_o = wo[2];
    let valid = cos_o > 0.0;
    let a2 = b.alpha * b.alpha;
    let specular = (max3(b.f0) > 0.0) | (max3(b.f90) > 0.0);
    let transmissive = max3(b.transmission) > 0.0;
    let diffuse = max3(b.diffuse) > 0.0;
    // Expected weights of the lobes at wo (the Fresnel terms at the macro-normal).
    let x = schlick_weight(cos_o);
    let fo = each3(|c| b.f0[c] + (b.f90[c] - b.f0[c]) * x);
    let base_weight = 1.0 - (b.fd0 + b.fd_rise * x);
    let ws = luminance(fo);
    let wd = luminance(b.diffuse) * base_weight;
    let wt = luminance(b.transmission) * base_weight;
    let total = ws + wd + wt;
    let share = |w: f32, present: bool| {
        let r = if total > 0.0 { w / total } else { 0.0 };
        let r = maxps(r, MIN_LOBE_PROBABILITY);
        if present {
            r
        } else {
            0.0
        }
    };
    let (qs, qd, qt) = (
        share(ws, specular),
        share(wd, diffuse),
        share(wt, transmissive),
    );
    let q = qs + qd + qt;
    // With no lobe at all (a black Lambertian) the cosine is sampled and f is zero.
    let (ps, pt) = if q > 0.0 {
        (qs / q, qt / q)
    } else {
        (0.0, 0.0)
    };
    let glossy = (specular | transmissive) & valid;
    let k_o = 1.0 / (cos_o + smith_root(a2, cos_o));
    BsdfAt {
        wo,
        valid,
        diffuse_f: each3(|c| b.diffuse[c] * FRAC_1_PI),
        f0: b.f0,
        f90: b.f90,
        fd0: b.fd0,
        fd_rise: b.fd_rise,
        transmission: b.transmission,
        alpha: b.alpha,
        a2,
        ps: if glossy { ps } else { 0.0 },
        pt: if glossy { pt } else { 0.0 },
        k_o: if glossy { k_o } else { 0.0 },
        etap: if outside {
            b.volume_ior
        } else if b.volume_ior > 0.0 {
            1.0 / b.volume_ior
        } else {
            0.0
        },
    }
}

/// [`BsdfAt::eval`] for a valid `b` (wo above the surface). `REFRACT`: some surface of the
/// batch refracts, so the refraction lobe is computed (and selected where `etap > 0`);
/// without it a thin wall's lobe is the only one below the surface. Either way a lane
/// that does not refract gets the same bits.
#[inline(always)]
fn eval_valid<const REFRACT: bool>(b: &BsdfAt, wi: [f32; 3]) -> ([f32; 3], f32) {
    let below = wi[2] < 0.0;
    // The transmission lobe is the specular lobe at the mirrored direction.
    let wm = [wi[0], wi[1], wi[2].abs()];
    let (cos_o, cos_i) = (b.wo[2], wm[2]);
    let a2 = b.a2;
    // With s = wo + wm (unit vectors; h = s/|s|): v·h = |s|/2, and
    // D = α²/(π·(1 + (α² − 1)·h_z²)²) = α²·|s|⁴/(π·N²), N = |s|² + (α² − 1)·s_z².
    // One division gives both D·V and D·k_o (the visible-normal pdf over 2).
    let s = [b.wo[0] + wm[0], b.wo[1] + wm[1], cos_o + cos_i];
    let s2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    let n = s2 + (a2 - 1.0) * s[2] * s[2];
    let c_i = cos_i + smith_root(a2, cos_i);
    let inv = 1.0 / (PI * n * n * c_i);
    let a2_s4 = a2 * s2 * s2;
    let dv = a2_s4 * inv * b.k_o;
    let vndf_pdf = 0.5 * (a2_s4 * c_i * inv) * b.k_o;
    let x = schlick_weight(0.5 * s2.sqrt());
    let base_weight = 1.0 - (b.fd0 + b.fd_rise * x);
    let mut f = each3(|c| {
        let reflected = b.diffuse_f[c] * base_weight + (b.f0[c] + (b.f90[c] - b.f0[c]) * x) * dv;
        let transmitted = b.transmission[c] * base_weight * dv;
        if below {
            transmitted
        } else {
            reflected
        }
    });
    let pd = 1.0 - b.ps - b.pt;
    let pdf_above = pd * (cos_i * FRAC_1_PI) + b.ps * vndf_pdf;
    let mut pdf = if below { b.pt * vndf_pdf } else { pdf_above };
    if REFRACT {
        let (ft, pdf_t) = refraction(b, wi);
        let refracts = below & (b.etap > 0.0);
        for c in 0..3 {
            f[c] = if refracts { ft[c] } else { f[c] };
        }
        pdf = if refracts { pdf_t } else { pdf };
    }
    (f, pdf)
}

/// The refraction lobe (without its selection) at a direction `wi` below the surface:
/// f and pdf, zero for microfacets that face away from either direction.
#[inline(always)]
fn refraction(b: &BsdfAt, wi: [f32; 3]) -> ([f32; 3], f32) {
    let e = if b.etap > 0.0 { b.etap } else { 1.5 };
    let wo = b.wo;
    let h = [wi[0] * e + wo[0], wi[1] * e + wo[1], wi[2] * e + wo[2]];
    let len = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
    // Facing up: the microfacet normal, whichever way the sum points.
    let sign = if h[2] < 0.0 { -1.0 / len } else { 1.0 / len };
    let m = [h[0] * sign, h[1] * sign, h[2] * sign];
    let dot_im = wi[0] * m[0] + wi[1] * m[1] + wi[2] * m[2];
    let dot_om = wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2];
    let facing = (dot_im < 0.0) & (dot_om > 0.0) & (len > 0.0);
    let a2 = b.a2;
    let dd = 1.0 + (a2 - 1.0) * m[2] * m[2];
    let d = a2 / (PI * dd * dd);
    let cos_i = -wi[2];
    let denom = dot_im + dot_om / e;
    let denom2 = denom * denom;
    let abs_im = -dot_im;
    // f = T·(1 − Fd)·D·G1(wo)·G1(wi)·|wi·m|·|wo·m|/(|cos_i|·cos_o·denom²)/η'², with
    // G1(wo) = 2·cos_o·k_o and G1(wi) = 2·|cos_i|/(|cos_i| + S_i).
    let g = 4.0 * b.k_o / (cos_i + smith_root(a2, cos_i));
    let k = d * g * abs_im * dot_om / (denom2 * e * e);
    let x = schlick_weight(dot_om);
    let base_weight = 1.0 - (b.fd0 + b.fd_rise * x);
    let f = each3(|c| {
        let v = b.transmission[c] * base_weight * k;
        if facing {
            v
        } else {
            0.0
        }
    });
    // The visible-normal pdf of m, G1(wo)·(wo·m)·D/cos_o = 2·k_o·(wo·m)·D, times
    // dm/dwi = |wi·m|/denom².
    let pdf = b.pt * 2.0 * b.k_o * dot_om * d * abs_im / denom2;
    (f, if facing { pdf } else { 0.0 })
}

/// [`BsdfAt::sample_direction`]: the three lobes' directions are all computed and one
/// is selected (with `REFRACT`, the refracted direction too, for lanes that refract).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN directions are refused with the rest
fn sample_direction_at<const REFRACT: bool>(
    b: &BsdfAt,
    u_lobe: f32,
    u: f32,
    v: f32,
) -> ([f32; 3], bool) {
    let wo = b.wo;
    let h = sample_ggx_vndf(wo, b.alpha, u, v);
    // reflect: 2·(wo·h)·h − wo
    let cos_h = wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2];
    let d2 = 2.0 * cos_h;
    let r = [d2 * h[0] - wo[0], d2 * h[1] - wo[1], d2 * h[2] - wo[2]];
    let (dx, dy) = concentric_disk_select(u, v);
    let cosine = [dx, dy, (1.0 - dx * dx - dy * dy).max(0.0).sqrt()];
    let specular = u_lobe < b.ps;
    let transmitted = !specular & (u_lobe < b.ps + b.pt);
    let microfacet = specular | transmitted;
    let wi = [
        if microfacet { r[0] } else { cosine[0] },
        if microfacet { r[1] } else { cosine[1] },
        if microfacet { r[2] } else { cosine[2] },
    ];
    // Every lobe's direction must leave above before the transmission lobe mirrors it.
    let ok = b.valid & (wi[2] > 0.0);
    let mut out = [wi[0], wi[1], if transmitted { -wi[2] } else { wi[2] }];
    let mut ok_out = ok;
    if REFRACT {
        // Refraction through the sampled microfacet h (Snell: sin_t = sin_i/η').
        let e = if b.etap > 0.0 { b.etap } else { 1.5 };
        let sin2_t = (1.0 - cos_h * cos_h).max(0.0) / (e * e);
        let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
        let k = cos_h / e - cos_t;
        let t = [
            -wo[0] / e + k * h[0],
            -wo[1] / e + k * h[1],
            -wo[2] / e + k * h[2],
        ];
        let refracts = transmitted & (b.etap > 0.0);
        // No total internal reflection, and the direction leaves below.
        let t_ok = b.valid & (sin2_t < 1.0) & (t[2] < 0.0) & (cos_h > 0.0);
        for c in 0..3 {
            out[c] = if refracts { t[c] } else { out[c] };
        }
        ok_out = if refracts { t_ok } else { ok };
    }
    (out, ok_out)
}

impl BsdfAt {
    /// f(wo, wi) and the pdf of sampling wi (both zero when wo is below the surface, or
    /// when wi is below and nothing is transmitted).
    #[inline(always)]
    pub fn eval(&self, wi: [f32; 3]) -> ([f32; 3], f32) {
        if self.etap > 0.0 {
            eval_checked::<true>(self, wi)
        } else {
            eval_checked::<false>(self, wi)
        }
    }

    /// Whether the surface transmits: light samples and continuations may then be below it.
    #[inline(always)]
    pub fn transmits(&self) -> bool {
        self.pt > 0.0
    }

    /// Whether path guiding may sample this BSDF's continuations: wo is above the surface,
    /// nothing is transmitted, and the reflection is diffuse or rough (a sharp specular
    /// lobe that is likely to be sampled would only lose the guide's share of samples).
    #[inline(always)]
    pub fn guidable(&self) -> bool {
        self.valid && self.pt == 0.0 && (self.a2 >= 0.01 || self.ps < 0.5)
    }

    /// Sample an incident direction from three uniform numbers: [`Self::sample_direction`]
    /// then [`Self::evaluate_sampled`], which a path vertex calls apart.
    #[cfg(test)]
    pub fn sample(&self, u_lobe: f32, u: f32, v: f32) -> Option<BsdfSample> {
        self.evaluate_sampled(self.sample_direction(u_lobe, u, v)?)
    }

    /// The first half of sampling an incident direction from three uniform numbers: the
    /// direction alone (None when the lobe's direction does not leave the right side of the
    /// surface).
    #[inline(always)]
    pub fn sample_direction(&self, u_lobe: f32, u: f32, v: f32) -> Option<[f32; 3]> {
        let (wi, ok) = if self.etap > 0.0 {
            sample_direction_at::<true>(self, u_lobe, u, v)
        } else {
            sample_direction_at::<false>(self, u_lobe, u, v)
        };
        ok.then_some(wi)
    }

    /// The second half of sampling: value and pdf of a direction from
    /// [`Self::sample_direction`].
    #[inline(always)]
    pub fn evaluate_sampled(&self, wi: [f32; 3]) -> Option<BsdfSample> {
        let (f, pdf) = if self.etap > 0.0 {
            eval_valid::<true>(self, wi)
        } else {
            eval_valid::<false>(self, wi)
        };
        (pdf > 0.0).then_some(BsdfSample { wi, f, pdf })
    }
}

/// [`BsdfAt::eval`]: zero when wo is below the surface or wi in its plane.
#[inline(always)]
fn eval_checked<const REFRACT: bool>(b: &BsdfAt, wi: [f32; 3]) -> ([f32; 3], f32) {
    let (f, pdf) = eval_valid::<REFRACT>(b, wi);
    let zero = !b.valid | (wi[2] == 0.0);
    let keep = |v: f32| if zero { 0.0 } else { v };
    ([keep(f[0]), keep(f[1]), keep(f[2])], keep(pdf))
}

/// Heitz 2018, "Sampling the GGX Distribution of Visible Normals" (isotropic case), on plain
/// floats with its branch as selects.
#[inline(always)]
fn sample_ggx_vndf(wo: [f32; 3], alpha: f32, u1: f32, u2: f32) -> [f32; 3] {
    let v = [alpha * wo[0], alpha * wo[1], wo[2]];
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let vh = [v[0] / len, v[1] / len, v[2] / len];
    let lensq = vh[0] * vh[0] + vh[1] * vh[1];
    let r_inv = lensq.sqrt().recip();
    let some = lensq > 0.0;
    let t1 = [
        if some { -vh[1] * r_inv } else { 1.0 },
        if some { vh[0] * r_inv } else { 0.0 },
        0.0,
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

#[cfg(test)]
mod tests;
