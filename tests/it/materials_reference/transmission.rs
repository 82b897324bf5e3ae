//! Light through glass: a room lit through a thin pane or a glass slab reads the open room's
//! illuminance times the transmittance from Fresnel's equations.

use super::*;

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
                let name = [
                    "slab_in",
                    "slab_out",
                    "slab_top",
                    "slab_bottom",
                    "slab_z+",
                    "slab_z-",
                ][k];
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
    check_pane(
        PaneCase {
            name: "normal",
            panel_centre: DVec3::new(2.5, 1.5, 0.0),
            panel_normal: DVec3::NEG_X,
            panel_half: 0.5,
            diffusor: DVec3::new(-1.5, 1.5, 0.0),
            diffusor_normal: DVec3::X,
        },
        Pane::Thin,
    );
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
    check_pane(
        PaneCase {
            name: "oblique_65deg",
            panel_centre: window_centre() + axis * 2.7,
            panel_normal: -axis,
            panel_half: 0.35,
            diffusor: window_centre() - axis * 0.3,
            diffusor_normal: axis,
        },
        Pane::Thin,
    );
}
