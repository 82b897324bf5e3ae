//! The CLI's outputs are all or nothing, its messages are plain words with one OS error each,
//! and its exit codes are 0 success, 1 a failure during the work, 2 a bad command line:
//! each case fed the real mistake through the binary, with the files on disk checked before
//! and after.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::scratch_dir;

fn tm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .args(args)
        .output()
        .expect("run tonemeter")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn default_scene() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf").into()
}

/// Every file in `dir` (not recursing) with its bytes; folders as `None`.
fn snapshot(dir: &Path) -> BTreeMap<String, Option<Vec<u8>>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let p = e.path();
            let bytes = p.is_file().then(|| std::fs::read(&p).unwrap());
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small render of the default scene into `dest` with `extra` options.
fn render_into(dest: &Path, extra: &[&str]) -> Output {
    let scene = default_scene();
    let mut args = vec![
        "render",
        scene.as_str(),
        "--spp",
        "2",
        "--resolution",
        "32x24",
        "--diffusor-spp",
        "64",
        "--threads",
        "1",
        "--out",
        s(dest),
    ];
    args.extend_from_slice(extra);
    tm(&args)
}

/// `default.json` is a folder: the render stops with one line naming it (exit 1) before it
/// renders, and the EXR and PNGs of the earlier render keep their bytes; no temporaries.
#[test]
fn a_folder_where_the_report_goes_leaves_every_earlier_output_untouched() {
    let dir = scratch_dir("outputs-render");
    let dest = dir.join("out");
    let r = render_into(&dest, &["--seed", "1", "--tonemap", "ward94"]);
    assert!(r.status.success(), "{}", text(&r).1);
    std::fs::remove_file(dest.join("default.json")).unwrap();
    std::fs::create_dir(dest.join("default.json")).unwrap();
    let before = snapshot(&dest);
    assert!(before.contains_key("default.exr") && before.contains_key("default.ward94.png"));

    // Another seed: every file would get new bytes.
    let r = render_into(&dest, &["--seed", "2", "--tonemap", "ward94"]);
    let (out, err) = text(&r);
    assert_eq!(r.status.code(), Some(1), "{out}\n{err}");
    let error_lines: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
    assert_eq!(error_lines.len(), 1, "{err}");
    assert!(
        error_lines[0].contains("default.json: a folder of that name is in the way"),
        "{err}"
    );
    assert!(!out.contains("rendered") && !out.contains("wrote"), "{out}");
    assert_eq!(snapshot(&dest), before, "files changed or temporaries left");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every file a render writes is listed in a "wrote" line and no other; nothing hidden is left.
#[test]
fn render_lists_exactly_the_files_it_wrote() {
    let dir = scratch_dir("outputs-wrote");
    let dest = dir.join("a/b");
    let r = render_into(&dest, &["--tonemap", "mean-value,ward94"]);
    let (out, err) = text(&r);
    assert!(r.status.success(), "{err}");
    let mut listed: Vec<String> = out
        .lines()
        .filter_map(|l| l.strip_prefix("wrote "))
        .map(|p| {
            Path::new(p)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    listed.sort();
    let on_disk: Vec<String> = snapshot(&dest).into_keys().collect();
    assert_eq!(listed, on_disk, "{out}");
    assert!(on_disk.iter().all(|f| !f.starts_with('.')), "{on_disk:?}");
    for f in [
        "default.exr",
        "default.json",
        "default.png",
        "default.ward94.png",
    ] {
        assert!(on_disk.iter().any(|d| d == f), "{f} missing: {on_disk:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A small EXR with absolute units and a variance channel, from a render.
fn rendered_exr(dir: &Path) -> PathBuf {
    let dest = dir.join("src");
    let r = render_into(&dest, &[]);
    assert!(r.status.success(), "{}", text(&r).1);
    dest.join("default.exr")
}

/// `tonemap --op all`: per-operator files are `OUT.<op>.png` like render's `<stem>.<op>.png`,
/// the output folder is created, and a folder in the way of one of them (exit 1, named)
/// leaves all earlier PNGs with their bytes.
#[test]
fn tonemap_all_is_all_or_nothing_and_names_files_like_render() {
    let dir = scratch_dir("outputs-tonemap");
    let exr = rendered_exr(&dir);
    let out = dir.join("new/folder/t.png");
    let r = tm(&["tonemap", s(&exr), "--op", "all", "--sheet", "-o", s(&out)]);
    let (so, se) = text(&r);
    assert!(r.status.success(), "{so}\n{se}");
    let folder = out.parent().unwrap();
    let first = snapshot(folder);
    for f in [
        "t.mean-value.png",
        "t.ward94.png",
        "t.sheet.png",
        "t.histogram.png",
    ] {
        assert!(first.contains_key(f), "{f} missing: {:?}", first.keys());
    }
    assert!(first.keys().all(|f| !f.contains('_')), "{:?}", first.keys());

    std::fs::remove_file(folder.join("t.ward94.png")).unwrap();
    std::fs::create_dir(folder.join("t.ward94.png")).unwrap();
    let before = snapshot(folder);
    let r = tm(&[
        "tonemap",
        s(&exr),
        "--op",
        "all",
        "--sheet",
        "--display-max-cd-m2",
        "300",
        "-o",
        s(&out),
    ]);
    let (so, se) = text(&r);
    assert_eq!(r.status.code(), Some(1), "{so}\n{se}");
    assert!(
        se.contains("t.ward94.png: a folder of that name is in the way"),
        "{se}"
    );
    assert!(!so.contains("wrote"), "{so}");
    assert_eq!(
        snapshot(folder),
        before,
        "files changed or temporaries left"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `compare --diff` into a missing folder creates it; a folder in the way of `--json` is an
/// error (exit 2) printed instead of a verdict, and nothing is written.
#[test]
fn compare_writes_its_outputs_before_its_verdict() {
    let dir = scratch_dir("outputs-compare");
    let exr = rendered_exr(&dir);
    let diff = dir.join("cmp/deep/diff.png");
    let json = dir.join("cmp/deep/metrics.json");
    let compare = || {
        tm(&[
            "compare",
            s(&exr),
            s(&exr),
            "--diff",
            s(&diff),
            "--json",
            s(&json),
        ])
    };
    let r = compare();
    let (so, se) = text(&r);
    assert_eq!(r.status.code(), Some(0), "{so}\n{se}");
    assert!(
        so.contains("agree") && diff.is_file() && json.is_file(),
        "{so}"
    );

    std::fs::remove_file(&json).unwrap();
    std::fs::create_dir(&json).unwrap();
    let before = snapshot(json.parent().unwrap());
    let r = compare();
    let (so, se) = text(&r);
    assert_eq!(r.status.code(), Some(2), "{so}\n{se}");
    assert!(
        se.contains("metrics.json: a folder of that name is in the way"),
        "{se}"
    );
    assert!(!so.contains("agree") && !so.contains("result"), "{so}");
    assert_eq!(snapshot(json.parent().unwrap()), before);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A missing input gives its OS error once, not twice.
#[test]
fn a_missing_file_names_its_os_error_once() {
    let dir = scratch_dir("outputs-missing");
    let missing = dir.join("nothing.exr");
    for args in [
        vec!["tonemap", s(&missing), "-o", s(&dir.join("x.png"))],
        vec!["compare", s(&missing), s(&missing)],
        vec!["render", s(&dir.join("nothing.obj")), "--out", s(&dir)],
    ] {
        let r = tm(&args);
        let (_, se) = text(&r);
        assert_ne!(r.status.code(), Some(0), "{args:?}");
        assert_eq!(se.matches("os error 2").count(), 1, "{args:?}: {se}");
        assert!(se.contains("nothing."), "{args:?}: {se}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Plain words: the units of an EXR, counts as integers and yes/no flags, not Rust names
/// or `0.000000`.
#[test]
fn tonemap_prints_units_counts_and_flags_in_words() {
    let dir = scratch_dir("outputs-words");
    let exr = rendered_exr(&dir);
    let out = dir.join("w.png");
    let r = tm(&["tonemap", s(&exr), "--op", "all", "-o", s(&out)]);
    let (so, se) = text(&r);
    assert!(r.status.success(), "{se}");
    assert!(
        so.contains("absolute (cd/m²)") && !so.contains("AbsoluteCdM2"),
        "{so}"
    );
    let line = |name: &str| {
        so.lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("no {name} line: {so}"))
            .to_string()
    };
    let bins = line("window_bins");
    let n: Vec<&str> = bins.split_whitespace().collect();
    assert!(
        n.len() == 3 && n[1].parse::<u64>().is_ok() && n[2] == "bins",
        "{bins}"
    );
    let flag = line("fell_back_to_all_pixels");
    assert!(
        flag.trim_end().ends_with(" no") || flag.trim_end().ends_with(" yes"),
        "{flag}"
    );
    // Relative units say so in words, and compare's mismatch names both in words.
    let rel = dir.join("rel.exr");
    exr::prelude::write_rgb_file(&rel, 32, 24, |x, _| (x as f32 + 1.0, 1.0, 1.0)).unwrap();
    let r = tm(&["tonemap", s(&rel), "-o", s(&out)]);
    assert!(
        text(&r).0.contains("relative (no absolute scale)"),
        "{}",
        text(&r).0
    );
    let r = tm(&["compare", s(&exr), s(&rel)]);
    let (_, se) = text(&r);
    assert!(
        !se.contains("AbsoluteCdM2") && !se.contains("Relative"),
        "{se}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exit code 2 for a bad command line (clap's and the values checked after parsing), before
/// any work or output; 1 for a failure during the work; the codes are in `--help`.
#[test]
fn exit_codes_tell_a_bad_command_line_from_a_failure() {
    let dir = scratch_dir("outputs-codes");
    let scene = default_scene();
    let dest = dir.join("never");
    let bad_lines: Vec<Vec<&str>> = vec![
        vec!["render", &scene, "--no-such-flag"],
        vec!["render", &scene, "--tonemap", "ward-94", "--out", s(&dest)],
        vec!["render", &scene, "--diffusor-spp", "0", "--out", s(&dest)],
        vec!["render", &scene, "--spp", "0", "--out", s(&dest)],
        vec!["tonemap", "in.exr", "--op", "nope", "-o", s(&dest)],
        vec!["tonemap", "in.exr", "--encoding", "rgb", "-o", s(&dest)],
        vec!["tonemap", "in.exr", "--units-scale", "-1", "-o", s(&dest)],
        vec!["tonemap", "in.exr", "--colour-mode", "hue", "-o", s(&dest)],
        vec![
            "chart",
            &scene,
            "--spp",
            "1,2",
            "--reference-spp",
            "4",
            "--out",
            s(&dest),
        ],
        vec!["stability", &scene, "--seeds", "1", "--out", s(&dest)],
    ];
    for args in bad_lines {
        let r = tm(&args);
        let (so, se) = text(&r);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {so}\n{se}");
        assert!(!se.contains("panicked") && !so.contains("rendered"), "{se}");
    }
    let r = tm(&["render", &scene, "--tonemap", "ward-94", "--out", s(&dest)]);
    assert!(text(&r).1.contains("ward94"), "names the valid operators");
    assert!(
        !dest.exists(),
        "a bad command line wrote {}",
        dest.display()
    );

    // Failures during the work: a missing scene, a scene file that is not one.
    let png = dir.join("picture.obj");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").unwrap();
    for args in [
        vec!["render", "no-such-scene.gltf", "--out", s(&dest)],
        vec!["tonemap", "no-such.exr", "-o", s(&dest)],
        vec!["render", s(&png), "--out", s(&dest)],
    ] {
        let r = tm(&args);
        assert_eq!(r.status.code(), Some(1), "{args:?}: {}", text(&r).1);
    }
    let r = tm(&["render", s(&png), "--out", s(&dest)]);
    let se = text(&r).1;
    assert!(
        se.contains("picture.obj: not an OBJ file") && se.contains("PNG") && !se.contains("light"),
        "{se}"
    );
    assert!(!dest.exists(), "a failed render wrote {}", dest.display());
    for cmd in [
        "render",
        "tonemap",
        "compare",
        "regress",
        "chart",
        "stability",
        "view",
    ] {
        let r = tm(&[cmd, "--help"]);
        let so = text(&r).0;
        assert!(
            so.contains("Exit codes:") && so.contains("2    a bad command line"),
            "{cmd}: {so}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `regress` finds `scenes/regress.toml` from a subfolder of the project; `--update` replaces
/// the references only when every case rendered; a check prints each case's error before
/// its summary line, with stdout and stderr going to one file (a pipe, not a terminal); and
/// with no project above, the message says how to point at a config.
#[test]
fn regress_finds_its_config_updates_all_or_nothing_and_prints_errors_first() {
    let dir = scratch_dir("outputs-regress");
    let project = dir.join("proj");
    let refs = project.join("scenes/refs");
    std::fs::create_dir_all(project.join("scenes")).unwrap();
    let cwd = project.join("deep/down");
    std::fs::create_dir_all(&cwd).unwrap();
    let case = |name: &str, scene: &str| {
        format!("[[case]]\nname = \"{name}\"\nscene = \"{scene}\"\nspp = 1\nresolution = [8, 6]\nseed = 1\nreference_spp = 2\ndiffusor_spp = 16\n")
    };
    std::fs::write(
        project.join("scenes/regress.toml"),
        case("room", "builtin:room") + &case("broken", "missing.gltf"),
    )
    .unwrap();
    let regress = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_tonemeter"))
            .arg("regress")
            .args(args)
            .current_dir(&cwd)
            .output()
            .unwrap()
    };
    let r = regress(&["--update", "--case", "room", "--threads", "1"]);
    assert_eq!(r.status.code(), Some(0), "{:?}", text(&r));
    let before = snapshot(&refs);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        ["room.exr", "room.json"],
        "found the config from a subfolder"
    );
    let r = regress(&["--update", "--threads", "1"]);
    let (so, se) = text(&r);
    assert_eq!(r.status.code(), Some(2), "{so}\n{se}");
    assert!(
        se.contains("case 'broken'")
            && se.contains("missing.gltf")
            && se.contains("no reference was updated"),
        "{se}"
    );
    assert!(!so.contains("wrote"), "{so}");
    assert_eq!(
        snapshot(&refs),
        before,
        "references changed or temporaries left"
    );

    let log = dir.join("log.txt");
    let file = std::fs::File::create(&log).unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .args(["regress", "--threads", "1"])
        .current_dir(&cwd)
        .stdout(file.try_clone().unwrap())
        .stderr(file)
        .status()
        .unwrap();
    let both = std::fs::read_to_string(&log).unwrap();
    assert_eq!(r.code(), Some(2), "{both}");
    let lines: Vec<&str> = both.lines().collect();
    let error = lines
        .iter()
        .position(|l| {
            l.starts_with("tonemeter: error: case 'broken'")
                && l.contains("no reference for case 'broken'")
        })
        .unwrap_or_else(|| panic!("no error line: {both}"));
    let summary = lines
        .iter()
        .position(|l| l.starts_with("regress: 2 cases: ") && l.ends_with(", 1 error"))
        .unwrap_or_else(|| panic!("no summary line: {both}"));
    assert!(error < summary, "{both}");
    // At 1 spp the room fails against its 2-spp reference: its artefacts go to the project's
    // target/, not the current folder's.
    assert!(
        project.join("target/regress-out/room.json").is_file(),
        "{both}"
    );
    assert!(!cwd.join("target").exists());

    let lone = dir.join("lone");
    std::fs::create_dir_all(&lone).unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_tonemeter"))
        .arg("regress")
        .current_dir(&lone)
        .output()
        .unwrap();
    let (_, se) = text(&r);
    assert_eq!(r.status.code(), Some(2), "{se}");
    assert!(
        se.contains("no project root") && se.contains("--config"),
        "{se}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
