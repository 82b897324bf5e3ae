//! Find Embree 4 and link it. Order: `EMBREE_DIR`; a system install (pkg-config `embree4`,
//! standard library folders); the project-local copy that `scripts/provision-embree.sh`
//! puts in `third_party/embree4/lib`. Says which copy it used.
use std::path::{Path, PathBuf};

const LIB: &str = "libembree4.so";
const HOW: &str = "set EMBREE_DIR to a folder holding libembree4.so (or its lib/ parent), \
install a system Embree 4 (pkg-config embree4), or run scripts/provision-embree.sh";

fn find_in(dir: &Path) -> Option<PathBuf> {
    [dir.join("lib"), dir.join("lib64"), dir.to_path_buf()]
        .into_iter()
        .find(|d| d.join(LIB).exists())
}

fn main() {
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    println!("cargo:rerun-if-changed=build.rs");
    let manifest =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let provisioned = manifest.join("third_party/embree4/lib");
    println!("cargo:rerun-if-changed={}", provisioned.display());

    let (source, dir, system) = if let Ok(env_dir) = std::env::var("EMBREE_DIR") {
        match find_in(Path::new(&env_dir)) {
            Some(d) => ("EMBREE_DIR", d, false),
            None => panic!("EMBREE_DIR={env_dir} holds no {LIB} (looked in lib/, lib64/ and the folder itself); {HOW}"),
        }
    } else if let Some(d) = system_embree() {
        ("system", d, true)
    } else if provisioned.join(LIB).exists() {
        ("provisioned", provisioned, false)
    } else {
        panic!("Embree 4 not found; {HOW}");
    };
    println!("cargo:warning=embree4 from {source}: {}", dir.display());
    println!("cargo:rustc-link-search=native={}", dir.display());
    println!("cargo:rustc-link-lib=dylib=embree4");
    if !system {
        // The provisioned SONAME is hash-mangled and not on the loader's path: bake the
        // folder into RUNPATH so binaries, tests and benches run without LD_LIBRARY_PATH.
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
    }
}

fn system_embree() -> Option<PathBuf> {
    if let Ok(lib) = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("embree4")
    {
        if let Some(d) = lib.link_paths.iter().find(|d| d.join(LIB).exists()) {
            return Some(d.clone());
        }
    }
    [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
        "/usr/local/lib64",
    ]
    .iter()
    .map(PathBuf::from)
    .find(|d| d.join(LIB).exists())
}
