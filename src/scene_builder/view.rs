//! Where things are in a built scene: the pinhole [`View`] of a camera (also the pixel →
//! ray mapping that reference quadratures use), rotations as glTF quaternions, and quads
//! and boxes as corner lists.

use glam::{BVec3, DVec3};

/// A pinhole view: position and orthonormal camera axes (world space), vertical field of
/// view. The reference quadratures use it to map pixels to rays;
/// [`Gltf::camera`](super::Gltf::camera) writes it.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Position, m.
    pub eye: DVec3,
    /// Image +x.
    pub right: DVec3,
    /// Image +y.
    pub up: DVec3,
    /// Viewing direction (the camera's −Z).
    pub forward: DVec3,
    /// Vertical field of view, rad.
    pub yfov_rad: f64,
}

impl View {
    /// Looking from `eye` at `target`, +Y up (+Z up when looking along the Y axis).
    pub fn look_at(eye: [f64; 3], target: [f64; 3], yfov_deg: f64) -> Self {
        let (eye, target) = (DVec3::from(eye), DVec3::from(target));
        let forward = (target - eye).normalize();
        let up_hint = if forward.cross(DVec3::Y).length() < 1e-9 {
            DVec3::Z
        } else {
            DVec3::Y
        };
        let right = forward.cross(up_hint).normalize();
        View {
            eye,
            right,
            up: right.cross(forward),
            forward,
            yfov_rad: yfov_deg.to_radians(),
        }
    }

    /// Unit ray direction through image position (x, y) in pixels (0, 0 = top-left corner)
    /// of a `width` × `height` image. glTF's yfov is vertical; the image's aspect ratio
    /// sets the horizontal extent.
    pub fn direction(&self, x: f64, y: f64, width: u32, height: u32) -> DVec3 {
        let t = (0.5 * self.yfov_rad).tan();
        let sx = (2.0 * x / width as f64 - 1.0) * t * (width as f64 / height as f64);
        let sy = (1.0 - 2.0 * y / height as f64) * t;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

/// The rotation quaternion [x, y, z, w] whose matrix has columns `x`, `y`, `z` (orthonormal,
/// right-handed).
pub(super) fn quaternion_from_axes(x: DVec3, y: DVec3, z: DVec3) -> [f64; 4] {
    let (m00, m11, m22) = (x.x, y.y, z.z);
    let trace = m00 + m11 + m22;
    let q = if trace > 0.0 {
        let s = 2.0 * (trace + 1.0).sqrt();
        [(y.z - z.y) / s, (z.x - x.z) / s, (x.y - y.x) / s, 0.25 * s]
    } else if m00 > m11 && m00 > m22 {
        let s = 2.0 * (1.0 + m00 - m11 - m22).sqrt();
        [0.25 * s, (y.x + x.y) / s, (z.x + x.z) / s, (y.z - z.y) / s]
    } else if m11 > m22 {
        let s = 2.0 * (1.0 + m11 - m00 - m22).sqrt();
        [(y.x + x.y) / s, 0.25 * s, (z.y + y.z) / s, (z.x - x.z) / s]
    } else {
        let s = 2.0 * (1.0 + m22 - m00 - m11).sqrt();
        [(z.x + x.z) / s, (z.y + y.z) / s, 0.25 * s, (x.y - y.x) / s]
    };
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}

/// Quad corners ordered counter-clockwise seen from the side `normal` points to (so that
/// the front face, where glTF and OBJ emit, faces `normal`), centred at `centre`, with
/// half-extents `half_u` along `u` and `half_v` along `normal × u`.
pub fn quad_facing(centre: DVec3, normal: DVec3, u: DVec3, half_u: f64, half_v: f64) -> [DVec3; 4] {
    let n = normal.normalize();
    let u = (u - n * u.dot(n)).normalize();
    let v = n.cross(u);
    [
        centre - u * half_u - v * half_v,
        centre + u * half_u - v * half_v,
        centre + u * half_u + v * half_v,
        centre - u * half_u + v * half_v,
    ]
}

/// The six walls of the box [lo, hi], each a quad whose front faces the inside.
pub fn inward_box(lo: [f64; 3], hi: [f64; 3]) -> Vec<(&'static str, [DVec3; 4])> {
    let (lo, hi) = (DVec3::from(lo), DVec3::from(hi));
    let c = (lo + hi) * 0.5;
    let h = (hi - lo) * 0.5;
    let wall = |axis: DVec3, along: DVec3, sign: f64| {
        // The wall at c + sign·h along `axis`, facing −sign·axis (inwards).
        let centre = c + axis * (sign * axis.dot(h));
        let other = axis.cross(along).abs();
        quad_facing(centre, -axis * sign, along, along.dot(h), other.dot(h))
    };
    vec![
        ("floor", wall(DVec3::Y, DVec3::X, -1.0)),
        ("ceiling", wall(DVec3::Y, DVec3::X, 1.0)),
        ("left", wall(DVec3::X, DVec3::Z, -1.0)),
        ("right", wall(DVec3::X, DVec3::Z, 1.0)),
        ("back", wall(DVec3::Z, DVec3::X, -1.0)),
        ("front", wall(DVec3::Z, DVec3::X, 1.0)),
    ]
}

/// The faces of the axis-aligned box from `lo` to `hi`, in the order −y, +y, −z, +z, −x, +x,
/// each walked around from its corner nearest `lo` (so the windings are mixed: for
/// surfaces that do not emit, whose reflection is two-sided, the winding does not matter).
pub fn box_faces(lo: DVec3, hi: DVec3) -> [[DVec3; 4]; 6] {
    let p = |corner: [bool; 3]| DVec3::select(BVec3::from(corner), hi, lo);
    let face = |axis: usize, side: bool| {
        // The other two axes, walked around the face.
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        [(false, false), (true, false), (true, true), (false, true)].map(|(a, b)| {
            let mut c = [false; 3];
            c[axis] = side;
            c[u] = a;
            c[v] = b;
            p(c)
        })
    };
    [
        face(1, false),
        face(1, true),
        face(2, false),
        face(2, true),
        face(0, false),
        face(0, true),
    ]
}
