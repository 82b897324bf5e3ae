//! Statistical image comparison on synthetic Monte-Carlo-like renders.
//!
//! A "render" of a known luminance pattern L(x, y) is, per pixel, the mean of n samples
//! L·(1 + σ·g) with g standard normal (Box–Muller on Pcg32 output), and its variance is the
//! estimated variance of that mean, s²/n. σ = 1 (per-sample relative standard deviation of
//! 1, typical of a diffuse path tracer at one sample).
//!
//! Budget: 64×64 pixels; test images at 64 spp, references at 1024 spp (references are
//! rendered once with a larger budget, as Mitsuba's are). A renderer render of 64×64×64
//! paths takes well under a second, which fits CI. The per-pixel relative standard error
//! is then sqrt(1/64 + 1/1024) ≈ 0.129, so a pixel must be off by about 4.7 × 13 % ≈ 60 %
//! to fail the Šidák-corrected per-pixel test, while the image-level mean test has a
//! standard error of ≈ 0.129/64 ≈ 0.2 % of the mean: a uniform 2 % shift is z ≈ 9.

use rand::Rng;
use rand_pcg::Pcg32;
use tonemeter::compare::{compare, write_diff_png, CompareOptions, CompareReport};
use tonemeter::image::{RadianceImage, Units};

const W: usize = 64;
const H: usize = 64;
const SPP_TEST: usize = 64;
const SPP_REF: usize = 1024;
const SIGMA: f64 = 1.0;

/// Ground truth, cd/m²: values from 2 to 10 in a non-smooth pattern.
fn truth(x: usize, y: usize) -> f64 {
    2.0 + 8.0 * ((x * 7 + y * 13) % 17) as f64 / 16.0
}

fn unit(rng: &mut Pcg32) -> f64 {
    // (0, 1], 24 bits, our own conversion (stable across rand versions).
    ((rng.next_u32() >> 8) + 1) as f64 * (1.0 / (1u64 << 24) as f64)
}

fn gaussian(rng: &mut Pcg32) -> f64 {
    let (u1, u2) = (unit(rng), unit(rng));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Render the truth times `scale(x, y)` with `spp` samples per pixel.
fn render(seed: u64, spp: usize, scale: impl Fn(usize, usize) -> f64) -> RadianceImage {
    let mut rng = Pcg32::new(seed, 0xDA3E_39CB_94B9_5BDB);
    let mut img = RadianceImage::new(W, H);
    img.meta.units = Units::AbsoluteCdM2;
    let mut var = Vec::with_capacity(W * H);
    for y in 0..H {
        for x in 0..W {
            let l = truth(x, y) * scale(x, y);
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for _ in 0..spp {
                let v = l * (1.0 + SIGMA * gaussian(&mut rng));
                s += v;
                s2 += v * v;
            }
            let mean = s / spp as f64;
            let sample_var = (s2 - s * mean) / (spp - 1) as f64;
            // Grey pixels: luminance = value (the Rec.709 weights sum to 1).
            img.rgb[y * W + x] = [mean as f32; 3];
            var.push((sample_var / spp as f64) as f32);
        }
    }
    img.variance = Some(var);
    img
}

fn scaled(img: &RadianceImage, k: f32) -> RadianceImage {
    let mut out = img.clone();
    out.rgb
        .iter_mut()
        .for_each(|p| p.iter_mut().for_each(|v| *v *= k));
    if let Some(v) = out.variance.as_mut() {
        v.iter_mut().for_each(|v| *v *= k * k);
    }
    out
}

fn run(test: &RadianceImage, reference: &RadianceImage) -> CompareReport {
    compare(test, reference, None, &CompareOptions::default()).unwrap()
}

#[test]
fn independent_renders_agree() {
    let reference = render(2, SPP_REF, |_, _| 1.0);
    let test = render(1, SPP_TEST, |_, _| 1.0);
    let r = run(&test, &reference);
    assert!(r.passed, "{r:#?}");
    assert!(r.fail_fraction <= 0.0025 && r.image_z.abs() < r.image_z_threshold);
    assert!(
        (r.mean_luminance_ratio - 1.0).abs() < 0.01,
        "{}",
        r.mean_luminance_ratio
    );
    // Mitsuba-like sanity: the per-pixel level is Šidák-corrected for 4096 pixels.
    assert!(
        (r.pixel_alpha - 2.4537e-6).abs() < 1e-9,
        "{}",
        r.pixel_alpha
    );
    assert!(r.pixel_z_threshold > 4.6 && r.pixel_z_threshold < 4.8);
    // An image compared with itself has zero error.
    let same = run(&test, &test);
    assert!(same.passed && same.mean_abs_error == 0.0 && same.relative_mse == 0.0);
}

#[test]
fn uniformly_brighter_by_two_percent_fails() {
    let reference = render(2, SPP_REF, |_, _| 1.0);
    let test = render(1, SPP_TEST, |_, _| 1.02);
    let r = run(&test, &reference);
    assert!(!r.passed, "{r:#?}");
    assert!(
        !r.image_test_passed && r.image_z > r.image_z_threshold,
        "z = {}",
        r.image_z
    );
    assert!(
        (r.mean_luminance_ratio - 1.02).abs() < 0.006,
        "{}",
        r.mean_luminance_ratio
    );
}

#[test]
fn patch_twenty_percent_brighter_fails() {
    let reference = render(2, SPP_REF, |_, _| 1.0);
    let patch = |x: usize, y: usize| {
        if (24..40).contains(&x) && (8..24).contains(&y) {
            1.2
        } else {
            1.0
        }
    };
    let test = render(1, SPP_TEST, patch);
    let r = run(&test, &reference);
    // A 20 % change is only 1.5 standard errors per pixel: the Šidák per-pixel test cannot
    // see it; the 256 pixels together move the image mean by 1.25 %, which the mean test does.
    assert!(!r.passed, "{r:#?}");
    assert!(!r.image_test_passed, "image z = {}", r.image_z);
    println!(
        "16×16 patch +20 %: pixel test failed fraction {}, image z {:.2}",
        r.fail_fraction, r.image_z
    );
}

#[test]
fn small_hot_patch_fails_the_per_pixel_test() {
    let reference = render(2, SPP_REF, |_, _| 1.0);
    // 4×4 = 16 pixels (0.39 % > 0.25 %) with a bias of +20 cd/m² (a light leak): the
    // variance is unchanged, so each is at least 15 standard errors off. (A multiplicative
    // change can never exceed (k−1)/sqrt(k²/64 + 1/1024) < 8 standard errors at 64 spp.)
    let mut test = render(1, SPP_TEST, |_, _| 1.0);
    for y in 50..54 {
        for x in 50..54 {
            test.rgb[y * W + x].iter_mut().for_each(|v| *v += 20.0);
        }
    }
    let r = run(&test, &reference);
    assert!(!r.pixel_test_passed && !r.passed, "{r:#?}");
    assert!(r.failed_pixels >= 16);
    assert!(r.pixel_failed[51 * W + 51] && r.pixel_z[51 * W + 51] > 0.0);

    // The diff PNG shows it: the hot pixel highlighted, an agreeing one near white/red/blue.
    let dir = std::env::temp_dir().join(format!("tonemeter-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("diff.png");
    write_diff_png(&p, &r).unwrap();
    let png = image::open(&p).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (W as u32, H as u32));
    assert_eq!(png.get_pixel(51, 51).0, [255, 230, 0]);
    let ok = png.get_pixel(5, 5).0;
    assert!(ok[0] == 255 || ok[2] == 255, "{ok:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn separate_reference_variance_image_is_used() {
    let reference = render(2, SPP_REF, |_, _| 1.0);
    let test = render(1, SPP_TEST, |_, _| 1.0);
    // A Mitsuba-style variance EXR: variance as the pixel value, no variance channel.
    let mut var_img = RadianceImage::new(W, H);
    for (p, &v) in var_img
        .rgb
        .iter_mut()
        .zip(reference.variance.as_ref().unwrap())
    {
        *p = [v; 3];
    }
    let mut bare_ref = reference.clone();
    bare_ref.variance = None;
    let with = compare(&test, &bare_ref, Some(&var_img), &CompareOptions::default()).unwrap();
    let direct = run(&test, &reference);
    assert!(with.passed);
    assert!((with.image_z - direct.image_z).abs() < 1e-3 * direct.image_z.abs().max(1.0));
    // A huge claimed reference variance makes even a 2 % shift pass: the variance is used.
    let loose = scaled(&var_img, 1000.0);
    let brighter = render(1, SPP_TEST, |_, _| 1.02);
    assert!(
        !compare(
            &brighter,
            &bare_ref,
            Some(&var_img),
            &CompareOptions::default()
        )
        .unwrap()
        .passed
    );
    assert!(
        compare(
            &brighter,
            &bare_ref,
            Some(&loose),
            &CompareOptions::default()
        )
        .unwrap()
        .passed
    );
}

#[test]
fn mismatches_are_errors() {
    let reference = render(2, 16, |_, _| 1.0);
    let test = render(1, 16, |_, _| 1.0);
    let opts = CompareOptions::default();

    let mut small = RadianceImage::new(32, 64);
    small.meta.units = Units::AbsoluteCdM2;
    small.variance = Some(vec![1.0; 32 * 64]);
    let e = compare(&small, &reference, None, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("resolution differs") && e.contains("32×64"),
        "{e}"
    );

    let mut no_var = test.clone();
    no_var.variance = None;
    let e = compare(&no_var, &reference, None, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("test image has no variance"), "{e}");

    let mut ref_no_var = reference.clone();
    ref_no_var.variance = None;
    let e = compare(&test, &ref_no_var, None, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("reference has no variance"), "{e}");

    let e = compare(&test, &ref_no_var, Some(&small), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("reference variance image is 32×64"), "{e}");

    let mut relative = test.clone();
    relative.meta.units = Units::Relative;
    let e = compare(&relative, &reference, None, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("units differ"), "{e}");

    let bad = CompareOptions { alpha: 0.0, ..opts };
    assert!(compare(&test, &reference, None, &bad).is_err());
}

#[test]
fn zero_variance_pixels_compare_exactly() {
    let mut a = RadianceImage::new(4, 4);
    a.meta.units = Units::AbsoluteCdM2;
    a.rgb.iter_mut().for_each(|p| *p = [3.0; 3]);
    a.variance = Some(vec![0.0; 16]);
    let mut b = a.clone();
    assert!(run(&a, &b).passed);
    b.rgb[5] = [3.0 * (1.0 + 1e-7); 3]; // within the relative 1e-6
    assert_eq!(run(&a, &b).failed_pixels, 0);
    b.rgb[5] = [3.001; 3];
    let r = run(&a, &b);
    assert_eq!(r.failed_pixels, 1);
    assert!(r.pixel_z[5].is_infinite() && r.pixel_z[5] < 0.0);
    // NaN pixels fail and are counted.
    b.rgb[6] = [f32::NAN; 3];
    let r = run(&b, &a);
    assert_eq!((r.failed_pixels, r.invalid_pixels), (2, 1));
}

/// Measures (prints, does not assert) how often a uniform brightness change is detected
/// at this budget, over independent seed pairs, and the false-alarm rate at 0 %.
#[test]
fn measure_detection_threshold() {
    let seeds = 40u64;
    let deltas = [0.0, 0.0025, 0.005, 0.0075, 0.01, 0.0125, 0.015, 0.02];
    let mut detected = vec![0usize; deltas.len()];
    let mut pixel_fail_max = 0.0f64;
    for s in 0..seeds {
        let reference = render(1000 + 2 * s, SPP_REF, |_, _| 1.0);
        let base = render(1001 + 2 * s, SPP_TEST, |_, _| 1.0);
        for (k, &d) in deltas.iter().enumerate() {
            let r = run(&scaled(&base, 1.0 + d as f32), &reference);
            detected[k] += !r.passed as usize;
            if d == 0.0 {
                pixel_fail_max = pixel_fail_max.max(r.fail_fraction);
            }
        }
    }
    println!("detection rate over {seeds} seed pairs ({W}×{H}, {SPP_TEST} spp test, {SPP_REF} spp ref, σ = {SIGMA}):");
    for (d, n) in deltas.iter().zip(&detected) {
        println!(
            "  uniform {:+.2} %: {:>5.1} % detected",
            d * 100.0,
            100.0 * *n as f64 / seeds as f64
        );
    }
    println!("  largest per-pixel fail fraction at 0 %: {pixel_fail_max}");
}

/// `tonemeter compare` end to end: exit codes 0 / 1 / 2, the printed units, the outputs.
#[test]
fn cli_exit_codes_and_outputs() {
    use tonemeter::image::exr;
    let dir = std::env::temp_dir().join(format!("tonemeter-compare-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n);
    exr::write(&p("ref.exr"), &render(2, SPP_REF, |_, _| 1.0)).unwrap();
    exr::write(&p("same.exr"), &render(1, SPP_TEST, |_, _| 1.0)).unwrap();
    exr::write(&p("bright.exr"), &render(1, SPP_TEST, |_, _| 1.02)).unwrap();
    let mut small = RadianceImage::new(8, 8);
    small.meta.units = Units::AbsoluteCdM2;
    small.variance = Some(vec![1.0; 64]);
    exr::write(&p("small.exr"), &small).unwrap();
    std::fs::write(p("junk.exr"), b"not an exr").unwrap();

    let tm = |args: &[&std::path::Path]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tonemeter"))
            .arg("compare")
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, out, err) = tm(&[
        &p("same.exr"),
        &p("ref.exr"),
        "--json".as_ref(),
        &p("r.json"),
        "--diff".as_ref(),
        &p("d.png"),
    ]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        out.contains("(ratio)") && out.contains("cd/m²") && out.contains("(fraction)"),
        "{out}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p("r.json")).unwrap()).unwrap();
    assert_eq!(json["passed"], true);
    assert!(json["mean_luminance_ratio"].as_f64().is_some() && json.get("pixel_z").is_none());
    assert_eq!(
        image::open(p("d.png")).unwrap().to_rgb8().dimensions(),
        (W as u32, H as u32)
    );

    let (code, out, _) = tm(&[&p("bright.exr"), &p("ref.exr")]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("DIFFER"), "{out}");

    for bad in ["small.exr", "junk.exr", "missing.exr"] {
        let (code, _, err) = tm(&[&p(bad), &p("ref.exr")]);
        assert_eq!(code, Some(2), "{bad}: {err}");
        assert!(err.starts_with("tonemeter: error: "), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
