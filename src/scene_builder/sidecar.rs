//! The TOML sidecar written beside a built glTF (`docs/scene-format.md`): a camera given by
//! position and look-at point, and diffusors, the way a user adds them to a scene file they
//! do not edit (as `scenes/cornell_box.toml` does).

use serde::Serialize;

/// A sidecar's camera and `[[diffusor]]` tables; [`Sidecar::toml`] writes them with the
/// geometry file it names.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Sidecar {
    #[serde(skip_serializing_if = "Option::is_none")]
    camera: Option<CameraTable>,
    #[serde(rename = "diffusor", skip_serializing_if = "Vec::is_empty")]
    diffusors: Vec<DiffusorTable>,
}

#[derive(Debug, Clone, Serialize)]
struct CameraTable {
    name: String,
    position: [f64; 3],
    look_at: [f64; 3],
    yfov_deg: f64,
}

#[derive(Debug, Clone, Serialize)]
struct DiffusorTable {
    name: String,
    position: [f64; 3],
    normal: [f64; 3],
}

#[derive(Serialize)]
struct File<'a> {
    geometry: &'a str,
    #[serde(flatten)]
    tables: &'a Sidecar,
}

impl Sidecar {
    /// The camera (the scene's first): at `position` looking at `look_at`, +Y up.
    pub fn camera(&mut self, name: &str, position: [f64; 3], look_at: [f64; 3], yfov_deg: f64) {
        self.camera = Some(CameraTable {
            name: name.into(),
            position,
            look_at,
            yfov_deg,
        });
    }

    /// A diffusor at `position` (m) facing `normal`.
    pub fn diffusor(&mut self, name: &str, position: [f64; 3], normal: [f64; 3]) {
        self.diffusors.push(DiffusorTable {
            name: name.into(),
            position,
            normal,
        });
    }

    /// The sidecar's text, naming `geometry` (a path relative to the sidecar).
    pub fn toml(&self, geometry: &str) -> crate::Result<String> {
        toml::to_string(&File {
            geometry,
            tables: self,
        })
        .map_err(|e| crate::Error::Config(format!("cannot encode the sidecar as TOML: {e}")))
    }
}
