//! The cost of metering: the default scene rendered at the default settings
//! (`RenderSettings::default()`, 2 threads) with 0 and with 16 diffusors (a 4x4 automatic
//! grid) at the default budget (`diffusor_spp`), once each (a full default render takes
//! 10–40 s on the shared 2 cores); prints wall and process CPU times and their ratios (CPU
//! time does not grow when other users take the cores, so its ratio is the steadier one).

mod common;
use common::*;
use tonemeter::render::{render, NoProgress, RenderSettings};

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
    let (out0, _, c0) = timed(|| render(&desc, &[], &base, &NoProgress).expect("render"));
    let (out16, _, c16) = timed(|| render(&desc, &[], &metered, &NoProgress).expect("render"));
    assert_eq!(out16.diffusors.len(), 16, "auto grid placed every diffusor");
    let (t0, t16) = (out0.stats.render_s, out16.stats.render_s);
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
    // Rays are deterministic: the noise-free measure of the work metering adds.
    let (r0, r16) = (out0.stats.rays as f64, out16.stats.rays as f64);
    println!(
        "metering 16 diffusors: rays {} -> {} ({:+.2} % extra, deterministic)",
        out0.stats.rays,
        out16.stats.rays,
        (r16 / r0 - 1.0) * 100.0
    );
}
