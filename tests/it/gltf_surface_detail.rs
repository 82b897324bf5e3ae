//! glTF surface details that change pixels, each rendered from a file written here and
//! loaded through `scene::load`: sampler wrap modes, `KHR_texture_transform`, `COLOR_0`,
//! `normalTexture` (with and without `TANGENT`), `alphaMode` MASK and BLEND. Every
//! expected value comes from the glTF specification's definitions or a closed form, not
//! from the renderer. Each test's doc comment says how it fails without its feature; each
//! was run once with the feature's code disabled and failed as stated.

use crate::common;
use glam::Vec3;
use serde_json::{json, Value};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use tonemeter::render::{render, NoProgress, RenderOutput, RenderSettings};
use tonemeter::scene;
use tonemeter::scene_builder::base64;

/// A probe as `--diffusor NAME@x,y,z/nx,ny,nz` gives it to the renderer.
fn diffusor(name: &str, p: Vec3, n: Vec3) -> scene::Diffusor {
    scene::Diffusor {
        name: name.into(),
        position: p,
        normal: n.normalize(),
        source: scene::DiffusorSource::Cli,
    }
}

// ------------------------------------------------------------------ glTF writing

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "tonemeter-surface-detail-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A PNG data URI of a `w` × `h` RGBA image (rows top first).
fn png_uri(w: u32, h: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> String {
    let mut raw = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            raw.extend_from_slice(&texel(x, y));
        }
    }
    let img = image::RgbaImage::from_raw(w, h, raw).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    format!("data:image/png;base64,{}", base64(&out.into_inner()))
}

/// The binary buffer, views and accessors of a test file, and the document's arrays.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    materials: Vec<Value>,
    images: Vec<Value>,
    samplers: Vec<Value>,
    textures: Vec<Value>,
}

impl Doc {
    fn accessor(&mut self, bytes: &[u8], acc: Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        let mut acc = acc;
        acc["bufferView"] = json!(self.views.len() - 1);
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn floats<const N: usize>(&mut self, v: &[[f32; N]], ty: &str) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let mut acc = json!({"componentType": 5126, "count": v.len(), "type": ty});
        if ty == "VEC3" {
            let lo: Vec<f32> = (0..N)
                .map(|k| v.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min))
                .collect();
            let hi: Vec<f32> = (0..N)
                .map(|k| v.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max))
                .collect();
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessor(&bytes, acc)
    }

    fn indices(&mut self, i: &[u16]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|f| f.to_le_bytes()).collect();
        self.accessor(
            &bytes,
            json!({"componentType": 5123, "count": i.len(), "type": "SCALAR"}),
        )
    }

    /// A mesh of one primitive (triangles `tris` over `positions`, extra `attributes`),
    /// with material `material`, on a node of its own.
    fn mesh(&mut self, positions: &[[f32; 3]], tris: &[u16], attributes: Value, material: usize) {
        let p = self.floats(positions, "VEC3");
        let i = self.indices(tris);
        let mut attrs = attributes;
        attrs["POSITION"] = json!(p);
        self.meshes.push(json!({"primitives": [
            {"attributes": attrs, "indices": i, "material": material}
        ]}));
        self.nodes.push(json!({"mesh": self.meshes.len() - 1}));
    }

    /// A texture of an image with its own sampler.
    fn texture(&mut self, uri: String, sampler: Value) -> usize {
        self.images.push(json!({ "uri": uri }));
        self.samplers.push(sampler);
        self.textures
            .push(json!({"source": self.images.len() - 1, "sampler": self.samplers.len() - 1}));
        self.textures.len() - 1
    }

    fn material(&mut self, m: Value) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// A camera node at `eye` whose −Z looks along `rotation` (a quaternion x, y, z, w).
    fn camera(&mut self, eye: [f32; 3], rotation: [f32; 4], yfov: f32) -> Value {
        self.nodes
            .push(json!({"camera": 0, "translation": eye, "rotation": rotation}));
        json!([{"type": "perspective", "perspective": {"yfov": yfov, "znear": 0.01, "aspectRatio": 1.0}}])
    }

    /// Write `name` with the buffer as a base64 data URI; `extra` adds top-level keys.
    fn write(&self, dir: &Path, name: &str, extra: Value) -> PathBuf {
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": (0..self.nodes.len()).collect::<Vec<_>>()}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "buffers": [{"byteLength": self.bin.len(),
                         "uri": format!("data:application/octet-stream;base64,{}", base64(&self.bin))}],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        for (k, v) in [
            ("images", &self.images),
            ("samplers", &self.samplers),
            ("textures", &self.textures),
        ] {
            if !v.is_empty() {
                doc[k] = json!(v);
            }
        }
        if let Value::Object(extra) = extra {
            for (k, v) in extra {
                doc[k] = v;
            }
        }
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
        p
    }
}

/// The quad z = 0, x, y ∈ [−1, 1], front face +Z, as corners (top-left, top-right,
/// bottom-right, bottom-left seen from +Z) and two counter-clockwise triangles.
const SCREEN: [[f32; 3]; 4] = [
    [-1.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [-1.0, -1.0, 0.0],
];
const SCREEN_TRIS: [u16; 6] = [0, 3, 2, 0, 2, 1];

/// Looking down −Z: the identity rotation.
const FACING_MINUS_Z: [f32; 4] = [0.0, 0.0, 0.0, 1.0];

/// A camera at z = 2 whose 64 × 64 image is exactly the screen quad: pixel (i, j) covers
/// x ∈ [−1 + i/32, −1 + (i + 1)/32], y ∈ [1 − (j + 1)/32, 1 − j/32].
fn screen_camera(doc: &mut Doc) -> Value {
    doc.camera([0.0, 0.0, 2.0], FACING_MINUS_Z, 2.0 * 0.5f32.atan())
}

fn settings(spp: u32, size: u32, max_depth: u32) -> RenderSettings {
    RenderSettings {
        spp,
        width: size,
        height: size,
        max_depth,
        threads: 2,
        diffusor_spp: 0,
        ..RenderSettings::default()
    }
}

fn render_file(path: &Path, s: &RenderSettings, diffusors: &[scene::Diffusor]) -> RenderOutput {
    let desc = scene::load(path).unwrap_or_else(|e| panic!("{e}"));
    render(&desc, diffusors, s, &NoProgress).unwrap_or_else(|e| panic!("{e}"))
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), for 8-bit codes.
fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn pixel(out: &RenderOutput, i: usize, j: usize) -> [f64; 3] {
    out.image.rgb[j * out.image.width + i].map(|c| c as f64)
}

fn assert_rgb(what: &str, got: [f64; 3], want: [f64; 3], rel: f64) {
    for k in 0..3 {
        assert!(
            (got[k] - want[k]).abs() <= rel * want[k].abs().max(1e-3),
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

/// `measured ± se` equals `expected` within 1 % and 3 standard errors (the larger), and
/// the standard error is small enough for the 1 % to mean something.
fn assert_close(what: &str, measured: f64, se: f64, expected: f64) {
    let tol = (0.01 * expected.abs()).max(3.0 * se);
    assert!(
        (measured - expected).abs() <= tol,
        "{what}: measured {measured:.6} ± {se:.6}, expected {expected:.6} (tol {tol:.6})"
    );
    assert!(
        3.0 * se <= 0.01 * expected.abs() + 1e-9,
        "{what}: standard error {se} too large for a 1 % check"
    );
}

// ------------------------------------------------------------------ wrap modes

const REPEAT: u32 = 10497;
const CLAMP_TO_EDGE: u32 = 33071;
const MIRRORED_REPEAT: u32 = 33648;

/// Which quarter of the texture (0..4 along one axis) a coordinate reads, from the wrap
/// modes' definitions on coordinates: REPEAT keeps the fraction, CLAMP_TO_EDGE clamps to
/// [0, 1], MIRRORED_REPEAT reflects every odd tile.
fn quarter(mode: u32, c: f64) -> usize {
    let c = match mode {
        REPEAT => c - c.floor(),
        CLAMP_TO_EDGE => c.clamp(0.0, 1.0 - 1e-9),
        _ => {
            let tile = c.floor();
            let f = c - tile;
            if (tile as i64).rem_euclid(2) == 0 {
                f
            } else {
                1.0 - f
            }
        }
    };
    ((c * 4.0).floor() as usize).min(3)
}

/// An emissive screen whose UVs run from −1 to 2 along each axis shows an 8 × 8 texture
/// with a different colour in each quarter along U (red code) and along V (green code),
/// so the edges differ. Under each sampler (S and T wrapped differently, each mode on
/// each axis once) the pixels at the quarters' centres in all nine tiles have the colour
/// the modes' definitions give. With every mode read as REPEAT (the code before), the
/// clamped and mirrored tiles show the wrong quarters and the test fails.
#[test]
fn sampler_wrap_modes_per_axis() {
    let dir = tmp("wrap");
    let code = |q: u32| (40 + 60 * q) as u8;
    let uri = png_uri(8, 8, |x, y| [code(x / 2), code(y / 2), 0, 255]);
    for (wrap_s, wrap_t) in [
        (REPEAT, CLAMP_TO_EDGE),
        (CLAMP_TO_EDGE, MIRRORED_REPEAT),
        (MIRRORED_REPEAT, REPEAT),
    ] {
        let mut doc = Doc::default();
        let camera = screen_camera(&mut doc);
        let tex = doc.texture(uri.clone(), json!({"wrapS": wrap_s, "wrapT": wrap_t}));
        let mat = doc.material(json!({
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]},
            "emissiveFactor": [1, 1, 1],
            "emissiveTexture": {"index": tex}
        }));
        // u = 1.5 x + 0.5, v = 0.5 − 1.5 y: −1 at the top-left corner, 2 at the bottom-right.
        let uv = [[-1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-1.0, 2.0]];
        let t = doc.floats(&uv, "VEC2");
        doc.mesh(&SCREEN, &SCREEN_TRIS, json!({"TEXCOORD_0": t}), mat);
        let path = doc.write(
            &dir,
            &format!("wrap-{wrap_s}-{wrap_t}.gltf"),
            json!({"cameras": camera}),
        );
        let out = render_file(&path, &settings(2, 64, 1), &[]);
        // The pixel column holding u = c and the row holding v = c.
        let column = |c: f64| (((c - 0.5) / 1.5 + 1.0) * 32.0).floor() as usize;
        let row = |c: f64| ((1.0 - (0.5 - c) / 1.5) * 32.0).floor() as usize;
        let mut checked = 0;
        for tile in -1..2 {
            for q in 0..4 {
                // The centre of quarter q of a tile; the other coordinate at the centre of
                // quarter 1 of the middle tile.
                let c = tile as f64 + (2 * q + 1) as f64 / 8.0;
                let (i, j, mid) = (column(c), row(c), 0.375);
                for (pi, pj, cu, cv) in [
                    (i, row(mid), c, mid),
                    (column(mid), j, mid, c),
                    (i, j, c, c),
                ] {
                    let want = [
                        srgb_to_linear(code(quarter(wrap_s, cu) as u32)),
                        srgb_to_linear(code(quarter(wrap_t, cv) as u32)),
                        0.0,
                    ];
                    assert_rgb(
                        &format!(
                            "wrapS {wrap_s} wrapT {wrap_t} at uv ({cu}, {cv}), pixel ({pi}, {pj})"
                        ),
                        pixel(&out, pi, pj),
                        want,
                        1e-4,
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 36);
    }
}

// ------------------------------------------------------------------ texture transform

/// The specification's two examples of `KHR_texture_transform`, on an emissive screen
/// with UVs [0, 1]² and a texture of 4 × 4 blocks of distinct colours: "offset [0, 1],
/// rotation π/2, scale ½ uses only the lower left quadrant of the image, rotated
/// clockwise 90°", and "offset [0, 1], scale [1, −1] inverts the T axis, a bottom-left
/// origin". The expected blocks are read off those sentences. Without the transform the
/// screen shows the whole image upright and the test fails; with the rotation's sign
/// flipped the first example reads the image's right half and fails.
#[test]
fn texture_transform_moves_texels_as_the_extension_says() {
    let dir = tmp("transform");
    let code = |b: u32| (30 + 60 * b) as u8;
    // Block (bx, by) of 2 × 2 texels; by = 0 is the top row of the image.
    let uri = png_uri(8, 8, |x, y| [code(x / 2), code(y / 2), 128, 255]);
    let block = |bx: u32, by: u32| {
        [
            srgb_to_linear(code(bx)),
            srgb_to_linear(code(by)),
            srgb_to_linear(128),
        ]
    };
    let render_with = |name: &str, transform: Value| {
        let mut doc = Doc::default();
        let camera = screen_camera(&mut doc);
        let tex = doc.texture(uri.clone(), json!({}));
        let mat = doc.material(json!({
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]},
            "emissiveFactor": [1, 1, 1],
            "emissiveTexture": {"index": tex, "extensions": {"KHR_texture_transform": transform}}
        }));
        let uv = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let t = doc.floats(&uv, "VEC2");
        doc.mesh(&SCREEN, &SCREEN_TRIS, json!({"TEXCOORD_0": t}), mat);
        let path = doc.write(
            &dir,
            name,
            json!({"cameras": camera, "extensionsUsed": ["KHR_texture_transform"]}),
        );
        render_file(&path, &settings(2, 64, 1), &[])
    };

    // The lower left quadrant is blocks (0..2, 2..4): (0,2) (1,2) over (0,3) (1,3).
    // Turned clockwise, its left column (bottom to top) becomes the top row and its right
    // column the bottom row: the screen's quarters show (0,3) (0,2) over (1,3) (1,2).
    let out = render_with(
        "rotate.gltf",
        json!({"offset": [0, 1], "rotation": std::f64::consts::FRAC_PI_2, "scale": [0.5, 0.5]}),
    );
    for ((i, j), (bx, by)) in [
        ((16, 16), (0, 3)),
        ((48, 16), (0, 2)),
        ((16, 48), (1, 3)),
        ((48, 48), (1, 2)),
    ] {
        assert_rgb(
            &format!("rotated quadrant, pixel ({i}, {j})"),
            pixel(&out, i, j),
            block(bx, by),
            1e-4,
        );
    }

    // Bottom-left origin: the screen's block row r shows the image's row 3 − r.
    let out = render_with("flip.gltf", json!({"offset": [0, 1], "scale": [1, -1]}));
    for bx in 0..4u32 {
        for r in 0..4u32 {
            let (i, j) = (8 + 16 * bx as usize, 8 + 16 * r as usize);
            assert_rgb(
                &format!("flipped T, pixel ({i}, {j})"),
                pixel(&out, i, j),
                block(bx, 3 - r),
                1e-4,
            );
        }
    }
}

// ------------------------------------------------------------------ COLOR_0

/// A Lambertian triangle (KHR_materials_specular specularFactor 0) with vertex colours
/// red, green and blue under a uniform sky: its radiance is base colour × interpolated
/// vertex colour × sky luminance (ρ·L for a surface seeing a uniform hemisphere). Vertex
/// colours as normalized unsigned bytes (VEC4) and as floats (VEC3) must agree with it.
/// Without COLOR_0 the triangle has the base colour everywhere and the test fails.
#[test]
fn vertex_colors_multiply_the_base_colour() {
    let dir = tmp("color0");
    let base = [0.8f64, 0.6, 0.4];
    let sky = 1000.0f64;
    for normalized in [true, false] {
        let mut doc = Doc::default();
        let camera = screen_camera(&mut doc);
        let mat = doc.material(json!({
            "pbrMetallicRoughness": {"baseColorFactor": [base[0], base[1], base[2], 1], "metallicFactor": 0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}
        }));
        // Bottom-left red, bottom-right green, top-left blue.
        let pos = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0]];
        let color = if normalized {
            let c: [[u8; 4]; 3] = [[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255]];
            doc.accessor(
                &c.concat(),
                json!({"componentType": 5121, "normalized": true, "count": 3, "type": "VEC4"}),
            )
        } else {
            doc.floats(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "VEC3")
        };
        doc.mesh(&pos, &[0, 1, 2], json!({"COLOR_0": color}), mat);
        let path = doc.write(
            &dir,
            &format!("color0-{normalized}.gltf"),
            json!({"cameras": camera, "extensionsUsed": ["KHR_materials_specular"],
                   "scenes": [{"nodes": [0, 1], "extras": {"tonemeter": {"sky_luminance_cd_m2": sky}}}]}),
        );
        let desc = scene::load(&path).unwrap();
        let sky_rgb = desc.sky_cd_m2.unwrap().map(|c| c as f64);
        let spp = 64;
        let out = render(&desc, &[], &settings(spp, 64, 2), &NoProgress).unwrap();
        let var = out.image.variance.as_ref().unwrap();
        let mut checked = 0;
        for j in (4..60).step_by(8) {
            for i in (4..60).step_by(8) {
                // Pixel centre and its barycentrics (x + 1)/2 of green, (y + 1)/2 of blue.
                let x = -1.0 + (i as f64 + 0.5) / 32.0;
                let y = 1.0 - (j as f64 + 0.5) / 32.0;
                let (g, b) = ((x + 1.0) / 2.0, (y + 1.0) / 2.0);
                let r = 1.0 - g - b;
                if r < 0.05 {
                    continue; // Outside the triangle or at its edge.
                }
                let vc = [r, g, b];
                let want = [0, 1, 2].map(|k| base[k] * vc[k] * sky_rgb[k]);
                let got = pixel(&out, i, j);
                let se = (var[j * 64 + i] as f64).sqrt();
                // The pixel's estimate averages the colour at `spp` uniformly jittered
                // positions (variance 1/12 a pixel per axis); its error has the standard
                // deviation of that mean times the colour's gradient (1/64 of a vertex
                // colour per pixel along each axis it varies on).
                let axes = [2.0f64, 1.0, 1.0];
                for k in 0..3 {
                    let jitter =
                        base[k] * sky_rgb[k] * axes[k].sqrt() / 64.0 / (12.0 * spp as f64).sqrt();
                    let tol = 4.0 * jitter + 3.0 * se + 1e-3 * sky * base[k];
                    assert!(
                        (got[k] - want[k]).abs() <= tol,
                        "normalized {normalized}, pixel ({i}, {j}) channel {k}: got {got:?}, want {want:?} (se {se})"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked > 20, "{checked} pixels checked");
    }
}

// ------------------------------------------------------------------ normal texture

/// A flat Lambertian quad (specularFactor 0, ρ = 0.5) at z = 0 with UVs u = (x + 1)/2,
/// v = (1 − y)/2 and a constant normal texture of texel (200, 90, 230), scale 0.8, under a
/// point light; the camera looks straight down at the origin with a 1° field. glTF's
/// tangent space there: tangent +X (increasing u), bitangent +Y (up in the image, where
/// v decreases), normal +Z; the texel's normal is (2·rgb/255 − 1) with X and Y scaled, so
/// the shading normal is normalize(0.8·x·T + 0.8·y·B + z·N) and the radiance
/// ρ/π · I·max(n·l, 0)/d². Checked without `TANGENT` (MikkTSpace: T = +X, B = +Y), with
/// `TANGENT` +X, w = +1 (the same frame) and with w = −1 (B = w·N × T = −Y). Without
/// normal mapping the radiance is the flat value, which differs from each expected one by
/// far more than the tolerance (asserted), and the test fails; so does a wrong
/// handedness (the mirrored frame's radiance differs too, asserted).
#[test]
fn normal_texture_tilts_the_shading_normal() {
    let dir = tmp("normal");
    let (rho, intensity) = (0.5f64, 100.0f64);
    let light = [2.0f64, 1.5, 1.5];
    let texel = [200u8, 90, 230];
    let scale = 0.8f64;
    let tn = texel.map(|c| 2.0 * c as f64 / 255.0 - 1.0);
    let d2 = light.iter().map(|c| c * c).sum::<f64>();
    let l = [light[0], light[1], light[2]].map(|c| c / d2.sqrt());
    let radiance = |n: Vec3| {
        let cos = (n.x as f64 * l[0] + n.y as f64 * l[1] + n.z as f64 * l[2]).max(0.0);
        rho / PI * intensity * cos / d2
    };
    // The shading normal in the frame (T, B, N).
    let mapped = |t: Vec3, b: Vec3| {
        (t * (tn[0] * scale) as f32 + b * (tn[1] * scale) as f32 + Vec3::Z * tn[2] as f32)
            .normalize()
    };
    let flat = radiance(Vec3::Z);
    let (up, down) = (
        radiance(mapped(Vec3::X, Vec3::Y)),
        radiance(mapped(Vec3::X, -Vec3::Y)),
    );
    for e in [up, down] {
        assert!(
            (e - flat).abs() > 0.1 * flat,
            "the tilt must change the radiance: {e} vs {flat}"
        );
    }
    assert!(
        (up - down).abs() > 0.05 * up,
        "the handedness must matter: {up} vs {down}"
    );
    let uri = png_uri(2, 2, |_, _| [texel[0], texel[1], texel[2], 255]);
    for (tangent, expected) in [(None, up), (Some(1.0f32), up), (Some(-1.0), down)] {
        let mut doc = Doc::default();
        let camera = doc.camera([0.0, 0.0, 3.0], FACING_MINUS_Z, 1f32.to_radians());
        let tex = doc.texture(uri.clone(), json!({}));
        let mat = doc.material(json!({
            "pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1], "metallicFactor": 0},
            "normalTexture": {"index": tex, "scale": scale},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}
        }));
        let big: Vec<[f32; 3]> = SCREEN
            .iter()
            .map(|p| [p[0] * 5.0, p[1] * 5.0, 0.0])
            .collect();
        let uv: Vec<[f32; 2]> = SCREEN
            .iter()
            .map(|p| [(p[0] + 1.0) / 2.0, (1.0 - p[1]) / 2.0])
            .collect();
        let t = doc.floats(&uv, "VEC2");
        let nrm = doc.floats(&[[0.0, 0.0, 1.0]; 4], "VEC3");
        let mut attrs = json!({"TEXCOORD_0": t, "NORMAL": nrm});
        if let Some(w) = tangent {
            attrs["TANGENT"] = json!(doc.floats(&[[1.0, 0.0, 0.0, w]; 4], "VEC4"));
        }
        doc.mesh(&big, &SCREEN_TRIS, attrs, mat);
        doc.nodes.push(
            json!({"translation": light, "extensions": {"KHR_lights_punctual": {"light": 0}}}),
        );
        let path = doc.write(
            &dir,
            &format!("normal-{}.gltf", tangent.unwrap_or(0.0)),
            json!({"cameras": camera,
                   "extensionsUsed": ["KHR_materials_specular", "KHR_lights_punctual"],
                   "extensions": {"KHR_lights_punctual": {"lights": [
                       {"type": "point", "intensity": intensity, "color": [1, 1, 1]}]}}}),
        );
        let out = render_file(&path, &settings(4, 8, 2), &[]);
        let (m, se) = common::region_mean(&out.image, 2, 2, 6, 6);
        assert_close(&format!("tangent {tangent:?}"), m, se, expected);
    }
}

// ------------------------------------------------------------------ alpha modes

/// A point light 4 m above a floor (ρ = 0.5) and, half way, a black 2 × 2 m quad whose
/// base colour alpha is a 2 × 2 checkerboard (magFilter NEAREST) with `alphaMode: MASK`.
/// A diffusor on the floor where the light shines through a cut-out cell reads the
/// unoccluded illuminance I·cos θ/d² (nothing else lights the floor: the quad is black);
/// one under an opaque cell reads nothing. The camera looks down through a cut-out cell
/// and sees the lit floor, ρ/π·E, and through an opaque cell the black quad. Masked
/// materials rendered opaque (the code before) read zero at the first diffusor and
/// see black through the cut-out, and the test fails.
#[test]
fn mask_cuts_out_where_alpha_is_below_the_cutoff() {
    let dir = tmp("mask");
    let (rho, intensity, h) = (0.5f64, 200.0f64, 4.0f64);
    // Texel (x, y) is opaque where x = y: u = (x + 1)/2, v = (z + 1)/2 on the quad, so the
    // cells x < 0, z < 0 and x > 0, z > 0 are opaque, the other two cut out.
    let uri = png_uri(2, 2, |x, y| [255, 255, 255, if x == y { 255 } else { 0 }]);
    let render_from = |name: &str, eye: [f32; 3], diffusors: &[scene::Diffusor]| {
        let mut doc = Doc::default();
        // Looking down: −Z turned onto −Y (−90° about X).
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let camera = doc.camera(eye, [-s, 0.0, 0.0, s], 1f32.to_radians());
        let tex = doc.texture(
            uri.clone(),
            json!({"magFilter": 9728, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}),
        );
        let floor_mat = doc.material(json!({
            "pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1], "metallicFactor": 0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}
        }));
        let mask_mat = doc.material(json!({
            "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true,
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0,
                                     "baseColorTexture": {"index": tex}},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0}}
        }));
        let floor = [
            [-20.0, 0.0, -20.0],
            [-20.0, 0.0, 20.0],
            [20.0, 0.0, 20.0],
            [20.0, 0.0, -20.0],
        ];
        doc.mesh(&floor, &[0, 1, 2, 0, 2, 3], json!({}), floor_mat);
        let quad = [
            [-1.0, 2.0, -1.0],
            [1.0, 2.0, -1.0],
            [1.0, 2.0, 1.0],
            [-1.0, 2.0, 1.0],
        ];
        let uv = doc.floats(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], "VEC2");
        doc.mesh(
            &quad,
            &[0, 2, 1, 0, 3, 2],
            json!({"TEXCOORD_0": uv}),
            mask_mat,
        );
        doc.nodes.push(json!({"translation": [0.0, h, 0.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}));
        let path = doc.write(
            &dir,
            name,
            json!({"cameras": camera,
                   "extensionsUsed": ["KHR_materials_specular", "KHR_lights_punctual"],
                   "extensions": {"KHR_lights_punctual": {"lights": [
                       {"type": "point", "intensity": intensity, "color": [1, 1, 1]}]}}}),
        );
        let s = RenderSettings {
            diffusor_spp: 4096,
            ..settings(4, 8, 4)
        };
        render_file(&path, &s, diffusors)
    };
    // Under the cell centres (±0.5, 2, ±0.5) as seen from the light: (±1, 0, ±1).
    let through = diffusor("through", Vec3::new(1.0, 0.0, -1.0), Vec3::Y);
    let shadowed = diffusor("shadowed", Vec3::new(1.0, 0.0, 1.0), Vec3::Y);
    let out = render_from("mask-meter.gltf", [0.5, 3.5, -0.5], &[through, shadowed]);
    let d2 = h * h + 2.0;
    let e_open = intensity * (h / d2.sqrt()) / d2;
    let r = &out.diffusors;
    assert_close(
        "diffusor under a cut-out cell",
        r[0].illuminance_lux,
        r[0].std_error_lux,
        e_open,
    );
    assert!(
        r[1].illuminance_lux.abs() < 1e-3 * e_open,
        "diffusor under an opaque cell: {} lux",
        r[1].illuminance_lux
    );
    // The camera above the cut-out cell x > 0, z < 0 sees the floor at (0.5, 0, −0.5), lit
    // through the same cell (the light's ray crosses the quad at (0.25, 2, −0.25)).
    let d2 = h * h + 0.5;
    let l_floor = rho / PI * intensity * (h / d2.sqrt()) / d2;
    let (m, se) = common::region_mean(&out.image, 2, 2, 6, 6);
    assert_close("camera through a cut-out", m, se, l_floor);
    let out = render_from("mask-opaque.gltf", [0.5, 3.5, 0.5], &[]);
    let (m, _) = common::region_mean(&out.image, 0, 0, 8, 8);
    assert!(
        m.abs() < 1e-6,
        "camera on an opaque cell sees the black quad, got {m}"
    );
}

/// An emitter of 100 cd/m² behind a plane with `alphaMode: BLEND` and base colour alpha
/// 0.3 that itself emits 20 cd/m² and reflects nothing: with stochastic transparency the
/// camera's mean radiance is 0.7 × 100 + 0.3 × 20, within 3 standard errors. A diffusor
/// in front of the plane, facing it, reads π·(0.3·20·F₁ + 0.7·100·F₂) lux, F the view
/// factors of the two squares (NEE through the plane and light samples on it weighted by
/// its coverage). Blended materials rendered opaque (the code before) give 20 and fail.
#[test]
fn blend_is_partial_coverage_on_average() {
    let dir = tmp("blend");
    let (le_back, le_plane, alpha) = (100.0f64, 20.0f64, 0.3f64);
    let mut doc = Doc::default();
    let camera = doc.camera([0.0, 0.0, 3.0], FACING_MINUS_Z, 5f32.to_radians());
    let black = |le: f64, blend: bool| {
        let mut m = json!({
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, if blend { alpha } else { 1.0 }], "metallicFactor": 0},
            "emissiveFactor": [1, 1, 1],
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": le},
                           "KHR_materials_specular": {"specularFactor": 0}}
        });
        if blend {
            m["alphaMode"] = json!("BLEND");
        }
        m
    };
    let back_mat = doc.material(black(le_back, false));
    let plane_mat = doc.material(black(le_plane, true));
    let half = 50.0f32;
    let square = |z: f32| SCREEN.map(|p| [p[0] * half, p[1] * half, z]);
    doc.mesh(&square(-1.0), &SCREEN_TRIS, json!({}), back_mat);
    doc.mesh(&square(0.0), &SCREEN_TRIS, json!({}), plane_mat);
    let path = doc.write(
        &dir,
        "blend.gltf",
        json!({"cameras": camera,
               "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"]}),
    );
    let meter = diffusor("front", Vec3::new(0.0, 0.0, 0.5), Vec3::NEG_Z);
    let s = RenderSettings {
        diffusor_spp: 40_000,
        ..settings(64, 16, 4)
    };
    let out = render_file(&path, &s, &[meter]);
    let (m, se) = common::region_mean(&out.image, 0, 0, 16, 16);
    let expected = (1.0 - alpha) * le_back + alpha * le_plane;
    assert!(
        (m - expected).abs() <= 3.0 * se && se < 0.01 * expected,
        "camera: {m} ± {se}, expected {expected}"
    );
    // View factor from a point to a parallel centred square of half-size a at distance d.
    let f = |a: f64, d: f64| {
        let x = (a / d) / (1.0 + (a / d).powi(2)).sqrt();
        4.0 / PI * x * x.atan()
    };
    let a = half as f64;
    let e = PI * (alpha * le_plane * f(a, 0.5) + (1.0 - alpha) * le_back * f(a, 1.5));
    let r = &out.diffusors[0];
    assert_close(
        "diffusor facing the plane",
        r.illuminance_lux,
        r.std_error_lux,
        e,
    );
}
