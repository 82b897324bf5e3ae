//! Light sources in photometric units and their sampling for next-event estimation:
//! emissive triangles (cd/m²), point and spot lights (cd), directional lights (lux), an
//! analytic sky (cd/m²; a CIE sky with a sun sampled by its luminance, the others by the
//! cosine: [`super::sky_sampling`]), an environment map as the sky (cd/m², sampled by its
//! [`SkyDistribution`]), point lights following a photometric table (cd by direction)
//! and the sun (a distant disk of uniform luminance, sampled over its cone).
//! One light is chosen per estimate by [`super::light_select`]: ∝ an estimate of its
//! contribution at the shading point, or ∝ its power.

use glam::Vec3A;
use std::f32::consts::PI;
use std::sync::Arc;

use super::light_select::{Emitter, LightSelection, Receiver, Selector};
use super::sampling::{cosine_hemisphere, uniform_triangle, Frame};
use super::sky_distribution::SkyDistribution;
use super::sky_sampling::SkyLuminanceSampler;
use crate::color::luminance;
use crate::scene::envmap::EnvMap;
use crate::scene::photometry::Distribution;
use crate::scene::{AlphaMode, Light as LightDesc, SceneDesc, SkyModel};

/// One light.
#[derive(Debug, Clone, Copy)]
pub enum Light {
    /// Emissive triangle `triangle` of mesh `mesh`, area in m².
    Triangle {
        /// Mesh index.
        mesh: u32,
        /// Triangle index.
        triangle: u32,
        /// Area, m².
        area: f32,
        /// Unit geometric normal (front face), zero if degenerate.
        normal: Vec3A,
        /// Vertex 0 and the edges to vertices 1 and 2 (a sample reads no mesh arrays).
        p0: Vec3A,
        /// p1 − p0.
        e1: Vec3A,
        /// p2 − p0.
        e2: Vec3A,
        /// Emitted luminance per channel, cd/m², when neither a texture nor an alpha
        /// coverage varies it.
        emission_cd_m2: Option<Vec3A>,
        /// Emits from both faces.
        double_sided: bool,
    },
    /// Point light.
    Point {
        /// Position.
        position: Vec3A,
        /// Intensity per channel, cd.
        intensity_cd: Vec3A,
    },
    /// glTF spot light.
    Spot {
        /// Position.
        position: Vec3A,
        /// Unit axis.
        direction: Vec3A,
        /// Intensity on the axis per channel, cd.
        intensity_cd: Vec3A,
        /// glTF falloff: scale = 1/(cos inner − cos outer).
        scale: f32,
        /// glTF falloff: offset = −cos outer · scale.
        offset: f32,
    },
    /// Point light with a photometric table.
    Photometric {
        /// Position.
        position: Vec3A,
        /// World axes of the luminaire: C0, C90 and the zenith (the nadir is −`axes[2]`).
        axes: [Vec3A; 3],
        /// Per-channel factor on the table's candela.
        scale: Vec3A,
        /// Index of the table in [`LightSet`]'s tables.
        table: u32,
    },
    /// Directional light.
    Directional {
        /// Unit direction light travels.
        direction: Vec3A,
        /// Illuminance per channel on a surface facing the light, lux.
        illuminance_lux: Vec3A,
    },
    /// The sun: a cone of directions of uniform luminance.
    Sun {
        /// Unit direction towards the sun's centre.
        to_sun: Vec3A,
        /// 1 − cos of the sun's angular radius (kept apart: in f32 the cosine itself is
        /// too close to 1).
        one_minus_cos: f32,
        /// Luminance per channel, cd/m²: the normal illuminance over the disk's solid angle.
        luminance_cd_m2: Vec3A,
    },
    /// The sky: uniform or varying with the zenith angle.
    Sky {
        /// Reference luminance per channel (everywhere, or at the zenith), cd/m².
        luminance_cd_m2: Vec3A,
        /// How it varies with direction.
        model: SkyModel,
    },
    /// The sky as an environment map ([`LightSet`]'s `sky_map`).
    SkyMap,
}

/// An environment map and its importance-sampling distribution (in the map's frame).
struct SkyMap {
    map: Arc<EnvMap>,
    distribution: SkyDistribution,
    /// A quarter of ∫ L dω, lux: the illuminance on a surface of any orientation under a
    /// uniform sky of the same total, the map's estimate for light selection.
    mean_illuminance_lux: f32,
}

/// A light sample for a receiving point.
#[derive(Debug, Clone, Copy)]
pub struct LightSample {
    /// Unit direction from the receiver to the light.
    pub wi: Vec3A,
    /// Distance to the light point (∞ for directional and sky).
    pub distance: f32,
    /// The light point (for shadow rays to finite lights).
    pub point: Vec3A,
    /// Incident radiance (area, sky: cd/m²) or, for delta lights, irradiance at normal
    /// incidence (lux); per channel.
    pub value: Vec3A,
    /// Pdf in solid angle including the selection probability; 0 for delta lights.
    pub pdf: f32,
    /// Delta light: `value` is irradiance and no MIS applies.
    pub is_delta: bool,
}

impl LightSample {
    /// A sample of a delta light (point, spot, directional): `value` is irradiance, no pdf.
    #[inline(always)]
    fn delta(wi: Vec3A, distance: f32, point: Vec3A, value: Vec3A) -> Self {
        LightSample {
            wi,
            distance,
            point,
            value,
            pdf: 0.0,
            is_delta: true,
        }
    }
}

/// Direction, distance and squared distance from `p` to a point light at `position`; the
/// squared distance is kept ≥ 10⁻¹² so a receiver on the light stays finite.
#[inline(always)]
fn towards_point(p: Vec3A, position: Vec3A) -> (Vec3A, f32, f32) {
    let d = position - p;
    let dist2 = d.length_squared().max(1e-12);
    let dist = dist2.sqrt();
    (d / dist, dist, dist2)
}

/// The box holding the scene's surfaces and diffusors, where light selection looks up its
/// estimates.
fn scene_bounds(desc: &SceneDesc) -> (Vec3A, Vec3A) {
    let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    let points = desc.meshes.iter().flat_map(|m| m.positions.iter());
    for p in points.chain(desc.diffusors.iter().map(|d| &d.position)) {
        lo = lo.min(Vec3A::from(*p));
        hi = hi.max(Vec3A::from(*p));
    }
    if lo.x > hi.x {
        (Vec3A::splat(-1.0), Vec3A::ONE)
    } else {
        (lo, hi)
    }
}

/// The fields of a [`Light::Triangle`] of constant emission (see [`LightSet::flat_triangle`]).
#[derive(Debug, Clone, Copy)]
pub struct FlatTriangle {
    /// Vertex 0.
    pub p0: Vec3A,
    /// p1 − p0.
    pub e1: Vec3A,
    /// p2 − p0.
    pub e2: Vec3A,
    /// Unit geometric normal (front face), zero if degenerate.
    pub normal: Vec3A,
    /// Emitted luminance per channel, cd/m².
    pub emission_cd_m2: Vec3A,
    /// Area, m².
    pub area: f32,
    /// Emits from both faces.
    pub double_sided: bool,
}

/// All lights, their power-proportional selection distribution and the selection by
/// contribution built on it.
pub struct LightSet {
    /// The lights.
    pub lights: Vec<Light>,
    cdf: Vec<f32>,
    /// Per light, its probability under the power selection.
    pub(super) probability: Vec<f32>,
    /// Per mesh: index of its first triangle light, or u32::MAX if the mesh does not emit.
    mesh_first_light: Vec<u32>,
    sky: Option<usize>,
    sun: Option<usize>,
    /// The intensity tables of photometric lights.
    pub(super) tables: Vec<Arc<Distribution>>,
    pub(super) selector: Selector,
    /// The environment map of a [`Light::SkyMap`].
    sky_map: Option<SkyMap>,
    /// How a [`Light::Sky`] is sampled when not by the cosine about the receiver's normal.
    sky_sampler: Option<SkyLuminanceSampler>,
}

impl LightSet {
    /// Collect the lights of a scene; `scene_radius` (m) scales the power estimate of
    /// directional lights and the sky.
    pub fn new(desc: &SceneDesc, scene_radius: f32) -> Self {
        let mut lights = Vec::new();
        let mut power = Vec::new();
        let mut mesh_first_light = vec![u32::MAX; desc.meshes.len()];
        let mut tables = Vec::new();
        let mut sun = None;
        for (mi, mesh) in desc.meshes.iter().enumerate() {
            let mat = &desc.materials[mesh.material];
            if !mat.is_emissive() {
                continue;
            }
            mesh_first_light[mi] = lights.len() as u32;
            let sides = if mat.double_sided { 2.0 } else { 1.0 };
            let y = luminance(mat.emission_cd_m2);
            for (ti, t) in mesh.indices.iter().enumerate() {
                let p0 = Vec3A::from(mesh.positions[t[0] as usize]);
                let p1 = Vec3A::from(mesh.positions[t[1] as usize]);
                let p2 = Vec3A::from(mesh.positions[t[2] as usize]);
                let td = super::shading::TriangleData::new(p0, p1, p2);
                let area = td.area;
                lights.push(Light::Triangle {
                    mesh: mi as u32,
                    triangle: ti as u32,
                    area,
                    normal: td.normal,
                    p0,
                    e1: p1 - p0,
                    e2: p2 - p0,
                    // Varies over the triangle with a texture or a coverage.
                    emission_cd_m2: (mat.emission_texture.is_none()
                        && mat.alpha_mode == AlphaMode::Opaque)
                        .then(|| Vec3A::from(mat.emission_cd_m2)),
                    double_sided: mat.double_sided,
                });
                power.push(PI * area * y * sides);
            }
        }
        for l in &desc.lights {
            match l {
                LightDesc::Point {
                    position,
                    intensity_cd,
                    ..
                } => {
                    lights.push(Light::Point {
                        position: Vec3A::from(*position),
                        intensity_cd: Vec3A::from(*intensity_cd),
                    });
                    power.push(4.0 * PI * luminance(*intensity_cd));
                }
                LightDesc::Spot {
                    position,
                    direction,
                    intensity_cd,
                    inner_cone_rad,
                    outer_cone_rad,
                    ..
                } => {
                    let (ci, co) = (inner_cone_rad.cos(), outer_cone_rad.cos());
                    let scale = 1.0 / (ci - co).max(1e-3);
                    lights.push(Light::Spot {
                        position: Vec3A::from(*position),
                        direction: Vec3A::from(*direction).normalize_or(Vec3A::NEG_Z),
                        intensity_cd: Vec3A::from(*intensity_cd),
                        scale,
                        offset: -co * scale,
                    });
                    power.push(2.0 * PI * (1.0 - 0.5 * (ci + co)) * luminance(*intensity_cd));
                }
                LightDesc::Photometric {
                    position,
                    frame,
                    scale,
                    distribution,
                    ..
                } => {
                    lights.push(Light::Photometric {
                        position: Vec3A::from(*position),
                        axes: frame.map(Vec3A::from),
                        scale: Vec3A::from(*scale),
                        table: tables.len() as u32,
                    });
                    power.push((distribution.flux_lm() * luminance(*scale) as f64) as f32);
                    tables.push(distribution.clone());
                }
                LightDesc::Directional {
                    direction,
                    illuminance_lux,
                    ..
                } => {
                    lights.push(Light::Directional {
                        direction: Vec3A::from(*direction).normalize_or(Vec3A::NEG_Y),
                        illuminance_lux: Vec3A::from(*illuminance_lux),
                    });
                    power.push(PI * scene_radius * scene_radius * luminance(*illuminance_lux));
                }
                LightDesc::Sun {
                    to_sun,
                    normal_illuminance_lux,
                    ..
                } => {
                    sun = Some(lights.len());
                    lights.push(Light::sun(
                        Vec3A::from(*to_sun),
                        Vec3A::from(*normal_illuminance_lux),
                    ));
                    power.push(
                        PI * scene_radius * scene_radius * luminance(*normal_illuminance_lux),
                    );
                }
            }
        }
        let mut sky = None;
        let sky_map = desc.sky_map.as_ref().and_then(|map| {
            let t = &map.texels_cd_m2;
            let distribution = SkyDistribution::from_cells(map.width, map.height, |c, r| {
                luminance(t[(r * map.width + c) as usize])
            })?;
            sky = Some(lights.len());
            lights.push(Light::SkyMap);
            // As the uniform sky's π² r² L: π r² times a quarter of ∫ L dω.
            let integral = map.luminance_integral() as f32;
            power.push(PI * scene_radius * scene_radius * 0.25 * integral);
            Some(SkyMap {
                map: map.clone(),
                distribution,
                mean_illuminance_lux: 0.25 * integral,
            })
        });
        let mut sky_sampler = None;
        if let Some(s) = desc.sky_cd_m2.filter(|_| sky_map.is_none()) {
            if luminance(s) > 0.0 {
                sky_sampler = SkyLuminanceSampler::new(desc.sky_model);
                sky = Some(lights.len());
                lights.push(Light::Sky {
                    luminance_cd_m2: Vec3A::from(s),
                    model: desc.sky_model,
                });
                power.push(PI * PI * scene_radius * scene_radius * luminance(s));
            }
        }
        // Sequential prefix sums in f64: the distribution is identical on every run.
        let total: f64 = power.iter().map(|&p| p.max(0.0) as f64).sum();
        let mut cdf = Vec::with_capacity(power.len());
        let mut probability = Vec::with_capacity(power.len());
        let mut acc = 0.0f64;
        for &p in &power {
            let pr = if total > 0.0 {
                p.max(0.0) as f64 / total
            } else {
                1.0 / power.len() as f64
            };
            acc += pr;
            cdf.push(acc as f32);
            probability.push(pr as f32);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        // A quadrature for a CIE general sky: computed once here, not per estimate.
        let sky_horizontal_lux = match sky.map(|i| &lights[i]) {
            Some(Light::Sky {
                luminance_cd_m2,
                model,
            }) => model.horizontal_illuminance(luminance((*luminance_cd_m2).into())),
            _ => 0.0,
        };
        let surround_lux = match &sky_map {
            Some(m) => m.mean_illuminance_lux,
            None => sky_horizontal_lux,
        };
        let emitters: Vec<Emitter> = lights
            .iter()
            .map(|l| l.emitter(&tables, surround_lux))
            .collect();
        let selector = Selector::new(&emitters, &power, &probability, scene_bounds(desc));
        LightSet {
            lights,
            cdf,
            probability,
            mesh_first_light,
            sky,
            sun,
            tables,
            selector,
            sky_map,
            sky_sampler,
        }
    }

    /// Choose lights by `mode` from now on.
    pub fn set_selection(&mut self, mode: LightSelection) {
        self.selector.set_mode(mode);
    }

    /// Sample a [`Light::Sky`] by the cosine about the receiver's normal whatever its model
    /// (to measure [`super::sky_sampling`] against it).
    #[cfg(test)]
    pub(crate) fn sample_sky_by_cosine(&mut self) {
        self.sky_sampler = None;
    }

    /// The sun's luminance seen along unit direction `dir` and the pdf (solid angle, with the
    /// selection probability for receiver `r`) of sampling `dir` from it, if `dir` meets the
    /// sun's disk.
    #[inline]
    pub fn sun(&self, dir: Vec3A, r: &Receiver) -> Option<(Vec3A, f32)> {
        let i = self.sun?;
        match self.lights[i] {
            Light::Sun {
                to_sun,
                one_minus_cos,
                luminance_cd_m2,
            } => {
                // |d − s|² = 2 (1 − cos): exact in f32 for directions this close.
                let inside = (dir - to_sun).length_squared() <= 2.0 * one_minus_cos;
                inside.then(|| {
                    let pdf = self.probability(i, r) / (2.0 * PI * one_minus_cos);
                    (luminance_cd_m2, pdf)
                })
            }
            _ => None,
        }
    }

    /// The sun's luminance seen along unit direction `dir`, if `dir` meets the sun's disk.
    #[inline]
    pub fn sun_luminance(&self, dir: Vec3A) -> Option<Vec3A> {
        match self.lights[self.sun?] {
            Light::Sun {
                to_sun,
                one_minus_cos,
                luminance_cd_m2,
            } => {
                ((dir - to_sun).length_squared() <= 2.0 * one_minus_cos).then_some(luminance_cd_m2)
            }
            _ => None,
        }
    }

    /// What a camera ray that leaves the scene along unit `dir` sees: the sky and the sun.
    #[inline]
    pub fn background(&self, dir: Vec3A) -> Option<Vec3A> {
        match (self.sky(dir), self.sun_luminance(dir)) {
            (None, None) => None,
            (sky, sun) => Some(sky.unwrap_or(Vec3A::ZERO) + sun.unwrap_or(Vec3A::ZERO)),
        }
    }

    /// The probability that [`Self::choose`] picks light `index` for `r`.
    #[inline]
    pub fn probability(&self, index: usize, r: &Receiver) -> f32 {
        self.selector.probability(r, index, self.probability[index])
    }

    /// Selection probability for `r` of the triangle light on (mesh, triangle), if it emits.
    #[inline]
    pub fn triangle_probability(&self, mesh: u32, triangle: u32, r: &Receiver) -> f32 {
        match self.mesh_first_light.get(mesh as usize) {
            Some(&first) if first != u32::MAX => self.probability((first + triangle) as usize, r),
            _ => 0.0,
        }
    }

    /// The sky's luminance seen along unit direction `dir`, if there is a sky.
    #[inline]
    pub fn sky(&self, dir: Vec3A) -> Option<Vec3A> {
        self.sky.map(|i| match self.lights[i] {
            Light::Sky {
                luminance_cd_m2,
                model,
            } => luminance_cd_m2 * model.relative_luminance(dir),
            Light::SkyMap => self
                .sky_map
                .as_ref()
                .map_or(Vec3A::ZERO, |s| s.map.radiance(dir)),
            _ => Vec3A::ZERO,
        })
    }

    /// The pdf in solid angle (selection included) with which [`Self::sample`] picks unit
    /// direction `dir` from the sky for receiver `r`; 0 without a sky.
    #[inline]
    pub fn sky_pdf(&self, dir: Vec3A, r: &Receiver) -> f32 {
        match self.sky.map(|i| (i, &self.lights[i])) {
            Some((i, Light::SkyMap)) => self.sky_map.as_ref().map_or(0.0, |s| {
                self.probability(i, r) * s.distribution.pdf(s.map.to_map(dir))
            }),
            Some((i, _)) => match &self.sky_sampler {
                Some(s) => self.probability(i, r) * s.pdf(r.n, dir),
                None => self.probability(i, r) * dir.dot(r.n).max(0.0) / PI,
            },
            None => 0.0,
        }
    }

    /// Pick a light for receiver `r` with `u` ∈ [0, 1): returns (index, probability).
    #[inline]
    pub fn choose(&self, u: f32, r: &Receiver) -> Option<(usize, f32)> {
        self.selector
            .choose(r, u, |s, e, u| self.choose_power(s, e, u))
    }

    /// The power selection among lights `start..end` with `u` ∈ [0, 1) over that range:
    /// (index, its probability among all lights).
    #[inline]
    fn choose_power(&self, start: usize, end: usize, u: f32) -> (usize, f32) {
        if end - start == 1 {
            return (start, self.probability[start]);
        }
        let lo = if start == 0 { 0.0 } else { self.cdf[start - 1] };
        let hi = self.cdf[end - 1];
        let target = if start == 0 && end == self.cdf.len() {
            u
        } else {
            lo + u * (hi - lo)
        };
        let i = start
            + self.cdf[start..end]
                .partition_point(|&c| c <= target)
                .min(end - start - 1);
        (i, self.probability[i])
    }

    /// Light `index` if it is a triangle of constant emission: the one kind whose samples
    /// need no lookup, so they can be taken in SIMD lanes (`render::lanes`), exactly as
    /// [`Self::sample`] takes them.
    #[inline(always)]
    pub fn flat_triangle(&self, index: usize) -> Option<FlatTriangle> {
        match self.lights[index] {
            Light::Triangle {
                area,
                normal,
                p0,
                e1,
                e2,
                emission_cd_m2: Some(emission_cd_m2),
                double_sided,
                ..
            } => Some(FlatTriangle {
                p0,
                e1,
                e2,
                normal,
                emission_cd_m2,
                area,
                double_sided,
            }),
            _ => None,
        }
    }

    /// Sample light `index` (chosen with probability `prob`) as seen from point `p` with
    /// shading normal `n` (used for the sky's samples); `emission` gives a
    /// triangle light's emitted luminance towards a direction at a point.
    #[inline(always)]
    pub fn sample(
        &self,
        index: usize,
        prob: f32,
        p: Vec3A,
        n: Vec3A,
        u: (f32, f32),
        emission: impl Fn(u32, u32, f32, f32, Vec3A) -> Vec3A,
    ) -> Option<LightSample> {
        match self.lights[index] {
            Light::Triangle {
                mesh,
                triangle,
                area,
                normal: ng,
                p0,
                e1,
                e2,
                emission_cd_m2,
                double_sided,
            } => {
                let (b1, b2) = uniform_triangle(u.0, u.1);
                let q = p0 + e1 * b1 + e2 * b2;
                let d = q - p;
                let dist2 = d.length_squared();
                if dist2 <= 0.0 || area <= 0.0 {
                    return None;
                }
                // One division for the direction and the distance.
                let inv_dist = dist2.sqrt().recip();
                let wi = d * inv_dist;
                let dist = dist2 * inv_dist;
                let cos_l = ng.dot(-wi);
                let value = match emission_cd_m2 {
                    // One-sided emitters send nothing from their back (as `emission`).
                    Some(_) if !double_sided && ng.dot(wi) >= 0.0 => Vec3A::ZERO,
                    Some(e) => e,
                    None => emission(mesh, triangle, b1, b2, wi),
                };
                if value == Vec3A::ZERO {
                    return None;
                }
                let pdf = prob * dist2 / (area * cos_l.abs().max(1e-8));
                Some(LightSample {
                    wi,
                    distance: dist,
                    point: q,
                    value,
                    pdf,
                    is_delta: false,
                })
            }
            Light::Point {
                position,
                intensity_cd,
            } => {
                let (wi, dist, dist2) = towards_point(p, position);
                Some(LightSample::delta(
                    wi,
                    dist,
                    position,
                    intensity_cd / (dist2 * prob),
                ))
            }
            Light::Spot {
                position,
                direction,
                intensity_cd,
                scale,
                offset,
            } => {
                let (wi, dist, dist2) = towards_point(p, position);
                let cd = direction.dot(-wi);
                let a = (cd * scale + offset).clamp(0.0, 1.0);
                let atten = a * a;
                if atten <= 0.0 {
                    return None;
                }
                Some(LightSample::delta(
                    wi,
                    dist,
                    position,
                    intensity_cd * (atten / (dist2 * prob)),
                ))
            }
            Light::Photometric {
                position,
                axes,
                scale,
                table,
            } => {
                let (wi, dist, dist2) = towards_point(p, position);
                // The direction of emission in the luminaire's frame.
                let cd = self.tables[table as usize].intensity_cd(
                    -wi.dot(axes[0]),
                    -wi.dot(axes[1]),
                    -wi.dot(axes[2]),
                );
                if cd <= 0.0 {
                    return None;
                }
                Some(LightSample::delta(
                    wi,
                    dist,
                    position,
                    scale * (cd / (dist2 * prob)),
                ))
            }
            Light::Directional {
                direction,
                illuminance_lux,
            } => Some(LightSample::delta(
                -direction,
                f32::INFINITY,
                p,
                illuminance_lux / prob,
            )),
            Light::Sun {
                to_sun,
                one_minus_cos,
                luminance_cd_m2,
            } => {
                // Uniform in the cone: 1 − cos θ uniform in [0, 1 − cos θ_max].
                let w = u.0 * one_minus_cos;
                let cos_t = 1.0 - w;
                let sin_t = (w * (2.0 - w)).max(0.0).sqrt();
                let phi = 2.0 * PI * u.1;
                let local = Vec3A::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                Some(LightSample {
                    wi: Frame::new(to_sun).to_world(local),
                    distance: f32::INFINITY,
                    point: p,
                    value: luminance_cd_m2,
                    pdf: prob / (2.0 * PI * one_minus_cos),
                    is_delta: false,
                })
            }
            Light::Sky {
                luminance_cd_m2,
                model,
            } => {
                let (wi, pdf) = match &self.sky_sampler {
                    Some(s) => {
                        let (wi, pdf) = s.sample(n, u);
                        (wi, prob * pdf)
                    }
                    None => {
                        let wi = Frame::new(n).to_world(cosine_hemisphere(u.0, u.1));
                        (wi, prob * wi.dot(n).max(0.0) / PI)
                    }
                };
                if pdf <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi,
                    distance: f32::INFINITY,
                    point: p,
                    value: luminance_cd_m2 * model.relative_luminance(wi),
                    pdf,
                    is_delta: false,
                })
            }
            Light::SkyMap => {
                let s = self.sky_map.as_ref()?;
                let (d, pdf) = s.distribution.sample(u);
                let value = s.map.radiance_map_frame(d);
                if pdf <= 0.0 || value == Vec3A::ZERO {
                    return None;
                }
                Some(LightSample {
                    wi: s.map.to_world(d),
                    distance: f32::INFINITY,
                    point: p,
                    value,
                    pdf: prob * pdf,
                    is_delta: false,
                })
            }
        }
    }
}

impl Light {
    /// The sun towards unit `to_sun` giving `normal_illuminance_lux` on a surface facing it.
    fn sun(to_sun: Vec3A, normal_illuminance_lux: Vec3A) -> Light {
        let radius = (crate::scene::SUN_ANGULAR_DIAMETER_DEG / 2.0).to_radians();
        // 1 − cos r = 2 sin²(r/2), in f64.
        let one_minus_cos = 2.0 * (radius / 2.0).sin().powi(2);
        let solid_angle = (std::f64::consts::TAU * one_minus_cos) as f32;
        Light::Sun {
            to_sun: to_sun.normalize_or(Vec3A::Y),
            one_minus_cos: one_minus_cos as f32,
            luminance_cd_m2: normal_illuminance_lux / solid_angle,
        }
    }
}

impl Light {
    /// What the light selection needs to know of it: `tables` are the photometric lights'
    /// tables, `surround_lux` the sky's estimate on a one-sided receiver.
    fn emitter(&self, tables: &[Arc<Distribution>], surround_lux: f32) -> Emitter {
        match *self {
            Light::Triangle {
                mesh,
                area,
                normal,
                p0,
                e1,
                e2,
                double_sided,
                ..
            } => Emitter::Triangle {
                mesh,
                area,
                normal,
                p0,
                e1,
                e2,
                double_sided,
            },
            Light::Point {
                position,
                intensity_cd,
            } => Emitter::Point {
                position,
                peak_cd: luminance(intensity_cd.into()),
                cone: None,
            },
            Light::Spot {
                position,
                direction,
                intensity_cd,
                scale,
                offset,
            } => {
                // Dark beyond the outer cone, cos outer = −offset / scale.
                let cos_outer = (-offset / scale).clamp(-1.0, 1.0);
                Emitter::Point {
                    position,
                    peak_cd: luminance(intensity_cd.into()),
                    cone: (cos_outer > 0.0).then(|| (direction, cos_outer.acos())),
                }
            }
            Light::Photometric {
                position,
                scale,
                table,
                ..
            } => Emitter::Point {
                position,
                peak_cd: luminance(scale.into()) * tables[table as usize].peak_cd() as f32,
                cone: None,
            },
            Light::Directional {
                direction,
                illuminance_lux,
            } => Emitter::Distant {
                to_light: -direction,
                normal_lux: luminance(illuminance_lux.into()),
            },
            Light::Sun {
                to_sun,
                one_minus_cos,
                luminance_cd_m2,
            } => Emitter::Distant {
                to_light: to_sun,
                // The disk's normal illuminance is L Ω, Ω = 2π (1 − cos of its radius).
                normal_lux: luminance(luminance_cd_m2.into()) * 2.0 * PI * one_minus_cos,
            },
            Light::Sky { .. } | Light::SkyMap => Emitter::Surround { lux: surround_lux },
        }
    }
}
