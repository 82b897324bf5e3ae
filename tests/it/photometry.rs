//! Photometric luminaires (IES LM-63 and EULUMDAT files) through the glTF and sidecar
//! loaders and the CLI: diffusor readings against I(C, γ)·cos θ/d² with I evaluated here
//! from the numbers written into the file, the table's flux against a closed form, symmetric
//! and full tables giving one image, an LDT and an IES of one distribution giving one
//! reading, a lamp turned by a glTF quaternion, the report's light list, and malformed files
//! refused by the CLI.

use crate::common::*;
use glam::{DQuat, DVec3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use tonemeter::render::{render, NoProgress, RenderOutput, RenderSettings};
use tonemeter::scene::{Light, SceneDesc};

/// A tabulated distribution: stored horizontal angles, vertical angles, candela per C angle.
struct Table {
    c: Vec<f64>,
    gamma: Vec<f64>,
    cd: Vec<Vec<f64>>,
}

fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step).round() as usize;
    (0..=n).map(|k| from + k as f64 * step).collect()
}

fn table(c: Vec<f64>, gamma: Vec<f64>, f: impl Fn(f64, f64) -> f64) -> Table {
    let cd = c
        .iter()
        .map(|&ci| gamma.iter().map(|&g| f(ci, g)).collect())
        .collect();
    Table { c, gamma, cd }
}

/// An asymmetric lamp with some uplight, cd (C and γ in degrees); the C modulation vanishes
/// at the poles, as a real distribution's does.
fn asymmetric(c_deg: f64, g_deg: f64) -> f64 {
    let (c, g) = (c_deg.to_radians(), g_deg.to_radians());
    800.0
        * (0.2 + 0.8 * g.cos().max(0.0))
        * (1.0 + 0.5 * g.sin() * c.cos() + 0.3 * g.sin() * (2.0 * c).sin())
}

/// Symmetric about the C0–C180 and the C90–C270 planes.
fn quadrant_symmetric(c_deg: f64, g_deg: f64) -> f64 {
    let (c, g) = (c_deg.to_radians(), g_deg.to_radians());
    600.0 * (0.1 + g.cos().max(0.0)) * (1.0 + 0.4 * g.sin() * (2.0 * c).cos())
}

/// Symmetric about the C90–C270 plane only: I(C) = I(180° − C).
fn symmetric_90(c_deg: f64, g_deg: f64) -> f64 {
    let (c, g) = (c_deg.to_radians(), g_deg.to_radians());
    500.0 * (0.2 + g.cos().max(0.0)) * (1.0 + 0.6 * g.sin() * c.sin())
}

/// Append `values` wrapped `per_line` to a line, CRLF.
fn wrapped(out: &mut String, values: impl IntoIterator<Item = f64>, per_line: usize) {
    for (k, v) in values.into_iter().enumerate() {
        if k > 0 {
            out.push_str(if k % per_line == 0 { "\r\n" } else { " " });
        }
        write!(out, "{v}").unwrap();
    }
    out.push_str("\r\n");
}

/// An LM-63-2002 file: keyword lines, CRLF, values wrapped at odd widths, the candela values
/// divided by `multiplier` (the reader multiplies them back), `lumens` per lamp (−1 for
/// absolute photometry).
fn ies_text(t: &Table, lumens: f64, multiplier: f64) -> String {
    let mut s = String::from(
        "IESNA:LM-63-2002\r\n[TEST] tonemeter test lamp\r\n[MANUFAC] none\r\n[LUMINAIRE] test\r\nTILT=NONE\r\n",
    );
    writeln!(
        s,
        "1 {lumens} {multiplier} {} {} 1 2 0.1 0.1 0.0\r",
        t.gamma.len(),
        t.c.len()
    )
    .unwrap();
    s.push_str("1.0 1.0 12\r\n");
    wrapped(&mut s, t.gamma.iter().copied(), 7);
    wrapped(&mut s, t.c.iter().copied(), 5);
    for row in &t.cd {
        wrapped(&mut s, row.iter().map(|v| v / multiplier), 9);
    }
    s
}

/// A EULUMDAT file with symmetry `isym`: `mc` C planes at `dc` degrees, the stored ones
/// (`t.c`, in the order Isym stores them) in cd/klm of a `flux_lm` lamp.
fn ldt_text(t: &Table, isym: u32, mc: usize, flux_lm: f64) -> String {
    let ng = t.gamma.len();
    let dc = 360.0 / mc as f64;
    let mut lines: Vec<String> = vec![
        "tonemeter test".into(),
        if isym == 1 { "1" } else { "3" }.into(),
        isym.to_string(),
        mc.to_string(),
        format!("{dc}"),
        ng.to_string(),
        format!("{}", t.gamma[1] - t.gamma[0]),
        "report".into(),
        "test lamp".into(),
        "T-1".into(),
        "lamp.ldt".into(),
        "2026-12-20".into(),
    ];
    lines.extend(std::iter::repeat_n("0".to_string(), 9));
    for v in ["100", "100", "1.0", "0", "1", "1", "LED"] {
        lines.push(v.into());
    }
    lines.push(format!("{flux_lm}"));
    for v in ["3000", "80", "12"] {
        lines.push(v.into());
    }
    lines.extend(std::iter::repeat_n("0.5".to_string(), 10));
    for k in 0..mc {
        lines.push(format!("{}", k as f64 * dc));
    }
    for g in &t.gamma {
        lines.push(format!("{g}"));
    }
    for row in &t.cd {
        for v in row {
            lines.push(format!("{}", v * 1000.0 / flux_lm));
        }
    }
    lines.join("\n") + "\n"
}

/// Bilinear interpolation in (C, γ) of a full table (C from 0 to 360 inclusive), written
/// from the definition: 0 outside the vertical range.
fn bilinear(t: &Table, c_deg: f64, g_deg: f64) -> f64 {
    let locate = |a: &[f64], x: f64| -> Option<(usize, f64)> {
        if x < a[0] - 1e-9 || x > a[a.len() - 1] + 1e-9 {
            return None;
        }
        let i = (0..a.len() - 1)
            .find(|&i| x <= a[i + 1])
            .unwrap_or(a.len() - 2);
        Some((i, ((x - a[i]) / (a[i + 1] - a[i])).clamp(0.0, 1.0)))
    };
    assert_eq!(*t.c.last().unwrap(), 360.0, "bilinear() takes full tables");
    let Some((gi, gt)) = locate(&t.gamma, g_deg) else {
        return 0.0;
    };
    let (ci, ct) = locate(&t.c, c_deg.rem_euclid(360.0)).unwrap();
    let at = |c: usize| t.cd[c][gi] * (1.0 - gt) + t.cd[c][gi + 1] * gt;
    at(ci) * (1.0 - ct) + at(ci + 1) * ct
}

/// The world direction of (C, γ) for a lamp turned by `q`: nadir along the node's −Z, C0
/// along +X, C90 along +Y.
fn world_direction(q: DQuat, c_deg: f64, g_deg: f64) -> DVec3 {
    let (c, g) = (c_deg.to_radians(), g_deg.to_radians());
    q * DVec3::new(g.sin() * c.cos(), g.sin() * c.sin(), -g.cos())
}

/// The quaternion that turns a lamp's nadir (−Z) to world −Y, C0 staying along +X.
fn pointing_down() -> DQuat {
    DQuat::from_rotation_x(-FRAC_PI_2)
}

const LAMP_AT: [f64; 3] = [0.0, 3.0, 0.0];

/// A diffusor `d` metres from the lamp towards (C, γ), its normal tilted 30° off the
/// direction back to the lamp: (position, normal, cos θ, d).
fn diffusor_towards(q: DQuat, c: f64, g: f64, d: f64) -> ([f64; 3], [f64; 3], f64, f64) {
    let w = world_direction(q, c, g);
    let tilt = 30f64.to_radians();
    let n = (-w * tilt.cos() + w.any_orthonormal_vector() * tilt.sin()).normalize();
    let p = DVec3::from(LAMP_AT) + w * d;
    (p.to_array(), n.to_array(), n.dot(-w), d)
}

/// A scene with one photometric lamp (node rotation `q`), the given diffusors and a camera,
/// written into `dir`; nothing else but a small black quad far below (no walls: only direct
/// light reaches the diffusors).
fn lamp_scene(
    dir: &Path,
    lamp_file: &str,
    q: DQuat,
    diffusors: &[([f64; 3], [f64; 3])],
) -> PathBuf {
    let mut g = Gltf::default();
    let black = g.material(&Pbr::lambert("black", 0.0));
    g.quad(
        "far",
        [
            DVec3::new(-0.1, -100.0, -0.1),
            DVec3::new(-0.1, -100.0, 0.1),
            DVec3::new(0.1, -100.0, 0.1),
            DVec3::new(0.1, -100.0, -0.1),
        ],
        black,
    );
    g.photometric_light("lamp", LAMP_AT, q.to_array(), lamp_file, 1.0);
    for (k, (p, n)) in diffusors.iter().enumerate() {
        g.diffusor(&format!("d{k}"), *p, *n);
    }
    g.camera("cam", &View::look_at([0.0, 2.0, 9.0], [0.0, 2.0, 0.0], 0.8));
    g.write(dir, "scene.gltf").unwrap()
}

fn settings() -> RenderSettings {
    RenderSettings {
        spp: 1,
        width: 8,
        height: 6,
        max_depth: 3,
        threads: 2,
        diffusor_spp: 16,
        ..RenderSettings::default()
    }
}

fn render_scene(desc: &SceneDesc, s: &RenderSettings) -> RenderOutput {
    render(desc, &[], s, &NoProgress).unwrap()
}

/// The diffusor readings of a lamp turned by `q` at (C, γ, d) against I(C, γ)·cos θ/d², I
/// from the file's numbers; returns the readings.
fn check_readings(name: &str, q: DQuat, dirs: &[(f64, f64, f64)]) -> Vec<f64> {
    let dir = scratch_dir(name);
    let t = table(steps(0.0, 360.0, 15.0), steps(0.0, 180.0, 5.0), asymmetric);
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, -1.0, 2.0)).unwrap();
    let placed: Vec<_> = dirs
        .iter()
        .map(|&(c, g, d)| diffusor_towards(q, c, g, d))
        .collect();
    let pn: Vec<_> = placed.iter().map(|p| (p.0, p.1)).collect();
    let desc = load_clean(&lamp_scene(&dir, "lamp.ies", q, &pn));
    let out = render_scene(&desc, &settings());
    let mut readings = Vec::new();
    for (k, (&(c, g, _), &(_, _, cos, d))) in dirs.iter().zip(&placed).enumerate() {
        let r = &out.diffusors[k];
        let want = bilinear(&t, c, g) * cos / (d * d);
        let rel = (r.illuminance_lux - want).abs() / want;
        assert!(
            rel < 0.005,
            "{name}: diffusor at C{c} γ{g}: {} lux ± {}, expected {want} lux (I·cosθ/d²)",
            r.illuminance_lux,
            r.std_error_lux
        );
        readings.push(r.illuminance_lux);
    }
    readings
}

/// Ten (C, γ, distance) triples: on and between table angles, all four quadrants, down- and
/// uplight.
const TEN: [(f64, f64, f64); 10] = [
    (0.0, 0.0, 2.0),
    (15.0, 30.0, 2.5),
    (37.0, 22.0, 1.5),
    (100.0, 47.5, 2.0),
    (181.0, 60.0, 3.0),
    (270.0, 85.0, 2.0),
    (333.0, 12.0, 1.8),
    (45.0, 120.0, 2.2),
    (200.0, 150.0, 2.0),
    (359.0, 89.0, 2.4),
];

#[test]
fn diffusors_read_i_cos_over_d_squared_in_ten_directions() {
    check_readings("ies-ten", pointing_down(), &TEN);
}

#[test]
fn a_lamp_turned_by_a_quaternion_lights_the_turned_direction() {
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 70f64.to_radians());
    let dirs = [
        (0.0, 40.0, 2.0),
        (90.0, 40.0, 2.0),
        (200.0, 70.0, 2.0),
        (300.0, 130.0, 2.0),
    ];
    check_readings("ies-turned", q, &dirs);
    // The same diffusors under an unturned lamp read otherwise (the test can fail).
    let dir = scratch_dir("ies-unturned");
    let t = table(steps(0.0, 360.0, 15.0), steps(0.0, 180.0, 5.0), asymmetric);
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, -1.0, 1.0)).unwrap();
    let placed: Vec<_> = dirs
        .iter()
        .map(|&(c, g, d)| {
            let p = diffusor_towards(q, c, g, d);
            (p.0, p.1)
        })
        .collect();
    let desc = load_clean(&lamp_scene(&dir, "lamp.ies", DQuat::IDENTITY, &placed));
    let out = render_scene(&desc, &settings());
    let differs = dirs.iter().enumerate().any(|(k, &(c, g, d))| {
        let (_, _, cos, _) = diffusor_towards(q, c, g, d);
        let want = bilinear(&t, c, g) * cos / (d * d);
        (out.diffusors[k].illuminance_lux - want).abs() > 0.05 * want
    });
    assert!(differs, "an unturned lamp gives the turned lamp's readings");
}

#[test]
fn relative_photometry_flux_equals_the_declared_lumens() {
    // I = I0·cos γ below the horizon: Φ = π·I0. I0 = 1000/π cd declares 1000 lm.
    let i0 = 1000.0 / PI;
    let t = table(vec![0.0], steps(0.0, 90.0, 2.5), |_, g| {
        i0 * g.to_radians().cos().max(0.0)
    });
    let dir = scratch_dir("ies-flux");
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, 1000.0, 1.0)).unwrap();
    // The same in EULUMDAT (rotational symmetry, cd/klm of a 1000 lm lamp).
    std::fs::write(dir.join("lamp.ldt"), ldt_text(&t, 1, 24, 1000.0)).unwrap();
    for file in ["lamp.ies", "lamp.ldt"] {
        let desc = load_clean(&lamp_scene(&dir, file, pointing_down(), &[]));
        let Light::Photometric { distribution, .. } = &desc.lights[0] else {
            panic!("{file}: not a photometric light: {:?}", desc.lights[0]);
        };
        let flux = distribution.flux_lm();
        assert_eq!(distribution.declared_lamp_lm, Some(1000.0), "{file}");
        assert!(
            (flux - PI * i0).abs() < 0.01 * PI * i0,
            "{file}: table flux {flux} lm, closed form π·I0 = {} lm",
            PI * i0
        );
    }
}

/// The image and the readings of a lamp from `file` over a grey floor, seen from above.
fn floor_render(dir: &Path, file: &str) -> RenderOutput {
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(6.0, grey);
    g.photometric_light("lamp", LAMP_AT, pointing_down().to_array(), file, 1.0);
    for (k, (c, gm)) in [(10.0, 30.0), (100.0, 50.0), (200.0, 20.0), (300.0, 65.0)]
        .into_iter()
        .enumerate()
    {
        let w = world_direction(pointing_down(), c, gm);
        let p = DVec3::from(LAMP_AT) + w * (3.0 / w.y.abs());
        g.diffusor(&format!("d{k}"), [p.x, 0.001, p.z], [0.0, 1.0, 0.0]);
    }
    g.camera("top", &View::look_at([0.3, 7.0, 0.2], [0.0, 0.0, 0.0], 1.2));
    let path = g.write(dir, &format!("{file}.gltf")).unwrap();
    let s = RenderSettings {
        spp: 2,
        width: 24,
        height: 18,
        max_depth: 3,
        threads: 2,
        diffusor_spp: 64,
        ..RenderSettings::default()
    };
    render_scene(&load_clean(&path), &s)
}

#[test]
fn symmetric_tables_render_as_the_full_table() {
    let dir = scratch_dir("ies-symmetry");
    let gamma = steps(0.0, 180.0, 5.0);
    let write = |name: &str, c: Vec<f64>| {
        let t = table(c, gamma.clone(), quadrant_symmetric);
        std::fs::write(dir.join(name), ies_text(&t, -1.0, 1.0)).unwrap();
    };
    write("quadrant.ies", steps(0.0, 90.0, 22.5));
    write("bilateral.ies", steps(0.0, 180.0, 22.5));
    write("full.ies", steps(0.0, 360.0, 22.5));
    let full = floor_render(&dir, "full.ies");
    for f in ["quadrant.ies", "bilateral.ies"] {
        let o = floor_render(&dir, f);
        assert!(
            o.image.rgb == full.image.rgb,
            "{f}: image differs from the full table's"
        );
        for (a, b) in o.diffusors.iter().zip(&full.diffusors) {
            assert_eq!(a.illuminance_lux, b.illuminance_lux, "{f}: {}", a.name);
        }
    }
    // The mirrored half really is lit like the stored one: the image is not trivially equal.
    assert!(full.diffusors.iter().all(|d| d.illuminance_lux > 1.0));
}

/// Diffusor readings of the lamp in `file` at the ten directions.
fn ten_readings(dir: &Path, file: &str) -> Vec<f64> {
    let placed: Vec<_> = TEN
        .iter()
        .map(|&(c, g, d)| {
            let p = diffusor_towards(pointing_down(), c, g, d);
            (p.0, p.1)
        })
        .collect();
    let desc = load_clean(&lamp_scene(dir, file, pointing_down(), &placed));
    render_scene(&desc, &settings())
        .diffusors
        .iter()
        .map(|d| d.illuminance_lux)
        .collect()
}

fn assert_same_readings(what: &str, a: &[f64], b: &[f64]) {
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-5 * y.abs().max(1e-9),
            "{what}: diffusor {k}: {x} lux vs {y} lux"
        );
    }
}

#[test]
fn ldt_and_ies_of_one_distribution_read_the_same() {
    let dir = scratch_dir("ldt-ies");
    let gamma = steps(0.0, 180.0, 5.0);
    // No symmetry: LDT Isym 0 stores C 0–345°, IES 0–360°.
    let ies = table(steps(0.0, 360.0, 15.0), gamma.clone(), asymmetric);
    std::fs::write(dir.join("a.ies"), ies_text(&ies, -1.0, 1.0)).unwrap();
    let ldt = table(steps(0.0, 345.0, 15.0), gamma.clone(), asymmetric);
    std::fs::write(dir.join("a.ldt"), ldt_text(&ldt, 0, 24, 2500.0)).unwrap();
    assert_same_readings(
        "Isym 0",
        &ten_readings(&dir, "a.ldt"),
        &ten_readings(&dir, "a.ies"),
    );
    // Symmetric about C90–C270: IES stores 90–270°, LDT Isym 3 stores 270–360–90°.
    let ies = table(steps(90.0, 270.0, 15.0), gamma.clone(), symmetric_90);
    std::fs::write(dir.join("b.ies"), ies_text(&ies, -1.0, 1.0)).unwrap();
    let c3: Vec<f64> = steps(270.0, 450.0, 15.0)
        .iter()
        .map(|c| c % 360.0)
        .collect();
    let ldt = table(c3, gamma.clone(), symmetric_90);
    std::fs::write(dir.join("b.ldt"), ldt_text(&ldt, 3, 24, 2500.0)).unwrap();
    let full = table(steps(0.0, 360.0, 15.0), gamma.clone(), symmetric_90);
    std::fs::write(dir.join("b-full.ies"), ies_text(&full, -1.0, 1.0)).unwrap();
    let want = ten_readings(&dir, "b-full.ies");
    assert_same_readings("IES 90–270", &ten_readings(&dir, "b.ies"), &want);
    assert_same_readings("LDT Isym 3", &ten_readings(&dir, "b.ldt"), &want);
    // Both planes (Isym 4, C 0–90°) and the C0–C180 plane (Isym 2, C 0–180°).
    let full = table(steps(0.0, 360.0, 15.0), gamma.clone(), quadrant_symmetric);
    std::fs::write(dir.join("c-full.ies"), ies_text(&full, -1.0, 1.0)).unwrap();
    let want = ten_readings(&dir, "c-full.ies");
    for (isym, to) in [(4, 90.0), (2, 180.0)] {
        let t = table(steps(0.0, to, 15.0), gamma.clone(), quadrant_symmetric);
        let f = format!("c{isym}.ldt");
        std::fs::write(dir.join(&f), ldt_text(&t, isym, 24, 2500.0)).unwrap();
        assert_same_readings(&f, &ten_readings(&dir, &f), &want);
    }
}

#[test]
fn sidecar_ies_light_reads_as_the_gltf_one() {
    let dir = scratch_dir("ies-sidecar");
    let t = table(steps(0.0, 360.0, 15.0), steps(0.0, 180.0, 5.0), asymmetric);
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, -1.0, 1.0)).unwrap();
    let gltf_readings = ten_readings(&dir, "lamp.ies");
    // Geometry without the lamp; the sidecar adds it pointing down, C0 along +X.
    let mut g = Gltf::default();
    let black = g.material(&Pbr::lambert("black", 0.0));
    g.quad(
        "far",
        [
            DVec3::new(-0.1, -100.0, -0.1),
            DVec3::new(-0.1, -100.0, 0.1),
            DVec3::new(0.1, -100.0, 0.1),
            DVec3::new(0.1, -100.0, -0.1),
        ],
        black,
    );
    g.camera("cam", &View::look_at([0.0, 2.0, 9.0], [0.0, 2.0, 0.0], 0.8));
    g.write(&dir, "geometry.gltf").unwrap();
    let mut toml = String::from("geometry = \"geometry.gltf\"\n\n[[light]]\ntype = \"point\"\nname = \"lamp\"\nposition = [0.0, 3.0, 0.0]\nies = \"lamp.ies\"\ndirection = [0.0, -1.0, 0.0]\nc0_direction = [1.0, 0.0, 0.0]\nmultiplier = 2.0\n");
    for (k, &(c, gm, d)) in TEN.iter().enumerate() {
        let (p, n, _, _) = diffusor_towards(pointing_down(), c, gm, d);
        writeln!(
            toml,
            "\n[[diffusor]]\nname = \"d{k}\"\nposition = {p:?}\nnormal = {n:?}"
        )
        .unwrap();
    }
    std::fs::write(dir.join("scene.toml"), toml).unwrap();
    let desc = load_clean(&dir.join("scene.toml"));
    let side: Vec<f64> = render_scene(&desc, &settings())
        .diffusors
        .iter()
        .map(|d| d.illuminance_lux / 2.0)
        .collect();
    assert_same_readings("sidecar (multiplier 2) / 2", &side, &gltf_readings);
}

#[test]
fn misspelt_photometry_keys_warn_with_the_nearest_name() {
    let dir = scratch_dir("ies-keys");
    let t = table(vec![0.0], steps(0.0, 90.0, 10.0), |_, _| 100.0);
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, -1.0, 1.0)).unwrap();
    let path = lamp_scene(&dir, "lamp.ies", pointing_down(), &[]);
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"multiplier\"", "\"multipler\"")
        .replacen("\"photometry\"", "\"photometri\"", 0);
    std::fs::write(&path, &text).unwrap();
    let desc = tonemeter::scene::load(&path).unwrap();
    assert!(
        desc.warnings
            .iter()
            .any(|w| w.contains("extras.photometry.multipler") && w.contains("multiplier")),
        "{:?}",
        desc.warnings
    );
    std::fs::write(&path, text.replace("\"photometry\"", "\"photometri\"")).unwrap();
    let desc = tonemeter::scene::load(&path).unwrap();
    assert!(
        desc.warnings
            .iter()
            .any(|w| w.contains("extras.photometri") && w.contains("'photometry'")),
        "{:?}",
        desc.warnings
    );
}

/// `tonemeter render SCENE` (1 spp, 8×6 px) into `out`; the report `scene.json`.
fn render_report(scene: &Path, out: &Path) -> serde_json::Value {
    let r = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .args(["render", scene.to_str().unwrap(), "--spp", "1"])
        .args(["--resolution", "8x6", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap()
}

#[test]
fn report_lists_each_light_with_its_flux() {
    let dir = scratch_dir("ies-report");
    let i0 = 1000.0 / PI;
    let t = table(vec![0.0], steps(0.0, 90.0, 2.5), |_, g| {
        i0 * g.to_radians().cos().max(0.0)
    });
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, 1000.0, 1.0)).unwrap();
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(4.0, grey);
    g.photometric_light("lamp", LAMP_AT, pointing_down().to_array(), "lamp.ies", 1.0);
    g.point_light("bulb", [1.0, 2.0, 0.0], 50.0);
    g.camera("top", &View::look_at([0.0, 6.0, 0.1], [0.0, 0.0, 0.0], 1.0));
    let scene = g.write(&dir, "scene.gltf").unwrap();
    let out = dir.join("out");
    let report = render_report(&scene, &out);
    let lights = report["lights"].as_array().expect("lights");
    assert_eq!(lights.len(), 2, "{lights:?}");
    let lamp = &lights[0];
    assert_eq!(lamp["type"], "point");
    assert!(
        lamp["file"].as_str().unwrap().ends_with("lamp.ies"),
        "{lamp}"
    );
    assert_eq!(lamp["format"], "IES LM-63-2002");
    let flux = lamp["luminous_flux_lm"].as_f64().unwrap();
    assert!((flux - 1000.0).abs() < 10.0, "{flux} lm");
    let bulb = &lights[1];
    assert_eq!(bulb["type"], "point");
    let flux = bulb["luminous_flux_lm"].as_f64().unwrap();
    assert!((flux - 4.0 * PI * 50.0).abs() < 1e-3, "{flux} lm");
}

/// A valid rotationally symmetric LM-63-2002 file whose parts the malformed cases replace.
fn good_ies() -> String {
    let t = table(vec![0.0], steps(0.0, 90.0, 30.0), |_, g| 100.0 + g);
    ies_text(&t, -1.0, 1.0)
}

#[test]
fn malformed_photometric_files_get_a_one_line_error_and_no_output() {
    let good = good_ies();
    assert!(good.contains("1 -1 1 4 1 1 2"), "{good}");
    let cases: Vec<(&str, String, &[&str])> = vec![
        ("truncated.ies", good.replace("190\r\n", ""), &["truncated"]),
        (
            "negative-count.ies",
            good.replace("1 -1 1 4 1", "1 -1 1 -4 1"),
            &["number of vertical angles", "positive whole number"],
        ),
        (
            "zero-count.ies",
            good.replace("1 -1 1 4 1", "1 -1 1 4 0"),
            &["number of horizontal angles", "positive whole number"],
        ),
        (
            "non-numeric.ies",
            good.replace("130 160", "130 abc"),
            &["'abc' is not a number"],
        ),
        (
            "vertical-order.ies",
            good.replace("0 30 60 90", "0 60 30 90"),
            &["vertical angles", "ascending"],
        ),
        (
            "absurd-count.ies",
            good.replace("1 -1 1 4 1", "1 -1 1 1000000000 1"),
            &["1000000000", "at most 100000"],
        ),
        (
            "absurd-product.ies",
            good.replace("1 -1 1 4 1", "1 -1 1 90000 90000"),
            &["truncated"],
        ),
        (
            "nan.ies",
            good.replace("130 160", "130 NaN"),
            &["not a finite number"],
        ),
        (
            "negative-candela.ies",
            good.replace("130 160", "130 -160"),
            &["negative luminous intensity"],
        ),
        (
            "no-tilt.ies",
            good.replace("TILT=NONE", "TLT=NONE"),
            &["TILT"],
        ),
        (
            "type-b.ies",
            good.replace("4 1 1 2", "4 1 2 2"),
            &["type b", "not supported"],
        ),
        (
            "horizontal-range.ies",
            good.replace("4 1 1 2", "4 2 1 2")
                .replace("0 30 60 90\r\n0\r\n", "0 30 60 90\r\n0 45\r\n")
                + "100 130 160 190\r\n",
            &["0° to 45°", "lm-63 allows"],
        ),
        (
            "zero-multiplier.ies",
            good.replace("1 -1 1 4", "1 -1 0 4"),
            &["multiplier must be positive"],
        ),
    ];
    let ldt_good = ldt_text(
        &table(vec![0.0], steps(0.0, 90.0, 30.0), |_, g| 100.0 + g),
        1,
        4,
        1000.0,
    );
    let ldt_lines: Vec<&str> = ldt_good.lines().collect();
    let mut cases = cases;
    cases.push((
        "truncated.ldt",
        ldt_lines[..ldt_lines.len() - 2].join("\n"),
        &["truncated"],
    ));
    let mut bad_isym = ldt_lines.clone();
    bad_isym[2] = "5";
    cases.push(("isym.ldt", bad_isym.join("\n"), &["isym", "0..=4"]));
    let mut bad_c = ldt_lines.clone();
    bad_c[42] = "120";
    cases.push(("c-order.ldt", bad_c.join("\n"), &["c angles", "ascending"]));
    let dir = scratch_dir("ies-malformed");
    for (file, text, words) in &cases {
        std::fs::write(dir.join(file), text).unwrap();
        let scene = lamp_scene(&dir, file, pointing_down(), &[]);
        let out = dir.join(format!("out-{file}"));
        let r = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
            .args([
                "render",
                scene.to_str().unwrap(),
                "--spp",
                "1",
                "--resolution",
                "8x6",
            ])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{file}: accepted");
        assert_eq!(err.trim().lines().count(), 1, "{file}: not one line: {err}");
        let lower = err.to_lowercase();
        assert!(
            lower.contains(&file.to_lowercase()),
            "{file}: error does not name the file: {err}"
        );
        for w in *words {
            assert!(
                lower.contains(&w.to_lowercase()),
                "{file}: '{w}' not in: {err}"
            );
        }
        assert!(!err.contains("panicked"), "{file}: {err}");
        let left = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
        assert_eq!(left, 0, "{file}: output written");
    }
    // And a missing file.
    let scene = lamp_scene(&dir, "missing.ies", pointing_down(), &[]);
    let r = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "--out",
            dir.join("out-missing").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("missing.ies") && err.contains("not found"),
        "{err}"
    );
}

#[test]
fn the_shipped_downlight_example_loads_cleanly() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/downlight/downlight.toml");
    let desc = load_clean(&f);
    let lamps: Vec<_> = desc
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Photometric { distribution, .. } => Some(distribution.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(lamps.len(), 2);
    assert_eq!(lamps[0].format, "IES LM-63-2002");
    // Absolute photometry: no lamp lumens declared; the file's peak is 585 cd at 25°.
    assert_eq!(lamps[0].declared_lamp_lm, None);
    assert_eq!(lamps[0].peak_cd(), 585.0);
    let at_peak = lamps[0].intensity_at_deg(123.0, 25.0);
    assert!((at_peak - 585.0).abs() < 0.01, "{at_peak} cd");
}

#[test]
fn on_a_spot_light_the_table_replaces_the_cone() {
    let dir = scratch_dir("ies-spot");
    let t = table(steps(0.0, 360.0, 15.0), steps(0.0, 180.0, 5.0), asymmetric);
    std::fs::write(dir.join("lamp.ies"), ies_text(&t, -1.0, 1.0)).unwrap();
    let mut g = Gltf::default();
    // A narrow spot (outer cone 0.2 rad ≈ 11.5°) pointing down, its node's C0 along +X.
    g.spot_light("spot", LAMP_AT, [0.0, -1.0, 0.0], 1.0, 0.1, 0.2);
    let (c, gm, d) = (0.0, 40.0, 2.0);
    let q = {
        let mut doc = g.json();
        let node = doc["nodes"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .find(|n| n["name"] == "spot")
            .unwrap();
        node["extras"] = serde_json::json!({"photometry": {"file": "lamp.ies"}});
        let r: Vec<f64> = node["rotation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let q = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
        let (p, n, _, _) = diffusor_towards(q, c, gm, d);
        let nodes = doc["nodes"].as_array_mut().unwrap();
        nodes.push(serde_json::json!({
            "name": "d", "translation": p, "extras": {"diffusor": {"name": "d", "normal": n}}}));
        let last = nodes.len() - 1;
        doc["scenes"][0]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(last.into());
        std::fs::write(dir.join("spot.gltf"), format!("{doc:#}")).unwrap();
        q
    };
    let desc = tonemeter::scene::load(&dir.join("spot.gltf")).unwrap();
    assert!(
        desc.warnings.len() == 1 && desc.warnings[0].contains("cone angles are ignored"),
        "{:?}",
        desc.warnings
    );
    // 40° off the axis, far outside the cone: lit as the table says.
    let (_, _, cos, _) = diffusor_towards(q, c, gm, d);
    let want = bilinear(&t, c, gm) * cos / (d * d);
    let got = render_scene(&desc, &settings()).diffusors[0].illuminance_lux;
    assert!(
        (got - want).abs() < 0.005 * want,
        "{got} lux, expected {want} lux"
    );
}

#[test]
fn report_gives_distant_lights_horizontal_illuminance_and_emitters_their_flux() {
    let dir = scratch_dir("ies-report-kinds");
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    g.floor_plane(4.0, grey);
    // A 1 m² one-sided panel of 100 cd/m² facing down: Φ = π·L·A.
    let panel = g.material(&Pbr::emissive_lambert("panel", 0.0, 100.0, false));
    g.quad(
        "panel",
        quad_facing(DVec3::new(0.0, 2.5, 0.0), DVec3::NEG_Y, DVec3::X, 0.5, 0.5),
        panel,
    );
    g.spot_light(
        "spot",
        [1.0, 2.0, 0.0],
        [0.0, -1.0, 0.0],
        500.0,
        20f64.to_radians(),
        30f64.to_radians(),
    );
    g.sky(200.0);
    g.write(&dir, "geometry.gltf").unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "geometry = \"geometry.gltf\"\n[camera]\nposition = [0.0, 6.0, 0.1]\nlook_at = [0.0, 0.0, 0.0]\nyfov_deg = 50.0\n\n[[light]]\ntype = \"directional\"\nname = \"sun\"\ndirection = [0.0, -1.0, -1.0]\nilluminance_lux = 1000.0\n",
    )
    .unwrap();
    let out = dir.join("out");
    let report = render_report(&dir.join("scene.toml"), &out);
    let lights = report["lights"].as_array().expect("lights");
    let by_name = |n: &str| {
        lights
            .iter()
            .find(|l| l["name"] == n)
            .unwrap_or_else(|| panic!("no light '{n}' in {lights:?}"))
    };
    let num =
        |l: &serde_json::Value, k: &str| l[k].as_f64().unwrap_or_else(|| panic!("{k} in {l}"));
    // The spot's flux by quadrature over the cone of glTF's falloff, squared.
    let (ci, co) = (20f64.to_radians().cos(), 30f64.to_radians().cos());
    let n = 200_000;
    let spot_lm: f64 = (0..n)
        .map(|k| {
            let th = (k as f64 + 0.5) / n as f64 * FRAC_PI_2;
            let a = ((th.cos() - co) / (ci - co)).clamp(0.0, 1.0);
            2.0 * PI * th.sin() * a * a * FRAC_PI_2 / n as f64
        })
        .sum::<f64>()
        * 500.0;
    for (name, kind, key, want) in [
        ("spot", "spot", "luminous_flux_lm", spot_lm),
        ("panel", "emissive", "luminous_flux_lm", PI * 100.0),
        (
            "sun",
            "directional",
            "horizontal_illuminance_lux",
            1000.0 / 2f64.sqrt(),
        ),
        ("sky", "sky", "horizontal_illuminance_lux", PI * 200.0),
    ] {
        let l = by_name(name);
        assert_eq!(l["type"], kind, "{l}");
        let got = num(l, key);
        assert!(
            (got - want).abs() < 1e-4 * want,
            "{name}: {key} {got}, expected {want}"
        );
    }
}
