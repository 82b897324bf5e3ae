//! The analytic skies' sampling through the path tracer's own diffusor estimate (light
//! samples weighted against the receiver's cosine samples, MIS): readings sampled by the
//! sky's luminance agree with those sampled by the cosine, and their standard errors at equal
//! samples, printed: `cargo test --release --lib sky_sampling -- --nocapture`.

use super::*;
use crate::accel::Accel;
use crate::render::path::PathIntegrator;
use crate::render::sampler::{Sampler, Stream};
use crate::render::vertex::Stages;
use crate::scene::SceneDesc;

/// A scene of one small triangle far below the origin under the sky of the sidecar tables
/// `sky`, loaded as a user's file is.
fn open_sky(name: &str, sky: &str) -> SceneDesc {
    let dir = std::env::temp_dir().join(format!(
        "tonemeter-sky-sampling-{}-{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let sidecar = format!(
        "geometry = \"far.obj\"\n\n{sky}\n\n[camera]\nposition = [0.0, 0.0, 0.0]\n\
         look_at = [0.0, 0.0, -1.0]\nyfov_deg = 90.0\n"
    );
    let far = "v -0.5 -500 -0.5\nv 0.5 -500 -0.5\nv 0 -500 0.5\nf 1 2 3\n";
    for (file, text) in [("far.obj", far), ("open.toml", &sidecar)] {
        std::fs::write(dir.join(file), text).unwrap();
    }
    let path = dir.join("open.toml");
    let desc = crate::scene::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    desc
}

/// Mean and standard error (lux) of `n` samples of the illuminance at the origin on a
/// receiver facing unit `normal`.
fn reading(integ: &PathIntegrator, normal: Vec3A, n: u64) -> (f64, f64) {
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for k in 0..n {
        let mut sampler = Sampler::new(5, Stream::Diffusor(0), k);
        let (e, _) = integ.irradiance_sample(Vec3A::ZERO, normal, &mut sampler);
        let y = crate::color::luminance(e.into()) as f64;
        s += y;
        s2 += y * y;
    }
    let mean = s / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(0.0) * n as f64 / (n - 1) as f64;
    (mean, (var / n as f64).sqrt())
}

/// Readings of `desc` at `normals`, `n` samples each, with the sky's light samples by the
/// cosine or as the light set draws them.
fn readings(desc: &SceneDesc, cosine: bool, normals: &[Vec3A], n: u64) -> Vec<(f64, f64)> {
    let accel = Accel::build(desc, 1).unwrap();
    let mut stages = Stages::new(desc, 500.0, 8, 6);
    if cosine {
        stages.lights.sample_sky_by_cosine();
    }
    let integ = PathIntegrator {
        accel: &accel,
        stages,
    };
    normals.iter().map(|&nrm| reading(&integ, nrm, n)).collect()
}

#[test]
fn a_clear_sky_sampled_by_luminance_has_the_cosines_mean_and_less_error_facing_the_sun() {
    // The sun due south (+Z), 35° high; its own light 0, so only the sky lights.
    let desc = open_sky(
        "clear",
        "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = 3000\n\n[sun]\n\
         elevation_deg = 35\nazimuth_deg = 180\ndirect_normal_illuminance_lux = 0\n",
    );
    assert!(matches!(
        desc.sky_model,
        SkyModel::CieGeneral { sky_type: 12, .. }
    ));
    // The fastest of five builds: the machine is shared.
    let build_s = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            assert!(SkyLuminanceSampler::new(desc.sky_model).is_some());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    let normals = [
        ("up", Vec3A::Y),
        ("vertical towards the sun", Vec3A::Z),
        ("vertical away from the sun", Vec3A::NEG_Z),
        ("vertical east", Vec3A::X),
    ];
    let dirs: Vec<Vec3A> = normals.iter().map(|n| n.1).collect();
    let n = 1 << 14;
    let cos = readings(&desc, true, &dirs, n);
    let lum = readings(&desc, false, &dirs, n);
    eprintln!(
        "CIE clear sky, sun 35° high: distribution {COLUMNS} × {ROWS} built in {:.2} ms",
        build_s * 1e3
    );
    for (((name, _), c), l) in normals.iter().zip(&cos).zip(&lum) {
        eprintln!(
            "{name}, {n} samples: cosine {:.1} ± {:.2} lux, luminance {:.1} ± {:.2} lux, \
             standard error ratio (cosine / luminance) {:.2}",
            c.0,
            c.1,
            l.0,
            l.1,
            c.1 / l.1
        );
        // Both are unbiased estimates of the same illuminance.
        let se = (c.1 * c.1 + l.1 * l.1).sqrt();
        assert!((c.0 - l.0).abs() < 4.0 * se, "{name}: {c:?} vs {l:?}");
    }
    // Facing the bright side of the sky, the luminance is the better guide.
    assert!(
        lum[0].1 < 0.85 * cos[0].1,
        "up: {:?} vs {:?}",
        lum[0],
        cos[0]
    );
    assert!(
        lum[1].1 < 0.95 * cos[1].1,
        "towards: {:?} vs {:?}",
        lum[1],
        cos[1]
    );
}

#[test]
fn only_skies_with_a_sun_are_sampled_by_luminance() {
    let sun = [0.0, 0.6, 0.8];
    for (model, want) in [
        (SkyModel::Uniform, SkySampling::Cosine),
        (SkyModel::CieOvercast, SkySampling::Cosine),
        (
            SkyModel::CieGeneral { sky_type: 1, sun },
            SkySampling::Cosine,
        ),
        (
            SkyModel::CieGeneral { sky_type: 5, sun },
            SkySampling::Cosine,
        ),
        (
            SkyModel::CieGeneral { sky_type: 12, sun },
            SkySampling::Luminance,
        ),
        (
            SkyModel::CieGeneral { sky_type: 7, sun },
            SkySampling::Luminance,
        ),
    ] {
        assert_eq!(SkySampling::of(model), want, "{model:?}");
        assert_eq!(
            SkyLuminanceSampler::new(model).is_some(),
            want == SkySampling::Luminance
        );
    }
}

#[test]
fn the_mixture_samples_where_its_pdf_says_and_only_above_the_horizon() {
    let model = SkyModel::CieGeneral {
        sky_type: 12,
        sun: [0.0, 0.574, 0.819],
    };
    let s = SkyLuminanceSampler::new(model).unwrap();
    let n = Vec3A::new(0.0, 0.0, -1.0);
    let mut sampler = Sampler::new(3, Stream::Diffusor(0), 0);
    let mut above = 0;
    for _ in 0..20_000 {
        let (wi, pdf) = s.sample(n, sampler.next_2d());
        assert!((wi.length() - 1.0).abs() < 1e-4);
        assert_eq!(pdf, s.pdf(n, wi));
        assert!(pdf > 0.0);
        // The distribution's samples lie above the horizon; the cosine's in front of `n`.
        assert!(wi.y > 0.0 || wi.dot(n) > 0.0, "{wi}");
        above += (wi.y > 0.0) as u32;
    }
    // A quarter from the cosine about a horizontal normal, half of them below the horizon.
    assert!(above > 20_000 * 8 / 10, "{above}");
}
