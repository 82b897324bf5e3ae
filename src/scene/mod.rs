//! Scene description: plain data loaded from glTF, OBJ/MTL and TOML sidecars.
//!
//! Nothing here knows about Embree or rendering (pbrt-v4's scene entities are likewise
//! separate from the built objects). All geometry is in world space, in metres; all
//! radiometric quantities are photometric and absolute: emission and sky in cd/m² per
//! linear Rec.709 channel, point/spot intensity in candela, directional illuminance in lux.

use glam::{Affine2, Mat4, Vec2, Vec3};
use std::path::{Path, PathBuf};

mod advice;
pub mod cie_sky;
pub mod emission;
pub mod envmap;
mod files;
pub mod gltf;
mod images;
mod names;
pub mod obj;
mod obj_check;
pub mod photometry;
pub mod sensors;
pub mod sidecar;
mod sniff;
pub mod sun;
pub mod sun_position;
mod triangles;

pub use sensors::{GridCells, GridLayout, GridSpec, SensorSet};

/// A triangle mesh in world space with one material.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Name for messages (glTF mesh/node name or OBJ object name).
    pub name: String,
    /// World-space vertex positions in metres.
    pub positions: Vec<Vec3>,
    /// Optional per-vertex shading normals (world space, unit length). `None` = flat shading.
    pub normals: Option<Vec<Vec3>>,
    /// Optional per-vertex texture coordinates (glTF convention: origin top-left).
    pub uvs: Option<Vec<Vec2>>,
    /// Optional per-vertex linear RGBA colours (glTF `COLOR_0`; alpha 1 for RGB): they
    /// multiply the base colour, and the alpha the coverage.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Optional per-vertex tangents for normal mapping (world space, unit length; `w` = ±1
    /// is the handedness: bitangent = w · normal × tangent). Only meshes whose material has
    /// a normal texture carry them (from glTF `TANGENT`, else generated with MikkTSpace).
    pub tangents: Option<Vec<[f32; 4]>>,
    /// Triangles as vertex indices (all checked `< positions.len()` by the loader).
    pub indices: Vec<[u32; 3]>,
    /// Index into [`SceneDesc::materials`].
    pub material: usize,
}

/// A material as its file defines it: glTF 2.0's metallic-roughness model (Appendix B of the
/// specification, with `KHR_materials_specular`, `KHR_materials_ior` and
/// `KHR_materials_transmission`) or MTL's `Kd`/`Ks`/`Ns`. `render::bsdf` turns it into the
/// reflection model at each hit.
#[derive(Debug, Clone)]
pub struct Material {
    /// Name for messages.
    pub name: String,
    /// Linear base colour (albedo) factor.
    pub base_color: [f32; 3],
    /// Base colour texture (sRGB-encoded), multiplied with `base_color`.
    pub base_color_texture: Option<TextureRef>,
    /// glTF metallic factor in [0, 1].
    pub metallic: f32,
    /// glTF perceptual roughness in [0, 1] (GGX alpha = roughness²).
    pub roughness: f32,
    /// glTF `metallicRoughnessTexture` (linear; G = roughness, B = metallic), multiplied
    /// with the factors.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// The specular layer.
    pub specular: Specular,
    /// `KHR_materials_specular` `specularTexture` (linear; A = strength), multiplied with
    /// the specular factor.
    pub specular_texture: Option<TextureRef>,
    /// `KHR_materials_specular` `specularColorTexture` (sRGB; RGB = F0 colour), multiplied
    /// with the specular colour factor.
    pub specular_color_texture: Option<TextureRef>,
    /// `KHR_materials_transmission` factor in [0, 1]: the share of the light that enters
    /// the surface (is not reflected by the specular layer) and passes through it, tinted
    /// by the base colour, instead of being reflected diffusely. Zero for an opaque surface.
    pub transmission: f32,
    /// `transmissionTexture` (linear; R = transmission), multiplied with `transmission`.
    pub transmission_texture: Option<TextureRef>,
    /// Whether the transmitting surface is a thin wall (light leaves in the mirrored
    /// direction, unbent), or bounds a volume (`KHR_materials_volume` with a thickness:
    /// light refracts by the index of refraction of `specular`).
    pub thin_walled: bool,
    /// Emitted luminance per channel in cd/m² (glTF emissiveFactor × emissive_strength).
    pub emission_cd_m2: [f32; 3],
    /// Emission texture (sRGB-encoded), multiplied with `emission_cd_m2`.
    pub emission_texture: Option<TextureRef>,
    /// Tangent-space normal texture (linear; RGB = (n + 1)/2), glTF `normalTexture`.
    pub normal_texture: Option<TextureRef>,
    /// `normalTexture.scale`: multiplies the texture normal's X and Y.
    pub normal_scale: f32,
    /// Two-sided emission (glTF `doubleSided`); reflection is always two-sided.
    pub double_sided: bool,
    /// How the alpha coverage (`alpha` × base colour texture alpha × vertex colour alpha)
    /// decides where the surface exists.
    pub alpha_mode: AlphaMode,
    /// Base colour alpha factor.
    pub alpha: f32,
}

/// glTF `alphaMode`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlphaMode {
    /// The surface exists everywhere; alpha is ignored.
    Opaque,
    /// The surface exists where the coverage is at least the cutoff (`alphaCutoff`).
    Mask(f32),
    /// The surface exists with probability equal to the coverage (stochastic
    /// transparency: on average, partial coverage).
    Blend,
}

/// The specular layer of a [`Material`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Specular {
    /// glTF's dielectric layer over the diffuse base. Its Fresnel term at normal incidence is
    /// F0 = min(((ior − 1)/(ior + 1))² · color, 1) · factor and at grazing incidence
    /// F90 = factor; the base receives 1 − max(F). Without extensions: ior 1.5, factor 1,
    /// colour white (F0 = 0.04). `factor` 0 is a pure Lambertian surface.
    Dielectric {
        /// `KHR_materials_ior` index of refraction (≥ 1; 0 stands for infinity, F0 = 1).
        ior: f32,
        /// `KHR_materials_specular` `specularFactor`.
        factor: f32,
        /// `KHR_materials_specular` `specularColorFactor` (linear; may exceed 1).
        color: [f32; 3],
    },
    /// MTL `Ks`: a GGX lobe that reflects `Ks` at every angle (no Fresnel term, as in the
    /// Phong model MTL was written for), added to the Lambertian `Kd`. All zero (or no `Ks`)
    /// is a pure Lambertian surface.
    Constant([f32; 3]),
}

impl Specular {
    /// glTF's default dielectric layer (ior 1.5, F0 = 0.04).
    pub const GLTF_DEFAULT: Specular = Specular::Dielectric {
        ior: 1.5,
        factor: 1.0,
        color: [1.0; 3],
    };

    /// No specular layer: a Lambertian surface.
    pub const NONE: Specular = Specular::Constant([0.0; 3]);
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: [0.8, 0.8, 0.8],
            base_color_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            specular: Specular::GLTF_DEFAULT,
            specular_texture: None,
            specular_color_texture: None,
            transmission: 0.0,
            transmission_texture: None,
            thin_walled: true,
            emission_cd_m2: [0.0; 3],
            emission_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            double_sided: false,
            alpha_mode: AlphaMode::Opaque,
            alpha: 1.0,
        }
    }
}

impl Material {
    /// Whether the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission_cd_m2.iter().any(|&c| c > 0.0)
    }

    /// Every texture the material reads.
    pub fn textures(&self) -> impl Iterator<Item = TextureRef> + '_ {
        [
            self.base_color_texture,
            self.metallic_roughness_texture,
            self.specular_texture,
            self.specular_color_texture,
            self.transmission_texture,
            self.emission_texture,
            self.normal_texture,
        ]
        .into_iter()
        .flatten()
    }
}

/// A reference to a texture as one material slot reads it: the image, the sampler's
/// addressing and filtering, and the UV transform (the UV set is always TEXCOORD_0).
#[derive(Debug, Clone, Copy)]
pub struct TextureRef {
    /// Index into [`SceneDesc::textures`].
    pub texture: usize,
    /// How texel coordinates outside the image and between texels are read.
    pub sampling: TextureSampling,
    /// `KHR_texture_transform`, applied to the UV before the lookup; `None` = identity.
    pub transform: Option<Affine2>,
}

impl TextureRef {
    /// Texture `texture` with glTF's default sampler (repeat, bilinear) and no transform.
    pub fn new(texture: usize) -> Self {
        TextureRef {
            texture,
            sampling: TextureSampling::default(),
            transform: None,
        }
    }
}

/// A glTF sampler as far as it changes a lookup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TextureSampling {
    /// Wrap mode along U (`wrapS`).
    pub wrap_s: Wrap,
    /// Wrap mode along V (`wrapT`).
    pub wrap_t: Wrap,
    /// `magFilter: NEAREST`: the texel under the coordinate instead of the bilinear blend
    /// of the four around it.
    pub nearest: bool,
}

/// A sampler wrap mode (OpenGL's definitions, which glTF uses).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// REPEAT (10497): the texture tiles.
    #[default]
    Repeat,
    /// CLAMP_TO_EDGE (33071): coordinates outside read the edge texels.
    ClampToEdge,
    /// MIRRORED_REPEAT (33648): the texture tiles, every other tile mirrored.
    MirroredRepeat,
}

/// An 8-bit RGBA texture, stored as encoded (sRGB for colour), decoded at lookup.
#[derive(Debug, Clone)]
pub struct Texture {
    /// Name (file or glTF image index) for messages.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Row-major texels, top row first.
    pub rgba8: Vec<[u8; 4]>,
}

/// A punctual light (KHR_lights_punctual or sidecar), in photometric units.
#[derive(Debug, Clone)]
pub enum Light {
    /// Isotropic point light; `intensity_cd` per channel in candela.
    Point {
        /// Name for messages.
        name: String,
        /// World position in metres.
        position: Vec3,
        /// Intensity per channel, cd.
        intensity_cd: [f32; 3],
    },
    /// Spot light with glTF's smooth falloff between inner and outer cone angles.
    Spot {
        /// Name.
        name: String,
        /// World position.
        position: Vec3,
        /// Unit direction the spot points to.
        direction: Vec3,
        /// Intensity per channel on the axis, cd.
        intensity_cd: [f32; 3],
        /// Inner cone angle, radians.
        inner_cone_rad: f32,
        /// Outer cone angle, radians.
        outer_cone_rad: f32,
    },
    /// A point light whose intensity follows a photometric file (IES LM-63 or EULUMDAT):
    /// I(C, γ) × `scale`. Nadir (γ = 0) is along `frame[2]`'s opposite, C0 along `frame[0]`,
    /// C90 along `frame[1]` (the glTF node's local +X, +Y, +Z in world space).
    Photometric {
        /// Name.
        name: String,
        /// World position in metres.
        position: Vec3,
        /// Orthonormal world axes of the luminaire: C0 (local +X), C90 (local +Y) and the
        /// zenith (local +Z; the nadir, γ = 0, is −Z).
        frame: [Vec3; 3],
        /// Per-channel factor on the table's candela: the light's colour with luminance 1,
        /// times the multiplier.
        scale: [f32; 3],
        /// The intensity table.
        distribution: std::sync::Arc<photometry::Distribution>,
        /// The photometric file.
        file: PathBuf,
        /// What the file was attached to: `point` or `spot`.
        attached_to: &'static str,
    },
    /// Directional light; `illuminance_lux` per channel on a surface facing it.
    Directional {
        /// Name.
        name: String,
        /// Unit direction the light travels in (glTF: the node's −Z).
        direction: Vec3,
        /// Illuminance per channel, lux.
        illuminance_lux: [f32; 3],
    },
    /// The sun: a distant disk of angular diameter [`SUN_ANGULAR_DIAMETER_DEG`] and uniform
    /// luminance, so its shadows have penumbrae and mirrors show it.
    Sun {
        /// Name.
        name: String,
        /// Unit direction towards the sun's centre (+Y up, −Z north, +X east).
        to_sun: Vec3,
        /// Illuminance per channel on a surface facing the sun (direct normal), lux.
        normal_illuminance_lux: [f32; 3],
    },
}

/// The sun's mean angular diameter, degrees.
pub const SUN_ANGULAR_DIAMETER_DEG: f64 = 0.533;

/// A perspective pinhole camera.
#[derive(Debug, Clone)]
pub struct Camera {
    /// Name (glTF camera or node name, or the sidecar's).
    pub name: String,
    /// World-from-camera transform (camera looks along its −Z, +Y up, +X right).
    pub world_from_camera: Mat4,
    /// Vertical field of view, radians.
    pub yfov_rad: f32,
    /// Aspect ratio width/height from the file, if given.
    pub aspect_ratio: Option<f32>,
}

/// Where a diffusor was placed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DiffusorSource {
    /// glTF node extras.
    Gltf,
    /// TOML sidecar `[[diffusor]]`.
    Sidecar,
    /// `--diffusor` on the command line.
    Cli,
    /// Automatic grid placement at first camera hits.
    Auto,
    /// A point file (`--sensors`).
    File,
}

/// A virtual diffusor: an ideal one-sided cosine receiver at a point.
#[derive(Debug, Clone)]
pub struct Diffusor {
    /// Name.
    pub name: String,
    /// World position in metres.
    pub position: Vec3,
    /// Unit world-space normal.
    pub normal: Vec3,
    /// Where it came from.
    pub source: DiffusorSource,
}

/// Render settings a scene file may suggest (sidecar `[render]`); CLI flags override.
#[derive(Debug, Clone, Default)]
pub struct RenderHints {
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Image resolution (width, height).
    pub resolution: Option<(u32, u32)>,
    /// Maximum path depth.
    pub max_depth: Option<u32>,
    /// Seed.
    pub seed: Option<u64>,
}

/// How the sky's luminance varies over directions (+Y is the zenith).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SkyModel {
    /// The same luminance in every direction, below the horizon too.
    #[default]
    Uniform,
    /// The CIE traditional overcast sky (Moon and Spencer, 1942; CIE standard general sky
    /// type 16): L(θ) = L_z (1 + 2 cos θ)/3 at zenith angle θ above the horizon, nothing below
    /// it. Its unoccluded horizontal illuminance is 7π L_z / 9.
    CieOvercast,
    /// A CIE standard general sky (ISO 15469 / CIE S 011, types 1–15; see [`cie_sky`]) with
    /// the sun in unit direction `sun` (above the horizon); nothing below the horizon.
    CieGeneral {
        /// The type, 1–15.
        sky_type: u8,
        /// Unit direction towards the sun (+Y the zenith).
        sun: [f32; 3],
    },
}

impl SkyModel {
    /// The luminance in unit direction `dir` (+Y the zenith) relative to the sky's reference
    /// luminance (everywhere for the uniform sky, at the zenith for the others).
    #[inline(always)]
    pub fn relative_luminance(self, dir: glam::Vec3A) -> f32 {
        match self {
            SkyModel::Uniform => 1.0,
            SkyModel::CieOvercast if dir.y > 0.0 => (1.0 + 2.0 * dir.y) / 3.0,
            SkyModel::CieOvercast => 0.0,
            SkyModel::CieGeneral { sky_type, sun } => {
                cie_sky::relative_luminance(sky_type, sun, dir) as f32
            }
        }
    }

    /// The unoccluded horizontal illuminance (lux) of a sky of reference luminance `l` (cd/m²);
    /// for the general skies by the quadrature of [`cie_sky::horizontal_factor`].
    pub fn horizontal_illuminance(self, l: f32) -> f32 {
        match self {
            SkyModel::Uniform => std::f32::consts::PI * l,
            SkyModel::CieOvercast => 7.0 * std::f32::consts::PI * l / 9.0,
            SkyModel::CieGeneral { sky_type, sun } => {
                (cie_sky::horizontal_factor(sky_type, sun) * l as f64) as f32
            }
        }
    }
}

/// Everything a render needs, as plain data.
#[derive(Debug, Clone, Default)]
pub struct SceneDesc {
    /// The file the scene was loaded from (for messages and reports).
    pub source: PathBuf,
    /// Meshes in world space.
    pub meshes: Vec<Mesh>,
    /// Materials referenced by meshes.
    pub materials: Vec<Material>,
    /// Textures referenced by materials.
    pub textures: Vec<Texture>,
    /// Punctual lights.
    pub lights: Vec<Light>,
    /// Cameras, in file order.
    pub cameras: Vec<Camera>,
    /// Sky luminance per channel in cd/m² seen by rays that miss: everywhere for a uniform
    /// sky, at the zenith for the others ([`Self::sky_model`]).
    pub sky_cd_m2: Option<[f32; 3]>,
    /// How the sky's luminance varies with direction.
    pub sky_model: SkyModel,
    /// An environment map as the sky (sidecar `[sky] map`): it replaces
    /// [`Self::sky_cd_m2`], which is then `None`.
    pub sky_map: Option<std::sync::Arc<envmap::EnvMap>>,
    /// Virtual diffusors placed in the scene files.
    pub diffusors: Vec<Diffusor>,
    /// Sensor grids of the scene files (and any a caller adds, such as `--grid` and
    /// `--sensors`): metered in the same pass as the diffusors, reported per set.
    pub sensor_sets: Vec<SensorSet>,
    /// The sidecar's `metres_per_unit` for an OBJ (`None`: the geometry is in metres);
    /// point files are in these units.
    pub metres_per_unit: Option<f32>,
    /// Render settings suggested by the scene file.
    pub hints: RenderHints,
    /// Non-fatal problems found while loading (also counted in the report).
    pub warnings: Vec<String>,
    /// The program that wrote the file, when it says (glTF `asset.generator`), for advice
    /// that names the exporter's settings.
    pub generator: Option<String>,
}

impl SceneDesc {
    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.indices.len()).sum()
    }

    /// Whether anything emits light (emissive material in use, punctual light or sky).
    pub fn has_light(&self) -> bool {
        !self.lights.is_empty()
            || self.sky_cd_m2.is_some_and(|s| s.iter().any(|&c| c > 0.0))
            || self
                .sky_map
                .as_ref()
                .is_some_and(|m| m.luminance_integral() > 0.0)
            || self
                .meshes
                .iter()
                .any(|m| self.materials[m.material].is_emissive())
    }

    /// Find a camera by name, or the first one.
    pub fn camera(&self, name: Option<&str>) -> Option<&Camera> {
        match name {
            Some(n) => self.cameras.iter().find(|c| c.name == n),
            None => self.cameras.first(),
        }
    }
}

/// Default largest texture accepted, in texels (width × height); a load can raise it with
/// [`LoadLimits`] (the CLI's `--max-texture-pixels`).
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 26;

/// Limits a load enforces before allocating (the CLI raises them with flags), and the
/// emission scale it applies.
#[derive(Debug, Clone, Copy)]
pub struct LoadLimits {
    /// Largest texture, in texels (width × height), checked on the image header before
    /// decoding. Default [`MAX_TEXTURE_TEXELS`].
    pub max_texture_texels: u64,
    /// Factor on the geometry file's emission (see [`emission`]), replacing a sidecar's
    /// `emission_scale`; a sidecar's `[[emitter]]` luminances are not scaled. None = the
    /// sidecar's, else 1.
    pub emission_scale: Option<f32>,
}

impl Default for LoadLimits {
    fn default() -> Self {
        LoadLimits {
            max_texture_texels: MAX_TEXTURE_TEXELS,
            emission_scale: None,
        }
    }
}

/// [`load`] with explicit [`LoadLimits`].
pub fn load_with(path: &Path, limits: &LoadLimits) -> crate::Result<SceneDesc> {
    images::with_texel_limit(limits.max_texture_texels, || {
        load_scaled(path, limits.emission_scale)
    })
}

/// Load a scene: `.gltf`/`.glb` through [`gltf`], `.obj` through [`obj`] with defaults,
/// `.toml` through [`sidecar`] (which names the geometry file and adds what it lacks).
/// A `.obj` with a `.toml` of the same stem beside it uses that sidecar.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    load_scaled(path, None)
}

fn load_scaled(path: &Path, emission_scale: Option<f32>) -> crate::Result<SceneDesc> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let direct = |mut scene: SceneDesc| {
        if let Some(k) = emission_scale {
            emission::apply(&mut scene, k);
        }
        scene
    };
    let scene = match ext.as_deref() {
        Some("gltf") | Some("glb") => direct(gltf::load(path)?),
        Some("toml") => sidecar::load_scaled(path, emission_scale)?,
        Some("obj") => {
            let side = path.with_extension("toml");
            if side.is_file() {
                sidecar::load_scaled(&side, emission_scale)?
            } else {
                direct(obj::load(path, &obj::ObjOptions::default())?)
            }
        }
        _ => {
            return Err(crate::Error::scene(
                path,
                "unknown scene format: expected .gltf, .glb, .obj or .toml (sidecar)",
            ))
        }
    };
    scene.validate()?;
    Ok(scene)
}

impl SceneDesc {
    /// Checks every loader must pass: indices in range, finite positions, material indices.
    pub fn validate(&self) -> crate::Result<()> {
        for (mi, m) in self.meshes.iter().enumerate() {
            if m.material >= self.materials.len() {
                return Err(crate::Error::scene_at(
                    &self.source,
                    format!("mesh {mi} '{}'", m.name),
                    "material index out of range",
                ));
            }
            let n = m.positions.len() as u32;
            if let Some(t) = m.indices.iter().position(|t| t.iter().any(|&i| i >= n)) {
                return Err(crate::Error::scene_at(
                    &self.source,
                    format!("mesh {mi} '{}' triangle {t}", m.name),
                    format!("vertex index out of range (mesh has {n} vertices)"),
                ));
            }
            if let Some(v) = m.positions.iter().position(|p| !p.is_finite()) {
                return Err(crate::Error::scene_at(
                    &self.source,
                    format!("mesh {mi} '{}' vertex {v}", m.name),
                    "position is NaN or infinite",
                ));
            }
            for (what, len) in [
                ("normals", m.normals.as_ref().map(|v| v.len())),
                ("uvs", m.uvs.as_ref().map(|v| v.len())),
                ("colors", m.colors.as_ref().map(|v| v.len())),
                ("tangents", m.tangents.as_ref().map(|v| v.len())),
            ] {
                if let Some(len) = len {
                    if len != m.positions.len() {
                        return Err(crate::Error::scene_at(
                            &self.source,
                            format!("mesh {mi} '{}'", m.name),
                            format!("{what} count {len} != vertex count {}", m.positions.len()),
                        ));
                    }
                }
            }
        }
        for (i, set) in self.sensor_sets.iter().enumerate() {
            if self.sensor_sets[..i].iter().any(|s| s.name == set.name) {
                return Err(crate::Error::scene(
                    &self.source,
                    format!(
                        "two sensor grids or point files are named '{}'; names must differ",
                        set.name
                    ),
                ));
            }
        }
        for mat in &self.materials {
            for t in mat.textures() {
                if t.texture >= self.textures.len() {
                    return Err(crate::Error::scene(
                        &self.source,
                        format!("material '{}': texture index out of range", mat.name),
                    ));
                }
            }
        }
        Ok(())
    }
}
