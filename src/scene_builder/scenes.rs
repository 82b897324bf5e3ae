//! The named scenes: the regression check's `room` (`builtin:room` in `scenes/regress.toml`)
//! and the analytic tests' closed emissive box.

use glam::DVec3;

use super::{box_faces, quad_facing, Gltf, Pbr, Sidecar, View};

/// Luminance of the room's ceiling light, cd/m².
pub const ROOM_LIGHT_CD_M2: f64 = 2000.0;

/// A closed room [-1, 1]³ m: white floor, ceiling, back and front wall (the front one is
/// behind the camera), red left and green right wall, a 0.6 m square ceiling light of
/// [`ROOM_LIGHT_CD_M2`] facing down (mesh `light`, material 3), a tall grey box (mesh
/// `tall_box`, material 4) and a short blue box (mesh `short_box`, material 5), all
/// Lambertian. The sidecar holds camera `room` near the front wall looking at the back wall
/// and two diffusors: `floor` (on the floor in front of the boxes, facing up) and
/// `back_wall` (so that the camera is the renderer's look-at and the diffusors are
/// `sidecar` diffusors, as the regression references record them).
pub fn room() -> (Gltf, Sidecar) {
    let v = DVec3::new;
    let mut g = Gltf::default();
    let materials = [
        Pbr::lambert("white", 0.75),
        Pbr::lambert_rgb("red", [0.7, 0.12, 0.1]),
        Pbr::lambert_rgb("green", [0.12, 0.6, 0.15]),
        Pbr::emissive_lambert("light", 0.0, ROOM_LIGHT_CD_M2, false),
        Pbr::lambert("grey", 0.5),
        Pbr::lambert_rgb("blue", [0.15, 0.25, 0.7]),
    ]
    .map(|m| g.material(&m));
    let [white, red, green, light, grey, blue] = materials;
    let walls = ["floor", "ceiling", "back", "front", "left", "right"];
    let wall_material = [white, white, white, white, red, green];
    for ((corners, name), m) in box_faces(DVec3::splat(-1.0), DVec3::splat(1.0))
        .into_iter()
        .zip(walls)
        .zip(wall_material)
    {
        g.quad(name, corners, m);
    }
    let light_quad = quad_facing(v(0.0, 0.999, 0.0), DVec3::NEG_Y, DVec3::X, 0.3, 0.3);
    g.quad("light", light_quad, light);
    for (name, lo, hi, m) in [
        ("tall_box", v(-0.65, -1.0, -0.7), v(-0.15, 0.2, -0.2), grey),
        (
            "short_box",
            v(0.15, -1.0, -0.35),
            v(0.65, -0.45, 0.15),
            blue,
        ),
    ] {
        standing_box(&mut g, name, lo, hi, m);
    }
    let mut sidecar = Sidecar::default();
    sidecar.camera("room", [0.0, 0.0, 0.97], [0.0, -0.05, -1.0], 62.0);
    sidecar.diffusor("floor", [0.0, -0.999, 0.5], [0.0, 1.0, 0.0]);
    sidecar.diffusor("back_wall", [0.3, 0.0, -0.999], [0.0, 0.0, 1.0]);
    (g, sidecar)
}

/// An axis-aligned box standing on the floor: all faces but the bottom, as one mesh.
fn standing_box(g: &mut Gltf, name: &str, lo: DVec3, hi: DVec3, material: usize) {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for f in &box_faces(lo, hi)[1..] {
        let b = positions.len() as u32;
        positions.extend(f);
        triangles.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    }
    g.mesh(name, &positions, &triangles, material);
}

/// The closed box [−1, 1]³ of two-sided emissive Lambertian walls (albedo `rho`, luminance
/// `le`) with a camera at its centre: every radiance inside is le/(1 − rho).
pub fn closed_emissive_box(rho: f64, le: f64) -> Gltf {
    let mut g = Gltf::default();
    let wall = g.material(&Pbr::emissive_lambert("wall", rho, le, true));
    g.inward_box([-1.0; 3], [1.0; 3], wall);
    g.camera("inside", &View::look_at([0.0; 3], [0.0, 0.0, -1.0], 90.0));
    g
}
