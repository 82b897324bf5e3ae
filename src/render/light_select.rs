//! Which light a next-event estimate samples: with probability ∝ an estimate of each
//! light's unoccluded illuminance (lux) at the shading point ([`LightSelection::Contribution`],
//! the default), or ∝ the light's power as before ([`LightSelection::Power`]).
//!
//! The lights are cut into at most [`MAX_GROUPS`] groups of consecutive light indices: the
//! triangles of one emissive mesh, one punctual light, the directional lights, the sky
//! (emissive meshes, then punctual lights, are merged pairwise while there are more). At a
//! shading point every group's estimate is evaluated — a light alone supplies its own
//! ([`Estimates::estimate_lux`]: a point light I cos θ/d², a directional light E cos θ, the sky its
//! unoccluded illuminance, ...), a merged group the estimate of its [`Cluster`] bound (total
//! intensity, bounding sphere, cone of normals: the orientation bounds of a light BVH node,
//! one level deep) — and a group is picked with probability
//! `(1 − DEFENSIVE) · estimate / Σ estimates + DEFENSIVE · power share`, then a light inside
//! it ∝ power. The defensive share keeps every light that has power selectable wherever it
//! is (the estimates ignore occlusion and shading normals), so the estimator stays unbiased;
//! the probability an estimator divides by is computed by the same function that sampled.
//! A scene whose lights form one group (one emissive mesh, or a single light) keeps the
//! power selection, at its cost. A new kind of light needs an arm in
//! the light set's [`Estimates::estimate_lux`] (and an [`Emitter`] for [`Cluster::of`]).

use glam::Vec3A;
use std::f32::consts::PI;

/// How a light is chosen per estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LightSelection {
    /// ∝ the light's power (its flux, or for the sky and directional lights the flux through
    /// the scene's bounding sphere).
    Power,
    /// ∝ an estimate of its unoccluded illuminance at the shading point, with a defensive
    /// share ∝ power.
    #[default]
    Contribution,
}

impl LightSelection {
    /// The name used by `--light-selection` and the report.
    pub fn name(self) -> &'static str {
        match self {
            LightSelection::Power => "power",
            LightSelection::Contribution => "contribution",
        }
    }
}

/// Most groups evaluated per estimate.
pub const MAX_GROUPS: usize = 32;

/// Share of the choice made ∝ power whatever the estimates say.
pub const DEFENSIVE: f32 = 0.1;

/// What the selection knows of one light: where it is and which way it faces, enough to
/// bound a group of them ([`Cluster::of`]) and to group an emissive mesh's triangles.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Emitter {
    /// Emissive triangle `p0`, `p0 + e1`, `p0 + e2` of mesh `mesh`.
    Triangle {
        mesh: u32,
        area: f32,
        normal: Vec3A,
        p0: Vec3A,
        e1: Vec3A,
        e2: Vec3A,
        double_sided: bool,
    },
    /// A light at a point (point, spot, photometric).
    Point { position: Vec3A },
    /// A light from infinitely far away (directional, sun, sky): never merged, never bound.
    Distant,
}

/// Each light's own estimate of its unoccluded illuminance at a receiver, lux (the light set
/// supplies it; the selection only weighs the estimates).
pub(crate) trait Estimates {
    fn estimate_lux(&self, index: usize, r: &Receiver) -> f32;
}

/// The shading point a light is chosen for.
#[derive(Debug, Clone, Copy)]
pub struct Receiver {
    /// Where the shadow rays start.
    pub p: Vec3A,
    /// Unit shading normal.
    pub n: Vec3A,
    /// Receives light from both sides (a transmitting surface).
    pub two_sided: bool,
}

impl Receiver {
    /// The cosine factor of light arriving along unit `wi`.
    #[inline(always)]
    pub(crate) fn cos(&self, wi: Vec3A) -> f32 {
        let c = self.n.dot(wi);
        if self.two_sided {
            c.abs()
        } else {
            c.max(0.0)
        }
    }
}

/// The orientation and extent bounds of a set of lights: everything a contribution estimate
/// at a distance needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cluster {
    center: Vec3A,
    /// Radius of the bounding sphere about `center`, m.
    radius: f32,
    /// Sum of the lights' luminous intensity towards their normals (an isotropic light: its
    /// mean intensity), cd.
    intensity_cd: f32,
    /// Cone of emission normals (axis, cos and sin of its half-angle ≤ π/2); None: every
    /// direction.
    cone: Option<(Vec3A, f32, f32)>,
}

/// cos(max(t − r, 0)) from cos t and the cosine and sine of r ≥ 0.
#[inline(always)]
fn cos_reduced(cos_t: f32, cos_r: f32, sin_r: f32) -> f32 {
    if cos_t >= cos_r {
        return 1.0;
    }
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    cos_t * cos_r + sin_t * sin_r
}

impl Cluster {
    /// The bound of `lights` of powers `power` (lm), None if one of them is a distant light.
    pub(crate) fn of(lights: &[Emitter], power: &[f32]) -> Option<Cluster> {
        let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
        let mut intensity = 0.0f64;
        let mut axis_sum = Vec3A::ZERO;
        let mut all_directed = true;
        let mut normals = Vec::new();
        for (l, &pw) in lights.iter().zip(power) {
            match *l {
                Emitter::Triangle {
                    p0,
                    e1,
                    e2,
                    double_sided,
                    normal,
                    area,
                    ..
                } => {
                    for q in [p0, p0 + e1, p0 + e2] {
                        lo = lo.min(q);
                        hi = hi.max(q);
                    }
                    // Power is π A L per face.
                    let sides = if double_sided { 2.0 } else { 1.0 };
                    intensity += (pw / (PI * sides)) as f64;
                    if double_sided || area <= 0.0 {
                        all_directed = false;
                    } else {
                        axis_sum += normal * pw;
                        normals.push(normal);
                    }
                }
                Emitter::Point { position } => {
                    lo = lo.min(position);
                    hi = hi.max(position);
                    intensity += (pw / (4.0 * PI)) as f64;
                    all_directed = false;
                }
                Emitter::Distant => return None,
            }
        }
        if lo.x > hi.x {
            return None;
        }
        let mut cone = None;
        let axis = axis_sum.normalize_or_zero();
        if all_directed && axis != Vec3A::ZERO {
            let cos_half = normals.iter().fold(1.0f32, |c, n| c.min(axis.dot(*n)));
            // Wider than a hemisphere: treated as every direction.
            if cos_half > 0.0 {
                cone = Some((axis, cos_half, (1.0 - cos_half * cos_half).max(0.0).sqrt()));
            }
        }
        Some(Cluster {
            center: (lo + hi) * 0.5,
            radius: (hi - lo).length() * 0.5,
            intensity_cd: intensity as f32,
            cone,
        })
    }

    /// Estimated unoccluded illuminance at `r`, lux: intensity × the largest emitter-side
    /// and receiver-side cosines the bounds allow / the squared distance to the centre (no
    /// less than the squared radius).
    #[inline]
    pub(crate) fn estimate_lux(&self, r: &Receiver) -> f32 {
        let d = self.center - r.p;
        let dist2 = d.length_squared();
        let dist2_eff = dist2.max(self.radius * self.radius).max(1e-12);
        let dist = dist2.sqrt();
        if dist <= self.radius || dist <= 0.0 {
            return self.intensity_cd / dist2_eff;
        }
        let wi = d / dist;
        // The half-angle the bounding sphere subtends.
        let sin_b = self.radius / dist;
        let cos_b = (1.0 - sin_b * sin_b).max(0.0).sqrt();
        let cos_r = cos_reduced(
            if r.two_sided {
                r.n.dot(wi).abs()
            } else {
                r.n.dot(wi)
            },
            cos_b,
            sin_b,
        )
        .max(0.0);
        let cos_e = match self.cone {
            None => 1.0,
            Some((axis, cc, sc)) => {
                // The cone widened by the sphere's half-angle (both ≤ π/2).
                let (cw, sw) = (cc * cos_b - sc * sin_b, sc * cos_b + cc * sin_b);
                cos_reduced(axis.dot(-wi), cw, sw).max(0.0)
            }
        };
        self.intensity_cd * cos_e * cos_r / dist2_eff
    }
}

/// How a group estimates its contribution.
#[derive(Debug, Clone, Copy)]
enum Estimate {
    /// One light: its own estimate.
    Single(u32),
    /// Several: their bound's.
    Cluster(Cluster),
}

/// Lights `start..end`.
#[derive(Debug, Clone, Copy)]
struct Group {
    start: u32,
    end: u32,
    /// Sum of the lights' power-selection probabilities.
    power_share: f32,
    estimate: Estimate,
}

/// The selection over a light set's lights.
pub(crate) struct Selector {
    mode: LightSelection,
    groups: Vec<Group>,
    /// Per light, its group.
    light_group: Vec<u32>,
    /// Per light, its power (lm).
    pub(crate) power: Vec<f32>,
}

/// Whether a light may be merged with its neighbours into a cluster group.
fn mergeable(l: &Emitter) -> bool {
    !matches!(l, Emitter::Distant)
}

impl Selector {
    /// The groups of `lights`, whose power-selection probabilities are `probability` and
    /// powers `power` (lm).
    pub(crate) fn new(lights: &[Emitter], power: &[f32], probability: &[f32]) -> Selector {
        // One run per emissive mesh, one per other light.
        let mut runs: Vec<(usize, usize)> = Vec::new();
        for (i, l) in lights.iter().enumerate() {
            let same_mesh = match (runs.last(), l) {
                (Some(&(s, _)), Emitter::Triangle { mesh, .. }) => {
                    matches!(lights[s], Emitter::Triangle { mesh: m, .. } if m == *mesh)
                }
                _ => false,
            };
            match runs.last_mut() {
                Some(r) if same_mesh => r.1 = i + 1,
                _ => runs.push((i, i + 1)),
            }
        }
        // Too many to evaluate at every vertex: merge neighbours pairwise, triangles
        // first.
        for triangles_only in [true, false] {
            while runs.len() > MAX_GROUPS {
                let kind_ok = |r: &(usize, usize)| {
                    mergeable(&lights[r.0])
                        && (!triangles_only || matches!(lights[r.0], Emitter::Triangle { .. }))
                };
                let mut merged = Vec::with_capacity(runs.len());
                let mut changed = false;
                let mut i = 0;
                while i < runs.len() {
                    if i + 1 < runs.len() && kind_ok(&runs[i]) && kind_ok(&runs[i + 1]) {
                        merged.push((runs[i].0, runs[i + 1].1));
                        changed = true;
                        i += 2;
                    } else {
                        merged.push(runs[i]);
                        i += 1;
                    }
                }
                runs = merged;
                if !changed {
                    break;
                }
            }
        }
        let mut light_group = vec![0u32; lights.len()];
        let mut groups = Vec::with_capacity(runs.len());
        for (g, &(s, e)) in runs.iter().enumerate() {
            light_group[s..e].fill(g as u32);
            let share: f64 = probability[s..e].iter().map(|&p| p as f64).sum();
            let estimate = if e - s == 1 && !matches!(lights[s], Emitter::Triangle { .. }) {
                Estimate::Single(s as u32)
            } else {
                match Cluster::of(&lights[s..e], &power[s..e]) {
                    Some(c) => Estimate::Cluster(c),
                    None => Estimate::Single(s as u32),
                }
            };
            groups.push(Group {
                start: s as u32,
                end: e as u32,
                power_share: share as f32,
                estimate,
            });
        }
        Selector {
            mode: LightSelection::default(),
            groups,
            light_group,
            power: power.to_vec(),
        }
    }

    /// Choose by `mode` from now on.
    pub(crate) fn set_mode(&mut self, mode: LightSelection) {
        self.mode = mode;
    }

    /// Whether choices depend on the receiver (else they are the power selection's).
    #[inline(always)]
    fn by_contribution(&self) -> bool {
        self.mode == LightSelection::Contribution && self.groups.len() > 1
    }

    /// Every group's selection probability at `r` into `q` (the first `groups.len()`).
    #[inline]
    fn group_probabilities(&self, set: &impl Estimates, r: &Receiver, q: &mut [f32; MAX_GROUPS]) {
        let mut total = 0.0f32;
        for (g, group) in self.groups.iter().enumerate() {
            let e = match &group.estimate {
                Estimate::Single(i) => set.estimate_lux(*i as usize, r),
                Estimate::Cluster(c) => c.estimate_lux(r),
            };
            // NaN and negative estimates count as nothing.
            let e = if e > 0.0 && e.is_finite() && group.power_share > 0.0 {
                e
            } else {
                0.0
            };
            q[g] = e;
            total += e;
        }
        let n = self.groups.len();
        if total > 0.0 && total.is_finite() {
            let k = (1.0 - DEFENSIVE) / total;
            for (qg, group) in q[..n].iter_mut().zip(&self.groups) {
                *qg = *qg * k + DEFENSIVE * group.power_share;
            }
        } else {
            for (qg, group) in q[..n].iter_mut().zip(&self.groups) {
                *qg = group.power_share;
            }
        }
    }

    /// Pick a light for `r` with `u` ∈ [0, 1): (index, probability). `power_choice` is the
    /// power selection restricted to lights `start..end`, given a number in [0, 1) over that
    /// range: (index, its power-selection probability).
    #[inline]
    pub(crate) fn choose(
        &self,
        set: &impl Estimates,
        r: &Receiver,
        u: f32,
        power_choice: impl Fn(usize, usize, f32) -> (usize, f32),
    ) -> Option<(usize, f32)> {
        let n_lights = self.light_group.len();
        if n_lights == 0 {
            return None;
        }
        if !self.by_contribution() {
            return Some(power_choice(0, n_lights, u));
        }
        let mut q = [0.0f32; MAX_GROUPS];
        self.group_probabilities(set, r, &mut q);
        let n = self.groups.len();
        let mut acc = 0.0f32;
        let mut pick = None;
        for g in 0..n {
            if q[g] <= 0.0 {
                continue;
            }
            let next = acc + q[g];
            pick = Some((g, acc));
            if u < next {
                break;
            }
            acc = next;
        }
        let (g, below) = pick?;
        let group = &self.groups[g];
        let u_in = ((u - below) / q[g]).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
        let (i, p_power) = power_choice(group.start as usize, group.end as usize, u_in);
        Some((i, q[g] * (p_power / group.power_share)))
    }

    /// The probability that [`Self::choose`] picks light `index` for `r`, given its
    /// power-selection probability `p_power`.
    #[inline]
    pub(crate) fn probability(
        &self,
        set: &impl Estimates,
        r: &Receiver,
        index: usize,
        p_power: f32,
    ) -> f32 {
        if !self.by_contribution() {
            return p_power;
        }
        let mut q = [0.0f32; MAX_GROUPS];
        self.group_probabilities(set, r, &mut q);
        let g = self.light_group[index] as usize;
        let group = &self.groups[g];
        if q[g] <= 0.0 || group.power_share <= 0.0 {
            return 0.0;
        }
        q[g] * (p_power / group.power_share)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::light::LightSet;
    use crate::render::sampler::{Sampler, Stream};
    use crate::scene::Light as LightDesc;
    use glam::Vec3;

    /// The default scene (several emissive meshes) with a sky, a point, a spot and a
    /// directional light.
    fn lights() -> LightSet {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.gltf");
        let mut desc = crate::scene::load(std::path::Path::new(path)).unwrap();
        desc.sky_cd_m2 = Some([300.0, 320.0, 400.0]);
        desc.lights.extend([
            LightDesc::Point {
                name: "p".into(),
                position: Vec3::new(0.5, 1.5, 0.2),
                intensity_cd: [50.0, 40.0, 30.0],
            },
            LightDesc::Spot {
                name: "s".into(),
                position: Vec3::new(-0.5, 2.0, 0.0),
                direction: Vec3::NEG_Y,
                intensity_cd: [80.0; 3],
                inner_cone_rad: 0.3,
                outer_cone_rad: 0.6,
            },
            LightDesc::Directional {
                name: "d".into(),
                direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
                illuminance_lux: [1000.0; 3],
            },
        ]);
        LightSet::new(&desc, 5.0)
    }

    /// At receivers all over the scene, facing every way: the probabilities of all lights
    /// sum to 1, each is at least the defensive share of its power probability, and every
    /// pick reports exactly the probability [`LightSet::probability`] gives its light.
    #[test]
    fn picks_report_the_probability_of_their_light() {
        let set = lights();
        assert!(
            set.selector.groups.len() > 4,
            "{}",
            set.selector.groups.len()
        );
        let mut s = Sampler::new(3, Stream::Pixel(0), 0);
        for _ in 0..200 {
            let (a, b) = s.next_2d();
            let (c, d) = s.next_2d();
            let p = Vec3A::new(a * 6.0 - 3.0, b * 3.0, c * 6.0 - 3.0);
            let z = 2.0 * d - 1.0;
            let phi = 2.0 * PI * s.next_f32();
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let n = Vec3A::new(rho * phi.cos(), z, rho * phi.sin());
            let r = Receiver {
                p,
                n,
                two_sided: s.next_f32() < 0.3,
            };
            let probs: Vec<f32> = (0..set.lights.len())
                .map(|i| set.probability(i, &r))
                .collect();
            let total: f64 = probs.iter().map(|&p| p as f64).sum();
            assert!((total - 1.0).abs() < 1e-4, "Σ p = {total}");
            for (i, &p) in probs.iter().enumerate() {
                assert!(
                    p >= 0.999 * DEFENSIVE * set.probability[i],
                    "light {i}: {p} < defensive share of {}",
                    set.probability[i]
                );
            }
            for _ in 0..20 {
                let (i, p) = set.choose(s.next_f32(), &r).unwrap();
                assert_eq!(p.to_bits(), probs[i].to_bits(), "light {i}");
            }
        }
    }

    /// The power selection's probabilities do not depend on the receiver.
    #[test]
    fn power_selection_is_the_power_table() {
        let mut set = lights();
        set.set_selection(LightSelection::Power);
        let r = Receiver {
            p: Vec3A::ONE,
            n: Vec3A::Y,
            two_sided: false,
        };
        for i in 0..set.lights.len() {
            assert_eq!(set.probability(i, &r), set.probability[i]);
        }
    }
}
