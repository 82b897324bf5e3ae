//! `scripts/slurm/render.sh` on a real Slurm cluster: a single node on this machine
//! (`scripts/slurm/local-cluster.sh`: munged, slurmctld and slurmd on 127.0.0.1; installs
//! slurm-wlm and munge when missing, skips with the reason only when they cannot be
//! installed). Four shards of the default scene, one of them made to fail; the merge must
//! not run, the failed shard resubmitted alone must bring the merge through, and the merged
//! EXR, report and previews must equal a single render's byte for byte.

use crate::common::scratch_dir;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_tonemeter");
const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf");
const SHARDS: u32 = 4;
/// Small enough for a few seconds of rendering on two shared cores.
const RENDER: [&str; 6] = [
    "--spp",
    "4",
    "--resolution",
    "64x48",
    "--diffusor-spp",
    "512",
];
/// The longest the cluster may take for one round of jobs.
const WAIT: Duration = Duration::from_secs(180);

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts/slurm")
        .join(name)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The cluster's daemons, stopped (with every process they forked) when this is dropped:
/// after the test passes, fails or panics.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    /// A Slurm client command (sbatch, squeue, scontrol, ...) against this cluster.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.conf());
        c
    }

    fn log_tail(&self) -> String {
        ["slurmctld.log", "slurmd.log"]
            .iter()
            .map(|f| {
                let t = std::fs::read_to_string(self.dir.join("log").join(f)).unwrap_or_default();
                let lines: Vec<&str> = t.lines().collect();
                format!(
                    "--- {f}\n{}",
                    lines[lines.len().saturating_sub(15)..].join("\n")
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// `scontrol show job ID` as one line per job (array tasks each have theirs).
    fn jobs(&self, id: &str) -> Vec<String> {
        let o = self
            .cmd("scontrol")
            .args(["-o", "show", "job", id])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "scontrol show job {id}: {}",
            text(&o.stderr)
        );
        text(&o.stdout).lines().map(str::to_string).collect()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let o = Command::new("bash")
            .arg(script("local-cluster.sh"))
            .arg("stop")
            .arg(&self.dir)
            .output();
        if let Ok(o) = o {
            eprint!("{}", text(&o.stderr));
        }
    }
}

/// `KEY=value` of one `scontrol -o` line.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
        .unwrap_or_else(|| panic!("no {key} in {line}"))
}

/// Poll until `done` says the jobs reached the state wanted, at most [`WAIT`].
fn wait_for(cluster: &Cluster, what: &str, id: &str, done: impl Fn(&[String]) -> bool) {
    let t0 = Instant::now();
    loop {
        let jobs = cluster.jobs(id);
        if done(&jobs) {
            eprintln!("slurm: {what} after {:.1} s", t0.elapsed().as_secs_f64());
            return;
        }
        assert!(
            t0.elapsed() < WAIT,
            "{what}: not within {} s; jobs:\n{}\n{}",
            WAIT.as_secs(),
            jobs.join("\n"),
            cluster.log_tail()
        );
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// The job ids `render.sh` printed: (shard array, merge).
fn job_ids(stdout: &str) -> (String, String) {
    let id = |prefix: &str| {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|r| r.trim().strip_prefix("job "))
            .and_then(|r| r.split(',').next())
            .unwrap_or_else(|| panic!("render.sh printed no '{prefix} job N':\n{stdout}"))
            .to_string()
    };
    (id("shards:"), id("merge:"))
}

fn submit(cluster: &Cluster, out: &Path, extra: &[&str]) -> (String, String) {
    let o: Output = cluster
        .cmd("bash")
        .arg(script("render.sh"))
        .arg(SCENE)
        .args(["--shards", &SHARDS.to_string(), "--cpus-per-task", "1"])
        .arg("--tonemeter")
        .arg(BIN)
        .arg("--out")
        .arg(out)
        .args(RENDER)
        .args(extra)
        .output()
        .unwrap();
    let so = text(&o.stdout);
    assert!(
        o.status.success(),
        "render.sh {extra:?}: {so}{}",
        text(&o.stderr)
    );
    eprint!("{so}");
    job_ids(&so)
}

fn state(line: &str) -> &str {
    field(line, "JobState")
}

fn log(out: &Path, name: &str) -> String {
    let logs = out.join("logs");
    let mut all = String::new();
    for e in std::fs::read_dir(&logs).unwrap().flatten() {
        if e.file_name().to_string_lossy().contains(name) {
            all += &format!(
                "--- {}\n{}",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    all
}

/// The files a render wrote into `dir` (not the shards', logs' or job scripts' folders).
fn outputs(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn four_shards_a_failed_one_resubmitted_merge_equals_single_render() {
    let install = Command::new("bash")
        .arg(script("local-cluster.sh"))
        .arg("install")
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    if install.status.code() == Some(77) {
        eprintln!("slurm test skipped: {}", text(&install.stdout));
        return;
    }
    assert!(
        install.status.success(),
        "local-cluster.sh install: {}",
        text(&install.stdout)
    );

    let d = scratch_dir("slurm");
    let cluster = Cluster {
        dir: d.join("cluster"),
    };
    let started = Command::new("bash")
        .arg(script("local-cluster.sh"))
        .arg("start")
        .arg(&cluster.dir)
        .output()
        .unwrap();
    assert!(
        started.status.success(),
        "local-cluster.sh start: {}{}",
        text(&started.stdout),
        text(&started.stderr)
    );

    // Shard 2 cannot write its EXR (a folder of that name is in the way): it fails.
    let out = d.join("out");
    let blocker = out.join(format!("shards/default.shard-2-of-{SHARDS}.exr"));
    std::fs::create_dir_all(&blocker).unwrap();
    let (shard_job, merge_job) = submit(&cluster, &out, &[]);
    wait_for(
        &cluster,
        "three shards done, one failed",
        &shard_job,
        |jobs| {
            jobs.len() == SHARDS as usize
                && jobs
                    .iter()
                    .all(|j| matches!(state(j), "COMPLETED" | "FAILED"))
        },
    );
    for j in cluster.jobs(&shard_job) {
        let task = field(&j, "ArrayTaskId");
        let want = if task == "2" { "FAILED" } else { "COMPLETED" };
        assert_eq!(state(&j), want, "shard {task}:\n{}", log(&out, "shard-"));
    }
    assert!(
        log(&out, "shard-2.").contains("in the way"),
        "shard 2's log does not say why it failed:\n{}",
        log(&out, "shard-2.")
    );
    // The merge never runs after a failed shard.
    wait_for(&cluster, "merge held back", &merge_job, |jobs| {
        field(&jobs[0], "Reason") == "DependencyNeverSatisfied"
    });
    assert_eq!(state(&cluster.jobs(&merge_job)[0]), "PENDING");
    assert!(!out.join("default.exr").exists());

    // What render.sh prints to do next: cancel the stuck merge, resubmit shard 2 alone.
    let c = cluster.cmd("scancel").arg(&merge_job).output().unwrap();
    assert!(c.status.success(), "scancel: {}", text(&c.stderr));
    std::fs::remove_dir(&blocker).unwrap();
    let (again_job, merge_job) = submit(&cluster, &out, &["--only-shard", "2"]);
    wait_for(
        &cluster,
        "shard 2 resubmitted and the merge",
        &merge_job,
        |jobs| matches!(state(&jobs[0]), "COMPLETED" | "FAILED" | "CANCELLED"),
    );
    let again = cluster.jobs(&again_job);
    assert_eq!(again.len(), 1);
    assert_eq!(field(&again[0], "ArrayTaskId"), "2");
    assert_eq!(state(&again[0]), "COMPLETED", "{}", log(&out, "shard-2."));
    assert_eq!(
        state(&cluster.jobs(&merge_job)[0]),
        "COMPLETED",
        "{}",
        log(&out, "merge")
    );
    drop(cluster);

    // The same render in one piece, with another thread count.
    let single = d.join("single");
    let o = Command::new(BIN)
        .arg("render")
        .arg(SCENE)
        .args(RENDER)
        .args(["--threads", "2", "--out"])
        .arg(&single)
        .output()
        .unwrap();
    assert!(o.status.success(), "single render: {}", text(&o.stderr));

    let written = outputs(&single);
    assert!(written.contains(&"default.exr".to_string()), "{written:?}");
    assert!(written.contains(&"default.json".to_string()), "{written:?}");
    assert_eq!(
        outputs(&out),
        written,
        "the merge wrote other files than a render"
    );
    for name in &written {
        let (a, b) = (
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(single.join(name)).unwrap(),
        );
        if name.ends_with(".json") {
            // The report: every key but the timings, rates and thread count, which describe
            // the run, not the result.
            let (mut a, mut b): (serde_json::Value, serde_json::Value) = (
                serde_json::from_slice(&a).unwrap(),
                serde_json::from_slice(&b).unwrap(),
            );
            assert!(!b["diffusors"].as_array().unwrap().is_empty());
            for r in [&mut a, &mut b] {
                let o = r.as_object_mut().unwrap();
                o.remove("timing_s");
                o.remove("threads");
                o["rays"].as_object_mut().unwrap().remove("per_s");
                let rates = o["throughput"].as_object_mut().unwrap();
                rates.retain(|k, _| k.ends_with("_samples"));
            }
            assert_eq!(a, b, "{name}: merged and single report differ");
        } else {
            assert!(a == b, "{name}: merged and single render differ");
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}
