//! Per-sample cost of the light selection by contribution (the default) against the
//! selection by power, side by side in one run, for every scene of `scenes/` and of the
//! shared scene folder beside the repository (its Cornell box through `scenes/`' sidecar,
//! which gives it its light; its living room under a uniform sky, as the time-to-error bench
//! lights it): each scene is rendered on 1 thread with both selections
//! alternately, best of `REPEATS`; a sample is a camera sample or a diffusor sample. Both
//! the process CPU time and the wall time are shown: on a host shared with other tenants
//! the wall time moves by tens of percent, the CPU time much less. The ratios are new/old
//! (1.05 = 5 % slower per sample).

mod common;
use common::*;
use tonemeter::render::{render, LightSelection, NoProgress, RenderSettings};

/// (label, path relative to the crate root).
const ALL_SCENES: [(&str, &str); 17] = [
    ("backlit-room", "scenes/backlit-room.gltf"),
    ("blender-export", "scenes/blender-export.toml"),
    ("coal", "scenes/coal.gltf"),
    ("cornell_box (sidecar)", "scenes/cornell_box.toml"),
    ("daylight", "scenes/daylight/daylight.toml"),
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
        "living-room",
        "../shared/scenes/living-room/living-room.glb",
    ),
    ("staircase", "../shared/scenes/staircase/staircase.glb"),
];

/// Alternating runs per scene and selection, unless `LIGHT_SELECTION_REPEATS` says otherwise.
const REPEATS: usize = 3;

/// The living room's sky luminance in `benches/time_to_error.rs`' script, cd/m².
const LIVING_ROOM_SKY_CD_M2: f32 = 1000.0;

fn settings(light_selection: LightSelection) -> RenderSettings {
    RenderSettings {
        width: 200,
        height: 150,
        spp: 32,
        diffusor_spp: 8192,
        threads: 1,
        light_selection,
        ..RenderSettings::default()
    }
}

fn main() {
    println!("light_selection: {}", machine());
    println!(
        "scene: CPU ns per sample old (power), new (contribution), new/old; the same by wall time"
    );
    let mut worst: (f64, &str) = (0.0, "");
    // `cargo bench --bench light_selection -- NAME...` times only the scenes whose label
    // contains one of the names.
    let repeats = std::env::var("LIGHT_SELECTION_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(REPEATS);
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for (label, rel) in ALL_SCENES {
        if !only.is_empty() && !only.iter().any(|o| label.contains(o.as_str())) {
            continue;
        }
        let mut desc = load(rel);
        if desc.sky_cd_m2.is_none() && desc.lights.is_empty() && label == "living-room" {
            // It has no lights of its own: the uniform sky the time-to-error bench gives it.
            desc.sky_cd_m2 = Some([LIVING_ROOM_SKY_CD_M2; 3]);
        }
        let samples = {
            let s = settings(LightSelection::Power);
            (s.width * s.height * s.spp) as f64
                + desc.diffusors.len() as f64 * s.diffusor_spp as f64
        };
        if let Err(e) = render(&desc, &[], &settings(LightSelection::Power), &NoProgress) {
            println!("{label}: not rendered ({e})");
            continue;
        }
        let (mut cpu, mut wall) = ([f64::INFINITY; 2], [f64::INFINITY; 2]);
        for _ in 0..repeats {
            for (i, sel) in [LightSelection::Power, LightSelection::Contribution]
                .into_iter()
                .enumerate()
            {
                let (out, w, c) = timed(|| render(&desc, &[], &settings(sel), &NoProgress));
                out.expect("render");
                cpu[i] = cpu[i].min(c);
                wall[i] = wall[i].min(w);
            }
        }
        let ns = |t: [f64; 2]| t.map(|s| s / samples * 1e9);
        let (c, w) = (ns(cpu), ns(wall));
        let ratio = c[1] / c[0];
        if ratio > worst.0 {
            worst = (ratio, label);
        }
        println!(
            "{label}: CPU {:.0} / {:.0} ns per sample, ratio {ratio:.3}; wall {:.0} / {:.0} ns, ratio {:.3}",
            c[0],
            c[1],
            w[0],
            w[1],
            w[1] / w[0]
        );
    }
    println!(
        "largest CPU-time ratio new/old: {:.3} ({})",
        worst.0, worst.1
    );
}
