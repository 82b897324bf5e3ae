//! Warnings for what a glTF's JSON says that the gltf crate would pass over without a word:
//! extensions tonemeter does not implement, unknown (often misspelt) keys in materials,
//! their texture references and the material extensions tonemeter reads, and near misses
//! of tonemeter's own `extras` keys. Read from the raw JSON, because the gltf crate drops
//! unknown keys while deserializing (`baseColourFactor` simply leaves the base colour white).
//!
//! `extras` are free-form and not checked, except for names close to `diffusor` and
//! `photometry` (node extras) and `tonemeter` (scene extras).
use super::json::{array, unknown_keys};
use crate::scene::names::{did_you_mean, hint, nearest, nearest_key};
use serde_json::{Map, Value};

/// Extensions tonemeter implements; these may also appear in `extensionsRequired`.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_texture_transform",
];

/// Read, but only partly honoured; the material loader warns per material about the rest.
const PARTLY_SUPPORTED_EXTENSIONS: &[&str] = &["KHR_materials_volume"];

/// Extensions that change nothing in a still render (metadata, animation).
const NO_EFFECT_EXTENSIONS: &[&str] = &["KHR_xmp_json_ld", "KHR_xmp", "KHR_animation_pointer"];

/// Published extensions tonemeter does not implement, with what ignoring them changes.
const IGNORED_EXTENSIONS: &[(&str, &str)] = &[
    ("KHR_materials_clearcoat", "the clear-coat layer (a second specular reflection over the material) is not rendered"),
    ("KHR_materials_sheen", "the sheen layer (the grazing-angle reflection of cloth) is not rendered"),
    ("KHR_materials_iridescence", "thin-film iridescence (the angle-dependent colour of the specular reflection) is not rendered"),
    ("KHR_materials_anisotropy", "anisotropic roughness is rendered isotropic"),
    ("KHR_materials_dispersion", "dispersion (an index of refraction that varies with wavelength) is not rendered"),
    ("KHR_materials_diffuse_transmission", "diffuse transmission (light passing through thin translucent surfaces) is not rendered; such surfaces are opaque"),
    ("KHR_materials_unlit", "unlit materials (shown in their base colour whatever the light) are rendered as lit surfaces"),
    ("KHR_materials_pbrSpecularGlossiness", "the specular-glossiness model is not read; the metallic-roughness values (or their defaults) are used"),
    ("KHR_materials_variants", "material variants are not selectable; each primitive's default material is used"),
    ("KHR_texture_basisu", "KTX2 (Basis Universal) textures are not decoded; a texture's fallback image, if it has one, is used"),
    ("EXT_texture_webp", "WebP texture sources are not read; a texture's fallback image, if it has one, is used"),
    ("EXT_texture_avif", "AVIF texture sources are not read; a texture's fallback image, if it has one, is used"),
    ("KHR_draco_mesh_compression", "Draco-compressed geometry is not decoded; the uncompressed data, if the file has it, is used"),
    ("EXT_meshopt_compression", "meshopt-compressed geometry is not decoded; the uncompressed data, if the file has it, is used"),
    ("KHR_mesh_quantization", "quantized vertex attributes are not read (a primitive that uses them is an error)"),
    ("EXT_mesh_gpu_instancing", "GPU instances are not rendered; only each node's own mesh is"),
    ("EXT_lights_image_based", "image-based lighting is not read from glTF; a sidecar's [sky] map = \"file.exr\" gives an environment map, the scene's extras.tonemeter a uniform sky"),
];

/// The material extensions tonemeter reads, and the keys each may hold.
const MATERIAL_EXTENSIONS: &[(&str, &[&str])] = &[
    (
        "KHR_materials_emissive_strength",
        &["emissiveStrength", "extensions", "extras"],
    ),
    ("KHR_materials_ior", &["ior", "extensions", "extras"]),
    (
        "KHR_materials_specular",
        &[
            "specularFactor",
            "specularTexture",
            "specularColorFactor",
            "specularColorTexture",
            "extensions",
            "extras",
        ],
    ),
    (
        "KHR_materials_transmission",
        &[
            "transmissionFactor",
            "transmissionTexture",
            "extensions",
            "extras",
        ],
    ),
    (
        "KHR_materials_volume",
        &[
            "thicknessFactor",
            "thicknessTexture",
            "attenuationDistance",
            "attenuationColor",
            "extensions",
            "extras",
        ],
    ),
];

/// Keys of a glTF 2.0 material.
const MATERIAL_KEYS: &[&str] = &[
    "name",
    "extensions",
    "extras",
    "pbrMetallicRoughness",
    "normalTexture",
    "occlusionTexture",
    "emissiveTexture",
    "emissiveFactor",
    "alphaMode",
    "alphaCutoff",
    "doubleSided",
];

/// Keys of `pbrMetallicRoughness`.
const PBR_KEYS: &[&str] = &[
    "baseColorFactor",
    "baseColorTexture",
    "metallicFactor",
    "roughnessFactor",
    "metallicRoughnessTexture",
    "extensions",
    "extras",
];

/// Keys of a textureInfo (normalTexture adds `scale`, occlusionTexture `strength`).
const TEXTURE_INFO_KEYS: &[&str] = &["index", "texCoord", "extensions", "extras"];

/// The extensions a textureInfo may carry, and their keys.
const TEXTURE_INFO_EXTENSIONS: &[(&str, &[&str])] = &[(
    "KHR_texture_transform",
    &[
        "offset",
        "rotation",
        "scale",
        "texCoord",
        "extensions",
        "extras",
    ],
)];

/// Keys of the objects outside materials whose misspelling would change the render
/// silently (a `translaton` leaves a node at the origin, an `intesity` a light at 1 cd):
/// (top-level array, its elements' keys).
const OBJECT_KEYS: &[(&str, &[&str])] = &[
    (
        "nodes",
        &[
            "camera",
            "children",
            "skin",
            "matrix",
            "mesh",
            "rotation",
            "scale",
            "translation",
            "weights",
            "name",
            "extensions",
            "extras",
        ],
    ),
    (
        "meshes",
        &["primitives", "weights", "name", "extensions", "extras"],
    ),
    (
        "cameras",
        &[
            "orthographic",
            "perspective",
            "type",
            "name",
            "extensions",
            "extras",
        ],
    ),
    ("scenes", &["nodes", "name", "extensions", "extras"]),
    (
        "textures",
        &["sampler", "source", "name", "extensions", "extras"],
    ),
    (
        "samplers",
        &[
            "magFilter",
            "minFilter",
            "wrapS",
            "wrapT",
            "name",
            "extensions",
            "extras",
        ],
    ),
];

/// Keys of the top-level glTF object.
const ROOT_KEYS: &[&str] = &[
    "asset",
    "scene",
    "scenes",
    "nodes",
    "meshes",
    "materials",
    "accessors",
    "bufferViews",
    "buffers",
    "samplers",
    "textures",
    "images",
    "cameras",
    "animations",
    "skins",
    "extensionsUsed",
    "extensionsRequired",
    "extensions",
    "extras",
];

/// Keys of a mesh primitive.
const PRIMITIVE_KEYS: &[&str] = &[
    "attributes",
    "indices",
    "material",
    "mode",
    "targets",
    "extensions",
    "extras",
];

/// Keys of a camera's `perspective` object.
const PERSPECTIVE_KEYS: &[&str] = &[
    "aspectRatio",
    "yfov",
    "zfar",
    "znear",
    "extensions",
    "extras",
];

/// Keys of a `KHR_lights_punctual` light and of its `spot` object.
const LIGHT_KEYS: &[&str] = &[
    "color",
    "intensity",
    "spot",
    "type",
    "range",
    "name",
    "extensions",
    "extras",
];
const SPOT_KEYS: &[&str] = &["innerConeAngle", "outerConeAngle", "extensions", "extras"];

/// Every extension name tonemeter knows, for suggestions.
fn known_extensions() -> Vec<&'static str> {
    SUPPORTED_EXTENSIONS
        .iter()
        .chain(PARTLY_SUPPORTED_EXTENSIONS)
        .chain(NO_EFFECT_EXTENSIONS)
        .copied()
        .chain(IGNORED_EXTENSIONS.iter().map(|(n, _)| *n))
        .collect()
}

/// Why an extension is not honoured: its entry in [`IGNORED_EXTENSIONS`], if it has one.
fn ignored_reason(name: &str) -> Option<&'static str> {
    IGNORED_EXTENSIONS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, r)| *r)
}

/// The end of the error for an unsupported extension in `extensionsRequired`: a suggestion
/// when the name looks like a misspelling of a supported one, and the supported list.
pub(crate) fn required_hint(name: &str) -> String {
    format!(
        "{} (supported: {})",
        did_you_mean(name, SUPPORTED_EXTENSIONS),
        SUPPORTED_EXTENSIONS.join(", ")
    )
}

/// Every warning the document's JSON gives, each starting with its JSON path.
pub(crate) fn check_document(raw: &Value) -> Vec<String> {
    let used: Vec<&str> = array(raw, "extensionsUsed")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut c = Checker {
        used: &used,
        out: Vec::new(),
    };
    c.extensions_used();
    let mut occlusion = Vec::new();
    for (i, m) in array(raw, "materials").iter().enumerate() {
        let loc = format!("materials[{i}]");
        if m.get("occlusionTexture").is_some() {
            occlusion.push(loc.clone());
        }
        c.material(m, &loc);
    }
    if let Some((first, rest)) = occlusion.split_first() {
        let more = match rest.len() {
            0 => String::new(),
            1 => " (and 1 more material)".to_string(),
            n => format!(" (and {n} more materials)"),
        };
        c.out.push(format!(
            "{first}.occlusionTexture: ignored by design: a path tracer computes the occlusion of light, so a painted ambient-occlusion map would darken twice{more}"
        ));
    }
    c.structure(raw);
    c.extras_near_misses(raw, "nodes", "diffusor", "it places no diffusor");
    c.extras_near_misses(raw, "nodes", "diffusor_grid", "it places no grid");
    c.extras_near_misses(raw, "nodes", "photometry", "no photometric file is read");
    c.extras_near_misses(raw, "scenes", "tonemeter", "no sky is read from it");
    c.out
}

struct Checker<'a> {
    /// The names in `extensionsUsed`.
    used: &'a [&'a str],
    out: Vec<String>,
}

impl Checker<'_> {
    fn extensions_used(&mut self) {
        let known = known_extensions();
        for (i, &name) in self.used.iter().enumerate() {
            let loc = format!("extensionsUsed[{i}]");
            if SUPPORTED_EXTENSIONS.contains(&name)
                || PARTLY_SUPPORTED_EXTENSIONS.contains(&name)
                || NO_EFFECT_EXTENSIONS.contains(&name)
            {
                continue;
            }
            let msg = match ignored_reason(name) {
                Some(why) => format!("{loc}: extension '{name}' not supported, ignored: {why}"),
                None => format!(
                    "{loc}: unknown extension '{name}' ignored{}",
                    did_you_mean(name, &known)
                ),
            };
            self.out.push(msg);
        }
    }

    /// Warn about every key of `v` (if it is an object) not in `valid`; return the object.
    fn keys<'v>(
        &mut self,
        v: &'v Value,
        loc: &str,
        valid: &[&str],
    ) -> Option<&'v Map<String, Value>> {
        let obj = v.as_object()?;
        self.out.extend(unknown_keys(obj, loc, valid));
        Some(obj)
    }

    /// Check the names in `obj.extensions` against the extensions read at this place; return
    /// the ones read, with their objects and keys.
    fn extensions<'v>(
        &mut self,
        obj: &'v Map<String, Value>,
        loc: &str,
        readable: &[(&'static str, &'static [&'static str])],
    ) -> Vec<(&'static str, &'static [&'static str], &'v Value)> {
        let Some(exts) = obj.get("extensions").and_then(Value::as_object) else {
            return Vec::new();
        };
        let names: Vec<&str> = readable.iter().map(|(n, _)| *n).collect();
        let mut found = Vec::new();
        for (name, v) in exts {
            let name = name.as_str();
            if let Some(&(n, keys)) = readable.iter().find(|(n, _)| *n == name) {
                found.push((n, keys, v));
            } else if let Some(why) = ignored_reason(name) {
                // Once for the file if `extensionsUsed` declares it, else here.
                if !self.used.contains(&name) {
                    self.out.push(format!(
                        "{loc}.extensions: extension '{name}' not supported, ignored: {why}"
                    ));
                }
            } else if SUPPORTED_EXTENSIONS.contains(&name)
                || PARTLY_SUPPORTED_EXTENSIONS.contains(&name)
            {
                self.out.push(format!(
                    "{loc}.extensions: extension '{name}' does not belong here; ignored"
                ));
            } else if !NO_EFFECT_EXTENSIONS.contains(&name) {
                let mut candidates = names.clone();
                candidates.extend(known_extensions());
                self.out.push(format!(
                    "{loc}.extensions: unknown extension '{name}' ignored{}",
                    did_you_mean(name, &candidates)
                ));
            }
        }
        found
    }

    /// A textureInfo at `loc` with the keys of its kind (`extra`: `scale`, `strength`).
    fn texture_info(&mut self, v: &Value, loc: &str, extra: &[&str]) {
        let valid: Vec<&str> = TEXTURE_INFO_KEYS.iter().chain(extra).copied().collect();
        let Some(obj) = self.keys(v, loc, &valid) else {
            return;
        };
        for (name, keys, ext) in self.extensions(obj, loc, TEXTURE_INFO_EXTENSIONS) {
            self.keys(ext, &format!("{loc}.extensions.{name}"), keys);
        }
    }

    /// The texture infos among the `valid` keys of `obj` (a material, its
    /// pbrMetallicRoughness or one of its extensions): the keys ending in `Texture`.
    fn textures_in(&mut self, obj: &Map<String, Value>, loc: &str, valid: &[&str]) {
        for (k, v) in obj.iter().filter(|(k, _)| valid.contains(&k.as_str())) {
            let extra: &[&str] = match k.as_str() {
                "normalTexture" => &["scale"],
                "occlusionTexture" => &["strength"],
                k if k.ends_with("Texture") => &[],
                _ => continue,
            };
            self.texture_info(v, &format!("{loc}.{k}"), extra);
        }
    }

    fn material(&mut self, m: &Value, loc: &str) {
        let Some(obj) = m.as_object() else {
            return;
        };
        for k in obj.keys().filter(|k| !MATERIAL_KEYS.contains(&k.as_str())) {
            // A pbrMetallicRoughness key one level too high is a common slip.
            let misplaced = PBR_KEYS
                .iter()
                .find(|p| *p == k)
                .copied()
                .or_else(|| nearest_key(k, PBR_KEYS));
            let hint = match (nearest_key(k, MATERIAL_KEYS), misplaced) {
                (None, Some(p)) => format!(" (did you mean 'pbrMetallicRoughness.{p}'?)"),
                _ => hint(k, MATERIAL_KEYS),
            };
            self.out
                .push(format!("{loc}.{k}: unknown key ignored{hint}"));
        }
        self.textures_in(obj, loc, MATERIAL_KEYS);
        if let Some(pbr) = obj.get("pbrMetallicRoughness") {
            let ploc = format!("{loc}.pbrMetallicRoughness");
            if let Some(p) = self.keys(pbr, &ploc, PBR_KEYS) {
                self.textures_in(p, &ploc, PBR_KEYS);
                self.extensions(p, &ploc, &[]);
            }
        }
        let exts = self.extensions(obj, loc, MATERIAL_EXTENSIONS);
        // The volume only matters under a transmitting surface.
        let transmits = exts.iter().any(|(n, _, e)| {
            *n == "KHR_materials_transmission"
                && e.get("transmissionFactor")
                    .and_then(Value::as_f64)
                    .is_some_and(|t| t > 0.0)
        });
        for (name, keys, ext) in exts {
            let eloc = format!("{loc}.extensions.{name}");
            let Some(e) = self.keys(ext, &eloc, keys) else {
                continue;
            };
            self.textures_in(e, &eloc, keys);
            let finite_distance = e
                .get("attenuationDistance")
                .and_then(Value::as_f64)
                .is_some_and(f64::is_finite);
            if name == "KHR_materials_volume" && finite_distance && transmits {
                self.out.push(format!(
                    "{eloc}.attenuationDistance: absorption inside the volume (Beer's law) is not modelled; the material transmits as if attenuationDistance were infinite"
                ));
            }
        }
    }

    /// The keys of the document, its nodes, meshes and primitives, cameras, scenes,
    /// textures, samplers and punctual lights.
    fn structure(&mut self, raw: &Value) {
        self.keys(raw, "", ROOT_KEYS);
        for &(name, keys) in OBJECT_KEYS {
            for (i, v) in array(raw, name).iter().enumerate() {
                self.keys(v, &format!("{name}[{i}]"), keys);
            }
        }
        for (i, m) in array(raw, "meshes").iter().enumerate() {
            for (j, p) in array(m, "primitives").iter().enumerate() {
                self.keys(p, &format!("meshes[{i}].primitives[{j}]"), PRIMITIVE_KEYS);
            }
        }
        for (i, c) in array(raw, "cameras").iter().enumerate() {
            if let Some(p) = c.get("perspective") {
                self.keys(p, &format!("cameras[{i}].perspective"), PERSPECTIVE_KEYS);
            }
        }
        for (i, n) in array(raw, "nodes").iter().enumerate() {
            if let Some(l) = n.pointer("/extensions/KHR_lights_punctual") {
                let loc = format!("nodes[{i}].extensions.KHR_lights_punctual");
                self.keys(l, &loc, &["light", "extensions", "extras"]);
            }
        }
        let Some(root) = raw.pointer("/extensions/KHR_lights_punctual") else {
            return;
        };
        let loc = "extensions.KHR_lights_punctual";
        self.keys(root, loc, &["lights", "extensions", "extras"]);
        for (i, l) in array(root, "lights").iter().enumerate() {
            let lloc = format!("{loc}.lights[{i}]");
            self.keys(l, &lloc, LIGHT_KEYS);
            if let Some(spot) = l.get("spot") {
                self.keys(spot, &format!("{lloc}.spot"), SPOT_KEYS);
            }
        }
    }

    /// Keys of `extras` on each element of the top-level array `array_name` that are close to, but
    /// not exactly, `wanted` (`difusor`, `Diffusor`); `effect` says what the key does not do.
    fn extras_near_misses(&mut self, raw: &Value, array_name: &str, wanted: &str, effect: &str) {
        let what = array_name.trim_end_matches('s');
        for (i, item) in array(raw, array_name).iter().enumerate() {
            let Some(extras) = item.get("extras").and_then(Value::as_object) else {
                continue;
            };
            let named = item
                .get("name")
                .and_then(Value::as_str)
                .map(|n| format!(" ({what} '{n}')"))
                .unwrap_or_default();
            for k in extras.keys() {
                if let Some(v) = nearest(k, &[wanted]) {
                    self.out.push(format!(
                        "{array_name}[{i}].extras.{k}{named}: key ignored, {effect} (did you mean '{v}'?)"
                    ));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_are_consistent() {
        let known = known_extensions();
        let mut sorted = known.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), known.len(), "an extension is listed twice");
        for (n, _) in MATERIAL_EXTENSIONS {
            assert!(known.contains(n), "{n}");
        }
        for (n, _) in TEXTURE_INFO_EXTENSIONS {
            assert!(SUPPORTED_EXTENSIONS.contains(n), "{n}");
        }
    }
}
