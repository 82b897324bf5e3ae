//! Analytic tests of the path tracer in absolute units (the render issue's (a), (b), (c)),
//! each scene written as a glTF file and loaded through the loader. Each checks the measured
//! mean against the closed-form answer within 1 % and within 3 standard errors (the
//! tolerance is whichever is larger: the estimate must be both unbiased and precise enough
//! for the 1 % claim to be meaningful).

use crate::common;
use common::*;
use glam::DVec3;
use tonemeter::render::{render, NoProgress, RenderSettings};

#[test]
fn closed_emissive_box_renders_le_over_one_minus_rho() {
    let (rho, le) = (0.5, 10.0);
    let desc = closed_emissive_box(rho, le).load_clean("analytic-box");
    let s = RenderSettings {
        spp: 64,
        width: 32,
        height: 32,
        max_depth: 1000,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = image_mean(&out.image);
    assert_close("closed box", m, se, le / (1.0 - rho), 0.01);
}

/// A Lambertian plane of albedo `rho` (half-size 10 m) under a point light, seen by a
/// narrow camera from `eye` straight down at `target`.
fn plane_under_point_light(
    rho: f64,
    light: [f64; 3],
    cd: f64,
    eye: [f64; 3],
    target: [f64; 3],
) -> f64 {
    let mut g = Gltf::default();
    let floor = g.material(&Pbr::lambert("floor", rho));
    g.floor_plane(10.0, floor);
    g.point_light("point", light, cd);
    g.camera("narrow", &View::look_at(eye, target, 1.0));
    let desc = g.load_clean("analytic-plane");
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
    let what = format!("point light, view of {target:?}");
    let x = target[0] - light[0];
    let (h, d2) = (light[1], light[1] * light[1] + x * x);
    let expected = rho * cd * (h / d2.sqrt()) / (std::f64::consts::PI * d2);
    assert_close(&what, m, se, expected, 0.01);
    m
}

#[test]
fn lambertian_plane_under_point_light() {
    let (rho, intensity, height) = (0.6, 100.0, 2.0);
    // Camera straight above, off to the side of the light so it does not block; a narrow view
    // of the point below the light, where cos θ = 1 and d = height.
    plane_under_point_light(
        rho,
        [0.0, height, 0.0],
        intensity,
        [0.0, 1.0, 0.0],
        [0.0; 3],
    );
    // Oblique: a view of the point x = 2 m off-axis: cos θ = h/d, d² = h² + x².
    plane_under_point_light(
        rho,
        [0.0, height, 0.0],
        intensity,
        [2.0, 0.5, 0.0],
        [2.0, 0.0, 0.0],
    );
}

#[test]
fn up_facing_plane_under_uniform_sky() {
    let (rho, ls) = (0.7, 1000.0);
    let mut g = Gltf::default();
    let floor = g.material(&Pbr::lambert("floor", rho));
    g.floor_plane(5.0, floor);
    g.sky(ls);
    g.camera("down", &View::look_at([0.0, 1.0, 0.0], [0.0; 3], 10.0));
    let desc = g.load_clean("analytic-sky");
    let s = RenderSettings {
        spp: 256,
        width: 16,
        height: 16,
        max_depth: 4,
        threads: 2,
        ..RenderSettings::default()
    };
    let out = render(&desc, &[], &s, &NoProgress).unwrap();
    let (m, se) = image_mean(&out.image);
    assert_close("plane under sky", m, se, rho * ls, 0.01);
}

#[test]
fn same_pixels_with_one_and_two_threads() {
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::lambert("wall", 0.6));
    let lamp = g.material(&Pbr::emissive_lambert("lamp", 0.0, 50.0, false));
    g.inward_box([-1.0; 3], [1.0; 3], wall);
    g.quad(
        "lamp",
        quad_facing(DVec3::new(0.0, 0.99, 0.0), DVec3::NEG_Y, DVec3::X, 0.3, 0.3),
        lamp,
    );
    g.point_light("point", [0.5, 0.5, 0.0], 3.0);
    g.camera("c", &View::look_at([0.0, 0.0, 0.9], [0.0, 0.0, -1.0], 70.0));
    let desc = g.load_clean("analytic-threads");
    let base = RenderSettings {
        spp: 8,
        width: 40,
        height: 30,
        max_depth: 8,
        ..RenderSettings::default()
    };
    let (one, two) = render_one_and_two_threads(&desc, &base);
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
