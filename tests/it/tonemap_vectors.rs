//! The operators' test vectors (docs/operators.md, "Test vectors"): the 1×8 grey image,
//! intermediates, colour and unit cases. They were computed from the operators' formulas and
//! published sources independently of this code; `scripts/operator_vectors.py` recomputes
//! them from docs/operators.md's formulas in plain Python.

use tonemeter::image::{RadianceImage, Units};
use tonemeter::tonemap::ops::{ferwerda96 as fw, *};
use tonemeter::tonemap::{
    by_name, ColourMode, Display, Encoding, ImageStats, Params, Prepared, StatsOptions, ToneMapper,
};

const L: [f32; 8] = [0.0, 0.01, 0.1, 1.0, 10.0, 50.0, 100.0, 1000.0];

fn grey(scale: f32) -> RadianceImage {
    let mut img = RadianceImage::new(8, 1);
    for (p, &l) in img.rgb.iter_mut().zip(&L) {
        *p = [l * scale; 3];
    }
    img.meta.units = Units::AbsoluteCdM2;
    img
}

fn image(px: &[[f32; 3]]) -> RadianceImage {
    let mut img = RadianceImage::new(px.len(), 1);
    img.rgb = px.to_vec();
    img.meta.units = Units::AbsoluteCdM2;
    img
}

fn run(
    op: &dyn ToneMapper,
    img: &RadianceImage,
    stats: &ImageStats,
    d: &Display,
) -> (Prepared, Vec<[f32; 3]>) {
    let p = op.prepare(stats, d).unwrap();
    let m = p.apply(img).unwrap();
    (p, m.display_linear)
}

#[track_caller]
fn check_row(out: &[[f32; 3]], want: &[f64], tol: f64) {
    for (i, (o, &w)) in out.iter().zip(want).enumerate() {
        for &oc in o {
            assert!(
                (oc as f64 - w).abs() <= tol,
                "pixel {i} (L = {}): got {}, want {w}",
                L[i],
                oc
            );
        }
    }
}

#[track_caller]
fn close(got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "got {got}, want {want}"
    );
}

fn d() -> Display {
    Display::default()
}

fn stats(img: &RadianceImage) -> ImageStats {
    ImageStats::from_image(img).unwrap()
}

const T: f64 = 6e-6; // 5 decimals, plus f32 output rounding

#[test]
fn statistics() {
    let s = stats(&grey(1.0));
    close(s.mean_luminance, 145.139, 1e-5);
    close(s.log_average, 4.69117, 1e-5);
    close(s.max_luminance, 1000.0, 1e-7);
    close(s.min_nonzero_luminance, 0.01, 1e-6);
}

#[test]
fn linear_max_rows() {
    let img = grey(1.0);
    let (_, o) = run(
        &*by_name("linear-max", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    check_row(&o, &[0.0, 0.00001, 0.0001, 0.001, 0.01, 0.05, 0.1, 1.0], T);
    let mut img = grey(1.0);
    img.emitter_fraction = Some(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let (_, o) = run(
        &*by_name("linear-max-nonemitting", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    check_row(&o, &[0.0, 0.0001, 0.001, 0.01, 0.1, 0.5, 1.0, 1.0], T);
}

#[test]
fn mean_value_rows() {
    let img = grey(1.0);
    let (_, o) = run(
        &*by_name("mean-value", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    check_row(
        &o,
        &[
            0.0, 0.00003, 0.00034, 0.00344, 0.03445, 0.17225, 0.34450, 1.0,
        ],
        T,
    );
    let s = ImageStats::from_image_with(
        &img,
        &StatsOptions {
            hot_cd_m2: 500.0,
            diffusors_lux: None,
        },
    )
    .unwrap();
    let (_, o) = run(
        &*by_name(
            "mean-value",
            &Params {
                hot: true,
                ..Default::default()
            },
        )
        .unwrap(),
        &img,
        &s,
        &d(),
    );
    check_row(
        &o,
        &[0.0, 0.00019, 0.00186, 0.01862, 0.18621, 0.93104, 1.0, 1.0],
        T,
    );
}

#[test]
fn interactive_rows() {
    let img = grey(1.0);
    let s = stats(&img);
    let (p, o) = run(
        &*by_name("interactive", &Params::default()).unwrap(),
        &img,
        &s,
        &d(),
    );
    close(p.derived("s").unwrap(), 5.69173, 1e-5);
    close(p.derived("e").unwrap(), 284.587, 1e-5);
    check_row(
        &o,
        &[0.02, 0.02, 0.02, 0.02, 0.03514, 0.17569, 0.35139, 1.0],
        T,
    );
    let survey = Params {
        aperture: Some(1.0),
        contrast: Some(1000.0),
        exponent: Some(0.4),
        ..Default::default()
    };
    let (_, o) = run(&*by_name("interactive", &survey).unwrap(), &img, &s, &d());
    check_row(
        &o,
        &[
            0.06310, 0.06310, 0.06310, 0.07846, 0.19708, 0.37517, 0.49504, 1.0,
        ],
        T,
    );
    let thesis = Params {
        thesis_affine: true,
        ..survey
    };
    let (_, o) = run(&*by_name("interactive", &thesis).unwrap(), &img, &s, &d());
    check_row(
        &o,
        &[0.02, 0.02, 0.02, 0.03607, 0.16014, 0.34643, 0.47181, 1.0],
        T,
    );
}

#[test]
fn min_info_loss_row() {
    let img = grey(1.0);
    let (p, o) = run(
        &*by_name("min-info-loss", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    close(p.derived("A").unwrap(), 2.00803, 1e-5);
    close(p.derived("B").unwrap(), 100.402, 1e-5);
    check_row(
        &o,
        &[0.02, 0.02, 0.02, 0.02, 0.09960, 0.49800, 0.99600, 1.0],
        T,
    );
}

#[test]
// The row as docs/operators.md prints it: 0.78540 is π/4 by the formula (m·L = π/200 · 50).
#[allow(clippy::approx_constant)]
fn incident_row() {
    let img = grey(1.0);
    let s = stats(&img).with_diffusors(&[50.0, 100.0, 200.0, 400.0, 1000.0]);
    let (p, o) = run(
        &*by_name("incident", &Params::default()).unwrap(),
        &img,
        &s,
        &d(),
    );
    close(p.derived("m").unwrap(), std::f64::consts::PI / 200.0, 1e-12);
    check_row(
        &o,
        &[0.0, 0.00016, 0.00157, 0.01571, 0.15708, 0.78540, 1.0, 1.0],
        T,
    );
}

#[test]
fn ward_row() {
    let img = grey(1.0);
    let (p, o) = run(
        &*by_name("ward94", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    close(p.derived("sf").unwrap(), 0.0532111, 1e-5);
    check_row(
        &o,
        &[0.0, 0.00053, 0.00532, 0.05321, 0.53211, 1.0, 1.0, 1.0],
        T,
    );
}

#[test]
fn schlick_row() {
    let img = grey(1.0);
    let (p, o) = run(
        &*by_name("schlick94", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    close(p.derived("p").unwrap(), 392.153, 1e-5);
    check_row(
        &o,
        &[
            0.0, 0.00391, 0.03774, 0.28189, 0.79843, 0.95379, 0.97756, 1.0,
        ],
        T,
    );
}

#[test]
fn exponential_row() {
    let img = grey(1.0);
    let (_, o) = run(
        &*by_name("exponential", &Params::default()).unwrap(),
        &img,
        &stats(&img),
        &d(),
    );
    check_row(
        &o,
        &[
            0.0, 0.00007, 0.00069, 0.00687, 0.06658, 0.29142, 0.49792, 0.99898,
        ],
        T,
    );
}

#[test]
fn tumblin_rushmeier93_rows() {
    let img = grey(1.0);
    let s = stats(&img);
    let (p, o) = run(
        &*by_name("tumblin-rushmeier93", &Params::default()).unwrap(),
        &img,
        &s,
        &d(),
    );
    close(p.derived("Lwa").unwrap(), 32.455, 1e-4);
    close(p.derived("Lda").unwrap(), 10.0, 1e-12);
    close(p.derived("alpha_w").unwrap(), 2.12337, 2e-6);
    close(p.derived("beta_w").unwrap(), 5.58048, 2e-6);
    close(p.derived("alpha_d").unwrap(), 1.91886, 2e-6);
    close(p.derived("beta_d").unwrap(), 5.98246, 2e-6);
    check_row(&o, &[0.0, 0.0, 0.0, 0.0, 0.02340, 0.18825, 0.41691, 1.0], T);
    // tumblin.cal: DL = 0.027 lamberts = 85.94 cd/m² = Ldmax = Lda, Lwa = 32.455 given.
    let ldmax = 0.027 / tumblin_rushmeier93::LAMBERTS_PER_CD_M2;
    let disp = Display {
        max_luminance_cd_m2: ldmax,
        ..d()
    };
    let lwa = 10f64.powf(0.84) * s.log_average;
    let op = by_name(
        "tumblin-rushmeier93",
        &Params {
            tumblin_cal: true,
            adaptation_cd_m2: Some(lwa),
            ..Default::default()
        },
    )
    .unwrap();
    let (p, o) = run(&*op, &img, &s, &disp);
    close(p.derived("Lda").unwrap(), 85.94, 1e-4);
    check_row(
        &o,
        &[0.0, 0.00049, 0.00409, 0.03453, 0.29138, 1.0, 1.0, 1.0],
        T,
    );
}

#[test]
fn tumblin_rushmeier99_rows() {
    let img = grey(1.0);
    let s = stats(&img);
    let (p, o) = run(
        &*by_name("tumblin-rushmeier99", &Params::default()).unwrap(),
        &img,
        &s,
        &d(),
    );
    close(p.derived("Lwa").unwrap(), 4.69117, 1e-5);
    check_row(
        &o,
        &[0.0, 0.00064, 0.00502, 0.03935, 0.30821, 1.0, 1.0, 1.0],
        T,
    );
    let (_, o) = run(
        &*by_name(
            "tumblin-rushmeier99",
            &Params {
                ln: true,
                ..Default::default()
            },
        )
        .unwrap(),
        &img,
        &s,
        &d(),
    );
    check_row(
        &o,
        &[0.0, 0.00041, 0.00318, 0.02491, 0.19515, 0.82266, 1.0, 1.0],
        T,
    );
}

#[test]
fn ferwerda_rows() {
    let op = by_name("ferwerda96", &Params::default()).unwrap();
    let img = grey(1.0);
    let (p, o) = run(&*op, &img, &stats(&img), &d());
    close(p.derived("Lwa").unwrap(), 500.0, 1e-7);
    assert_eq!(p.derived("k").unwrap(), 0.0);
    close(p.derived("mp").unwrap(), 0.111096, 1e-5);
    check_row(
        &o,
        &[
            0.0, 0.00001, 0.00011, 0.00111, 0.01111, 0.05555, 0.11110, 1.0,
        ],
        T,
    );

    let img = grey(1e-2);
    let (p, o) = run(&*op, &img, &stats(&img), &d());
    close(p.derived("Lwa").unwrap(), 5.0, 1e-6);
    close(p.derived("Lwa_scotopic").unwrap(), 12.865, 1e-4);
    close(p.derived("k").unwrap(), 0.01692, 2e-4);
    close(p.derived("mp").unwrap(), 4.13671, 1e-5);
    close(p.derived("ms").unwrap(), 0.596038, 1e-5);
    check_row(
        &o,
        &[
            0.0, 0.0, 0.00004, 0.00042, 0.00416, 0.02081, 0.04163, 0.41627,
        ],
        T,
    );

    let img = grey(1e-4);
    let (p, o) = run(&*op, &img, &stats(&img), &d());
    close(p.derived("Lwa").unwrap(), 0.05, 1e-6);
    close(p.derived("Lwa_scotopic").unwrap(), 0.12865, 1e-4);
    close(p.derived("k").unwrap(), 0.68359, 1e-5);
    close(p.derived("mp").unwrap(), 14.493, 1e-4);
    close(p.derived("ms").unwrap(), 59.6038, 1e-5);
    check_row(
        &o,
        &[
            0.0, 0.0, 0.00001, 0.00012, 0.00119, 0.00597, 0.01193, 0.11933,
        ],
        T,
    );

    let op_ts = by_name(
        "ferwerda96",
        &Params {
            ms_ts: true,
            ..Default::default()
        },
    )
    .unwrap();
    let (_, o) = run(&*op_ts, &img, &stats(&img), &d());
    check_row(
        &o,
        &[
            0.0, 0.00001, 0.00007, 0.00070, 0.00698, 0.03490, 0.06981, 0.69808,
        ],
        T,
    );
}

#[test]
fn min_info_loss_colour_units() {
    let mut px = vec![[1.0f32, 1.0, 4.0]; 4];
    px.extend(vec![[30.0f32, 30.0, 30.0]; 3]);
    px.extend(vec![[30.0f32, 30.0, 1.0]; 2]);
    let img = image(&px);
    let s = stats(&img);
    let comp = min_info_loss::MinInfoLoss {
        contrast: Some(10.0),
        ..Default::default()
    };
    let (p, o) = run(&comp, &img, &s, &d());
    close(p.derived("A").unwrap(), 3.01444, 1e-5);
    close(p.derived("B").unwrap(), 30.1444, 1e-5);
    assert_eq!(p.derived("lost_entries").unwrap(), 10.0);
    for oc in o[4] {
        assert!((oc - 0.99521).abs() < 1e-5);
    }
    assert!(
        (o[0][0] - 0.1).abs() < 1e-5
            && (o[0][1] - 0.1).abs() < 1e-5
            && (o[0][2] - 0.13269).abs() < 1e-5,
        "{:?}",
        o[0]
    );
    let pix = min_info_loss::MinInfoLoss {
        contrast: Some(10.0),
        unit: min_info_loss::Unit::Pixel,
        ..Default::default()
    };
    let (p, o) = run(&pix, &img, &s, &d());
    close(p.derived("A").unwrap(), 0.402453, 1e-5);
    close(p.derived("B").unwrap(), 4.02453, 1e-5);
    assert_eq!(p.derived("lost_entries").unwrap(), 5.0);
    assert!(
        (o[0][0] - 0.24848).abs() < 1e-5
            && (o[0][1] - 0.24848).abs() < 1e-5
            && (o[0][2] - 0.99391).abs() < 1e-5,
        "{:?}",
        o[0]
    );
    assert_eq!(o[4], [1.0; 3]);
}

#[test]
fn schlick_colour_modes() {
    let img = image(&[[10.0, 5.0, 1.0], [100.0, 100.0, 100.0]]);
    let s = stats(&img);
    let ratio = schlick94::Schlick94 {
        p: Some(50.0),
        ..Default::default()
    };
    let (_, o) = run(&ratio, &img, &s, &d());
    for (g, w) in o[0].iter().zip([1.0, 0.65283, 0.13057]) {
        assert!((*g as f64 - w).abs() < T, "{:?}", o[0]);
    }
    let chan = schlick94::Schlick94 {
        p: Some(50.0),
        colour_mode: ColourMode::Channel,
        ..Default::default()
    };
    let (_, o) = run(&chan, &img, &s, &d());
    for (g, w) in o[0].iter().zip([0.84746, 0.72464, 0.33557]) {
        assert!((*g as f64 - w).abs() < T, "{:?}", o[0]);
    }
}

#[test]
fn ferwerda_colour() {
    let img = image(&[[10e-3, 5e-3, 1e-3], [100e-3, 100e-3, 100e-3]]);
    let (p, o) = run(&fw::Ferwerda96::default(), &img, &stats(&img), &d());
    close(p.derived("k").unwrap(), 0.68359, 1e-5);
    for (g, w) in o[0].iter().zip([0.00449, 0.00376, 0.00318]) {
        assert!((*g as f64 - w).abs() < T, "{:?}", o[0]);
    }
    for g in o[1] {
        assert!((g as f64 - 0.11933).abs() < T, "{:?}", o[1]);
    }
}

#[test]
fn tvi_and_acuity() {
    let want = [
        (-3.0, -0.7200, -2.7352),
        (-1.0, -0.6352, -1.3950),
        (0.0, -0.4075, -0.3950),
        (1.0, 0.0302, 0.6050),
        (2.0, 0.7450, 1.6050),
    ];
    for (x, p, s) in want {
        assert!((fw::log_tvi_cones(x) - p).abs() < 5e-5, "tp({x})");
        assert!((fw::log_tvi_rods(x) - s).abs() < 5e-5, "ts({x})");
    }
    close(fw::tp(50.0), 3.08795, 1e-5);
    for (la, f) in [
        (1e-3, 3.007),
        (0.1, 11.751),
        (10.0, 43.861),
        (1000.0, 49.084),
    ] {
        assert!(
            (fw::acuity_cycles_per_degree(la) - f).abs() < 5e-4,
            "acuity({la})"
        );
    }
}

#[test]
fn srgb_codes() {
    let s = Display::default();
    assert_eq!(
        [s.encode_8bit(0.02), s.encode_8bit(0.5), s.encode_8bit(1.0)],
        [39, 188, 255]
    );
    let g = Display {
        encoding: Encoding::Gamma(2.2),
        ..s
    };
    assert_eq!(
        [g.encode_8bit(0.02), g.encode_8bit(0.5), g.encode_8bit(1.0)],
        [43, 186, 255]
    );
}
