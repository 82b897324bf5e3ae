//! The survey's section 4 claims, each measured on our own renders of `scenes/`.
//!
//! All renders are 160×120 px (the contact-sheet tile size) with seed 1 and a few spp; the
//! thresholds are justified next to each assertion. The measured values are printed
//! (`--nocapture`) so a failure shows how far off it was.

use std::path::Path;
use tonemeter::analysis::regions::{erode, first_hits, mask, FirstHit};
use tonemeter::analysis::{display_y, map_one, mean_display, mean_display_where, render_at};
use tonemeter::render::RenderOutput;
use tonemeter::scene::SceneDesc;
use tonemeter::tonemap::Mapped;

const W: u32 = 160;
const H: u32 = 120;

fn load(name: &str) -> SceneDesc {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.gltf"));
    tonemeter::scene::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn render(desc: &SceneDesc, spp: u32) -> RenderOutput {
    render_at(desc, W, H, spp, 1, 4096, 0).expect("render")
}

fn op(out: &RenderOutput, name: &str) -> Mapped {
    map_one(&out.image, name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn reading(out: &RenderOutput, name: &str) -> f64 {
    out.diffusors
        .iter()
        .find(|d| d.name == name)
        .unwrap_or_else(|| panic!("no diffusor {name}"))
        .illuminance_lux
}

fn median_reading(out: &RenderOutput) -> f64 {
    let mut e: Vec<f64> = out.diffusors.iter().map(|d| d.illuminance_lux).collect();
    e.sort_by(f64::total_cmp);
    let n = e.len();
    if n % 2 == 1 {
        e[n / 2]
    } else {
        0.5 * (e[n / 2 - 1] + e[n / 2])
    }
}

fn region(hits: &[Option<FirstHit>], pred: impl Fn(&FirstHit) -> bool) -> Vec<bool> {
    let m = erode(&mask(hits, pred), W as usize, H as usize);
    assert!(m.iter().filter(|&&k| k).count() >= 4, "region too small");
    m
}

/// Light strength: the firefly and searchlight files differ only in the luminaire's strength
/// (×10¹⁰), so with one light and the same seed every path is the same and the images are
/// proportional up to f32 rounding.
#[test]
fn light_strength_firefly_vs_searchlight() {
    let ff = render(&load("firefly"), 4);
    let sl = render(&load("searchlight"), 4);
    for name in ["mean-value", "exponential", "incident"] {
        let (a, b) = (op(&ff, name), op(&sl, name));
        let max_diff = a
            .display_linear
            .iter()
            .zip(&b.display_linear)
            .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max);
        eprintln!(
            "{name}: mean display firefly {:.4}, searchlight {:.4}, max |Δn| {max_diff:.2e}",
            mean_display(&a),
            mean_display(&b)
        );
        // Scale-invariant operators: the only difference is f32 rounding of 10¹⁰-scaled
        // radiance (relative ~1e-7), far below one 8-bit display step (1/255 ≈ 4e-3).
        assert!(max_diff < 1e-3, "{name}: images differ by {max_diff}");
    }
    for name in ["ward94", "tumblin-rushmeier99", "ferwerda96"] {
        let (a, b) = (mean_display(&op(&ff, name)), mean_display(&op(&sl, name)));
        eprintln!("{name}: mean display firefly {a:.4}, searchlight {b:.4}");
        // Absolute operators: 3·10⁻⁵ lux is far below scotopic threshold, 2·10⁵ lux is
        // daylight. "Dark" = mean display below 0.05 (an 8-bit sRGB code of ~63 at most on
        // average, a black-looking image); "bright" = above 0.2 (mid-grey is 0.18). Measured
        // (4 spp; the mean over 19 200 pixels has a relative standard error < 1 %): ward94
        // 0.0000 / 0.81, tumblin-rushmeier99 0.020 / 0.30.
        assert!(a < 0.05, "{name}: firefly mean display {a} not dark");
        assert!(b > 0.2, "{name}: searchlight mean display {b} not bright");
    }
    // Tumblin–Rushmeier 1993 (docs/operators.md's constants, per channel): measured 0.0051
    // (firefly) and 0.0115 (searchlight): the searchlight is brighter, but both are dark. Not
    // the survey's claim for our render: at L_wa ≈ 2·10⁵ cd/m² the quadratic β(L_wa) of
    // Stevens' model (fitted for ordinary adaptation levels) is −4.1 against β_d = +6.0, so
    // 10^((β_w − β_d)/α_d) ≈ 10⁻⁵ cancels most of the Lw^1.9 gain. We assert what holds: the
    // searchlight image is brighter by more than 1.5× (measured 2.2×, noise-free ratio of the
    // same paths) and still below 0.05 (so this test fails if the operator is changed to
    // make it bright, and the survey claim can then be asserted instead).
    let (a, b) = (
        mean_display(&op(&ff, "tumblin-rushmeier93")),
        mean_display(&op(&sl, "tumblin-rushmeier93")),
    );
    eprintln!("tumblin-rushmeier93: mean display firefly {a:.4}, searchlight {b:.4}");
    assert!(
        b > 1.5 * a,
        "tumblin-rushmeier93: searchlight {b} not brighter than firefly {a}"
    );
    assert!(
        b < 0.05,
        "tumblin-rushmeier93: searchlight now bright ({b}): assert the survey claim"
    );
}

/// Object colours (plate 3): under incident light metering a surface lit like the diffusors
/// (here: the top faces, each metered by its own diffusor) displays as albedo × E/Ẽ, in the
/// dark-walled and in the bright-walled room; under mean value mapping it does not.
#[test]
fn plate3_object_colours() {
    let dark_desc = load("plate3-dark");
    let bright_desc = load("plate3-bright");
    let hits = first_hits(&bright_desc, W, H).unwrap();
    let (dark, bright) = (render(&dark_desc, 16), render(&bright_desc, 16));
    // (mesh, its top diffusor, linear albedo); the spheres' lit caps are too few pixels at
    // 160×120 once eroded, so only the boxes are measured
    let objects = [
        ("red_box", "red_box_top", [0.7, 0.08, 0.06]),
        ("blue_box", "blue_box_top", [0.08, 0.15, 0.65]),
    ];
    let mut worst_incident: f64 = 0.0;
    let mut worst_mean_ratio: f64 = f64::INFINITY;
    for (mesh, diffusor, albedo) in objects {
        // Top faces: normal +Y.
        let top = region(&hits, |h| h.mesh == mesh && h.normal[1] > 0.99);
        let rho = display_y(albedo);
        for (label, out) in [("dark", &dark), ("bright", &bright)] {
            let expected = rho * reading(out, diffusor) / median_reading(out);
            let got = mean_display_where(&op(out, "incident"), &top).unwrap();
            let rel = got / expected - 1.0;
            eprintln!(
                "{mesh} top, {label}: incident {got:.4}, albedo x E/E~ = {expected:.4} ({:+.1} %)",
                100.0 * rel
            );
            worst_incident = worst_incident.max(rel.abs());
        }
        let (md, mb) = (
            mean_display_where(&op(&dark, "mean-value"), &top).unwrap(),
            mean_display_where(&op(&bright, "mean-value"), &top).unwrap(),
        );
        let (id, ib) = (
            mean_display_where(&op(&dark, "incident"), &top).unwrap(),
            mean_display_where(&op(&bright, "incident"), &top).unwrap(),
        );
        eprintln!(
            "{mesh} top: dark/bright display ratio incident {:.3}, mean-value {:.3}",
            id / ib,
            md / mb
        );
        // Incident keeps the top faces' display within 15 % between the two rooms; the
        // rooms' E/Ẽ differ a little because interreflection reaches the faces and the
        // floor diffusors differently.
        assert!(
            (id / ib - 1.0).abs() < 0.15,
            "{mesh}: incident dark/bright {}",
            id / ib
        );
        worst_mean_ratio = worst_mean_ratio.min(md / mb);
    }
    // Measured: every top face displays 14-23 % below albedo × E/Ẽ, in both rooms (so the
    // colours are kept, slightly darker). Why: these are glTF metallic-roughness materials,
    // not pure Lambertians: the diffuse lobe is weighted by 1 − F(θ_view) with Schlick's
    // F0 = 0.04, and the camera (1.3 m high, 3–4 m away) sees the top faces at cos θ ≈
    // 0.25–0.45, where 1 − F = 0.73–0.92; the rough specular lobe returns part of that,
    // reflecting the dimmer ceiling. 30 % bounds that offset plus the region average of a
    // face whose illuminance varies around the point reading (per-region noise at 16 spp
    // ~2 %).
    assert!(
        worst_incident < 0.30,
        "incident off albedo × E/Ẽ by {worst_incident}"
    );
    // Mean value mapping divides by the image mean, which the dark walls lower: every top
    // face is shown much brighter in the dark room (clipped at 1 for the bright colours).
    assert!(
        worst_mean_ratio > 1.5,
        "mean-value dark/bright ratio only {worst_mean_ratio}"
    );

    // Faces lit mostly by interreflection do change under incident metering: the front
    // (+Z, camera-facing) faces of the boxes see the ceiling light at grazing angles and get
    // most of their light from the walls, 0.1 vs 0.8 albedo (normal within 25° of +Z).
    for mesh in ["red_box", "blue_box"] {
        let front = region(&hits, |h| h.mesh == mesh && h.normal[2] > 0.9);
        let (id, ib) = (
            mean_display_where(&op(&dark, "incident"), &front).unwrap(),
            mean_display_where(&op(&bright, "incident"), &front).unwrap(),
        );
        eprintln!(
            "{mesh} front face: incident dark {id:.4}, bright {ib:.4}, bright/dark {:.2}",
            ib / id
        );
        assert!(
            ib / id > 1.3,
            "{mesh} front face changed only by {}",
            ib / id
        );
    }
}

/// The black box: Schlick's p comes from the smallest non-zero pixel, which a small black
/// box lowers; the mean-based scalefactors hardly notice the few pixels.
#[test]
fn plate3_black_box() {
    let a = render(&load("plate3-bright"), 16);
    let b = render(&load("plate3-bright-blackbox"), 16);
    let derived = |out: &RenderOutput, name: &str, key: &str| {
        op(out, name)
            .report
            .derived
            .iter()
            .find(|d| d.name == key)
            .unwrap()
            .value
    };
    let (pa, pb) = (derived(&a, "schlick94", "p"), derived(&b, "schlick94", "p"));
    let (la, lb) = (
        derived(&a, "schlick94", "Lmin"),
        derived(&b, "schlick94", "Lmin"),
    );
    let (xa, xb) = (
        derived(&a, "schlick94", "Lmax"),
        derived(&b, "schlick94", "Lmax"),
    );
    eprintln!("schlick94 p: {pa:.3} -> {pb:.3} (x{:.2}); Lmin {la:.3} -> {lb:.3} cd/m2; Lmax {xa:.1} -> {xb:.1} cd/m2", pb / pa);
    // The box is a black metal (reflectance 0.5 %: a glTF dielectric keeps a 4 % specular
    // coat and could not be black), so it lowers the smallest non-zero luminance a lot
    // (require ×10; measured 2.25 → 0.061 cd/m², ×37) while Lmax stays.
    assert!(la / lb > 10.0, "Lmin fell only x{}", la / lb);
    // p = M·(Lmax − Lmin)/(Lmin·(N − M)), M = 1, N = 256, clamped to ≥ 1: the bright room
    // spans less than 256:1, so p = 1; with the box it jumps to Lmax/(255·Lmin_box) ≈ 14.
    // "Explodes": at least ×4 (a synthetic 16×16 room with a one-pixel box went 1.0 → 4.1). The
    // minimum pixel is noisy (p's seed-to-seed CV is ~0.5 at 16 spp, `tonemeter stability`),
    // so the threshold sits well below the measured ×14.
    assert!(
        pa <= 1.0 + 1e-9 && pb / pa > 4.0,
        "schlick94 p {pa} -> {pb}"
    );
    for name in ["mean-value", "ward94", "incident"] {
        let (sa, sb) = (derived(&a, name, "sf"), derived(&b, name, "sf"));
        eprintln!(
            "{name} sf: {sa:.5e} -> {sb:.5e} ({:+.2} %)",
            100.0 * (sb / sa - 1.0)
        );
        // "Under a few per cent": 3 %. The box covers < 0.1 % of the pixels; the rest is
        // Monte Carlo noise of the two renders (mean luminance and diffusor medians at these
        // budgets have relative standard errors well under 1 %).
        assert!(
            (sb / sa - 1.0).abs() < 0.03,
            "{name} sf changed by {}",
            sb / sa - 1.0
        );
    }
}

/// A visible lamp: linear max-to-1 maps the bulb to 1 and everything else near black; the
/// largest non-self-emitting pixel to 1 does not.
#[test]
fn lamp_visible_linear_max() {
    let out = render(&load("lamp-visible"), 16);
    // linear-max maps Lmax = 20 000 cd/m² (the bulb) to 1: nearly every other pixel is below
    // 0.02. The non-emitting variant takes Lmax over pixels none of whose samples hit an
    // emitter first (partly covered silhouette pixels are emitters too: they are thousands of
    // cd/m²), so its Lmax is a lit surface, orders of magnitude below the bulb, and the
    // image is not dark.
    let lmax = |name: &str| {
        op(&out, name)
            .report
            .derived
            .iter()
            .find(|d| d.name == "Lmax")
            .unwrap()
            .value
    };
    let (l_all, l_ne) = (lmax("linear-max"), lmax("linear-max-nonemitting"));
    eprintln!("Lmax: all pixels {l_all:.0} cd/m2, non-emitting {l_ne:.0} cd/m2");
    // At least 10× below the bulb: silhouette pixels (~0.3 × 20 000 cd/m²) must be excluded.
    assert!(l_ne < 0.1 * l_all, "non-emitting Lmax {l_ne} vs {l_all}");
    for (name, dark_expected) in [("linear-max", true), ("linear-max-nonemitting", false)] {
        let m = op(&out, name);
        let n = m.display_linear.len() as f64;
        let dark = m
            .display_linear
            .iter()
            .filter(|&&c| display_y(c) < 0.02)
            .count() as f64
            / n;
        eprintln!(
            "{name}: mean display {:.4}, fraction below 0.02: {:.3}",
            mean_display(&m),
            dark
        );
        // "Mostly dark": more than 90 % of pixels below 0.02 (8-bit sRGB code ~38, near black).
        if dark_expected {
            assert!(dark > 0.9, "{name}: only {dark} of pixels dark");
        } else {
            // "Not dark": under 10 % of pixels near black and a mean display value above 0.1.
            assert!(
                dark < 0.1 && mean_display(&m) > 0.1,
                "{name}: image dark ({dark})"
            );
        }
    }
}

/// Back-lit room: count the interior pixels (first hit not the emitting exterior, eroded by a
/// pixel) that are clipped (a channel at 1) or crushed (display Y below 0.003, 8-bit sRGB code
/// < 10: black on a normal display).
#[test]
fn backlit_interior_readable() {
    let desc = load("backlit-room");
    let hits = first_hits(&desc, W, H).unwrap();
    let interior = region(&hits, |h| !h.emissive);
    let out = render(&desc, 16);
    let total = interior.iter().filter(|&&k| k).count() as f64;
    let lost = |name: &str| {
        let m = op(&out, name);
        let (mut clipped, mut crushed) = (0usize, 0usize);
        for (c, &k) in m.display_linear.iter().zip(&interior) {
            if !k {
                continue;
            }
            if c.iter().any(|&v| v >= 0.999) {
                clipped += 1;
            } else if display_y(*c) < 0.003 {
                crushed += 1;
            }
        }
        let mean = mean_display_where(&m, &interior).unwrap();
        eprintln!(
            "{name}: interior mean display {mean:.4}, clipped {:.3}, crushed {:.3} of {total} px",
            clipped as f64 / total,
            crushed as f64 / total
        );
        (clipped as f64 / total, crushed as f64 / total, mean)
    };
    let (mc, mk, mm) = lost("mean-value");
    let (ic, ik, im) = lost("min-info-loss");
    // Min-info-loss keeps the interior readable: under 3 % of its pixels clipped or crushed
    // (measured 0.9 % clipped, 0 % crushed of ~16 000 pixels).
    assert!(
        ic + ik < 0.03,
        "min-info-loss loses {} of the interior",
        ic + ik
    );
    // Mean value mapping: the window (12.8 % of the image at 8000 cd/m²) dominates the mean,
    // so the interior is shown ~3× darker (measured 0.09 vs 0.27). It does not crush it to
    // black in our render (2 % below code 10, not the survey's "unusable"): assert the
    // darkening (< 0.5× min-info-loss's interior mean) and more crushed pixels.
    assert!(
        mm < 0.5 * im,
        "mean-value interior {mm} vs min-info-loss {im}"
    );
    assert!(
        mk > ik && mc <= 0.01,
        "mean-value crushed {mk} clipped {mc}"
    );
}

/// Coal and snow under the same light: the scale-normalising operators pull both heaps to
/// the same display level; incident metering keeps them apart by the albedo ratio 0.9/0.05.
#[test]
fn coal_and_snow() {
    let coal_desc = load("coal");
    let hits = first_hits(&coal_desc, W, H).unwrap();
    let heap = region(&hits, |h| h.mesh == "heap" || h.mesh.starts_with("lump"));
    let (coal, snow) = (render(&coal_desc, 16), render(&load("snow"), 16));
    for name in ["mean-value", "exponential", "incident"] {
        let c = mean_display_where(&op(&coal, name), &heap).unwrap();
        let s = mean_display_where(&op(&snow, name), &heap).unwrap();
        eprintln!(
            "{name}: heap display coal {c:.4}, snow {s:.4}, snow/coal {:.2}",
            s / c
        );
        if name == "incident" {
            // Albedo ratio 0.9/0.05 = 18. Measured 14.5: snow's own interreflection raises
            // the ground diffusor (and so the median Ẽ) more than the heap faces, which
            // lowers snow's display a little. 25 % around 18 bounds it.
            assert!(
                (s / c / 18.0 - 1.0).abs() < 0.25,
                "incident snow/coal {}",
                s / c
            );
        } else {
            // Normalised to the same mean: within 10 % (measured 1.02-1.03; both heaps
            // cover the same pixels and the same mean-normalisation applies).
            assert!((s / c - 1.0).abs() < 0.10, "{name} snow/coal {}", s / c);
        }
    }
}
