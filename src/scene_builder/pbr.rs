//! A glTF metallic-roughness material as the builder writes it: the core factors plus
//! `KHR_materials_specular`, `_ior`, `_transmission`, `_volume` and `_emissive_strength`.

use serde_json::{json, Map, Value};
use std::collections::BTreeSet;

/// A glTF metallic-roughness material. `None` extension fields are left out of the file,
/// so the loader applies the specification's defaults.
#[derive(Debug, Clone)]
pub struct Pbr {
    /// `name`.
    pub name: String,
    /// `baseColorFactor` rgb (alpha 1).
    pub base: [f64; 3],
    /// `metallicFactor`.
    pub metallic: f64,
    /// `roughnessFactor` (perceptual roughness).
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
    /// `doubleSided` (emission from both faces).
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

    /// A Lambertian surface (specularFactor 0: no specular layer) of albedo `albedo` per
    /// channel.
    pub fn lambert_rgb(name: &str, albedo: [f64; 3]) -> Self {
        Pbr {
            specular_factor: Some(0.0),
            ..Pbr::dielectric(name, albedo, 1.0)
        }
    }

    /// A Lambertian surface of grey `albedo`.
    pub fn lambert(name: &str, albedo: f64) -> Self {
        Pbr::lambert_rgb(name, [albedo; 3])
    }

    /// A Lambertian surface of grey `albedo` emitting white `luminance_cd_m2` from its front
    /// face, or from both faces if `two_sided`.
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

    /// The material's JSON; the extensions it uses are added to `used`.
    pub(super) fn json(&self, used: &mut BTreeSet<&'static str>) -> Value {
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
        let mut add = |name: &'static str, value: Value| {
            used.insert(name);
            ext.insert(name.into(), value);
        };
        let mut spec = Map::new();
        if let Some(f) = self.specular_factor {
            spec.insert("specularFactor".into(), json!(f));
        }
        if let Some(c) = self.specular_color {
            spec.insert("specularColorFactor".into(), json!(c));
        }
        if !spec.is_empty() {
            add("KHR_materials_specular", Value::Object(spec));
        }
        if let Some(ior) = self.ior {
            add("KHR_materials_ior", json!({ "ior": ior }));
        }
        if let Some(t) = self.transmission {
            add(
                "KHR_materials_transmission",
                json!({ "transmissionFactor": t }),
            );
        }
        if let Some(t) = self.volume_thickness {
            add("KHR_materials_volume", json!({ "thicknessFactor": t }));
        }
        // emissiveFactor is a colour in [0, 1]; the luminance goes into the strength.
        let peak = self.emission_cd_m2.iter().cloned().fold(0.0, f64::max);
        if peak > 0.0 {
            m["emissiveFactor"] = json!(self.emission_cd_m2.map(|c| c / peak));
            if peak != 1.0 {
                add(
                    "KHR_materials_emissive_strength",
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
