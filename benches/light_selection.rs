//! Per-sample cost of the light selection by contribution (the default) against the
//! selection by power, side by side in one run, for every scene of `scenes/` and of the
//! shared scene folder beside the repository: each scene is rendered on 1 thread with
//! both selections alternately, best of `REPEATS`; a sample is a camera sample or a
//! diffusor sample. The last column is the ratio new/old (1.05 = 5 % slower per sample).

mod common;
use common::*;
use tonemeter::render::{render, LightSelection, NoProgress, RenderSettings};

/// (label, path relative to the crate root).
const ALL_SCENES: [(&str, &str); 17] = [
    ("backlit-room", "scenes/backlit-room.gltf"),
    ("blender-export", "scenes/blender-export.toml"),
    ("coal", "scenes/coal.gltf"),
    ("cornell_box (sidecar)", "scenes/cornell_box.toml"),
    ("default", "scenes/default.gltf"),
    ("downlight", "scenes/downlight/downlight.toml"),
    ("firefly", "scenes/firefly.gltf"),
    ("lamp-visible", "scenes/lamp-visible.gltf"),
    (
        "plate3-bright-blackbox",
        "scenes/plate3-bright-blackbox.gltf",
    ),
    ("plate3-bright", "scenes/plate3-bright.gltf"),
    ("plate3-dark", "scenes/plate3-dark.gltf"),
    ("red-ball", "scenes/red-ball.gltf"),
    ("searchlight", "scenes/searchlight.gltf"),
    ("snow", "scenes/snow.gltf"),
    (
        "cornell_box",
        "../shared/scenes/cornell_box/cornell_box.obj",
    ),
    (
        "living-room",
        "../shared/scenes/living-room/living-room.glb",
    ),
    ("staircase", "../shared/scenes/staircase/staircase.glb"),
];

const REPEATS: usize = 3;

fn settings(light_selection: LightSelection) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 120,
        spp: 4,
        diffusor_spp: 1024,
        threads: 1,
        light_selection,
        ..RenderSettings::default()
    }
}

fn main() {
    println!("light_selection: {}", machine());
    println!("scene: ns per sample by power (old), by contribution (new), new/old");
    let mut worst: (f64, &str) = (0.0, "");
    for (label, rel) in ALL_SCENES {
        let desc = load(rel);
        let samples = {
            let s = settings(LightSelection::Power);
            (s.width * s.height * s.spp) as f64
                + desc.diffusors.len() as f64 * s.diffusor_spp as f64
        };
        let mut best = [f64::INFINITY; 2];
        for _ in 0..REPEATS {
            for (i, sel) in [LightSelection::Power, LightSelection::Contribution]
                .into_iter()
                .enumerate()
            {
                let out = render(&desc, &[], &settings(sel), &NoProgress).expect("render");
                best[i] = best[i].min(out.stats.render_s);
            }
        }
        let ns = best.map(|s| s / samples * 1e9);
        let ratio = ns[1] / ns[0];
        if ratio > worst.0 {
            worst = (ratio, label);
        }
        println!(
            "{label}: {:.0} ns/sample old, {:.0} ns/sample new, ratio {ratio:.3}",
            ns[0], ns[1]
        );
    }
    println!("largest ratio new/old: {:.3} ({})", worst.0, worst.1);
}
