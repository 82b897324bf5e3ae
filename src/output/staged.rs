//! All-or-nothing output of one command: every file is first written to a hidden temporary
//! beside its target (`.NAME.tmp-PID`, same folder so the rename stays on one filesystem),
//! and only when every one was written are they renamed into place. A failure before that
//! removes the temporaries; a failure while renaming puts back the files already replaced.
//! Either way the earlier outputs keep their old bytes.

use crate::{Error, Result};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// The hidden temporary `target` is staged in: `.NAME.tmp-PID` in the same folder.
pub fn temp_path(target: &Path) -> PathBuf {
    sibling(target, "tmp")
}

/// `.NAME.<what>-PID` beside `path`.
fn sibling(path: &Path, what: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{what}-{}", std::process::id()))
}

/// Check, before any work, that each target can be an output file: no folder of that name is
/// in the way, and the nearest existing ancestor is a folder. Nothing is created.
pub fn check_targets<P: AsRef<Path>>(targets: impl IntoIterator<Item = P>) -> Result<()> {
    for t in targets {
        let t = t.as_ref();
        if t.is_dir() {
            return Err(in_the_way(
                t,
                "a folder of that name is in the way of this output file",
            ));
        }
        let mut parent = t.parent();
        while let Some(p) = parent.filter(|p| !p.as_os_str().is_empty()) {
            if p.exists() {
                if !p.is_dir() {
                    return Err(in_the_way(
                        p,
                        "is a file, but an output folder is meant to be here",
                    ));
                }
                break;
            }
            parent = p.parent();
        }
    }
    Ok(())
}

fn in_the_way(path: &Path, what: &str) -> Error {
    Error::io(
        path,
        io::Error::other(format!("{what}; no output was written")),
    )
}

/// One command's output files, staged until [`Staged::commit`]. Dropping it without a commit
/// removes the temporaries.
#[derive(Default)]
pub struct Staged {
    /// (target, temporary), in the order they were staged.
    files: Vec<(PathBuf, PathBuf)>,
}

impl Staged {
    /// Nothing staged yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Let `write` create the file at the temporary path it is given, for `target`. An error
    /// names `target` (not the temporary) and removes the temporary.
    pub fn write_with(
        &mut self,
        target: &Path,
        write: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<()> {
        check_targets([target])?;
        if self.files.iter().any(|(t, _)| t == target) {
            return Err(Error::io(
                target,
                io::Error::other("two outputs of this command would have this name"),
            ));
        }
        let tmp = temp_path(target);
        match write(&tmp) {
            Ok(()) => {
                self.files.push((target.to_path_buf(), tmp));
                Ok(())
            }
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                Err(name_target(e, &tmp, target))
            }
        }
    }

    /// Stage `bytes` for `target`.
    pub fn write_bytes(&mut self, target: &Path, bytes: &[u8]) -> Result<()> {
        self.write_with(target, |tmp| {
            fs::write(tmp, bytes).map_err(|e| Error::io(tmp, e))
        })
    }

    /// The targets staged so far, in order.
    pub fn targets(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|(t, _)| t.as_path())
    }

    /// Rename every temporary into place and return the targets written, in order. If one
    /// rename fails, the files replaced before it get their old contents back (kept as hard
    /// links `.NAME.old-PID` until the end), new ones are removed, and the error names the
    /// file that failed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        // Checked while `self` still owns the temporaries, so that `Drop` removes them.
        check_targets(self.files.iter().map(|(t, _)| t))?;
        let files = std::mem::take(&mut self.files);
        // (target, backup of its old contents if it had any)
        let mut done: Vec<(&Path, Option<PathBuf>)> = Vec::new();
        let mut failure = None;
        for (target, tmp) in &files {
            let backup = if target.exists() {
                let b = sibling(target, "old");
                let _ = fs::remove_file(&b);
                if let Err(e) =
                    fs::hard_link(target, &b).or_else(|_| fs::copy(target, &b).map(drop))
                {
                    failure = Some(Error::io(target, e));
                    break;
                }
                Some(b)
            } else {
                None
            };
            if let Err(e) = fs::rename(tmp, target) {
                if let Some(b) = &backup {
                    let _ = fs::remove_file(b);
                }
                failure = Some(Error::io(target, e));
                break;
            }
            done.push((target, backup));
        }
        match failure {
            None => {
                for b in done.iter().filter_map(|(_, b)| b.as_ref()) {
                    let _ = fs::remove_file(b);
                }
                Ok(files.iter().map(|(t, _)| t.clone()).collect())
            }
            Some(e) => {
                for (target, backup) in done.iter().rev() {
                    match backup {
                        Some(b) => {
                            let _ = fs::rename(b, target);
                        }
                        None => {
                            let _ = fs::remove_file(target);
                        }
                    }
                }
                for (_, tmp) in &files {
                    let _ = fs::remove_file(tmp);
                }
                Err(e)
            }
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (_, tmp) in &self.files {
            let _ = fs::remove_file(tmp);
        }
    }
}

/// An error from writing the temporary, told about the target the user asked for.
fn name_target(e: Error, tmp: &Path, target: &Path) -> Error {
    let tmp_name = tmp.to_string_lossy().into_owned();
    let mentions_tmp = |p: &Path| {
        let p = p.to_string_lossy();
        p.contains(&tmp_name) || tmp_name.contains(&*p)
    };
    match e {
        Error::Io { path, error } if mentions_tmp(&path) => Error::io(target, error),
        Error::Image { path, message } if mentions_tmp(&path) => Error::image(target, message),
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("tonemeter-staged-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_write_leaves_the_old_files_and_no_temporaries() {
        let d = dir("fail");
        fs::write(d.join("a.txt"), b"old a").unwrap();
        let mut s = Staged::new();
        s.write_bytes(&d.join("a.txt"), b"new a").unwrap();
        let r = s.write_with(&d.join("b.txt"), |tmp| {
            fs::write(tmp, b"half").unwrap();
            Err(Error::io(tmp, io::Error::other("disk full")))
        });
        let e = r.unwrap_err().to_string();
        assert!(e.contains("b.txt: disk full") && !e.contains("tmp-"), "{e}");
        drop(s);
        assert_eq!(fs::read(d.join("a.txt")).unwrap(), b"old a");
        assert_eq!(listing(&d), ["a.txt"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn commit_replaces_all_and_a_failed_rename_restores_the_earlier_ones() {
        let d = dir("commit");
        fs::write(d.join("a.txt"), b"old a").unwrap();
        let mut s = Staged::new();
        s.write_bytes(&d.join("a.txt"), b"new a").unwrap();
        s.write_bytes(&d.join("b.txt"), b"new b").unwrap();
        assert_eq!(listing(&d).len(), 3, "a.txt and two hidden temporaries");
        let written = s.commit().unwrap();
        assert_eq!(written, [d.join("a.txt"), d.join("b.txt")]);
        assert_eq!(fs::read(d.join("a.txt")).unwrap(), b"new a");
        assert_eq!(listing(&d), ["a.txt", "b.txt"]);

        // A folder appears where c.txt goes after staging: commit fails, a.txt and b.txt
        // keep the bytes they had, nothing else is left.
        let mut s = Staged::new();
        s.write_bytes(&d.join("a.txt"), b"newer a").unwrap();
        s.write_bytes(&d.join("c.txt"), b"c").unwrap();
        fs::create_dir(d.join("c.txt")).unwrap();
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("c.txt") && e.contains("folder"), "{e}");
        assert_eq!(fs::read(d.join("a.txt")).unwrap(), b"new a");
        assert_eq!(listing(&d), ["a.txt", "b.txt", "c.txt"]);
        fs::remove_dir(d.join("c.txt")).unwrap();

        // The second rename fails (its temporary vanished) after the first replaced a.txt:
        // a.txt gets its old bytes back, the new d.txt is not left behind.
        let mut s = Staged::new();
        s.write_bytes(&d.join("a.txt"), b"newest a").unwrap();
        s.write_bytes(&d.join("d.txt"), b"d").unwrap();
        s.write_bytes(&d.join("e.txt"), b"e").unwrap();
        fs::remove_file(temp_path(&d.join("e.txt"))).unwrap();
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("e.txt"), "{e}");
        assert_eq!(fs::read(d.join("a.txt")).unwrap(), b"new a");
        assert_eq!(listing(&d), ["a.txt", "b.txt"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn check_targets_names_the_folder_in_the_way() {
        let d = dir("check");
        fs::create_dir(d.join("r.json")).unwrap();
        fs::write(d.join("file"), b"").unwrap();
        let e = check_targets([d.join("r.exr"), d.join("r.json")]).unwrap_err();
        assert!(e.to_string().contains("r.json: a folder"), "{e}");
        let e = check_targets([d.join("file/x.png")]).unwrap_err();
        assert!(e.to_string().contains("file: is a file"), "{e}");
        check_targets([d.join("new/sub/x.png")]).unwrap();
        fs::remove_dir_all(&d).unwrap();
    }
}
