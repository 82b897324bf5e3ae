//! The automatic camera of a scene file without one (Blender's glTF exporter leaves cameras
//! out by default).
//!
//! The rule: the camera looks at the centre of the geometry's bounding box from one of the
//! eight directions (±1, ±1, ±1)/√3 — the diagonals of a cube around the centre, so that no
//! plane through the centre aligned with the axes (a floor, a wall) is seen edge-on — at the
//! distance where the bounding sphere fits the 40° vertical field of view. Of the eight it
//! takes the one that sees the most lit surface: each triangle counts with its area times
//! the cosine at which the camera sees the side of it that faces a light (a side faces a
//! point or spot light whose position lies in front of it and, for a spot, whose cone
//! contains it; a directional light shining onto it; an emissive triangle's centre in front
//! of it; the sky lights both sides). Occlusion is not considered. Ties go to the earlier
//! direction, and the four from above (+Y, glTF's up) come first.

use glam::Vec3;

use crate::scene::{Camera, Light, SceneDesc};

use super::camera::{bounds, world_from_look_at};

/// Vertical field of view of the automatic camera, degrees.
pub(crate) const AUTO_YFOV_DEG: f32 = 40.0;

/// Triangles looked at when scoring the directions (every k-th beyond this many).
const MAX_SCORED_TRIANGLES: usize = 100_000;

/// Emissive triangles whose centres stand for area lights when scoring (every k-th beyond).
const MAX_EMITTER_POINTS: usize = 64;

/// The candidate view directions (from the centre towards the eye), above first.
fn candidates() -> [Vec3; 8] {
    let s = 1.0 / 3f32.sqrt();
    [
        Vec3::new(1.0, 1.0, 1.0) * s,
        Vec3::new(-1.0, 1.0, 1.0) * s,
        Vec3::new(1.0, 1.0, -1.0) * s,
        Vec3::new(-1.0, 1.0, -1.0) * s,
        Vec3::new(1.0, -1.0, 1.0) * s,
        Vec3::new(-1.0, -1.0, 1.0) * s,
        Vec3::new(1.0, -1.0, -1.0) * s,
        Vec3::new(-1.0, -1.0, -1.0) * s,
    ]
}

/// What lights a triangle: a test of each of its sides.
enum Source {
    /// A point (point light, spot light within its cone, emitter centre).
    Point {
        position: Vec3,
        /// A spot's axis and the cosine of its outer cone.
        cone: Option<(Vec3, f32)>,
    },
    /// Light travelling in this direction.
    Direction(Vec3),
    /// Light from every direction.
    Everywhere,
}

impl Source {
    /// Whether the front (`n` side) and the back of a triangle at `c` with normal `n` are lit.
    fn lights(&self, c: Vec3, n: Vec3) -> (bool, bool) {
        match *self {
            Source::Point { position, cone } => {
                let to_light = position - c;
                if let Some((axis, cos_outer)) = cone {
                    if (-to_light).normalize_or_zero().dot(axis) < cos_outer {
                        return (false, false);
                    }
                }
                let d = n.dot(to_light);
                (d > 0.0, d < 0.0)
            }
            Source::Direction(dir) => {
                let d = -n.dot(dir);
                (d > 0.0, d < 0.0)
            }
            Source::Everywhere => (true, true),
        }
    }
}

/// The scene's light sources, as [`Source`]s.
fn sources(desc: &SceneDesc) -> Vec<Source> {
    let mut out: Vec<Source> = desc
        .lights
        .iter()
        .map(|l| match l {
            Light::Point { position, .. } => Source::Point {
                position: *position,
                cone: None,
            },
            Light::Spot {
                position,
                direction,
                outer_cone_rad,
                ..
            } => Source::Point {
                position: *position,
                cone: Some((direction.normalize_or_zero(), outer_cone_rad.cos())),
            },
            // A photometric table may light any direction: counted as a point without a cone.
            Light::Photometric { position, .. } => Source::Point {
                position: *position,
                cone: None,
            },
            Light::Directional { direction, .. } => Source::Direction(*direction),
            Light::Sun { to_sun, .. } => Source::Direction(-*to_sun),
        })
        .collect();
    if desc.sky_cd_m2.is_some_and(|s| s.iter().any(|&c| c > 0.0)) || desc.sky_map.is_some() {
        out.push(Source::Everywhere);
    }
    let emitters: Vec<Vec3> = desc
        .meshes
        .iter()
        .filter(|m| desc.materials[m.material].is_emissive())
        .flat_map(|m| {
            m.indices.iter().map(|t| {
                (m.positions[t[0] as usize]
                    + m.positions[t[1] as usize]
                    + m.positions[t[2] as usize])
                    / 3.0
            })
        })
        .collect();
    let step = emitters.len().div_ceil(MAX_EMITTER_POINTS).max(1);
    out.extend(
        emitters
            .into_iter()
            .step_by(step)
            .map(|position| Source::Point {
                position,
                cone: None,
            }),
    );
    out
}

/// The unit direction from the bounding box's centre towards the automatic camera's eye
/// (the module's rule).
pub(crate) fn view_direction(desc: &SceneDesc) -> Vec3 {
    let lights = sources(desc);
    let dirs = candidates();
    let total: usize = desc.meshes.iter().map(|m| m.indices.len()).sum();
    let step = total.div_ceil(MAX_SCORED_TRIANGLES).max(1);
    let mut score = [0f64; 8];
    let triangles = desc.meshes.iter().flat_map(|m| {
        m.indices
            .iter()
            .map(move |t| t.map(|i| m.positions[i as usize]))
    });
    for [a, b, c] in triangles.step_by(step) {
        let cross = (b - a).cross(c - a);
        let area2 = cross.length();
        if !(area2 > 0.0) {
            continue;
        }
        let n = cross / area2;
        let centre = (a + b + c) / 3.0;
        let (mut front, mut back) = (false, false);
        for l in &lights {
            let (f, b) = l.lights(centre, n);
            front |= f;
            back |= b;
            if front && back {
                break;
            }
        }
        for (s, d) in score.iter_mut().zip(&dirs) {
            let cos = n.dot(*d);
            let seen = if cos > 0.0 { front } else { back };
            if seen {
                *s += (area2 * cos.abs()) as f64;
            }
        }
    }
    let mut best = 0;
    for (i, &s) in score.iter().enumerate() {
        if s > score[best] {
            best = i;
        }
    }
    dirs[best]
}

/// The automatic camera (the module's rule), named `auto`.
pub(crate) fn camera(desc: &SceneDesc) -> Camera {
    let (lo, hi) = bounds(desc);
    let centre = Vec3::from((lo + hi) * 0.5);
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let yfov = AUTO_YFOV_DEG.to_radians();
    let distance = radius / (0.5 * yfov).sin();
    let eye = centre + view_direction(desc) * distance;
    Camera {
        name: "auto".into(),
        world_from_camera: world_from_look_at(eye, centre, Vec3::Y),
        yfov_rad: yfov,
        aspect_ratio: None,
    }
}
