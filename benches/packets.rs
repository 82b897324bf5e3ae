//! Issue 26's packet lever: the camera rays a real render traces (recorded from the path
//! tracer on the `render` bench's scenes and settings, in the order the batched executor
//! issues them: 64 consecutive samples of a tile a batch) traced one at a time with
//! `rtcIntersect1` and as packets of 4, 8 and 16 consecutive rays with
//! `rtcIntersect4/8/16`, incoherent and with `RTC_RAY_QUERY_FLAG_COHERENT`. 1 thread, the
//! modes alternate within each of `REPEATS` rounds and the fastest round counts. Each
//! packet mode's hits are compared bit for bit with `rtcIntersect1`'s (distance,
//! barycentrics, normal, triangle, mesh): the batched executor must stay bit-identical to
//! the one-path reference. Then the shadow rays, in the render's order, through
//! `rtcOccluded1` and `rtcOccluded4/8/16`.
//!
//! Run: `cargo bench --bench packets` (`PACKETS_MODE=1|4|8|16[c]` traces only that mode,
//! `PACKETS_ROUNDS` times, for profilers; `PACKETS_SHOW=1` prints every hit that differs).

mod common;
use common::*;
use std::hint::black_box;
use std::time::Instant;
use tonemeter::accel::embree::{
    RTCRay, RTCRayHit, RTCRayHitN, Scene, ValidN, DEVICE_PROPERTIES_PACKETS, INVALID_GEOMETRY_ID,
};
use tonemeter::accel::{RayKind, RecordedRay};

/// A hit as bits: t, u, v, ng (x, y, z), triangle, mesh.
type HitBits = [u32; 8];

fn bits1(rh: &RTCRayHit) -> HitBits {
    if rh.hit.geom_id == INVALID_GEOMETRY_ID {
        return [0, 0, 0, 0, 0, 0, 0, INVALID_GEOMETRY_ID];
    }
    [
        rh.ray.tfar.to_bits(),
        rh.hit.u.to_bits(),
        rh.hit.v.to_bits(),
        rh.hit.ng_x.to_bits(),
        rh.hit.ng_y.to_bits(),
        rh.hit.ng_z.to_bits(),
        rh.hit.prim_id,
        rh.hit.geom_id,
    ]
}

fn bits_n<const N: usize>(p: &RTCRayHitN<N>, i: usize) -> HitBits {
    if p.geom_id[i] == INVALID_GEOMETRY_ID {
        return [0, 0, 0, 0, 0, 0, 0, INVALID_GEOMETRY_ID];
    }
    [
        p.tfar[i].to_bits(),
        p.u[i].to_bits(),
        p.v[i].to_bits(),
        p.ng_x[i].to_bits(),
        p.ng_y[i].to_bits(),
        p.ng_z[i].to_bits(),
        p.prim_id[i],
        p.geom_id[i],
    ]
}

fn trace1(scene: &Scene, rays: &[RecordedRay], out: &mut Vec<HitBits>) {
    out.clear();
    for r in rays {
        let mut rh = RTCRayHit::new(r.org, r.dir, r.tnear, r.tfar);
        scene.intersect(&mut rh);
        out.push(bits1(&rh));
    }
}

/// `rays` (at most `N`) into the packet's first lanes; the lanes that hold a ray.
fn fill<const N: usize>(packet: &mut RTCRayHitN<N>, rays: &[RecordedRay]) -> ValidN<N> {
    let mut valid = ValidN([0; N]);
    for (i, r) in rays.iter().enumerate() {
        packet.set_ray(i, r.org, r.dir, r.tnear, r.tfar);
        valid.0[i] = -1;
    }
    valid
}

/// Packets of `N` consecutive rays (the last one partly filled, its other lanes invalid).
fn trace_n<const N: usize>(
    scene: &Scene,
    rays: &[RecordedRay],
    coherent: bool,
    out: &mut Vec<HitBits>,
) {
    out.clear();
    let mut packet = RTCRayHitN::<N>::default();
    for chunk in rays.chunks(N) {
        let valid = fill(&mut packet, chunk);
        scene.intersect_packet(&valid, &mut packet, coherent);
        out.extend((0..chunk.len()).map(|i| bits_n(&packet, i)));
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    One,
    Packet(usize, bool),
}

impl Mode {
    fn label(self) -> String {
        match self {
            Mode::One => "rtcIntersect1".into(),
            Mode::Packet(n, c) => format!(
                "rtcIntersect{n}{}",
                if c { " coherent" } else { " incoherent" }
            ),
        }
    }
    fn parse(s: &str) -> Mode {
        let coherent = s.ends_with('c');
        match s.trim_end_matches('c').parse::<usize>() {
            Ok(1) => Mode::One,
            Ok(n @ (4 | 8 | 16)) => Mode::Packet(n, coherent),
            _ => panic!("PACKETS_MODE={s}: expected 1, 4, 8 or 16, optionally followed by c"),
        }
    }
}

fn run(scene: &Scene, rays: &[RecordedRay], mode: Mode, out: &mut Vec<HitBits>) -> f64 {
    let t0 = Instant::now();
    match mode {
        Mode::One => trace1(scene, rays, out),
        Mode::Packet(4, c) => trace_n::<4>(scene, rays, c, out),
        Mode::Packet(8, c) => trace_n::<8>(scene, rays, c, out),
        Mode::Packet(16, c) => trace_n::<16>(scene, rays, c, out),
        Mode::Packet(n, _) => unreachable!("packet width {n}"),
    }
    black_box(&out);
    t0.elapsed().as_secs_f64()
}

/// Whether each ray is blocked, one `rtcOccluded1` at a time (`n` = 1) or in packets of
/// `n` consecutive rays.
fn occluded(scene: &Scene, rays: &[RecordedRay], n: usize, coherent: bool, out: &mut Vec<bool>) {
    fn packets<const N: usize>(
        scene: &Scene,
        rays: &[RecordedRay],
        coherent: bool,
        out: &mut Vec<bool>,
    ) {
        let mut packet = RTCRayHitN::<N>::default();
        for chunk in rays.chunks(N) {
            let valid = fill(&mut packet, chunk);
            scene.occluded_packet(&valid, &mut packet, coherent);
            out.extend((0..chunk.len()).map(|i| packet.tfar[i] == f32::NEG_INFINITY));
        }
    }
    out.clear();
    match n {
        1 => out.extend(
            rays.iter()
                .map(|r| scene.occluded(&mut RTCRay::new(r.org, r.dir, r.tnear, r.tfar))),
        ),
        4 => packets::<4>(scene, rays, coherent, out),
        8 => packets::<8>(scene, rays, coherent, out),
        16 => packets::<16>(scene, rays, coherent, out),
        _ => unreachable!("packet width {n}"),
    }
}

/// The shadow rays in the order the render issued them (a batch's paths one after
/// another), one at a time and in packets, alternating, best of `rounds`.
fn shadow_packets(label: &str, scene: &Scene, rays: &[RecordedRay], rounds: usize) {
    let modes = [
        (1, false),
        (4, false),
        (4, true),
        (8, false),
        (8, true),
        (16, true),
    ];
    let mut reference = Vec::new();
    occluded(scene, rays, 1, false, &mut reference);
    let mut best = [f64::INFINITY; 6];
    let mut differ = [0usize; 6];
    let mut out = Vec::new();
    for _ in 0..rounds {
        for (k, &(n, c)) in modes.iter().enumerate() {
            let t0 = Instant::now();
            occluded(scene, rays, n, c, &mut out);
            best[k] = best[k].min(t0.elapsed().as_secs_f64());
            differ[k] = out.iter().zip(&reference).filter(|(a, b)| a != b).count();
        }
    }
    for (k, &(n, c)) in modes.iter().enumerate() {
        let name = if n == 1 {
            "rtcOccluded1".to_string()
        } else {
            format!(
                "rtcOccluded{n} {}",
                if c { "coherent" } else { "incoherent" }
            )
        };
        println!(
            "{label}: shadow rays, {name:<26} {:.2} Mrays/s ({:.1} ns/ray), {:.2}x rtcOccluded1; answers differing: {}",
            mrays(rays.len(), best[k]),
            best[k] * 1e9 / rays.len() as f64,
            best[0] / best[k],
            differ[k]
        );
    }
}

fn main() {
    println!("packets: {}", machine());
    let only = std::env::var("PACKETS_MODE").ok().map(|s| Mode::parse(&s));
    let rounds: usize = std::env::var("PACKETS_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(REPEATS);
    for (label, rel) in SCENES {
        let desc = load(rel);
        let (_, accel, rays) =
            tonemeter::render::record_rays(&desc, &settings(1)).expect("recording render");
        let scene = accel.embree_scene();
        let props: Vec<String> = DEVICE_PROPERTIES_PACKETS
            .iter()
            .map(|(name, p)| format!("{name} {}", scene.device_property(*p)))
            .collect();
        println!(
            "{label}: Embree {}, {}",
            accel.embree_version(),
            props.join(", ")
        );
        let camera: Vec<RecordedRay> = rays
            .iter()
            .filter(|r| r.kind == RayKind::Camera)
            .copied()
            .collect();
        let shadow: Vec<RecordedRay> = rays
            .iter()
            .filter(|r| r.kind == RayKind::Shadow)
            .copied()
            .collect();
        println!(
            "{label}: {} camera rays, {} shadow rays",
            camera.len(),
            shadow.len()
        );
        let mut reference = Vec::new();
        trace1(scene, &camera, &mut reference);
        let modes: Vec<Mode> = match only {
            Some(m) => vec![m],
            None => std::iter::once(Mode::One)
                .chain(
                    [4, 8, 16]
                        .into_iter()
                        .flat_map(|n| [Mode::Packet(n, false), Mode::Packet(n, true)]),
                )
                .collect(),
        };
        let mut best = vec![f64::INFINITY; modes.len()];
        let mut mismatches = vec![0usize; modes.len()];
        let mut out = Vec::new();
        for _ in 0..rounds {
            for (k, &m) in modes.iter().enumerate() {
                best[k] = best[k].min(run(scene, &camera, m, &mut out));
                mismatches[k] = out.iter().zip(&reference).filter(|(a, b)| a != b).count();
                if std::env::var("PACKETS_SHOW").is_ok() {
                    for (i, (a, b)) in out.iter().zip(&reference).enumerate() {
                        if a != b {
                            let f = |h: &HitBits| {
                                format!(
                                    "t {} u {} v {} ng ({} {} {}) tri {} mesh {}",
                                    f32::from_bits(h[0]),
                                    f32::from_bits(h[1]),
                                    f32::from_bits(h[2]),
                                    f32::from_bits(h[3]),
                                    f32::from_bits(h[4]),
                                    f32::from_bits(h[5]),
                                    h[6],
                                    h[7] as i32
                                )
                            };
                            println!(
                                "  ray {i} {}: {} | rtcIntersect1: {}",
                                m.label(),
                                f(a),
                                f(b)
                            );
                        }
                    }
                }
            }
        }
        let base = modes.iter().position(|&m| m == Mode::One).map(|k| best[k]);
        for (k, &m) in modes.iter().enumerate() {
            let ratio = base.map_or(String::new(), |b| {
                format!(", {:.2}x rtcIntersect1", b / best[k])
            });
            println!(
                "{label}: camera rays, {:<26} {:.2} Mrays/s ({:.1} ns/ray){ratio}; hits differing from rtcIntersect1's in any bit: {}",
                m.label(),
                mrays(camera.len(), best[k]),
                best[k] * 1e9 / camera.len() as f64,
                mismatches[k]
            );
        }
        if only.is_none() {
            shadow_packets(label, scene, &shadow, rounds);
        }
    }
}
