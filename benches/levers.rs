//! Two levers of issue #7 measured against their alternatives.
//!
//! 1. Embree build settings (`accel::BuildOptions`): BVH build time and bare-Embree
//!    throughput on the rays the path tracer records, for build quality medium/high and the
//!    robust flag off/on, on both bench scenes (2 threads, best of `REPEATS`).
//! 2. Russian roulette start depth, both scenes with their diffusors, 160×120, 32 spp,
//!    2 threads. Rays/s alone would flatter early roulette (shorter paths are cheaper and
//!    noisier), so the figure is the efficiency 1/(relative variance × time), for the image
//!    (Σ var_i / Σ Y_i² from the render's own per-pixel variance channel, thread time on
//!    tiles) and for the diffusors (mean of (SE/E)², thread time on diffusors). The
//!    estimator is unbiased at every depth, so its variance is its error; variances from
//!    sample variances understate heavy tails, which early roulette makes heavier.
//!
//! 3. What the robust flag buys: rays from inside a closed, finely tessellated sphere that
//!    find no hit (each one a leak through a shared edge), robust off and on.
//!
//! Run: `cargo bench --bench levers`.

mod common;
use common::*;
use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;
use std::time::Instant;
use tonemeter::accel::{Accel, BuildOptions};
use tonemeter::render::{record_rays, render, NoProgress, RenderSettings};
use tonemeter::scene::SceneDesc;
use tonemeter::scene_builder::{Gltf, Pbr};

fn main() {
    println!("levers: {}", machine());
    embree_build_settings();
    leaks_through_edges();
    russian_roulette_depth();
}

/// A closed unit UV sphere, `seg` × `seg/2` quads, vertices shared between neighbours
/// (computed in f32, so the file holds the vertices exactly).
fn sphere(seg: u32) -> SceneDesc {
    let rings = seg / 2;
    let mut positions = vec![Vec3::Y, -Vec3::Y];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..seg {
            let phi = std::f32::consts::TAU * s as f32 / seg as f32;
            positions.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    let at = |r: u32, s: u32| 2 + (r - 1) * seg + s % seg;
    let mut indices = Vec::new();
    for s in 0..seg {
        indices.push([0, at(1, s + 1), at(1, s)]);
        indices.push([1, at(rings - 1, s), at(rings - 1, s + 1)]);
        for r in 1..rings - 1 {
            let (a, b, c, d) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
            indices.push([a, b, c]);
            indices.push([a, c, d]);
        }
    }
    let mut g = Gltf::default();
    let grey = g.material(&Pbr::lambert("grey", 0.5));
    let positions: Vec<DVec3> = positions.iter().map(|p| p.as_dvec3()).collect();
    g.mesh("sphere", &positions, &indices, grey);
    g.load("sphere").expect("the sphere loads")
}

fn leaks_through_edges() {
    let desc = sphere(512);
    let n_rays: u64 = 4_000_000;
    for robust in [false, true] {
        let options = BuildOptions {
            high_quality: true,
            robust,
        };
        let accel = Accel::build_with(&desc, 2, options).expect("build");
        let t = Instant::now();
        let mesh = &desc.meshes[0];
        let (random, at_edges) = (0..n_rays / 4096)
            .into_par_iter()
            .map(|chunk| {
                // SplitMix64 per chunk: deterministic and independent of the schedule.
                let mut z = chunk.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let mut u = move || {
                    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
                    let mut x = z;
                    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                    ((x ^ (x >> 31)) >> 40) as f32 / (1u64 << 24) as f32
                };
                let (mut random, mut at_edges) = (0u64, 0u64);
                for _ in 0..2048 {
                    let org = Vec3A::new(u() - 0.5, u() - 0.5, u() - 0.5);
                    let z = 2.0 * u() - 1.0;
                    let phi = std::f32::consts::TAU * u();
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let dir = Vec3A::new(r * phi.cos(), z, r * phi.sin());
                    random += accel.intersect(org, dir, 0.0, f32::INFINITY).is_none() as u64;
                    // The worst case: aimed at a point of a shared edge.
                    let tri = mesh.indices
                        [(u() * mesh.indices.len() as f32) as usize % mesh.indices.len()];
                    let (a, b) = (
                        mesh.positions[tri[0] as usize],
                        mesh.positions[tri[1] as usize],
                    );
                    let target = Vec3A::from(a.lerp(b, u()));
                    let dir = (target - org).normalize();
                    at_edges += accel.intersect(org, dir, 0.0, f32::INFINITY).is_none() as u64;
                }
                (random, at_edges)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        let half = n_rays / 2;
        println!(
            "closed sphere ({} triangles), robust {:3}: rays from inside that found no hit: {random} of {half} random ({:.1e}), {at_edges} of {half} aimed at shared edges ({:.1e}); {:.2} s",
            desc.triangle_count(),
            if robust { "on" } else { "off" },
            random as f64 / half as f64,
            at_edges as f64 / half as f64,
            t.elapsed().as_secs_f64()
        );
    }
}

fn embree_build_settings() {
    let pool2 = pool(2);
    for (label, rel) in SCENES {
        let desc = load(rel);
        let (_, _, rays) = record_rays(&desc, &settings(1)).expect("recording render");
        let mut baseline = None;
        for (high_quality, robust) in [(true, true), (true, false), (false, true), (false, false)] {
            let options = BuildOptions {
                high_quality,
                robust,
            };
            let mut build_s = f64::INFINITY;
            let mut accel = None;
            for _ in 0..3 {
                let t = Instant::now();
                let a = Accel::build_with(&desc, 2, options).expect("build");
                build_s = build_s.min(t.elapsed().as_secs_f64());
                accel = Some(a);
            }
            let accel = accel.expect("built");
            let trace_s = (0..REPEATS)
                .map(|_| replay(&accel, &rays, &pool2))
                .fold(f64::INFINITY, f64::min);
            let rate = mrays(rays.len(), trace_s);
            let base = *baseline.get_or_insert(rate);
            println!(
                "{label}: build quality {:6}, robust {:3}: BVH build {:.3} s (2 threads), bare Embree {rate:.2} Mrays/s on 2 threads ({:+.1} % against high + robust)",
                if high_quality { "high" } else { "medium" },
                if robust { "on" } else { "off" },
                build_s,
                100.0 * (rate / base - 1.0)
            );
        }
    }
}

fn russian_roulette_depth() {
    for (label, rel) in SCENES {
        roulette_rows(label, &load(rel));
    }
}

fn roulette_rows(label: &str, desc: &SceneDesc) {
    let base = RenderSettings {
        width: 160,
        height: 120,
        spp: 32,
        threads: 2,
        ..RenderSettings::default()
    };
    let mut rows = Vec::new();
    // Camera paths reach their first roulette test at depth 2 at the earliest.
    for rr_depth in [2, 3, 4, 6, 16] {
        let s = RenderSettings {
            rr_depth,
            ..base.clone()
        };
        // Thread time on tiles and on diffusors (the render pass interleaves both).
        let (mut tiles_s, mut diffusors_s) = (f64::INFINITY, f64::INFINITY);
        let mut out = None;
        for _ in 0..3 {
            let o = render(desc, &[], &s, &NoProgress).expect("render");
            tiles_s = tiles_s.min(o.stats.tile_thread_s);
            diffusors_s = diffusors_s.min(o.stats.diffusor_thread_s);
            out = Some(o);
        }
        let out = out.expect("rendered");
        let var = out.image.variance.as_ref().expect("variance channel");
        let sum_var: f64 = var.iter().map(|&v| v as f64).sum();
        let sum_y2: f64 = out
            .image
            .luminance()
            .iter()
            .map(|&y| (y as f64).powi(2))
            .sum();
        let d = &out.diffusors;
        let diffusor_rel_var = d
            .iter()
            .map(|r| (r.std_error_lux / r.illuminance_lux).powi(2))
            .sum::<f64>()
            / d.len().max(1) as f64;
        rows.push(Row {
            rr_depth,
            tiles_s,
            rays: out.stats.rays,
            rel_var: sum_var / sum_y2,
            diffusors_s,
            diffusor_rel_var,
        });
    }
    let image_eff = |r: &Row| 1.0 / (r.tiles_s * r.rel_var);
    let meter_eff = |r: &Row| 1.0 / (r.diffusors_s * r.diffusor_rel_var);
    let reference = rows
        .iter()
        .find(|r| r.rr_depth == base.rr_depth)
        .expect("default depth measured");
    let (image_ref, meter_ref) = (image_eff(reference), meter_eff(reference));
    for r in &rows {
        println!(
            "{label}: roulette from depth {:2}{}: image {:.3} s thread time, {:.2} rays/sample, relative variance {:.3e}, efficiency {:.3}; {} diffusors {:.3} s thread time, mean relative variance {:.3e}, efficiency {:.3} (both relative to the default)",
            r.rr_depth,
            if r.rr_depth == base.rr_depth {
                " (default)"
            } else if r.rr_depth >= base.max_depth {
                " (none)"
            } else {
                ""
            },
            r.tiles_s,
            r.rays as f64 / (base.width * base.height * base.spp) as f64,
            r.rel_var,
            image_eff(r) / image_ref,
            desc.diffusors.len(),
            r.diffusors_s,
            r.diffusor_rel_var,
            meter_eff(r) / meter_ref
        );
    }
}

struct Row {
    rr_depth: u32,
    tiles_s: f64,
    rays: u64,
    rel_var: f64,
    diffusors_s: f64,
    diffusor_rel_var: f64,
}
