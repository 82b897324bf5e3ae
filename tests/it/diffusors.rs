//! Virtual diffusors with analytic answers (the diffusor issue), through the public API:
//! each scene, its diffusors included, is written as a glTF file and loaded through the
//! loader. Tolerances: within 1 % and 3 standard errors of the closed form, as in
//! tests/it/analytic.rs.

use crate::common;
use common::*;
use glam::DVec3;
use std::f64::consts::PI;
use tonemeter::render::{render, NoProgress, RenderOutput, RenderSettings};

fn settings() -> RenderSettings {
    RenderSettings {
        spp: 1,
        width: 8,
        height: 8,
        max_depth: 64,
        threads: 2,
        diffusor_spp: 16384,
        ..RenderSettings::default()
    }
}

fn check(name: &str, e: f64, se: f64, expected: f64) {
    let tol = (0.01 * expected).max(3.0 * se);
    assert!(
        (e - expected).abs() <= tol,
        "{name}: E = {e:.6} ± {se:.6} lux, expected {expected:.6} lux"
    );
}

/// Write and load `g` as `diffusors-NAME.gltf` and render it with `s`.
fn render_file(g: &Gltf, name: &str, s: &RenderSettings) -> RenderOutput {
    let desc = g.load_clean(&format!("diffusors-{name}"));
    render(&desc, &[], s, &NoProgress).unwrap()
}

/// A black 0.2 m square far from the diffusors (geometry for the accelerator, no light
/// reflected towards them) and a camera looking at it.
fn almost_empty_scene() -> Gltf {
    let mut g = Gltf::default();
    let black = g.material(&Pbr::lambert("black", 0.0));
    g.floor_plane(0.1, black);
    g.camera("c", &View::look_at([0.0, 5.0, 5.0], [0.0; 3], 40.0));
    g
}

#[test]
fn point_light_gives_i_cos_over_d2() {
    let (i, h, x) = (250.0, 2.0, 1.5);
    // No geometry but a tiny black square, so the reading is direct light only.
    let mut g = almost_empty_scene();
    g.point_light("point", [0.0, h, 0.0], i);
    g.diffusor("below", [0.0, 0.5, 0.0], [0.0, 1.0, 0.0]);
    g.diffusor("oblique", [x, 0.5, 0.0], [0.0, 1.0, 0.0]);
    g.diffusor("tilted", [x, 0.5, 0.0], [-1.0, 1.0, 0.0]);
    let out = render_file(&g, "point", &settings());
    let dh = h - 0.5;
    check(
        "below",
        out.diffusors[0].illuminance_lux,
        out.diffusors[0].std_error_lux,
        i / (dh * dh),
    );
    let d2 = dh * dh + x * x;
    check(
        "oblique",
        out.diffusors[1].illuminance_lux,
        out.diffusors[1].std_error_lux,
        i * (dh / d2.sqrt()) / d2,
    );
    let to_light = DVec3::new(-x, dh, 0.0).normalize();
    let cos_t = to_light.dot(DVec3::new(-1.0, 1.0, 0.0).normalize());
    check(
        "tilted",
        out.diffusors[2].illuminance_lux,
        out.diffusors[2].std_error_lux,
        i * cos_t / d2,
    );
    assert!(
        (out.diffusors[2].irradiance_rgb[0] - out.diffusors[2].illuminance_lux).abs()
            < 1e-6 * out.diffusors[2].illuminance_lux,
        "white light: RGB irradiance equals E"
    );
}

#[test]
fn uniform_sky_gives_pi_ls() {
    let ls = 500.0;
    let mut g = Gltf::default();
    let floor = g.material(&Pbr::lambert("floor", 0.5));
    g.floor_plane(5.0, floor);
    g.sky(ls);
    g.camera("c", &View::look_at([0.0, 3.0, 3.0], [0.0; 3], 40.0));
    g.diffusor("up", [0.0; 3], [0.0, 1.0, 0.0]);
    let out = render_file(&g, "sky", &settings());
    let r = &out.diffusors[0];
    check("sky", r.illuminance_lux, r.std_error_lux, PI * ls);
    assert!(
        r.warning.is_none(),
        "on-surface placement is offset, not blocked: {:?}",
        r.warning
    );
}

#[test]
fn inside_closed_emissive_box() {
    let (rho, le) = (0.5, 10.0);
    let mut g = closed_emissive_box(rho, le);
    g.diffusor("centre", [0.0; 3], [0.3, 1.0, -0.2]);
    g.diffusor("on_floor", [0.2, -1.0, 0.1], [0.0, 1.0, 0.0]);
    let out = render_file(&g, "box", &settings());
    assert_eq!(out.diffusors.len(), 2);
    for r in &out.diffusors {
        check(
            &r.name,
            r.illuminance_lux,
            r.std_error_lux,
            PI * le / (1.0 - rho),
        );
    }
}

#[test]
fn spot_light_outside_its_cone_gives_zero() {
    let mut g = almost_empty_scene();
    g.spot_light("spot", [0.0, 3.0, 0.0], [0.0, -1.0, 0.0], 1000.0, 0.2, 0.3);
    g.diffusor("inside", [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]);
    g.diffusor("outside", [3.0, 1.0, 0.0], [0.0, 1.0, 0.0]);
    let out = render_file(&g, "spot", &settings());
    check(
        "inside cone",
        out.diffusors[0].illuminance_lux,
        out.diffusors[0].std_error_lux,
        1000.0 / 4.0,
    );
    assert_eq!(out.diffusors[1].illuminance_lux, 0.0);
}

#[test]
fn facing_away_from_the_only_light_gets_only_indirect_light() {
    // A point light above a grey floor; a diffusor facing down sees only the floor's
    // reflection. Floor irradiance at distance r from the foot point: I·h/(h²+r²)^1.5;
    // a down-facing receiver at height z over an infinite Lambertian floor of albedo ρ
    // receives ∫ (ρ E_floor/π) cos dω, which is strictly between 0 and ρ·E_floor(0).
    let (rho, i, h) = (0.5, 100.0, 2.0);
    let mut g = Gltf::default();
    let floor = g.material(&Pbr::lambert("floor", rho));
    g.floor_plane(50.0, floor);
    g.point_light("point", [0.0, h, 0.0], i);
    g.camera("c", &View::look_at([0.0, 5.0, 5.0], [0.0; 3], 40.0));
    g.diffusor("down", [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]);
    g.diffusor("up", [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]);
    let out = render_file(&g, "floor", &settings());
    let (down, up) = (&out.diffusors[0], &out.diffusors[1]);
    let e_floor = i / (h * h);
    assert!(
        down.illuminance_lux > 10.0 * down.std_error_lux,
        "indirect light must be measurable: {down:?}"
    );
    assert!(down.illuminance_lux < rho * e_floor, "{down:?}");
    // Numerical reference: integrate the floor's radiance over the lower hemisphere.
    let z = 1.0f64;
    let mut e_ref = 0.0;
    let n = 4000;
    for k in 0..n {
        let r = (k as f64 + 0.5) / n as f64 * 200.0;
        let dr = 200.0 / n as f64;
        let e_at = i * h / (h * h + r * r).powf(1.5);
        let l = rho * e_at / PI;
        // dω·cos for a ring of radius r seen from height z: cos²·… = z²/(z²+r²)² · 2πr dr
        e_ref += l * z * z / (z * z + r * r).powi(2) * 2.0 * PI * r * dr;
    }
    check(
        "down (indirect only)",
        down.illuminance_lux,
        down.std_error_lux,
        e_ref,
    );
    check(
        "up (direct)",
        up.illuminance_lux,
        up.std_error_lux,
        i / ((h - 1.0) * (h - 1.0)),
    );
}

/// A grey room lit by a point light, with `diffusors` on its floor (or none).
fn room_with_floor_diffusors(diffusors: usize) -> Gltf {
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::lambert("wall", 0.5));
    g.inward_box([-1.0; 3], [1.0; 3], wall);
    g.point_light("point", [0.2, 0.5, 0.1], 5.0);
    g.camera("c", &View::look_at([0.0, 0.0, 0.9], [0.0, 0.0, -1.0], 70.0));
    for k in 0..diffusors {
        g.diffusor(
            &format!("d{k}"),
            [-0.8 + 0.4 * k as f64, -0.999, 0.0],
            [0.0, 1.0, 0.0],
        );
    }
    g
}

#[test]
fn readings_identical_with_one_and_two_threads_and_image_unchanged() {
    let desc = room_with_floor_diffusors(5).load_clean("diffusors-threads-with");
    let base = RenderSettings {
        spp: 4,
        width: 24,
        height: 16,
        max_depth: 8,
        diffusor_spp: 2048,
        ..RenderSettings::default()
    };
    let (one, two) = render_one_and_two_threads(&desc, &base);
    assert_eq!(one.diffusors.len(), 5);
    assert_eq!(one.diffusors, two.diffusors);
    let none = render(
        &room_with_floor_diffusors(0).load_clean("diffusors-threads-without"),
        &[],
        &RenderSettings { threads: 2, ..base },
        &NoProgress,
    )
    .unwrap();
    assert_eq!(
        one.image.rgb, none.image.rgb,
        "diffusors must not change the image"
    );
}

#[test]
fn diffusors_inside_objects_or_facing_into_surfaces_are_flagged() {
    // A room with a small closed box (outward-facing walls) inside it.
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::lambert("wall", 0.5));
    g.inward_box([-1.0; 3], [1.0; 3], wall);
    for (name, mut quad) in inward_box([-0.1; 3], [0.1; 3]) {
        quad.reverse();
        g.quad(&format!("small_{name}"), quad, wall);
    }
    g.point_light("point", [0.5, 0.5, 0.5], 5.0);
    g.camera("c", &View::look_at([0.0, 0.0, 0.9], [0.0, 0.0, -1.0], 70.0));
    g.diffusor("buried", [0.0; 3], [0.0, 1.0, 0.0]);
    g.diffusor("facing_floor", [0.5, -0.999, 0.0], [0.0, -1.0, 0.0]);
    g.diffusor("free", [0.5, 0.0, 0.0], [0.0, 1.0, 0.0]);
    g.diffusor("on_floor", [0.5, -1.0, 0.3], [0.0, 1.0, 0.0]);
    let out = render_file(
        &g,
        "flagged",
        &RenderSettings {
            diffusor_spp: 256,
            ..settings()
        },
    );
    let w = |i: usize| out.diffusors[i].warning.clone().unwrap_or_default();
    assert!(
        w(0).contains("inside a closed object"),
        "buried: {:?}",
        w(0)
    );
    assert!(w(1).contains("faces into"), "facing floor: {:?}", w(1));
    assert!(out.diffusors[2].warning.is_none() && out.diffusors[3].warning.is_none());
    assert!(
        out.warnings.iter().any(|m| m.contains("buried")),
        "warnings reach the report: {:?}",
        out.warnings
    );
    // A diffusor exactly on the floor is offset along its normal, so it sees the light.
    assert!(out.diffusors[3].illuminance_lux > 0.0);
}
