//! The CIE standard general skies and the sun from sidecars and `--sky/--sun`: the skies'
//! luminance against the ISO 15469 formula written out here, a clear sky's horizontal
//! illuminance against a quadrature of that formula, the sun through a roof opening onto
//! floor diffusors against E·cos θ × the sunlit fraction, and bad tables as one-line errors.

use crate::common::scratch_dir;
use crate::sky::reading;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

/// ISO 15469:2004 / CIE S 011, types 1–15: a, b, c, d, e (transcribed here independently of the
/// library's table).
const CIE: [[f64; 5]; 15] = [
    [4.0, -0.70, 0.0, -1.0, 0.00],
    [4.0, -0.70, 2.0, -1.5, 0.15],
    [1.1, -0.80, 0.0, -1.0, 0.00],
    [1.1, -0.80, 2.0, -1.5, 0.15],
    [0.0, -1.00, 0.0, -1.0, 0.00],
    [0.0, -1.00, 2.0, -1.5, 0.15],
    [0.0, -1.00, 5.0, -2.5, 0.30],
    [0.0, -1.00, 10.0, -3.0, 0.45],
    [-1.0, -0.55, 2.0, -1.5, 0.15],
    [-1.0, -0.55, 5.0, -2.5, 0.30],
    [-1.0, -0.55, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 10.0, -3.0, 0.45],
    [-1.0, -0.32, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 16.0, -3.0, 0.30],
    [-1.0, -0.15, 24.0, -2.8, 0.15],
];

/// L/L_z of CIE type `t` for an element at zenith angle `z`, azimuth `az` with the sun at
/// zenith angle `zs`, azimuth `azs` (radians): f(χ)φ(Z) / (f(Z_s)φ(0)).
fn cie_formula(t: usize, z: f64, az: f64, zs: f64, azs: f64) -> f64 {
    let [a, b, c, d, e] = CIE[t - 1];
    let phi = |z: f64| 1.0 + a * (b / z.cos()).exp();
    let f =
        |chi: f64| 1.0 + c * ((d * chi).exp() - (d * PI / 2.0).exp()) + e * chi.cos() * chi.cos();
    let chi = (zs.cos() * z.cos() + zs.sin() * z.sin() * (az - azs).cos())
        .clamp(-1.0, 1.0)
        .acos();
    f(chi) * phi(z) / (f(zs) * phi(0.0))
}

/// Simpson's weight of node `i` of `n` (even) intervals.
fn simpson(i: usize, n: usize) -> f64 {
    match i {
        0 => 1.0,
        i if i == n => 1.0,
        i if i % 2 == 1 => 4.0,
        _ => 2.0,
    }
}

/// tonemeter's world direction for zenith angle `z` and azimuth `az` clockwise from north
/// (−Z north, +X east).
fn world(z: f64, az: f64) -> glam::Vec3A {
    glam::Vec3A::new(
        (z.sin() * az.sin()) as f32,
        z.cos() as f32,
        (-z.sin() * az.cos()) as f32,
    )
}

/// A scene of one small triangle far below, two diffusors at the origin (up, east), and
/// `extra` sidecar text.
fn open_scene(dir: &Path, extra: &str) -> PathBuf {
    std::fs::write(
        dir.join("far.obj"),
        "v -0.5 -500 -0.5\nv 0.5 -500 -0.5\nv 0 -500 0.5\nf 1 2 3\n",
    )
    .unwrap();
    let toml = format!(
        "geometry = \"far.obj\"\n\n{extra}\n\n[camera]\nposition = [0.0, 0.0, 0.0]\n\
         look_at = [0.0, 0.0, -1.0]\nyfov_deg = 90.0\n\n[[diffusor]]\nname = \"up\"\n\
         position = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\n"
    );
    let path = dir.join("open.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args([
            "--resolution",
            "32x32",
            "--spp",
            "4",
            "--diffusor-spp",
            "65536",
        ])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stem = scene.file_stem().unwrap().to_str().unwrap();
    serde_json::from_slice(&std::fs::read(out.join(format!("{stem}.json"))).unwrap()).unwrap()
}

/// The report's entry for the light of type `kind`.
fn light_of_type<'a>(report: &'a serde_json::Value, kind: &str) -> &'a serde_json::Value {
    report["lights"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["type"] == kind)
        .unwrap_or_else(|| panic!("the report lists no {kind}"))
}

#[test]
fn every_cie_type_has_the_standards_luminance() {
    let dir = scratch_dir("sun_cie_types");
    let (el, az) = (35.0f64, 140.0f64);
    let (zs, azs) = ((90.0 - el).to_radians(), az.to_radians());
    let lz = 4000.0;
    for t in 1..=15 {
        let scene = open_scene(
            &dir,
            &format!(
                "[sky]\nmodel = \"cie-type-{t}\"\nzenith_luminance_cd_m2 = {lz}\n\n[sun]\n\
                 elevation_deg = {el}\nazimuth_deg = {az}\ndirect_normal_illuminance_lux = 0\n"
            ),
        );
        let desc = tonemeter::scene::load(&scene).unwrap();
        let l = tonemeter::color::luminance(desc.sky_cd_m2.unwrap()) as f64;
        for (z_deg, a_deg) in [
            (0.0, 0.0),
            (30.0, 140.0),
            (55.0, 140.0),
            (60.0, 320.0),
            (85.0, 10.0),
        ] {
            let (z, a): (f64, f64) = (f64::to_radians(z_deg), f64::to_radians(a_deg));
            let got = l * desc.sky_model.relative_luminance(world(z, a)) as f64;
            let want = lz * cie_formula(t, z, a, zs, azs);
            assert!(
                (got - want).abs() <= 2e-4 * want,
                "type {t} at Z {z_deg}°, azimuth {a_deg}°: {got} cd/m², formula {want} cd/m²"
            );
        }
        // Below the horizon there is no sky.
        assert_eq!(desc.sky_model.relative_luminance(world(1.7, 0.0)), 0.0);
    }
    // cie-clear is type 12.
    let scene = open_scene(
        &dir,
        "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = 1\n\n[sun]\nelevation_deg = 35\n\
         azimuth_deg = 140\ndirect_normal_illuminance_lux = 0\n",
    );
    let desc = tonemeter::scene::load(&scene).unwrap();
    let d = world(0.9, 2.0);
    let want = cie_formula(12, 0.9, 2.0, zs, azs);
    assert!((desc.sky_model.relative_luminance(d) as f64 - want).abs() < 2e-4 * want);
}

#[test]
fn clear_sky_horizontal_illuminance_meets_its_quadrature() {
    let dir = scratch_dir("sun_clear_eh");
    let (el, az) = (40.0f64, 200.0f64);
    let lz = 3000.0;
    let scene = open_scene(
        &dir,
        &format!(
            "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = {lz}\n\n[sun]\n\
             elevation_deg = {el}\nazimuth_deg = {az}\ndirect_normal_illuminance_lux = 0\n"
        ),
    );
    // E_h = L_z ∫∫ (L/L_z) cos Z sin Z dZ dα, Simpson's rule in Z and α on 400 × 800.
    let (zs, azs) = ((90.0 - el).to_radians(), az.to_radians());
    let (nz, na) = (400, 800);
    let (hz, ha) = (PI / 2.0 / nz as f64, 2.0 * PI / na as f64);
    let mut sum = 0.0;
    for i in 0..=nz {
        let z = (i as f64 * hz).min(PI / 2.0 - 1e-9);
        for j in 0..=na {
            let a = j as f64 * ha;
            sum += simpson(i, nz)
                * simpson(j, na)
                * cie_formula(12, z, a, zs, azs)
                * z.cos()
                * z.sin();
        }
    }
    let e_h = lz * sum * hz * ha / 9.0;
    let report = render(&scene, &dir, &[]);
    let (e, se) = reading(&report, "up");
    eprintln!("clear sky: {e:.1} ± {se:.1} lux, quadrature {e_h:.1} lux");
    assert!(
        (e - e_h).abs() < 4.0 * se + 0.005 * e_h,
        "{e} ± {se} vs {e_h}"
    );
    // The report's horizontal illuminance of the sky is the same integral.
    let sky = light_of_type(&report, "sky");
    let reported = sky["horizontal_illuminance_lux"].as_f64().unwrap();
    assert!((reported - e_h).abs() < 1e-3 * e_h, "{reported} vs {e_h}");
}

/// E / L_z on an unoccluded receiver facing unit `n` under CIE type `t` with the sun at zenith
/// angle `zs`, azimuth `azs`: ∫∫ (L/L_z) max(0, ω·n) sin Z dZ dα over the upper hemisphere,
/// Simpson's rule on 400 × 800 over Z ∈ [0, π/2] and, for a vertical receiver, over the
/// half of the azimuths it faces (where ω·n = sin Z cos(α − α_n) is smooth and positive).
fn cie_receiver_factor(t: usize, zs: f64, azs: f64, n: [f64; 3]) -> f64 {
    let (nz, na) = (400, 800);
    let vertical = n[1].abs() < 1e-12;
    // The receiver's azimuth, clockwise from north (−Z) towards east (+X).
    let a_n = n[0].atan2(-n[2]);
    let (a0, a_span) = if vertical {
        (a_n - PI / 2.0, PI)
    } else {
        (0.0, 2.0 * PI)
    };
    let (hz, ha) = (PI / 2.0 / nz as f64, a_span / na as f64);
    let mut sum = 0.0;
    for i in 0..=nz {
        let z = (i as f64 * hz).min(PI / 2.0 - 1e-9);
        for j in 0..=na {
            let a = a0 + j as f64 * ha;
            let w = world(z, a);
            let cos = (w.x as f64 * n[0] + w.y as f64 * n[1] + w.z as f64 * n[2]).max(0.0);
            sum += simpson(i, nz) * simpson(j, na) * cie_formula(t, z, a, zs, azs) * cos * z.sin();
        }
    }
    sum * hz * ha / 9.0
}

#[test]
fn clear_sky_on_upward_and_vertical_diffusors_meets_its_quadrature() {
    // The sun due south, 35° high, its own light 0: the diffusors read the sky alone, which
    // the renderer samples by its luminance (the report says so).
    let dir = scratch_dir("sun_clear_vertical");
    let (el, az) = (35.0f64, 180.0f64);
    let lz = 3000.0;
    let diffusors = [
        ("up", [0.0, 1.0, 0.0]),
        ("towards-the-sun", [0.0, 0.0, 1.0]),
        ("away-from-the-sun", [0.0, 0.0, -1.0]),
        ("east", [1.0, 0.0, 0.0]),
    ];
    let mut extra = format!(
        "[sky]\nmodel = \"cie-type-12\"\nzenith_luminance_cd_m2 = {lz}\n\n[sun]\n\
         elevation_deg = {el}\nazimuth_deg = {az}\ndirect_normal_illuminance_lux = 0\n"
    );
    for (name, n) in &diffusors[1..] {
        extra.push_str(&format!(
            "\n[[diffusor]]\nname = \"{name}\"\nposition = [0.0, 0.0, 0.0]\n\
             normal = [{}, {}, {}]\n",
            n[0], n[1], n[2]
        ));
    }
    let scene = open_scene(&dir, &extra);
    let report = render(&scene, &dir, &[]);
    assert_eq!(light_of_type(&report, "sky")["sampling"], "luminance");
    let (zs, azs) = ((90.0 - el).to_radians(), az.to_radians());
    for (name, n) in diffusors {
        let want = lz * cie_receiver_factor(12, zs, azs, n);
        let (e, se) = reading(&report, name);
        eprintln!("clear sky, diffusor {name}: {e:.1} ± {se:.1} lux, quadrature {want:.1} lux");
        assert!(
            (e - want).abs() <= (3.0 * se).max(0.01 * want),
            "{name}: {e} ± {se} lux vs {want} lux"
        );
    }
}

/// A closed black room, 4 × 3 × 4 m, with a 1 m² opening in the roof at x ∈ [−0.5, 0.5],
/// z ∈ [0.3, 1.3]; diffusors on the floor, facing up.
fn roof_room(dir: &Path, sun: &str, diffusors: &[(&str, [f64; 3])]) -> PathBuf {
    let mut obj = String::from("mtllib room.mtl\nusemtl black\n");
    let mut n = 0;
    let mut quad = |obj: &mut String, p: [[f64; 3]; 4]| {
        for v in p {
            obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
        }
        obj.push_str(&format!("f {} {} {} {}\n", n + 1, n + 2, n + 3, n + 4));
        n += 4;
    };
    let (x0, x1, z0, z1, h) = (-2.0, 2.0, -2.0, 2.0, 3.0);
    quad(
        &mut obj,
        [[x0, 0.0, z0], [x1, 0.0, z0], [x1, 0.0, z1], [x0, 0.0, z1]],
    );
    quad(
        &mut obj,
        [[x0, 0.0, z0], [x0, h, z0], [x1, h, z0], [x1, 0.0, z0]],
    );
    quad(
        &mut obj,
        [[x0, 0.0, z1], [x1, 0.0, z1], [x1, h, z1], [x0, h, z1]],
    );
    quad(
        &mut obj,
        [[x0, 0.0, z0], [x0, 0.0, z1], [x0, h, z1], [x0, h, z0]],
    );
    quad(
        &mut obj,
        [[x1, 0.0, z0], [x1, h, z0], [x1, h, z1], [x1, 0.0, z1]],
    );
    // The roof around the opening.
    let (ox0, ox1, oz0, oz1) = (-0.5, 0.5, 0.3, 1.3);
    quad(
        &mut obj,
        [[x0, h, z0], [x0, h, oz0], [x1, h, oz0], [x1, h, z0]],
    );
    quad(
        &mut obj,
        [[x0, h, oz1], [x0, h, z1], [x1, h, z1], [x1, h, oz1]],
    );
    quad(
        &mut obj,
        [[x0, h, oz0], [x0, h, oz1], [ox0, h, oz1], [ox0, h, oz0]],
    );
    quad(
        &mut obj,
        [[ox1, h, oz0], [ox1, h, oz1], [x1, h, oz1], [x1, h, oz0]],
    );
    std::fs::write(dir.join("room.obj"), obj).unwrap();
    std::fs::write(dir.join("room.mtl"), "newmtl black\nKd 0 0 0\nKs 0 0 0\n").unwrap();
    let mut toml = format!(
        "geometry = \"room.obj\"\n\n{sun}\n\n[camera]\nposition = [0.0, 1.5, 1.9]\n\
         look_at = [0.0, 0.0, -1.0]\nyfov_deg = 70.0\n"
    );
    for (name, p) in diffusors {
        toml.push_str(&format!(
            "\n[[diffusor]]\nname = \"{name}\"\nposition = [{}, {}, {}]\nnormal = [0.0, 1.0, 0.0]\n",
            p[0], p[1], p[2]
        ));
    }
    let path = dir.join("roof.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

#[test]
fn sun_through_a_roof_opening_lights_its_patch_with_soft_edges() {
    let dir = scratch_dir("sun_roof");
    let (el, e_n) = (60.0f64, 100_000.0);
    // The sun due south (+Z): its light travels down and north; the patch of the opening's
    // centre (0, 3, 0.8) lies 3 cot 60° further north on the floor.
    let zc = 0.8 - 3.0 / el.to_radians().tan();
    let y = 0.001;
    let diffusors = [
        ("centre", [0.0, y, zc]),
        ("edge", [0.5, y, zc]),
        ("inside", [0.3, y, zc + 0.3]),
        ("shadow", [1.2, y, zc]),
    ];
    let scene = roof_room(
        &dir,
        &format!(
            "[sun]\nelevation_deg = {el}\nazimuth_deg = 180\n\
             direct_normal_illuminance_lux = {e_n}\n"
        ),
        &diffusors,
    );
    let report = render(&scene, &dir, &[]);
    let lit = e_n * el.to_radians().sin();
    // Fully lit, half the disk (on the geometric edge of the patch, by symmetry), none.
    for (name, fraction) in [
        ("centre", 1.0),
        ("inside", 1.0),
        ("edge", 0.5),
        ("shadow", 0.0),
    ] {
        let (e, se) = reading(&report, name);
        let want = lit * fraction;
        eprintln!("{name}: {e:.1} ± {se:.1} lux, expected {want:.1} lux");
        assert!(
            (e - want).abs() <= 0.02 * lit,
            "{name}: {e} ± {se} vs {want}"
        );
    }
    let sun = light_of_type(&report, "sun");
    assert!((sun["elevation_deg"].as_f64().unwrap() - el).abs() < 1e-3);
    assert!((sun["azimuth_deg"].as_f64().unwrap() - 180.0).abs() < 1e-3);
    assert!((sun["normal_illuminance_lux"].as_f64().unwrap() - e_n).abs() < 1.0);
}

#[test]
fn the_cli_sets_sky_and_sun_and_places_the_sun_by_noaa() {
    let dir = scratch_dir("sun_cli");
    let scene = open_scene(&dir, "");
    // NOAA's spreadsheet (NOAA_Solar_Calculations_day.xls) for 40° N, 105° W, UTC−6 on
    // 2010-06-21 at 01:06 gives elevation −26.5422°; at 13:00, 73.4385°, azimuth 178.5332°.
    let report = render(
        &scene,
        &dir,
        &[
            "--sky",
            "cie-clear,zenith_luminance_cd_m2=2000",
            "--sun",
            "date=2010-06-21,time=13:00,timezone=-6,latitude=40,longitude=-105",
        ],
    );
    let sun = light_of_type(&report, "sun");
    let (el, az) = (
        sun["elevation_deg"].as_f64().unwrap(),
        sun["azimuth_deg"].as_f64().unwrap(),
    );
    assert!((el - 73.4384793439627).abs() < 0.1, "elevation {el}");
    assert!((az - 178.533230037882).abs() < 0.1, "azimuth {az}");
    // The clear-sky model: 127.5 klx · exp(−0.21 / sin h).
    let e_n = 127_500.0 * (-0.21 / el.to_radians().sin()).exp();
    let got = sun["normal_illuminance_lux"].as_f64().unwrap();
    assert!((got - e_n).abs() < 1e-3 * e_n, "{got} vs {e_n}");
}

fn fails(scene: &Path, extra: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(scene)
        .args(["--resolution", "8x8", "--spp", "1"])
        .args(extra)
        .arg("--out")
        .arg(scene.parent().unwrap().join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success(), "should fail: {extra:?}");
    let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn bad_sky_and_sun_tables_are_one_line_errors() {
    let dir = scratch_dir("sun_bad");
    for (table, expect) in [
        (
            "[sun]\nlatitdue = 40\nlongitude = 0\ndate = \"2025-06-21\"\ntime = \"12:00\"\ntimezone = 0\n",
            "did you mean 'latitude'",
        ),
        (
            "[sky]\nmodel = \"cie-clera\"\nzenith_luminance_cd_m2 = 1\n",
            "did you mean 'cie-clear'",
        ),
        (
            "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = 1\n",
            "needs the sun's position",
        ),
        (
            "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = 1\n[sun]\nelevation_deg = -3\n\
             azimuth_deg = 10\n",
            "below the horizon",
        ),
        (
            "[sun]\ndate = \"2010-06-21\"\ntime = \"01:06\"\ntimezone = -6\nlatitude = 40\n\
             longitude = -105\n",
            "below the horizon (elevation -26.5",
        ),
        (
            "[sun]\ndate = \"2025-02-30\"\ntime = \"12:00\"\ntimezone = 0\nlatitude = 40\n\
             longitude = 0\n",
            "day 30",
        ),
        ("[sun]\nelevation_deg = 30\n", "both elevation_deg and azimuth_deg"),
    ] {
        let scene = open_scene(&dir, table);
        let err = fails(&scene, &[]);
        assert!(err.contains(expect), "{table}: {err}");
        assert!(err.contains("open.toml"), "names the file: {err}");
    }
    // A sun below the horizon with a sky that does not need it: a warning, and the sky renders.
    let scene = open_scene(
        &dir,
        "[sky]\nmodel = \"cie-overcast\"\nzenith_luminance_cd_m2 = 100\n[sun]\n\
         elevation_deg = -3\nazimuth_deg = 10\n",
    );
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(&scene)
        .args(["--resolution", "8x8", "--spp", "1", "--out"])
        .arg(dir.join("out-warn"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("below the horizon"));
    // The CLI's syntax errors are usage errors (exit 2).
    let o = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("render")
        .arg(&scene)
        .args(["--sun", "elevation_deg"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_sun_from_the_cli_moves_the_sun_of_the_scenes_clear_sky() {
    let dir = scratch_dir("sun_cli_moves_sky");
    let scene = open_scene(
        &dir,
        "[sky]\nmodel = \"cie-clear\"\nzenith_luminance_cd_m2 = 1000\n\n[sun]\nelevation_deg = 30\n\
         azimuth_deg = 90\ndirect_normal_illuminance_lux = 0\n",
    );
    let mut desc = tonemeter::scene::load(&scene).unwrap();
    tonemeter::scene::sidecar::apply_daylight(
        "[sun]\nelevation_deg = 50\nazimuth_deg = 250\n",
        Path::new("--sky/--sun"),
        &mut desc,
    )
    .unwrap();
    let (zs, azs) = (40f64.to_radians(), 250f64.to_radians());
    let (z, a) = (0.7, 4.0);
    let want = cie_formula(12, z, a, zs, azs);
    let got = desc.sky_model.relative_luminance(world(z, a)) as f64;
    assert!((got - want).abs() < 2e-4 * want, "{got} vs {want}");
    // One sun: the new one.
    let suns: Vec<_> = desc
        .lights
        .iter()
        .filter(|l| matches!(l, tonemeter::scene::Light::Sun { .. }))
        .collect();
    assert_eq!(suns.len(), 1);
}
