//! Shared by the render-side benches: the scenes, the settings, ray replay through bare
//! Embree, and best-of-N timing (the machine is shared and noisy, so each figure is the
//! fastest of a few repetitions, and the two sides of every ratio are measured alternately).
#![allow(dead_code)]

use rayon::prelude::*;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tonemeter::accel::embree::{RTCRay, RTCRayHit, INVALID_GEOMETRY_ID};
use tonemeter::accel::{Accel, RayKind, RecordedRay};
use tonemeter::render::RenderSettings;
use tonemeter::scene::{self, SceneDesc};

/// Repetitions per measurement (the fastest counts).
pub const REPEATS: usize = 5;

/// (label, path relative to the crate root).
pub const SCENES: [(&str, &str); 2] = [
    ("default", "scenes/default.gltf"),
    ("staircase", "../shared/scenes/staircase/staircase.glb"),
];

pub fn path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

pub fn load(rel: &str) -> SceneDesc {
    let p = path(rel);
    scene::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The render settings of the ray-throughput benches: the defaults (depth, RR, the scene's
/// own diffusors at the default budget) at a smaller image, so a 1-thread render pass takes
/// about a second (at 160×120 the 2-thread pass took 0.14 s, short enough for other
/// tenants' bursts on this shared VM to move single figures by 30 %).
pub fn settings(threads: usize) -> RenderSettings {
    RenderSettings {
        width: 320,
        height: 240,
        spp: 8,
        threads,
        ..RenderSettings::default()
    }
}

/// Trace `rays` with bare `rtcIntersect1`/`rtcOccluded1` on `threads` threads; seconds.
pub fn replay(accel: &Accel, rays: &[RecordedRay], pool: &rayon::ThreadPool) -> f64 {
    let scene = accel.embree_scene();
    let t0 = Instant::now();
    let hits: u64 = pool.install(|| {
        rays.par_chunks(4096)
            .map(|chunk| {
                let mut hits = 0u64;
                for r in chunk {
                    if r.kind == RayKind::Shadow {
                        let mut ray = RTCRay::new(r.org, r.dir, r.tnear, r.tfar);
                        hits += scene.occluded(&mut ray) as u64;
                    } else {
                        let mut rh = RTCRayHit::new(r.org, r.dir, r.tnear, r.tfar);
                        scene.intersect(&mut rh);
                        hits += (rh.hit.geom_id != INVALID_GEOMETRY_ID) as u64;
                    }
                }
                hits
            })
            .sum() // integer sum: order-independent
    });
    black_box(hits);
    t0.elapsed().as_secs_f64()
}

pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Rays of each kind: (camera, bounce, shadow).
pub fn mix(rays: &[RecordedRay]) -> (usize, usize, usize) {
    let n = |k| rays.iter().filter(|r| r.kind == k).count();
    (n(RayKind::Camera), n(RayKind::Bounce), n(RayKind::Shadow))
}

pub fn mrays(n: usize, s: f64) -> f64 {
    n as f64 / s / 1e6
}

pub fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load.split_whitespace().next().unwrap_or("?").to_string();
    format!("{cores} cores available, 1-min load average {load} (shared machine: timings are noisy; each figure is the fastest of repeated runs)")
}

/// CPU time of the whole process so far (all threads, live and exited), s: utime + stime
/// from /proc/self/stat in USER_HZ = 100 ticks/s (10 ms resolution). Unlike wall time it
/// does not grow when other users' processes take the cores.
pub fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Run `f`, returning its result with (wall s, process CPU s).
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (c0, t0) = (cpu_s(), Instant::now());
    let out = f();
    (out, t0.elapsed().as_secs_f64(), cpu_s() - c0)
}
