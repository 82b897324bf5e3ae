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
        // Wall time only: process CPU time (10 ms ticks, summed over every thread, including
        // pools and Embree's TBB workers winding down from the previous measurement) read
        // up to 2× the wall time of a 1-thread pass and is not reported.
        for (i, threads) in [1usize, 2].into_iter().enumerate() {
            let p = pool(threads);
            for _ in 0..REPEATS {
                raw_best[i] = raw_best[i].min(replay(&accel, &rays, &p));
                let s = settings(threads);
                let out = render(&desc, &[], &s, &NoProgress).expect("render");
                render_best[i] = render_best[i].min(out.stats.render_s);
            }
            println!(
                "{label}: {threads} thread(s): raw Embree {:.2} Mrays/s, path tracer {:.2} Mrays/s ({:.3} s render pass)",
                mrays(n, raw_best[i]),
                mrays(n, render_best[i]),
                render_best[i]
            );
        }
        summary.push((label, raw_best, render_best));
    }
    for (label, raw, ren) in summary {
        println!(
            "{label}: path tracer / raw Embree ceiling: 2 threads {:.3} (target >= 0.8), 1 thread {:.3}; 2-vs-1-thread speed-up: path tracer {:.2}x (target >= 1.8), raw Embree {:.2}x",
            raw[1] / ren[1],
            raw[0] / ren[0],
            ren[0] / ren[1],
            raw[0] / raw[1]
        );
    }
}
