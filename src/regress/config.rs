//! The config file (`scenes/regress.toml`): its `[[case]]` tables, checked, and the scene
//! each case names (a file beside the config or a scene built in code).

use std::path::{Path, PathBuf};

use super::builtin_scene;
use crate::scene::SceneDesc;
use crate::{Error, Result};

/// Prefix of scenes built in code instead of loaded from a file.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// The `[[case]]` tables of a config file.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default, rename = "case")]
    cases: Vec<Case>,
}

/// One regression case.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name, also the file stem of the references (letters, digits, `_`, `-`).
    pub name: String,
    /// Scene file relative to the config, or `builtin:<name>` (see [`builtin_scene`]).
    pub scene: String,
    /// Samples per pixel of a check.
    pub spp: u32,
    /// Image resolution `[width, height]` in pixels.
    pub resolution: [u32; 2],
    /// Seed of a check (the reference uses `seed + REFERENCE_SEED_OFFSET`).
    pub seed: u64,
    /// Samples per pixel of the reference.
    pub reference_spp: u32,
    /// Tone mapping operators whose scalefactors are compared.
    #[serde(default)]
    pub operators: Vec<String>,
    /// Samples per diffusor of a check (default [`DEFAULT_DIFFUSOR_SPP`]); the reference
    /// takes `diffusor_spp · reference_spp / spp`.
    #[serde(default)]
    pub diffusor_spp: Option<u32>,
    /// Maximum path length (default: the renderer's).
    #[serde(default)]
    pub max_depth: Option<u32>,
}

/// A parsed config: its cases and where the scenes and references are.
#[derive(Debug, Clone)]
pub struct Config {
    /// The config file.
    pub path: PathBuf,
    /// The folder scene paths are relative to.
    pub dir: PathBuf,
    /// The cases, in file order.
    pub cases: Vec<Case>,
}

impl Config {
    /// Read and check a config file (unknown keys, duplicate or unsafe names, budgets).
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Config::parse(path, &text)
    }

    /// Parse config text; `path` names the file in messages and anchors relative paths.
    pub fn parse(path: &Path, text: &str) -> Result<Config> {
        let file: ConfigFile =
            toml::from_str(text).map_err(|e| Error::scene(path, e.to_string()))?;
        let mut seen = std::collections::BTreeSet::new();
        for c in &file.cases {
            let bad = |msg: String| Error::scene_at(path, format!("case '{}'", c.name), msg);
            if c.name.is_empty()
                || !c
                    .name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
            {
                return Err(bad(
                    "name must be non-empty and use only letters, digits, '_' and '-'".into(),
                ));
            }
            if !seen.insert(c.name.clone()) {
                return Err(bad("duplicate case name".into()));
            }
            if c.spp == 0 || c.resolution[0] == 0 || c.resolution[1] == 0 {
                return Err(bad("spp and resolution must be at least 1".into()));
            }
            if c.reference_spp < c.spp {
                return Err(bad(format!(
                    "reference_spp ({}) must be at least spp ({})",
                    c.reference_spp, c.spp
                )));
            }
            if c.diffusor_spp == Some(0) {
                return Err(bad("diffusor_spp must be at least 1".into()));
            }
        }
        Ok(Config {
            path: path.to_path_buf(),
            dir: path
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_else(|| PathBuf::from(".")),
            cases: file.cases,
        })
    }

    /// The folder of the references: `<config dir>/refs`.
    pub fn refs_dir(&self) -> PathBuf {
        self.dir.join("refs")
    }

    /// Load (or build) the scene of a case.
    pub fn scene(&self, case: &Case) -> Result<SceneDesc> {
        match case.scene.strip_prefix(BUILTIN_PREFIX) {
            Some(name) => builtin_scene(name).unwrap_or_else(|| {
                Err(Error::scene_at(
                    &self.path,
                    format!("case '{}'", case.name),
                    format!("unknown built-in scene '{name}' (built-in scenes: room)"),
                ))
            }),
            None => crate::scene::load(&self.dir.join(&case.scene)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_rejects_unknown_keys_and_bad_names() {
        let p = Path::new("scenes/regress.toml");
        let ok = "[[case]]\nname='a'\nscene='builtin:room'\nspp=4\nresolution=[8,6]\nseed=1\nreference_spp=16\n";
        let c = Config::parse(p, ok).unwrap();
        assert_eq!(c.cases[0].operators, Vec::<String>::new());
        assert_eq!(c.refs_dir(), Path::new("scenes/refs"));
        assert!(Config::parse(p, &format!("{ok}colour=1\n")).is_err());
        assert!(Config::parse(p, &ok.replace("'a'", "'../a'")).is_err());
        assert!(Config::parse(p, &ok.replace("reference_spp=16", "reference_spp=2")).is_err());
        assert!(
            Config::parse(p, &format!("{ok}{ok}")).is_err(),
            "duplicate name"
        );
    }
}
