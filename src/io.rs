//! Atomic file output: write to a temporary file in the same folder, then rename, so an
//! existing output is never lost or half-written (a crash or SIGINT leaves the old file).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary sibling used while `path` is being written.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> crate::Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = fs::File::create(tmp).map_err(|e| crate::Error::io(tmp, e))?;
        f.write_all(bytes).map_err(|e| crate::Error::io(tmp, e))?;
        f.sync_all().map_err(|e| crate::Error::io(tmp, e))
    })
}

/// Let `write` create the file at the temporary path it is given, then rename it over
/// `path`. On error the temporary file is removed and `path` is untouched.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> crate::Result<()>,
) -> crate::Result<()> {
    let tmp = temp_path_for(path);
    match write(&tmp) {
        Ok(()) => fs::rename(&tmp, path).map_err(|e| {
            let _ = fs::remove_file(&tmp);
            crate::Error::io(path, e)
        }),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn failed_write_keeps_old_file() {
        let dir = std::env::temp_dir().join(format!("tonemeter-io-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.txt");
        write_atomic(&p, b"old").unwrap();
        let r = write_atomic_with(&p, |tmp| {
            fs::write(tmp, b"half").unwrap();
            Err(crate::Error::Config("boom".into()))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert!(!temp_path_for(&p).exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
