//! What a render is asked to do: [`RenderSettings`], their defaults, the scene's hints
//! folded in ([`RenderSettings::resolve`]), and their validation.

use crate::scene::SceneDesc;

/// Which estimator to run per camera sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntegratorKind {
    /// The path tracer (absolute photometric radiance).
    Path,
    /// Debug: albedo shaded by |cos| between view and normal (checks materials, textures).
    Debug,
    /// Debug: shading normals mapped to [0, 1]³.
    Normals,
    /// Illuminance image: each pixel the irradiance (lux) on the camera-facing side of the
    /// first surface its rays hit, with the diffusors' estimator.
    Illuminance,
}

impl IntegratorKind {
    /// Whether the estimator measures light (and so needs lights, and meters diffusors).
    pub fn measures_light(self) -> bool {
        matches!(self, IntegratorKind::Path | IntegratorKind::Illuminance)
    }
}

/// What to render and how.
#[derive(Debug, Clone)]
pub struct RenderSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every random stream.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Maximum path length in segments.
    pub max_depth: u32,
    /// Depth at which Russian roulette starts.
    pub rr_depth: u32,
    /// Camera name (None = the first).
    pub camera: Option<String>,
    /// Estimator.
    pub integrator: IntegratorKind,
    /// Samples per diffusor.
    pub diffusor_spp: u32,
    /// Optional target relative standard error per diffusor and sensor point.
    pub diffusor_rel_error: Option<f64>,
    /// Most samples per point of a sensor grid or point file.
    pub sensor_spp: u32,
    /// Most samples over all sensor points together (None: as many as the image's camera
    /// samples, width × height × spp, or [`DEFAULT_SENSOR_SHARE`] per point if that is
    /// more); each point gets at most this divided by their count.
    pub sensor_budget: Option<u64>,
    /// Place an N×N grid of diffusors at the first camera hits.
    pub auto_diffusors: Option<u32>,
    /// How next-event estimates choose their light.
    pub light_selection: super::LightSelection,
    /// Path guiding: learn where light arrives from in training passes, then sample a mix
    /// of that guide and the BSDF at diffuse and rough vertices ([`super::guiding`]).
    pub guiding: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            spp: 64,
            seed: 0,
            threads: 0,
            width: 512,
            height: 384,
            max_depth: 16,
            rr_depth: 6,
            camera: None,
            integrator: IntegratorKind::Path,
            diffusor_spp: 8192,
            diffusor_rel_error: None,
            sensor_spp: 1024,
            sensor_budget: None,
            auto_diffusors: None,
            light_selection: super::LightSelection::default(),
            guiding: DEFAULT_GUIDING,
        }
    }
}

/// The settings a caller chooses for one scene, each of which would otherwise come from the
/// scene's hints or the defaults (the `tonemeter render` flags of the same names).
#[derive(Debug, Clone, Default)]
pub struct RenderOverrides {
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Seed of every random stream.
    pub seed: Option<u64>,
    /// Image size (width, height) in pixels.
    pub resolution: Option<(u32, u32)>,
    /// Maximum path length in segments.
    pub max_depth: Option<u32>,
    /// Camera name.
    pub camera: Option<String>,
}

impl RenderSettings {
    /// The settings for rendering `desc`, as `tonemeter render` chooses them: each value of
    /// `overrides` where it is given, else the scene's hint (sidecar or glTF extras), else
    /// the default of [`RenderSettings::default`]. Without a resolution the image is the
    /// default width at the camera's aspect ratio (4:3 when the camera has none). The other
    /// fields are the defaults; set them on the result.
    pub fn resolve(desc: &SceneDesc, overrides: &RenderOverrides) -> RenderSettings {
        let default = RenderSettings::default();
        let hints = &desc.hints;
        let aspect = desc
            .camera(overrides.camera.as_deref())
            .and_then(|c| c.aspect_ratio)
            .filter(|a| a.is_finite() && *a > 0.0)
            .unwrap_or(4.0 / 3.0);
        let (width, height) = overrides.resolution.or(hints.resolution).unwrap_or((
            default.width,
            (default.width as f32 / aspect).round().max(1.0) as u32,
        ));
        RenderSettings {
            spp: overrides.spp.or(hints.spp).unwrap_or(default.spp),
            seed: overrides.seed.or(hints.seed).unwrap_or(default.seed),
            width,
            height,
            max_depth: overrides
                .max_depth
                .or(hints.max_depth)
                .unwrap_or(default.max_depth),
            camera: overrides.camera.clone(),
            ..default
        }
    }

    /// An error naming the first setting that cannot be rendered.
    pub(crate) fn check(&self) -> crate::Result<()> {
        if self.spp == 0 || self.width == 0 || self.height == 0 {
            return Err(crate::Error::Config(format!(
                "spp ({}) and resolution ({}x{}) must be at least 1",
                self.spp, self.width, self.height
            )));
        }
        if self.max_depth == 0 {
            return Err(crate::Error::Config(
                "--max-depth must be at least 1".into(),
            ));
        }
        if let Some(r) = self.diffusor_rel_error {
            if !(r > 0.0 && r.is_finite()) {
                return Err(crate::Error::Config(format!(
                    "--diffusor-rel-error must be a positive number, got {r}"
                )));
            }
        }
        if self.sensor_spp == 0 || self.sensor_budget == Some(0) {
            return Err(crate::Error::Config(
                "--sensor-spp and --sensor-budget must be at least 1".into(),
            ));
        }
        Ok(())
    }

    /// Samples per sensor point for `points` points: [`Self::sensor_spp`], or less where
    /// the total budget would be exceeded; an error when that leaves fewer than
    /// [`MIN_SENSOR_SAMPLES`] per point.
    pub fn sensor_samples(&self, points: usize) -> crate::Result<u32> {
        if points == 0 {
            return Ok(self.sensor_spp);
        }
        let total = self.sensor_budget.unwrap_or(
            (u64::from(self.width) * u64::from(self.height) * u64::from(self.spp))
                .max(points as u64 * u64::from(DEFAULT_SENSOR_SHARE)),
        );
        let share = total / points as u64;
        if share < u64::from(MIN_SENSOR_SAMPLES) {
            return Err(crate::Error::Config(format!(
                "a sensor budget of {total} samples leaves {share} per point for {points} sensor points, fewer than {MIN_SENSOR_SAMPLES}; raise --sensor-budget or use fewer points"
            )));
        }
        Ok(self.sensor_spp.min(share.min(u64::from(u32::MAX)) as u32))
    }
}

/// Whether renders guide unless told otherwise.
pub const DEFAULT_GUIDING: bool = false;

/// Samples per sensor point the default total budget allows at least (so that a small
/// preview render with a fine grid still meters it).
pub const DEFAULT_SENSOR_SHARE: u32 = 64;

/// Fewest samples a sensor point may be given (below this its standard error means little).
pub const MIN_SENSOR_SAMPLES: u32 = 16;
