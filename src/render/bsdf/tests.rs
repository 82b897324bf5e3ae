//! Tests of the reflection model against a reference written from the glTF 2.0 specification
//! (Appendix B, `KHR_materials_specular`, `KHR_materials_transmission`) in f64 — normalised
//! half vectors, Smith's G1 through Λ, `mix` and `fresnel_mix` as the specification writes
//! them — not from the prepared single-precision form above. Plus the white furnace,
//! reciprocity, the SIMD lanes against the scalar model bit for bit, and ([`chi2`]) a χ²
//! test of the sampling routine against its own pdf, per lobe combination.

use super::lanes::{BsdfInputLanes, BsdfLanes};
use super::*;
use crate::color::{LUMA_B, LUMA_G, LUMA_R};
use crate::render::sampler::{Sampler, Stream};
use crate::render::simd::LANES;
use std::f64::consts::PI as PI64;

mod chi2;

/// A glTF material as the specification's parameters.
#[derive(Debug, Clone, Copy)]
struct Spec {
    base: [f64; 3],
    metallic: f64,
    roughness: f64,
    ior: f64,
    specular: f64,
    specular_color: [f64; 3],
    transmission: f64,
    /// Bounds a volume (refracts) rather than a thin wall.
    volume: bool,
}

impl Spec {
    fn new(base: [f64; 3], metallic: f64, roughness: f64) -> Self {
        Spec {
            base,
            metallic,
            roughness,
            ior: 1.5,
            specular: 1.0,
            specular_color: [1.0; 3],
            transmission: 0.0,
            volume: false,
        }
    }

    fn bsdf(&self) -> Bsdf {
        let (f0, f90) = Bsdf::dielectric_fresnel(
            self.ior as f32,
            self.specular as f32,
            self.specular_color.map(|c| c as f32),
        );
        Bsdf::gltf(
            self.base.map(|c| c as f32),
            self.metallic as f32,
            self.roughness as f32,
            f0,
            f90,
            self.transmission as f32,
            if self.volume { self.ior as f32 } else { 0.0 },
        )
    }

    /// GGX alpha as tonemeter clamps it.
    fn alpha(&self) -> f64 {
        (self.roughness * self.roughness).max(MIN_ALPHA as f64)
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}

/// The specification's BRDF + thin-walled BTDF, for wo above the surface.
fn reference(m: &Spec, wo: [f64; 3], wi: [f64; 3]) -> [f64; 3] {
    let a = m.alpha();
    let a2 = a * a;
    let below = wi[2] < 0.0;
    // KHR_materials_transmission: H_T = normalize(V − 2(N·L)N + L).
    let l = if below { [wi[0], wi[1], -wi[2]] } else { wi };
    let h = normalize([wo[0] + l[0], wo[1] + l[1], wo[2] + l[2]]);
    let (nl, nv, nh, vh) = (l[2], wo[2], h[2], dot(wo, h));
    // Appendix B: specular_brdf(α) = V·D.
    let d = a2 / (PI64 * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |c: f64| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    let vis = g1(nl) * g1(nv) / (4.0 * nl * nv);
    let specular_brdf = vis * d;
    // KHR_materials_specular.
    let f0_ior = ((m.ior - 1.0) / (m.ior + 1.0)).powi(2);
    let dielectric_f0 = m.specular_color.map(|c| (f0_ior * c).min(1.0) * m.specular);
    let dielectric_f90 = m.specular;
    let w = (1.0 - vh.abs()).powi(5);
    let dielectric_fresnel = dielectric_f0.map(|f| f + (dielectric_f90 - f) * w);
    let fmax = dielectric_fresnel.iter().cloned().fold(f64::MIN, f64::max);
    let metal_fresnel = m.base.map(|b| b + (1.0 - b) * w);
    let mut out = [0.0; 3];
    for c in 0..3 {
        let diffuse = m.base[c] / PI64;
        let btdf = specular_brdf * m.base[c]; // the lobe mirrored, tinted
        let base_layer = if below {
            m.transmission * btdf
        } else {
            (1.0 - m.transmission) * diffuse
        };
        let layer = if below { 0.0 } else { specular_brdf };
        let dielectric = dielectric_fresnel[c] * layer + (1.0 - fmax) * base_layer;
        let metal = if below {
            0.0
        } else {
            metal_fresnel[c] * specular_brdf
        };
        out[c] = (1.0 - m.metallic) * dielectric + m.metallic * metal;
    }
    out
}

fn f64v(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

fn f32v(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn lum64(c: [f64; 3]) -> f64 {
    LUMA_R as f64 * c[0] + LUMA_G as f64 * c[1] + LUMA_B as f64 * c[2]
}

fn random_dir(s: &mut Sampler, z_min: f32) -> [f32; 3] {
    loop {
        let (x, y) = s.next_2d();
        let z = s.next_f32();
        let v = [2.0 * x - 1.0, 2.0 * y - 1.0, 2.0 * z - 1.0];
        let l2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if l2 > 1e-4 && l2 <= 1.0 {
            let l = l2.sqrt();
            let d = v.map(|c| c / l);
            if d[2] > z_min {
                return d;
            }
        }
    }
}

/// A spread of materials: each lobe combination, the extensions' parameters, rough and smooth.
fn materials() -> Vec<Spec> {
    let mut v = Vec::new();
    for &r in &[1.0, 0.5, 0.2] {
        v.push(Spec::new([0.8, 0.5, 0.2], 0.0, r)); // glTF dielectric
        v.push(Spec::new([0.9, 0.6, 0.3], 1.0, r)); // metal
        v.push(Spec::new([0.7, 0.7, 0.4], 0.4, r)); // in between
        v.push(Spec {
            specular: 0.0,
            ..Spec::new([0.6, 0.6, 0.6], 0.0, r)
        }); // Lambertian
        v.push(Spec {
            specular: 0.5,
            ior: 1.33,
            ..Spec::new([0.5, 0.4, 0.3], 0.0, r)
        });
        v.push(Spec {
            specular_color: [2.0, 1.0, 0.5],
            ..Spec::new([0.5, 0.5, 0.5], 0.0, r)
        });
        v.push(Spec {
            transmission: 1.0,
            ..Spec::new([0.9, 0.95, 1.0], 0.0, r)
        });
        v.push(Spec {
            transmission: 0.5,
            metallic: 0.2,
            ..Spec::new([0.8, 0.8, 0.8], 0.0, r)
        });
        v.push(Spec {
            transmission: 1.0,
            volume: true,
            ..Spec::new([0.9, 0.95, 1.0], 0.0, r)
        });
    }
    v
}

/// The specification's volume transmission (KHR_materials_transmission's
/// specular_btdf, refracting by KHR_materials_volume's ior; Walter et al. 2007's microfacet
/// BTDF) in f64, for wo above on the side of index `eta_o` and wi below on the side of
/// index `eta_i`: T·(1 − Fd(v·m))·D·G·|wi·m||wo·m| η_i² / (|cos_i| cos_o (η_i wi·m + η_o wo·m)²)
/// for radiance, divided by (η_i/η_o)² across the interface.
fn reference_refraction(m: &Spec, wo: [f64; 3], wi: [f64; 3], outside: bool) -> [f64; 3] {
    let a2 = m.alpha() * m.alpha();
    let (eta_o, eta_i) = if outside { (1.0, m.ior) } else { (m.ior, 1.0) };
    let mut h = normalize([
        eta_o * wo[0] + eta_i * wi[0],
        eta_o * wo[1] + eta_i * wi[1],
        eta_o * wo[2] + eta_i * wi[2],
    ]);
    if h[2] < 0.0 {
        h = h.map(|x| -x);
    }
    let (im, om) = (dot(wi, h), dot(wo, h));
    if im >= 0.0 || om <= 0.0 {
        return [0.0; 3];
    }
    let d = a2 / (PI64 * (h[2] * h[2] * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |c: f64| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    let g = g1(wo[2]) * g1(-wi[2]);
    let btdf = d * g * im.abs() * om.abs() * eta_i * eta_i
        / (wi[2].abs() * wo[2] * (eta_i * im + eta_o * om).powi(2))
        / (eta_i / eta_o).powi(2);
    let f0_ior = ((m.ior - 1.0) / (m.ior + 1.0)).powi(2);
    let dielectric_f0 = m.specular_color.map(|c| (f0_ior * c).min(1.0) * m.specular);
    let w = (1.0 - om).powi(5);
    let fmax = dielectric_f0
        .map(|f| f + (m.specular - f) * w)
        .iter()
        .cloned()
        .fold(f64::MIN, f64::max);
    m.base
        .map(|b| (1.0 - m.metallic) * (1.0 - fmax) * m.transmission * b * btdf)
}

/// The refracting lobe equals Walter et al.'s BTDF written out in f64, entering and leaving.
#[test]
fn refraction_is_the_microfacet_btdf() {
    let mut s = Sampler::new(21, Stream::Pixel(4), 0);
    let mut checked = 0;
    for &r in &[1.0, 0.5, 0.2] {
        let m = Spec {
            transmission: 1.0,
            volume: true,
            ..Spec::new([0.9, 0.95, 1.0], 0.0, r)
        };
        let b = m.bsdf();
        for outside in [true, false] {
            for _ in 0..3000 {
                let wo = random_dir(&mut s, 0.05);
                let wi = random_dir(&mut s, -2.0);
                if wi[2] > -0.05 {
                    continue;
                }
                let (f, _) = b.at(wo, outside).eval(wi);
                let want = reference_refraction(&m, f64v(wo), f64v(wi), outside);
                let tol = 3e-4 + 2e-7 / m.alpha().powi(2);
                for c in 0..3 {
                    let err = (f[c] as f64 - want[c]).abs() / want[c].abs().max(1e-3);
                    assert!(
                        err < tol,
                        "{m:?} outside {outside} {wo:?} {wi:?}: {} vs {}",
                        f[c],
                        want[c]
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 5_000, "{checked}");
}

/// A smooth glass surface (roughness 0, tonemeter's α 0.01) refracts by Snell's law and
/// passes (1 − F(θ))/η'² of the radiance (the 1/η'² of radiance crossing an interface),
/// F = Schlick's at the incidence θ, entering (η' = 1.5) and leaving (η' = 1/1.5).
#[test]
fn smooth_refraction_obeys_snell_and_fresnel() {
    let m = Spec {
        transmission: 1.0,
        volume: true,
        ..Spec::new([1.0; 3], 0.0, 0.0)
    };
    let b = m.bsdf();
    for (outside, eta) in [(true, 1.5f64), (false, 1.0 / 1.5)] {
        for theta_deg in [0.0f64, 20.0, 35.0] {
            let t = theta_deg.to_radians();
            let wo = [t.sin() as f32, 0.0, t.cos() as f32];
            let at = b.at(wo, outside);
            let mut s = Sampler::new(2, Stream::Pixel(5), 0);
            let (mut sum, mut n_t, mut n, mut n_far) = (0.0f64, 0u32, 0u32, 0u32);
            let sin_t = t.sin() / eta;
            for _ in 0..100_000 {
                let (u, v) = s.next_2d();
                n += 1;
                let Some(bs) = at.sample(s.next_f32(), u, v) else {
                    continue;
                };
                if bs.wi[2] < 0.0 {
                    n_t += 1;
                    // Snell, to the lobe's width (GGX has long tails: count the strays).
                    let sin_i = ((bs.wi[0] * bs.wi[0] + bs.wi[1] * bs.wi[1]) as f64).sqrt();
                    n_far += ((sin_i - sin_t).abs() > 0.1) as u32;
                    sum += (bs.f[1] * bs.wi[2].abs() / bs.pdf) as f64;
                }
            }
            assert!(n_t > 1000);
            assert!(
                n_far * 50 < n_t,
                "{theta_deg}°: {n_far} of {n_t} off Snell's direction"
            );
            let f = 0.04 + 0.96 * (1.0 - t.cos()).powi(5);
            let want = (1.0 - f) / (eta * eta);
            let got = sum / n as f64;
            assert!(
                (got - want).abs() < 0.01 * want,
                "outside {outside} {theta_deg}°: transmitted {got} vs (1 − F)/η'² = {want}"
            );
        }
    }
}

/// `eval` equals the specification's formula (the prepared single-precision form and the
/// textbook form are different code), above and below the surface.
#[test]
fn eval_is_the_specification_brdf() {
    let mut s = Sampler::new(5, Stream::Pixel(1), 0);
    let mut checked = 0;
    for m in materials() {
        let b = m.bsdf();
        for _ in 0..3000 {
            let wo = random_dir(&mut s, 0.02);
            let wi = random_dir(&mut s, -2.0);
            if wi[2].abs() < 0.02 {
                continue;
            }
            let (f, _) = b.eval(wo, wi);
            let r = if m.volume && wi[2] < 0.0 {
                reference_refraction(&m, f64v(wo), f64v(wi), true)
            } else {
                reference(&m, f64v(wo), f64v(wi))
            };
            // f32 evaluation of D near the peak loses ~ε/α² (1 − h_z² cancels), as any form.
            let tol = 2e-4 + 2e-7 / m.alpha().powi(2);
            for c in 0..3 {
                let err = (f[c] as f64 - r[c]).abs() / r[c].abs().max(1e-3);
                assert!(
                    err < tol,
                    "{m:?} wo {wo:?} wi {wi:?}: channel {c} {} vs spec {}",
                    f[c],
                    r[c]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 50_000, "{checked}");
}

/// glTF's `fresnel_mix` with v·h and the separable Smith term are symmetric in wo and wi,
/// and so is the mirrored transmission lobe: f(wo, wi) = f(wi, wo) (with the frame turned
/// over for a transmitted pair, so that the new wo is above).
#[test]
fn reciprocity() {
    let mut s = Sampler::new(9, Stream::Pixel(2), 0);
    for m in materials() {
        let b = m.bsdf();
        for _ in 0..2000 {
            let wo = random_dir(&mut s, 0.05);
            let wi = random_dir(&mut s, -2.0);
            if wi[2].abs() < 0.05 {
                continue;
            }
            // (glTF's weight of a refracting lobe, 1 − F at the outgoing side's v·m, is
            // not reciprocal, and radiance changes by η'² across an interface.)
            if m.volume && wi[2] < 0.0 {
                continue;
            }
            let (f, _) = b.eval(wo, wi);
            let (g, _) = if wi[2] > 0.0 {
                b.eval(wi, wo)
            } else {
                let flip = |v: [f32; 3]| [v[0], v[1], -v[2]];
                b.eval(flip(wi), flip(wo))
            };
            for c in 0..3 {
                let tol = 1e-4 * f[c].abs().max(1e-3) + 1e-7 / (m.alpha() as f32).powi(2);
                assert!(
                    (f[c] - g[c]).abs() <= tol,
                    "{m:?} {wo:?} {wi:?}: {} vs {}",
                    f[c],
                    g[c]
                );
            }
        }
    }
}

/// The mean of f·|cos|/pdf over `n` samples from `b.sample`: the directional albedo.
fn albedo_by_sampling(b: &Bsdf, wo: [f32; 3], n: u32) -> [f64; 3] {
    let mut s = Sampler::new(3, Stream::Pixel(0), 0);
    let mut sum = [0.0f64; 3];
    for _ in 0..n {
        let (a, c) = s.next_2d();
        if let Some(bs) = b.sample(wo, s.next_f32(), a, c) {
            for (acc, f) in sum.iter_mut().zip(bs.f) {
                *acc += (f * bs.wi[2].abs() / bs.pdf) as f64;
            }
        }
    }
    sum.map(|x| x / n as f64)
}

/// The directional albedo of the specification's BRDF by deterministic quadrature: the
/// diffuse-like part over a grid in (cos θ, φ), the microfacet parts over a grid in the
/// half vector mapped through the inverse of GGX's cumulative D·cos (so that a sharp lobe
/// is resolved), dω_i = 4·|wo·h|·dω_h.
fn albedo_by_quadrature(m: &Spec, wo: [f64; 3]) -> [f64; 3] {
    let mut total = [0.0f64; 3];
    // (1) The base layers' diffuse part, which is smooth, over the hemisphere; (2) every
    // microfacet term (specular reflection of both layers, transmission) over half vectors.
    let n = 600;
    let a = m.alpha();
    let a2 = a * a;
    let f0_ior = ((m.ior - 1.0) / (m.ior + 1.0)).powi(2);
    let dielectric_f0 = m.specular_color.map(|c| (f0_ior * c).min(1.0) * m.specular);
    let fresnel = |vh: f64| {
        let w = (1.0 - vh.abs()).powi(5);
        let fd = dielectric_f0.map(|f| f + (m.specular - f) * w);
        let fmax = fd.iter().cloned().fold(f64::MIN, f64::max);
        let fm = m.base.map(|b| b + (1.0 - b) * w);
        (fd, fmax, fm)
    };
    for i in 0..n {
        let ct = (i as f64 + 0.5) / n as f64;
        let st = (1.0 - ct * ct).sqrt();
        for j in 0..n {
            let phi = 2.0 * PI64 * (j as f64 + 0.5) / n as f64;
            let wi = [st * phi.cos(), st * phi.sin(), ct];
            let h = normalize([wo[0] + wi[0], wo[1] + wi[1], wo[2] + wi[2]]);
            let (_, fmax, _) = fresnel(dot(wo, h));
            for (acc, base) in total.iter_mut().zip(m.base) {
                let diffuse = (1.0 - m.transmission) * base / PI64;
                *acc +=
                    (1.0 - m.metallic) * (1.0 - fmax) * diffuse * ct * 2.0 * PI64 / (n * n) as f64;
            }
        }
    }
    for i in 0..n {
        let u = (i as f64 + 0.5) / n as f64;
        // GGX: the cumulative of D·cos θ_h over θ_h is u = tan²/(α² + tan²).
        let tan2 = a2 * u / (1.0 - u);
        let cth = 1.0 / (1.0 + tan2).sqrt();
        let sth = (1.0 - cth * cth).sqrt();
        for j in 0..n {
            let phi = 2.0 * PI64 * (j as f64 + 0.5) / n as f64;
            let h = [sth * phi.cos(), sth * phi.sin(), cth];
            let vh = dot(wo, h);
            if vh <= 0.0 {
                continue;
            }
            let l = [
                2.0 * vh * h[0] - wo[0],
                2.0 * vh * h[1] - wo[1],
                2.0 * vh * h[2] - wo[2],
            ];
            if l[2] <= 0.0 {
                continue;
            }
            // ∫ g D cos_h dω_h = mean of g over the grid; here g = f_micro·cos_i·4·vh / (D·cos_h)
            // with f_micro = X·D·V, so g = X·V·cos_i·4·vh/cos_h.
            let g1 = |c: f64| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
            let vis = g1(l[2]) * g1(wo[2]) / (4.0 * l[2] * wo[2]);
            let weight = vis * l[2] * 4.0 * vh / cth / (n * n) as f64;
            let (fd, fmax, fm) = fresnel(vh);
            for c in 0..3 {
                let reflect = (1.0 - m.metallic) * fd[c] + m.metallic * fm[c];
                let transmit = (1.0 - m.metallic) * (1.0 - fmax) * m.transmission * m.base[c];
                total[c] += (reflect + transmit) * weight;
            }
        }
    }
    total
}

/// White furnace: for white materials of every roughness from 0.05 to 1, metallic 0 and 1,
/// opaque and transmissive, and views from normal to grazing, the sampled directional albedo
/// (f·|cos|/pdf from `sample`) equals the quadrature of the specification's BRDF, and a metal
/// never reflects more than it receives.
///
/// A dielectric does not conserve energy in glTF's model at grazing views: `fresnel_mix`
/// takes the Fresnel term at v·h, so a smooth coat reflects F(v·h) ≈ F(cos_o) at its peak
/// while the diffuse base, whose half vectors are mostly near the normal, keeps nearly
/// 1 − F(0°). The furnace shows that gain and checks that it is the specification's, and
/// only views at or above 45° are required to stay within 1 (to within 0.2 %, the
/// specification's own slight gain there).
#[test]
fn white_furnace() {
    for &rough in &[0.05, 0.1, 0.3, 0.6, 1.0] {
        for &metallic in &[0.0, 1.0] {
            for &transmission in &[0.0, 1.0] {
                let m = Spec {
                    transmission,
                    ..Spec::new([1.0; 3], metallic, rough)
                };
                let b = m.bsdf();
                for &cos_o in &[1.0f64, 0.7, 0.3, 0.1] {
                    let wo = [(1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o];
                    let q = albedo_by_quadrature(&m, wo);
                    let s = albedo_by_sampling(&b, f32v(wo), 200_000);
                    eprintln!(
                        "furnace: roughness {rough:4.2} metallic {metallic} transmission {transmission} cos_o {cos_o:3.1}: albedo {:.4} (quadrature of the specification {:.4})",
                        s[1], q[1]
                    );
                    for c in 0..3 {
                        if metallic == 1.0 || cos_o >= 0.7 {
                            assert!(q[c] <= 1.002, "{m:?} cos {cos_o}: albedo {}", q[c]);
                            assert!(s[c] <= 1.002 + 0.005, "{m:?} cos {cos_o}: {}", s[c]);
                        }
                        assert!(
                            (q[c] - s[c]).abs() < 0.01 * q[c].max(0.05),
                            "{m:?} cos {cos_o}: quadrature {} vs sampling {}",
                            q[c],
                            s[c]
                        );
                    }
                }
            }
        }
    }
}

/// The same agreement for coloured and extended materials, at one oblique view.
#[test]
fn sampling_matches_quadrature_for_every_material() {
    // (The quadrature knows the thin wall's lobe; refraction has tests of its own.)
    for m in materials().into_iter().filter(|m| !m.volume) {
        let b = m.bsdf();
        let wo = [0.6f64, 0.2, (1.0f64 - 0.4).sqrt()];
        let wo = normalize(wo);
        let q = albedo_by_quadrature(&m, wo);
        let s = albedo_by_sampling(&b, f32v(wo), 200_000);
        assert!(
            (lum64(q) - lum64(s)).abs() < 0.01 * lum64(q).max(0.05),
            "{m:?}: quadrature {q:?} vs sampling {s:?}"
        );
    }
}

#[test]
fn cosine_receiver_integrates_cosine() {
    let r = Bsdf::cosine_receiver();
    let s = albedo_by_sampling(&r, [0.0, 0.0, 1.0], 50_000);
    for c in s {
        assert!((c - PI64).abs() < 1e-5, "{c}");
    }
}

/// MTL's constant lobe: Ks = 0 is exactly Lambertian (albedo Kd at every view), and a
/// Ks lobe reflects at most Ks.
#[test]
fn constant_lobe() {
    let lambert = Bsdf::constant([0.5, 0.4, 0.3], [0.0; 3], 1.0);
    assert!(!lambert.has_specular());
    for cos_o in [1.0f32, 0.5, 0.05] {
        let wo = [(1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o];
        let (f, _) = lambert.eval(wo, [0.3, 0.1, 0.948_683_3]);
        assert_eq!(f, [0.5 * FRAC_1_PI, 0.4 * FRAC_1_PI, 0.3 * FRAC_1_PI]);
        let glossy = Bsdf::constant([0.0; 3], [0.2; 3], 0.3);
        let a = albedo_by_sampling(&glossy, wo, 100_000);
        assert!(a[0] <= 0.2 + 2e-3 && a[0] > 0.1, "{a:?}");
    }
}

/// Every lane of [`BsdfLanes`] gives the bits of the scalar [`BsdfAt`] methods.
#[test]
fn lanes_match_scalar_bit_for_bit() {
    let mut s = Sampler::new(5, Stream::Pixel(0), 0);
    let mats = materials();
    let (mut transmitted, mut sampled) = (0, 0);
    for round in 0..200 {
        let mut lanes = BsdfLanes::default();
        let mut inputs = BsdfInputLanes::default();
        let mut scalar = Vec::new();
        for i in 0..LANES {
            let b = if (round + i) % 9 == 8 {
                Bsdf::cosine_receiver()
            } else {
                mats[(round * 7 + i) % mats.len()].bsdf()
            };
            inputs.set(i, &b);
            assert_eq!(inputs.get(i), b);
            let wo = random_dir(&mut s, -0.3);
            let outside = (round + i) % 3 != 0;
            lanes.set_at(i, &b, wo, outside);
            scalar.push(b.at(wo, outside));
        }
        for (i, at) in scalar.iter().enumerate() {
            let wi = random_dir(&mut s, -2.0);
            let bits = |v: ([f32; 3], f32)| (v.0.map(f32::to_bits), v.1.to_bits());
            assert_eq!(
                bits(lanes.eval::<true>(i, wi)),
                bits(at.eval(wi)),
                "eval, lane {i}"
            );
            if at.etap == 0.0 {
                assert_eq!(
                    bits(lanes.eval::<false>(i, wi)),
                    bits(at.eval(wi)),
                    "lane {i}"
                );
            }
            let (u_lobe, (u, v)) = (s.next_f32(), s.next_2d());
            let want = at.sample_direction(u_lobe, u, v);
            let (wi_l, ok) = lanes.sample_direction::<true>(i, u_lobe, u, v);
            if at.etap == 0.0 {
                let (w2, ok2) = lanes.sample_direction::<false>(i, u_lobe, u, v);
                assert_eq!((w2.map(f32::to_bits), ok2), (wi_l.map(f32::to_bits), ok));
            }
            assert_eq!(ok, want.is_some(), "sample, lane {i}");
            if let Some(w) = want {
                assert_eq!(wi_l.map(f32::to_bits), w.map(f32::to_bits));
                let e = at.evaluate_sampled(w).map(|b| (b.f, b.pdf));
                let l = lanes.eval_sampled::<true>(i, wi_l);
                if let Some(e) = e {
                    assert_eq!(bits(l), bits(e), "eval_sampled, lane {i}");
                }
                sampled += 1;
                transmitted += (w[2] < 0.0) as u32;
            }
        }
    }
    assert!(
        sampled > 5_000 && transmitted > 300,
        "{sampled} {transmitted}"
    );
}
