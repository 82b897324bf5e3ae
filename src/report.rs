//! The JSON render report. Scripts read it, so these field names are stable (documented in
//! the README): `spp`, `seed`, `threads`, `resolution`, `timing_s`, `rays`,
//! `image.luminance_cd_m2`, `diffusors`, `median_illuminance_lux`, `warnings`, `tonemap`.

use serde::Serialize;
use std::collections::BTreeMap;

use crate::image::{DiffusorReading, LuminanceStats};
use crate::render::{RenderOutput, RenderSettings};

/// Timings in seconds.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Scene loading (parsing, textures).
    pub load: f64,
    /// BVH build.
    pub build: f64,
    /// The render pass (image and diffusors together).
    pub render: f64,
    /// Thread time the diffusors took inside the pass, divided by the thread count (their
    /// share of the pass wall time).
    pub diffusors: f64,
    /// Everything including output.
    pub total: f64,
}

/// Ray counts.
#[derive(Debug, Clone, Serialize)]
pub struct Rays {
    /// Closest-hit plus shadow rays.
    pub total: u64,
    /// Rays per second of render-pass wall time.
    pub per_s: f64,
}

/// Image statistics.
#[derive(Debug, Clone, Serialize)]
pub struct ImageSection {
    /// Luminance statistics in cd/m².
    pub luminance_cd_m2: LuminanceStats,
    /// Units of the pixel values.
    pub units: String,
}

/// The report.
#[derive(Debug, Clone, Serialize)]
pub struct RenderReport {
    /// tonemeter version.
    pub tonemeter: String,
    /// Scene file.
    pub scene: String,
    /// Camera used.
    pub camera: String,
    /// Integrator (path, debug, normals).
    pub integrator: String,
    /// Samples per pixel.
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// Worker threads.
    pub threads: usize,
    /// [width, height] in pixels.
    pub resolution: [u32; 2],
    /// Maximum path depth.
    pub max_depth: u32,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Embree runtime version (40400 = 4.4.0).
    pub embree_version: i64,
    /// Timings, s.
    pub timing_s: Timing,
    /// Rays.
    pub rays: Rays,
    /// Image statistics.
    pub image: ImageSection,
    /// Diffusor readings.
    pub diffusors: Vec<DiffusorReading>,
    /// Median diffusor illuminance, lux (null without diffusors).
    pub median_illuminance_lux: Option<f64>,
    /// Non-fatal problems.
    pub warnings: Vec<String>,
    /// Number of warnings.
    pub warning_count: usize,
    /// Per tone mapping operator: parameters and derived values.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub tonemap: BTreeMap<String, serde_json::Value>,
}

impl RenderReport {
    /// Build the report of a finished render; `load_s` and `total_s` come from the caller.
    pub fn new(
        scene: &str,
        triangles: usize,
        settings: &RenderSettings,
        out: &RenderOutput,
        load_s: f64,
        total_s: f64,
        load_warnings: &[String],
    ) -> Self {
        let warnings: Vec<String> = load_warnings.iter().chain(&out.warnings).cloned().collect();
        let s = &out.stats;
        RenderReport {
            tonemeter: env!("CARGO_PKG_VERSION").into(),
            scene: scene.into(),
            camera: s.camera.clone(),
            integrator: format!("{:?}", settings.integrator).to_lowercase(),
            spp: settings.spp,
            seed: settings.seed,
            threads: s.threads,
            resolution: [settings.width, settings.height],
            max_depth: settings.max_depth,
            triangles,
            embree_version: s.embree_version,
            timing_s: Timing {
                load: load_s,
                build: s.build_s,
                render: s.render_s,
                diffusors: s.diffusor_thread_s / s.threads.max(1) as f64,
                total: total_s,
            },
            rays: Rays {
                total: s.rays,
                per_s: if s.render_s > 0.0 {
                    s.rays as f64 / s.render_s
                } else {
                    0.0
                },
            },
            image: ImageSection {
                luminance_cd_m2: LuminanceStats::compute(&out.image.luminance()),
                units: format!("{:?}", out.image.meta.units),
            },
            median_illuminance_lux: crate::meter::median_illuminance_lux(&out.diffusors),
            diffusors: out.diffusors.clone(),
            warning_count: warnings.len(),
            warnings,
            tonemap: BTreeMap::new(),
        }
    }
}
