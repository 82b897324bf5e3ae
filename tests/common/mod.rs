//! Scenes built in code for analytic tests (no loader involved).
#![allow(dead_code)]

use glam::{Vec3, Vec3A};
use tonemeter::render::camera::world_from_look_at;
use tonemeter::scene::{Camera, Diffusor, DiffusorSource, Light, Material, Mesh, SceneDesc};

/// A pure Lambertian (no glossy lobe) with optional emission.
pub fn lambert(albedo: f32, emission: f32, double_sided: bool) -> Material {
    Material {
        name: format!("lambert{albedo}"),
        base_color: [albedo; 3],
        specular: tonemeter::scene::Specular::NONE,
        emission_cd_m2: [emission; 3],
        double_sided,
        ..Material::default()
    }
}

/// A quad with corners a, b, c, d (counter-clockwise seen from its front).
pub fn quad(name: &str, a: Vec3, b: Vec3, c: Vec3, d: Vec3, material: usize) -> Mesh {
    Mesh {
        name: name.into(),
        positions: vec![a, b, c, d],
        normals: None,
        uvs: None,
        colors: None,
        tangents: None,
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material,
    }
}

/// A closed axis-aligned box [-h, h]³ with inward-facing walls.
pub fn inward_box(h: f32, material: usize) -> Vec<Mesh> {
    let v = |x: f32, y: f32, z: f32| Vec3::new(x * h, y * h, z * h);
    vec![
        quad(
            "floor",
            v(-1., -1., -1.),
            v(-1., -1., 1.),
            v(1., -1., 1.),
            v(1., -1., -1.),
            material,
        ),
        quad(
            "ceiling",
            v(-1., 1., -1.),
            v(1., 1., -1.),
            v(1., 1., 1.),
            v(-1., 1., 1.),
            material,
        ),
        quad(
            "back",
            v(-1., -1., -1.),
            v(1., -1., -1.),
            v(1., 1., -1.),
            v(-1., 1., -1.),
            material,
        ),
        quad(
            "front",
            v(-1., -1., 1.),
            v(-1., 1., 1.),
            v(1., 1., 1.),
            v(1., -1., 1.),
            material,
        ),
        quad(
            "left",
            v(-1., -1., -1.),
            v(-1., 1., -1.),
            v(-1., 1., 1.),
            v(-1., -1., 1.),
            material,
        ),
        quad(
            "right",
            v(1., -1., -1.),
            v(1., -1., 1.),
            v(1., 1., 1.),
            v(1., 1., -1.),
            material,
        ),
    ]
}

/// An up-facing square plane of half-size `h` at y = 0.
pub fn floor_plane(h: f32, material: usize) -> Mesh {
    quad(
        "plane",
        Vec3::new(-h, 0.0, -h),
        Vec3::new(-h, 0.0, h),
        Vec3::new(h, 0.0, h),
        Vec3::new(h, 0.0, -h),
        material,
    )
}

pub fn camera(eye: Vec3, target: Vec3, yfov_deg: f32) -> Camera {
    Camera {
        name: "test".into(),
        world_from_camera: world_from_look_at(
            eye,
            target,
            if (target - eye).cross(Vec3::Y).length() < 1e-6 {
                Vec3::Z
            } else {
                Vec3::Y
            },
        ),
        yfov_rad: yfov_deg.to_radians(),
        aspect_ratio: None,
    }
}

pub fn scene(
    meshes: Vec<Mesh>,
    materials: Vec<Material>,
    lights: Vec<Light>,
    cam: Camera,
) -> SceneDesc {
    SceneDesc {
        source: "test-scene".into(),
        meshes,
        materials,
        lights,
        cameras: vec![cam],
        ..SceneDesc::default()
    }
}

pub fn diffusor(name: &str, p: Vec3, n: Vec3) -> Diffusor {
    Diffusor {
        name: name.into(),
        position: p,
        normal: n.normalize(),
        source: DiffusorSource::Cli,
    }
}

pub fn point_light(p: Vec3, cd: f32) -> Light {
    Light::Point {
        name: "point".into(),
        position: p,
        intensity_cd: [cd; 3],
    }
}

/// Mean and standard error of the luminance over a pixel rectangle, from the per-pixel
/// variance channel.
pub fn region_mean(
    img: &tonemeter::image::RadianceImage,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
) -> (f64, f64) {
    let var = img.variance.as_ref().expect("variance channel");
    let (mut s, mut v, mut n) = (0.0f64, 0.0f64, 0usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * img.width + x;
            s += tonemeter::color::luminance(img.rgb[i]) as f64;
            v += var[i] as f64;
            n += 1;
        }
    }
    (s / n as f64, (v).sqrt() / n as f64)
}

pub fn vec3a(v: Vec3) -> Vec3A {
    Vec3A::from(v)
}

/// Render the same scene with 1 and with 2 threads (for determinism tests).
pub fn render_one_and_two_threads(
    desc: &SceneDesc,
    diffusors: &[Diffusor],
    base: &tonemeter::render::RenderSettings,
) -> (
    tonemeter::render::RenderOutput,
    tonemeter::render::RenderOutput,
) {
    let with = |threads| {
        let s = tonemeter::render::RenderSettings {
            threads,
            ..base.clone()
        };
        tonemeter::render::render(desc, diffusors, &s, &tonemeter::render::NoProgress).unwrap()
    };
    (with(1), with(2))
}
