//! Virtual diffusors with analytic answers (the diffusor issue), through the public API.
//! Tolerances: within 1 % and 3 standard errors of the closed form, as in tests/analytic.rs.

mod common;
use common::*;
use glam::Vec3;
use tonemeter::render::{render, NoProgress, RenderSettings};
use tonemeter::scene::Light;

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

#[test]
fn point_light_gives_i_cos_over_d2() {
    let (i, h, x) = (250.0f32, 2.0f32, 1.5f32);
    // A floor far below so there is a little indirect light from nothing: no geometry at
    // all except a tiny plane behind the camera, so the reading is direct light only.
    let desc = scene(
        vec![floor_plane(0.1, 0)],
        vec![lambert(0.0, 0.0, false)],
        vec![point_light(Vec3::new(0.0, h, 0.0), i)],
        camera(Vec3::new(0.0, 5.0, 5.0), Vec3::ZERO, 40.0),
    );
    let ds = [
        diffusor("below", Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
        diffusor("oblique", Vec3::new(x, 0.5, 0.0), Vec3::Y),
        diffusor("tilted", Vec3::new(x, 0.5, 0.0), Vec3::new(-1.0, 1.0, 0.0)),
    ];
    let out = render(&desc, &ds, &settings(), &NoProgress).unwrap();
    let dh = (h - 0.5) as f64;
    check(
        "below",
        out.diffusors[0].illuminance_lux,
        out.diffusors[0].std_error_lux,
        i as f64 / (dh * dh),
    );
    let d2 = dh * dh + (x as f64).powi(2);
    check(
        "oblique",
        out.diffusors[1].illuminance_lux,
        out.diffusors[1].std_error_lux,
        i as f64 * (dh / d2.sqrt()) / d2,
    );
    let to_light = glam::DVec3::new(-(x as f64), dh, 0.0).normalize();
    let cos_t = to_light.dot(glam::DVec3::new(-1.0, 1.0, 0.0).normalize());
    check(
        "tilted",
        out.diffusors[2].illuminance_lux,
        out.diffusors[2].std_error_lux,
        i as f64 * cos_t / d2,
    );
    assert!(
        (out.diffusors[2].irradiance_rgb[0] - out.diffusors[2].illuminance_lux).abs()
            < 1e-6 * out.diffusors[2].illuminance_lux,
        "white light: RGB irradiance equals E"
    );
}

#[test]
fn uniform_sky_gives_pi_ls() {
    let ls = 500.0f32;
    let mut desc = scene(
        vec![floor_plane(5.0, 0)],
        vec![lambert(0.5, 0.0, false)],
        vec![],
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, 40.0),
    );
    desc.sky_cd_m2 = Some([ls; 3]);
    let out = render(
        &desc,
        &[diffusor("up", Vec3::new(0.0, 0.0, 0.0), Vec3::Y)],
        &settings(),
        &NoProgress,
    )
    .unwrap();
    let r = &out.diffusors[0];
    check(
        "sky",
        r.illuminance_lux,
        r.std_error_lux,
        std::f64::consts::PI * ls as f64,
    );
    assert!(
        r.warning.is_none(),
        "on-surface placement is offset, not blocked: {:?}",
        r.warning
    );
}

#[test]
fn inside_closed_emissive_box() {
    let (rho, le) = (0.5f32, 10.0f32);
    let desc = scene(
        inward_box(1.0, 0),
        vec![lambert(rho, le, true)],
        vec![],
        camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 90.0),
    );
    let ds = [
        diffusor("centre", Vec3::ZERO, Vec3::new(0.3, 1.0, -0.2)),
        diffusor("on_floor", Vec3::new(0.2, -1.0, 0.1), Vec3::Y),
    ];
    let out = render(&desc, &ds, &settings(), &NoProgress).unwrap();
    for r in &out.diffusors {
        check(
            &r.name,
            r.illuminance_lux,
            r.std_error_lux,
            std::f64::consts::PI * (le / (1.0 - rho)) as f64,
        );
    }
}

#[test]
fn spot_light_outside_its_cone_gives_zero() {
    let spot = Light::Spot {
        name: "spot".into(),
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: Vec3::NEG_Y,
        intensity_cd: [1000.0; 3],
        inner_cone_rad: 0.2,
        outer_cone_rad: 0.3,
    };
    let desc = scene(
        vec![floor_plane(0.1, 0)],
        vec![lambert(0.0, 0.0, false)],
        vec![spot],
        camera(Vec3::new(0.0, 5.0, 5.0), Vec3::ZERO, 40.0),
    );
    let ds = [
        diffusor("inside", Vec3::new(0.0, 1.0, 0.0), Vec3::Y),
        diffusor("outside", Vec3::new(3.0, 1.0, 0.0), Vec3::Y),
    ];
    let out = render(&desc, &ds, &settings(), &NoProgress).unwrap();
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
    let (rho, i, h) = (0.5f32, 100.0f32, 2.0f32);
    let desc = scene(
        vec![floor_plane(50.0, 0)],
        vec![lambert(rho, 0.0, false)],
        vec![point_light(Vec3::new(0.0, h, 0.0), i)],
        camera(Vec3::new(0.0, 5.0, 5.0), Vec3::ZERO, 40.0),
    );
    let ds = [
        diffusor("down", Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y),
        diffusor("up", Vec3::new(0.0, 1.0, 0.0), Vec3::Y),
    ];
    let out = render(&desc, &ds, &settings(), &NoProgress).unwrap();
    let (down, up) = (&out.diffusors[0], &out.diffusors[1]);
    let e_floor = (i / (h * h)) as f64;
    assert!(
        down.illuminance_lux > 10.0 * down.std_error_lux,
        "indirect light must be measurable: {down:?}"
    );
    assert!(down.illuminance_lux < rho as f64 * e_floor, "{down:?}");
    // Numerical reference: integrate the floor's radiance over the lower hemisphere.
    let z = 1.0f64;
    let mut e_ref = 0.0;
    let n = 4000;
    for k in 0..n {
        let r = (k as f64 + 0.5) / n as f64 * 200.0;
        let dr = 200.0 / n as f64;
        let e_at = i as f64 * h as f64 / (h as f64 * h as f64 + r * r).powf(1.5);
        let l = rho as f64 * e_at / std::f64::consts::PI;
        // dω·cos for a ring of radius r seen from height z: cos²·… = z²/(z²+r²)² · 2πr dr
        e_ref += l * z * z / (z * z + r * r).powi(2) * 2.0 * std::f64::consts::PI * r * dr;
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
        i as f64 / ((h - 1.0) as f64).powi(2),
    );
}

#[test]
fn readings_identical_with_one_and_two_threads_and_image_unchanged() {
    let desc = scene(
        inward_box(1.0, 0),
        vec![lambert(0.5, 0.0, false)],
        vec![point_light(Vec3::new(0.2, 0.5, 0.1), 5.0)],
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::new(0.0, 0.0, -1.0), 70.0),
    );
    let ds: Vec<_> = (0..5)
        .map(|k| {
            diffusor(
                &format!("d{k}"),
                Vec3::new(-0.8 + 0.4 * k as f32, -0.999, 0.0),
                Vec3::Y,
            )
        })
        .collect();
    let base = RenderSettings {
        spp: 4,
        width: 24,
        height: 16,
        max_depth: 8,
        diffusor_spp: 2048,
        ..RenderSettings::default()
    };
    let (one, two) = render_one_and_two_threads(&desc, &ds, &base);
    assert_eq!(one.diffusors, two.diffusors);
    let none = render(
        &desc,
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
    let mut meshes = inward_box(1.0, 0);
    meshes.extend(inward_box(0.1, 0).into_iter().map(|mut q| {
        q.indices.iter_mut().for_each(|t| t.swap(1, 2));
        q
    }));
    let desc = scene(
        meshes,
        vec![lambert(0.5, 0.0, false)],
        vec![point_light(Vec3::new(0.5, 0.5, 0.5), 5.0)],
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::new(0.0, 0.0, -1.0), 70.0),
    );
    let ds = [
        diffusor("buried", Vec3::new(0.0, 0.0, 0.0), Vec3::Y),
        diffusor("facing_floor", Vec3::new(0.5, -0.999, 0.0), Vec3::NEG_Y),
        diffusor("free", Vec3::new(0.5, 0.0, 0.0), Vec3::Y),
        diffusor("on_floor", Vec3::new(0.5, -1.0, 0.3), Vec3::Y),
    ];
    let out = render(
        &desc,
        &ds,
        &RenderSettings {
            diffusor_spp: 256,
            ..settings()
        },
        &NoProgress,
    )
    .unwrap();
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
