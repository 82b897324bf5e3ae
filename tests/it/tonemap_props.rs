//! Properties of the operators: monotonicity, scale (in)variance, the min-info-loss search
//! against brute force, errors for invalid parameters and images; the survey's section 4
//! claims as direction tests on small synthetic images.

use proptest::prelude::*;
use tonemeter::color::luminance_f64;
use tonemeter::image::{RadianceImage, Units};
use tonemeter::tonemap::ops::min_info_loss::{
    clip_bins, search_component, search_pixel, MinInfoLoss, Unit,
};
use tonemeter::tonemap::{by_name, ColourMode, Display, ImageStats, Params, ALL_OPERATOR_NAMES};

fn image(px: Vec<[f32; 3]>, w: usize) -> RadianceImage {
    let mut img = RadianceImage::new(w, px.len() / w);
    img.rgb = px;
    img.meta.units = Units::AbsoluteCdM2;
    img
}

/// Map an image with an operator (with diffusors where needed).
fn map(
    name: &str,
    params: &Params,
    img: &RadianceImage,
    lux: &[f64],
) -> tonemeter::Result<Vec<[f32; 3]>> {
    let s = ImageStats::from_image(img)?.with_diffusors(lux);
    let p = by_name(name, params)?.prepare(&s, &Display::default())?;
    Ok(p.apply(img)?.display_linear)
}

fn mean_n(out: &[[f32; 3]]) -> f64 {
    out.iter().map(|c| luminance_f64(*c)).sum::<f64>() / out.len() as f64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, .. ProptestConfig::default() })]

    #[test]
    fn monotone_on_grey_ramps(lo in -4.0f64..1.0, span in 0.5f64..7.0, n in 3usize..40) {
        let px: Vec<[f32; 3]> = (0..n).map(|i| [10f64.powf(lo + span * i as f64 / (n - 1) as f64) as f32; 3]).collect();
        let mut with_zero = px.clone();
        with_zero.insert(0, [0.0; 3]);
        let img = image(with_zero, n + 1);
        for name in ALL_OPERATOR_NAMES {
            let out = map(name, &Params::default(), &img, &[100.0]).unwrap();
            for w in out.windows(2) {
                prop_assert!(w[1][1] >= w[0][1], "{name} not monotone: {:?}", w);
            }
        }
    }

    #[test]
    fn relative_operators_are_scale_invariant(seed in proptest::collection::vec(0.0f32..50.0, 12), j in -10i32..10) {
        // Powers of two scale f32 values exactly, so the comparison can be tight.
        let k = 2f32.powi(j);
        let px: Vec<[f32; 3]> = seed.chunks(3).map(|c| [c[0], c[1], c[2] + 0.1]).collect();
        let img = image(px.clone(), 4);
        let img_k = image(px.iter().map(|c| c.map(|v| v * k)).collect(), 4);
        for name in ["mean-value", "exponential", "min-info-loss", "incident", "linear-max", "schlick94", "interactive"] {
            let a = map(name, &Params::default(), &img, &[120.0, 300.0]).unwrap();
            let b = map(name, &Params::default(), &img_k, &[120.0 * k as f64, 300.0 * k as f64]).unwrap();
            for (x, y) in a.iter().zip(&b) {
                for c in 0..3 {
                    prop_assert!((x[c] - y[c]).abs() < 1e-5, "{name}: {:?} vs {:?}", x, y);
                }
            }
        }
    }

    #[test]
    fn min_info_loss_matches_brute_force(px in proptest::collection::vec((0u8..4, 0.0f64..12.0, 0.0f64..12.0, 0.0f64..12.0), 1..25), c in 2.0f64..200.0) {
        // Values spread over 2^-12..1 (and some exact zeros), times 100.
        let px: Vec<[f32; 3]> = px.iter().map(|&(z, a, b, d)| {
            let v = |e: f64| (100.0 * (-e).exp2()) as f32;
            [if z == 0 { 0.0 } else { v(a) }, v(b), v(d)]
        }).collect();
        let w = px.len();
        let img = image(px.clone(), w);
        let s = ImageStats::from_image(&img).unwrap();
        let h = &s.histogram;
        let clip = clip_bins(c, h.bin_width);
        let k = h.bins();
        let bins: Vec<[usize; 3]> = px.iter().map(|p| p.map(|v| h.bin_of(v as f64))).collect();
        // Brute force: count outside entries for every window start, first minimum.
        let (mut best_c, mut best_p) = ((0usize, u64::MAX), (0usize, u64::MAX));
        for a in 0..=(k - clip) {
            let inside = |b: usize| b >= a && b < a + clip;
            let lc = bins.iter().flatten().filter(|&&b| !inside(b)).count() as u64;
            let lp = bins.iter().filter(|b| !b.iter().all(|&x| inside(x))).count() as u64;
            if lc < best_c.1 { best_c = (a, lc); }
            if lp < best_p.1 { best_p = (a, lp); }
        }
        let wc = search_component(&h.component, clip);
        let wp = search_pixel(&h.pixel_bins, k, clip);
        prop_assert_eq!((wc.start, wc.lost), best_c);
        prop_assert_eq!((wp.start, wp.lost), best_p);
    }
}

#[test]
fn absolute_operators_are_not_scale_invariant() {
    let px: Vec<[f32; 3]> = (0..16)
        .map(|i| {
            [
                (i as f32 + 1.0) * 3.0,
                (i as f32 + 1.0) * 2.0,
                1.0 + i as f32,
            ]
        })
        .collect();
    let img = image(px.clone(), 4);
    let img_k = image(px.iter().map(|c| c.map(|v| v * 1000.0)).collect(), 4);
    for name in [
        "ward94",
        "tumblin-rushmeier93",
        "tumblin-rushmeier99",
        "ferwerda96",
    ] {
        let a = mean_n(&map(name, &Params::default(), &img, &[]).unwrap());
        let b = mean_n(&map(name, &Params::default(), &img_k, &[]).unwrap());
        assert!(
            b > 1.3 * a && b - a > 0.005,
            "{name}: ×1000 light should look brighter: {a} → {b}"
        );
    }
}

#[test]
fn invalid_parameters_are_errors() {
    let img = image(vec![[1.0, 2.0, 3.0], [10.0, 10.0, 10.0]], 2);
    let s = ImageStats::from_image(&img).unwrap();
    let d = Display::default();
    let bad: Vec<(&str, Params)> = vec![
        (
            "interactive",
            Params {
                contrast: Some(1.0),
                ..Default::default()
            },
        ),
        (
            "interactive",
            Params {
                aperture: Some(f64::NAN),
                ..Default::default()
            },
        ),
        (
            "interactive",
            Params {
                aperture: Some(f64::INFINITY),
                ..Default::default()
            },
        ),
        (
            "min-info-loss",
            Params {
                contrast: Some(0.5),
                ..Default::default()
            },
        ),
        (
            "min-info-loss",
            Params {
                unit: Some("area".into()),
                ..Default::default()
            },
        ),
        (
            "schlick94",
            Params {
                m: Some(256.0),
                n: Some(256.0),
                ..Default::default()
            },
        ),
        (
            "schlick94",
            Params {
                p: Some(-3.0),
                ..Default::default()
            },
        ),
        ("incident", Params::default()), // no diffusors
        (
            "incident",
            Params {
                atmosphere: Some(-1.0),
                ..Default::default()
            },
        ),
        (
            "schlick94",
            Params {
                colour_mode: Some(ColourMode::Scale),
                ..Default::default()
            },
        ),
        ("no-such-op", Params::default()),
    ];
    for (name, p) in bad {
        let r = by_name(name, &p).and_then(|op| op.prepare(&s, &d));
        assert!(r.is_err(), "{name} {p:?} should fail");
    }
    let e = by_name("nope", &Params::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("ward94") && e.contains("ferwerda96"), "{e}");
    let bad_display = Display { contrast: 1.0, ..d };
    assert!(by_name("interactive", &Params::default())
        .unwrap()
        .prepare(&s, &bad_display)
        .is_err());
    // Relative units: the absolute operators refuse, with the remedy in the message.
    let mut rel = img.clone();
    rel.meta.units = Units::Relative;
    let sr = ImageStats::from_image(&rel).unwrap();
    for name in [
        "ward94",
        "tumblin-rushmeier93",
        "tumblin-rushmeier99",
        "ferwerda96",
    ] {
        let e = by_name(name, &Params::default())
            .unwrap()
            .prepare(&sr, &d)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("--units-scale") && e.contains("--assume-absolute"),
            "{e}"
        );
    }
    assert!(by_name("mean-value", &Params::default())
        .unwrap()
        .prepare(&sr, &d)
        .is_ok());
}

#[test]
fn black_and_nan_images_are_errors() {
    let black = image(vec![[0.0; 3]; 4], 2);
    let s = ImageStats::from_image(&black).unwrap();
    for name in ALL_OPERATOR_NAMES {
        let s = s.clone().with_diffusors(&[100.0]);
        assert!(
            by_name(name, &Params::default())
                .unwrap()
                .prepare(&s, &Display::default())
                .is_err(),
            "{name}"
        );
    }
    for bad in [f32::NAN, f32::INFINITY] {
        let img = image(vec![[1.0; 3], [bad, 0.0, 0.0]], 2);
        assert!(ImageStats::from_image(&img).is_err());
    }
}

// ---- the survey's claims as direction tests on small synthetic rooms ----

/// A 16×16 Lambertian "room": albedos 0.2–0.8 (deterministic pattern) tinted (1, 0.9, 0.7)
/// under illuminance E lux: L = ρE/π.
fn room(e_lux: f64, albedo: impl Fn(usize) -> f64) -> RadianceImage {
    let px = (0..256)
        .map(|i| {
            let l = (albedo(i) * e_lux / std::f64::consts::PI) as f32;
            [l, l * 0.9, l * 0.7]
        })
        .collect();
    image(px, 16)
}

fn pattern(i: usize) -> f64 {
    0.2 + 0.6 * ((i * 37 + 11) % 101) as f64 / 100.0
}

#[test]
fn light_strength_mean_value_invariant_ward_not() {
    let means = |name: &str| -> Vec<f64> {
        [0.3, 300.0, 300_000.0]
            .iter()
            .map(|&e| mean_n(&map(name, &Params::default(), &room(e, pattern), &[e]).unwrap()))
            .collect()
    };
    let mv = means("mean-value");
    assert!(
        (mv[0] - mv[1]).abs() < 1e-5 && (mv[1] - mv[2]).abs() < 1e-5,
        "{mv:?}"
    );
    let w = means("ward94");
    assert!(w[0] < 0.05 && w[0] < w[1] && w[1] < w[2], "ward {w:?}");
}

#[test]
fn coal_and_snow() {
    for (rho, _) in [(0.05, "coal"), (0.9, "snow")] {
        let img = room(300.0, |_| rho);
        let mv = mean_n(&map("mean-value", &Params::default(), &img, &[300.0]).unwrap());
        let ex = mean_n(&map("exponential", &Params::default(), &img, &[300.0]).unwrap());
        let il = mean_n(&map("incident", &Params::default(), &img, &[300.0]).unwrap());
        // Mean luminance of the mapped (tinted) image: the tint's Y factor.
        let tint = luminance_f64([1.0, 0.9, 0.7]);
        assert!((mv - 0.5).abs() < 1e-3, "mean value {rho}: {mv}");
        assert!((ex - 0.632).abs() < 1e-3, "exponential {rho}: {ex}");
        assert!((il / tint - rho).abs() < 1e-3, "incident {rho}: {il}");
    }
}

#[test]
fn black_box_explodes_schlick_p() {
    let base = room(300.0, pattern);
    let mut boxed = base.clone();
    boxed.rgb[100] = boxed.rgb[100].map(|v| v * 0.001);
    let p_of = |img: &RadianceImage| {
        let s = ImageStats::from_image(img).unwrap();
        by_name("schlick94", &Params::default())
            .unwrap()
            .prepare(&s, &Display::default())
            .unwrap()
            .derived("p")
            .unwrap()
    };
    let (p0, p1) = (p_of(&base), p_of(&boxed));
    assert!(p1 > 3.0 * p0, "p {p0} → {p1}");
    let (n0, n1) = (
        mean_n(&map("schlick94", &Params::default(), &base, &[]).unwrap()),
        mean_n(&map("schlick94", &Params::default(), &boxed, &[]).unwrap()),
    );
    assert!(n1 > n0 + 0.05, "schlick mean {n0} → {n1}");
    let (m0, m1) = (
        mean_n(&map("mean-value", &Params::default(), &base, &[]).unwrap()),
        mean_n(&map("mean-value", &Params::default(), &boxed, &[]).unwrap()),
    );
    assert!((m0 - m1).abs() < 0.01, "mean value {m0} → {m1}");
}

#[test]
fn visible_lamp_with_emitter_mask() {
    let mut img = room(300.0, pattern);
    let mut mask = vec![0.0f32; 256];
    for i in [0, 1] {
        img.rgb[i] = [20_000.0; 3];
        mask[i] = 1.0;
    }
    img.emitter_fraction = Some(mask);
    let lin = mean_n(&map("linear-max", &Params::default(), &img, &[]).unwrap());
    let ne = mean_n(&map("linear-max-nonemitting", &Params::default(), &img, &[]).unwrap());
    assert!(lin < 0.02, "linear max {lin}");
    assert!(ne > 0.4, "non-emitting max {ne}");
}

#[test]
fn back_lit_window() {
    // Left quarter is a window ×5000 brighter than the room.
    let mut img = room(300.0, pattern);
    for (i, p) in img.rgb.iter_mut().enumerate() {
        if i % 16 < 4 {
            *p = p.map(|v| v * 5000.0);
        }
    }
    let part = |out: &[[f32; 3]], window: bool| {
        let v: Vec<[f32; 3]> = out
            .iter()
            .enumerate()
            .filter(|(i, _)| (i % 16 < 4) == window)
            .map(|(_, c)| *c)
            .collect();
        mean_n(&v)
    };
    let mv = map("mean-value", &Params::default(), &img, &[]).unwrap();
    let mil = map("min-info-loss", &Params::default(), &img, &[]).unwrap();
    let sch = map("schlick94", &Params::default(), &img, &[]).unwrap();
    assert!(
        part(&mv, false) < 0.05 && part(&mv, true) > 0.8,
        "mean value interior {}",
        part(&mv, false)
    );
    assert!(
        part(&mil, false) > 0.3,
        "min info loss interior {}",
        part(&mil, false)
    );
    assert!(
        part(&sch, false) < 0.1 && part(&sch, true) > 0.4,
        "schlick {} / {}",
        part(&sch, false),
        part(&sch, true)
    );
    // Min info loss in pixel unit does the same here.
    let s = ImageStats::from_image(&img).unwrap();
    let p = MinInfoLoss {
        unit: Unit::Pixel,
        ..Default::default()
    }
    .prepare_for_test(&s);
    assert!(p > 0.3);
}

trait PrepareForTest {
    fn prepare_for_test(&self, s: &ImageStats) -> f64;
}
impl PrepareForTest for MinInfoLoss {
    fn prepare_for_test(&self, s: &ImageStats) -> f64 {
        use tonemeter::tonemap::ToneMapper;
        let p = self.prepare(s, &Display::default()).unwrap();
        // Interior luminance ~ 300·0.5/π ≈ 48 cd/m² must lie inside [A, B].
        let (a, b) = (p.derived("A").unwrap(), p.derived("B").unwrap());
        if a < 48.0 && 48.0 < b {
            1.0
        } else {
            0.0
        }
    }
}
