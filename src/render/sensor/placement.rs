//! Where the diffusors of a render are: the scene file's, the caller's and the automatic
//! grid's, checked for finite positions and normals, and each one's placement judged (a
//! warning when it faces into a surface, sits inside an object or lies outside the scene).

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

/// Distances below this fraction of the scene's radius, and below [`NEAR_MAX_M`], count as
/// "at" the diffusor: a surface that close in front of it hides the scene.
const NEAR_FRACTION: f32 = 2e-2;

/// The most that counts as "at" the diffusor, m: about the width of a real meter's
/// diffuser (the scene's radius alone is no yardstick when a large ground plane sets it).
const NEAR_MAX_M: f32 = 0.02;

/// How far (as a fraction of the scene's radius) a diffusor may lie outside the box around
/// the geometry and the point and spot lights before it is called outside the scene.
const OUTSIDE_FRACTION: f32 = 1e-2;

/// The box a diffusor is expected in: the geometry's bounds, grown to hold the point and
/// spot lights (a floor lit by a lamp above it has a flat bounding box).
pub(crate) fn extent(desc: &SceneDesc) -> (Vec3A, Vec3A) {
    let (mut lo, mut hi) = crate::render::camera::bounds(desc);
    for l in &desc.lights {
        if let crate::scene::Light::Point { position, .. }
        | crate::scene::Light::Spot { position, .. }
        | crate::scene::Light::Photometric { position, .. } = l
        {
            lo = lo.min(Vec3A::from(*position));
            hi = hi.max(Vec3A::from(*position));
        }
    }
    (lo, hi)
}

/// Warnings about a diffusor's placement, joined by "; " (None when it looks right):
/// * it faces a surface within [`NEAR_FRACTION`] of the scene's radius (at most
///   [`NEAR_MAX_M`]) — the ray along its
///   normal hits one that close, or most of its hemisphere is blocked that close (it faces
///   into the surface it sits on or just above, or is buried in geometry);
/// * nearly every hemisphere ray hits the back of a surface (it is inside a closed
///   object): 90 % rather than 100 %, as a closed mesh can have small gaps and an open
///   single-sided sheet above a diffusor (a table top) covers far less of the hemisphere;
/// * it lies outside `extent` (see [`extent`]) by more than [`OUTSIDE_FRACTION`] of the
///   scene's radius.
///
/// `index` selects the rays' random stream.
pub(crate) fn warning(
    accel: &Accel,
    index: usize,
    d: &Diffusor,
    seed: u64,
    scene_radius: f32,
    extent: (Vec3A, Vec3A),
) -> Option<String> {
    let p = Vec3A::from(d.position);
    let n = Vec3A::from(d.normal).normalize_or(Vec3A::Y);
    let frame = Frame::new(n);
    let origin = p + n * ray_epsilon(p);
    let near = (NEAR_FRACTION * scene_radius).min(NEAR_MAX_M);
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
    let mut found = Vec::new();
    let ahead = accel.intersect(origin, n, 0.0, near).map(|h| h.t);
    if blocked_near * 2 > PLACEMENT_RAYS || ahead.is_some() {
        let along = ahead
            .map(|t| format!("a surface {t:.2e} m in front of it along its normal, "))
            .unwrap_or_default();
        found.push(format!("it faces into a surface: {along}{blocked_near} of {PLACEMENT_RAYS} hemisphere rays are blocked within {near:.2e} m (it faces into the surface it sits on or just above, or is buried in geometry; check the direction of its normal)"));
    } else if back_faces * 10 >= PLACEMENT_RAYS * 9 {
        found.push(format!("{back_faces} of {PLACEMENT_RAYS} hemisphere rays hit the back of a surface: the diffusor is probably inside a closed object"));
    }
    let (lo, hi) = extent;
    let outside = (lo - p).max(p - hi).max(Vec3A::ZERO).length();
    if outside > OUTSIDE_FRACTION * scene_radius {
        found.push(format!(
            "it lies {outside:.3} m outside the scene: the box around its geometry and lights spans ({:.3}, {:.3}, {:.3}) to ({:.3}, {:.3}, {:.3}) m, the diffusor is at ({:.3}, {:.3}, {:.3}) m",
            lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, p.x, p.y, p.z
        ));
    }
    (!found.is_empty()).then(|| found.join("; "))
}
