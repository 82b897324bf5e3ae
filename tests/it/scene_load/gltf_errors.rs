//! Malformed and hostile glTF/GLB files: every error names the file and the problem.

use super::*;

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
    let r = scene::load(&g.write_data_uri(&dir, "dform.gltf", doc));
    assert_err(r, "dform.gltf", "nodes[0].extras.diffusor");
    // a number other than Blender's 1.0 / 0.0: the message names the node and the forms
    let mut g = G::default();
    let doc = one_triangle_doc(
        &mut g,
        json!({"name": "probe", "extras": {"diffusor": 2.5}}),
    );
    assert_err(
        scene::load(&g.write_data_uri(&dir, "dnumber.gltf", doc)),
        "dnumber.gltf",
        "node 'probe': 2.5 is not a diffusor switch; use true (or 1, 1.0, \"true\"), false (or 0, \"false\")",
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
