//! Scene load (glTF binary, textures decoded) and BVH build time for the largest real
//! scene, best of `REPEATS`.

mod common;
use common::*;
use std::time::Instant;
use tonemeter::accel::Accel;

fn main() {
    println!("load: {}", machine());
    let rel = SCENES[1].1;
    let (mut load_s, mut build1, mut build2) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut tris = 0;
    for _ in 0..REPEATS {
        let t = Instant::now();
        let desc = load(rel);
        load_s = load_s.min(t.elapsed().as_secs_f64());
        tris = desc.triangle_count();
        for (threads, best) in [(1, &mut build1), (2, &mut build2)] {
            let t = Instant::now();
            let accel = Accel::build(&desc, threads).expect("BVH build");
            *best = best.min(t.elapsed().as_secs_f64());
            drop(accel);
        }
    }
    println!("staircase ({tris} triangles): load {load_s:.3} s");
    println!("staircase: BVH build {build1:.3} s on 1 thread, {build2:.3} s on 2 threads");
}
