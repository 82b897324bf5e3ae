//! The scenes built in code that a case can name as `builtin:<name>`.

use std::path::PathBuf;

use glam::Vec3;

use crate::render;
use crate::scene::{Camera, Diffusor, DiffusorSource, Material, Mesh, SceneDesc};

/// The scenes built in code that a case can name as `builtin:<name>`:
/// `room`, a closed 2 m room with a ceiling area light and two boxes (see [`room`]).
pub fn builtin_scene(name: &str) -> Option<SceneDesc> {
    match name {
        "room" => Some(room()),
        _ => None,
    }
}

/// Luminance of the room's ceiling light, cd/m².
pub const ROOM_LIGHT_CD_M2: f32 = 2000.0;

fn lambert(name: &str, albedo: [f32; 3], emission: f32) -> Material {
    Material {
        name: name.into(),
        base_color: albedo,
        specular: crate::scene::Specular::NONE,
        emission_cd_m2: [emission; 3],
        ..Material::default()
    }
}

fn quad(name: &str, c: [Vec3; 4], material: usize) -> Mesh {
    Mesh {
        name: name.into(),
        positions: c.to_vec(),
        normals: None,
        uvs: None,
        colors: None,
        tangents: None,
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material,
    }
}

/// The faces of the axis-aligned box from `lo` to `hi`, in the order −y, +y, −z, +z, −x, +x.
/// Reflection is two-sided, so only emitters care about the winding (see the light below).
fn box_faces(lo: Vec3, hi: Vec3) -> [[Vec3; 4]; 6] {
    let p = |corner: [bool; 3]| Vec3::select(glam::BVec3::from(corner), hi, lo);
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

/// An axis-aligned box standing on the floor: all faces but the bottom, as one mesh.
fn standing_box(name: &str, lo: Vec3, hi: Vec3, material: usize) -> Mesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for f in &box_faces(lo, hi)[1..] {
        let b = positions.len() as u32;
        positions.extend(f);
        indices.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    }
    Mesh {
        name: name.into(),
        positions,
        normals: None,
        uvs: None,
        colors: None,
        tangents: None,
        indices,
        material,
    }
}

/// A closed room [-1, 1]³ m: white floor, ceiling, back and front wall (the front one is
/// behind the camera), red left and green right wall, a 0.6 m square ceiling light of
/// [`ROOM_LIGHT_CD_M2`] facing down (mesh `light`, material 3), a tall grey box (mesh
/// `tall_box`, material 4) and a short blue box (mesh `short_box`, material 5).
/// Two diffusors: `floor` (on the floor in front of the boxes, facing up) and `back_wall`.
pub fn room() -> SceneDesc {
    let v = Vec3::new;
    let materials = vec![
        lambert("white", [0.75; 3], 0.0),
        lambert("red", [0.7, 0.12, 0.1], 0.0),
        lambert("green", [0.12, 0.6, 0.15], 0.0),
        lambert("light", [0.0; 3], ROOM_LIGHT_CD_M2),
        lambert("grey", [0.5; 3], 0.0),
        lambert("blue", [0.15, 0.25, 0.7], 0.0),
    ];
    let walls = ["floor", "ceiling", "back", "front", "left", "right"];
    let wall_material = [0, 0, 0, 0, 1, 2];
    let mut meshes: Vec<Mesh> = box_faces(Vec3::splat(-1.0), Vec3::splat(1.0))
        .into_iter()
        .zip(walls.iter().zip(wall_material))
        .map(|(corners, (name, m))| quad(name, corners, m))
        .collect();
    let (l, y) = (0.3, 0.999);
    // Counter-clockwise seen from below: the light faces −y.
    meshes.push(quad(
        "light",
        [v(-l, y, -l), v(l, y, -l), v(l, y, l), v(-l, y, l)],
        3,
    ));
    meshes.push(standing_box(
        "tall_box",
        v(-0.65, -1.0, -0.7),
        v(-0.15, 0.2, -0.2),
        4,
    ));
    meshes.push(standing_box(
        "short_box",
        v(0.15, -1.0, -0.35),
        v(0.65, -0.45, 0.15),
        5,
    ));
    let eye = v(0.0, 0.0, 0.97);
    let camera = Camera {
        name: "room".into(),
        world_from_camera: render::camera::world_from_look_at(eye, v(0.0, -0.05, -1.0), Vec3::Y),
        yfov_rad: 62f32.to_radians(),
        aspect_ratio: None,
    };
    let diffusor = |name: &str, p: Vec3, n: Vec3| Diffusor {
        name: name.into(),
        position: p,
        normal: n,
        source: DiffusorSource::Sidecar,
    };
    SceneDesc {
        source: PathBuf::from("builtin:room"),
        meshes,
        materials,
        cameras: vec![camera],
        diffusors: vec![
            diffusor("floor", v(0.0, -0.999, 0.5), Vec3::Y),
            diffusor("back_wall", v(0.3, 0.0, -0.999), Vec3::Z),
        ],
        ..SceneDesc::default()
    }
}
