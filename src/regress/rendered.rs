//! A render of a case as data (its image and [`CaseData`]) and as files: the reference pair
//! `<name>.exr` + `<name>.json` that `--update` writes and a check reads.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::image::{exr, DiffusorReading, RadianceImage};
use crate::output::staged::Staged;
use crate::{Error, Result};

/// The render settings recorded in a reference JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderRecord {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// `[width, height]` in pixels.
    pub resolution: [u32; 2],
    /// Samples per diffusor.
    pub diffusor_spp: u32,
}

/// Everything a render of a case is compared on besides its image: the JSON next to the
/// reference EXR (and the `<name>.json` failure artefact's `test` part).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaseData {
    /// Diffusor readings (lux), in render order.
    pub diffusors: Vec<DiffusorReading>,
    /// Per operator, its scalefactor-like values by key (e.g. `{"ward94": {"m": 0.013}}`).
    #[serde(default)]
    pub tonemap: BTreeMap<String, BTreeMap<String, f64>>,
    /// How it was rendered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub render: Option<RenderRecord>,
}

/// A render of a case: the image (with its variance channel) and the data.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The image, cd/m², with `variance`.
    pub image: RadianceImage,
    /// Diffusors and tone mapping values.
    pub data: CaseData,
}

impl Rendered {
    /// The path of `<dir>/<name>.exr` and `.json`.
    pub fn paths(dir: &Path, name: &str, infix: &str) -> (PathBuf, PathBuf) {
        (
            dir.join(format!("{name}{infix}.exr")),
            dir.join(format!("{name}{infix}.json")),
        )
    }

    /// Read a reference pair `<dir>/<name>.exr` + `.json`. A missing file is an
    /// [`Error::Config`] that tells the user to run `tonemeter regress --update`.
    pub fn read(dir: &Path, name: &str) -> Result<Rendered> {
        let (exr_path, json_path) = Rendered::paths(dir, name, "");
        for p in [&exr_path, &json_path] {
            if !p.is_file() {
                return Err(Error::Config(format!(
                    "{}: no reference for case '{name}'; run `tonemeter regress --update` to render it",
                    p.display()
                )));
            }
        }
        let image = exr::read(&exr_path)?;
        let bytes = std::fs::read(&json_path).map_err(|e| Error::io(&json_path, e))?;
        let data: CaseData = serde_json::from_slice(&bytes)
            .map_err(|e| Error::scene(&json_path, format!("bad reference JSON: {e}")))?;
        Ok(Rendered { image, data })
    }

    /// Stage `<dir>/<name><infix>.exr` and `.json` in `staged` (creating `dir`).
    pub fn stage(&self, staged: &mut Staged, dir: &Path, name: &str, infix: &str) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let (exr_path, json_path) = Rendered::paths(dir, name, infix);
        staged.write_with(&exr_path, |p| exr::write(p, &self.image))?;
        staged.write_bytes(&json_path, &to_json(&self.data)?)
    }
}

/// Pretty JSON with a final newline.
pub(super) fn to_json<T: serde::Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut bytes = serde_json::to_vec_pretty(v)
        .map_err(|e| Error::Config(format!("cannot encode JSON: {e}")))?;
    bytes.push(b'\n');
    Ok(bytes)
}
