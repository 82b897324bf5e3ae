//! TOML sidecar: what OBJ lacks (units, camera, lights, sky, diffusors, render settings).
//!
//! The format is documented in `docs/scene-format.md`. Every table denies unknown keys, and
//! every error names the sidecar and the line.
use super::{Camera, Diffusor, DiffusorSource, Light, SceneDesc};
use crate::color::with_luminance;
use crate::Error;
use glam::{Mat4, Vec3};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    geometry: Spanned<String>,
    /// A number or a name (`"blender"`), checked in [`load_scaled`].
    emission_scale: Option<Spanned<toml::Value>>,
    metres_per_unit: Option<Spanned<f32>>,
    camera: Option<Spanned<CameraT>>,
    render: Option<Spanned<RenderT>>,
    sky: Option<Spanned<SkyT>>,
    /// Read as a plain table: `--sun` gives the same keys ([`super::sun`]).
    sun: Option<Spanned<toml::Table>>,
    #[serde(default)]
    light: Vec<Spanned<LightT>>,
    #[serde(default)]
    emitter: Vec<Spanned<EmitterT>>,
    #[serde(default)]
    diffusor: Vec<Spanned<DiffusorT>>,
    /// Read as plain tables: the keys are shared with glTF's `extras.diffusor_grid`.
    #[serde(default)]
    grid: Vec<Spanned<toml::Table>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraT {
    name: Option<String>,
    position: [f32; 3],
    look_at: [f32; 3],
    up: Option<[f32; 3]>,
    yfov_deg: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderT {
    spp: Option<u32>,
    resolution: Option<[u32; 2]>,
    max_depth: Option<u32>,
    seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SkyT {
    model: Option<String>,
    luminance_cd_m2: Option<f32>,
    zenith_luminance_cd_m2: Option<f32>,
    horizontal_illuminance_lux: Option<f32>,
    color: Option<[f32; 3]>,
    map: Option<String>,
    units: Option<String>,
    scale: Option<f32>,
    rotation_deg: Option<f32>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Debug)]
#[serde(rename_all = "lowercase")]
enum LightType {
    Point,
    Spot,
    Directional,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightT {
    #[serde(rename = "type")]
    kind: LightType,
    name: Option<String>,
    position: Option<[f32; 3]>,
    intensity_cd: Option<f32>,
    direction: Option<[f32; 3]>,
    inner_cone_deg: Option<f32>,
    outer_cone_deg: Option<f32>,
    illuminance_lux: Option<f32>,
    color: Option<[f32; 3]>,
    ies: Option<String>,
    multiplier: Option<f32>,
    c0_direction: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EmitterT {
    material: String,
    luminance_cd_m2: f32,
    color: Option<[f32; 3]>,
    double_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DiffusorT {
    name: Option<String>,
    position: [f32; 3],
    normal: [f32; 3],
}

/// Errors at a byte span of the sidecar, reported as `line N`.
struct Src<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Src<'_> {
    /// 1-based line and column (in characters) of a byte offset.
    fn line_col(&self, byte: usize) -> (usize, usize) {
        let before = self.text.get(..byte).unwrap_or(self.text);
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }
    fn err(&self, span: std::ops::Range<usize>, msg: impl Into<String>) -> Error {
        let (line, _) = self.line_col(span.start);
        Error::scene_at(self.path, format!("line {line}"), msg)
    }
    /// A toml parse/deserialize error, at the line and column toml reports; an unknown key
    /// gets the nearest valid one.
    fn toml_err(&self, e: &toml::de::Error) -> Error {
        let message = e.message().trim();
        let message = format!("{message}{}", unknown_key_hint(message));
        match e.span() {
            Some(span) => {
                let (line, col) = self.line_col(span.start);
                Error::scene_at(self.path, format!("line {line} column {col}"), message)
            }
            None => Error::scene(self.path, message),
        }
    }
}

/// ` (did you mean 'X'?)` for serde's "unknown field `k`, expected one of `a`, `b`", when
/// a valid key is near `k`.
fn unknown_key_hint(message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return String::new();
    };
    let mut quoted = rest.split('`').step_by(2);
    let Some(name) = quoted.next() else {
        return String::new();
    };
    let valid: Vec<&str> = quoted.collect();
    super::names::did_you_mean(name, &valid)
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// A colour given in the sidecar: finite, non-negative, not black (its luminance is scaled).
fn colour(
    src: &Src,
    span: std::ops::Range<usize>,
    c: Option<[f32; 3]>,
    what: &str,
) -> crate::Result<[f32; 3]> {
    let c = c.unwrap_or([1.0; 3]);
    if !finite3(c) || c.iter().any(|&x| x < 0.0) || c.iter().all(|&x| x == 0.0) {
        return Err(src.err(
            span,
            format!("{what}: color must be finite, non-negative and not black"),
        ));
    }
    Ok(c)
}

/// The `[sky]` table's model and reference luminance (cd/m²: everywhere for `uniform`, at the
/// zenith for `cie-overcast`), from exactly one of `luminance_cd_m2` (uniform),
/// `zenith_luminance_cd_m2` (overcast) or `horizontal_illuminance_lux` (either).
fn sky_model_and_luminance(
    src: &Src,
    span: std::ops::Range<usize>,
    s: &SkyT,
    sun: Option<[f32; 3]>,
) -> crate::Result<(crate::scene::SkyModel, f32)> {
    use crate::scene::SkyModel;
    const MODELS: [&str; 4] = ["uniform", "cie-overcast", "cie-clear", "cie-type-N"];
    let name = s.model.as_deref().unwrap_or("uniform");
    let general = cie_general_type(name);
    let model = match (name, general) {
        (_, Some(sky_type)) => {
            let needs = super::cie_sky::needs_sun(sky_type);
            let sun = match sun {
                Some(d) => d,
                None if needs => {
                    return Err(src.err(
                        span,
                        format!(
                            "sky.model {name:?} needs the sun's position: add a [sun] table \
                             (date, time, timezone, latitude, longitude; or elevation_deg and \
                             azimuth_deg) with the sun above the horizon"
                        ),
                    ))
                }
                None => [0.0, 1.0, 0.0],
            };
            SkyModel::CieGeneral { sky_type, sun }
        }
        ("uniform", _) => SkyModel::Uniform,
        ("cie-overcast", _) => SkyModel::CieOvercast,
        (other, _) => {
            let hint = crate::scene::names::hint(other, &MODELS);
            return Err(src.err(
                span,
                format!("sky.model {other:?} is not a sky model tonemeter knows{hint}"),
            ));
        }
    };
    let given = [
        s.luminance_cd_m2.map(|v| ("sky.luminance_cd_m2", v)),
        s.zenith_luminance_cd_m2
            .map(|v| ("sky.zenith_luminance_cd_m2", v)),
        s.horizontal_illuminance_lux
            .map(|v| ("sky.horizontal_illuminance_lux", v)),
    ];
    let mut given = given.into_iter().flatten();
    let (Some((key, v)), None) = (given.next(), given.next()) else {
        return Err(src.err(
            span,
            "[sky] needs exactly one of luminance_cd_m2 (uniform), zenith_luminance_cd_m2 \
             (the CIE skies) or horizontal_illuminance_lux"
                .to_string(),
        ));
    };
    let v = non_negative(src, span.clone(), v, key)?;
    let wrong_key = match (model, key) {
        (SkyModel::Uniform, "sky.zenith_luminance_cd_m2") => Some("luminance_cd_m2"),
        (SkyModel::CieOvercast | SkyModel::CieGeneral { .. }, "sky.luminance_cd_m2") => {
            Some("zenith_luminance_cd_m2")
        }
        _ => None,
    };
    if let Some(right) = wrong_key {
        return Err(src.err(
            span,
            format!(
                "{key} does not fit the {} sky; give {right}",
                s.model.as_deref().unwrap_or("uniform")
            ),
        ));
    }
    let l = if key == "sky.horizontal_illuminance_lux" {
        v / model.horizontal_illuminance(1.0)
    } else {
        v
    };
    Ok((model, l))
}

/// The `[sky]` table with `map`: the environment map file `rel` (relative to the sidecar's
/// `folder`), its texels scaled to cd/m² by exactly one of `units = "cd/m2"` (they are),
/// `scale` (a factor) or `horizontal_illuminance_lux` (the factor that gives that unoccluded
/// horizontal illuminance), and turned by `rotation_deg` about +Y.
fn sky_map(
    src: &Src,
    span: std::ops::Range<usize>,
    s: &SkyT,
    rel: &str,
    folder: &Path,
) -> crate::Result<super::envmap::EnvMap> {
    let other = [
        ("model", s.model.is_some()),
        ("luminance_cd_m2", s.luminance_cd_m2.is_some()),
        ("zenith_luminance_cd_m2", s.zenith_luminance_cd_m2.is_some()),
        ("color", s.color.is_some()),
    ];
    if let Some((k, _)) = other.iter().find(|(_, g)| *g) {
        return Err(src.err(
            span,
            format!("sky.{k} does not apply to a sky map: the map gives the sky's luminance"),
        ));
    }
    let rotation_deg = match s.rotation_deg {
        Some(r) if !r.is_finite() => {
            return Err(src.err(span, format!("sky.rotation_deg must be finite, got {r}")))
        }
        r => r.unwrap_or(0.0),
    };
    enum Units {
        Absolute,
        Scale(f32),
        Horizontal(f32),
    }
    let units = match (&s.units, s.scale, s.horizontal_illuminance_lux) {
        (Some(u), None, None) if u == "cd/m2" => Units::Absolute,
        (Some(u), None, None) => {
            return Err(src.err(
                span,
                format!(
                    "sky.units {u:?} is not a unit tonemeter knows for a sky map{}",
                    super::names::hint(u, &["cd/m2"])
                ),
            ))
        }
        (None, Some(k), None) => Units::Scale(non_negative(src, span.clone(), k, "sky.scale")?),
        (None, None, Some(e)) => Units::Horizontal(non_negative(
            src,
            span.clone(),
            e,
            "sky.horizontal_illuminance_lux",
        )?),
        _ => {
            return Err(src.err(
                span,
                "a sky map needs exactly one of units = \"cd/m2\" (its texels are cd/m²), \
                 scale (a factor to cd/m²) or horizontal_illuminance_lux",
            ))
        }
    };
    let file = folder.join(rel);
    let (format, w, h, texels) = super::envmap::read_file(&file, super::images::texel_limit())
        .map_err(|m| src.err(span.clone(), format!("sky.map: {m}")))?;
    let mut map = super::envmap::EnvMap::new(file, format, w, h, texels, rotation_deg);
    let k = match units {
        Units::Absolute => 1.0,
        Units::Scale(k) => k,
        Units::Horizontal(e) => {
            let e0 = map.horizontal_illuminance_lux();
            if e0 <= 0.0 {
                return Err(src.err(
                    span,
                    "sky.horizontal_illuminance_lux: the map is black above the horizon, so no \
                     scale gives it a horizontal illuminance",
                ));
            }
            (e as f64 / e0) as f32
        }
    };
    if k != 1.0 {
        for t in &mut map.texels_cd_m2 {
            *t = t.map(|c| c * k);
        }
    }
    Ok(map)
}

/// The CIE general sky type a `[sky]` model names: `cie-clear` (type 12) or `cie-type-N`.
fn cie_general_type(model: &str) -> Option<u8> {
    match model {
        "cie-clear" => Some(12),
        n => n
            .strip_prefix("cie-type-")
            .and_then(|t| t.parse::<u8>().ok())
            .filter(|t| (1..=15).contains(t)),
    }
}

fn non_negative(src: &Src, span: std::ops::Range<usize>, v: f32, what: &str) -> crate::Result<f32> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(src.err(
            span,
            format!("{what} must be a finite non-negative number, got {v}"),
        ))
    }
}

fn unit(src: &Src, span: std::ops::Range<usize>, v: [f32; 3], what: &str) -> crate::Result<Vec3> {
    let n = Vec3::from_array(v).normalize_or_zero();
    if n == Vec3::ZERO || !n.is_finite() {
        return Err(src.err(span, format!("{what} must be a non-zero finite vector")));
    }
    Ok(n)
}

/// Load a sidecar and the geometry file it names.
pub fn load(path: &Path) -> crate::Result<SceneDesc> {
    load_scaled(path, None)
}

/// [`load`], with an emission scale that replaces the sidecar's `emission_scale`.
pub(crate) fn load_scaled(path: &Path, emission_scale: Option<f32>) -> crate::Result<SceneDesc> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let src = Src { path, text: &text };
    let file: File = toml::from_str(&text).map_err(|e| src.toml_err(&e))?;
    let folder = super::files::folder_of(path);

    // ---- geometry
    let gspan = file.geometry.span();
    let geom = folder.join(file.geometry.get_ref());
    let same = match (std::fs::canonicalize(&geom), std::fs::canonicalize(path)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(src.err(
            gspan,
            "geometry names this sidecar itself; a sidecar must name a .obj, .gltf or .glb file",
        ));
    }
    let ext = geom
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !geom.is_file() && matches!(ext.as_deref(), Some("obj" | "gltf" | "glb")) {
        return Err(src.err(
            gspan,
            format!("geometry file not found: {}", geom.display()),
        ));
    }
    let mpu = match &file.metres_per_unit {
        Some(m) => {
            let v = *m.get_ref();
            if !(v.is_finite() && v > 0.0) {
                return Err(src.err(
                    m.span(),
                    format!("metres_per_unit must be positive, got {v}"),
                ));
            }
            v
        }
        None => 1.0,
    };
    let mut scene = match ext.as_deref() {
        Some("obj") => super::obj::load(
            &geom,
            &super::obj::ObjOptions {
                metres_per_unit: mpu,
            },
        )?,
        Some("gltf" | "glb") => super::gltf::load(&geom)?,
        Some("toml") => {
            return Err(src.err(
                gspan,
                "geometry is a .toml file; sidecars cannot include other sidecars",
            ))
        }
        _ => {
            return Err(src.err(
                gspan,
                format!(
                    "geometry must be a .obj, .gltf or .glb file: {}",
                    geom.display()
                ),
            ))
        }
    };
    let warn =
        |scene: &mut SceneDesc, m: String| scene.warnings.push(format!("{}: {m}", path.display()));
    if ext.as_deref() != Some("obj") && file.metres_per_unit.is_some() && mpu != 1.0 {
        warn(
            &mut scene,
            "metres_per_unit ignored: glTF is always in metres".into(),
        );
    }
    scene.source = path.to_path_buf();
    if ext.as_deref() == Some("obj") {
        scene.metres_per_unit = Some(mpu);
    }

    // ---- emission scale (the geometry's emitters only: [[emitter]] luminances are absolute)
    let file_scale = match &file.emission_scale {
        Some(k) => Some(
            match k.get_ref() {
                toml::Value::Float(v) => super::emission::check(*v as f32),
                toml::Value::Integer(v) => super::emission::check(*v as f32),
                toml::Value::String(n) => super::emission::parse(n),
                v => Err(format!(
                    "emission_scale must be a number or \"blender\", got a {}",
                    v.type_str()
                )),
            }
            .map_err(|m| src.err(k.span(), m))?,
        ),
        None => None,
    };
    if let Some(k) = emission_scale.or(file_scale) {
        super::emission::apply(&mut scene, k);
    }

    // ---- camera (becomes the first, so it is the default)
    if let Some(c) = &file.camera {
        let (span, c) = (c.span(), c.get_ref());
        let eye = Vec3::from_array(c.position);
        let at = Vec3::from_array(c.look_at);
        let up = Vec3::from_array(c.up.unwrap_or([0.0, 1.0, 0.0]));
        let fwd = at - eye;
        if !(eye.is_finite() && at.is_finite() && up.is_finite())
            || fwd.length() == 0.0
            || fwd.normalize().cross(up.normalize_or_zero()).length() < 1e-6
        {
            return Err(src.err(span, "camera: position, look_at and up must be finite, position ≠ look_at, and up not parallel to the view direction"));
        }
        if !(c.yfov_deg.is_finite() && c.yfov_deg > 0.0 && c.yfov_deg < 180.0) {
            return Err(src.err(
                span,
                format!("camera: yfov_deg must be in (0, 180), got {}", c.yfov_deg),
            ));
        }
        // Camera looks along its −Z with +Y up and +X right (see `Camera`).
        let f = fwd.normalize();
        let r = f.cross(up).normalize();
        let u = r.cross(f);
        let world_from_camera = Mat4::from_cols(
            r.extend(0.0),
            u.extend(0.0),
            (-f).extend(0.0),
            eye.extend(1.0),
        );
        let cam = Camera {
            name: c.name.clone().unwrap_or_else(|| "sidecar".into()),
            world_from_camera,
            yfov_rad: c.yfov_deg.to_radians(),
            aspect_ratio: None,
        };
        scene.cameras.insert(0, cam);
    }

    // ---- render hints
    if let Some(r) = &file.render {
        let (span, r) = (r.span(), r.get_ref());
        if r.spp == Some(0)
            || r.resolution.is_some_and(|[w, h]| w == 0 || h == 0)
            || r.max_depth == Some(0)
        {
            return Err(src.err(
                span,
                "render: spp, resolution and max_depth must be positive",
            ));
        }
        scene.hints.spp = r.spp.or(scene.hints.spp);
        scene.hints.resolution = r.resolution.map(|[w, h]| (w, h)).or(scene.hints.resolution);
        scene.hints.max_depth = r.max_depth.or(scene.hints.max_depth);
        scene.hints.seed = r.seed.or(scene.hints.seed);
    }

    // ---- lights (added)
    for l in &file.light {
        let (span, l) = (l.span(), l.get_ref());
        let name = l
            .name
            .clone()
            .unwrap_or_else(|| format!("light{}", scene.lights.len()));
        let what = format!("light '{name}'");
        let allowed: &[&str] = match (l.kind, l.ies.is_some()) {
            (LightType::Point | LightType::Spot, true) => {
                &["position", "direction", "ies", "multiplier", "c0_direction"]
            }
            (LightType::Directional, true) => {
                return Err(src.err(
                    span,
                    format!(
                    "{what}: 'ies' applies to point and spot lights, not to a directional light"
                ),
                ))
            }
            (LightType::Point, false) => &["position", "intensity_cd"],
            (LightType::Spot, false) => &[
                "position",
                "intensity_cd",
                "direction",
                "inner_cone_deg",
                "outer_cone_deg",
            ],
            (LightType::Directional, false) => &["direction", "illuminance_lux"],
        };
        let given = [
            ("position", l.position.is_some()),
            ("intensity_cd", l.intensity_cd.is_some()),
            ("direction", l.direction.is_some()),
            ("inner_cone_deg", l.inner_cone_deg.is_some()),
            ("outer_cone_deg", l.outer_cone_deg.is_some()),
            ("illuminance_lux", l.illuminance_lux.is_some()),
            ("multiplier", l.multiplier.is_some()),
            ("c0_direction", l.c0_direction.is_some()),
        ];
        if let Some((k, _)) = given.iter().find(|(k, g)| *g && !allowed.contains(k)) {
            return Err(src.err(
                span,
                match l.ies {
                    Some(_) => format!("{what}: '{k}' does not apply to a light with 'ies' (the photometric file gives the distribution; scale it with 'multiplier')"),
                    None => format!("{what}: '{k}' does not apply to a {:?} light", l.kind).to_lowercase(),
                },
            ));
        }
        let need = |v: Option<[f32; 3]>, k: &str| -> crate::Result<[f32; 3]> {
            match v {
                Some(v) if finite3(v) => Ok(v),
                Some(_) => Err(src.err(span.clone(), format!("{what}: '{k}' must be finite"))),
                None => Err(src.err(span.clone(), format!("{what}: '{k}' is required"))),
            }
        };
        let need_f = |v: Option<f32>, k: &str| -> crate::Result<f32> {
            match v {
                Some(v) => non_negative(&src, span.clone(), v, &format!("{what}: {k}")),
                None => Err(src.err(span.clone(), format!("{what}: '{k}' is required"))),
            }
        };
        let direction = || {
            let d = need(l.direction, "direction")?;
            unit(&src, span.clone(), d, &format!("{what}: direction"))
        };
        let c = colour(&src, span.clone(), l.color, &what)?;
        if let Some(rel) = &l.ies {
            let light = photometric(&src, span.clone(), l, rel, &what, name, c, &folder)?;
            scene.warnings.extend(light.1);
            scene.lights.push(light.0);
            continue;
        }
        let light = match l.kind {
            LightType::Point => Light::Point {
                position: Vec3::from_array(need(l.position, "position")?),
                intensity_cd: with_luminance(c, need_f(l.intensity_cd, "intensity_cd")?),
                name,
            },
            LightType::Spot => {
                let inner = l.inner_cone_deg.unwrap_or(0.0);
                let outer = l.outer_cone_deg.unwrap_or(45.0);
                if !(inner.is_finite()
                    && outer.is_finite()
                    && inner >= 0.0
                    && inner < outer
                    && outer <= 90.0)
                {
                    return Err(src.err(
                        span,
                        format!("{what}: need 0 ≤ inner_cone_deg < outer_cone_deg ≤ 90"),
                    ));
                }
                Light::Spot {
                    position: Vec3::from_array(need(l.position, "position")?),
                    direction: direction()?,
                    intensity_cd: with_luminance(c, need_f(l.intensity_cd, "intensity_cd")?),
                    inner_cone_rad: inner.to_radians(),
                    outer_cone_rad: outer.to_radians(),
                    name,
                }
            }
            LightType::Directional => Light::Directional {
                direction: direction()?,
                illuminance_lux: with_luminance(c, need_f(l.illuminance_lux, "illuminance_lux")?),
                name,
            },
        };
        scene.lights.push(light);
    }

    // ---- emitter overrides
    for e in &file.emitter {
        let (span, e) = (e.span(), e.get_ref());
        let l = non_negative(
            &src,
            span.clone(),
            e.luminance_cd_m2,
            &format!("emitter '{}': luminance_cd_m2", e.material),
        )?;
        let hits: Vec<usize> = scene
            .materials
            .iter()
            .enumerate()
            .filter(|(_, m)| m.name == e.material)
            .map(|(i, _)| i)
            .collect();
        if hits.is_empty() {
            let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
            return Err(src.err(
                span,
                format!(
                    "emitter: unknown material '{}'; the geometry's materials are: {}",
                    e.material,
                    names.join(", ")
                ),
            ));
        }
        for i in hits {
            let m = &mut scene.materials[i];
            let c = match e.color {
                Some(c) => colour(
                    &src,
                    span.clone(),
                    Some(c),
                    &format!("emitter '{}'", e.material),
                )?,
                None if m.is_emissive() => m.emission_cd_m2,
                None => [1.0; 3],
            };
            m.emission_cd_m2 = with_luminance(c, l);
            if let Some(ds) = e.double_sided {
                m.double_sided = ds;
            }
        }
        // The OBJ loader's hint to add an emitter is answered now.
        let hint = format!("material '{}': Ka above 1", e.material);
        scene.warnings.retain(|w| !w.contains(&hint));
    }

    // ---- diffusors (added)
    for d in &file.diffusor {
        let (span, d) = (d.span(), d.get_ref());
        let name = d
            .name
            .clone()
            .unwrap_or_else(|| format!("diffusor{}", scene.diffusors.len()));
        if !finite3(d.position) {
            return Err(src.err(span, format!("diffusor '{name}': position must be finite")));
        }
        let normal = unit(&src, span, d.normal, &format!("diffusor '{name}': normal"))?;
        scene.diffusors.push(Diffusor {
            name,
            position: Vec3::from_array(d.position),
            normal,
            source: DiffusorSource::Sidecar,
        });
    }

    // ---- grids (added)
    for g in &file.grid {
        let (span, table) = (g.span(), g.get_ref());
        let n = scene.sensor_sets.len();
        if let Some(k) = table
            .keys()
            .find(|k| !super::sensors::GRID_KEYS.contains(&k.as_str()))
        {
            return Err(src.err(
                span,
                format!(
                    "grid: unknown key '{k}'{}",
                    super::sensors::grid_key_hint(k)
                ),
            ));
        }
        let fields: super::sensors::GridFields = toml::Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| {
                src.err(span.clone(), format!("grid: {}", e.message().trim()))
            })?;
        let set = fields
            .spec(&format!("grid{n}"), &Mat4::IDENTITY)
            .and_then(|s| s.build(DiffusorSource::Sidecar))
            .map_err(|e| src.err(span, e))?;
        scene.sensor_sets.push(set);
    }
    // Last: whether a sun below the horizon leaves anything lit depends on the other lights.
    daylight(
        &src,
        file.sky.as_ref(),
        file.sun.as_ref(),
        &folder,
        &mut scene,
    )?;
    Ok(scene)
}

/// `[sky]` and `[sun]` alone, as `render --sky/--sun` gives them (`text` is TOML, `label`
/// names it in messages): they replace the scene's sky and sun.
pub fn apply_daylight(text: &str, label: &Path, scene: &mut SceneDesc) -> crate::Result<()> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Daylight {
        sky: Option<Spanned<SkyT>>,
        sun: Option<Spanned<toml::Table>>,
    }
    let src = Src { path: label, text };
    let d: Daylight = toml::from_str(text).map_err(|e| src.toml_err(&e))?;
    if d.sun.is_some() {
        scene.lights.retain(|l| !matches!(l, Light::Sun { .. }));
    }
    daylight(&src, d.sky.as_ref(), d.sun.as_ref(), Path::new("."), scene)
}

/// Apply `[sky]` and `[sun]` to `scene`. The sun comes first: a CIE general sky needs its
/// direction. A sun at or below the horizon is an error when the sky needs it or nothing else
/// lights the scene, else a warning (the rest renders without it).
fn daylight(
    src: &Src,
    sky: Option<&Spanned<SkyT>>,
    sun: Option<&Spanned<toml::Table>>,
    folder: &Path,
    scene: &mut SceneDesc,
) -> crate::Result<()> {
    let sun = match sun {
        Some(t) => Some((
            t.span(),
            super::sun::read(t.get_ref()).map_err(|e| src.err(t.span(), e))?,
        )),
        None => None,
    };
    let up = sun.as_ref().filter(|(_, s)| s.angles.elevation_deg > 0.0);
    let below = sun.as_ref().filter(|(_, s)| s.angles.elevation_deg <= 0.0);
    let below_message = |s: &super::sun::SunSpec| {
        format!(
            "the sun is below the horizon (elevation {:.2}° on {})",
            s.angles.elevation_deg, s.given_as
        )
    };
    if let (Some((span, b)), Some(m)) = (below, sky.and_then(|k| k.get_ref().model.as_deref())) {
        if cie_general_type(m).is_some_and(super::cie_sky::needs_sun) {
            return Err(src.err(
                span.clone(),
                format!("{}; sky.model {m:?} needs it above", below_message(b)),
            ));
        }
    }
    // A new sun alone (`--sun`) moves the sun of the scene's general sky (its zenith
    // luminance stays).
    if let (None, Some((span, spec)), crate::scene::SkyModel::CieGeneral { sky_type, sun }) =
        (sky, sun.as_ref(), &mut scene.sky_model)
    {
        if spec.angles.elevation_deg > 0.0 {
            *sun = spec.to_sun;
        } else if super::cie_sky::needs_sun(*sky_type) {
            return Err(src.err(
                span.clone(),
                format!(
                    "{}; the scene's CIE type-{sky_type} sky needs it above",
                    below_message(spec)
                ),
            ));
        }
    }
    if let Some(s) = sky {
        let (span, s) = (s.span(), s.get_ref());
        if let Some(rel) = &s.map {
            scene.sky_map = Some(std::sync::Arc::new(sky_map(src, span, s, rel, folder)?));
            // It replaces a glTF's uniform sky.
            scene.sky_cd_m2 = None;
        } else {
            let map_key = [
                ("units", s.units.is_some()),
                ("scale", s.scale.is_some()),
                ("rotation_deg", s.rotation_deg.is_some()),
            ];
            if let Some((k, _)) = map_key.iter().find(|(_, g)| *g) {
                return Err(src.err(span, format!("sky.{k} applies only to a sky map (sky.map)")));
            }
            let (model, l) =
                sky_model_and_luminance(src, span.clone(), s, up.map(|(_, s)| s.to_sun))?;
            let c = colour(src, span, s.color, "sky")?;
            scene.sky_cd_m2 = Some(with_luminance(c, l));
            scene.sky_model = model;
        }
    }
    let Some((span, s)) = sun else {
        return Ok(());
    };
    if s.angles.elevation_deg <= 0.0 {
        let what = below_message(&s);
        if !scene.has_light() {
            return Err(src.err(
                span,
                format!("{what} and nothing else lights the scene: nothing to render"),
            ));
        }
        let (line, _) = src.line_col(span.start);
        scene.warnings.push(format!(
            "{}: line {line}: {what}: it gives no light; rendering the rest",
            src.path.display()
        ));
        return Ok(());
    }
    let e = s.normal_illuminance_lux as f32;
    let c = s.color.unwrap_or([1.0; 3]);
    if s.normal_illuminance_lux == 0.0 && !scene.has_light() {
        return Err(src.err(
            span,
            "sun.direct_normal_illuminance_lux is 0 and nothing else lights the scene: \
             nothing to render",
        ));
    }
    scene.lights.push(Light::Sun {
        name: s.name,
        to_sun: Vec3::from_array(s.to_sun),
        normal_illuminance_lux: with_luminance(c, e),
    });
    Ok(())
}

/// A sidecar light with `ies`: nadir along `direction` (default straight down), C0 along
/// `c0_direction` made perpendicular to it (default +X, or +Z for a nadir along ±X).
#[allow(clippy::too_many_arguments)]
fn photometric(
    src: &Src,
    span: std::ops::Range<usize>,
    l: &LightT,
    rel: &str,
    what: &str,
    name: String,
    colour: [f32; 3],
    folder: &Path,
) -> crate::Result<(Light, Vec<String>)> {
    use super::photometry::{frame, photometric_light, PhotometryError};
    let position = match l.position {
        Some(p) if finite3(p) => Vec3::from_array(p),
        Some(_) => return Err(src.err(span, format!("{what}: 'position' must be finite"))),
        None => return Err(src.err(span, format!("{what}: 'position' is required"))),
    };
    let nadir = match l.direction {
        Some(d) => unit(src, span.clone(), d, &format!("{what}: direction"))?,
        None => Vec3::NEG_Y,
    };
    let axes = match l.c0_direction {
        Some(c0) => {
            let c0 = unit(src, span.clone(), c0, &format!("{what}: c0_direction"))?;
            frame(c0, -nadir, false).ok_or_else(|| {
                src.err(
                    span.clone(),
                    format!("{what}: c0_direction is parallel to the direction (the nadir)"),
                )
            })?
        }
        None => frame(Vec3::X, -nadir, false)
            .or_else(|| frame(Vec3::Z, -nadir, false))
            .expect("X and Z are not both parallel to one direction"),
    };
    let multiplier = match l.multiplier {
        Some(m) => non_negative(src, span.clone(), m, &format!("{what}: multiplier"))?,
        None => 1.0,
    };
    let attached_to = match l.kind {
        LightType::Spot => "spot",
        _ => "point",
    };
    photometric_light(
        folder,
        rel,
        name,
        position,
        axes,
        colour,
        multiplier,
        attached_to,
    )
    .map_err(|e| match e {
        PhotometryError::Resolve(m) => src.err(span, format!("{what}: {m}")),
        PhotometryError::Read(e) => e,
    })
}
