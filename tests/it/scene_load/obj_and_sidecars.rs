//! OBJ/MTL files and TOML sidecars: what they load to, and the errors that name the file
//! and the line.

use super::*;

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
    let rel = "\"cornell_box.obj\"";
    assert!(block.contains(rel));
    let obj = shared("scenes/cornell_box/cornell_box.obj");
    let dir = tmp("doc-example");
    let p = dir.join("example.toml");
    std::fs::write(
        &p,
        block.replace(rel, &format!("{:?}", obj.display().to_string())),
    )
    .unwrap();
    // Its photometric light names a file beside the sidecar: the shipped example's.
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/downlight/downlight.ies"),
        dir.join("downlight.ies"),
    )
    .unwrap();
    let s = scene::load(&p).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // Its four [[light]] tables (one photometric) and the [sun].
    assert_eq!(s.lights.len(), 5);
    assert!(
        matches!(s.lights[4], scene::Light::Sun { .. }),
        "{:?}",
        s.lights[4]
    );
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
