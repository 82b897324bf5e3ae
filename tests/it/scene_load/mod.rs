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
        !s.warnings
            .iter()
            .any(|w| w.contains("KHR_materials_volume")),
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
            {"name": "group", "translation": [0.0, 1.0, 0.0], "children": [2, 3, 4, 5, 6, 7, 8, 9, 10, 11]},
            {"name": "probeA", "translation": [1.0, 0.0, 0.0], "extras": {"diffusor": true}},
            {"name": "nodeB", "extras": {"diffusor": {"name": "custom", "normal": [0.0, 0.0, 2.0]}}},
            // +90° about X takes +Y to +Z
            {"name": "tilted", "rotation": [s45, 0.0, 0.0, s45], "extras": {"diffusor": {}}},
            {"name": "notone", "extras": {"diffusor": false, "other": 1}},
            {"extras": {"diffusor": true}, "mesh": 0},
            // the forms a Blender custom property takes
            {"name": "blender_float", "extras": {"diffusor": 1.0}},
            {"name": "blender_int", "extras": {"diffusor": 1}},
            {"name": "blender_string", "extras": {"diffusor": "True"}},
            {"name": "blender_off", "extras": {"diffusor": 0.0}},
            {"name": "blender_off_string", "extras": {"diffusor": "false"}}
        ],
        "meshes": [{"primitives": [prim]}]
    });
    let s = scene::load(&g.write_data_uri(&dir, "probes.gltf", doc)).unwrap();
    let names: Vec<&str> = s.diffusors.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "probeA",
            "custom",
            "tilted",
            "diffusor3",
            "blender_float",
            "blender_int",
            "blender_string"
        ]
    );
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

mod gltf_errors;
mod obj_and_sidecars;
