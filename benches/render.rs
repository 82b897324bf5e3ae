//! Path tracer throughput against the raw Embree ceiling on the same rays: each scene is
//! rendered once on 1 thread with every ray recorded; then, alternately and best of
//! `REPEATS`, the recorded rays are replayed through bare Embree and the scene is rendered
//! again (same settings, deterministic, so the same rays) on 1 and 2 threads. Rays/s of
//! both use the recorded ray count; the ratio render/raw is printed last, with the
//! 2-vs-1-thread speed-up.

mod common;
use common::*;
use tonemeter::render::{render, NoProgress};

fn main() {
    println!("render: {}", machine());
    let mut summary = Vec::new();
    for (label, rel) in SCENES {
        let desc = load(rel);
        let (_, accel, rays) =
            tonemeter::render::record_rays(&desc, &settings(1)).expect("recording render");
        let n = rays.len();
        // CPU seconds of a 1-thread BVH build, taken out of the render's CPU time below.
        let build_cpu = (0..REPEATS)
            .map(|_| timed(|| tonemeter::accel::Accel::build(&desc, 1).expect("BVH")).2)
            .fold(f64::INFINITY, f64::min);
        let s1 = settings(1);
        println!(
            "{label}: {}x{} px, {} spp, max depth {}, {} diffusors x {} samples; {n} rays",
            s1.width,
            s1.height,
            s1.spp,
            s1.max_depth,
            desc.diffusors.len(),
            s1.diffusor_spp
        );
        let mut render_best = [f64::INFINITY; 2];
        let mut raw_best = [f64::INFINITY; 2];
        // 1-thread CPU seconds: the noise-robust companion of the wall-time figures.
        let (mut raw_cpu, mut render_cpu) = (f64::INFINITY, f64::INFINITY);
        for (i, threads) in [1usize, 2].into_iter().enumerate() {
            let p = pool(threads);
            for _ in 0..REPEATS {
                let (wall, _, cpu) = timed(|| replay(&accel, &rays, &p));
                raw_best[i] = raw_best[i].min(wall);
                let s = settings(threads);
                let (out, _, cpu_r) =
                    timed(|| render(&desc, &[], &s, &NoProgress).expect("render"));
                render_best[i] = render_best[i].min(out.stats.render_s);
                if threads == 1 {
                    raw_cpu = raw_cpu.min(cpu);
                    // The render's CPU time includes the BVH build; take it out.
                    render_cpu = render_cpu.min(cpu_r - build_cpu);
                }
            }
            println!(
                "{label}: {threads} thread(s): raw Embree {:.2} Mrays/s, path tracer {:.2} Mrays/s ({:.3} s render pass)",
                mrays(n, raw_best[i]),
                mrays(n, render_best[i]),
                render_best[i]
            );
        }
        println!(
            "{label}: 1 thread, per CPU second: raw Embree {:.2} Mrays/s, path tracer {:.2} Mrays/s",
            mrays(n, raw_cpu),
            mrays(n, render_cpu)
        );
        summary.push((label, raw_best, render_best, raw_cpu / render_cpu));
    }
    for (label, raw, ren, cpu_ratio) in summary {
        println!(
            "{label}: path tracer / raw Embree ceiling: 2 threads {:.3} (target >= 0.8), 1 thread {:.3} (by CPU time {:.3}); 2-vs-1-thread speed-up: path tracer {:.2}x (target >= 1.8), raw Embree {:.2}x",
            raw[1] / ren[1],
            raw[0] / ren[0],
            cpu_ratio,
            ren[0] / ren[1],
            raw[0] / raw[1]
        );
    }
}
