//! Stability under Monte Carlo noise, measured on the default scene: statistics taken from
//! the extreme pixels (linear-max's maximum, Schlick's minimum and maximum) vary much more
//! across seeds at low spp than the mean, the log average and the diffusor median.

use std::path::Path;
use tonemeter::analysis::stability::{run, StabilitySettings};

#[test]
fn extreme_pixel_statistics_are_less_stable() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.gltf");
    let desc = tonemeter::scene::load(&scene).unwrap();
    let ops = [
        "linear-max",
        "schlick94",
        "mean-value",
        "tumblin-rushmeier99",
        "incident",
    ];
    let settings = StabilitySettings {
        spp: vec![1, 4],
        seeds: 8,
        width: 80,
        height: 60,
        diffusor_spp: 4096,
        threads: 0,
        operators: ops.iter().map(|s| s.to_string()).collect(),
    };
    let r = run(&desc, &settings, &mut |_, _| {}).unwrap();
    for row in &r.rows {
        eprintln!(
            "{:<22} {:>3} spp  CV {} {:.4} ± {:.4}",
            row.operator,
            row.spp,
            row.parameter,
            row.parameter_spread.cv,
            row.parameter_spread.cv_std_error
        );
    }
    for spp in [1, 4] {
        let cv = |op: &str| r.row(op, spp).unwrap().parameter_spread;
        let unstable = [cv("linear-max"), cv("schlick94")];
        let stable = [cv("mean-value"), cv("tumblin-rushmeier99"), cv("incident")];
        for u in &unstable {
            for s in &stable {
                // With 8 seeds the CV has a relative standard error of 1/sqrt(14) ≈ 27 %;
                // measured here (80×60) the unstable CVs are ≥ 0.18 and the stable ones
                // ≤ 0.019 (a factor > 9). Requiring a factor 3 leaves both CVs several standard
                // errors away from the boundary.
                assert!(
                    u.cv > 3.0 * s.cv,
                    "{spp} spp: unstable CV {} not > 3 × stable CV {}",
                    u.cv,
                    s.cv
                );
            }
        }
    }
}
