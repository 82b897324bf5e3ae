//! Nothing in a scene file that changes the result is ignored silently: each kind of warning
//! the glTF and OBJ/MTL loaders give for what they do not honour (unsupported extensions,
//! unknown or misspelt keys and statements), with its JSON path or file:line and the
//! suggested name, through `tonemeter::scene::load` on files written to a temp dir; and the
//! shipped scenes load with only the warnings they deserve.
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use tonemeter::scene::{self, SceneDesc, Specular};

/// A fresh scratch folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "tonemeter-scene-warnings-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 1×1 white PNG as a data URI.
fn png_uri() -> String {
    let img = image::RgbaImage::from_raw(1, 1, vec![255; 4]).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    tonemeter::scene_builder::data_uri("image/png", &out.into_inner())
}

/// A glTF with one triangle per material (material i on primitive i), the given nodes after
/// the mesh node, and `extra` merged into the document. The buffer holds the positions
/// (0,0,0), (1,0,0), (0,1,0) as little-endian f32, base64-encoded.
fn write_gltf(dir: &Path, name: &str, materials: Value, extra: Value) -> PathBuf {
    let n = materials.as_array().map_or(0, Vec::len);
    let prims: Vec<Value> = (0..n.max(1))
        .map(|i| {
            let mut p = json!({"attributes": {"POSITION": 0}});
            if n > 0 {
                p["material"] = json!(i);
            }
            p
        })
        .collect();
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": prims}],
        "materials": materials,
        "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}],
        "images": [{"uri": png_uri()}],
        "textures": [{"source": 0}]
    });
    for (k, v) in extra.as_object().unwrap() {
        if k == "nodes" {
            let nodes = doc["nodes"].as_array_mut().unwrap();
            let first = nodes.len();
            nodes.extend(v.as_array().unwrap().iter().cloned());
            doc["scenes"][0]["nodes"] = json!((0..nodes.len()).collect::<Vec<_>>());
            assert_eq!(first, 1);
        } else {
            doc[k] = v.clone();
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    p
}

/// The warnings without the file prefix each starts with (`<file>: `).
fn bare(s: &SceneDesc, file: &Path) -> Vec<String> {
    let prefix = format!("{}: ", file.display());
    s.warnings
        .iter()
        .map(|w| {
            w.strip_prefix(&prefix)
                .unwrap_or_else(|| panic!("warning does not start with the file: {w}"))
                .to_string()
        })
        .collect()
}

/// `warnings` holds exactly `want` (each once), in any order.
fn assert_warnings(warnings: &[String], want: &[&str]) {
    for w in want {
        assert_eq!(
            warnings.iter().filter(|x| x == w).count(),
            1,
            "wanted once: {w}\nall: {warnings:#?}"
        );
    }
    assert_eq!(warnings.len(), want.len(), "{warnings:#?}");
}

// ------------------------------------------------------------------ shipped scenes

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/scenes");

/// Every shipped scene loads, and gives exactly the warnings listed here: real ones only (no
/// valid glTF key or extension such as `extras`, `doubleSided`, `KHR_materials_ior` warned
/// about).
#[test]
fn shipped_scenes_warn_only_about_what_they_lose() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo.join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gltf"))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "{files:?}");
    for f in &files {
        let s = scene::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        if f.ends_with("blender-export.gltf") {
            // A real Blender export, loaded without its sidecar's emission scale.
            assert_eq!(s.warnings.len(), 1, "{:#?}", s.warnings);
            assert!(
                s.warnings[0].contains("written by Blender's exporter with emissive materials"),
                "{:#?}",
                s.warnings
            );
            let side = f.with_extension("toml");
            let s = scene::load(&side).unwrap_or_else(|e| panic!("{}: {e}", side.display()));
            assert!(
                s.warnings.is_empty(),
                "{}: {:#?}",
                side.display(),
                s.warnings
            );
            continue;
        }
        assert!(s.warnings.is_empty(), "{}: {:#?}", f.display(), s.warnings);
    }
    let dropped = |n: usize| {
        format!("dropped {n} degenerate triangle(s): 0 with a repeated index, {n} with zero area")
    };
    for (rel, want) in [
        ("staircase/staircase.glb", [dropped(155)]),
        ("living-room/living-room.glb", [dropped(190)]),
    ] {
        let f = Path::new(SHARED).join(rel);
        let s = scene::load(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let want: Vec<&str> = want.iter().map(String::as_str).collect();
        assert_warnings(&bare(&s, &f), &want);
    }
    // The Cornell box's light is marked the old way (Ka 20 20 20, no Ke); its sidecar
    // (scenes/cornell_box.toml) gives it an emitter, which takes the warning away.
    let f = Path::new(SHARED).join("cornell_box/cornell_box.obj");
    let s = scene::load(&f).unwrap();
    let mtl = std::fs::canonicalize(f.with_extension("mtl")).unwrap();
    let ka = format!("{}:22: material 'light': Ka above 1 (old exporters' emission) is not treated as emission; give it an [[emitter]] in a sidecar or a Ke", mtl.display());
    assert_warnings(&s.warnings, &[&ka]);
}

// ------------------------------------------------------------------ glTF

#[test]
fn gltf_misspelt_extension_in_material_and_extensions_used() {
    let dir = tmp("ext-misspelt");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([{"name": "lamp", "emissiveFactor": [1.0, 0.5, 0.0],
                "extensions": {"KHR_materials_emissive_strenght": {"emissiveStrength": 40.0}}}]),
        json!({"extensionsUsed": ["KHR_materials_emissive_strenght"]}),
    );
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &[
            "extensionsUsed[0]: unknown extension 'KHR_materials_emissive_strenght' ignored (did you mean 'KHR_materials_emissive_strength'?)",
            "materials[0].extensions: unknown extension 'KHR_materials_emissive_strenght' ignored (did you mean 'KHR_materials_emissive_strength'?)",
        ],
    );
    // The strength is not applied: the emission is emissiveFactor alone.
    assert_eq!(s.materials[0].emission_cd_m2, [1.0, 0.5, 0.0]);
}

#[test]
fn gltf_unsupported_and_unknown_extensions_used() {
    let dir = tmp("ext-used");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([
            {"extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 1.0}}},
            {"extensions": {"KHR_materials_sheen": {"sheenColorFactor": [1.0, 1.0, 1.0]},
                            "KHR_texture_transform": {}}}
        ]),
        json!({"extensionsUsed": ["KHR_materials_clearcoat", "ACME_glow", "KHR_materials_specular",
                                  "KHR_texture_transform", "KHR_materials_volume", "KHR_xmp_json_ld"]}),
    );
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &[
            // declared: said once, at extensionsUsed
            "extensionsUsed[0]: extension 'KHR_materials_clearcoat' not supported, ignored: the clear-coat layer (a second specular reflection over the material) is not rendered",
            "extensionsUsed[1]: unknown extension 'ACME_glow' ignored",
            // not declared: said where it is used
            "materials[1].extensions: extension 'KHR_materials_sheen' not supported, ignored: the sheen layer (the grazing-angle reflection of cloth) is not rendered",
            "materials[1].extensions: extension 'KHR_texture_transform' does not belong here; ignored",
        ],
    );
}

#[test]
fn gltf_required_extension_misspelt_is_an_error_with_a_suggestion() {
    let dir = tmp("ext-required");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([]),
        json!({"extensionsUsed": ["KHR_materials_specullar"], "extensionsRequired": ["KHR_materials_specullar"]}),
    );
    let msg = scene::load(&f).expect_err("an error").to_string();
    assert!(
        msg.contains("a.gltf")
            && msg.contains("extensionsRequired")
            && msg.contains("'KHR_materials_specullar'")
            && msg.contains("(did you mean 'KHR_materials_specular'?)"),
        "{msg}"
    );
}

#[test]
fn gltf_unknown_material_keys_name_the_path_and_the_nearest_key() {
    let dir = tmp("keys");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([
            {"name": "a", "baseColourFactor": [1.0, 0.0, 0.0, 1.0], "doubleSided": true,
             "alphaMode": "OPAQUE", "alphaCutoff": 0.5, "emissiveFactor": [0.0, 0.0, 0.0], "extras": {"x": 1},
             "pbrMetallicRoughness": {"baseColourFactor": [1.0, 0.0, 0.0, 1.0], "metalicFactor": 0.0}},
            {"roughnessFactor": 0.2, "shininess": 3,
             "extensions": {
                 "KHR_materials_specular": {"specularFactr": 0.0, "specularColorFactor": [1.0, 1.0, 1.0]},
                 "KHR_materials_ior": {"IOR": 1.0},
                 "KHR_materials_transmission": {"transmision": 1.0},
                 "KHR_materials_emissive_strength": {"strength": 5.0},
                 "KHR_materials_volume": {"thickness": 1.0, "attenuationDistance": 0.5}}}
        ]),
        json!({}),
    );
    let s = scene::load(&f).unwrap();
    let valid = "name, extensions, extras, pbrMetallicRoughness, normalTexture, occlusionTexture, emissiveTexture, emissiveFactor, alphaMode, alphaCutoff, doubleSided";
    let shininess = format!("materials[1].shininess: unknown key ignored (valid: {valid})");
    assert_warnings(
        &bare(&s, &f),
        &[
            "materials[0].baseColourFactor: unknown key ignored (did you mean 'pbrMetallicRoughness.baseColorFactor'?)",
            "materials[0].pbrMetallicRoughness.baseColourFactor: unknown key ignored (did you mean 'baseColorFactor'?)",
            "materials[0].pbrMetallicRoughness.metalicFactor: unknown key ignored (did you mean 'metallicFactor'?)",
            "materials[1].roughnessFactor: unknown key ignored (did you mean 'pbrMetallicRoughness.roughnessFactor'?)",
            &shininess,
            "materials[1].extensions.KHR_materials_specular.specularFactr: unknown key ignored (did you mean 'specularFactor'?)",
            "materials[1].extensions.KHR_materials_ior.IOR: unknown key ignored (did you mean 'ior'?)",
            "materials[1].extensions.KHR_materials_transmission.transmision: unknown key ignored (did you mean 'transmissionFactor'?)",
            "materials[1].extensions.KHR_materials_emissive_strength.strength: unknown key ignored (did you mean 'emissiveStrength'?)",
            "materials[1].extensions.KHR_materials_volume.thickness: unknown key ignored (did you mean 'thicknessFactor'?)",
        ],
    );
    // What the misspelt keys would have set is left at the glTF defaults.
    assert_eq!(s.materials[0].base_color, [1.0; 3]);
    assert_eq!(s.materials[0].metallic, 1.0);
    assert_eq!(s.materials[1].transmission, 0.0);
    assert_eq!(
        s.materials[1].specular,
        Specular::Dielectric {
            ior: 1.5,
            factor: 1.0,
            color: [1.0; 3]
        }
    );
}

#[test]
fn gltf_texture_info_keys_and_their_extensions() {
    let dir = tmp("texinfo");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([{
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0, "texcoord": 0,
                                     "extensions": {"KHR_texture_transform": {"offest": [0.5, 0.0]},
                                                    "KHR_texture_transfrom": {}}},
                "metallicRoughnessTexture": {"index": 0, "scale": 2.0}},
            "normalTexture": {"index": 0, "scale": 1.0, "scael": 2.0},
            "emissiveTexture": {"index": 0, "texCoord": 0, "strenght": 1.0},
            "extensions": {"KHR_materials_specular": {"specularTexture": {"index": 0, "idx": 0}}}
        }]),
        json!({}),
    );
    let s = scene::load(&f).unwrap();
    let valid = "index, texCoord, extensions, extras";
    let mr = format!(
        "materials[0].pbrMetallicRoughness.metallicRoughnessTexture.scale: unknown key ignored (valid: {valid})"
    );
    let idx = "materials[0].extensions.KHR_materials_specular.specularTexture.idx: unknown key ignored (did you mean 'index'?)";
    assert_warnings(
        &bare(&s, &f),
        &[
            "materials[0].pbrMetallicRoughness.baseColorTexture.texcoord: unknown key ignored (did you mean 'texCoord'?)",
            "materials[0].pbrMetallicRoughness.baseColorTexture.extensions.KHR_texture_transform.offest: unknown key ignored (did you mean 'offset'?)",
            "materials[0].pbrMetallicRoughness.baseColorTexture.extensions: unknown extension 'KHR_texture_transfrom' ignored (did you mean 'KHR_texture_transform'?)",
            &mr,
            "materials[0].normalTexture.scael: unknown key ignored (did you mean 'scale'?)",
            "materials[0].emissiveTexture.strenght: unknown key ignored (valid: index, texCoord, extensions, extras)",
            idx,
            // The test's quad has no texture coordinates: the normal map cannot apply.
            "meshes[0].primitives[0]: the material's normalTexture needs TEXCOORD_0, which the primitive lacks; not applied",
        ],
    );
}

#[test]
fn gltf_occlusion_texture_warned_once_for_the_file() {
    let dir = tmp("occlusion");
    let occ = json!({"occlusionTexture": {"index": 0, "strength": 0.5}});
    let f = write_gltf(&dir, "a.gltf", json!([{}, occ, occ, occ]), json!({}));
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &["materials[1].occlusionTexture: ignored by design: a path tracer computes the occlusion of light, so a painted ambient-occlusion map would darken twice (and 2 more materials)"],
    );
}

#[test]
fn gltf_volume_attenuation_is_warned_under_transmission() {
    let dir = tmp("volume");
    let vol = |t: f64| {
        json!({"extensions": {
            "KHR_materials_transmission": {"transmissionFactor": t},
            "KHR_materials_volume": {"thicknessFactor": 0.01, "attenuationDistance": 0.2,
                                     "attenuationColor": [1.0, 0.5, 0.5]}}})
    };
    // No attenuationDistance (infinite): nothing absorbed, nothing lost.
    let clear = json!({"extensions": {
        "KHR_materials_transmission": {"transmissionFactor": 1.0},
        "KHR_materials_volume": {"thicknessFactor": 0.01}}});
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([vol(1.0), vol(0.0), clear]),
        json!({}),
    );
    let s = scene::load(&f).unwrap();
    // A thickness makes a volume: its surfaces refract.
    assert!(s.materials.iter().all(|m| !m.thin_walled));
    assert_warnings(
        &bare(&s, &f),
        &[
            "materials[0].extensions.KHR_materials_volume.attenuationDistance: absorption inside the volume (Beer's law) is not modelled; the material transmits as if attenuationDistance were infinite",
        ],
    );
}

#[test]
fn gltf_near_misses_of_diffusor_and_tonemeter_extras() {
    let dir = tmp("extras");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([]),
        json!({
            "scenes": [{"nodes": [0, 1, 2, 3, 4], "extras": {"toneMeter": {"sky_luminance_cd_m2": 100.0}}}],
            "nodes": [
                {"name": "probe", "extras": {"difusor": true}},
                {"extras": {"Diffusor": true}},
                {"name": "other", "extras": {"other": 1, "diffusion": 2, "author": "x"}},
                {"name": "p2", "extras": {"diffusor": {"name": "p2", "normall": [1.0, 0.0, 0.0], "colour": 1}}}
            ]
        }),
    );
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &[
            "nodes[1].extras.difusor (node 'probe'): key ignored, it places no diffusor (did you mean 'diffusor'?)",
            "nodes[2].extras.Diffusor: key ignored, it places no diffusor (did you mean 'diffusor'?)",
            "scenes[0].extras.toneMeter: key ignored, no sky is read from it (did you mean 'tonemeter'?)",
            "nodes[4].extras.diffusor.normall: unknown key ignored (did you mean 'normal'?)",
            "nodes[4].extras.diffusor.colour: unknown key ignored (valid: name, normal)",
        ],
    );
    // Only the correctly spelt one is a diffusor, with the default normal (the node's +Y).
    assert_eq!(s.diffusors.len(), 1);
    assert_eq!(s.diffusors[0].name, "p2");
    assert_eq!(s.diffusors[0].normal, glam::Vec3::Y);
    assert_eq!(s.sky_cd_m2, None);
}

#[test]
fn gltf_misspelt_sky_key() {
    let dir = tmp("sky");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([]),
        json!({"scenes": [{"nodes": [0], "extras": {"tonemeter": {"sky_luminance": 100.0, "sky_luminance_cd_m2": 5.0}}}]}),
    );
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &["scenes[0].extras.tonemeter.sky_luminance: unknown key ignored (did you mean 'sky_luminance_cd_m2'?)"],
    );
    assert_eq!(s.sky_cd_m2, Some([5.0; 3]));
}

#[test]
fn gltf_misspelt_keys_outside_materials() {
    let dir = tmp("structure");
    let f = write_gltf(
        &dir,
        "a.gltf",
        json!([{}]),
        json!({
            "samplers": [{"wrapS": 10497, "wrap_t": 10497}],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1, "aspect": 1.5}}],
            "nodes": [{"translaton": [0.0, 2.0, 0.0], "camera": 0},
                      {"extensions": {"KHR_lights_punctual": {"light": 0}}}],
            "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [
                {"type": "spot", "intesity": 100.0, "spot": {"outerConeAngel": 0.5}}]}},
            "animation": []
        }),
    );
    // The primitive's material key, misspelt: the default material instead of materials[0].
    let text = std::fs::read_to_string(&f).unwrap();
    std::fs::write(&f, text.replace("\"material\": 0", "\"materiel\": 0")).unwrap();
    let s = scene::load(&f).unwrap();
    assert_warnings(
        &bare(&s, &f),
        &[
            "animation: unknown key ignored (did you mean 'animations'?)",
            "nodes[1].translaton: unknown key ignored (did you mean 'translation'?)",
            "samplers[0].wrap_t: unknown key ignored (did you mean 'wrapT'?)",
            "meshes[0].primitives[0].materiel: unknown key ignored (did you mean 'material'?)",
            "cameras[0].perspective.aspect: unknown key ignored (did you mean 'aspectRatio'?)",
            "extensions.KHR_lights_punctual.lights[0].intesity: unknown key ignored (did you mean 'intensity'?)",
            "extensions.KHR_lights_punctual.lights[0].spot.outerConeAngel: unknown key ignored (did you mean 'outerConeAngle'?)",
        ],
    );
    assert_eq!(s.materials.last().unwrap().name, "default");
}

// ------------------------------------------------------------------ OBJ/MTL

const TRIANGLE_OBJ: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";

/// `m.mtl` and `t.obj` (the OBJ text given) in a fresh folder; the loaded scene and the two
/// paths.
fn load_obj(name: &str, obj: &str, mtl: &str) -> (SceneDesc, PathBuf, PathBuf) {
    let dir = tmp(name);
    let (o, m) = (dir.join("t.obj"), dir.join("m.mtl"));
    std::fs::write(&o, obj).unwrap();
    std::fs::write(&m, mtl).unwrap();
    let s = scene::load(&o).unwrap();
    (s, o, m)
}

#[test]
fn mtl_statements_not_used_are_warned_with_their_lines() {
    let mtl = "# exported\nKd 1 0 0\nnewmtl a\nKd 0.5 0.5 0.5\nNi 1.5\nillum 7\nmap_Bump -bm 0.5 bump.png\nTr 0.3\nd 1\nTf 1 1 1\nkd 0.2 0.2 0.2\nPr 0.5\nfoo 1\nillum 2\n";
    let (s, _, m) = load_obj("mtl-ignored", TRIANGLE_OBJ, mtl);
    let at = |l: usize, w: &str| format!("{}:{l}: {w}", m.display());
    let want = [
        at(2, "'Kd 1 0 0' ignored (before the first newmtl, it belongs to no material)"),
        at(5, "'Ni 1.5' ignored (index of refraction: MTL materials get no Fresnel term and no refraction; the Ks lobe reflects the same at every angle)"),
        at(6, "'illum 7' ignored (refraction and Fresnel reflection are not modelled; rendered as illum 2 (Kd plus an opaque Ks lobe))"),
        at(7, "'map_Bump -bm 0.5 bump.png' ignored (bump map: shading normals come from the geometry)"),
        at(8, "'Tr 0.3' ignored (transparency 0.3, that is d 0.7: transparency is not modelled; rendered opaque)"),
        at(10, "'Tf 1 1 1' ignored (transmission filter colour: transparency is not modelled)"),
        at(11, "'kd 0.2 0.2 0.2' ignored (unknown MTL statement; did you mean 'Kd'?)"),
        at(12, "'Pr 0.5' ignored (PBR roughness: the roughness comes from Ns)"),
        at(13, "'foo 1' ignored (unknown MTL statement)"),
    ];
    let want: Vec<&str> = want.iter().map(String::as_str).collect();
    assert_warnings(&s.warnings, &want);
    assert_eq!(s.materials[0].base_color, [0.5; 3]);
}

#[test]
fn mtl_illum_without_specular_and_kd_plus_ks_above_one() {
    // illum 1 means no specular: Ks is not used (said so). Blender's default Ks 0.5 over a
    // Kd 0.8 with illum 2 is a glossy lobe reflecting 1.3 in all: warned.
    let mtl = "newmtl matte\nKd 0.5 0.5 0.5\nKs 0.5 0.5 0.5\nillum 1\n\nnewmtl blender\nNs 250\nKd 0.8 0.8 0.8\nKs 0.5 0.5 0.5\nillum 2\n\nnewmtl red\nKd 0.9 0.1 0.1\nKs 0.2 0.2 0.2\n";
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl matte\nf 1 2 3\nusemtl blender\nf 1 2 3\nusemtl red\nf 1 2 3\n";
    let (s, _, m) = load_obj("mtl-illum", obj, mtl);
    let at = |l: usize, w: &str| format!("{}:{l}: {w}", m.display());
    let want = [
        at(3, "material 'matte': Ks 0.5 0.5 0.5 not used: illum 1 means no specular reflection (Kd only); write illum 2 for a glossy lobe"),
        at(6, "material 'blender': Kd + Ks is above 1 (red 0.8 + 0.5 = 1.3, green 0.8 + 0.5 = 1.3, blue 0.8 + 0.5 = 1.3): the surface reflects more light than it receives"),
        at(12, "material 'red': Kd + Ks is above 1 (red 0.9 + 0.2 = 1.1): the surface reflects more light than it receives"),
    ];
    let want: Vec<&str> = want.iter().map(String::as_str).collect();
    assert_warnings(&s.warnings, &want);
    let mat = |n: &str| s.materials.iter().find(|m| m.name == n).unwrap();
    assert_eq!(mat("matte").specular, Specular::NONE);
    assert_eq!(mat("blender").specular, Specular::Constant([0.5; 3]));
}

#[test]
fn obj_statements_not_used_are_warned_with_their_lines() {
    let obj = "# a\nmtllib m.mtl\ng box\ns 1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvp 0.5\nusemat a\nusemtl a\ncstype bspline\nf 1 2 3\nxyz 1\n";
    let (s, o, _) = load_obj("obj-ignored", obj, "newmtl a\nKd 0.5 0.5 0.5\n");
    let at = |l: usize, w: &str| format!("{}:{l}: {w}", o.display());
    let want = [
        at(4, "'s 1' ignored (smoothing groups are not turned into normals; without vn the faces are flat-shaded)"),
        at(8, "'vp 0.5' ignored (free-form curves and surfaces are not supported)"),
        at(9, "'usemat a' ignored (unknown OBJ statement; did you mean 'usemtl'?)"),
        at(11, "'cstype bspline' ignored (free-form curves and surfaces are not supported)"),
        at(13, "'xyz 1' ignored (unknown OBJ statement)"),
    ];
    let want: Vec<&str> = want.iter().map(String::as_str).collect();
    assert_warnings(&s.warnings, &want);
    // With normals, smoothing groups say nothing tonemeter does not do.
    let with_vn = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\ns 1\nf 1//1 2//1 3//1\n";
    let (s, ..) = load_obj("obj-smooth", with_vn, "");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}
