//! The files a scene file names: its folder, and relative references resolved strictly
//! inside that folder (every loader refuses to read outside it).
use std::path::{Component, Path, PathBuf};

/// The folder that relative references in the scene file `path` start from.
pub(crate) fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Resolve a relative file reference inside `folder`. Errors (as the end of a sentence that
/// starts with the file's name): absolute, escaping the folder (lexically or through a
/// symlink), missing, or a directory.
pub(crate) fn resolve_in_folder(folder: &Path, rel: &str) -> Result<PathBuf, String> {
    let p = Path::new(rel);
    let mut depth: i64 = 0;
    for c in p.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => {
                return Err(
                    "is an absolute path; only paths relative to the scene folder are allowed"
                        .into(),
                )
            }
            Component::ParentDir => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!(
                        "resolves outside the scene folder {}",
                        folder.display()
                    ));
                }
            }
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
        }
    }
    let full = folder.join(p);
    let canon = std::fs::canonicalize(&full).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("not found (looked for {})", full.display())
        } else {
            format!("cannot be opened ({}): {e}", full.display())
        }
    })?;
    if let Ok(cf) = std::fs::canonicalize(folder) {
        if !canon.starts_with(&cf) {
            return Err(format!(
                "resolves outside the scene folder {} (through a link)",
                folder.display()
            ));
        }
    }
    if canon.is_dir() {
        return Err(format!("is a directory, not a file ({})", full.display()));
    }
    Ok(canon)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_in_folder_refuses_escapes() {
        let here = Path::new(env!("CARGO_MANIFEST_DIR"));
        assert!(resolve_in_folder(here, "Cargo.toml").is_ok());
        assert!(resolve_in_folder(here, "src/../Cargo.toml").is_ok());
        for (rel, refusal) in [
            ("../x", "outside"),
            ("src/../../x", "outside"),
            ("/etc/passwd", "absolute"),
            ("src", "directory"),
            ("nope.png", "not found"),
        ] {
            let e = resolve_in_folder(here, rel).unwrap_err();
            assert!(e.contains(refusal), "{rel}: {e}");
        }
    }
}
