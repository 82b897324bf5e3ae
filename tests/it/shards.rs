//! Shards through the binary: a render split into shards (`render --shard I/N`,
//! `--samples A..B`) and merged (`merge`) writes the same EXR, readings and pictures, byte for
//! byte, as one render with every sample; `merge` refuses parts that do not belong together
//! or do not cover every sample exactly once, and truncated files, with one message each.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::scratch_dir;

/// The binary with `args`, outside any Slurm or Kubernetes job.
fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tonemeter"));
    c.args(args);
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(v);
    }
    c
}

fn tm_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = command(args);
    c.envs(env.iter().copied());
    c.output().expect("run tonemeter")
}

fn tm(args: &[&str]) -> Output {
    tm_env(args, &[])
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn default_scene() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf").into()
}

/// Settings that reach every part of a render a shard must split: an odd spp (4 and 7
/// shards get uneven ranges), a seed, a depth limit, a diffusor, automatic diffusors, a
/// sensor grid with its own budget.
const OPTIONS: &[&str] = &[
    "--spp",
    "13",
    "--seed",
    "7",
    "--max-depth",
    "5",
    "--resolution",
    "72x48",
    "--diffusor-spp",
    "300",
    "--diffusor",
    "table@0,0.5,0",
    "--diffusors",
    "auto=2",
    "--grid",
    "floor@-1,0.01,-1:1,0.01,1/0.5",
    "--sensor-spp",
    "70",
    "--threads",
    "2",
];

fn render(out: &Path, extra: &[&str]) -> Output {
    let scene = default_scene();
    let mut args = vec!["render", scene.as_str()];
    args.extend(OPTIONS);
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    tm(&args)
}

/// Every file of `dir` with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

/// The report's measurements (everything but timings, thread counts and rays per second).
fn readings(report: &[u8]) -> String {
    let v: serde_json::Value = serde_json::from_slice(report).unwrap();
    [
        "image",
        "diffusors",
        "grids",
        "median_illuminance_lux",
        "warnings",
    ]
    .iter()
    .map(|k| format!("{k}: {}", v[*k]))
    .collect::<Vec<_>>()
    .join("\n")
}

fn shards(dir: &Path, n: usize, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let spec = format!("{i}/{n}");
            let mut a = extra.to_vec();
            a.extend(["--shard", spec.as_str()]);
            ok(render(dir, &a));
            dir.join(format!("default.shard-{i}-of-{n}.exr"))
        })
        .collect()
}

fn merge(parts: &[PathBuf], out: &Path) -> Output {
    let mut args = vec!["merge".to_string()];
    args.extend(parts.iter().map(|p| p.display().to_string()));
    args.extend(["--out".into(), out.display().to_string()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    tm(&args)
}

/// The merged outputs are the single render's: the same file names, the EXR, PNGs and CSV
/// byte for byte, the report's readings byte for byte.
fn assert_same_outputs(whole: &Path, merged: &Path) {
    let (a, b) = (files(whole), files(merged));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "file names"
    );
    for (name, bytes) in &a {
        if name.ends_with(".json") {
            assert_eq!(readings(bytes), readings(&b[name]), "{name}");
        } else {
            assert!(bytes == &b[name], "{name} differs");
        }
    }
}

#[test]
fn one_render_equals_4_and_7_shards_merged() {
    let d = scratch_dir("shards-equal");
    ok(render(&d.join("whole"), &["--tonemap", "ward94,incident"]));
    for n in [4, 7] {
        let parts = shards(
            &d.join(format!("parts{n}")),
            n,
            &["--tonemap", "ward94,incident"],
        );
        // A shard writes its sums and its manifest and nothing else.
        assert_eq!(files(&d.join(format!("parts{n}"))).len(), 2 * n);
        let out = d.join(format!("merged{n}"));
        ok(merge(&parts, &out));
        assert_same_outputs(&d.join("whole"), &out);
    }
    let exr = std::fs::read(d.join("whole/default.exr")).unwrap();
    assert!(exr.len() > 1000);
}

/// Explicit sample ranges of different lengths, the illuminance integrator, and parts given
/// as manifests in any order.
#[test]
fn sample_ranges_and_the_illuminance_integrator() {
    let d = scratch_dir("shards-ranges");
    let ill = ["--integrator", "illuminance"];
    ok(render(&d.join("whole"), &ill));
    let parts = d.join("parts");
    for r in ["5..13", "0..2", "2..5"] {
        let mut a = ill.to_vec();
        a.extend(["--samples", r]);
        ok(render(&parts, &a));
    }
    let names = [
        "samples-5-13-of-13",
        "samples-0-2-of-13",
        "samples-2-5-of-13",
    ];
    let list: Vec<PathBuf> = names
        .iter()
        .map(|n| parts.join(format!("default.{n}.json")))
        .collect();
    ok(merge(&list, &d.join("merged")));
    assert_same_outputs(&d.join("whole"), &d.join("merged"));
}

/// Merging is idempotent: again into the same folder, or with a part given twice, the same
/// bytes.
#[test]
fn merge_is_idempotent() {
    let d = scratch_dir("shards-idempotent");
    let parts = shards(&d.join("parts"), 2, &[]);
    ok(merge(&parts, &d.join("m")));
    let first = std::fs::read(d.join("m/default.exr")).unwrap();
    ok(merge(&parts, &d.join("m")));
    let twice = [parts[0].clone(), parts[1].clone(), parts[0].clone()];
    ok(merge(&twice, &d.join("m2")));
    assert!(first == std::fs::read(d.join("m/default.exr")).unwrap());
    assert!(first == std::fs::read(d.join("m2/default.exr")).unwrap());
}

/// Parts and `--out` named relative to the folder `merge` runs in, which is not the folder
/// the shards were rendered in (the one `merge` changes into to read the scene again).
#[test]
fn merge_reads_parts_named_relative_to_where_it_runs() {
    let d = scratch_dir("shards-relative");
    ok(render(&d.join("whole"), &[]));
    let rendered_in = d.join("render");
    std::fs::create_dir_all(&rendered_in).unwrap();
    let scene = default_scene();
    for i in 0..2 {
        let spec = format!("{i}/2");
        let mut args = vec!["render", scene.as_str()];
        args.extend(OPTIONS);
        args.extend(["--shard", spec.as_str(), "--out", "parts"]);
        ok(command(&args).current_dir(&rendered_in).output().unwrap());
    }
    let parts = [
        "render/parts/default.shard-0-of-2.exr",
        "render/parts/default.shard-1-of-2.json",
    ];
    let mut args = vec!["merge"];
    args.extend(parts);
    args.extend(["--out", "m"]);
    ok(command(&args).current_dir(&d).output().unwrap());
    assert_same_outputs(&d.join("whole"), &d.join("m"));
}

/// A refused merge: exit 1, the message, and nothing written.
fn assert_refused(parts: &[PathBuf], out: &Path, message: &str) {
    let o = merge(parts, out);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(message), "expected '{message}' in: {e}");
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert!(!out.exists() || files(out).is_empty(), "nothing written");
}

#[test]
fn merge_refuses_parts_of_different_scenes() {
    let d = scratch_dir("shards-scenes");
    let a = shards(&d.join("a"), 2, &[]);
    // The same scene under another name in another folder is another scene file.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for f in ["default.gltf"] {
        std::fs::copy(src.join(f), other.join(f)).unwrap();
    }
    let mut text = std::fs::read_to_string(other.join("default.gltf")).unwrap();
    text.push('\n');
    std::fs::write(other.join("default.gltf"), text).unwrap();
    let scene = other.join("default.gltf").display().to_string();
    let mut args = vec!["render", scene.as_str()];
    args.extend(OPTIONS);
    let out = d.join("b").display().to_string();
    args.extend(["--shard", "1/2", "--out", out.as_str()]);
    ok(tm(&args));
    let parts = [a[0].clone(), d.join("b/default.shard-1-of-2.exr")];
    assert_refused(&parts, &d.join("m"), "the parts are from different scenes");
}

#[test]
fn merge_refuses_parts_with_different_settings() {
    let d = scratch_dir("shards-settings");
    let a = shards(&d.join("a"), 2, &[]);
    let b = shards(&d.join("b"), 2, &["--sensor-budget", "100000"]);
    let parts = [a[0].clone(), b[1].clone()];
    assert_refused(
        &parts,
        &d.join("m"),
        "the parts were rendered with different settings",
    );
}

#[test]
fn merge_refuses_parts_of_different_versions() {
    let d = scratch_dir("shards-versions");
    let a = shards(&d.join("a"), 2, &[]);
    let manifest = a[1].with_extension("json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let version = format!("\"tonemeter_version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version), "{text}");
    std::fs::write(
        &manifest,
        text.replace(&version, "\"tonemeter_version\": \"0.0.1\""),
    )
    .unwrap();
    assert_refused(
        &a,
        &d.join("m"),
        "the parts were made by different tonemeter versions",
    );
}

#[test]
fn merge_refuses_overlapping_ranges_and_lists_them() {
    let d = scratch_dir("shards-overlap");
    let mut parts = shards(&d.join("a"), 2, &[]);
    ok(render(&d.join("a"), &["--samples", "3..9"]));
    parts.push(d.join("a/default.samples-3-9-of-13.exr"));
    assert_refused(
        &parts,
        &d.join("m"),
        "the parts' sample ranges overlap (each sample must come from one part): ",
    );
    let e = stderr(&merge(&parts, &d.join("m")));
    assert!(e.contains("[3/13, 9/13) overlaps"), "{e}");
}

#[test]
fn merge_refuses_missing_ranges_and_lists_them() {
    let d = scratch_dir("shards-missing");
    let parts = shards(&d.join("a"), 5, &[]);
    let some = [parts[0].clone(), parts[2].clone(), parts[3].clone()];
    assert_refused(
        &some,
        &d.join("m"),
        "the parts do not cover every sample: missing the shares [1/5, 2/5), [4/5, 1) of every element's samples",
    );
}

#[test]
fn merge_refuses_a_truncated_sums_file() {
    let d = scratch_dir("shards-truncated");
    let parts = shards(&d.join("a"), 2, &[]);
    let bytes = std::fs::read(&parts[1]).unwrap();
    std::fs::write(&parts[1], &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(
        &parts,
        &d.join("m"),
        &format!(
            "default.shard-1-of-2.exr: truncated: {} of {} bytes",
            bytes.len() / 2,
            bytes.len()
        ),
    );
}

#[test]
fn merge_refuses_a_truncated_manifest() {
    let d = scratch_dir("shards-truncated-manifest");
    let parts = shards(&d.join("a"), 2, &[]);
    let manifest = parts[0].with_extension("json");
    let bytes = std::fs::read(&manifest).unwrap();
    std::fs::write(&manifest, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(
        &parts,
        &d.join("m"),
        "truncated or malformed shard manifest",
    );
}

/// `--shard auto` from a Slurm array (its id less its first id) and from a Kubernetes
/// indexed Job; the options a shard cannot honour are usage errors.
#[test]
fn shard_index_from_the_environment_and_usage_errors() {
    let d = scratch_dir("shards-auto");
    let scene = default_scene();
    let out = d.display().to_string();
    let base = [
        "render",
        scene.as_str(),
        "--spp",
        "2",
        "--resolution",
        "16x16",
        "--out",
        out.as_str(),
    ];
    let with = |extra: &[&str], env: &[(&str, &str)]| {
        let mut a = base.to_vec();
        a.extend(extra);
        tm_env(&a, env)
    };
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_MIN", "5"),
        ("SLURM_ARRAY_TASK_COUNT", "5"),
    ];
    ok(with(&["--shard", "auto"], &slurm));
    assert!(d.join("default.shard-2-of-5.exr").is_file());
    ok(with(
        &["--shard", "auto/3"],
        &[("JOB_COMPLETION_INDEX", "1")],
    ));
    assert!(d.join("default.shard-1-of-3.json").is_file());
    for (extra, env, message) in [
        (
            &["--shard", "auto"][..],
            &[][..],
            "neither SLURM_ARRAY_TASK_ID",
        ),
        (
            &["--shard", "auto"],
            &[("JOB_COMPLETION_INDEX", "1")],
            "use --shard auto/N",
        ),
        (
            &["--shard", "auto/4"],
            &slurm,
            "the Slurm array has 5 tasks",
        ),
        (&["--shard", "3/3"], &[], "is not below the count 3"),
        (
            &["--shard", "0/2", "--diffusor-rel-error", "0.01"],
            &[],
            "--diffusor-rel-error cannot be sharded",
        ),
        (
            &["--shard", "0/2", "--samples", "0..1"],
            &[],
            "cannot be used with",
        ),
        (
            &["--samples", "0..3"],
            &[],
            "the render has 2 samples per pixel",
        ),
    ] {
        let o = with(extra, env);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{extra:?}: {}", stderr(&o));
    }
}

/// `regress --shard I/N` for N = 1…4: the jobs of each N run every case of the suite once,
/// and each job runs the cases it announces.
#[test]
fn regress_shards_cover_the_suite_exactly_once() {
    let d = scratch_dir("shards-regress");
    let names: Vec<String> = (0..6).map(|i| format!("case{i}")).collect();
    let mut toml = String::new();
    for (i, n) in names.iter().enumerate() {
        toml += &format!(
            "[[case]]\nname = \"{n}\"\nscene = \"builtin:room\"\nspp = {}\nresolution = [8, 6]\nseed = 1\nreference_spp = 16\ndiffusor_spp = 64\n\n",
            [2, 4, 2, 8, 1, 4][i]
        );
    }
    let config = d.join("regress.toml");
    std::fs::write(&config, toml).unwrap();
    let (config, out) = (
        config.display().to_string(),
        d.join("out").display().to_string(),
    );
    let base = [
        "regress",
        "--config",
        config.as_str(),
        "--out",
        out.as_str(),
    ];
    let mut update = base.to_vec();
    update.push("--update");
    ok(tm(&update));
    for n in 1..=4 {
        let mut seen: Vec<String> = Vec::new();
        for i in 0..n {
            let spec = format!("{i}/{n}");
            let mut a = base.to_vec();
            a.extend(["--shard", spec.as_str()]);
            let o = tm(&a);
            assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
            let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
            let first = stdout.lines().next().unwrap_or_default().to_string();
            let prefix = format!("shard {i}/{n}: ");
            let listed = first
                .strip_prefix(&prefix)
                .and_then(|r| r.split_once("cases: ").map(|(_, l)| l.to_string()))
                .unwrap_or_else(|| panic!("{stdout}"));
            let share: Vec<String> = listed
                .split(", ")
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
            // The cases run are the table's rows: exactly the announced ones.
            for name in &names {
                let row = stdout
                    .lines()
                    .skip(1)
                    .any(|l| l.split_whitespace().next() == Some(name.as_str()));
                assert_eq!(
                    row,
                    share.contains(name),
                    "{name} in shard {i}/{n}: {stdout}"
                );
            }
            seen.extend(share);
        }
        seen.sort();
        assert_eq!(seen, names, "N = {n}");
    }
}
