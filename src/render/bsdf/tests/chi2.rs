//! pbrt-v4's χ² test of the BSDF's sampling routine against its own pdf, per lobe
//! combination.

use super::*;

/// Complementary error function (Numerical Recipes' Chebyshev fit, |error| < 1.2e-7).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// P(χ²_k ≥ x) by the Wilson–Hilferty transform (accurate to a few 1e-3 in p for k ≥ 10,
/// ample for a 1e-3 significance level).
fn chi2_p_value(x: f64, k: f64) -> f64 {
    let z = ((x / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// pbrt-v4's χ² test of a sampling routine: histogram `n` samples over a (cos θ, φ) grid of
/// the whole sphere, integrate the pdf over each cell (a sub-grid of midpoints), pool cells
/// with expected counts below 5, and reject at a significance of 1e-3 (Šidák-corrected
/// over the tests run).
fn chi2_test(name: &str, b: &Bsdf, wo: [f32; 3], tests: usize) {
    let (nt, np, sub) = (24usize, 48usize, 8usize);
    let n = 400_000u32;
    let mut counts = vec![0.0f64; nt * np];
    let mut s = Sampler::new(17, Stream::Pixel(3), 0);
    let cell = |w: [f32; 3]| {
        let ct = (w[2] as f64).clamp(-1.0, 1.0);
        let t = (((ct + 1.0) * 0.5) * nt as f64).min(nt as f64 - 1.0) as usize;
        let phi = (w[1] as f64).atan2(w[0] as f64).rem_euclid(2.0 * PI64);
        let p = ((phi / (2.0 * PI64)) * np as f64).min(np as f64 - 1.0) as usize;
        t * np + p
    };
    for _ in 0..n {
        let u_lobe = s.next_f32();
        let (u, v) = s.next_2d();
        if let Some(bs) = b.sample(wo, u_lobe, u, v) {
            counts[cell(bs.wi)] += 1.0;
        }
    }
    let at = b.at(wo, true);
    // Each cell is integrated over sub-steps in θ (weight sin θ), not in cos θ: a sharp
    // lobe at a pole (a refracted one, at normal incidence) is then resolved.
    let mut expected = vec![0.0f64; nt * np];
    let d_phi = 2.0 * PI64 / (np * sub) as f64;
    let sub_t = 4 * sub;
    for t in 0..nt {
        let c_lo = -1.0 + 2.0 * t as f64 / nt as f64;
        let c_hi = -1.0 + 2.0 * (t + 1) as f64 / nt as f64;
        let (th_a, th_b) = (c_hi.clamp(-1.0, 1.0).acos(), c_lo.clamp(-1.0, 1.0).acos());
        let d_th = (th_b - th_a) / sub_t as f64;
        for k in 0..sub_t {
            let th = th_a + (k as f64 + 0.5) * d_th;
            let (st, ct) = th.sin_cos();
            for p in 0..np * sub {
                let phi = (p as f64 + 0.5) * d_phi;
                let w = [st * phi.cos(), st * phi.sin(), ct];
                let (_, pdf) = at.eval(f32v(w));
                expected[t * np + p / sub] += pdf as f64 * st * d_th * d_phi * n as f64;
            }
        }
    }
    // Pool low-expectation cells, in order of expectation, as pbrt does.
    let mut order: Vec<usize> = (0..nt * np).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut chi2, mut dof) = (0.0f64, 0usize);
    let (mut pool_e, mut pool_o) = (0.0, 0.0);
    for &i in &order {
        if expected[i] == 0.0 {
            assert!(
                counts[i] == 0.0,
                "{name}: {} samples in a cell of zero pdf",
                counts[i]
            );
            continue;
        }
        if expected[i] < 5.0 {
            pool_e += expected[i];
            pool_o += counts[i];
            if pool_e < 5.0 {
                continue;
            }
            chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
            dof += 1;
            (pool_e, pool_o) = (0.0, 0.0);
            continue;
        }
        chi2 += (counts[i] - expected[i]).powi(2) / expected[i];
        dof += 1;
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1;
    }
    let p = chi2_p_value(chi2, (dof - 1) as f64);
    let alpha = 1.0 - (1.0f64 - 1e-3).powf(1.0 / tests as f64);
    assert!(
        p > alpha,
        "{name}: χ² = {chi2:.1} with {} dof, p = {p:.2e} < {alpha:.2e}",
        dof - 1
    );
}

#[test]
fn sampling_passes_chi2_per_lobe_combination() {
    let cases: Vec<(&str, Bsdf)> = vec![
        (
            "diffuse",
            Spec {
                specular: 0.0,
                ..Spec::new([0.7; 3], 0.0, 1.0)
            }
            .bsdf(),
        ),
        (
            "specular (metal)",
            Spec::new([0.9, 0.7, 0.5], 1.0, 0.4).bsdf(),
        ),
        (
            "diffuse + specular",
            Spec::new([0.6, 0.5, 0.4], 0.0, 0.5).bsdf(),
        ),
        (
            "specular + transmission",
            Spec {
                transmission: 1.0,
                ..Spec::new([0.9; 3], 0.0, 0.5)
            }
            .bsdf(),
        ),
        (
            "diffuse + specular + transmission",
            Spec {
                transmission: 0.5,
                ..Spec::new([0.8; 3], 0.0, 0.6)
            }
            .bsdf(),
        ),
        ("MTL Kd + Ks", Bsdf::constant([0.5; 3], [0.3; 3], 0.5)),
        (
            "specular + refraction",
            Spec {
                transmission: 1.0,
                volume: true,
                ..Spec::new([0.9; 3], 0.0, 0.5)
            }
            .bsdf(),
        ),
    ];
    let views = [
        [0.0f32, 0.0, 1.0],
        [0.8, 0.0, 0.6],
        [0.97, 0.0, 0.243_104_9],
    ];
    let tests = cases.len() * views.len();
    for (name, b) in &cases {
        for wo in views {
            chi2_test(&format!("{name}, wo {wo:?}"), b, wo, tests);
        }
    }
}
