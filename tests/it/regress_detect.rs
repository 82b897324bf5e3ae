//! What the regression check detects at the budget CI uses: the `room` case of
//! scenes/regress.toml (built-in scene, `spp` of the case) against its committed reference.
//! Also: a render is bit-identical for 1 and 2 threads, through EXR write/read.

use std::path::{Path, PathBuf};

use tonemeter::image::{exr, RadianceImage};
use tonemeter::regress::{self, Case, Config, RegressOptions, Rendered, Role};
use tonemeter::scene::SceneDesc;

fn config() -> Config {
    Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/regress.toml")).unwrap()
}

fn room_case(cfg: &Config) -> Case {
    cfg.cases
        .iter()
        .find(|c| c.name == "room")
        .expect("scenes/regress.toml has a 'room' case")
        .clone()
}

/// The committed reference, the case and its scene.
fn setup() -> (Case, SceneDesc, Rendered) {
    let cfg = config();
    let case = room_case(&cfg);
    let desc = cfg.scene(&case).unwrap();
    let reference = Rendered::read(&cfg.refs_dir(), &case.name).unwrap();
    (case, desc, reference)
}

fn render_with_seed(desc: &SceneDesc, case: &Case, seed: u64) -> Rendered {
    let mut c = case.clone();
    c.seed = seed;
    regress::render_case(desc, &c, Role::Test, 2).unwrap().0
}

fn check(test: &Rendered, reference: &Rendered) -> regress::Comparison {
    regress::compare_rendered(test, reference, &RegressOptions::default()).unwrap()
}

fn describe(what: &str, c: &regress::Comparison) {
    println!(
        "{what}: passed = {}, mean Y ratio {:.5} (ratio), image z = {:.2} (σ), failing pixels {:.3} % (limit {:.2} %), worst diffusor |z| = {:.2} (σ, limit {:.2})",
        c.passed,
        c.image.mean_luminance_ratio,
        c.image.image_z,
        100.0 * c.image.fail_fraction,
        100.0 * c.image.max_fail_fraction,
        c.diffusors.worst_abs_z.unwrap_or(0.0),
        c.diffusors.z_threshold
    );
}

/// Multiply the pixels in `[x0, x0 + w) × [y0, y0 + h)` by `f` (variance by f²).
fn scale_region(img: &mut RadianceImage, (x0, y0, w, h): (usize, usize, usize, usize), f: f32) {
    let var = img.variance.as_mut().unwrap();
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let i = y * img.width + x;
            img.rgb[i] = img.rgb[i].map(|c| c * f);
            var[i] *= f * f;
        }
    }
}

fn scaled(r: &Rendered, region: (usize, usize, usize, usize), f: f32) -> Rendered {
    let mut out = r.clone();
    scale_region(&mut out.image, region, f);
    out
}

#[test]
fn renders_with_other_seeds_pass() {
    let (case, desc, reference) = setup();
    let a = render_with_seed(&desc, &case, case.seed + 100);
    let b = render_with_seed(&desc, &case, case.seed + 200);
    for (what, t, r) in [
        ("seed +100 vs reference", &a, &reference),
        ("seed +200 vs reference", &b, &reference),
        ("seed +100 vs seed +200", &a, &b),
    ] {
        let c = check(t, r);
        describe(what, &c);
        assert!(c.passed, "{what} must pass");
    }
}

#[test]
fn light_two_percent_brighter_fails() {
    let (case, mut desc, reference) = setup();
    let light = desc
        .materials
        .iter_mut()
        .find(|m| m.name == "light")
        .unwrap();
    light.emission_cd_m2 = light.emission_cd_m2.map(|e| e * 1.02);
    let c = check(&render_with_seed(&desc, &case, case.seed), &reference);
    describe("light +2 %", &c);
    assert!(
        !c.image.passed,
        "a 2 % brighter light must fail the image test"
    );
    assert!(!c.passed);
}

#[test]
fn object_colour_change_fails() {
    let (case, mut desc, reference) = setup();
    let grey = desc
        .materials
        .iter_mut()
        .find(|m| m.name == "grey")
        .unwrap();
    grey.base_color = [0.7, 0.12, 0.1]; // the tall box turns red
    let c = check(&render_with_seed(&desc, &case, case.seed), &reference);
    describe("tall box grey -> red", &c);
    assert!(!c.image.passed && !c.passed);

    // A colour change that keeps the object's luminance passes the luminance tests; the
    // colour test (R, G, B) fails it.
    let (case, mut desc, reference) = setup();
    let blue = desc
        .materials
        .iter_mut()
        .find(|m| m.name == "blue")
        .unwrap();
    let y = tonemeter::color::luminance(blue.base_color);
    let red = [0.7f32, 0.12, 0.1];
    let k = y / tonemeter::color::luminance(red);
    blue.base_color = red.map(|c| c * k);
    let c = check(&render_with_seed(&desc, &case, case.seed), &reference);
    describe("short box blue -> red of the same luminance", &c);
    let colour = c.image.channel_test.as_ref().expect("the colour test ran");
    println!(
        "  luminance: image z = {:.3} (p = {:.3e}), failing pixels {}; colour: image z (R, G, B) = {:.3?}, p = {:.3?}, failing pixel channels {:?} (limit {:.2} % of {})",
        c.image.image_z,
        c.image.image_p_value,
        c.image.failed_pixels,
        colour.image_z,
        colour.image_p_value,
        colour.failed_pixels,
        100.0 * c.image.max_fail_fraction,
        3 * c.image.width * c.image.height
    );
    assert!(
        c.image.pixel_test_passed && c.image.image_test_passed,
        "the luminance tests cannot see it"
    );
    assert!(!colour.passed && !c.image.passed && !c.passed);
}

#[test]
fn patch_of_16x16_pixels_fails() {
    let (case, desc, reference) = setup();
    let base = render_with_seed(&desc, &case, case.seed + 300);
    assert!(check(&base, &reference).passed);
    // A patch on the back wall between the boxes, 16×16 of the 64×48 pixels.
    let patch = (24, 10, 16, 16);
    let mut smallest = None;
    for step in 1..=40 {
        let f = 1.0 + 0.01 * step as f32;
        if !check(&scaled(&base, patch, f), &reference).passed {
            smallest = Some(f);
            break;
        }
    }
    println!(
        "smallest detected brightening of a 16×16 patch at {} spp: ×{smallest:?}",
        case.spp
    );
    let c = check(&scaled(&base, patch, 1.2), &reference);
    describe("16×16 patch ×1.2", &c);
    assert!(!c.passed, "a 16×16 patch 20 % brighter must fail");
    let c = check(&scaled(&base, patch, 0.8), &reference);
    describe("16×16 patch ×0.8", &c);
    assert!(!c.passed, "a 16×16 patch 20 % darker must fail");
}

#[test]
fn smallest_detected_uniform_change() {
    let (case, desc, reference) = setup();
    let (w, h) = (case.resolution[0] as usize, case.resolution[1] as usize);
    let mut worst = 0.0f32;
    for seed in [case.seed + 400, case.seed + 500, case.seed + 600] {
        let base = render_with_seed(&desc, &case, seed);
        assert!(
            check(&base, &reference).passed,
            "seed {seed} must pass unchanged"
        );
        for sign in [1.0f32, -1.0] {
            let detected = (1..=50)
                .map(|k| 0.001 * k as f32)
                .find(|d| !check(&scaled(&base, (0, 0, w, h), 1.0 + sign * d), &reference).passed)
                .expect("a 5 % change is detected");
            println!(
                "seed {seed}: smallest detected uniform change {:+.1} % at {} spp, {}×{} pixels",
                100.0 * sign * detected,
                case.spp,
                w,
                h
            );
            worst = worst.max(detected);
        }
    }
    println!(
        "smallest uniform change detected for every seed and sign: {:.1} %",
        100.0 * worst
    );
    assert!(worst < 0.02, "2 % must be detected for every seed and sign");
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("regress-detect-{tag}"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn same_seed_is_bit_identical_for_1_and_2_threads() {
    let (case, desc, _) = setup();
    let dir = temp_dir("determinism");
    let mut files = Vec::new();
    for threads in [1, 2] {
        let (r, _) = regress::render_case(&desc, &case, Role::Test, threads).unwrap();
        let p = dir.join(format!("threads{threads}.exr"));
        exr::write(&p, &r.image).unwrap();
        files.push((
            exr::read(&p).unwrap(),
            r.data.diffusors,
            std::fs::read(&p).unwrap(),
        ));
    }
    let ((a, da, bytes_a), (b, db, bytes_b)) = (&files[0], &files[1]);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let flat = |img: &RadianceImage| img.rgb.iter().flatten().copied().collect::<Vec<f32>>();
    assert_eq!(
        bits(&flat(a)),
        bits(&flat(b)),
        "RGB differs between 1 and 2 threads"
    );
    assert_eq!(
        bits(a.variance.as_ref().unwrap()),
        bits(b.variance.as_ref().unwrap())
    );
    assert_eq!(
        bits(a.emitter_fraction.as_ref().unwrap()),
        bits(b.emitter_fraction.as_ref().unwrap())
    );
    assert_eq!(
        a.meta.diffusors, b.meta.diffusors,
        "diffusors in the EXR header differ"
    );
    assert_eq!(da.len(), 2);
    for (x, y) in da.iter().zip(db) {
        assert_eq!(
            x.illuminance_lux.to_bits(),
            y.illuminance_lux.to_bits(),
            "{}",
            x.name
        );
        assert_eq!(
            x.std_error_lux.to_bits(),
            y.std_error_lux.to_bits(),
            "{}",
            x.name
        );
        assert_eq!(
            x.irradiance_rgb.map(f64::to_bits),
            y.irradiance_rgb.map(f64::to_bits)
        );
    }
    assert_eq!(
        &a.meta.diffusors, da,
        "the EXR header carries the render's readings"
    );
    // Not asserted: exr keeps custom header attributes in a HashMap, so their order (not
    // their values) differs between two writes of the same image.
    println!("EXR files byte-identical: {}", bytes_a == bytes_b);
}
