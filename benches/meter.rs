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
    let (mut t0, mut t16) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..2 {
        t0 = t0.min(
            render(&desc, &[], &base, &NoProgress)
                .expect("render")
                .stats
                .render_s,
        );
        let out = render(&desc, &[], &metered, &NoProgress).expect("render");
        assert_eq!(out.diffusors.len(), 16, "auto grid placed every diffusor");
        t16 = t16.min(out.stats.render_s);
    }
    println!(
        "default scene {}x{} px, {} spp, 2 threads: 0 diffusors {:.3} s, 16 diffusors x {} samples {:.3} s",
        base.width, base.height, base.spp, t0, base.diffusor_spp, t16
    );
    println!(
        "metering 16 diffusors: render time ratio {:.3} ({:+.1} % extra, target <= 5 %)",
        t16 / t0,
        (t16 / t0 - 1.0) * 100.0
    );
}
