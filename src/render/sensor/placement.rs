//! Where the diffusors of a render are: the scene file's, the caller's and the automatic
//! grid's, checked for finite positions and normals, and each one's placement judged (a
//! warning when it faces into a surface or sits inside an object).

use glam::Vec3A;

use crate::accel::{Accel, RayQuery};
use crate::render::camera::PinholeCamera;
use crate::render::path::PathIntegrator;
use crate::render::sampler::{Sampler, Stream};
use crate::render::sampling::{cosine_hemisphere, Frame};
use crate::render::vertex::ray_epsilon;
use crate::scene::{Diffusor, DiffusorSource, SceneDesc};

/// The diffusors of a render, in order: the scene file's, `extra` (e.g. the command
/// line's), then with `auto = Some(n)` an n×n grid at the camera's first hits
/// ([`auto_grid`]) on a `width × height` image. An error names the first whose position or
/// normal is not finite, or whose normal is zero.
pub(crate) fn diffusors<Q: RayQuery>(
    desc: &SceneDesc,
    extra: &[Diffusor],
    auto: Option<u32>,
    integ: &PathIntegrator<Q>,
    cam: &PinholeCamera,
    (width, height): (u32, u32),
) -> crate::Result<Vec<Diffusor>> {
    let mut diffusors: Vec<Diffusor> = desc.diffusors.iter().chain(extra).cloned().collect();
    if let Some(n) = auto {
        diffusors.extend(auto_grid(integ, cam, n, width, height));
    }
    for d in &diffusors {
        if !(d.position.is_finite() && d.normal.is_finite() && d.normal.length() > 0.0) {
            return Err(crate::Error::Config(format!(
                "diffusor '{}': position and normal must be finite, normal non-zero",
                d.name
            )));
        }
    }
    Ok(diffusors)
}

/// The survey authors' default placement: an n×n grid through the image plane, a diffusor
/// at each first hit with the surface normal facing the camera, skipping misses and emitters.
fn auto_grid<Q: RayQuery>(
    integ: &PathIntegrator<Q>,
    cam: &PinholeCamera,
    n: u32,
    width: u32,
    height: u32,
) -> Vec<Diffusor> {
    let shading = &integ.stages.shading;
    let mut out = Vec::new();
    let org = cam.origin();
    for j in 0..n {
        for i in 0..n {
            let x = (i as f32 + 0.5) / n as f32 * width as f32;
            let y = (j as f32 + 0.5) / n as f32 * height as f32;
            let dir = cam.direction(x, y);
            // Not part of the render pass: not recorded.
            let Some(hit) = integ.accel.accel().intersect(org, dir, 0.0, f32::INFINITY) else {
                continue;
            };
            let sp = shading.surface(org, dir, &hit);
            if shading.is_emissive(&sp) {
                continue;
            }
            let ng = if sp.ng.dot(dir) < 0.0 { sp.ng } else { -sp.ng };
            let ns = if sp.ns.dot(ng) >= 0.0 { sp.ns } else { -sp.ns };
            out.push(Diffusor {
                name: format!("auto_{i}_{j}"),
                position: sp.p.into(),
                normal: ns.into(),
                source: DiffusorSource::Auto,
            });
        }
    }
    out
}

/// Rays that decide whether a diffusor sits inside geometry.
const PLACEMENT_RAYS: u64 = 64;

/// A warning when most of a diffusor's hemisphere is blocked within a tiny distance (it
/// faces into the surface it sits on, or is buried in it), or when nearly every ray hits
/// the back of a surface (it is inside a closed object). 90 % rather than 100 %: a closed
/// mesh can have small gaps; an open single-sided sheet above a diffusor (a table top)
/// covers far less of the hemisphere. `index` selects the rays' random stream.
pub(crate) fn warning(
    accel: &Accel,
    index: usize,
    d: &Diffusor,
    seed: u64,
    scene_radius: f32,
) -> Option<String> {
    let p = Vec3A::from(d.position);
    let n = Vec3A::from(d.normal).normalize_or(Vec3A::Y);
    let frame = Frame::new(n);
    let origin = p + n * ray_epsilon(p);
    let near = 1e-3 * scene_radius;
    let (mut blocked_near, mut back_faces) = (0u64, 0u64);
    for k in 0..PLACEMENT_RAYS {
        let mut s = Sampler::new(seed, Stream::DiffusorCheck(index as u64), k);
        let (u, v) = s.next_2d();
        let dir = frame.to_world(cosine_hemisphere(u, v));
        if let Some(hit) = accel.intersect(origin, dir, 0.0, f32::INFINITY) {
            blocked_near += (hit.t < near) as u64;
            back_faces += (hit.ng.dot(dir) > 0.0) as u64;
        }
    }
    if blocked_near * 2 > PLACEMENT_RAYS {
        Some(format!("{blocked_near} of {PLACEMENT_RAYS} hemisphere rays are blocked within {near:.2e} m: the diffusor faces into the surface it sits on or is buried in geometry"))
    } else if back_faces * 10 >= PLACEMENT_RAYS * 9 {
        Some(format!("{back_faces} of {PLACEMENT_RAYS} hemisphere rays hit the back of a surface: the diffusor is probably inside a closed object"))
    } else {
        None
    }
}
