#![allow(dead_code)] // each target uses only part of this
// Shared by the fuzz targets: a private scratch folder, because the loaders read paths
// (tobj and the glTF/sidecar resolvers open sibling files), exactly as the CLI does.
use std::path::PathBuf;

/// `$TMPDIR/tonemeter-fuzz-<target>-<pid>/`, created once per process.
pub fn scratch(target: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tonemeter-fuzz-{target}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// A one-triangle OBJ + MTL, the geometry the sidecar target's inputs name (`seed.sh`
/// rewrites every `geometry = ...` to `geom.obj`).
pub const GEOM_OBJ: &str = "mtllib geom.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n";
/// The MTL of [`GEOM_OBJ`].
pub const GEOM_MTL: &str = "newmtl m\nKd 0.5 0.5 0.5\n";
