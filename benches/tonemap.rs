//! Tone mapping throughput on a 3840×2160 synthetic HDR image: statistics once, each
//! operator's mapping, and a plain streaming pass (read RGB, write RGB) as the
//! memory-bandwidth floor. Prints ms per operator, ms per megapixel and the ratio to the
//! floor; each row's runs alternate with runs of the floor, and both sides are the best
//! of theirs. Operators map into one reused output buffer (`Prepared::apply_into`), as the
//! floor writes into one reused buffer. Run: `cargo bench --bench tonemap -- --quick` (the
//! table prints first; a filter that matches nothing, e.g. `-- table`, prints only it).

use criterion::{criterion_group, criterion_main, Criterion};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use tonemeter::image::{RadianceImage, Units};
use tonemeter::tonemap::{by_name, Display, ImageStats, Params, ALL_OPERATOR_NAMES};

fn synthetic(w: usize, h: usize) -> RadianceImage {
    let mut img = RadianceImage::new(w, h);
    img.meta.units = Units::AbsoluteCdM2;
    img.rgb.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, p) in row.iter_mut().enumerate() {
            // Log-uniform luminance over ~7 decades with coloured variation, a bright window.
            let u = ((x * 7919 + y * 104_729) % 10_007) as f32 / 10_007.0;
            let l = 10f32.powf(-2.0 + 5.0 * u) * if x < w / 5 { 100.0 } else { 1.0 };
            *p = [l, l * (0.6 + 0.4 * u), l * (1.0 - 0.5 * u)];
        }
    });
    // A variance channel, as tonemeter's renders carry (5 % relative standard error).
    img.variance = Some(
        img.rgb
            .iter()
            .map(|&c| (0.05 * tonemeter::color::luminance(c)).powi(2))
            .collect(),
    );
    img.emitter_fraction = Some(
        (0..w * h)
            .map(|i| if i % 997 == 0 { 1.0 } else { 0.0 })
            .collect(),
    );
    img
}

/// The floor: read RGB, write RGB (×0.5, so the pass cannot be elided), in the operators'
/// task size and through the same runtime dispatch (pulp) to the widest vector ISA, so an
/// operator's ratio measures its own work, not a slower floor.
fn stream_floor(src: &[[f32; 3]], dst: &mut [[f32; 3]]) {
    let arch = pulp::Arch::new();
    dst.par_chunks_mut(16 * 1024)
        .zip(src.par_chunks(16 * 1024))
        .for_each(|(dst, src)| arch.dispatch(HalveTask { src, dst }));
}

/// One task of the floor. A named `WithSimd` with an `#[inline(always)]` body, as the
/// kernels use: a closure handed to `dispatch` can stay out of line and then runs at the
/// baseline ISA.
struct HalveTask<'a> {
    src: &'a [[f32; 3]],
    dst: &'a mut [[f32; 3]],
}

impl pulp::WithSimd for HalveTask<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for (d, s) in self
            .dst
            .as_flattened_mut()
            .iter_mut()
            .zip(self.src.as_flattened())
        {
            *d = s * 0.5;
        }
    }
}

/// Best of `reps` timed runs after one warm-up: the machine is shared, and the minimum
/// is the run least disturbed by other work (a mean moved by up to 2× run to run).
fn time_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    f();
    (0..reps)
        .map(|_| time_ms_once(&mut f))
        .fold(f64::INFINITY, f64::min)
}

/// `f` and the floor alternately, `reps` times each: (best ms of `f`, best ms of the
/// floor). A burst of other tenants' work then slows both sides of a ratio alike; with
/// the floor measured once up front, the rows' floors of one run ranged 9.6–13.4 ms.
fn time_against_floor(mut f: impl FnMut(), mut floor: impl FnMut(), reps: usize) -> (f64, f64) {
    f();
    floor();
    let (mut best_f, mut best_floor) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..reps {
        best_f = best_f.min(time_ms_once(&mut f));
        best_floor = best_floor.min(time_ms_once(&mut floor));
    }
    (best_f, best_floor)
}

fn time_ms_once(f: &mut impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

fn bench(c: &mut Criterion) {
    let (w, h) = (3840, 2160);
    let mpix = (w * h) as f64 / 1e6;
    let img = synthetic(w, h);
    let display = Display::default();
    let mut dst = vec![[0.0f32; 3]; w * h];
    let floor_ms = time_ms(|| stream_floor(&img.rgb, &mut dst), 9);
    let (stats_ms, stats_floor_ms) = time_against_floor(
        || drop(black_box(ImageStats::from_image(&img).unwrap())),
        || stream_floor(&img.rgb, &mut dst),
        5,
    );
    let stats = ImageStats::from_image(&img)
        .unwrap()
        .with_diffusors(&[100.0, 300.0, 1000.0]);
    println!(
        "tonemap bench {w}×{h} ({mpix:.2} MP), {} threads; each ratio is to the floor measured alternately with that row",
        rayon::current_num_threads()
    );
    println!(
        "  streaming floor         {floor_ms:8.1} ms  {:6.2} ms/MP",
        floor_ms / mpix
    );
    println!(
        "  stats (once)            {stats_ms:8.1} ms  {:6.2} ms/MP  ×{:.1} floor ({stats_floor_ms:.1} ms)",
        stats_ms / mpix,
        stats_ms / stats_floor_ms
    );
    let mut total = 0.0;
    let mut total_floor = 0.0;
    let mut out = Vec::new();
    for name in ALL_OPERATOR_NAMES {
        let p = by_name(name, &Params::default())
            .unwrap()
            .prepare(&stats, &display)
            .unwrap();
        let (ms, row_floor_ms) = time_against_floor(
            || drop(black_box(p.apply_into(&img, &mut out).unwrap())),
            || stream_floor(&img.rgb, &mut dst),
            7,
        );
        total += ms;
        total_floor += row_floor_ms;
        println!(
            "  {name:24}{ms:8.1} ms  {:6.2} ms/MP  ×{:.1} floor ({row_floor_ms:.1} ms)",
            ms / mpix,
            ms / row_floor_ms
        );
    }
    let n_ops = ALL_OPERATOR_NAMES.len() as f64;
    println!(
        "  all operators           {total:8.1} ms  {:6.2} ms/MP  ×{:.1} floor (+ stats {stats_ms:.1} ms = {:.1} ms)",
        total / mpix,
        total / (total_floor / n_ops),
        total + stats_ms
    );

    let mut g = c.benchmark_group("tonemap_4k");
    g.sample_size(10);
    g.bench_function("stats", |b| {
        b.iter(|| black_box(ImageStats::from_image(&img).unwrap()))
    });
    g.bench_function("streaming_floor", |b| {
        b.iter(|| stream_floor(&img.rgb, &mut dst))
    });
    for name in ALL_OPERATOR_NAMES {
        let p = by_name(name, &Params::default())
            .unwrap()
            .prepare(&stats, &display)
            .unwrap();
        g.bench_function(*name, |b| {
            b.iter(|| black_box(p.apply_into(&img, &mut out).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
