//! Test scenes written as files and loaded through `tonemeter::scene::load`, the path a
//! user's scene takes: a small glTF 2.0 writer (meshes, metallic-roughness materials with
//! `KHR_materials_specular` / `_ior` / `_transmission` / `_emissive_strength`,
//! `KHR_lights_punctual` lights, cameras, diffusor node extras, the sky in scene extras;
//! JSON with the buffer as a base64 data URI), plus the statistics the analytic tests share.
#![allow(dead_code)]

use glam::DVec3;
use serde_json::{json, Map, Value};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tonemeter::scene::SceneDesc;

/// A fresh scratch folder for one test (removed and recreated).
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tonemeter-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch folder");
    d
}

/// Load a scene file through the public loader; a loader warning fails the test (every
/// file these tests write is meant to be understood completely).
pub fn load_clean(path: &Path) -> SceneDesc {
    let desc = tonemeter::scene::load(path)
        .unwrap_or_else(|e| panic!("{} does not load: {e}", path.display()));
    assert!(
        desc.warnings.is_empty(),
        "{}: unexpected loader warnings {:?}",
        path.display(),
        desc.warnings
    );
    desc
}

/// A glTF metallic-roughness material. `None` extension fields are left out of the file,
/// so the loader applies the specification's defaults.
#[derive(Debug, Clone)]
pub struct Pbr {
    pub name: String,
    /// `baseColorFactor` rgb (alpha 1).
    pub base: [f64; 3],
    pub metallic: f64,
    pub roughness: f64,
    /// `KHR_materials_specular` `specularFactor` (default 1).
    pub specular_factor: Option<f64>,
    /// `KHR_materials_specular` `specularColorFactor` (default white).
    pub specular_color: Option<[f64; 3]>,
    /// `KHR_materials_ior` `ior` (default 1.5).
    pub ior: Option<f64>,
    /// `KHR_materials_transmission` `transmissionFactor` (default 0).
    pub transmission: Option<f64>,
    /// `KHR_materials_volume` `thicknessFactor` (absent: a thin wall).
    pub volume_thickness: Option<f64>,
    /// Emitted luminance per channel, cd/m² (`emissiveFactor` × `emissiveStrength`).
    pub emission_cd_m2: [f64; 3],
    pub double_sided: bool,
}

impl Pbr {
    /// A dielectric with glTF's defaults (ior 1.5, specular factor 1, white specular colour).
    pub fn dielectric(name: &str, base: [f64; 3], roughness: f64) -> Self {
        Pbr {
            name: name.into(),
            base,
            metallic: 0.0,
            roughness,
            specular_factor: None,
            specular_color: None,
            ior: None,
            transmission: None,
            volume_thickness: None,
            emission_cd_m2: [0.0; 3],
            double_sided: false,
        }
    }

    /// A Lambertian surface (specularFactor 0: no specular layer) of grey `albedo`.
    pub fn lambert(name: &str, albedo: f64) -> Self {
        Pbr {
            specular_factor: Some(0.0),
            ..Pbr::dielectric(name, [albedo; 3], 1.0)
        }
    }

    /// A Lambertian surface of grey `albedo` emitting white `luminance_cd_m2`.
    pub fn emissive_lambert(
        name: &str,
        albedo: f64,
        luminance_cd_m2: f64,
        two_sided: bool,
    ) -> Self {
        Pbr {
            emission_cd_m2: [luminance_cd_m2; 3],
            double_sided: two_sided,
            ..Pbr::lambert(name, albedo)
        }
    }

    fn json(&self, used: &mut BTreeSet<&'static str>) -> Value {
        let b = self.base;
        let mut m = json!({
            "name": self.name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [b[0], b[1], b[2], 1.0],
                "metallicFactor": self.metallic,
                "roughnessFactor": self.roughness,
            },
            "doubleSided": self.double_sided,
        });
        let mut ext = Map::new();
        let mut spec = Map::new();
        if let Some(f) = self.specular_factor {
            spec.insert("specularFactor".into(), json!(f));
        }
        if let Some(c) = self.specular_color {
            spec.insert("specularColorFactor".into(), json!(c));
        }
        if !spec.is_empty() {
            used.insert("KHR_materials_specular");
            ext.insert("KHR_materials_specular".into(), Value::Object(spec));
        }
        if let Some(ior) = self.ior {
            used.insert("KHR_materials_ior");
            ext.insert("KHR_materials_ior".into(), json!({ "ior": ior }));
        }
        if let Some(t) = self.transmission {
            used.insert("KHR_materials_transmission");
            ext.insert(
                "KHR_materials_transmission".into(),
                json!({ "transmissionFactor": t }),
            );
        }
        if let Some(t) = self.volume_thickness {
            used.insert("KHR_materials_volume");
            ext.insert(
                "KHR_materials_volume".into(),
                json!({ "thicknessFactor": t }),
            );
        }
        // emissiveFactor is a colour in [0, 1]; the luminance goes into the strength.
        let peak = self.emission_cd_m2.iter().cloned().fold(0.0, f64::max);
        if peak > 0.0 {
            m["emissiveFactor"] = json!(self.emission_cd_m2.map(|c| c / peak));
            if peak != 1.0 {
                used.insert("KHR_materials_emissive_strength");
                ext.insert(
                    "KHR_materials_emissive_strength".into(),
                    json!({ "emissiveStrength": peak }),
                );
            }
        }
        if !ext.is_empty() {
            m["extensions"] = Value::Object(ext);
        }
        m
    }
}

/// A pinhole view: position and orthonormal camera axes (world space), vertical field of
/// view. The reference quadratures use it to map pixels to rays; [`Gltf::camera`] writes it.
#[derive(Debug, Clone, Copy)]
pub struct View {
    pub eye: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub forward: DVec3,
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
fn quaternion_from_axes(x: DVec3, y: DVec3, z: DVec3) -> [f64; 4] {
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

/// Standard base64 (RFC 4648, with padding).
fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for group in data.chunks(3) {
        let mut word = [0u8; 3];
        word[..group.len()].copy_from_slice(group);
        let bits = u32::from_be_bytes([0, word[0], word[1], word[2]]);
        let sextets = [18, 12, 6, 0].map(|shift| ALPHABET[(bits >> shift) as usize & 63] as char);
        for (k, c) in sextets.into_iter().enumerate() {
            out.push(if k <= group.len() { c } else { '=' });
        }
    }
    out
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

/// A glTF 2.0 document being assembled; [`Gltf::write`] saves it as `.gltf` JSON with the
/// buffer as a base64 data URI. Every node is a root of scene 0.
#[derive(Default)]
pub struct Gltf {
    bin: Vec<u8>,
    buffer_views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
    used: BTreeSet<&'static str>,
    scene_extras: Option<Value>,
}

impl Gltf {
    fn accessor(&mut self, bytes: &[u8], accessor: Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.buffer_views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(self.buffer_views.len() - 1);
        self.accessors.push(a);
        self.accessors.len() - 1
    }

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
        let lo = (0..3).map(|k| p.iter().map(|v| v[k]).fold(f32::INFINITY, f32::min));
        let hi = (0..3).map(|k| p.iter().map(|v| v[k]).fold(f32::NEG_INFINITY, f32::max));
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let pos = self.accessor(
            &bytes,
            json!({"componentType": 5126, "count": p.len(), "type": "VEC3",
                   "min": lo.collect::<Vec<_>>(), "max": hi.collect::<Vec<_>>()}),
        );
        let bytes: Vec<u8> = triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let idx = self.accessor(
            &bytes,
            json!({"componentType": 5125, "count": 3 * triangles.len(), "type": "SCALAR"}),
        );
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
        let rotation = quaternion_from_axes(x, back.cross(x), back);
        let light = json!({"name": name, "type": "spot", "color": [1.0, 1.0, 1.0], "intensity": intensity_cd,
                           "spot": {"innerConeAngle": inner_cone_rad, "outerConeAngle": outer_cone_rad}});
        self.light_node(name, light, DVec3::from(position), Some(rotation));
    }

    /// A perspective camera node for `view` (no aspectRatio: the image's aspect is used).
    pub fn camera(&mut self, name: &str, view: &View) {
        self.cameras
            .push(json!({"name": name, "type": "perspective",
            "perspective": {"yfov": view.yfov_rad, "znear": 0.01}}));
        let rotation = quaternion_from_axes(view.right, view.up, -view.forward);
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
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "tonemeter tests"},
            "scene": 0,
            "scenes": [scene],
            "nodes": self.nodes,
            "buffers": [{"byteLength": self.bin.len(), "uri": uri}],
            "bufferViews": self.buffer_views,
            "accessors": self.accessors,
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
    pub fn write(&self, dir: &Path, file: &str) -> PathBuf {
        let p = dir.join(file);
        std::fs::write(&p, serde_json::to_vec_pretty(&self.json()).unwrap()).expect("write glTF");
        p
    }

    /// Write the document as `NAME.gltf` into a fresh scratch folder, load it through the
    /// loader ([`load_clean`]) and remove the folder.
    pub fn load(&self, name: &str) -> SceneDesc {
        let dir = scratch_dir(name);
        let desc = load_clean(&self.write(&dir, &format!("{name}.gltf")));
        let _ = std::fs::remove_dir_all(&dir);
        desc
    }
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

/// Mean and standard error of the luminance over a pixel rectangle, from the per-pixel
/// variance channel.
pub fn region_mean(
    img: &tonemeter::image::RadianceImage,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
) -> (f64, f64) {
    let var = img.variance.as_ref().expect("variance channel");
    let (mut s, mut v, mut n) = (0.0f64, 0.0f64, 0usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * img.width + x;
            s += tonemeter::color::luminance(img.rgb[i]) as f64;
            v += var[i] as f64;
            n += 1;
        }
    }
    (s / n as f64, (v).sqrt() / n as f64)
}

/// Mean and standard error of the luminance over the whole image.
pub fn image_mean(img: &tonemeter::image::RadianceImage) -> (f64, f64) {
    region_mean(img, 0, 0, img.width, img.height)
}

/// `measured ± se` agrees with `expected` within `rel` (relative) or 3 standard errors,
/// whichever is larger, and the standard error is small enough for a `rel` check to mean
/// something (3·se ≤ rel·expected).
pub fn assert_close(what: &str, measured: f64, se: f64, expected: f64, rel: f64) {
    let tol = (rel * expected.abs()).max(3.0 * se);
    assert!(
        (measured - expected).abs() <= tol,
        "{what}: measured {measured:.6} ± {se:.6}, expected {expected:.6} (tolerance {tol:.6})"
    );
    assert!(
        3.0 * se <= rel * expected.abs() + 1e-12,
        "{what}: standard error {se} too large for a {:.1} % check",
        100.0 * rel
    );
}

/// Render the same scene with 1 and with 2 threads (for determinism tests).
pub fn render_one_and_two_threads(
    desc: &SceneDesc,
    base: &tonemeter::render::RenderSettings,
) -> (
    tonemeter::render::RenderOutput,
    tonemeter::render::RenderOutput,
) {
    let with = |threads| {
        let s = tonemeter::render::RenderSettings {
            threads,
            ..base.clone()
        };
        tonemeter::render::render(desc, &[], &s, &tonemeter::render::NoProgress).unwrap()
    };
    (with(1), with(2))
}
