//! Scenes built in code as glTF 2.0 documents, the way tests, benches and
//! `tonemeter regress` build scenes: a [`Gltf`] document is written as a `.gltf` file (JSON
//! with its buffer as a base64 data URI) and read back through [`crate::scene::load`], so
//! a built scene takes the path a user's file takes, warnings included.
//!
//! The document holds meshes (world-space positions, flat shading), metallic-roughness
//! materials ([`Pbr`], with `KHR_materials_specular` / `_ior` / `_transmission` / `_volume`
//! / `_emissive_strength`), `KHR_lights_punctual` point and spot lights, perspective
//! cameras, diffusor node extras and the sky in scene extras; a [`Sidecar`] beside it adds a
//! look-at camera and sidecar diffusors, as a user's TOML does. [`Buffer`] is its binary
//! side, for tests that write documents this builder does not (textures, other attributes,
//! broken files). The named scenes ([`room`], [`closed_emissive_box`]) are the ones more
//! than one user renders.

mod buffer;
mod pbr;
mod scenes;
mod sidecar;
mod view;

pub use buffer::{base64, data_uri, Buffer};
pub use pbr::Pbr;
pub use scenes::{closed_emissive_box, room, ROOM_LIGHT_CD_M2};
pub use sidecar::Sidecar;
pub use view::{box_faces, inward_box, quad_facing, View};

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use serde_json::{json, Value};

use crate::scene::SceneDesc;
use crate::{Error, Result};

/// A glTF 2.0 document being assembled; [`Gltf::write`] saves it as `.gltf` JSON with the
/// buffer as a base64 data URI, [`Gltf::load`] loads it. Every node is a root of scene 0.
#[derive(Debug, Clone, Default)]
pub struct Gltf {
    buffer: Buffer,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
    used: BTreeSet<&'static str>,
    scene_extras: Option<Value>,
}

impl Gltf {
    /// Add a material; returns its index.
    pub fn material(&mut self, m: &Pbr) -> usize {
        let v = m.json(&mut self.used);
        self.materials.push(v);
        self.materials.len() - 1
    }

    /// A mesh node: world-space positions (the node has no transform), triangles
    /// counter-clockwise seen from their front, one material, no normals (flat shading).
    pub fn mesh(
        &mut self,
        name: &str,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        material: usize,
    ) {
        let p: Vec<[f32; 3]> = positions.iter().map(|p| p.as_vec3().to_array()).collect();
        let pos = self.buffer.floats(&p, "VEC3");
        let idx = self.buffer.indices_u32(triangles.as_flattened());
        self.meshes.push(json!({"name": name, "primitives": [
            {"attributes": {"POSITION": pos}, "indices": idx, "material": material}
        ]}));
        self.nodes
            .push(json!({"name": name, "mesh": self.meshes.len() - 1}));
    }

    /// A quad mesh (corners counter-clockwise seen from its front).
    pub fn quad(&mut self, name: &str, corners: [DVec3; 4], material: usize) {
        self.mesh(name, &corners, &[[0, 1, 2], [0, 2, 3]], material);
    }

    /// The closed box [lo, hi] as six quads facing inwards ([`inward_box`]).
    pub fn inward_box(&mut self, lo: [f64; 3], hi: [f64; 3], material: usize) {
        for (name, quad) in inward_box(lo, hi) {
            self.quad(name, quad, material);
        }
    }

    /// A square up-facing plane of half-size `half` at y = 0, centred on the origin.
    pub fn floor_plane(&mut self, half: f64, material: usize) {
        self.quad(
            "plane",
            quad_facing(DVec3::ZERO, DVec3::Y, DVec3::X, half, half),
            material,
        );
    }

    fn light_node(
        &mut self,
        name: &str,
        light: Value,
        translation: DVec3,
        rotation: Option<[f64; 4]>,
    ) {
        self.used.insert("KHR_lights_punctual");
        self.lights.push(light);
        let mut node = json!({
            "name": name,
            "translation": translation.to_array(),
            "extensions": {"KHR_lights_punctual": {"light": self.lights.len() - 1}},
        });
        if let Some(r) = rotation {
            node["rotation"] = json!(r);
        }
        self.nodes.push(node);
    }

    /// A white point light of `intensity_cd` candela.
    pub fn point_light(&mut self, name: &str, position: [f64; 3], intensity_cd: f64) {
        let light = json!({"name": name, "type": "point", "color": [1.0, 1.0, 1.0], "intensity": intensity_cd});
        self.light_node(name, light, DVec3::from(position), None);
    }

    /// A white spot light shining along `direction` (the node's −Z), cone angles in radians.
    pub fn spot_light(
        &mut self,
        name: &str,
        position: [f64; 3],
        direction: [f64; 3],
        intensity_cd: f64,
        inner_cone_rad: f64,
        outer_cone_rad: f64,
    ) {
        let back = -DVec3::from(direction).normalize();
        let x = back.any_orthonormal_vector();
        let rotation = view::quaternion_from_axes(x, back.cross(x), back);
        let light = json!({"name": name, "type": "spot", "color": [1.0, 1.0, 1.0], "intensity": intensity_cd,
                           "spot": {"innerConeAngle": inner_cone_rad, "outerConeAngle": outer_cone_rad}});
        self.light_node(name, light, DVec3::from(position), Some(rotation));
    }

    /// A white point light following the photometric file `file` (an `.ies` or `.ldt` path
    /// relative to the written document; node `extras.photometry`), its node rotated by the
    /// unit quaternion `rotation` = [x, y, z, w] (the table's nadir is the node's −Z, C0 its
    /// +X, C90 its +Y).
    pub fn photometric_light(
        &mut self,
        name: &str,
        position: [f64; 3],
        rotation: [f64; 4],
        file: &str,
        multiplier: f64,
    ) {
        let light =
            json!({"name": name, "type": "point", "color": [1.0, 1.0, 1.0], "intensity": 1.0});
        self.light_node(name, light, DVec3::from(position), Some(rotation));
        let node = self.nodes.last_mut().expect("the node just added");
        node["extras"] = json!({"photometry": {"file": file, "multiplier": multiplier}});
    }

    /// A perspective camera node for `view` (no aspectRatio: the image's aspect is used).
    pub fn camera(&mut self, name: &str, view: &View) {
        self.cameras
            .push(json!({"name": name, "type": "perspective",
            "perspective": {"yfov": view.yfov_rad, "znear": 0.01}}));
        let rotation = view::quaternion_from_axes(view.right, view.up, -view.forward);
        self.nodes.push(json!({
            "name": name,
            "camera": self.cameras.len() - 1,
            "translation": view.eye.to_array(),
            "rotation": rotation,
        }));
    }

    /// A diffusor node (`extras.diffusor` with an explicit name and world-space normal).
    pub fn diffusor(&mut self, name: &str, position: [f64; 3], normal: [f64; 3]) {
        self.nodes.push(json!({
            "name": format!("{name}_node"),
            "translation": position,
            "extras": {"diffusor": {"name": name, "normal": normal}},
        }));
    }

    /// A uniform white sky of `luminance_cd_m2` (scene extras).
    pub fn sky(&mut self, luminance_cd_m2: f64) {
        self.scene_extras = Some(json!({"tonemeter": {"sky_luminance_cd_m2": luminance_cd_m2}}));
    }

    /// The document as JSON.
    pub fn json(&self) -> Value {
        let mut scene = json!({"nodes": (0..self.nodes.len()).collect::<Vec<_>>()});
        if let Some(e) = &self.scene_extras {
            scene["extras"] = e.clone();
        }
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "tonemeter scene_builder"},
            "scene": 0,
            "scenes": [scene],
            "nodes": self.nodes,
            "buffers": [self.buffer.data_uri_json()],
            "bufferViews": self.buffer.views,
            "accessors": self.buffer.accessors,
        });
        for (key, list) in [
            ("meshes", &self.meshes),
            ("materials", &self.materials),
            ("cameras", &self.cameras),
        ] {
            if !list.is_empty() {
                doc[key] = json!(list);
            }
        }
        if !self.lights.is_empty() {
            doc["extensions"] = json!({"KHR_lights_punctual": {"lights": self.lights}});
        }
        if !self.used.is_empty() {
            doc["extensionsUsed"] = json!(self.used);
        }
        doc
    }

    /// Write `dir/file` (a `.gltf`) and return its path.
    pub fn write(&self, dir: &Path, file: &str) -> Result<PathBuf> {
        let p = dir.join(file);
        std::fs::write(&p, format!("{:#}", self.json())).map_err(|e| Error::io(&p, e))?;
        Ok(p)
    }

    /// Write the document as `NAME.gltf` (`name` is a file stem) into a fresh folder in the
    /// system's temporary directory, load it through [`crate::scene::load`] and remove the
    /// folder. The scene's `source` names the removed file; its `warnings` are the loader's.
    pub fn load(&self, name: &str) -> Result<SceneDesc> {
        self.load_files(name, None)
    }

    /// [`Gltf::load`] with `sidecar` written beside the document as `NAME.toml`, which is
    /// the file loaded.
    pub fn load_with_sidecar(&self, name: &str, sidecar: &Sidecar) -> Result<SceneDesc> {
        self.load_files(name, Some(sidecar))
    }

    fn load_files(&self, name: &str, sidecar: Option<&Sidecar>) -> Result<SceneDesc> {
        // Unique per call: loads on parallel threads of one process must not share a folder.
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "tonemeter-scene-{}-{}-{name}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let gltf_file = format!("{name}.gltf");
        let scene = self.write(&dir, &gltf_file).and_then(|gltf| match sidecar {
            None => crate::scene::load(&gltf),
            Some(sidecar) => {
                let toml = dir.join(format!("{name}.toml"));
                std::fs::write(&toml, sidecar.toml(&gltf_file)?)
                    .map_err(|e| Error::io(&toml, e))?;
                crate::scene::load(&toml)
            }
        });
        let _ = std::fs::remove_dir_all(&dir);
        scene
    }
}
