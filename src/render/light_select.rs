//! Which light a next-event estimate samples: with probability ∝ an estimate of each
//! light's unoccluded illuminance (lux) around the shading point
//! ([`LightSelection::Contribution`], the default), or ∝ the light's power as before
//! ([`LightSelection::Power`]).
//!
//! The lights are cut into at most [`MAX_GROUPS`] groups of consecutive light indices: the
//! triangles of one emissive mesh, one punctual light, one directional light, the sky
//! (emissive meshes, then punctual lights, are merged pairwise while there are more). Each
//! group is bounded once ([`Bound`]: a [`Cluster`] of total intensity, bounding sphere and
//! cone of normals — the orientation bounds of a light-BVH node, one level deep — or a
//! distant light's direction, or the sky's illuminance). The estimates are tabulated once
//! per render over a grid of cells covering the scene × [`BINS`] cones of receiver normals:
//! each entry bounds the group's illuminance over every receiver in the cell whose normal
//! lies in the cone (nearest distance, cosines widened by the cell's and the cone's angular
//! extent). A vertex reads the row of its cell and normal, so a pick costs a table read
//! and a sum over the groups, whatever the lights. A group is picked with probability
//! `(1 − DEFENSIVE) · estimate / Σ estimates + DEFENSIVE · power share`, then a light inside
//! it ∝ power. The defensive share keeps every light that has power selectable wherever it
//! is (the estimates ignore occlusion and shading), so the estimator stays unbiased; the
//! probability an estimator divides by is computed from the same row by the same
//! arithmetic as the pick. Where every group's probability is within [`NEAR_POWER`] of its
//! power share, the row is marked to use the power selection, which costs less per pick; a
//! scene whose rows are all so, or whose lights form one group (one emissive mesh, or a
//! single light), keeps the power selection, at its cost. A new kind of light needs an
//! [`Emitter`] arm (what the light set tells the selection about it).

use glam::Vec3A;
use rayon::prelude::*;
use std::f32::consts::{FRAC_PI_2, PI};

/// How a light is chosen per estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LightSelection {
    /// ∝ the light's power (its flux, or for the sky and directional lights the flux through
    /// the scene's bounding sphere).
    Power,
    /// ∝ an estimate of its unoccluded illuminance around the shading point, with a
    /// defensive share ∝ power.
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

/// Most groups per light set.
pub const MAX_GROUPS: usize = 32;

/// Share of the choice made ∝ power whatever the estimates say.
pub const DEFENSIVE: f32 = 0.1;

/// Receiver-normal cones of the table: the 6 faces of a cube about the receiver.
pub const BINS: usize = 6;

/// Most cells of the grid.
const MAX_CELLS: usize = 4096;

/// Most floats of the table (cells × bins × (groups + 1)): small enough to stay in a core's
/// second-level cache, since every vertex reads a row at a random place in it.
const MAX_TABLE_FLOATS: usize = 24 * 1024;

/// What the selection knows of one light: where it is, which way and how strongly it
/// shines, enough to bound it and a group of its kind ([`Cluster::of`]) and to group an
/// emissive mesh's triangles.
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
    /// A light at a point (point, spot, photometric): its largest intensity (cd) and, if
    /// it is dark outside a cone, the cone's unit axis and half-angle (rad).
    Point {
        position: Vec3A,
        peak_cd: f32,
        cone: Option<(Vec3A, f32)>,
    },
    /// A light from infinitely far away along unit `to_light` (directional, sun), of
    /// illuminance `normal_lux` on a surface facing it. Never merged.
    Distant { to_light: Vec3A, normal_lux: f32 },
    /// Light from all around (the sky, a map): its estimate for any one-sided receiver, lux.
    /// Never merged.
    Surround { lux: f32 },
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

/// cos(max(angle(a, b) − slack, 0)) for unit `a`, `b`, as a cosine factor: 0 beyond a right
/// angle.
fn widened_cos(a: Vec3A, b: Vec3A, slack: f32) -> f32 {
    let t = a.dot(b).clamp(-1.0, 1.0).acos() - slack;
    if t <= 0.0 {
        1.0
    } else if t >= FRAC_PI_2 {
        0.0
    } else {
        t.cos()
    }
}

/// The orientation and extent bounds of a set of lights at finite distance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cluster {
    center: Vec3A,
    /// Radius of the bounding sphere about `center`, m.
    radius: f32,
    /// Sum of the lights' luminous intensity towards their normals (an isotropic light: its
    /// mean intensity; a single punctual light: its peak), cd.
    intensity_cd: f32,
    /// Cone of emission directions: unit axis and half-angle ≤ π/2 (rad); None: every
    /// direction.
    cone: Option<(Vec3A, f32)>,
}

impl Cluster {
    /// The bound of `lights` of powers `power` (lm), None if one of them is distant.
    pub(crate) fn of(lights: &[Emitter], power: &[f32]) -> Option<Cluster> {
        if let [Emitter::Point {
            position,
            peak_cd,
            cone,
        }] = lights
        {
            return Some(Cluster {
                center: *position,
                radius: 0.0,
                intensity_cd: *peak_cd,
                cone: *cone,
            });
        }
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
                Emitter::Point { position, .. } => {
                    lo = lo.min(position);
                    hi = hi.max(position);
                    intensity += (pw / (4.0 * PI)) as f64;
                    all_directed = false;
                }
                Emitter::Distant { .. } | Emitter::Surround { .. } => return None,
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
                cone = Some((axis, cos_half.min(1.0).acos()));
            }
        }
        Some(Cluster {
            center: (lo + hi) * 0.5,
            radius: (hi - lo).length() * 0.5,
            intensity_cd: intensity as f32,
            cone,
        })
    }

    /// Bound of the unoccluded illuminance (lux) at any receiver within `cell_radius` of
    /// `cell_center` whose normal lies within `half_angle` of unit `axis`: intensity × the
    /// largest emitter-side and receiver-side cosines the bounds allow / the squared
    /// nearest distance (no less than the squared cluster radius, nor a quarter of the
    /// cell's).
    fn bound_lux(&self, cell_center: Vec3A, cell_radius: f32, axis: Vec3A, half_angle: f32) -> f32 {
        let d = self.center - cell_center;
        let dist = d.length();
        let reach = self.radius + cell_radius;
        let floor = self.radius.max(0.5 * cell_radius).max(1e-6);
        if dist <= reach {
            return self.intensity_cd / (floor * floor);
        }
        let wi = d / dist;
        // The half-angle the light's sphere subtends from anywhere in the cell.
        let spread = (reach / dist).min(1.0).asin();
        let cos_r = widened_cos(axis, wi, half_angle + spread);
        let cos_e = self
            .cone
            .map_or(1.0, |(a, half)| widened_cos(a, -wi, half + spread));
        let near = (dist - cell_radius).max(floor);
        self.intensity_cd * cos_e * cos_r / (near * near)
    }
}

/// What a group's estimate is made from.
#[derive(Debug, Clone, Copy)]
enum Bound {
    /// Lights at finite distance.
    Near(Cluster),
    /// One distant light along unit `to_light` of `normal_lux` on a surface facing it.
    Distant { to_light: Vec3A, normal_lux: f32 },
    /// The same estimate everywhere, lux.
    Surround(f32),
}

impl Bound {
    /// Bound of the unoccluded illuminance (lux) in a cell (centre, radius) on receivers
    /// whose normal lies in a cone (unit axis, half-angle).
    fn lux(&self, cell: (Vec3A, f32), cone: (Vec3A, f32)) -> f32 {
        match *self {
            Bound::Near(c) => c.bound_lux(cell.0, cell.1, cone.0, cone.1),
            Bound::Distant {
                to_light,
                normal_lux,
            } => normal_lux * widened_cos(cone.0, to_light, cone.1),
            Bound::Surround(lux) => lux,
        }
    }
}

/// Lights `start..end`.
#[derive(Debug, Clone, Copy)]
struct Group {
    start: u32,
    end: u32,
    bound: Bound,
}

/// The bin of unit normal `n`: its dominant axis and sign (a face of the cube about the
/// receiver).
#[inline(always)]
fn bin_of(n: Vec3A) -> usize {
    let a = n.abs();
    if a.x >= a.y && a.x >= a.z {
        (n.x < 0.0) as usize
    } else if a.y >= a.z {
        2 + (n.y < 0.0) as usize
    } else {
        4 + (n.z < 0.0) as usize
    }
}

/// Every bin's cone (unit axis, half-angle in rad) holding the normals [`bin_of`] puts in it:
/// a face's axis and the angle to its corners.
fn bin_cones() -> [(Vec3A, f32); BINS] {
    let axes = [Vec3A::X, Vec3A::Y, Vec3A::Z];
    // A little wider than exact: rounding must not leave a normal outside its cone.
    let half = (1.0f32 / 3.0f32.sqrt()).acos() * 1.001;
    std::array::from_fn(|bin| {
        let s = if bin % 2 == 1 { -1.0 } else { 1.0 };
        (axes[bin / 2] * s, half)
    })
}

/// Per cell of a grid over the scene and per receiver-normal bin, each group's selection
/// probability.
struct Table {
    /// Every row is a [`POWER_ROW`]: the selection is the power selection everywhere.
    all_power: bool,
    lo: Vec3A,
    /// Cells per metre along each axis.
    inv_cell: Vec3A,
    dims: [u32; 3],
    /// Floats per row: one per group.
    stride: usize,
    /// Per cell, [`ROWS_PER_CELL`] rows: one per bin for one-sided receivers, then one per
    /// axis for two-sided receivers (whose normal's bin and its opposite count together).
    rows: Vec<f32>,
}

/// The first entry of a row whose receivers use the power selection: every group's
/// probability there is within [`NEAR_POWER`] (relative) of its power share.
const POWER_ROW: f32 = -1.0;

/// Relative difference from the power shares under which a row uses the power selection.
const NEAR_POWER: f32 = 0.05;

/// Rows of the table per cell.
const ROWS_PER_CELL: usize = BINS + BINS / 2;

impl Table {
    /// The table of `groups` of power shares `share` over the box `lo..hi`.
    fn new(lo: Vec3A, hi: Vec3A, groups: &[Group], share: &[f32]) -> Table {
        let stride = groups.len();
        let max_cells = (MAX_TABLE_FLOATS / (ROWS_PER_CELL * stride)).clamp(1, MAX_CELLS);
        let extent = (hi - lo).max(Vec3A::splat(1e-3));
        let count = |h: f32| -> usize {
            extent
                .to_array()
                .iter()
                .map(|&e| ((e / h).ceil() as usize).max(1))
                .product()
        };
        // The smallest cubic cell that keeps within the cap.
        let mut h = extent.max_element();
        while h > 1e-4 && count(h * 0.95) <= max_cells {
            h *= 0.95;
        }
        let dims = extent.to_array().map(|e| ((e / h).ceil() as u32).max(1));
        let cell = extent / Vec3A::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let cell_radius = 0.5 * cell.length();
        let cones = bin_cones();
        let cells = (dims[0] * dims[1] * dims[2]) as usize;
        // Estimates into probabilities: (1 − DEFENSIVE) · e / Σ e + DEFENSIVE · share, or the
        // shares alone where every estimate is zero.
        let normalise = |e: &[f32], out: &mut [f32]| {
            let total: f32 = e.iter().sum();
            let k = (total > 0.0 && total.is_finite()).then(|| (1.0 - DEFENSIVE) / total);
            for ((o, &eg), &sg) in out.iter_mut().zip(e).zip(share) {
                *o = match k {
                    Some(k) => eg * k + DEFENSIVE * sg,
                    None => sg,
                };
            }
            // Close to the power selection everywhere in the row: marked to use it, which
            // costs less per pick and changes the variance by next to nothing.
            let near_power = out
                .iter()
                .zip(share)
                .all(|(&q, &sg)| (q - sg).abs() <= NEAR_POWER * sg);
            if near_power {
                out[0] = POWER_ROW;
            }
        };
        let mut rows = vec![0.0f32; cells * ROWS_PER_CELL * stride];
        rows.par_chunks_mut(ROWS_PER_CELL * stride)
            .enumerate()
            .for_each(|(c, out)| {
                let (x, y, z) = (
                    c as u32 % dims[0],
                    (c as u32 / dims[0]) % dims[1],
                    c as u32 / (dims[0] * dims[1]),
                );
                let center =
                    lo + cell * (Vec3A::new(x as f32, y as f32, z as f32) + Vec3A::splat(0.5));
                let mut estimates = vec![0.0f32; BINS * stride];
                for (e, &cone) in estimates.chunks_mut(stride).zip(&cones) {
                    for (g, group) in groups.iter().enumerate() {
                        let lux = group.bound.lux((center, cell_radius), cone);
                        // NaN and negative estimates, and lights that cannot be picked at
                        // all, count as nothing.
                        e[g] = if share[g] > 0.0 && lux > 0.0 && lux.is_finite() {
                            lux
                        } else {
                            0.0
                        };
                    }
                }
                let (one_sided, two_sided) = out.split_at_mut(BINS * stride);
                for (e, o) in estimates.chunks(stride).zip(one_sided.chunks_mut(stride)) {
                    normalise(e, o);
                }
                for (axis, o) in two_sided.chunks_mut(stride).enumerate() {
                    let (front, back) = (
                        &estimates[2 * axis * stride..][..stride],
                        &estimates[(2 * axis + 1) * stride..][..stride],
                    );
                    let both: Vec<f32> = front.iter().zip(back).map(|(a, b)| a + b).collect();
                    normalise(&both, o);
                }
            });
        let all_power = rows.chunks(stride).all(|row| row[0] == POWER_ROW);
        Table {
            all_power,
            lo,
            inv_cell: Vec3A::ONE / cell,
            dims,
            stride,
            rows,
        }
    }

    /// The group probabilities of receiver `r` (a point outside the grid reads its nearest
    /// cell).
    #[inline(always)]
    fn row(&self, r: &Receiver) -> &[f32] {
        let c = (r.p - self.lo) * self.inv_cell;
        // `as` saturates: negative and NaN coordinates read cell 0.
        let x = (c.x as u32).min(self.dims[0] - 1);
        let y = (c.y as u32).min(self.dims[1] - 1);
        let z = (c.z as u32).min(self.dims[2] - 1);
        let cell = ((z * self.dims[1] + y) * self.dims[0] + x) as usize;
        let bin = bin_of(r.n);
        let row = if r.two_sided { BINS + bin / 2 } else { bin };
        let at = (cell * ROWS_PER_CELL + row) * self.stride;
        &self.rows[at..at + self.stride]
    }
}

/// The selection over a light set's lights.
pub(crate) struct Selector {
    mode: LightSelection,
    groups: Vec<Group>,
    /// Per group, 1 / the sum of its lights' power-selection probabilities.
    inv_power_share: Vec<f32>,
    /// Per light, its group.
    light_group: Vec<u32>,
    /// The group probabilities, when there is more than one group.
    table: Option<Table>,
}

/// Whether a light may be merged with its neighbours into a cluster group.
fn mergeable(l: &Emitter) -> bool {
    matches!(l, Emitter::Triangle { .. } | Emitter::Point { .. })
}

impl Selector {
    /// The groups of `lights`, whose power-selection probabilities are `probability` and
    /// powers `power` (lm); receivers lie (mostly) in the box `bounds`.
    pub(crate) fn new(
        lights: &[Emitter],
        power: &[f32],
        probability: &[f32],
        bounds: (Vec3A, Vec3A),
    ) -> Selector {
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
        // Too many groups for one table row: merge neighbours pairwise, triangles first.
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
        let mut power_share = Vec::with_capacity(runs.len());
        for (g, &(s, e)) in runs.iter().enumerate() {
            light_group[s..e].fill(g as u32);
            let share: f64 = probability[s..e].iter().map(|&p| p as f64).sum();
            let bound = match lights[s] {
                Emitter::Distant {
                    to_light,
                    normal_lux,
                } => Bound::Distant {
                    to_light,
                    normal_lux,
                },
                Emitter::Surround { lux } => Bound::Surround(lux),
                _ => match Cluster::of(&lights[s..e], &power[s..e]) {
                    Some(c) => Bound::Near(c),
                    None => Bound::Surround(0.0),
                },
            };
            groups.push(Group {
                start: s as u32,
                end: e as u32,
                bound,
            });
            power_share.push(share as f32);
        }
        let table = (groups.len() > 1)
            .then(|| Table::new(bounds.0, bounds.1, &groups, &power_share))
            .filter(|t| !t.all_power);
        Selector {
            mode: LightSelection::default(),
            groups,
            inv_power_share: power_share.iter().map(|&s| 1.0 / s).collect(),
            light_group,
            table,
        }
    }

    /// Choose by `mode` from now on.
    pub(crate) fn set_mode(&mut self, mode: LightSelection) {
        self.mode = mode;
    }

    /// The group probabilities at `r`, None where the choice is the power selection's (by
    /// `mode`, with one group, or in a row marked [`POWER_ROW`]).
    #[inline(always)]
    fn weights(&self, r: &Receiver) -> Option<&[f32]> {
        if self.mode != LightSelection::Contribution {
            return None;
        }
        let row = self.table.as_ref()?.row(r);
        (row[0] != POWER_ROW).then_some(row)
    }

    /// Pick a light for `r` with `u` ∈ [0, 1): (index, probability). `power_choice` is the
    /// power selection restricted to lights `start..end`, given a number in [0, 1) over that
    /// range: (index, its power-selection probability).
    #[inline]
    pub(crate) fn choose(
        &self,
        r: &Receiver,
        u: f32,
        power_choice: impl Fn(usize, usize, f32) -> (usize, f32),
    ) -> Option<(usize, f32)> {
        let n_lights = self.light_group.len();
        if n_lights == 0 {
            return None;
        }
        let Some(q) = self.weights(r) else {
            return Some(power_choice(0, n_lights, u));
        };
        // The last group of positive probability whose interval starts at or below u: the
        // one whose interval holds u (the last one if rounding leaves u past the total).
        // Without an early exit the loop has no branch on u to mispredict.
        let (mut acc, mut below) = (0.0f32, 0.0f32);
        let mut pick = usize::MAX;
        for (g, &qg) in q.iter().enumerate() {
            let starts_below = qg > 0.0 && acc <= u;
            pick = if starts_below { g } else { pick };
            below = if starts_below { acc } else { below };
            acc += qg;
        }
        let g = (pick != usize::MAX).then_some(pick)?;
        let qg = q[g];
        let group = &self.groups[g];
        let u_in = ((u - below) / qg).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
        let (i, p_power) = power_choice(group.start as usize, group.end as usize, u_in);
        Some((i, qg * (p_power * self.inv_power_share[g])))
    }

    /// The probability that [`Self::choose`] picks light `index` for `r`, given its
    /// power-selection probability `p_power`.
    #[inline]
    pub(crate) fn probability(&self, r: &Receiver, index: usize, p_power: f32) -> f32 {
        let Some(q) = self.weights(r) else {
            return p_power;
        };
        let g = self.light_group[index] as usize;
        let (qg, inv_share) = (q[g], self.inv_power_share[g]);
        if qg <= 0.0 || !inv_share.is_finite() {
            return 0.0;
        }
        qg * (p_power * inv_share)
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

    /// Every normal falls in the bin whose cone holds it.
    #[test]
    fn normals_fall_inside_their_bin_cone() {
        let cones = bin_cones();
        let mut s = Sampler::new(5, Stream::Pixel(1), 0);
        let mut seen = [false; BINS];
        for _ in 0..20000 {
            let z = 2.0 * s.next_f32() - 1.0;
            let phi = 2.0 * PI * s.next_f32();
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let n = Vec3A::new(rho * phi.cos(), z, rho * phi.sin());
            let b = bin_of(n);
            seen[b] = true;
            let (axis, half) = cones[b];
            assert!(
                axis.dot(n).clamp(-1.0, 1.0).acos() <= half,
                "{n} outside bin {b}"
            );
        }
        assert!(seen.iter().all(|&x| x), "{seen:?}");
    }

    /// A cell's bound of a point or spot light is at least the illuminance I cos θ / d² (and
    /// the glTF spot falloff) at any receiver in the cell with its normal in the bin.
    #[test]
    fn cell_bounds_hold_for_punctual_lights() {
        let cones = bin_cones();
        let mut s = Sampler::new(9, Stream::Pixel(2), 0);
        let center = Vec3A::new(0.3, -0.2, 0.5);
        let half = Vec3A::new(0.2, 0.15, 0.25);
        let cell_radius = half.length();
        for trial in 0..400 {
            let (a, b) = s.next_2d();
            let c = s.next_f32();
            let light = Vec3A::new(a * 6.0 - 3.0, b * 6.0 - 3.0, c * 6.0 - 3.0);
            if (light - center).length() <= 1.01 * cell_radius {
                continue;
            }
            let spot_axis = (center - light).normalize();
            let cone = (trial % 2 == 1).then_some((spot_axis, 0.4f32));
            let cluster = Cluster::of(
                &[Emitter::Point {
                    position: light,
                    peak_cd: 100.0,
                    cone,
                }],
                &[1.0],
            )
            .unwrap();
            for _ in 0..50 {
                let (u, v) = s.next_2d();
                let w = s.next_f32();
                let p = center + half * Vec3A::new(2.0 * u - 1.0, 2.0 * v - 1.0, 2.0 * w - 1.0);
                let z = 2.0 * s.next_f32() - 1.0;
                let phi = 2.0 * PI * s.next_f32();
                let rho = (1.0 - z * z).max(0.0).sqrt();
                let n = Vec3A::new(rho * phi.cos(), z, rho * phi.sin());
                let d = light - p;
                let wi = d.normalize();
                // The spot's intensity is zero outside its cone.
                let falloff = match cone {
                    Some((axis, angle)) if axis.dot(-wi) < angle.cos() => 0.0,
                    _ => 1.0,
                };
                let exact = 100.0 * falloff * n.dot(wi).max(0.0) / d.length_squared();
                let (axis, half_angle) = cones[bin_of(n)];
                let bound = cluster.bound_lux(center, cell_radius, axis, half_angle);
                assert!(
                    bound >= exact * 0.9999,
                    "light at {light}, receiver {p} {n}: bound {bound} < {exact}"
                );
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
