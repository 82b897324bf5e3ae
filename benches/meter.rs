//! The cost of metering: the default scene rendered at the default settings
//! (`RenderSettings::default()`, 2 threads) with 0 and with 16 diffusors (a 4x4 automatic
//! grid) at the default budget (`diffusor_spp`), alternately, best of `METER_REPEATS` (a
//! full default render takes ~9 s on the 2 cores; measured once each, other tenants'
//! bursts moved the ratio by ±8 %); prints wall and process CPU times and their ratios,
//! and the diffusors' thread time as a share of the image tiles' inside the metered pass
//! (the same pass, so noise moves both: wall ratios here ranged −3.5 to +6.1 % in one
//! session).

mod common;
use common::*;
use tonemeter::render::{render, NoProgress, RenderSettings};

/// Alternating repetitions of the two renders.
const METER_REPEATS: usize = 3;

fn main() {
    println!("meter: {}", machine());
    let mut desc = load(SCENES[0].1);
    desc.diffusors.clear();
    let base = RenderSettings {
        threads: 2,
        ..RenderSettings::default()
    };
    let metered = RenderSettings {
        auto_diffusors: Some(4),
        ..base.clone()
    };
    let (mut t0, mut t16, mut c0, mut c16) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let (mut out0, mut out16) = (None, None);
    let mut shares = Vec::new();
    for _ in 0..METER_REPEATS {
        let (o0, _, cpu0) = timed(|| render(&desc, &[], &base, &NoProgress).expect("render"));
        let (o16, _, cpu16) = timed(|| render(&desc, &[], &metered, &NoProgress).expect("render"));
        t0 = t0.min(o0.stats.render_s);
        t16 = t16.min(o16.stats.render_s);
        c0 = c0.min(cpu0);
        c16 = c16.min(cpu16);
        shares.push(o16.stats.diffusor_thread_s / o16.stats.tile_thread_s);
        (out0, out16) = (Some(o0), Some(o16));
    }
    let (out0, out16) = (out0.expect("ran"), out16.expect("ran"));
    assert_eq!(out16.diffusors.len(), 16, "auto grid placed every diffusor");
    println!(
        "default scene {}x{} px, {} spp, 2 threads: 0 diffusors {:.3} s wall ({:.3} s CPU), 16 diffusors x {} samples {:.3} s wall ({:.3} s CPU)",
        base.width, base.height, base.spp, t0, c0, base.diffusor_spp, t16, c16
    );
    println!(
        "metering 16 diffusors: render time ratio {:.3} wall ({:+.1} % extra), {:.3} CPU ({:+.1} % extra); target <= 5 %",
        t16 / t0,
        (t16 / t0 - 1.0) * 100.0,
        c16 / c0,
        (c16 / c0 - 1.0) * 100.0
    );
    // Inside one pass the diffusor and tile work items interleave, so a burst of other
    // tenants' work slows both alike: the steadiest measure of the time metering adds.
    let (lo, hi) = shares
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    println!(
        "metering 16 diffusors: diffusor thread time / image tile thread time in the metered pass {:+.1} % to {:+.1} % over {} runs",
        lo * 100.0,
        hi * 100.0,
        shares.len()
    );
    // Rays are deterministic: the noise-free measure of the work metering adds.
    let (r0, r16) = (out0.stats.rays as f64, out16.stats.rays as f64);
    println!(
        "metering 16 diffusors: rays {} -> {} ({:+.2} % extra, deterministic)",
        out0.stats.rays,
        out16.stats.rays,
        (r16 / r0 - 1.0) * 100.0
    );
}
