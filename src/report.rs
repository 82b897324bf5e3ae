//! The JSON render report. Scripts read it, so these field names are stable (documented in
//! the README): `spp`, `seed`, `threads`, `resolution`, `timing_s`, `rays`,
//! `image.luminance_cd_m2`, `diffusors`, `median_illuminance_lux`, `lights`, `grids`,
//! `diffusor_rel_error`, `throughput`, `warnings`, `tonemap`.

use serde::Serialize;
use std::collections::BTreeMap;

use crate::image::{DiffusorReading, LuminanceStats};
use crate::render::{RelErrorCheck, RenderOutput, RenderSettings};
use crate::uniformity::GridSummary;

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

/// How fast the image and the diffusors took their samples, per second of thread time (the
/// time each spent on its own work items, summed over threads).
#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    /// Camera samples taken (pixels × spp).
    pub pixel_samples: u64,
    /// Hemisphere samples taken by the diffusors and sensor points.
    pub diffusor_samples: u64,
    /// Camera samples per thread-second on image tiles.
    pub image_samples_per_thread_s: f64,
    /// Diffusor samples per thread-second on diffusors (null without diffusors).
    pub diffusor_samples_per_thread_s: Option<f64>,
    /// The diffusors' rate over the image's (null without diffusors).
    pub diffusor_over_image: Option<f64>,
}

/// One sensor grid or point file: its layout and its summary.
#[derive(Debug, Clone, Serialize)]
pub struct GridReport {
    /// The set's name.
    pub name: String,
    /// `grid` or `points` (a point file).
    pub kind: &'static str,
    /// Cells along u and v (grids).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub counts: Option<[u32; 2]>,
    /// Distance between points along u and v, metres (grids).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<[f32; 2]>,
    /// The most samples each point was given.
    pub samples_per_point: u32,
    /// How the standard errors are obtained.
    pub std_error_method: &'static str,
    /// The figures, with standard errors.
    #[serde(flatten)]
    pub summary: GridSummary,
}

/// The worst diffusor or sensor point against the target relative error.
#[derive(Debug, Clone, Serialize)]
pub struct RelErrorWorst {
    /// Its name.
    pub name: String,
    /// Its relative standard error (null for a zero reading).
    pub rel_error: Option<f64>,
    /// Its reading, lux.
    pub illuminance_lux: f64,
    /// Its standard error, lux.
    pub std_error_lux: f64,
    /// Samples it took.
    pub samples: u64,
}

/// `--diffusor-rel-error` against what was reached.
#[derive(Debug, Clone, Serialize)]
pub struct RelErrorSection {
    /// The target relative standard error.
    pub target: f64,
    /// Diffusors and sensor points metered.
    pub checked: usize,
    /// How many ended above the target.
    pub unreached: usize,
    /// The worst of those (null when all reached it).
    pub worst: Option<RelErrorWorst>,
}

impl From<&RelErrorCheck> for RelErrorSection {
    fn from(c: &RelErrorCheck) -> Self {
        RelErrorSection {
            target: c.target,
            checked: c.checked,
            unreached: c.unreached,
            worst: c.worst.as_ref().map(|(r, rel)| RelErrorWorst {
                name: r.name.clone(),
                rel_error: rel.is_finite().then_some(*rel),
                illuminance_lux: r.illuminance_lux,
                std_error_lux: r.std_error_lux,
                samples: r.samples,
            }),
        }
    }
}

/// How [`GridReport::std_error_method`] describes the standard errors.
pub const GRID_STD_ERROR_METHOD: &str = "delta method from the points' standard errors (points independent); E_min and E_max: the standard error of the point that read them";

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
    /// How next-event estimates chose their light (`contribution`, `power`).
    pub light_selection: String,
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
    /// The scene's lights with their luminous flux (see [`lights`]).
    pub lights: Vec<LightReport>,
    /// Per sensor grid and point file: E_min, E_mean, E_max, U0, E_min/E_max.
    pub grids: Vec<GridReport>,
    /// With `--diffusor-rel-error`: how many diffusors and sensor points missed it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusor_rel_error: Option<RelErrorSection>,
    /// With path guiding: the training passes' cost and the guide's size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guiding: Option<crate::render::GuidingStats>,
    /// Samples per second of the image and of the diffusors.
    pub throughput: Throughput,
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
            light_selection: settings.light_selection.name().into(),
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
            grids: out
                .sensor_sets
                .iter()
                .filter_map(|set| {
                    Some(GridReport {
                        name: set.name.clone(),
                        kind: if set.grid.is_some() { "grid" } else { "points" },
                        counts: set.grid.as_ref().map(|g| g.counts),
                        spacing_m: set.grid.as_ref().map(|g| g.step_m),
                        samples_per_point: set.samples_per_point,
                        std_error_method: GRID_STD_ERROR_METHOD,
                        summary: crate::uniformity::summarise(&set.readings)?,
                    })
                })
                .collect(),
            diffusor_rel_error: out.rel_error.as_ref().map(RelErrorSection::from),
            guiding: s.guiding.clone(),
            throughput: {
                let rate = |n: u64, t: f64| if t > 0.0 { n as f64 / t } else { 0.0 };
                let image = rate(s.pixel_samples, s.tile_thread_s);
                let diffusors =
                    (s.diffusor_samples > 0).then(|| rate(s.diffusor_samples, s.diffusor_thread_s));
                Throughput {
                    pixel_samples: s.pixel_samples,
                    diffusor_samples: s.diffusor_samples,
                    image_samples_per_thread_s: image,
                    diffusor_samples_per_thread_s: diffusors,
                    diffusor_over_image: diffusors.filter(|_| image > 0.0).map(|d| d / image),
                }
            },
            diffusors: out.diffusors.clone(),
            lights: Vec::new(),
            warning_count: warnings.len(),
            warnings,
            tonemap: BTreeMap::new(),
        }
    }
}

/// One light of the scene in the report.
#[derive(Debug, Clone, Serialize)]
pub struct LightReport {
    /// Name (the light's, or the emitting mesh's).
    pub name: String,
    /// `point`, `spot`, `directional`, `sun`, `sky` or `emissive` (a mesh with an emissive
    /// material); a photometric light has the type it was attached to.
    #[serde(rename = "type")]
    pub kind: String,
    /// The photometric file (IES or EULUMDAT), or the sky's environment map, for lights
    /// that follow one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The file's format, e.g. `IES LM-63-2002` or `OpenEXR`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub format: Option<String>,
    /// Luminous flux emitted, lm: 4π·I for a point light, the cone's flux for a spot, the
    /// table's integral for a photometric light, π·L·A per emitting side for an emissive
    /// mesh (its emission factor; a texture lowers it). `null` for distant lights.
    pub luminous_flux_lm: Option<f64>,
    /// For directional lights and the sky: the illuminance on an unoccluded horizontal
    /// surface facing up (+Y), lux.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizontal_illuminance_lux: Option<f64>,
    /// For the sun: where it is and what it gives.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub sun: Option<SunReport>,
    /// For the sky: how its light samples are drawn, `cosine` (about the receiver's normal)
    /// or `luminance` (∝ the sky's luminance; a CIE sky's mixed with a share by the cosine).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampling: Option<&'static str>,
}

/// The sun's entry in the report's `lights` (world axes +Y up, −Z north, +X east).
#[derive(Debug, Clone, Serialize)]
pub struct SunReport {
    /// Unit direction the sunlight travels in (from the sun).
    pub direction: [f32; 3],
    /// Elevation above the horizon, degrees.
    pub elevation_deg: f64,
    /// Azimuth clockwise from north (−Z), degrees.
    pub azimuth_deg: f64,
    /// Illuminance on a surface facing the sun, lux.
    pub normal_illuminance_lux: f64,
}

/// The report's `lights`: every punctual light, each emissive mesh and the sky, with the
/// luminous flux (or, for distant lights, the horizontal illuminance) they give.
pub fn lights(desc: &crate::scene::SceneDesc) -> Vec<LightReport> {
    use crate::color::luminance;
    use crate::scene::Light;
    use std::f64::consts::PI;
    let y = |c: &[f32; 3]| luminance(*c) as f64;
    let entry = |name: &str, kind: &str, flux: Option<f64>, e_h: Option<f64>| LightReport {
        name: name.to_string(),
        kind: kind.to_string(),
        file: None,
        format: None,
        luminous_flux_lm: flux,
        horizontal_illuminance_lux: e_h,
        sun: None,
        sampling: None,
    };
    let mut out = Vec::new();
    for l in &desc.lights {
        out.push(match l {
            Light::Point {
                name, intensity_cd, ..
            } => entry(name, "point", Some(4.0 * PI * y(intensity_cd)), None),
            Light::Spot {
                name,
                intensity_cd,
                inner_cone_rad,
                outer_cone_rad,
                ..
            } => {
                // ∫ I·a(cos θ)² dΩ with glTF's falloff a, linear in cos θ between the cones.
                let (ci, co) = (
                    (*inner_cone_rad as f64).cos(),
                    (*outer_cone_rad as f64).cos(),
                );
                let solid_angle = 2.0 * PI * (1.0 - ci + (ci - co) / 3.0);
                entry(name, "spot", Some(solid_angle * y(intensity_cd)), None)
            }
            Light::Photometric {
                name,
                scale,
                distribution,
                file,
                attached_to,
                ..
            } => LightReport {
                file: Some(file.display().to_string()),
                format: Some(distribution.format.clone()),
                ..entry(
                    name,
                    attached_to,
                    Some(distribution.flux_lm() * y(scale)),
                    None,
                )
            },
            Light::Directional {
                name,
                direction,
                illuminance_lux,
            } => entry(
                name,
                "directional",
                None,
                Some(y(illuminance_lux) * (-direction.y as f64).max(0.0)),
            ),
            Light::Sun {
                name,
                to_sun,
                normal_illuminance_lux,
            } => {
                let angles = crate::scene::sun_position::SunAngles::of_direction(to_sun.to_array());
                LightReport {
                    sun: Some(SunReport {
                        direction: (-*to_sun).to_array(),
                        elevation_deg: angles.elevation_deg,
                        azimuth_deg: angles.azimuth_deg,
                        normal_illuminance_lux: y(normal_illuminance_lux),
                    }),
                    ..entry(
                        name,
                        "sun",
                        None,
                        Some(y(normal_illuminance_lux) * (to_sun.y as f64).max(0.0)),
                    )
                }
            }
        });
    }
    for m in &desc.meshes {
        let mat = &desc.materials[m.material];
        if !mat.is_emissive() {
            continue;
        }
        let area: f64 = m
            .indices
            .iter()
            .map(|t| {
                let p = t.map(|i| m.positions[i as usize].as_dvec3());
                0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
            })
            .sum();
        let sides = if mat.double_sided { 2.0 } else { 1.0 };
        out.push(entry(
            &m.name,
            "emissive",
            Some(PI * y(&mat.emission_cd_m2) * area * sides),
            None,
        ));
    }
    if let Some(s) = desc.sky_cd_m2.filter(|s| luminance(*s) > 0.0) {
        let e = desc.sky_model.horizontal_illuminance(luminance(s)) as f64;
        let sampling = crate::render::sky_sampling::SkySampling::of(desc.sky_model);
        out.push(LightReport {
            sampling: Some(sampling.name()),
            ..entry("sky", "sky", None, Some(e))
        });
    }
    if let Some(m) = &desc.sky_map {
        out.push(LightReport {
            file: Some(m.file.display().to_string()),
            format: Some(m.format.to_string()),
            sampling: Some("luminance"),
            ..entry("sky", "sky", None, Some(m.horizontal_illuminance_lux()))
        });
    }
    out
}
