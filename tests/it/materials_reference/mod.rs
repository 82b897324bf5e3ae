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

mod furnace;
mod transmission;
