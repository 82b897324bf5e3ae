//! Analytic tests of the path tracer in absolute units (the render issue's (a), (b), (c)).
//! Each checks the measured mean against the closed-form answer within 1 % and within
//! 3 standard errors (the tolerance is whichever is larger: the estimate must be both
//! unbiased and precise enough for the 1 % claim to be meaningful).

mod common;
use common::*;
use glam::Vec3;
use tonemeter::render::{render, NoProgress, RenderSettings};

fn assert_close(what: &str, measured: f64, se: f64, expected: f64) {
    let tol = (0.01 * expected).max(3.0 * se);
    assert!(
        (measured - expected).abs() <= tol,
        "{what}: measured {measured:.6} ± {se:.6}, expected {expected:.6} (tol {tol:.6})"
    );
    assert!(
        3.0 * se <= 0.01 * expected.abs() + 1e-12,
        "{what}: standard error {se} too large for a 1 % check"
    );
}

#[test]
fn closed_emissive_box_renders_le_over_one_minus_rho() {
    let (rho, le) = (0.5f32, 10.0f32);
    let mut desc = scene(
        inward_box(1.0, 0),
        vec![lambert(rho, le, true)],
        vec![],
        camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 90.0),
    );
    desc.cameras[0].name = "inside".into();
    let s = RenderSettings {
        spp: 64,
        width: 32,
        height: 32,
        max_depth: 1000,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = region_mean(&out.image, 0, 0, 32, 32);
    assert_close("closed box", m, se, (le / (1.0 - rho)) as f64);
}

#[test]
fn lambertian_plane_under_point_light() {
    let (rho, intensity, height) = (0.6f32, 100.0f32, 2.0f32);
    let light = point_light(Vec3::new(0.0, height, 0.0), intensity);
    // Camera straight above, off to the side of the light so it does not block; a narrow view
    // of the point below the light, where cos θ = 1 and d = height.
    let cam = camera(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 0.0), 1.0);
    let desc = scene(
        vec![floor_plane(10.0, 0)],
        vec![lambert(rho, 0.0, false)],
        vec![light],
        cam,
    );
    let s = RenderSettings {
        spp: 4,
        width: 8,
        height: 8,
        max_depth: 4,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = region_mean(&out.image, 3, 3, 5, 5);
    let expected = rho as f64 * intensity as f64 / (std::f64::consts::PI * (height as f64).powi(2));
    assert_close("point light at normal incidence", m, se, expected);

    // Oblique: a view of the point x = 2 m off-axis: cos θ = h/d, d² = h² + x².
    let x = 2.0f32;
    let cam = camera(Vec3::new(x, 0.5, 0.0), Vec3::new(x, 0.0, 0.0), 1.0);
    let desc = scene(
        vec![floor_plane(10.0, 0)],
        vec![lambert(rho, 0.0, false)],
        vec![point_light(Vec3::new(0.0, height, 0.0), intensity)],
        cam,
    );
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = region_mean(&out.image, 3, 3, 5, 5);
    let d2 = (height * height + x * x) as f64;
    let expected =
        rho as f64 * intensity as f64 * (height as f64 / d2.sqrt()) / (std::f64::consts::PI * d2);
    assert_close("point light oblique", m, se, expected);
}

#[test]
fn up_facing_plane_under_uniform_sky() {
    let (rho, ls) = (0.7f32, 1000.0f32);
    let cam = camera(Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO, 10.0);
    let mut desc = scene(
        vec![floor_plane(5.0, 0)],
        vec![lambert(rho, 0.0, false)],
        vec![],
        cam,
    );
    desc.sky_cd_m2 = Some([ls; 3]);
    let s = RenderSettings {
        spp: 256,
        width: 16,
        height: 16,
        max_depth: 4,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = region_mean(&out.image, 0, 0, 16, 16);
    assert_close("plane under sky", m, se, (rho * ls) as f64);
}

#[test]
fn same_pixels_with_one_and_two_threads() {
    let cam = camera(Vec3::new(0.0, 0.0, 0.9), Vec3::new(0.0, 0.0, -1.0), 70.0);
    let mut meshes = inward_box(1.0, 0);
    meshes.push(quad(
        "lamp",
        Vec3::new(-0.3, 0.99, -0.3),
        Vec3::new(0.3, 0.99, -0.3),
        Vec3::new(0.3, 0.99, 0.3),
        Vec3::new(-0.3, 0.99, 0.3),
        1,
    ));
    let mut lamp = lambert(0.0, 50.0, false);
    lamp.name = "lamp".into();
    let desc = scene(
        meshes,
        vec![lambert(0.6, 0.0, false), lamp],
        vec![point_light(Vec3::new(0.5, 0.5, 0.0), 3.0)],
        cam,
    );
    let base = RenderSettings {
        spp: 8,
        width: 40,
        height: 30,
        max_depth: 8,
        ..RenderSettings::default()
    };
    let (one, two) = render_one_and_two_threads(&desc, &[], &base);
    let bits = |o: &tonemeter::render::RenderOutput| {
        o.image
            .rgb
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.image.variance, two.image.variance);
    assert!(
        one.image.rgb.iter().any(|p| p[0] > 0.0),
        "image should not be black"
    );
}
