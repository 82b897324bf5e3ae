//! Pinhole camera ray generation.

use glam::{Mat4, Vec3, Vec3A};

use crate::scene::{Camera, SceneDesc};

/// A pinhole camera fixed to an image resolution.
#[derive(Debug, Clone)]
pub struct PinholeCamera {
    origin: Vec3A,
    right: Vec3A,
    up: Vec3A,
    forward: Vec3A,
    tan_half_y: f32,
    aspect: f32,
    width: u32,
    height: u32,
}

impl PinholeCamera {
    /// Build from a scene camera for a `width × height` image (the image's aspect ratio wins
    /// over the camera's, like glTF viewers do).
    pub fn new(cam: &Camera, width: u32, height: u32) -> Self {
        let m = cam.world_from_camera;
        let origin = Vec3A::from(m.transform_point3(Vec3::ZERO));
        let right = Vec3A::from(m.transform_vector3(Vec3::X)).normalize_or(Vec3A::X);
        let up = Vec3A::from(m.transform_vector3(Vec3::Y)).normalize_or(Vec3A::Y);
        let forward = Vec3A::from(m.transform_vector3(-Vec3::Z)).normalize_or(Vec3A::NEG_Z);
        PinholeCamera {
            origin,
            right,
            up,
            forward,
            tan_half_y: (0.5 * cam.yfov_rad).tan(),
            aspect: width as f32 / height.max(1) as f32,
            width,
            height,
        }
    }

    /// Camera position.
    pub fn origin(&self) -> Vec3A {
        self.origin
    }

    /// Unit direction through image position (x, y) in pixels (0,0 = top-left corner).
    #[inline]
    pub fn direction(&self, x: f32, y: f32) -> Vec3A {
        let sx = (2.0 * x / self.width as f32 - 1.0) * self.tan_half_y * self.aspect;
        let sy = (1.0 - 2.0 * y / self.height as f32) * self.tan_half_y;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }

    /// Project a world point to image coordinates in pixels, if in front of the camera.
    pub fn project(&self, p: Vec3A) -> Option<(f32, f32)> {
        let d = p - self.origin;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let sx = d.dot(self.right) / (z * self.tan_half_y * self.aspect);
        let sy = d.dot(self.up) / (z * self.tan_half_y);
        Some((
            (sx + 1.0) * 0.5 * self.width as f32,
            (1.0 - sy) * 0.5 * self.height as f32,
        ))
    }
}

/// World-from-camera transform of a camera at `eye` looking at `target` (camera −Z forward).
pub fn world_from_look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize_or(Vec3::NEG_Z);
    let r = f.cross(up).normalize_or(Vec3::X);
    let u = r.cross(f);
    Mat4::from_cols(
        r.extend(0.0),
        u.extend(0.0),
        (-f).extend(0.0),
        eye.extend(1.0),
    )
}

/// Axis-aligned bounds of all mesh vertices (a unit box around the origin if empty).
pub fn bounds(desc: &SceneDesc) -> (Vec3A, Vec3A) {
    let mut lo = Vec3A::splat(f32::INFINITY);
    let mut hi = Vec3A::splat(f32::NEG_INFINITY);
    for m in &desc.meshes {
        for p in &m.positions {
            lo = lo.min(Vec3A::from(*p));
            hi = hi.max(Vec3A::from(*p));
        }
    }
    if lo.x > hi.x {
        (Vec3A::splat(-1.0), Vec3A::splat(1.0))
    } else {
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn project_inverts_direction() {
        let cam = Camera {
            name: "c".into(),
            world_from_camera: Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0))
                * Mat4::from_rotation_y(0.3),
            yfov_rad: 0.8,
            aspect_ratio: None,
        };
        let pc = PinholeCamera::new(&cam, 64, 48);
        let d = pc.direction(10.5, 30.25);
        let (x, y) = pc.project(pc.origin() + d * 5.0).unwrap();
        assert!((x - 10.5).abs() < 1e-3 && (y - 30.25).abs() < 1e-3);
        assert!(
            pc.direction(32.0, 24.0).dot(Vec3A::from(
                cam.world_from_camera.transform_vector3(-Vec3::Z)
            )) > 0.9999
        );
    }
}
