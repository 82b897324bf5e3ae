//! The camera's film: the image cut into tiles (the pass's work items), the samples of a
//! tile's pixels traced and accumulated, and the finished tiles assembled into the image
//! (radiance, variance of each pixel's mean luminance and of each channel's mean, emitter
//! fraction).

use crate::accel::RayQuery;
use crate::image::RadianceImage;
use crate::render::batch::{Batch, BATCH};
use crate::render::camera::PinholeCamera;
use crate::render::path::PathIntegrator;
use crate::render::sampler::{Sampler, Stream};
use crate::render::settings::{IntegratorKind, RenderSettings};
use crate::render::vertex::PathSample;

use super::sums::ElementSums;

/// Tile edge in pixels: small enough to balance 2 threads on small images, large enough
/// that per-tile overhead vanishes.
pub(crate) const TILE: u32 = 16;

/// One finished pixel.
pub(crate) struct PixelOut {
    rgb: [f32; 3],
    variance: f32,
    channel_variance: [f32; 3],
    emitter: f32,
}

/// A rendered tile: its pixels' sums in row-major order, and the rays traced.
pub(crate) struct TileOut {
    pub pixels: Vec<ElementSums>,
    /// Rays traced.
    pub rays: u64,
}

/// The film of one render: the tile grid, and the image as tiles are added.
pub(crate) struct Film {
    width: u32,
    height: u32,
    tiles_x: u32,
    image: RadianceImage,
    variance: Vec<f32>,
    channel_variance: Vec<[f32; 3]>,
    emitter: Vec<f32>,
}

impl Film {
    /// An empty film of `width × height` pixels.
    pub(crate) fn new(width: u32, height: u32) -> Film {
        let image = RadianceImage::new(width as usize, height as usize);
        let n = image.rgb.len();
        Film {
            width,
            height,
            tiles_x: width.div_ceil(TILE),
            image,
            variance: vec![0.0; n],
            channel_variance: vec![[0.0; 3]; n],
            emitter: vec![0.0; n],
        }
    }

    /// The number of tiles (the film's work items are `0..tile_count()`).
    pub(crate) fn tile_count(&self) -> usize {
        (self.tiles_x * self.height.div_ceil(TILE)) as usize
    }

    /// The pixel rectangle of tile `index`: (x0, y0, x1, y1), ends exclusive.
    fn tile_rect(&self, index: usize) -> (u32, u32, u32, u32) {
        let (tx, ty) = (index as u32 % self.tiles_x, index as u32 / self.tiles_x);
        let (x0, y0) = (tx * TILE, ty * TILE);
        (
            x0,
            y0,
            (x0 + TILE).min(self.width),
            (y0 + TILE).min(self.height),
        )
    }

    /// Trace the samples `samples` (a range of `0..s.spp`) of every pixel of tile `index`
    /// with `s.integrator` and sum them. Sample j of pixel p always draws from the stream
    /// `(seed, p, j)`, so the tile is the same whoever renders it, in whatever shares.
    pub(crate) fn render_tile<Q: RayQuery>(
        &self,
        index: usize,
        integ: &PathIntegrator<Q>,
        cam: &PinholeCamera,
        s: &RenderSettings,
        samples: std::ops::Range<u32>,
    ) -> TileOut {
        let (x0, y0, x1, y1) = self.tile_rect(index);
        let n_pixels = ((x1 - x0) * (y1 - y0)) as usize;
        let mut pixels = Vec::with_capacity(n_pixels);
        let mut rays = 0u64;
        let origin = cam.origin();
        let first_sample = samples.start as u64;
        let spp = samples.len() as u64;
        if spp == 0 {
            pixels.resize(n_pixels, ElementSums::default());
            return TileOut { pixels, rays };
        }
        let tile_w = (x1 - x0) as u64;
        let n_samples = tile_w * (y1 - y0) as u64 * spp;
        let pixel_of = |j: u64| {
            let (x, y) = (
                x0 + (j / spp % tile_w) as u32,
                y0 + (j / spp / tile_w) as u32,
            );
            (x, y, y as u64 * s.width as u64 + x as u64)
        };
        let camera_start = |j: u64| {
            let (x, y, pixel_index) = pixel_of(j);
            let mut sampler =
                Sampler::new(s.seed, Stream::Pixel(pixel_index), first_sample + j % spp);
            let (jx, jy) = sampler.next_2d();
            (cam.direction(x as f32 + jx, y as f32 + jy), sampler)
        };
        // Samples in (pixel, sample index) order; a pixel is done when its last sample
        // has been added, whatever batch it came in.
        let mut pixel = ElementSums::default();
        let mut add = |ps: &PathSample, j: u64| {
            rays += ps.rays as u64;
            pixel.add_path_sample(ps);
            if j % spp == spp - 1 {
                pixels.push(std::mem::take(&mut pixel));
            }
        };
        if s.integrator == IntegratorKind::Path {
            let (mut starts, mut out) = (Vec::with_capacity(BATCH), Vec::with_capacity(BATCH));
            let mut batch = Batch::default();
            for first in (0..n_samples).step_by(BATCH) {
                let last = (first + BATCH as u64).min(n_samples);
                starts.extend((first..last).map(camera_start));
                batch.camera(integ, origin, &mut starts, &mut out);
                for (ps, j) in out.iter().zip(first..last) {
                    add(ps, j);
                }
            }
        } else if s.integrator == IntegratorKind::Illuminance {
            // One path at a time: an illuminance image is a study, not a speed-critical
            // render, and the reference estimator is the diffusors' own.
            for j in 0..n_samples {
                let (dir, mut sampler) = camera_start(j);
                add(&integ.illuminance_sample(origin, dir, &mut sampler), j);
            }
        } else {
            for j in 0..n_samples {
                let (dir, _) = camera_start(j);
                add(&integ.debug_sample(s.integrator, origin, dir), j);
            }
        }
        TileOut { pixels, rays }
    }

    /// The indices (`y · width + x`) of the pixels of tile `index`, in row-major order.
    pub(crate) fn tile_pixels(&self, index: usize) -> impl Iterator<Item = usize> {
        let (x0, y0, x1, y1) = self.tile_rect(index);
        let width = self.width as usize;
        (y0..y1).flat_map(move |y| (x0..x1).map(move |x| y as usize * width + x as usize))
    }

    /// Put the pixels of tile `index` (from [`Self::render_tile`]) into the image.
    pub(crate) fn add_tile(&mut self, index: usize, pixels: Vec<PixelOut>) {
        let (x0, y0, x1, _) = self.tile_rect(index);
        let tw = x1 - x0;
        for (k, px) in pixels.into_iter().enumerate() {
            let (x, y) = (x0 + k as u32 % tw, y0 + k as u32 / tw);
            let i = (y * self.width + x) as usize;
            self.image.rgb[i] = px.rgb;
            self.variance[i] = px.variance;
            self.channel_variance[i] = px.channel_variance;
            self.emitter[i] = px.emitter;
        }
    }

    /// The image, with its variance and emitter-fraction channels (metadata left empty).
    pub(crate) fn into_image(self) -> RadianceImage {
        let mut image = self.image;
        image.emitter_fraction = Some(self.emitter);
        image.variance = Some(self.variance);
        image.channel_variance = Some(self.channel_variance);
        image
    }
}

impl ElementSums {
    /// Add a camera sample (a non-finite one is counted, not summed).
    fn add_path_sample(&mut self, ps: &PathSample) {
        if self.radiance.add(ps.radiance) {
            self.emitter_hits += ps.first_hit_emissive as u64;
        } else {
            self.nonfinite += 1;
        }
    }
}

/// A pixel's mean, variances of the mean and emitter fraction from its sums over all its
/// `spp` samples. The variances are about the pixel as stored (its f32 mean and that
/// mean's luminance). A pure function of the sums, so a pixel merged from shards is
/// finished to the same bits as one rendered whole.
pub(crate) fn finish_pixel(sums: &ElementSums, spp: u32) -> PixelOut {
    let mean = sums.radiance.mean();
    let rgb = [mean[0] as f32, mean[1] as f32, mean[2] as f32];
    let y = crate::color::luminance(rgb) as f64;
    let channel_variance = sums
        .radiance
        .channel_variance_of_mean(rgb.map(f64::from))
        .map(|v| v as f32);
    PixelOut {
        rgb,
        variance: sums.radiance.variance_of_mean(y) as f32,
        channel_variance,
        emitter: sums.emitter_hits as f32 / spp as f32,
    }
}
