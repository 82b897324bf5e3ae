//! An environment map as the sky (sidecar `[sky] map`), through the CLI: a constant map
//! against the uniform sky's E = πL, a map with one bright patch against the closed-form
//! illuminance of a latitude–longitude rectangle at tilted diffusors, the camera seeing the
//! patch in the documented direction (and where the rotation moves it), the report's light
//! entry, and one-line errors for bad maps and keys.

use crate::common::{assert_close, scratch_dir};
use crate::sky::reading;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Write a grey EXR map of `w` × `h` texels (top row = zenith).
fn write_exr(path: &Path, w: usize, h: usize, texel: impl Fn(usize, usize) -> f32) {
    let mut img = tonemeter::image::RadianceImage::new(w, h);
    for r in 0..h {
        for c in 0..w {
            img.rgb[r * w + c] = [texel(c, r); 3];
        }
    }
    tonemeter::image::exr::write(path, &img).unwrap();
}

/// Write a grey Radiance `.hdr` map.
fn write_hdr(path: &Path, w: usize, h: usize, value: f32) {
    let px = vec![image::Rgb([value; 3]); w * h];
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    image::codecs::hdr::HdrEncoder::new(f)
        .encode(&px, w, h)
        .unwrap();
}

/// A scene of one small triangle far below, the `[sky]` table `sky`, a camera at the origin
/// looking along `look` and diffusors at the origin with the given normals.
fn scene(dir: &Path, sky: &str, look: [f64; 3], yfov_deg: f64, normals: &[[f64; 3]]) -> PathBuf {
    std::fs::write(
        dir.join("far.obj"),
        "v -0.5 -500 -0.5\nv 0.5 -500 -0.5\nv 0 -500 0.5\nf 1 2 3\n",
    )
    .unwrap();
    let mut toml = format!(
        "geometry = \"far.obj\"\n\n[sky]\n{sky}\n\n[camera]\nposition = [0.0, 0.0, 0.0]\n\
         look_at = [{}, {}, {}]\nyfov_deg = {yfov_deg}\n",
        look[0], look[1], look[2]
    );
    for (i, n) in normals.iter().enumerate() {
        toml += &format!(
            "\n[[diffusor]]\nname = \"d{i}\"\nposition = [0.0, 0.0, 0.0]\nnormal = [{}, {}, {}]\n",
            n[0], n[1], n[2]
        );
    }
    let path = dir.join("envsky.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn run(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = run(scene, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(out.join("envsky.json")).unwrap()).unwrap()
}

fn sky_entry(report: &serde_json::Value) -> serde_json::Value {
    report["lights"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["type"] == "sky")
        .unwrap()
        .clone()
}

const DIFFUSOR_RUN: [&str; 6] = [
    "--resolution",
    "16x16",
    "--spp",
    "1",
    "--diffusor-spp",
    "65536",
];

#[test]
fn constant_map_is_the_uniform_sky() {
    let dir = scratch_dir("envmap_constant");
    // 1000 is exact in RGBE (250/256 · 2¹⁰).
    write_hdr(&dir.join("grey.hdr"), 32, 16, 1000.0);
    let tilted = [0.6, 0.8, 0.0];
    let scene = scene(
        &dir,
        "map = \"grey.hdr\"\nunits = \"cd/m2\"",
        [0.0, 0.0, -1.0],
        60.0,
        &[[0.0, 1.0, 0.0], tilted],
    );
    let report = render(&scene, &dir, &DIFFUSOR_RUN);
    for name in ["d0", "d1"] {
        let (e, se) = reading(&report, name);
        assert_close(name, e, se, PI * 1000.0, 0.005);
    }
    let sky = sky_entry(&report);
    let listed = sky["horizontal_illuminance_lux"].as_f64().unwrap();
    assert!((listed / (PI * 1000.0) - 1.0).abs() < 1e-5, "{listed}");
    assert!(sky["file"].as_str().unwrap().ends_with("grey.hdr"), "{sky}");
    // Every camera ray misses and sees 1000 cd/m².
    let img = tonemeter::image::exr::read(&dir.join("envsky.exr")).unwrap();
    for p in &img.rgb {
        assert!(
            (tonemeter::color::luminance(*p) - 1000.0).abs() < 0.5,
            "{p:?}"
        );
    }

    // The same map scaled to a horizontal illuminance.
    let scene2 = dir.join("scaled");
    std::fs::create_dir_all(&scene2).unwrap();
    write_hdr(&scene2.join("grey.hdr"), 32, 16, 0.5);
    let s = self::scene(
        &scene2,
        "map = \"grey.hdr\"\nhorizontal_illuminance_lux = 5000.0",
        [0.0, 0.0, -1.0],
        60.0,
        &[[0.0, 1.0, 0.0]],
    );
    let report = render(&s, &scene2, &DIFFUSOR_RUN);
    let (e, se) = reading(&report, "d0");
    assert_close("scaled", e, se, 5000.0, 0.005);
}

/// The map of [`one_bright_patch`]: W × H texels, background `LB`, patch columns C0..C1 and
/// rows R0..R1 at `LP` (cd/m²).
const W: usize = 64;
const H: usize = 32;
const LB: f64 = 100.0;
const LP: f64 = 200_000.0;
const C0: usize = 40;
const C1: usize = 44;
const R0: usize = 8;
const R1: usize = 11;

/// Direction of map coordinates (u, v) by the documented mapping: φ = 2π(u − ½),
/// θ = πv, d = (sin θ sin φ, cos θ, −sin θ cos φ).
fn direction(u: f64, v: f64) -> [f64; 3] {
    let (phi, theta) = (2.0 * PI * (u - 0.5), PI * v);
    [
        theta.sin() * phi.sin(),
        theta.cos(),
        -theta.sin() * phi.cos(),
    ]
}

/// ∫ ω dω over the patch, in closed form: with S = ∫ sin²θ dθ = [θ/2 − sin 2θ/4],
/// x = S (cos φ₀ − cos φ₁), y = Δφ (sin²θ₁ − sin²θ₀)/2, z = −S (sin φ₁ − sin φ₀).
fn patch_moment() -> [f64; 3] {
    let phi0 = 2.0 * PI * (C0 as f64 / W as f64 - 0.5);
    let phi1 = 2.0 * PI * (C1 as f64 / W as f64 - 0.5);
    let t0 = PI * R0 as f64 / H as f64;
    let t1 = PI * R1 as f64 / H as f64;
    let s = |t: f64| t / 2.0 - (2.0 * t).sin() / 4.0;
    let st = s(t1) - s(t0);
    [
        st * (phi0.cos() - phi1.cos()),
        (phi1 - phi0) * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0,
        -st * (phi1.sin() - phi0.sin()),
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}

fn patch_map(dir: &Path) {
    write_exr(&dir.join("patch.exr"), W, H, |c, r| {
        if (C0..C1).contains(&c) && (R0..R1).contains(&r) {
            LP as f32
        } else {
            LB as f32
        }
    });
}

#[test]
fn one_bright_patch_lights_tilted_diffusors_as_the_closed_form() {
    let dir = scratch_dir("envmap_patch");
    patch_map(&dir);
    let normals = [
        [0.0, 1.0, 0.0],
        unit([1.0, 1.0, 0.0]),
        unit([0.0, 1.0, -1.0]),
    ];
    // The patch lies wholly in front of every diffusor (n·ω > 0 at its corners, and so on
    // all of it: n·ω over a lat-long rectangle is smallest at a corner or an edge's
    // midpoint for these normals, checked on a fine grid).
    for n in normals {
        for i in 0..=20 {
            for j in 0..=20 {
                let u = (C0 as f64 + (C1 - C0) as f64 * i as f64 / 20.0) / W as f64;
                let v = (R0 as f64 + (R1 - R0) as f64 * j as f64 / 20.0) / H as f64;
                assert!(dot(n, direction(u, v)) > 0.0);
            }
        }
    }
    let scene = scene(
        &dir,
        "map = \"patch.exr\"\nunits = \"cd/m2\"",
        [0.0, 0.0, -1.0],
        60.0,
        &normals,
    );
    let report = render(&scene, &dir, &DIFFUSOR_RUN);
    // The background over the whole sphere gives π L_B at any tilt; the patch adds
    // (L_P − L_B) n · ∫ ω dω.
    let m = patch_moment();
    for (i, n) in normals.iter().enumerate() {
        let expected = PI * LB + (LP - LB) * dot(*n, m);
        let (e, se) = reading(&report, &format!("d{i}"));
        eprintln!("d{i}: {e:.2} ± {se:.2} lux, closed form {expected:.2} lux");
        assert_close(&format!("d{i}"), e, se, expected, 0.01);
    }
    // The report's horizontal illuminance: the upward diffusor's closed form.
    let listed = sky_entry(&report)["horizontal_illuminance_lux"]
        .as_f64()
        .unwrap();
    let e_h = PI * LB + (LP - LB) * m[1];
    assert!((listed / e_h - 1.0).abs() < 1e-4, "{listed} vs {e_h}");
}

/// The centre pixel's luminance of a 9 × 9, 1° render looking along `look`.
fn centre_pixel(dir: &Path, sky: &str, look: [f64; 3]) -> f64 {
    let scene = scene(dir, sky, look, 1.0, &[]);
    let o = run(&scene, dir, &["--resolution", "9x9", "--spp", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = tonemeter::image::exr::read(&dir.join("envsky.exr")).unwrap();
    tonemeter::color::luminance(img.rgb[4 * 9 + 4]) as f64
}

#[test]
fn camera_sees_the_patch_where_the_mapping_and_rotation_put_it() {
    let dir = scratch_dir("envmap_camera");
    patch_map(&dir);
    let centre = direction(
        0.5 * (C0 + C1) as f64 / W as f64,
        0.5 * (R0 + R1) as f64 / H as f64,
    );
    let plain = "map = \"patch.exr\"\nunits = \"cd/m2\"";
    let turned = "map = \"patch.exr\"\nunits = \"cd/m2\"\nrotation_deg = 90.0";
    // A 90° turn about +Y, counter-clockwise seen from above: (x, y, z) → (z, y, −x).
    let moved = [centre[2], centre[1], -centre[0]];
    for (sky, look, expected) in [
        (plain, centre, LP),
        (plain, moved, LB),
        (turned, moved, LP),
        (turned, centre, LB),
    ] {
        let got = centre_pixel(&dir, sky, look);
        assert!(
            (got / expected - 1.0).abs() < 1e-4,
            "{sky:?} looking along {look:?}: {got} cd/m², expected {expected} cd/m²"
        );
    }
}

#[test]
fn bad_maps_and_keys_are_one_line_errors_without_output() {
    let cases: [(&str, &dyn Fn(&Path), &[&str], &str); 7] = [
        (
            "map = \"none.exr\"\nunits = \"cd/m2\"",
            &|_| {},
            &[],
            "file not found",
        ),
        (
            "map = \"junk.exr\"\nunits = \"cd/m2\"",
            &|d| std::fs::write(d.join("junk.exr"), "not an image").unwrap(),
            &[],
            "not a readable OpenEXR file",
        ),
        (
            "map = \"junk.hdr\"\nunits = \"cd/m2\"",
            &|d| std::fs::write(d.join("junk.hdr"), "not an image").unwrap(),
            &[],
            "not a readable Radiance HDR file",
        ),
        (
            "map = \"big.hdr\"\nunits = \"cd/m2\"",
            &|d| write_hdr(&d.join("big.hdr"), 32, 16, 1.0),
            &["--max-texture-pixels", "100"],
            "more than the texture limit of 100 texels",
        ),
        (
            "map = \"ok.hdr\"\nunits = \"cd/m2\"\nrotation_degs = 10.0",
            &|d| write_hdr(&d.join("ok.hdr"), 32, 16, 1.0),
            &[],
            "did you mean 'rotation_deg'?",
        ),
        (
            "map = \"ok.hdr\"",
            &|d| write_hdr(&d.join("ok.hdr"), 32, 16, 1.0),
            &[],
            "exactly one of units",
        ),
        (
            "map = \"ok.hdr\"\nunits = \"cd/m2\"\ncolor = [1.0, 0.5, 0.5]",
            &|d| write_hdr(&d.join("ok.hdr"), 32, 16, 1.0),
            &[],
            "sky.color does not apply to a sky map",
        ),
    ];
    for (sky, setup, flags, message) in cases {
        let dir = scratch_dir("envmap_bad");
        setup(&dir);
        let scene = scene(&dir, sky, [0.0, 0.0, -1.0], 60.0, &[]);
        let out = dir.join("out");
        let o = run(&scene, &out, flags);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{sky}: {err}");
        assert!(
            err.contains("envsky.toml") && err.contains(message),
            "{sky}: {err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{sky}: {err}");
        assert!(!out.exists(), "{sky}: output written");
    }
}
