//! The batched executor against the reference: every camera sample and every diffusor
//! sample of real scenes (the default scene with every kind of light and surface detail,
//! the staircase), once one path at a time ([`PathIntegrator`]) and once in batches of
//! several sizes, must give the same bits, ray counts and emitter flags.

use super::*;
use crate::accel::Accel;
use crate::render::camera::PinholeCamera;
use crate::render::sampler::Stream;
use crate::scene::{self, Light, SceneDesc};
use glam::Vec3;
use std::path::Path as FsPath;

/// Every camera sample of a small image, once through `camera_sample` one by one and
/// once through batches of `batch` samples: the same bits, ray counts and emitter flags.
fn assert_batches_match(desc: &SceneDesc, max_depth: u32, batch: usize) {
    with_integrator(desc, max_depth, |integ| {
        camera_batches_match(desc, integ, batch)
    });
}

/// `f` with the path tracer of `desc` (roulette from depth 3).
fn with_integrator(desc: &SceneDesc, max_depth: u32, f: impl FnOnce(&PathIntegrator)) {
    let accel = Accel::build(desc, 1).expect("accel");
    let (lo, hi) = crate::render::camera::bounds(desc);
    let integ = PathIntegrator {
        accel: &accel,
        stages: Stages::new(desc, ((hi - lo).length() * 0.5).max(1e-3), max_depth, 3),
    };
    f(&integ);
}

fn camera_batches_match(desc: &SceneDesc, integ: &PathIntegrator, batch: usize) {
    let max_depth = integ.stages.max_depth;
    let cam = desc
        .cameras
        .first()
        .cloned()
        .unwrap_or_else(|| crate::render::framing::camera(desc));
    let (w, h, spp) = (24u32, 18u32, 3u64);
    let cam = PinholeCamera::new(&cam, w, h);
    let start = |j: u64| {
        let pixel = j / spp;
        let mut s = Sampler::new(7, Stream::Pixel(pixel), j % spp);
        let (jx, jy) = s.next_2d();
        let (x, y) = ((pixel % w as u64) as f32, (pixel / w as u64) as f32);
        (cam.direction(x + jx, y + jy), s)
    };
    let n = w as u64 * h as u64 * spp;
    let (mut starts, mut out, mut exec) = (Vec::new(), Vec::new(), Batch::default());
    let (mut bounced, mut lit) = (0, 0);
    for first in (0..n).step_by(batch) {
        let last = (first + batch as u64).min(n);
        starts.extend((first..last).map(start));
        exec.camera(integ, cam.origin(), &mut starts, &mut out);
        assert_eq!(out.len() as u64, last - first);
        for (got, j) in out.iter().zip(first..last) {
            let (dir, mut sampler) = start(j);
            let want = integ.camera_sample(cam.origin(), dir, &mut sampler);
            let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
            assert_eq!(
                (bits(got.radiance), got.rays, got.first_hit_emissive),
                (bits(want.radiance), want.rays, want.first_hit_emissive),
                "{}: sample {j}, max depth {max_depth}, batch {batch}",
                desc.source.display()
            );
            bounced += (want.rays > 2) as u32;
            lit += (want.radiance.max_element() > 0.0) as u32;
        }
    }
    // The comparison means something only if paths went on and found light (with one
    // segment, only emitters seen directly are lit, and the default scene shows none).
    if max_depth > 2 {
        assert!(bounced as u64 > n / 4, "{bounced} of {n} paths bounced");
    }
    if max_depth > 1 {
        assert!(lit as u64 > n / 8, "{lit} of {n} samples found light");
    }
}

/// Irradiance samples at each of the scene's diffusors, once through
/// `irradiance_sample` one by one and once through `Batch::irradiance` (in calls of
/// `per_call` samples, which it splits into batches): the same bits and ray counts.
fn assert_irradiance_batches_match(desc: &SceneDesc, max_depth: u32, per_call: usize) {
    with_integrator(desc, max_depth, |integ| {
        irradiance_batches_match(desc, integ, per_call)
    });
}

fn irradiance_batches_match(desc: &SceneDesc, integ: &PathIntegrator, per_call: usize) {
    let max_depth = integ.stages.max_depth;
    assert!(!desc.diffusors.is_empty(), "{}", desc.source.display());
    let n_samples = 150u64;
    let (mut samplers, mut out, mut exec) = (Vec::new(), Vec::new(), Batch::default());
    let (mut bounced, mut lit) = (0, 0);
    for (index, d) in desc.diffusors.iter().enumerate() {
        let (p, n) = (Vec3A::from(d.position), Vec3A::from(d.normal).normalize());
        let sampler = |k: u64| Sampler::new(11, Stream::Diffusor(index as u64), k);
        for first in (0..n_samples).step_by(per_call) {
            let last = (first + per_call as u64).min(n_samples);
            samplers.extend((first..last).map(sampler));
            exec.irradiance(integ, p, n, &mut samplers, &mut out);
            assert!(samplers.is_empty());
            assert_eq!(out.len() as u64, last - first);
            for (&(got_e, got_rays), k) in out.iter().zip(first..last) {
                let (want_e, want_rays) = integ.irradiance_sample(p, n, &mut sampler(k));
                let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
                assert_eq!(
                    (bits(got_e), got_rays),
                    (bits(want_e), want_rays),
                    "{}: diffusor {index}, sample {k}, max depth {max_depth}, {per_call} a call",
                    desc.source.display()
                );
                bounced += (want_rays > 2) as u64;
                lit += (want_e.max_element() > 0.0) as u64;
            }
        }
    }
    let total = n_samples * desc.diffusors.len() as u64;
    if max_depth > 2 {
        assert!(bounced > total / 4, "{bounced} of {total} samples bounced");
    }
    // A diffusor is a vertex at depth 1: with one segment it receives nothing.
    if max_depth > 1 {
        assert!(lit > total / 8, "{lit} of {total} samples found light");
    } else {
        assert_eq!(lit, 0, "one segment: no light");
    }
}

#[test]
fn irradiance_batches_equal_one_sample_at_a_time() {
    let mut default = load("scenes/default.gltf");
    for (depth, per_call) in [(1, 64), (2, 5), (8, 1), (8, 64), (8, 150)] {
        assert_irradiance_batches_match(&default, depth, per_call);
    }
    default.sky_cd_m2 = Some([300.0, 320.0, 400.0]);
    let (lo, hi) = crate::render::camera::bounds(&default);
    default.lights.push(Light::Point {
        name: "p".into(),
        position: Vec3::from((lo + hi) * 0.5),
        intensity_cd: [50.0, 40.0, 30.0],
    });
    default
        .lights
        .push(photometric_light(Vec3::from((lo + hi) * 0.5)));
    assert_irradiance_batches_match(&default, 8, 64);
    default.sky_map = Some(sky_map());
    assert_irradiance_batches_match(&default, 8, 64);
    default.sky_map = None;
    assert_irradiance_batches_match(&with_clear_sky_and_sun(default), 8, 64);
    assert_irradiance_batches_match(&with_surface_details(load("scenes/default.gltf")), 8, 64);
    assert_irradiance_batches_match(&load(STAIRCASE), 8, 100);
}

/// The default scene with every surface detail that changes what a hit computes: a
/// blended box, a masked box cut by its vertex alphas, a vertex-coloured, textured,
/// normal-mapped sphere (texture transform, clamped and mirrored sampler), a blended
/// lamp, a refracting glass sphere and a thin transmitting wall.
fn with_surface_details(mut d: SceneDesc) -> SceneDesc {
    use crate::scene::{AlphaMode, Material, Texture, TextureRef, TextureSampling, Wrap};
    let find = |d: &SceneDesc, name: &str| d.meshes.iter().position(|m| m.name == name);
    let variant = |d: &mut SceneDesc, name: &str, f: &dyn Fn(&mut Material)| {
        let mesh = find(d, name).expect(name);
        let mut m = d.materials[d.meshes[mesh].material].clone();
        f(&mut m);
        d.materials.push(m);
        d.meshes[mesh].material = d.materials.len() - 1;
        mesh
    };
    d.textures.push(Texture {
        name: "normals".into(),
        width: 2,
        height: 2,
        rgba8: vec![
            [200, 90, 230, 255],
            [128, 128, 255, 255],
            [60, 160, 220, 255],
            [128, 200, 200, 90],
        ],
    });
    let t = d.textures.len() - 1;
    let reference = TextureRef {
        texture: t,
        sampling: TextureSampling {
            wrap_s: Wrap::ClampToEdge,
            wrap_t: Wrap::MirroredRepeat,
            nearest: false,
        },
        transform: Some(glam::Affine2::from_scale_angle_translation(
            glam::Vec2::new(2.0, 0.5),
            0.3,
            glam::Vec2::new(0.1, 0.2),
        )),
    };
    variant(&mut d, "tall_box", &|m| {
        m.alpha_mode = AlphaMode::Blend;
        m.alpha = 0.5;
    });
    let short = variant(&mut d, "short_box", &|m| {
        m.alpha_mode = AlphaMode::Mask(0.5)
    });
    let m = &mut d.meshes[short];
    m.colors = Some(
        (0..m.positions.len())
            .map(|i| [1.0, 0.8, 0.6, (i % 2) as f32])
            .collect(),
    );
    let sphere = variant(&mut d, "matte_sphere", &|m| {
        m.normal_texture = Some(reference);
        m.normal_scale = 0.7;
        m.base_color_texture = Some(reference);
    });
    let m = &mut d.meshes[sphere];
    let p = m.positions.clone();
    m.uvs = Some(
        p.iter()
            .map(|p| glam::Vec2::new(p.x * 3.0, p.z * 3.0))
            .collect(),
    );
    m.colors = Some(
        p.iter()
            .map(|p| [p.x.fract().abs(), p.y.fract().abs(), 0.5, 1.0])
            .collect(),
    );
    m.tangents = Some(vec![[1.0, 0.0, 0.0, 1.0]; p.len()]);
    variant(&mut d, "ceiling_light", &|m| {
        m.alpha_mode = AlphaMode::Blend;
        m.alpha = 0.7;
    });
    // A glass sphere that refracts (a volume), and a thin, rough transmitting wall.
    variant(&mut d, "glossy_sphere", &|m| {
        m.transmission = 1.0;
        m.thin_walled = false;
        m.roughness = 0.1;
        m.metallic = 0.0;
    });
    variant(&mut d, "wall_left", &|m| {
        m.transmission = 0.6;
        m.roughness = 0.4;
    });
    d
}

/// `d` under a CIE clear sky (type 12) with the sun 40° high in the south-west.
fn with_clear_sky_and_sun(mut d: SceneDesc) -> SceneDesc {
    let to_sun = Vec3::new(-0.54, 0.643, 0.54).normalize();
    d.sky_cd_m2 = Some([300.0, 320.0, 360.0]);
    d.sky_model = crate::scene::SkyModel::CieGeneral {
        sky_type: 12,
        sun: to_sun.to_array(),
    };
    d.lights.push(Light::Sun {
        name: "sun".into(),
        to_sun,
        normal_illuminance_lux: [2000.0; 3],
    });
    d
}

/// A 16 × 8 sky map with a bright patch over a varying rest, turned 30° about +Y.
fn sky_map() -> std::sync::Arc<crate::scene::envmap::EnvMap> {
    let texels = (0..16 * 8)
        .map(|i| {
            let (c, r) = (i % 16, i / 16);
            let l = if (c, r) == (5, 2) {
                5e4
            } else {
                50.0 + 20.0 * (c + 3 * r) as f32
            };
            [l, 0.9 * l, 1.1 * l]
        })
        .collect();
    std::sync::Arc::new(crate::scene::envmap::EnvMap::new(
        "test.exr".into(),
        "OpenEXR",
        16,
        8,
        texels,
        30.0,
    ))
}

/// Textured, large: the real staircase scene kept beside the repository.
const STAIRCASE: &str = "../shared/scenes/staircase/staircase.glb";

/// A photometric light at `at`, pointing down, with an asymmetric table (C 0–360°, γ 0–180°).
fn photometric_light(at: Vec3) -> Light {
    use crate::scene::photometry::{Distribution, Symmetry};
    let gamma: Vec<f64> = (0..=36).map(|k| k as f64 * 5.0).collect();
    let c: Vec<f64> = (0..=24).map(|k| k as f64 * 15.0).collect();
    let rows: Vec<Vec<f64>> = c
        .iter()
        .map(|&c| {
            gamma
                .iter()
                .map(|&g: &f64| 40.0 + 30.0 * g.to_radians().cos() + 0.1 * c * g.to_radians().sin())
                .collect()
        })
        .collect();
    let rows: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
    Light::Photometric {
        name: "ies".into(),
        position: at + Vec3::new(0.1, 0.2, -0.1),
        frame: [Vec3::X, Vec3::NEG_Z, Vec3::Y],
        scale: [1.1, 1.0, 0.8],
        distribution: std::sync::Arc::new(Distribution::new(
            &gamma,
            &c,
            &rows,
            Symmetry::None,
            "test".into(),
            None,
        )),
        file: "test.ies".into(),
        attached_to: "point",
    }
}

/// A scene file (path relative to the crate root), loaded as a user's file is.
fn load(rel: &str) -> SceneDesc {
    scene::load(&FsPath::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect(rel)
}

#[test]
fn batches_equal_one_path_at_a_time() {
    let mut default = load("scenes/default.gltf");
    for (depth, batch) in [(1, 64), (2, 5), (8, 1), (8, 7), (8, 64), (8, 100)] {
        assert_batches_match(&default, depth, batch);
    }
    // Every other kind of light: sky (escaped paths), point, spot, directional.
    default.sky_cd_m2 = Some([300.0, 320.0, 400.0]);
    let (lo, hi) = crate::render::camera::bounds(&default);
    let centre = Vec3::from((lo + hi) * 0.5);
    default.lights.extend([
        Light::Point {
            name: "p".into(),
            position: centre,
            intensity_cd: [50.0, 40.0, 30.0],
        },
        Light::Spot {
            name: "s".into(),
            position: centre,
            direction: Vec3::NEG_Y,
            intensity_cd: [80.0; 3],
            inner_cone_rad: 0.3,
            outer_cone_rad: 0.6,
        },
        Light::Directional {
            name: "d".into(),
            direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
            illuminance_lux: [1000.0; 3],
        },
        photometric_light(centre),
    ]);
    assert_batches_match(&default, 8, 64);
    // The sky as an environment map (importance-sampled, MIS on escaped paths).
    default.sky_map = Some(sky_map());
    assert_batches_match(&default, 8, 64);
    // A CIE clear sky (sampled by its luminance) and the sun.
    default.sky_map = None;
    assert_batches_match(&with_clear_sky_and_sun(default), 8, 64);
    assert_batches_match(&with_surface_details(load("scenes/default.gltf")), 8, 64);
    assert_batches_match(&load(STAIRCASE), 8, 64);
}
