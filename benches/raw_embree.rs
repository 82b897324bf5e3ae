//! The ceiling: the rays a real render traces (camera, bounce and shadow rays, recorded from
//! the path tracer on the same scene and settings as the `render` bench) replayed through
//! bare `rtcIntersect1`/`rtcOccluded1`, on 1 and 2 threads. Prints rays/s.

mod common;
use common::*;

fn main() {
    println!("raw_embree: {}", machine());
    for (label, rel) in SCENES {
        let desc = load(rel);
        let (_, accel, rays) =
            tonemeter::render::record_rays(&desc, &settings(1)).expect("recording render");
        let (c, b, s) = mix(&rays);
        println!(
            "{label}: {} rays recorded (camera {c}, bounce {b}, shadow {s})",
            rays.len()
        );
        for threads in [1, 2] {
            let p = pool(threads);
            let best = (0..REPEATS)
                .map(|_| replay(&accel, &rays, &p))
                .fold(f64::INFINITY, f64::min);
            println!(
                "{label}: raw Embree, {threads} thread(s): {:.3} s, {:.2} Mrays/s",
                best,
                mrays(rays.len(), best)
            );
        }
    }
}
