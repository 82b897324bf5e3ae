//! Standard errors of the derived scalefactors: on a synthetic image with known per-pixel
//! variance, the delta-method SE matches the spread over many noisy realisations.

use tonemeter::image::{DiffusorReading, RadianceImage, Units};
use tonemeter::tonemap::{by_name, Display, ImageStats, Params};

/// splitmix64 + Box–Muller: a fixed-seed normal stream.
struct Rng(u64);
impl Rng {
    fn u(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 + 0.5 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.u().ln()).sqrt() * (std::f64::consts::TAU * self.u()).cos()
    }
}

const W: usize = 48;
const H: usize = 32;

/// Mean luminance of pixel i (cd/m², over ~3 decades) and its variance (10 % relative SE).
fn truth(i: usize) -> (f64, f64) {
    let mu = 0.5 * 10f64.powf(3.0 * ((i * 37) % 101) as f64 / 100.0);
    (mu, (0.1 * mu).powi(2))
}

fn realisation(rng: &mut Rng) -> RadianceImage {
    let mut img = RadianceImage::new(W, H);
    img.meta.units = Units::AbsoluteCdM2;
    let mut var = Vec::with_capacity(W * H);
    for i in 0..W * H {
        let (mu, v) = truth(i);
        let y = (mu + v.sqrt() * rng.normal()).max(1e-6) as f32;
        img.rgb[i] = [y, y, y];
        var.push(v as f32);
    }
    img.variance = Some(var);
    img
}

fn sd(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[test]
fn delta_method_matches_spread_over_realisations() {
    let display = Display::default();
    // (operator, derived value) pairs with a delta-method SE.
    let cases = [
        ("mean-value", "Lave"),
        ("mean-value", "sf"),
        ("interactive", "e"),
        ("exponential", "Lave"),
        ("ward94", "Lwa"),
        ("ward94", "sf"),
        ("tumblin-rushmeier93", "exponent"),
        ("tumblin-rushmeier99", "m"),
    ];
    let ops: Vec<_> = cases
        .iter()
        .map(|(op, _)| by_name(op, &Params::default()).unwrap())
        .collect();
    let reps = 600;
    let mut rng = Rng(7);
    let mut values = vec![Vec::new(); cases.len()];
    let mut ses = vec![Vec::new(); cases.len()];
    for _ in 0..reps {
        let s = ImageStats::from_image(&realisation(&mut rng)).unwrap();
        for (j, (op, (_, name))) in ops.iter().zip(&cases).enumerate() {
            let p = op.prepare(&s, &display).unwrap();
            values[j].push(p.derived(name).unwrap());
            ses[j].push(p.derived_std_error(name).expect("a standard error"));
        }
    }
    for (j, (op, name)) in cases.iter().enumerate() {
        let spread = sd(&values[j]);
        let predicted = ses[j].iter().sum::<f64>() / reps as f64;
        let ratio = predicted / spread;
        // 600 realisations: the sample SD itself is uncertain by ~3 %.
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "{op} {name}: predicted SE {predicted:e}, spread {spread:e} (ratio {ratio:.3})"
        );
    }
}

#[test]
fn no_variance_channel_means_no_standard_error() {
    let mut img = realisation(&mut Rng(1));
    img.variance = None;
    let s = ImageStats::from_image(&img).unwrap();
    assert_eq!(s.mean_luminance_std_error, None);
    assert_eq!(s.log_average_std_error, None);
    let p = by_name("ward94", &Params::default())
        .unwrap()
        .prepare(&s, &Display::default())
        .unwrap();
    assert!(p.derived.iter().all(|d| d.std_error.is_none()));
    // Max-based operators never carry one, even with a variance channel.
    let s = ImageStats::from_image(&realisation(&mut Rng(2))).unwrap();
    for op in ["linear-max", "schlick94", "min-info-loss"] {
        let p = by_name(op, &Params::default())
            .unwrap()
            .prepare(&s, &Display::default())
            .unwrap();
        assert!(p.derived.iter().all(|d| d.std_error.is_none()), "{op}");
    }
}

#[test]
fn incident_median_standard_error_matches_spread() {
    let mut rng = Rng(11);
    let means = [40.0, 90.0, 200.0, 450.0, 1000.0];
    let se = [2.0, 4.0, 6.0, 20.0, 50.0];
    let base = realisation(&mut rng);
    let op = by_name("incident", &Params::default()).unwrap();
    for count in [5usize, 4] {
        let mut vals = Vec::new();
        let mut pred = Vec::new();
        for _ in 0..2000 {
            let mut img = base.clone();
            img.meta.diffusors = (0..count)
                .map(|k| DiffusorReading {
                    name: format!("d{k}"),
                    position: [0.0; 3],
                    normal: [0.0, 0.0, 1.0],
                    illuminance_lux: means[k] + se[k] * rng.normal(),
                    std_error_lux: se[k],
                    irradiance_rgb: [0.0; 3],
                    samples: 1000,
                    source: "test".into(),
                    warning: None,
                })
                .collect();
            let p = op
                .prepare(&ImageStats::from_image(&img).unwrap(), &Display::default())
                .unwrap();
            vals.push(p.derived("m").unwrap());
            pred.push(p.derived_std_error("m").unwrap());
        }
        let ratio = pred.iter().sum::<f64>() / pred.len() as f64 / sd(&vals);
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "{count} diffusors: ratio {ratio:.3}"
        );
    }
}
