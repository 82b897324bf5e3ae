//! The material model against references written from the specifications, not from
//! `render::bsdf`; every scene is written as a file and loaded through `scene::load`.
//!
//! * glTF 2.0 Appendix B with `KHR_materials_specular` and `KHR_materials_ior`: an f64
//!   quadrature of a large plane under a point light, for the image mean seen from a grazing
//!   and from a downward camera (each pixel integrated over its footprint) and for the
//!   illuminance at a downward diffusor above the plane. Nothing but direct light exists (a
//!   plane cannot see itself, there is no sky), so the image's only noise is the pixel
//!   jitter.
//! * MTL `Kd` with `Ks 0 0 0`, or no `Ks`, is Lambertian: in a closed emissive OBJ box every
//!   radiance is Le/(1 − ρ) and every illuminance π·Le/(1 − ρ).
//! * `KHR_materials_transmission` (thin-walled, roughness 0): a pane in a window passes
//!   1 − F(θ) of the light crossing it at incidence θ.
//!
//! `cargo test --release --test it materials_reference -- --nocapture` prints the tables.

use crate::common;
use common::*;
use glam::DVec3;
use std::f64::consts::PI;
use std::sync::Mutex;
use tonemeter::render::{render, NoProgress, RenderOutput, RenderSettings};
use tonemeter::scene::SceneDesc;

/// Rec. 709 luminance weights.
const LUMA: [f64; 3] = [0.2126, 0.7152, 0.0722];

fn luminance(c: [f64; 3]) -> f64 {
    LUMA[0] * c[0] + LUMA[1] * c[1] + LUMA[2] * c[2]
}

/// tonemeter's smallest GGX α: roughness 0 is rendered as a very sharp lobe.
const MIN_ALPHA: f64 = 0.01;

/// Serialises the tables that parallel tests print.
static PRINT: Mutex<()> = Mutex::new(());

// ------------------------------------------------------------ glTF 2.0 Appendix B in f64

/// Schlick's Fresnel weight (1 − |v·h|)⁵.
fn schlick_weight(v_dot_h: f64) -> f64 {
    (1.0 - v_dot_h.abs()).clamp(0.0, 1.0).powi(5)
}

/// The dielectric layer's Fresnel term at |v·h| per channel (KHR_materials_specular with
/// KHR_materials_ior): F0 = min(((ior − 1)/(ior + 1))²·specularColorFactor, 1)·specularFactor,
/// F90 = specularFactor.
fn dielectric_fresnel(m: &Pbr, v_dot_h: f64) -> [f64; 3] {
    let ior = m.ior.unwrap_or(1.5);
    let factor = m.specular_factor.unwrap_or(1.0);
    let color = m.specular_color.unwrap_or([1.0; 3]);
    let f0_ior = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let w = schlick_weight(v_dot_h);
    color.map(|c| {
        let f0 = (f0_ior * c).min(1.0) * factor;
        f0 + (factor - f0) * w
    })
}

/// GGX D and the separable Smith V = G1(l)·G1(v)/(4·|n·l|·|n·v|) with α = roughness²
/// (at least [`MIN_ALPHA`]); their product is Appendix B's `specular_brdf`.
fn specular_brdf(roughness: f64, n_dot_l: f64, n_dot_v: f64, n_dot_h: f64) -> f64 {
    let alpha = (roughness * roughness).max(MIN_ALPHA);
    let a2 = alpha * alpha;
    let d = if n_dot_h > 0.0 {
        a2 / (PI * (n_dot_h * n_dot_h * (a2 - 1.0) + 1.0).powi(2))
    } else {
        0.0
    };
    let g1 = |c: f64| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    d * g1(n_dot_l) * g1(n_dot_v) / (4.0 * n_dot_l * n_dot_v)
}

/// f(v, l) per channel of a glTF material at a surface with unit normal `n`, for unit `v`
/// (towards the viewer) and `l` (towards the light):
/// mix(dielectric_brdf, metal_brdf, metallic) with
/// dielectric_brdf = F·specular_brdf + (1 − max(F))·base/π and
/// metal_brdf = (base + (1 − base)·(1 − |v·h|)⁵)·specular_brdf.
fn gltf_brdf(m: &Pbr, n: DVec3, v: DVec3, l: DVec3) -> [f64; 3] {
    let (n_dot_l, n_dot_v) = (n.dot(l), n.dot(v));
    if n_dot_l <= 0.0 || n_dot_v <= 0.0 {
        return [0.0; 3];
    }
    let h = (l + v).normalize();
    let v_dot_h = v.dot(h);
    let spec = specular_brdf(m.roughness, n_dot_l, n_dot_v, n.dot(h));
    let fresnel = dielectric_fresnel(m, v_dot_h);
    let f_max = fresnel[0].max(fresnel[1]).max(fresnel[2]);
    let w = schlick_weight(v_dot_h);
    [0, 1, 2].map(|c| {
        let base = m.base[c];
        let dielectric = fresnel[c] * spec + (1.0 - f_max) * base / PI;
        let metal = (base + (1.0 - base) * w) * spec;
        dielectric + (metal - dielectric) * m.metallic
    })
}

// ------------------------------------------------------------ quadrature rules

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton's method on Pₙ).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let k = k as f64;
                    (p0, p1) = (p1, ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k);
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    return (x, 2.0 / ((1.0 - x * x) * dp * dp));
                }
            }
        })
        .collect()
}

/// Composite Gauss–Legendre on [a, b]: `panels` equal panels with `rule` each.
fn composite(a: f64, b: f64, panels: usize, rule: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let h = (b - a) / panels as f64;
    (0..panels)
        .flat_map(|p| {
            let mid = a + (p as f64 + 0.5) * h;
            rule.iter()
                .map(move |&(x, w)| (mid + 0.5 * h * x, 0.5 * h * w))
        })
        .collect()
}

/// Mean over a `width` × `height` image of `radiance(ray direction)` with every pixel
/// integrated over its footprint by `sub` × `sub` midpoints, the pixels mapped to rays as
/// tonemeter's pinhole camera maps them.
fn image_mean_reference(
    view: &View,
    width: u32,
    height: u32,
    sub: u32,
    radiance: impl Fn(DVec3) -> f64,
) -> f64 {
    let mut sum = 0.0;
    for y in 0..height {
        for x in 0..width {
            for j in 0..sub {
                for i in 0..sub {
                    let px = x as f64 + (i as f64 + 0.5) / sub as f64;
                    let py = y as f64 + (j as f64 + 0.5) / sub as f64;
                    sum += radiance(view.direction(px, py, width, height));
                }
            }
        }
    }
    sum / (width as f64 * height as f64 * (sub * sub) as f64)
}

// ------------------------------------------------------------ the plane under a point light

/// Half the edge of the square plane, m.
const PLANE_HALF: f64 = 100.0;
const LIGHT: [f64; 3] = [0.0, 2.0, 0.0];
/// Point light intensity, cd (white).
const INTENSITY_CD: f64 = 100.0;
const DIFFUSOR: [f64; 3] = [1.0, 0.5, 0.0];
const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;

/// 1.5 m above the plane, looking at a point 10 m away: the plane at grazing angles, the
/// light's highlight near the bottom of the frame, the horizon in the upper third.
fn grazing_view() -> View {
    View::look_at([0.0, 1.5, 6.0], [0.0, 0.0, -4.0], 50.0)
}

/// 4 m above the plane looking straight down, the light's foot and highlight in view.
fn above_view() -> View {
    View::look_at([1.0, 4.0, 0.5], [1.0, 0.0, 0.5], 50.0)
}

/// Luminance leaving plane point `p` (y = 0) towards unit `towards`, lit by the point light.
fn plane_luminance(m: &Pbr, p: DVec3, towards: DVec3) -> f64 {
    if p.x.abs() > PLANE_HALF || p.z.abs() > PLANE_HALF {
        return 0.0;
    }
    let to_light = DVec3::from(LIGHT) - p;
    let d2 = to_light.length_squared();
    let l = to_light / d2.sqrt();
    let f = gltf_brdf(m, DVec3::Y, towards, l);
    luminance(f) * INTENSITY_CD * l.y / d2
}

/// The luminance a camera ray from `eye` along `dir` sees.
fn camera_ray_luminance(m: &Pbr, eye: DVec3, dir: DVec3) -> f64 {
    if dir.y >= 0.0 {
        return 0.0;
    }
    let p = eye + dir * (-eye.y / dir.y);
    plane_luminance(m, p, -dir)
}

/// E = ∫ L(x → d)·cos θ_d·cos θ_x / r² dA over the plane, in polar coordinates (t, φ)
/// around the diffusor's foot with ρ = h·tan t, where the integrand becomes
/// L·sin t·cos t dt dφ; t runs to the plane's edge in each direction φ. The light and the
/// diffusor lie in the plane z = 0, which halves the φ range.
fn diffusor_reference(m: &Pbr, panels_t: usize, panels_phi: usize) -> f64 {
    let rule = gauss_legendre(8);
    let d = DVec3::from(DIFFUSOR);
    let h = d.y;
    const { assert!(LIGHT[2] == 0.0 && DIFFUSOR[2] == 0.0, "the φ → −φ symmetry") };
    let mut e = 0.0;
    for (phi, w_phi) in composite(0.0, PI, panels_phi, &rule) {
        let (s, c) = phi.sin_cos();
        // Distance from the foot to the square's edge along (c, s).
        let edge = |f: f64, dir: f64| {
            if dir > 0.0 {
                (PLANE_HALF - f) / dir
            } else if dir < 0.0 {
                (-PLANE_HALF - f) / dir
            } else {
                f64::INFINITY
            }
        };
        let rho_max = edge(d.x, c).min(edge(d.z, s));
        let t_max = (rho_max / h).atan();
        for (t, w_t) in composite(0.0, t_max, panels_t, &rule) {
            let rho = h * t.tan();
            let x = DVec3::new(d.x + rho * c, 0.0, d.z + rho * s);
            let towards = (d - x).normalize();
            e += w_phi * w_t * plane_luminance(m, x, towards) * t.sin() * t.cos();
        }
    }
    2.0 * e
}

/// One compared quantity.
struct Row {
    what: &'static str,
    unit: &'static str,
    reference: f64,
    /// |fine − coarse| of the reference's quadrature (None: a closed form).
    quadrature_error: Option<f64>,
    render: f64,
    se: f64,
}

fn print_table(title: &str, rows: &[Row]) {
    let _guard = PRINT.lock().unwrap_or_else(|e| e.into_inner());
    eprintln!("\n{title}");
    eprintln!(
        "  {:<26} {:>16} {:>12} {:>24} {:>8}",
        "quantity", "reference", "(its error)", "render ± SE", "ratio"
    );
    for r in rows {
        let error = r
            .quadrature_error
            .map_or("closed form".into(), |e| format!("{e:.1e}"));
        eprintln!(
            "  {:<26} {:>10.5} {:<5} {:>12} {:>10.5} ± {:<7.5} {:<5} {:>7.4}",
            r.what,
            r.reference,
            r.unit,
            error,
            r.render,
            r.se,
            r.unit,
            r.render / r.reference
        );
    }
}

fn plane_scene(m: &Pbr) -> SceneDesc {
    let mut g = Gltf::default();
    let mat = g.material(m);
    g.floor_plane(PLANE_HALF, mat);
    g.point_light("bulb", LIGHT, INTENSITY_CD);
    g.camera("grazing", &grazing_view());
    g.camera("above", &above_view());
    g.diffusor("above_plane", DIFFUSOR, [0.0, -1.0, 0.0]);
    let desc = g.load_clean(&format!("plane-{}", m.name));
    // The quadrature maps pixels with the written axes; the loaded camera must have them.
    for (cam, view) in desc.cameras.iter().zip([grazing_view(), above_view()]) {
        let axis = |v: glam::Vec3| cam.world_from_camera.transform_vector3(v).as_dvec3();
        for (loaded, written) in [
            (axis(glam::Vec3::NEG_Z), view.forward),
            (axis(glam::Vec3::Y), view.up),
        ] {
            assert!(
                (loaded - written).length() < 1e-5,
                "camera '{}': loaded axis {loaded:?}, written {written:?}",
                cam.name
            );
        }
    }
    desc
}

fn render_camera(desc: &SceneDesc, camera: &str, diffusor_spp: u32) -> RenderOutput {
    let s = RenderSettings {
        spp: 64,
        width: WIDTH,
        height: HEIGHT,
        camera: Some(camera.into()),
        diffusor_spp,
        ..RenderSettings::default()
    };
    render(desc, &[], &s, &NoProgress).expect("render")
}

/// Render the plane in `m` from both cameras and read the diffusor; compare with the
/// quadratures (image means within 1 %, the diffusor within 1 % or 3 standard errors).
fn check_plane(m: Pbr) {
    let desc = plane_scene(&m);
    let mut rows = Vec::new();
    let mut diffusor = None;
    for (name, view) in [("grazing", grazing_view()), ("above", above_view())] {
        let out = render_camera(&desc, name, if name == "grazing" { 1 << 20 } else { 1024 });
        assert!(out.warnings.is_empty(), "{:?}", out.warnings);
        if diffusor.is_none() {
            diffusor = Some(out.diffusors[0].clone());
        }
        let radiance = |d: DVec3| camera_ray_luminance(&m, view.eye, d);
        let fine = image_mean_reference(&view, WIDTH, HEIGHT, 16, radiance);
        let coarse = image_mean_reference(&view, WIDTH, HEIGHT, 8, radiance);
        let (mean, se) = image_mean(&out.image);
        rows.push(Row {
            what: if name == "grazing" {
                "image mean, grazing camera"
            } else {
                "image mean, camera above"
            },
            unit: "cd/m²",
            reference: fine,
            quadrature_error: Some((fine - coarse).abs()),
            render: mean,
            se,
        });
    }
    let reading = diffusor.expect("the diffusor's reading");
    let fine = diffusor_reference(&m, 128, 128);
    let coarse = diffusor_reference(&m, 64, 64);
    rows.push(Row {
        what: "diffusor E (0.5 m, down)",
        unit: "lux",
        reference: fine,
        quadrature_error: Some((fine - coarse).abs()),
        render: reading.illuminance_lux,
        se: reading.std_error_lux,
    });
    print_table(
        &format!("plane under a 100 cd point light: material '{}'", m.name),
        &rows,
    );
    for r in &rows {
        let what = format!("'{}' {}", m.name, r.what);
        assert!(
            r.quadrature_error.unwrap_or(0.0) < 1e-4 * r.reference,
            "{what}: quadrature not converged ({:?} of {})",
            r.quadrature_error,
            r.reference
        );
        // The image's only noise is the pixel jitter, kept far below the 1 % band.
        assert!(
            r.unit == "lux" || r.se < 0.002 * r.reference,
            "{what}: standard error {} too large",
            r.se
        );
        assert_close(&what, r.render, r.se, r.reference, 0.01);
    }
}

#[test]
fn plane_rough_dielectric() {
    check_plane(Pbr::dielectric("rough_dielectric", [0.8; 3], 1.0));
}

#[test]
fn plane_smooth_dielectric() {
    check_plane(Pbr::dielectric("smooth_dielectric", [0.8; 3], 0.2));
}

#[test]
fn plane_metal() {
    check_plane(Pbr {
        metallic: 1.0,
        ..Pbr::dielectric("metal", [0.95, 0.64, 0.54], 0.4)
    });
}

#[test]
fn plane_half_metallic() {
    check_plane(Pbr {
        metallic: 0.5,
        ..Pbr::dielectric("half_metallic", [0.7, 0.5, 0.3], 0.5)
    });
}

#[test]
fn plane_specular_factor_0() {
    check_plane(Pbr {
        specular_factor: Some(0.0),
        ..Pbr::dielectric("specular_factor_0", [0.8; 3], 0.5)
    });
}

#[test]
fn plane_specular_factor_half() {
    check_plane(Pbr {
        specular_factor: Some(0.5),
        ..Pbr::dielectric("specular_factor_0.5", [0.8; 3], 0.3)
    });
}

#[test]
fn plane_ior_1_33() {
    check_plane(Pbr {
        ior: Some(1.33),
        ..Pbr::dielectric("ior_1.33", [0.8; 3], 0.3)
    });
}

#[test]
fn plane_specular_color() {
    check_plane(Pbr {
        specular_color: Some([1.0, 0.5, 0.25]),
        ..Pbr::dielectric("specular_color", [0.8; 3], 0.3)
    });
}

#[test]
fn plane_specular_color_clamped_f0() {
    // ior 3: F0 = 0.25; × [5, 2, 1] = [1.25, 0.5, 0.25], the red channel clamped to 1.
    check_plane(Pbr {
        ior: Some(3.0),
        specular_color: Some([5.0, 2.0, 1.0]),
        ..Pbr::dielectric("f0_clamped", [0.8; 3], 0.5)
    });
}

// ------------------------------------------------------------ MTL: the Lambertian furnace

/// Albedo and emitted luminance of the box's walls (MTL `Kd`, `Ke`).
const FURNACE_ALBEDO: f64 = 0.5;
const FURNACE_LE: f64 = 10.0;

/// Write a closed box [−1, 1]³ whose faces face inwards as `box.obj` + `box.mtl` (`Kd 0.5`,
/// `Ke 10`, then `ks_line`) + `box.toml` (camera inside, diffusors on the walls and in the
/// middle, render settings); return the sidecar's path.
fn write_obj_furnace(name: &str, ks_line: &str) -> std::path::PathBuf {
    use std::fmt::Write;
    let dir = scratch_dir(name);
    let walls = inward_box([-1.0; 3], [1.0; 3]);
    let mut obj = String::from("mtllib box.mtl\no box\nusemtl wall\n");
    for (_, quad) in &walls {
        for p in quad {
            writeln!(obj, "v {} {} {}", p.x, p.y, p.z).unwrap();
        }
    }
    for k in 0..walls.len() {
        let b = 4 * k + 1;
        writeln!(obj, "f {} {} {} {}", b, b + 1, b + 2, b + 3).unwrap();
    }
    std::fs::write(dir.join("box.obj"), obj).unwrap();
    let (rho, le) = (FURNACE_ALBEDO, FURNACE_LE);
    std::fs::write(
        dir.join("box.mtl"),
        format!("newmtl wall\nKd {rho} {rho} {rho}\n{ks_line}Ke {le} {le} {le}\n"),
    )
    .unwrap();
    let toml = r#"geometry = "box.obj"

[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
yfov_deg = 90.0

[render]
spp = 256
resolution = [32, 32]
max_depth = 1000

[[diffusor]]
name = "floor"
position = [0.2, -0.999, 0.1]
normal = [0.0, 1.0, 0.0]

[[diffusor]]
name = "right_wall"
position = [0.999, 0.3, -0.2]
normal = [-1.0, 0.0, 0.0]

[[diffusor]]
name = "centre_tilted"
position = [0.0, 0.0, 0.0]
normal = [0.3, 1.0, -0.2]
"#;
    let path = dir.join("box.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// Closed form: every radiance is Le/(1 − ρ), every illuminance π times that; the image
/// mean and each diffusor within 0.5 % (and 3 standard errors).
fn check_obj_furnace(name: &str, ks_line: &str) {
    let sidecar = write_obj_furnace(name, ks_line);
    let desc = load_clean(&sidecar);
    let _ = std::fs::remove_dir_all(sidecar.parent().expect("scratch folder"));
    let hints = &desc.hints;
    let (width, height) = hints.resolution.expect("[render] resolution");
    let s = RenderSettings {
        spp: hints.spp.expect("[render] spp"),
        width,
        height,
        max_depth: hints.max_depth.expect("[render] max_depth"),
        diffusor_spp: 1 << 18,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).expect("render");
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    let l = FURNACE_LE / (1.0 - FURNACE_ALBEDO);
    let (mean, se) = image_mean(&out.image);
    let mut rows = vec![Row {
        what: "image mean",
        unit: "cd/m²",
        reference: l,
        quadrature_error: None,
        render: mean,
        se,
    }];
    assert_eq!(out.diffusors.len(), 3);
    for d in &out.diffusors {
        rows.push(Row {
            what: match d.name.as_str() {
                "floor" => "diffusor 'floor'",
                "right_wall" => "diffusor 'right_wall'",
                _ => "diffusor 'centre_tilted'",
            },
            unit: "lux",
            reference: PI * l,
            quadrature_error: None,
            render: d.illuminance_lux,
            se: d.std_error_lux,
        });
    }
    let ks = if ks_line.is_empty() {
        "no Ks line"
    } else {
        ks_line.trim()
    };
    print_table(
        &format!("OBJ furnace '{name}' (Kd 0.5, Ke 10, {ks}): closed form"),
        &rows,
    );
    for r in &rows {
        assert_close(
            &format!("{name}: {}", r.what),
            r.render,
            r.se,
            r.reference,
            0.005,
        );
    }
}

#[test]
fn obj_furnace_ks_zero_is_lambertian() {
    check_obj_furnace("furnace-ks0", "Ks 0 0 0\n");
}

#[test]
fn obj_furnace_without_ks_is_lambertian() {
    check_obj_furnace("furnace-no-ks", "");
}

// ------------------------------------------------------------ thin-walled transmission

/// The room's interior; the window is an opening in the wall x = 0.
const ROOM_LO: [f64; 3] = [-4.0, 0.0, -3.0];
const ROOM_HI: [f64; 3] = [0.0, 3.0, 3.0];
/// The opening: |z| ≤ WINDOW_HALF_Z, WINDOW_Y.0 ≤ y ≤ WINDOW_Y.1.
const WINDOW_HALF_Z: f64 = 1.5;
const WINDOW_Y: (f64, f64) = (0.5, 2.5);
/// The outside panel's luminance, cd/m².
const PANEL_CD_M2: f64 = 1000.0;
/// F0 of a dielectric of index 1.5: ((1.5 − 1)/(1.5 + 1))².
const GLASS_F0: f64 = 0.04;

/// One geometry of the window test: an emissive square panel outside (front towards the
/// window) and a diffusor inside that sees all of it through the window.
struct PaneCase {
    name: &'static str,
    panel_centre: DVec3,
    panel_normal: DVec3,
    panel_half: f64,
    diffusor: DVec3,
    diffusor_normal: DVec3,
}

fn window_centre() -> DVec3 {
    DVec3::new(0.0, 0.5 * (WINDOW_Y.0 + WINDOW_Y.1), 0.0)
}

/// A piece of the wall x = 0 (or of the opening), facing into the room.
fn window_wall_piece(z: (f64, f64), y: (f64, f64)) -> [DVec3; 4] {
    quad_facing(
        DVec3::new(0.0, 0.5 * (y.0 + y.1), 0.5 * (z.0 + z.1)),
        DVec3::NEG_X,
        DVec3::Z,
        0.5 * (z.1 - z.0),
        0.5 * (y.1 - y.0),
    )
}

/// The room (black Lambertian walls: specularFactor 0, base 0, so that the only light is
/// what comes straight through the window, whatever the path length), the panel outside,
/// and, if `pane`, a glass pane in the opening: transmissionFactor 1, roughness 0, white,
/// ior 1.5, no KHR_materials_volume (thin-walled).
/// What fills the window.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pane {
    /// Nothing.
    Open,
    /// A thin wall (KHR_materials_transmission without a volume).
    Thin,
    /// A glass slab of this thickness (m) outside the opening, the boundary of a volume
    /// (KHR_materials_volume thicknessFactor > 0): it refracts.
    Slab(f64),
}

fn pane_scene(case: &PaneCase, pane: Pane) -> SceneDesc {
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::lambert("black_wall", 0.0));
    for (name, quad) in inward_box(ROOM_LO, ROOM_HI) {
        if name != "right" {
            g.quad(name, quad, wall);
        }
    }
    let (zw, (y0, y1)) = (WINDOW_HALF_Z, WINDOW_Y);
    let (z_lo, z_hi, y_top) = (ROOM_LO[2], ROOM_HI[2], ROOM_HI[1]);
    g.quad(
        "window_wall_a",
        window_wall_piece((z_lo, -zw), (0.0, y_top)),
        wall,
    );
    g.quad(
        "window_wall_b",
        window_wall_piece((zw, z_hi), (0.0, y_top)),
        wall,
    );
    g.quad("sill", window_wall_piece((-zw, zw), (0.0, y0)), wall);
    g.quad("lintel", window_wall_piece((-zw, zw), (y1, y_top)), wall);
    match pane {
        Pane::Open => {}
        Pane::Thin => {
            let glass = g.material(&Pbr {
                transmission: Some(1.0),
                ior: Some(1.5),
                ..Pbr::dielectric("glass", [1.0; 3], 0.0)
            });
            g.quad("pane", window_wall_piece((-zw, zw), (y0, y1)), glass);
        }
        Pane::Slab(t) => {
            let glass = g.material(&Pbr {
                transmission: Some(1.0),
                ior: Some(1.5),
                volume_thickness: Some(t),
                ..Pbr::dielectric("glass", [1.0; 3], 0.0)
            });
            // A closed box over the opening, x from 0 (the wall) to t, faces outward.
            let (yc, hy) = (0.5 * (y0 + y1), 0.5 * (y1 - y0));
            let c = DVec3::new(0.5 * t, yc, 0.0);
            let faces = [
                (DVec3::NEG_X, DVec3::Z, zw, hy, 0.5 * t),
                (DVec3::X, DVec3::Z, zw, hy, 0.5 * t),
                (DVec3::Y, DVec3::Z, zw, 0.5 * t, hy),
                (DVec3::NEG_Y, DVec3::Z, zw, 0.5 * t, hy),
                (DVec3::Z, DVec3::Y, hy, 0.5 * t, zw),
                (DVec3::NEG_Z, DVec3::Y, hy, 0.5 * t, zw),
            ];
            for (k, (n, u, half_u, half_v, off)) in faces.into_iter().enumerate() {
                let name = ["slab_in", "slab_out", "slab_top", "slab_bottom", "slab_z+", "slab_z-"][k];
                g.quad(name, quad_facing(c + n * off, n, u, half_u, half_v), glass);
            }
        }
    }
    let panel = g.material(&Pbr::emissive_lambert("panel", 0.0, PANEL_CD_M2, false));
    g.quad(
        "panel",
        quad_facing(
            case.panel_centre,
            case.panel_normal,
            DVec3::Y,
            case.panel_half,
            case.panel_half,
        ),
        panel,
    );
    g.camera(
        "inside",
        &View::look_at([-3.0, 1.5, 0.0], window_centre().to_array(), 60.0),
    );
    g.diffusor(
        case.name,
        case.diffusor.to_array(),
        case.diffusor_normal.to_array(),
    );
    g.load_clean(&format!(
        "pane-{}-{}",
        case.name,
        match pane {
            Pane::Open => "open".to_string(),
            Pane::Thin => "glass".to_string(),
            Pane::Slab(t) => format!("slab{t}"),
        }
    ))
}

/// The expected readings: E_open = ∫ L·cos θ_d·cos θ_panel / r² dA over the panel and
/// E_glass the same weighted by the pane's transmittance 1 − F(θ), F = F0 + (1 − F0)(1 −
/// cos θ)⁵ at the incidence θ on the pane (the thin wall does not bend rays). Also the
/// smallest angle between a direction to the panel and the window's edge, seen from the
/// diffusor, degrees. Gauss–Legendre with `panels`² panels over the panel.
///
/// A slab of index 1.5 keeps directions (its faces are parallel) and passes
/// (1 − F(θ))·(1 − F(θ_g))·Σ_k F(θ_g)^2k = (1 − F(θ))·(1 − F(θ_g))/(1 − F(θ_g)²), with θ_g
/// the refracted angle inside (sin θ_g = sin θ/1.5): glTF's Fresnel weight at each face
/// is taken at the cosine on the side the light leaves towards the viewer, and the internal
/// reflections add the series.
fn pane_references(case: &PaneCase, panels: usize, pane: Pane) -> (f64, f64, f64) {
    let rule = composite(
        -case.panel_half,
        case.panel_half,
        panels,
        &gauss_legendre(8),
    );
    let n_p = case.panel_normal.normalize();
    let u = (DVec3::Y - n_p * n_p.y).normalize();
    let v = n_p.cross(u);
    let d = case.diffusor;
    let n_d = case.diffusor_normal.normalize();
    // The window's edge, densely sampled, as directions from the diffusor.
    let (zw, (y0, y1)) = (WINDOW_HALF_Z, WINDOW_Y);
    let edge: Vec<DVec3> = (0..1000)
        .flat_map(|k| {
            let s = k as f64 / 1000.0;
            let (z, y) = (-zw + 2.0 * zw * s, y0 + (y1 - y0) * s);
            [
                DVec3::new(0.0, y0, z),
                DVec3::new(0.0, y1, z),
                DVec3::new(0.0, y, -zw),
                DVec3::new(0.0, y, zw),
            ]
        })
        .map(|p| (p - d).normalize())
        .collect();
    let (mut e_open, mut e_glass, mut margin) = (0.0, 0.0, f64::INFINITY);
    for &(s, ws) in &rule {
        for &(t, wt) in &rule {
            let q = case.panel_centre + u * s + v * t;
            let r = q - d;
            let dist2 = r.length_squared();
            let w = r / dist2.sqrt();
            let (cos_d, cos_p) = (w.dot(n_d), -w.dot(n_p));
            assert!(
                cos_d > 0.0 && cos_p > 0.0,
                "{}: panel not facing",
                case.name
            );
            let through = d + w * (-d.x / w.x);
            assert!(
                through.z.abs() < zw && through.y > y0 && through.y < y1,
                "{}: the panel must be wholly visible through the window",
                case.name
            );
            for e in &edge {
                margin = margin.min(w.dot(*e).clamp(-1.0, 1.0).acos());
            }
            let de = PANEL_CD_M2 * cos_d * cos_p / dist2 * ws * wt;
            let cos_pane = w.x.abs();
            let fresnel = |c: f64| GLASS_F0 + (1.0 - GLASS_F0) * (1.0 - c).powi(5);
            let transmittance = match pane {
                Pane::Open => 1.0,
                Pane::Thin => 1.0 - fresnel(cos_pane),
                Pane::Slab(_) => {
                    let cos_g = (1.0 - (1.0 - cos_pane * cos_pane) / 2.25).sqrt();
                    let f_g = fresnel(cos_g);
                    (1.0 - fresnel(cos_pane)) * (1.0 - f_g) / (1.0 - f_g * f_g)
                }
            };
            e_open += de;
            e_glass += de * transmittance;
        }
    }
    (e_open, e_glass, margin.to_degrees())
}

/// E_glass = E_open × transmittance within 2 % (and 3 standard errors); E_open within 1 %
/// of its quadrature.
fn check_pane(case: PaneCase, pane: Pane) {
    let (ref_open, ref_glass, margin_deg) = pane_references(&case, 4, pane);
    let (coarse_open, coarse_glass, _) = pane_references(&case, 2, pane);
    let ref_ratio = ref_glass / ref_open;
    let ratio_error = (ref_ratio - coarse_glass / coarse_open).abs();
    // Light that the pane's α = 0.01 lobe scatters by more than the margin can leave
    // through the wall instead of the window: at most the GGX share of microfacet normals
    // tilted by more than half the margin, α²/(α² + tan²(margin/2)).
    let tan_half = (0.5 * margin_deg.to_radians()).tan();
    let tail_bound = MIN_ALPHA * MIN_ALPHA / (MIN_ALPHA * MIN_ALPHA + tan_half * tan_half);
    assert!(tail_bound < 0.01, "{}: window margin too small", case.name);
    let s = RenderSettings {
        spp: 1,
        width: 8,
        height: 8,
        max_depth: 8,
        diffusor_spp: 1 << 21,
        ..RenderSettings::default()
    };
    let read = |pane: Pane| {
        let out = render(&pane_scene(&case, pane), &[], &s, &NoProgress).expect("render");
        assert!(out.warnings.is_empty(), "{:?}", out.warnings);
        let r = &out.diffusors[0];
        (r.illuminance_lux, r.std_error_lux)
    };
    let (open, se_open) = read(Pane::Open);
    let (glass, se_glass) = read(pane);
    let ratio = glass / open;
    let se_ratio = ratio * ((se_glass / glass).powi(2) + (se_open / open).powi(2)).sqrt();
    let rows = [
        Row {
            what: "E_open",
            unit: "lux",
            reference: ref_open,
            quadrature_error: Some((ref_open - coarse_open).abs()),
            render: open,
            se: se_open,
        },
        Row {
            what: "E_glass",
            unit: "lux",
            reference: ref_glass,
            quadrature_error: Some((ref_glass - coarse_glass).abs()),
            render: glass,
            se: se_glass,
        },
        Row {
            what: "E_glass / E_open",
            unit: "",
            reference: ref_ratio,
            quadrature_error: Some(ratio_error),
            render: ratio,
            se: se_ratio,
        },
    ];
    print_table(
        &format!(
            "{pane:?} glass, '{}': window margin {margin_deg:.1}°, lobe tail bound {:.2} %",
            case.name,
            100.0 * tail_bound
        ),
        &rows,
    );
    assert_close(
        &format!("{}: E_open", case.name),
        open,
        se_open,
        ref_open,
        0.01,
    );
    for r in &rows {
        let error = r.quadrature_error.unwrap_or(0.0);
        assert!(
            error < 1e-6 * r.reference,
            "{}: {} quadrature not converged ({error} of {})",
            case.name,
            r.what,
            r.reference
        );
    }
    assert_close(
        &format!("{}: E_glass / E_open", case.name),
        ratio,
        se_ratio,
        ref_ratio,
        0.02,
    );
}

#[test]
fn glass_pane_near_normal_incidence() {
    check_pane(PaneCase {
        name: "normal",
        panel_centre: DVec3::new(2.5, 1.5, 0.0),
        panel_normal: DVec3::NEG_X,
        panel_half: 0.5,
        diffusor: DVec3::new(-1.5, 1.5, 0.0),
        diffusor_normal: DVec3::X,
    }, Pane::Thin);
}

/// A 5 cm slab of glass (a volume: it refracts) in the window, near-normal incidence.
#[test]
fn glass_slab_near_normal_incidence() {
    check_pane(
        PaneCase {
            name: "slab_normal",
            panel_centre: DVec3::new(2.5, 1.5, 0.0),
            panel_normal: DVec3::NEG_X,
            panel_half: 0.5,
            diffusor: DVec3::new(-1.5, 1.5, 0.0),
            diffusor_normal: DVec3::X,
        },
        Pane::Slab(0.05),
    );
}

/// A 1 cm slab at 65° incidence: refracted inside by Snell's law, out parallel again.
#[test]
fn glass_slab_at_65_degrees() {
    let (s, c) = 65f64.to_radians().sin_cos();
    let axis = DVec3::new(c, 0.0, s);
    check_pane(
        PaneCase {
            name: "slab_oblique_65deg",
            panel_centre: window_centre() + axis * 2.7,
            panel_normal: -axis,
            panel_half: 0.35,
            diffusor: window_centre() - axis * 0.3,
            diffusor_normal: axis,
        },
        Pane::Slab(0.01),
    );
}

#[test]
fn glass_pane_at_65_degrees() {
    let (s, c) = 65f64.to_radians().sin_cos();
    let axis = DVec3::new(c, 0.0, s);
    check_pane(PaneCase {
        name: "oblique_65deg",
        panel_centre: window_centre() + axis * 2.7,
        panel_normal: -axis,
        panel_half: 0.35,
        diffusor: window_centre() - axis * 0.3,
        diffusor_normal: axis,
    }, Pane::Thin);
}
