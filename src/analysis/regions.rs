//! Pixel regions from geometry: what the camera ray through each pixel centre hits first
//! (mesh name, material, normal), so a test can select "the top face of the red box" or
//! "every pixel that does not see the emitter" without hand-painted masks.

use crate::accel::Accel;
use crate::render::camera::PinholeCamera;
use crate::scene::SceneDesc;

/// The first surface seen through one pixel centre.
#[derive(Debug, Clone)]
pub struct FirstHit {
    /// Mesh name.
    pub mesh: String,
    /// Material index.
    pub material: usize,
    /// Whether the material emits light.
    pub emissive: bool,
    /// Unit geometric normal, turned towards the camera.
    pub normal: [f32; 3],
    /// World-space hit position, m.
    pub position: [f32; 3],
}

/// The first hit through each pixel centre of a `width × height` image of the scene's
/// first camera (row-major; `None` where the ray escapes).
pub fn first_hits(
    desc: &SceneDesc,
    width: u32,
    height: u32,
) -> crate::Result<Vec<Option<FirstHit>>> {
    let cam = desc
        .camera(None)
        .cloned()
        .unwrap_or_else(|| crate::render::framing::camera(desc));
    let cam = PinholeCamera::new(&cam, width, height);
    let accel = Accel::build(desc, 1)?;
    let org = cam.origin();
    let mut out = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let dir = cam.direction(x as f32 + 0.5, y as f32 + 0.5);
            out.push(accel.intersect(org, dir, 0.0, f32::INFINITY).map(|h| {
                let mesh = &desc.meshes[h.mesh as usize];
                let mut n = h.ng.normalize_or_zero();
                if n.dot(dir) > 0.0 {
                    n = -n;
                }
                let p = org + dir * h.t;
                FirstHit {
                    mesh: mesh.name.clone(),
                    material: mesh.material,
                    emissive: desc
                        .materials
                        .get(mesh.material)
                        .is_some_and(|m| m.is_emissive()),
                    normal: n.to_array(),
                    position: p.to_array(),
                }
            }));
        }
    }
    Ok(out)
}

/// A mask of the pixels whose first hit satisfies `pred`.
pub fn mask(hits: &[Option<FirstHit>], pred: impl Fn(&FirstHit) -> bool) -> Vec<bool> {
    hits.iter().map(|h| h.as_ref().is_some_and(&pred)).collect()
}

/// Shrink a mask by one pixel (a pixel stays only if its 4 neighbours are in the mask), so
/// pixels whose footprint straddles an edge are left out.
pub fn erode(mask: &[bool], width: usize, height: usize) -> Vec<bool> {
    let at = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < width
            && (y as usize) < height
            && mask[y as usize * width + x as usize]
    };
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as isize, (i / width) as isize);
            at(x, y) && at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1)
        })
        .collect()
}
