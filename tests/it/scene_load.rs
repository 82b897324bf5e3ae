//! Scene loading through the public API: small glTF/GLB/OBJ/TOML files built in a temp dir,
//! malformed inputs (each error names the file and the problem), and the real scenes in
//! `../shared/scenes`.
use glam::Vec3;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tonemeter::color::luminance;
use tonemeter::scene::{self, DiffusorSource, Light, SceneDesc, Specular};
use tonemeter::scene_builder::base64;

/// CI layout: the repo clone with `shared/` beside it (`../shared`). A git worktree under
/// `/work/wt/NAME` has it one level further up, so fall back to `../../shared`.
const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");
const SHARED_WT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared");

fn shared(rel: &str) -> PathBuf {
    let p = Path::new(SHARED).join(rel);
    if p.exists() {
        return p;
    }
    let q = Path::new(SHARED_WT).join(rel);
    assert!(
        q.exists(),
        "shared scene file {rel} not found beside the repo ({SHARED})"
    );
    q
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-4
}

#[test]
fn staircase_glb_loads() {
    let t0 = Instant::now();
    let s = scene::load(&shared("scenes/staircase/staircase.glb")).expect("staircase loads");
    eprintln!(
        "staircase.glb load time: {:.3} s",
        t0.elapsed().as_secs_f64()
    );
    // The file holds 262,663 triangles (SOURCES.md); 155 of them have exactly zero area in
    // world space (collinear or coincident vertices from the source OBJs) and are dropped.
    assert_eq!(s.triangle_count(), 262_663 - 155);
    assert!(
        s.warnings.iter().any(|w| w.contains("155 with zero area")),
        "{:?}",
        s.warnings
    );
    assert_eq!(s.cameras.len(), 1);
    assert_eq!(s.materials.len(), 25);
    assert_eq!(s.textures.len(), 9);
    assert_eq!(s.diffusors.len(), 5);
    let d = |n: &str| {
        s.diffusors
            .iter()
            .find(|d| d.name == n)
            .unwrap_or_else(|| panic!("diffusor {n}"))
    };
    for n in [
        "stair_tread",
        "floor",
        "back_wall",
        "camera_to_light",
        "under_light",
    ] {
        assert_eq!(d(n).source, DiffusorSource::Gltf);
    }
    for (n, p) in [
        ("stair_tread", Vec3::new(1.30, 0.320871, -1.20)),
        ("back_wall", Vec3::new(0.846, 4.226, -5.177236)),
        ("camera_to_light", Vec3::new(0.0324209, 1.52673, 4.60)),
        ("under_light", Vec3::new(-0.481175, 6.14059, -1.65275)),
    ] {
        assert!(close(d(n).position, p), "{n}: {:?}", d(n).position);
    }
    assert!(close(d("stair_tread").normal, Vec3::Y));
    assert!(close(d("floor").normal, Vec3::Y));
    assert!(close(d("floor").position, Vec3::new(0.20, 0.026438, -1.10)));
    assert!(
        close(d("back_wall").normal, Vec3::Z),
        "{:?}",
        d("back_wall").normal
    );
    assert!(close(d("under_light").normal, Vec3::Y));
    assert!(close(
        d("camera_to_light").normal,
        Vec3::new(-0.061006, 0.666825, -0.742713).normalize()
    ));
    let light = s
        .materials
        .iter()
        .find(|m| m.name == "AreaLight")
        .expect("AreaLight");
    assert_eq!(light.emission_cd_m2, [3000.0; 3]);
    assert!(!light.double_sided);
    assert!(s.has_light());
    let cam = &s.cameras[0];
    let fwd = cam.world_from_camera.transform_vector3(Vec3::NEG_Z);
    // SOURCES.md gives the forward and up to 5 digits.
    assert!(
        (fwd - Vec3::new(-0.00765, 0.04506, -0.99896)).length() < 1e-4,
        "{fwd:?}"
    );
    let up = cam.world_from_camera.transform_vector3(Vec3::Y);
    assert!(
        (up - Vec3::new(0.00034, 0.99898, 0.04505)).length() < 1e-4,
        "{up:?}"
    );
    assert!(close(
        cam.world_from_camera.transform_point3(Vec3::ZERO),
        Vec3::new(0.0324209, 1.52673, 4.88197)
    ));
    assert_eq!(cam.aspect_ratio, Some(0.5625));
    assert!((cam.yfov_rad - 1.0217852).abs() < 1e-5);
    // The glass is read as transmissive, bounding a volume (KHR_materials_volume with a
    // thickness): its surfaces refract.
    let glass = s.materials.iter().find(|m| m.name == "Glass").unwrap();
    assert_eq!(glass.transmission, 1.0);
    assert!(!glass.thin_walled);
    assert!(
        !s.warnings.iter().any(|w| w.contains("KHR_materials_volume")),
        "{:?}",
        s.warnings
    );
}

// ------------------------------------------------------------------ helpers

/// A fresh scratch folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "tonemeter-scene-load-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Builds the binary buffer, buffer views and accessors of a test glTF.
#[derive(Default)]
struct G {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl G {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }
    fn vec3(&mut self, v: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        // glTF requires min/max on POSITION (the gltf crate checks); NaN becomes JSON null.
        let lo: Vec<f32> = (0..3)
            .map(|k| v.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min))
            .collect();
        let hi: Vec<f32> = (0..3)
            .map(|k| v.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max))
            .collect();
        self.accessors.push(json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC3", "min": lo, "max": hi}));
        self.accessors.len() - 1
    }
    fn vec2(&mut self, v: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": "VEC2"}),
        );
        self.accessors.len() - 1
    }
    fn idx16(&mut self, i: &[u16]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5123, "count": i.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }
    fn idx8(&mut self, i: &[u8]) -> usize {
        let view = self.view(i);
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5121, "count": i.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }
    /// A unit right triangle in the XY plane (CCW seen from +Z) with NORMAL +Z; returns the
    /// primitive's attributes and indices.
    fn triangle(&mut self) -> Value {
        let p = self.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let n = self.vec3(&[[0.0, 0.0, 1.0]; 3]);
        let i = self.idx16(&[0, 1, 2]);
        json!({"attributes": {"POSITION": p, "NORMAL": n}, "indices": i})
    }
    fn finish(&self, mut doc: Value, buffer: Value) -> Value {
        doc["asset"] = json!({"version": "2.0"});
        doc["buffers"] = json!([buffer]);
        doc["bufferViews"] = Value::Array(self.views.clone());
        doc["accessors"] = Value::Array(self.accessors.clone());
        doc
    }
    /// `.gltf` with the buffer as a base64 data URI.
    fn write_data_uri(&self, dir: &Path, name: &str, doc: Value) -> PathBuf {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        let doc = self.finish(doc, json!({"byteLength": self.bin.len(), "uri": uri}));
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
        p
    }
    /// `.gltf` with an external `.bin` beside it.
    fn write_external(&self, dir: &Path, name: &str, doc: Value) -> PathBuf {
        let bin_name = format!("{name}.bin");
        std::fs::write(dir.join(&bin_name), &self.bin).unwrap();
        let doc = self.finish(doc, json!({"byteLength": self.bin.len(), "uri": bin_name}));
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
        p
    }
    /// A hand-assembled `.glb`.
    fn glb_bytes(&self, doc: Value) -> Vec<u8> {
        let doc = self.finish(doc, json!({"byteLength": self.bin.len()}));
        let mut json = serde_json::to_vec(&doc).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// One node with one triangle mesh; `node` extends the node JSON.
fn one_triangle_doc(g: &mut G, node: Value) -> Value {
    let prim = g.triangle();
    let mut n = json!({"mesh": 0});
    if let (Some(n), Some(extra)) = (n.as_object_mut(), node.as_object()) {
        for (k, v) in extra {
            n.insert(k.clone(), v.clone());
        }
    }
    json!({"scene": 0, "scenes": [{"nodes": [0]}], "nodes": [n], "meshes": [{"primitives": [prim]}]})
}

fn err_text(r: tonemeter::Result<SceneDesc>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

/// The error names the file and says `word`.
fn assert_err(r: tonemeter::Result<SceneDesc>, file: &str, word: &str) {
    let msg = err_text(r);
    assert!(msg.contains(file), "message does not name {file}: {msg}");
    assert!(
        msg.to_lowercase().contains(&word.to_lowercase()),
        "message does not say '{word}': {msg}"
    );
}

fn geometric_normal(s: &SceneDesc, mesh: usize, tri: usize) -> Vec3 {
    let m = &s.meshes[mesh];
    let [a, b, c] = m.indices[tri].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

// ------------------------------------------------------------------ glTF: geometry

#[test]
fn gltf_hierarchy_world_positions() {
    let dir = tmp("hierarchy");
    let mut g = G::default();
    let prim = g.triangle();
    // parent: TRS; child: a matrix (column-major) translating by +1 Y.
    let child_m = [
        1.0, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 1., 0., 1.,
    ];
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "parent", "translation": [1.0, 2.0, 3.0], "scale": [2.0, 2.0, 2.0], "children": [1]},
            {"name": "child", "matrix": child_m, "mesh": 0}
        ],
        "meshes": [{"name": "tri", "primitives": [prim]}]
    });
    let p = g.write_data_uri(&dir, "h.gltf", doc);
    let s = scene::load(&p).unwrap();
    assert_eq!(s.meshes.len(), 1);
    let m = &s.meshes[0];
    assert_eq!(m.name, "tri");
    assert!(
        close(m.positions[0], Vec3::new(1.0, 4.0, 3.0)),
        "{:?}",
        m.positions
    );
    assert!(close(m.positions[1], Vec3::new(3.0, 4.0, 3.0)));
    assert!(close(m.positions[2], Vec3::new(1.0, 6.0, 3.0)));
    assert!(close(m.normals.as_ref().unwrap()[0], Vec3::Z));
    // default material (glTF spec defaults)
    let mat = &s.materials[m.material];
    assert_eq!(mat.name, "default");
    assert_eq!(mat.base_color, [1.0; 3]);
    assert_eq!((mat.metallic, mat.roughness), (1.0, 1.0));
}

#[test]
fn gltf_negative_scale_flips_winding() {
    let dir = tmp("mirror");
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({"scale": [-1.0, 1.0, 1.0]}));
    let s = scene::load(&g.write_data_uri(&dir, "m.gltf", doc)).unwrap();
    let shading = s.meshes[0].normals.as_ref().unwrap()[0];
    assert!(close(shading, Vec3::Z), "{shading:?}");
    let geo = geometric_normal(&s, 0, 0);
    assert!(
        close(geo, Vec3::Z),
        "winding not flipped: geometric normal {geo:?}"
    );

    // Without the mirror, the winding is kept as is.
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({}));
    let s = scene::load(&g.write_data_uri(&dir, "n.gltf", doc)).unwrap();
    assert!(close(geometric_normal(&s, 0, 0), Vec3::Z));
    assert_eq!(s.meshes[0].indices[0], [0, 1, 2]);
}

#[test]
fn gltf_strip_fan_u8_indices_and_points_skipped() {
    let dir = tmp("modes");
    let mut g = G::default();
    let p = g.vec3(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ]);
    let strip = g.idx8(&[0, 1, 2, 3]);
    let fan = g.idx16(&[0, 1, 3, 2]);
    let doc = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": p}, "indices": strip, "mode": 5},
            {"attributes": {"POSITION": p}, "indices": fan, "mode": 6},
            {"attributes": {"POSITION": p}, "mode": 0},
            {"attributes": {"POSITION": p}, "indices": strip, "mode": 4}
        ]}]
    });
    let s = scene::load(&g.write_data_uri(&dir, "modes.gltf", doc)).unwrap();
    // strip: 2 triangles, fan: 2, points: skipped, list: 1 of 4 indices (the rest warned).
    assert_eq!(s.meshes.len(), 3);
    assert_eq!(s.meshes[0].indices.len(), 2);
    assert_eq!(s.meshes[1].indices.len(), 2);
    assert_eq!(s.meshes[2].indices.len(), 1);
    assert!(s.meshes[0].normals.is_none(), "no NORMAL = flat shading");
    for m in 0..2 {
        for t in 0..2 {
            assert!(
                close(geometric_normal(&s, m, t), Vec3::Z),
                "mesh {m} tri {t} faces {:?}",
                geometric_normal(&s, m, t)
            );
        }
    }
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("modes.gltf") && w.contains("Points")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn gltf_degenerate_triangles_dropped_with_one_warning() {
    let dir = tmp("degenerate");
    let mut g = G::default();
    let p = g.vec3(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
    ]);
    let i = g.idx16(&[0, 1, 2, 0, 0, 1, 0, 1, 3]);
    let doc = json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    let s = scene::load(&g.write_data_uri(&dir, "d.gltf", doc)).unwrap();
    assert_eq!(s.triangle_count(), 1);
    let w: Vec<&String> = s
        .warnings
        .iter()
        .filter(|w| w.contains("degenerate"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", s.warnings);
    assert!(
        w[0].contains("1 with a repeated index, 1 with zero area"),
        "{w:?}"
    );
}

#[test]
fn gltf_data_uri_external_buffer_and_glb_agree() {
    let dir = tmp("buffers");
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({"translation": [0.0, 0.0, -2.0]}));
    let a = scene::load(&g.write_data_uri(&dir, "a.gltf", doc.clone())).unwrap();
    let b = scene::load(&g.write_external(&dir, "b.gltf", doc.clone())).unwrap();
    let glb = dir.join("c.glb");
    std::fs::write(&glb, g.glb_bytes(doc)).unwrap();
    let c = scene::load(&glb).unwrap();
    for s in [&a, &b, &c] {
        assert_eq!(s.meshes[0].positions, a.meshes[0].positions);
        assert!(close(s.meshes[0].positions[1], Vec3::new(1.0, 0.0, -2.0)));
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    }
}

// ------------------------------------------------------------------ glTF: lights, cameras, materials

#[test]
fn gltf_punctual_lights_in_photometric_units() {
    let dir = tmp("lights");
    let mut g = G::default();
    let prim = g.triangle();
    let s45 = std::f32::consts::FRAC_1_SQRT_2;
    let doc = json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "name": "bulb", "intensity": 100.0, "color": [1.0, 0.5, 0.25], "range": 10.0},
            {"type": "spot", "intensity": 1200.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
            {"type": "directional", "intensity": 5000.0}
        ]}},
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"mesh": 0},
            {"translation": [1.0, 2.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            // rotated −90° about X: −Z turns to −Y (pointing down)
            {"name": "spotnode", "translation": [0.0, 3.0, 0.0], "rotation": [-s45, 0.0, 0.0, s45],
             "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"extensions": {"KHR_lights_punctual": {"light": 2}}}
        ],
        "meshes": [{"primitives": [prim]}]
    });
    let s = scene::load(&g.write_data_uri(&dir, "l.gltf", doc)).unwrap();
    assert_eq!(s.lights.len(), 3);
    match &s.lights[0] {
        Light::Point {
            name,
            position,
            intensity_cd,
        } => {
            assert_eq!(name, "bulb");
            assert!(close(*position, Vec3::new(1.0, 2.0, 3.0)));
            assert_eq!(*intensity_cd, [100.0, 50.0, 25.0]);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[1] {
        Light::Spot {
            name,
            position,
            direction,
            intensity_cd,
            inner_cone_rad,
            outer_cone_rad,
        } => {
            assert_eq!(name, "spotnode");
            assert!(close(*position, Vec3::new(0.0, 3.0, 0.0)));
            assert!(close(*direction, Vec3::NEG_Y), "{direction:?}");
            assert_eq!(*intensity_cd, [1200.0; 3]);
            assert_eq!((*inner_cone_rad, *outer_cone_rad), (0.2, 0.5));
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[2] {
        Light::Directional {
            direction,
            illuminance_lux,
            ..
        } => {
            assert!(close(*direction, Vec3::NEG_Z));
            assert_eq!(*illuminance_lux, [5000.0; 3]);
        }
        l => panic!("{l:?}"),
    }
    assert!(
        s.warnings.iter().any(|w| w.contains("range ignored")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn gltf_cameras_names_and_scale_stripped() {
    let dir = tmp("cameras");
    let mut g = G::default();
    let prim = g.triangle();
    let doc = json!({
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "cameras": [
            {"name": "hero", "type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.1}},
            {"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}},
            {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}
        ],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, 1.0, 5.0], "scale": [2.0, 2.0, 2.0]},
            {"camera": 1},
            {"camera": 2}
        ],
        "meshes": [{"primitives": [prim]}]
    });
    let s = scene::load(&g.write_data_uri(&dir, "c.gltf", doc)).unwrap();
    assert_eq!(s.cameras.len(), 2);
    let c = &s.cameras[0];
    assert_eq!(c.name, "hero");
    assert_eq!((c.yfov_rad, c.aspect_ratio), (0.8, Some(1.5)));
    assert!(close(
        c.world_from_camera.transform_point3(Vec3::ZERO),
        Vec3::new(0.0, 1.0, 5.0)
    ));
    assert!(
        (c.world_from_camera.transform_vector3(Vec3::X).length() - 1.0).abs() < 1e-6,
        "scale not stripped"
    );
    assert_eq!(s.cameras[1].name, "camera1");
    assert_eq!(s.cameras[1].aspect_ratio, None);
    assert_eq!(s.camera(Some("hero")).map(|c| c.yfov_rad), Some(0.8));
    assert!(
        s.warnings.iter().any(|w| w.contains("orthographic")),
        "{:?}",
        s.warnings
    );
}

fn png_bytes() -> Vec<u8> {
    let img = image::RgbaImage::from_raw(2, 1, vec![255, 0, 0, 255, 0, 0, 255, 128]).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn gltf_materials_emission_strength_alpha_and_texture() {
    let dir = tmp("materials");
    let mut g = G::default();
    let mut prim_a = g.triangle();
    let uv = g.vec2(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    prim_a["attributes"]["TEXCOORD_0"] = json!(uv);
    prim_a["material"] = json!(0);
    let mut prim_b = g.triangle();
    prim_b["material"] = json!(1);
    std::fs::write(dir.join("tex.png"), png_bytes()).unwrap();
    let doc = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_transmission"],
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [prim_a, prim_b]}],
        "images": [{"uri": "tex.png"}],
        "textures": [{"source": 0}],
        "materials": [
            {"name": "lamp", "doubleSided": true, "alphaMode": "MASK",
             "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 0.5], "metallicFactor": 0.2,
                                      "roughnessFactor": 0.7, "baseColorTexture": {"index": 0}},
             "emissiveFactor": [1.0, 0.5, 0.0],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 40.0}}},
            {"name": "glassy", "alphaMode": "BLEND",
             "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}}
        ]
    });
    let s = scene::load(&g.write_data_uri(&dir, "mat.gltf", doc)).unwrap();
    let lamp = &s.materials[0];
    assert_eq!(lamp.name, "lamp");
    assert_eq!(lamp.base_color, [0.5, 0.25, 1.0]);
    assert_eq!(lamp.alpha, 0.5);
    assert_eq!((lamp.metallic, lamp.roughness), (0.2, 0.7));
    assert_eq!(lamp.emission_cd_m2, [40.0, 20.0, 0.0]);
    assert!(lamp.double_sided);
    assert_eq!(lamp.alpha_mode, tonemeter::scene::AlphaMode::Mask(0.5));
    let t = &s.textures[lamp.base_color_texture.unwrap().texture];
    assert_eq!((t.width, t.height), (2, 1));
    assert_eq!(t.rgba8, vec![[255, 0, 0, 255], [0, 0, 255, 128]]);
    assert_eq!(
        s.meshes[0].uvs.as_ref().unwrap()[2],
        glam::Vec2::new(0.0, 1.0)
    );
    let glassy = &s.materials[1];
    assert!(!glassy.is_emissive() && !glassy.double_sided);
    assert_eq!(glassy.alpha_mode, tonemeter::scene::AlphaMode::Blend);
    assert_eq!(glassy.base_color, [1.0; 3]);
    assert_eq!(glassy.transmission, 1.0);
    assert!(
        !s.warnings.iter().any(|w| w.contains("BLEND")),
        "BLEND is rendered, not warned about: {:?}",
        s.warnings
    );
    assert!(s.has_light());
}

#[test]
fn gltf_diffusor_extras_all_forms_and_sky() {
    let dir = tmp("diffusors");
    let mut g = G::default();
    let prim = g.triangle();
    let s45 = std::f32::consts::FRAC_1_SQRT_2;
    let doc = json!({
        "scenes": [{"nodes": [0, 1], "extras": {"tonemeter": {"sky_luminance_cd_m2": 500.0, "sky_color": [1.0, 0.5, 0.25]}}}],
        "nodes": [
            {"mesh": 0},
            {"name": "group", "translation": [0.0, 1.0, 0.0], "children": [2, 3, 4, 5, 6]},
            {"name": "probeA", "translation": [1.0, 0.0, 0.0], "extras": {"diffusor": true}},
            {"name": "nodeB", "extras": {"diffusor": {"name": "custom", "normal": [0.0, 0.0, 2.0]}}},
            // +90° about X takes +Y to +Z
            {"name": "tilted", "rotation": [s45, 0.0, 0.0, s45], "extras": {"diffusor": {}}},
            {"name": "notone", "extras": {"diffusor": false, "other": 1}},
            {"extras": {"diffusor": true}, "mesh": 0}
        ],
        "meshes": [{"primitives": [prim]}]
    });
    let s = scene::load(&g.write_data_uri(&dir, "probes.gltf", doc)).unwrap();
    let names: Vec<&str> = s.diffusors.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["probeA", "custom", "tilted", "diffusor3"]);
    assert!(s.diffusors.iter().all(|d| d.source == DiffusorSource::Gltf));
    assert!(close(s.diffusors[0].position, Vec3::new(1.0, 1.0, 0.0)));
    assert!(close(s.diffusors[0].normal, Vec3::Y));
    assert!(close(s.diffusors[1].normal, Vec3::Z));
    assert!(
        close(s.diffusors[2].normal, Vec3::Z),
        "{:?}",
        s.diffusors[2].normal
    );
    assert_eq!(s.meshes.len(), 2, "a diffusor node's mesh is kept too");
    let sky = s.sky_cd_m2.unwrap();
    assert!((luminance(sky) - 500.0).abs() < 1e-2);
    assert!((sky[0] / sky[1] - 2.0).abs() < 1e-4);
}

// ------------------------------------------------------------------ glTF: malformed

#[test]
fn gltf_errors_name_file_and_problem() {
    let dir = tmp("gltf-errors");
    // missing file
    assert_err(
        scene::load(&dir.join("nope.gltf")),
        "nope.gltf",
        "no such file",
    );
    // invalid JSON
    let p = dir.join("bad.gltf");
    std::fs::write(&p, "{ \"asset\": { \"version\": \"2.0\" },\n  oops }").unwrap();
    let msg = err_text(scene::load(&p));
    assert!(
        msg.contains("bad.gltf") && msg.contains("invalid JSON") && msg.contains("line 2"),
        "{msg}"
    );
    // truncated GLB and wrong magic
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({}));
    let glb = g.glb_bytes(doc.clone());
    let p = dir.join("cut.glb");
    std::fs::write(&p, &glb[..glb.len() / 2]).unwrap();
    assert_err(scene::load(&p), "cut.glb", "truncated");
    let p = dir.join("tiny.glb");
    std::fs::write(&p, &glb[..7]).unwrap();
    assert_err(scene::load(&p), "tiny.glb", "truncated");
    let mut wrong = glb.clone();
    wrong[3] = b'X';
    let p = dir.join("magic.glb");
    std::fs::write(&p, &wrong).unwrap();
    assert_err(scene::load(&p), "magic.glb", "magic");
    // accessor index out of range
    let mut d = doc.clone();
    d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    assert_err(
        scene::load(&g.write_data_uri(&dir, "acc.gltf", d)),
        "acc.gltf",
        "accessor index 99 out of range",
    );
    let mut d = doc.clone();
    d["meshes"][0]["primitives"][0]["indices"] = json!(7);
    assert_err(
        scene::load(&g.write_data_uri(&dir, "acc2.gltf", d)),
        "acc2.gltf",
        "out of range",
    );
    // unsupported required extension
    let mut d = doc.clone();
    d["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    assert_err(
        scene::load(&g.write_data_uri(&dir, "ext.gltf", d)),
        "ext.gltf",
        "KHR_draco_mesh_compression",
    );
}

#[test]
fn gltf_hostile_data_errors() {
    let dir = tmp("gltf-hostile");
    // triangle index ≥ vertex count
    let mut g = G::default();
    let p = g.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let i = g.idx16(&[0, 1, 5]);
    let doc = json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    let msg = err_text(scene::load(&g.write_data_uri(&dir, "idx.gltf", doc)));
    assert!(
        msg.contains("idx.gltf")
            && msg.contains("vertex count")
            && msg.contains("meshes[0].primitives[0]"),
        "{msg}"
    );
    // NaN position
    let mut g = G::default();
    let p = g.vec3(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let doc = json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}}]}]});
    assert_err(
        scene::load(&g.write_data_uri(&dir, "nan.gltf", doc)),
        "nan.gltf",
        "NaN",
    );
    // accessor count larger than its buffer view (the gltf crate's reader would panic)
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({}));
    let mut d = g.finish(doc, json!({}));
    d["accessors"][0]["count"] = json!(1_000_000);
    let mut g2 = G {
        bin: g.bin.clone(),
        views: vec![],
        accessors: vec![],
    };
    g2.views = d["bufferViews"].as_array().unwrap().clone();
    g2.accessors = d["accessors"].as_array().unwrap().clone();
    let p = g2.write_data_uri(
        &dir,
        "count.gltf",
        json!({"scenes": d["scenes"], "nodes": d["nodes"], "meshes": d["meshes"]}),
    );
    assert_err(scene::load(&p), "count.gltf", "bufferViews");
    // spot cone angles out of order
    let mut g = G::default();
    let mut doc = one_triangle_doc(&mut g, json!({}));
    doc["extensions"] = json!({"KHR_lights_punctual": {"lights": [
        {"type": "spot", "intensity": 1.0, "spot": {"innerConeAngle": 0.6, "outerConeAngle": 0.5}}]}});
    doc["nodes"][0]["extensions"] = json!({"KHR_lights_punctual": {"light": 0}});
    assert_err(
        scene::load(&g.write_data_uri(&dir, "cone.gltf", doc)),
        "cone.gltf",
        "innerConeAngle",
    );
    // diffusor of a wrong form
    let mut g = G::default();
    let doc = one_triangle_doc(&mut g, json!({"extras": {"diffusor": "yes"}}));
    assert_err(
        scene::load(&g.write_data_uri(&dir, "dform.gltf", doc)),
        "dform.gltf",
        "nodes[0].extras.diffusor",
    );
    let mut g = G::default();
    let doc = one_triangle_doc(
        &mut g,
        json!({"extras": {"diffusor": {"normal": [0, 0, 0]}}}),
    );
    assert_err(
        scene::load(&g.write_data_uri(&dir, "dzero.gltf", doc)),
        "dzero.gltf",
        "zero",
    );
    // a diffusor normal or a sky colour that is not three numbers
    for (i, normal) in [
        json!([0, 1]),
        json!([0, 1, 0, 0]),
        json!([0, "1", 0]),
        json!("up"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut g = G::default();
        let doc = one_triangle_doc(&mut g, json!({"extras": {"diffusor": {"normal": normal}}}));
        let file = format!("dnormal{i}.gltf");
        assert_err(
            scene::load(&g.write_data_uri(&dir, &file, doc)),
            &file,
            "(nodes[0].extras.diffusor): 'normal' must be an array of 3 numbers",
        );
    }
    for (i, color) in [
        json!([1, 1]),
        json!([1, 1, null]),
        json!([1, -1, 1]),
        json!(1),
    ]
    .into_iter()
    .enumerate()
    {
        let mut g = G::default();
        let mut doc = one_triangle_doc(&mut g, json!({}));
        doc["scenes"][0]["extras"] =
            json!({"tonemeter": {"sky_luminance_cd_m2": 1.0, "sky_color": color}});
        let file = format!("skycolor{i}.gltf");
        assert_err(
            scene::load(&g.write_data_uri(&dir, &file, doc)),
            &file,
            "(scenes[0].extras.tonemeter): 'sky_color' must be 3 non-negative numbers",
        );
    }
}

#[test]
fn gltf_texture_missing_or_escaping() {
    let dir = tmp("textures");
    let inner = dir.join("scene");
    std::fs::create_dir_all(&inner).unwrap();
    std::fs::write(dir.join("outside.png"), png_bytes()).unwrap();
    for (file, uri, word) in [
        ("miss.gltf", "missing.png", "not found"),
        ("esc.gltf", "../outside.png", "outside"),
        ("dir.gltf", ".", "directory"),
    ] {
        let mut g = G::default();
        let mut doc = one_triangle_doc(&mut g, json!({}));
        doc["meshes"][0]["primitives"][0]["material"] = json!(0);
        doc["images"] = json!([{"uri": uri}]);
        doc["textures"] = json!([{"source": 0}]);
        doc["materials"] =
            json!([{"name": "wood", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
        let msg = err_text(scene::load(&g.write_data_uri(&inner, file, doc)));
        assert!(
            msg.contains(file) && msg.contains(word) && msg.contains("wood"),
            "{msg}"
        );
        if uri != "." {
            assert!(msg.contains(uri), "{msg}");
        }
    }
}

// ------------------------------------------------------------------ OBJ and sidecars

/// `scenes/cornell_box.toml` as committed. Its geometry path is repo-relative
/// (`../shared` beside the repo, as in CI); in a worktree where that does not resolve, the
/// same text is loaded from a temp copy with the path pointed at the shared file.
fn cornell_sidecar() -> PathBuf {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_box.toml");
    if Path::new(SHARED).exists() {
        return committed;
    }
    let text = std::fs::read_to_string(&committed).unwrap();
    let obj = shared("scenes/cornell_box/cornell_box.obj");
    let rel = "../../shared/scenes/cornell_box/cornell_box.obj";
    assert!(text.contains(rel), "cornell_box.toml no longer names {rel}");
    let dir = tmp("cornell");
    let p = dir.join("cornell_box.toml");
    std::fs::write(&p, text.replace(rel, &obj.display().to_string())).unwrap();
    p
}

#[test]
fn cornell_box_sidecar_loads() {
    let s = scene::load(&cornell_sidecar()).unwrap();
    assert_eq!(s.triangle_count(), 36);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let light = s.materials.iter().find(|m| m.name == "light").unwrap();
    assert!((luminance(light.emission_cd_m2) - 2230.0).abs() < 0.1);
    assert!(!light.double_sided);
    let white = s.materials.iter().find(|m| m.name == "white").unwrap();
    assert!(!white.is_emissive());
    assert!(s.has_light());
    // millimetres → metres
    let top = s
        .meshes
        .iter()
        .flat_map(|m| &m.positions)
        .map(|p| p.y)
        .fold(0.0f32, f32::max);
    assert!((top - 0.5488).abs() < 1e-5, "{top}");
    // the light quad faces down (front face = CCW)
    let li = s
        .meshes
        .iter()
        .position(|m| s.materials[m.material].name == "light")
        .unwrap();
    assert!(close(geometric_normal(&s, li, 0), Vec3::NEG_Y));
    let cam = s.camera(None).unwrap();
    assert_eq!(cam.name, "main");
    assert!(close(
        cam.world_from_camera.transform_point3(Vec3::ZERO),
        Vec3::new(0.278, 0.273, -0.8)
    ));
    assert!(close(
        cam.world_from_camera.transform_vector3(Vec3::NEG_Z),
        Vec3::Z
    ));
    assert!(close(
        cam.world_from_camera.transform_vector3(Vec3::Y),
        Vec3::Y
    ));
    assert!((cam.yfov_rad - 39.3f32.to_radians()).abs() < 1e-6);
    assert_eq!(s.hints.resolution, Some((256, 256)));
    assert_eq!(s.hints.spp, Some(64));
    assert_eq!(s.diffusors.len(), 3);
    assert!(s
        .diffusors
        .iter()
        .all(|d| d.source == DiffusorSource::Sidecar));
    assert!(close(s.diffusors[0].normal, Vec3::Y));
    assert!(close(s.diffusors[2].normal, Vec3::NEG_Z));
    // probes are 1 mm off their surfaces
    assert!((s.diffusors[0].position.y - 0.001).abs() < 1e-6);
    assert!((s.diffusors[1].position.y - 0.166).abs() < 1e-6);
    assert!((0.5592 - s.diffusors[2].position.z - 0.001).abs() < 1e-6);
}

const MTL: &str = "newmtl lamp\nKd 0.5 0.5 0.5\nKe 10 5 0\n\nnewmtl shiny\nKd 0.2 0.3 0.4\nKs 0.04 0.04 0.04\nNs 98\nmap_Kd tex.png\n";
const OBJ: &str =
    "mtllib m.mtl\nv 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n\
o plain\nf 1 2 3\no quad\nusemtl shiny\nf 1/1/1 2/2/1 3/3/1 4/4/1\nusemtl lamp\nf 1//1 3//1 4//1\n";

#[test]
fn obj_materials_units_uvs_and_auto_sidecar() {
    let dir = tmp("obj");
    std::fs::write(dir.join("m.mtl"), MTL).unwrap();
    std::fs::write(dir.join("tex.png"), png_bytes()).unwrap();
    let obj = dir.join("quad.obj");
    std::fs::write(&obj, OBJ).unwrap();
    let s = scene::load(&obj).unwrap();
    assert!(s.cameras.is_empty() && s.lights.is_empty());
    assert_eq!(s.triangle_count(), 4);
    let shiny = s.materials.iter().find(|m| m.name == "shiny").unwrap();
    assert_eq!(shiny.base_color, [0.2, 0.3, 0.4]);
    assert_eq!(shiny.specular, Specular::Constant([0.04; 3]));
    assert_eq!(shiny.metallic, 0.0);
    assert!(
        (shiny.roughness - 0.02f32.sqrt().sqrt()).abs() < 1e-6,
        "{}",
        shiny.roughness
    ); // Ns 98 → alpha 0.1414
    assert!(shiny.base_color_texture.is_some());
    let lamp = s.materials.iter().find(|m| m.name == "lamp").unwrap();
    assert_eq!(lamp.emission_cd_m2, [10.0, 5.0, 0.0]);
    assert_eq!(lamp.specular, Specular::NONE);
    let quad = s
        .meshes
        .iter()
        .find(|m| s.materials[m.material].name == "shiny")
        .unwrap();
    let uvs = quad.uvs.as_ref().unwrap();
    let i = quad
        .positions
        .iter()
        .position(|p| *p == Vec3::new(2.0, 2.0, 0.0))
        .unwrap();
    assert_eq!(uvs[i], glam::Vec2::new(1.0, 0.0), "v flipped");
    assert!(close(quad.normals.as_ref().unwrap()[0], Vec3::Z));
    let plain = s.meshes.iter().find(|m| m.name == "plain").unwrap();
    assert_eq!(s.materials[plain.material].base_color, [0.8; 3]);
    assert_eq!(s.materials[plain.material].name, "default");

    // A sidecar of the same stem is picked up, with units and additions.
    std::fs::write(
        dir.join("quad.toml"),
        "geometry = \"quad.obj\"\nmetres_per_unit = 0.5\n[sky]\nluminance_cd_m2 = 100.0\ncolor = [1.0, 0.5, 0.25]\n\
[[light]]\ntype = \"spot\"\nposition = [0.0, 2.0, 0.0]\ndirection = [0.0, -2.0, 0.0]\nintensity_cd = 50.0\nouter_cone_deg = 30.0\n\
[[light]]\ntype = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nilluminance_lux = 1000.0\ncolor = [1.0, 0.9, 0.8]\n\
[[emitter]]\nmaterial = \"lamp\"\nluminance_cd_m2 = 20.0\ndouble_sided = true\n",
    )
    .unwrap();
    let s = scene::load(&obj).unwrap();
    assert!(s
        .meshes
        .iter()
        .flat_map(|m| &m.positions)
        .all(|p| p.x <= 1.0));
    assert!((luminance(s.sky_cd_m2.unwrap()) - 100.0).abs() < 1e-3);
    match &s.lights[0] {
        Light::Spot {
            direction,
            intensity_cd,
            inner_cone_rad,
            outer_cone_rad,
            name,
            ..
        } => {
            assert_eq!(name, "light0");
            assert!(close(*direction, Vec3::NEG_Y));
            assert_eq!(*intensity_cd, [50.0; 3]);
            assert_eq!(*inner_cone_rad, 0.0);
            assert!((outer_cone_rad - 30f32.to_radians()).abs() < 1e-6);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[1] {
        Light::Directional {
            illuminance_lux, ..
        } => assert!((luminance(*illuminance_lux) - 1000.0).abs() < 1e-2),
        l => panic!("{l:?}"),
    }
    let lamp = s.materials.iter().find(|m| m.name == "lamp").unwrap();
    assert!((luminance(lamp.emission_cd_m2) - 20.0).abs() < 1e-4);
    assert!(
        (lamp.emission_cd_m2[0] / lamp.emission_cd_m2[1] - 2.0).abs() < 1e-4,
        "keeps the Ke colour"
    );
    assert!(lamp.double_sided);
}

#[test]
fn obj_errors_name_file_line_and_texture() {
    let dir = tmp("obj-errors");
    std::fs::write(dir.join("m.mtl"), MTL).unwrap();
    // missing map_Kd texture
    let obj = dir.join("notex.obj");
    std::fs::write(&obj, OBJ).unwrap();
    let msg = err_text(scene::load(&obj));
    assert!(
        msg.contains("notex.obj")
            && msg.contains("tex.png")
            && msg.contains("m.mtl")
            && msg.contains("not found"),
        "{msg}"
    );
    // texture outside the MTL's folder
    std::fs::write(dir.join("esc.mtl"), "newmtl a\nmap_Kd ../../etc/passwd\n").unwrap();
    let obj = dir.join("esc.obj");
    std::fs::write(
        &obj,
        "mtllib esc.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    )
    .unwrap();
    assert_err(scene::load(&obj), "esc.obj", "outside");
    // a face referring to a missing vertex, with the line
    let obj = dir.join("face.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n").unwrap();
    let msg = err_text(scene::load(&obj));
    assert!(
        msg.contains("face.obj") && msg.contains("line 5") && msg.contains("does not exist"),
        "{msg}"
    );
    // a malformed number, with the line
    let obj = dir.join("num.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let msg = err_text(scene::load(&obj));
    assert!(msg.contains("num.obj") && msg.contains("line 2"), "{msg}");
    // NaN position
    let obj = dir.join("nan.obj");
    std::fs::write(&obj, "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let msg = err_text(scene::load(&obj));
    assert!(
        msg.contains("nan.obj") && msg.contains("NaN") && msg.contains("line 2"),
        "{msg}"
    );
    // `usemtl` without a name
    let obj = dir.join("usemtl.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl\nf 1 2 3\n").unwrap();
    let msg = err_text(scene::load(&obj));
    assert!(
        msg.contains("usemtl.obj") && msg.contains("line 4") && msg.contains("material"),
        "{msg}"
    );
    // missing MTL
    let obj = dir.join("nomtl.obj");
    std::fs::write(
        &obj,
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    assert_err(scene::load(&obj), "gone.mtl", "not found");
}

#[test]
fn sidecar_errors_name_file_and_line() {
    let dir = tmp("sidecar-errors");
    std::fs::write(dir.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let case = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        scene::load(&p)
    };
    let msg = err_text(case("unknown.toml", "geometry = \"tri.obj\"\n\n[camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 0]\nyfov_deg = 40\nfov = 3\n"));
    assert!(
        msg.contains("unknown.toml")
            && msg.contains("unknown field")
            && msg.contains("fov")
            && msg.contains("line 7 column 1"),
        "{msg}"
    );
    let msg = err_text(case(
        "type.toml",
        "geometry = \"tri.obj\"\nmetres_per_unit = \"a lot\"\n",
    ));
    assert!(
        msg.contains("type.toml") && msg.contains("invalid type") && msg.contains("line 2"),
        "{msg}"
    );
    assert_err(
        case("self.toml", "geometry = \"self.toml\"\n"),
        "self.toml",
        "itself",
    );
    assert_err(
        case("inc.toml", "geometry = \"self.toml\"\n"),
        "inc.toml",
        "include",
    );
    assert_err(
        case("gone.toml", "geometry = \"gone.obj\"\n"),
        "gone.toml",
        "not found",
    );
    let msg = err_text(case(
        "emit.toml",
        "geometry = \"tri.obj\"\n[[emitter]]\nmaterial = \"lamp\"\nluminance_cd_m2 = 5.0\n",
    ));
    assert!(
        msg.contains("emit.toml")
            && msg.contains("unknown material 'lamp'")
            && msg.contains("default")
            && msg.contains("line 2"),
        "{msg}"
    );
    let msg = err_text(case(
        "light.toml",
        "geometry = \"tri.obj\"\n[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\n",
    ));
    assert!(
        msg.contains("light.toml") && msg.contains("intensity_cd") && msg.contains("required"),
        "{msg}"
    );
    let msg = err_text(case(
        "ltype.toml",
        "geometry = \"tri.obj\"\n[[light]]\ntype = \"area\"\n",
    ));
    assert!(
        msg.contains("ltype.toml") && msg.contains("area") && msg.contains("line 3"),
        "{msg}"
    );
    assert_err(
        case(
            "normal.toml",
            "geometry = \"tri.obj\"\n[[diffusor]]\nposition = [0, 0, 0]\nnormal = [0, 0, 0]\n",
        ),
        "normal.toml",
        "non-zero",
    );
}

#[test]
fn sidecar_over_gltf_adds_and_overrides() {
    let dir = tmp("sidecar-gltf");
    let mut g = G::default();
    let mut doc = one_triangle_doc(&mut g, json!({}));
    doc["cameras"] = json!([{"name": "file_cam", "type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}]);
    doc["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!({"camera": 0, "extras": {"diffusor": true}, "name": "p"}));
    doc["scenes"] =
        json!([{"nodes": [0, 1], "extras": {"tonemeter": {"sky_luminance_cd_m2": 1.0}}}]);
    doc["meshes"][0]["primitives"][0]["material"] = json!(0);
    doc["materials"] = json!([{"name": "glow", "emissiveFactor": [1.0, 1.0, 1.0]}]);
    g.write_data_uri(&dir, "g.gltf", doc);
    let p = dir.join("g.toml");
    std::fs::write(
        &p,
        "geometry = \"g.gltf\"\n[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nyfov_deg = 30\n[sky]\nluminance_cd_m2 = 250.0\n\
[[emitter]]\nmaterial = \"glow\"\nluminance_cd_m2 = 300.0\ncolor = [1.0, 0.85, 0.6]\n\
[[diffusor]]\nname = \"extra\"\nposition = [0, 0, 1]\nnormal = [0, 0, 1]\n",
    )
    .unwrap();
    let s = scene::load(&p).unwrap();
    assert_eq!(s.cameras.len(), 2);
    assert_eq!(s.cameras[0].name, "sidecar");
    assert_eq!(s.cameras[1].name, "file_cam");
    assert!((luminance(s.sky_cd_m2.unwrap()) - 250.0).abs() < 1e-3);
    let glow = &s.materials[0];
    assert!((luminance(glow.emission_cd_m2) - 300.0).abs() < 1e-3);
    assert!((glow.emission_cd_m2[2] / glow.emission_cd_m2[0] - 0.6).abs() < 1e-5);
    let names: Vec<&str> = s.diffusors.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["p", "extra"]);
    assert_eq!(s.diffusors[1].source, DiffusorSource::Sidecar);
}

/// Every truncation and many single-byte corruptions of a small GLB give `Ok` or a proper
/// error, never a caught panic ("the reader failed") nor an uncaught one.
#[test]
fn glb_truncations_and_corruptions_never_panic() {
    let dir = tmp("glb-fuzz");
    let mut g = G::default();
    let mut doc = one_triangle_doc(&mut g, json!({"extras": {"diffusor": true}}));
    doc["meshes"][0]["primitives"][0]["material"] = json!(0);
    doc["materials"] = json!([{"emissiveFactor": [1.0, 1.0, 1.0]}]);
    let glb = g.glb_bytes(doc);
    let p = dir.join("f.glb");
    let mut internal = Vec::new();
    let mut check = |bytes: &[u8], what: String| {
        std::fs::write(&p, bytes).unwrap();
        if let Err(e) = scene::load(&p) {
            let m = e.to_string();
            assert!(m.contains("f.glb"), "{what}: {m}");
            if m.contains("reader failed") {
                internal.push(format!("{what}: {m}"));
            }
        }
    };
    for n in 0..glb.len() {
        check(&glb[..n], format!("truncated to {n}"));
    }
    for i in 0..glb.len() {
        for v in [0u8, b'9', 0xFF] {
            let mut b = glb.clone();
            b[i] = v;
            check(&b, format!("byte {i} = {v}"));
        }
    }
    assert!(
        internal.is_empty(),
        "{} internal panics, e.g. {:?}",
        internal.len(),
        &internal[..internal.len().min(5)]
    );
}

/// The complete example in docs/scene-format.md is a valid sidecar.
#[test]
fn documented_sidecar_example_loads() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scene-format.md"))
            .unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    let rel = "../../shared/scenes/cornell_box/cornell_box.obj";
    assert!(block.contains(rel));
    let obj = shared("scenes/cornell_box/cornell_box.obj");
    let dir = tmp("doc-example");
    let p = dir.join("example.toml");
    std::fs::write(&p, block.replace(rel, &obj.display().to_string())).unwrap();
    let s = scene::load(&p).unwrap();
    assert_eq!(s.lights.len(), 3);
    assert_eq!(s.diffusors.len(), 1);
    assert_eq!(s.cameras[0].name, "main");
    assert_eq!(s.hints.resolution, Some((512, 512)));
    assert!((luminance(s.sky_cd_m2.unwrap()) - 1000.0).abs() < 1e-2);
}

/// Mangled OBJ lines give `Ok` or an error naming the file, never a panic.
#[test]
fn obj_mangled_lines_never_panic() {
    let dir = tmp("obj-fuzz");
    std::fs::write(dir.join("m.mtl"), MTL.replace("map_Kd tex.png\n", "")).unwrap();
    let base: Vec<&str> = OBJ.lines().collect();
    let p = dir.join("f.obj");
    let subs = [
        "0",
        "-1",
        "-99",
        "4294967295",
        "99999999999999999999",
        "1/1/1/1",
        "//",
        "/",
        "nan",
        "-",
        "1e39",
        "",
    ];
    for (li, line) in base.iter().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        for wi in 0..words.len() {
            for sub in subs {
                let mut w = words.clone();
                w[wi] = sub;
                let mut lines = base.clone();
                let mangled = w.join(" ");
                lines[li] = &mangled;
                std::fs::write(&p, lines.join("\n")).unwrap();
                if let Err(e) = scene::load(&p) {
                    let m = e.to_string();
                    assert!(
                        m.contains("f.obj") || m.contains("m.mtl"),
                        "line {li} word {wi} = {sub:?}: {m}"
                    );
                }
            }
        }
    }
}
