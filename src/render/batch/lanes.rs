//! The path vertices of a batch in structure-of-arrays lanes, and the stage work that runs
//! over them as loops the compiler vectorises (8 paths per instruction on the x86-64-v3
//! build): making each vertex (shading frame, the BSDF at the view direction, the ray
//! origin), each light point on a triangle of constant emission (the light samples of most
//! scenes), each light sample's BSDF value, MIS weight and contribution, and each path's
//! BSDF-sampled continuation with its value and pdf. Lane `i` is the `i`-th live path of
//! the batch: the executor ([`super`]) puts a vertex's inputs into the lane of the path's
//! position after compaction. Every lane computes exactly what the stages of
//! [`crate::render::vertex`] compute (glam's order of operations included, branches turned
//! into selects), so the batch test still requires the same bits.
// The `!(x <= 0.0)` tests are the scalar code's `x <= 0.0` early returns, NaN included.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::Vec3A;

use crate::render::bsdf::lanes::{BsdfInputLanes, BsdfLanes};
use crate::render::bsdf::Bsdf;
use crate::render::light::{FlatTriangle, LightSample};
use crate::render::shading::SurfacePoint;
use crate::render::simd::{dot, get, maxps, put, Lane3, LANES};
use crate::render::vertex::{Vertex, RAY_EPSILON_REL};

/// Lanes are processed in multiples of this: each kernel is compiled for 8, 16, …, 64 lanes
/// (a constant trip count is what lets the compiler vectorise it), so a wave pays for at
/// most 7 idle lanes.
const GROUP: usize = 8;

/// Per-lane state of one batch's sampling stage.
pub(super) struct Lanes {
    /// Shading frame: tangent, bitangent, normal (each x, y, z by lane).
    frame: [Lane3; 3],
    /// Geometric normal on the side the path arrived from.
    ng: Lane3,
    bsdf: BsdfLanes,
    /// Path throughput (the path's own copy is the reference between stages).
    beta: Lane3,
    /// Where the vertex's rays start (`spawn_origin`), and where those that leave through
    /// the surface start (`origin_towards`).
    origin: Lane3,
    origin_below: Lane3,
    /// Inputs of [`Self::vertices`]: the surface point, the direction back along the
    /// path, and the surface's BSDF.
    sp_p: Lane3,
    sp_ng: Lane3,
    sp_ns: Lane3,
    wo: Lane3,
    bsdf_in: BsdfInputLanes,
    /// This lane samples a triangle light of constant emission in
    /// [`Self::triangle_lights`] (then `tri_*` hold the triangle, its selection
    /// probability and the two numbers of the point).
    tri_on: [bool; LANES],
    tri_p0: Lane3,
    tri_e1: Lane3,
    tri_e2: Lane3,
    tri_ng: Lane3,
    tri_emission: Lane3,
    tri_area: [f32; LANES],
    tri_one_sided: [bool; LANES],
    tri_prob: [f32; LANES],
    tri_u: [[f32; LANES]; 2],
    /// This lane has a light sample (then `light_*` and `shadow_tfar` hold it).
    light_on: [bool; LANES],
    light_wi: Lane3,
    light_value: Lane3,
    light_pdf: [f32; LANES],
    light_delta: [bool; LANES],
    shadow_tfar: [f32; LANES],
    /// Outputs of [`Self::light_contributions`].
    contrib: Lane3,
    carries: [bool; LANES],
    /// This lane samples a continuation from `u` (lobe, u, v).
    bounce_on: [bool; LANES],
    u: Lane3,
    /// Outputs of [`Self::bounces`]: world direction and pdf, and whether there is one.
    dir: Lane3,
    pdf: [f32; LANES],
    bounce_ok: [bool; LANES],
}

impl Default for Lanes {
    fn default() -> Self {
        let z3 = [[0.0; LANES]; 3];
        let no = [false; LANES];
        Lanes {
            frame: [z3; 3],
            ng: z3,
            bsdf: BsdfLanes::default(),
            beta: z3,
            origin: z3,
            origin_below: z3,
            sp_p: z3,
            sp_ng: z3,
            sp_ns: z3,
            wo: z3,
            bsdf_in: BsdfInputLanes::default(),
            tri_on: no,
            tri_p0: z3,
            tri_e1: z3,
            tri_e2: z3,
            tri_ng: z3,
            tri_emission: z3,
            tri_area: [0.0; LANES],
            tri_one_sided: no,
            tri_prob: [0.0; LANES],
            tri_u: [[0.0; LANES]; 2],
            light_on: no,
            light_wi: z3,
            light_value: z3,
            light_pdf: [0.0; LANES],
            light_delta: no,
            shadow_tfar: [0.0; LANES],
            contrib: z3,
            carries: no,
            bounce_on: no,
            u: z3,
            dir: z3,
            pdf: [0.0; LANES],
            bounce_ok: no,
        }
    }
}

/// `$self.$kernel(i)` for `i` in `0..$n` rounded up to a multiple of [`GROUP`], through a
/// loop with a constant trip count (`$kernel` may carry const arguments: `f::<true>`).
macro_rules! over_lanes {
    ($self:ident, $n:expr, $($kernel:tt)+) => {{
        #[inline(never)]
        fn run<const N: usize>(lanes: &mut Lanes) {
            for i in 0..N {
                lanes.$($kernel)+(i);
            }
        }
        match $n.div_ceil(GROUP) {
            0 => {}
            1 => run::<GROUP>($self),
            2 => run::<{ 2 * GROUP }>($self),
            3 => run::<{ 3 * GROUP }>($self),
            4 => run::<{ 4 * GROUP }>($self),
            5 => run::<{ 5 * GROUP }>($self),
            6 => run::<{ 6 * GROUP }>($self),
            7 => run::<{ 7 * GROUP }>($self),
            _ => run::<LANES>($self),
        }
    }};
}

impl Lanes {
    /// Lane `i`'s vertex will be `Stages::vertex_with(sp, wo, bsdf)` with
    /// throughput `beta`, once [`Self::vertices`] has run.
    #[inline(always)]
    pub(super) fn set_vertex_inputs(
        &mut self,
        i: usize,
        sp: &SurfacePoint,
        wo: Vec3A,
        bsdf: &Bsdf,
        beta: Vec3A,
    ) {
        put(&mut self.sp_p, i, sp.p);
        put(&mut self.sp_ng, i, sp.ng);
        put(&mut self.sp_ns, i, sp.ns);
        put(&mut self.wo, i, wo);
        self.bsdf_in.set(i, bsdf);
        put(&mut self.beta, i, beta);
    }

    /// Lane `i`'s vertex is `v`, whose rays start at `origin` (`spawn_origin(v)`), with
    /// throughput `beta`: for a vertex that is not a surface hit (a diffusor's receiver),
    /// so [`Self::vertices`] does not run for it.
    #[inline(always)]
    pub(super) fn set_vertex(&mut self, i: usize, v: &Vertex, origin: Vec3A, beta: Vec3A) {
        put(&mut self.frame[0], i, v.frame.s);
        put(&mut self.frame[1], i, v.frame.t);
        put(&mut self.frame[2], i, v.frame.n);
        put(&mut self.ng, i, v.ng);
        self.bsdf.set(i, &v.bsdf);
        put(&mut self.origin, i, origin);
        put(&mut self.origin_below, i, origin);
        put(&mut self.beta, i, beta);
    }

    /// Lane `i`'s shading normal, geometric normal and ray origin.
    #[inline(always)]
    pub(super) fn normals_and_origin(&self, i: usize) -> (Vec3A, Vec3A, Vec3A) {
        (
            Vec3A::from(get(&self.frame[2], i)),
            Vec3A::from(get(&self.ng, i)),
            Vec3A::from(get(&self.origin, i)),
        )
    }

    /// Lane `i`'s vertex as the light selection sees it (`Vertex::light_receiver`).
    #[inline(always)]
    pub(super) fn light_receiver(&self, i: usize) -> crate::render::light_select::Receiver {
        let (n, _, origin) = self.normals_and_origin(i);
        crate::render::light_select::Receiver {
            p: origin,
            n,
            two_sided: self.transmits(i),
        }
    }

    /// Whether lane `i`'s surface transmits light.
    #[inline(always)]
    pub(super) fn transmits(&self, i: usize) -> bool {
        self.bsdf.transmits(i)
    }

    /// Where lane `i`'s ray along `dir` starts (`origin_towards`).
    #[inline(always)]
    pub(super) fn origin_towards(&self, i: usize, dir: Vec3A) -> Vec3A {
        let below = dot(dir.to_array(), get(&self.ng, i)) < 0.0;
        Vec3A::from(get(
            if below {
                &self.origin_below
            } else {
                &self.origin
            },
            i,
        ))
    }

    /// `Stages::vertex_with` and `spawn_origin` for lanes `0..n` (and up to 7
    /// beyond) from the inputs of [`Self::set_vertex_inputs`].
    pub(super) fn vertices(&mut self, n: usize) {
        over_lanes!(self, n, vertex);
    }

    #[inline(always)]
    fn vertex(&mut self, i: usize) {
        let (p, sp_ng, sp_ns, wo) = (
            get(&self.sp_p, i),
            get(&self.sp_ng, i),
            get(&self.sp_ns, i),
            get(&self.wo, i),
        );
        let neg = |v: [f32; 3]| [-v[0], -v[1], -v[2]];
        let pick = |c: bool, a: [f32; 3], b: [f32; 3]| {
            [
                if c { a[0] } else { b[0] },
                if c { a[1] } else { b[1] },
                if c { a[2] } else { b[2] },
            ]
        };
        let outside = dot(sp_ng, wo) >= 0.0;
        let ng = pick(outside, sp_ng, neg(sp_ng));
        let ns = pick(dot(sp_ns, ng) >= 0.0, sp_ns, neg(sp_ns));
        let n = pick(dot(ns, wo) > 0.0, ns, ng);
        // `Frame::new`
        let sign = 1.0f32.copysign(n[2]);
        let a = -1.0 / (sign + n[2]);
        let b = n[0] * n[1] * a;
        let fs = [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]];
        let ft = [b, sign + n[1] * n[1] * a, -n[1]];
        for c in 0..3 {
            self.frame[0][c][i] = fs[c];
            self.frame[1][c][i] = ft[c];
            self.frame[2][c][i] = n[c];
            self.ng[c][i] = ng[c];
        }
        let wo_local = [dot(wo, fs), dot(wo, ft), dot(wo, n)];
        let bsdf: Bsdf = self.bsdf_in.get(i);
        self.bsdf.set_at(i, &bsdf, wo_local, outside);
        // `spawn_origin`: p + ng · ray_epsilon(p); `origin_towards` below: p − ng · ε.
        let eps = RAY_EPSILON_REL * (1.0 + maxps(maxps(p[0].abs(), p[1].abs()), p[2].abs()));
        for c in 0..3 {
            self.origin[c][i] = p[c] + ng[c] * eps;
            self.origin_below[c][i] = p[c] - ng[c] * eps;
        }
    }

    /// Lane `i` has no light sample this wave (until [`Self::set_light`]).
    #[inline(always)]
    pub(super) fn set_no_light(&mut self, i: usize) {
        self.tri_on[i] = false;
    }

    /// Lane `i` has light sample `ls`, whose shadow ray ends at `shadow_tfar` (`None`: no
    /// light sample this wave), once [`Self::triangle_lights`] has run.
    #[inline(always)]
    pub(super) fn set_light(&mut self, i: usize, ls: Option<(&LightSample, f32)>) {
        self.light_on[i] = ls.is_some();
        if let Some((ls, shadow_tfar)) = ls {
            put(&mut self.light_wi, i, ls.wi);
            put(&mut self.light_value, i, ls.value);
            self.light_pdf[i] = ls.pdf;
            self.light_delta[i] = ls.is_delta;
            self.shadow_tfar[i] = shadow_tfar;
        }
    }

    /// Lane `i` samples triangle `t`, chosen with probability `prob`, at the point of the
    /// numbers `u` (as `Stages::light_point_on`), in [`Self::triangle_lights`].
    #[inline(always)]
    pub(super) fn set_triangle_light(
        &mut self,
        i: usize,
        t: &FlatTriangle,
        prob: f32,
        u: (f32, f32),
    ) {
        self.tri_on[i] = true;
        put(&mut self.tri_p0, i, t.p0);
        put(&mut self.tri_e1, i, t.e1);
        put(&mut self.tri_e2, i, t.e2);
        put(&mut self.tri_ng, i, t.normal);
        put(&mut self.tri_emission, i, t.emission_cd_m2);
        self.tri_area[i] = t.area;
        self.tri_one_sided[i] = !t.double_sided;
        self.tri_prob[i] = prob;
        self.tri_u[0][i] = u.0;
        self.tri_u[1][i] = u.1;
    }

    /// Where lane `i`'s shadow ray ends (when [`Self::contribution`] has one).
    #[inline(always)]
    pub(super) fn shadow_tfar(&self, i: usize) -> f32 {
        self.shadow_tfar[i]
    }

    /// Lane `i`'s contribution if its light sample is unblocked, or None (as
    /// `Stages::light_contribution`), after [`Self::light_contributions`].
    #[inline(always)]
    pub(super) fn contribution(&self, i: usize) -> Option<Vec3A> {
        (self.light_on[i] && self.carries[i]).then(|| Vec3A::from(get(&self.contrib, i)))
    }

    /// Lane `i`'s light direction (set by [`Self::set_light`]).
    #[inline(always)]
    pub(super) fn light_direction(&self, i: usize) -> Vec3A {
        Vec3A::from(get(&self.light_wi, i))
    }

    /// Lane `i` samples a continuation from (u_lobe, u, v) (`None`: it does not).
    #[inline(always)]
    pub(super) fn set_bounce_numbers(&mut self, i: usize, u: Option<(f32, f32, f32)>) {
        self.bounce_on[i] = u.is_some();
        if let Some((u_lobe, u1, u2)) = u {
            self.u[0][i] = u_lobe;
            self.u[1][i] = u1;
            self.u[2][i] = u2;
        }
    }

    /// Lane `i`'s continuation (world direction, pdf) and its new throughput, or None, after
    /// [`Self::bounces`] (as `bsdf_direction` then `bounce_along`).
    #[inline(always)]
    pub(super) fn bounce(&self, i: usize) -> Option<(Vec3A, f32, Vec3A)> {
        self.bounce_ok[i].then(|| {
            (
                Vec3A::from(get(&self.dir, i)),
                self.pdf[i],
                Vec3A::from(get(&self.beta, i)),
            )
        })
    }

    /// The light samples of lanes `0..n` set by [`Self::set_triangle_light`] (and up to 7
    /// beyond); the others then have none until [`Self::set_light`].
    pub(super) fn triangle_lights(&mut self, n: usize) {
        over_lanes!(self, n, triangle_light);
    }

    /// `Stages::light_contribution` for lanes `0..n` (and up to 7 beyond, whose
    /// results nobody reads).
    pub(super) fn light_contributions(&mut self, n: usize) {
        if self.bsdf.any_refracts(n) {
            over_lanes!(self, n, light_contribution::<true>);
        } else {
            over_lanes!(self, n, light_contribution::<false>);
        }
    }

    /// `LightSet::sample` for a triangle of constant emission, the test of
    /// `Stages::light_point_on` and `Stages::shadow_tfar`, with the early
    /// returns as one "no sample" flag.
    #[inline(always)]
    fn triangle_light(&mut self, i: usize) {
        let su = self.tri_u[0][i].sqrt();
        let v = self.tri_u[1][i];
        let (b1, b2) = (su * (1.0 - v), su * v);
        let (p0, e1, e2) = (
            get(&self.tri_p0, i),
            get(&self.tri_e1, i),
            get(&self.tri_e2, i),
        );
        let o = get(&self.origin, i);
        let mut q = [0.0; 3];
        let mut d = [0.0; 3];
        for c in 0..3 {
            q[c] = p0[c] + e1[c] * b1 + e2[c] * b2;
            d[c] = q[c] - o[c];
        }
        let dist2 = dot(d, d);
        let inv_dist = 1.0 / dist2.sqrt();
        let wi = [d[0] * inv_dist, d[1] * inv_dist, d[2] * inv_dist];
        let dist = dist2 * inv_dist;
        let ng = get(&self.tri_ng, i);
        let cos_l = dot(ng, [-wi[0], -wi[1], -wi[2]]);
        let back = self.tri_one_sided[i] & (dot(ng, wi) >= 0.0);
        let e = get(&self.tri_emission, i);
        let value = [
            if back { 0.0 } else { e[0] },
            if back { 0.0 } else { e[1] },
            if back { 0.0 } else { e[2] },
        ];
        let zero = (value[0] == 0.0) & (value[1] == 0.0) & (value[2] == 0.0);
        // `f32::max(|cos|, 1e-8)`, NaN giving 1e-8.
        let c = cos_l.abs();
        let cos_floor = if c >= 1e-8 { c } else { 1e-8 };
        let area = self.tri_area[i];
        let pdf = self.tri_prob[i] * dist2 / (area * cos_floor);
        let side = dot(wi, get(&self.ng, i));
        let usable = (side > 0.0) | (self.bsdf.transmits(i) & (side < 0.0));
        let ok = !(dist2 <= 0.0) & !(area <= 0.0) & !zero & usable;
        let eps = RAY_EPSILON_REL * (1.0 + maxps(maxps(q[0].abs(), q[1].abs()), q[2].abs()));
        let tfar = if dist.is_finite() {
            dist - 2.0 * eps
        } else {
            f32::INFINITY
        };
        // (A select keeping the other lanes' values kept the loop scalar: those lanes are
        // written after this kernel.)
        self.light_on[i] = self.tri_on[i] & ok;
        for c in 0..3 {
            self.light_wi[c][i] = wi[c];
            self.light_value[c][i] = value[c];
        }
        self.light_pdf[i] = pdf;
        self.light_delta[i] = false;
        self.shadow_tfar[i] = tfar;
    }

    #[inline(always)]
    fn light_contribution<const REFRACT: bool>(&mut self, i: usize) {
        let wi = get(&self.light_wi, i);
        let local = [
            dot(wi, get(&self.frame[0], i)),
            dot(wi, get(&self.frame[1], i)),
            dot(wi, get(&self.frame[2], i)),
        ];
        let (f, pdf_bsdf) = self.bsdf.eval::<REFRACT>(i, local);
        // `power_heuristic_over_pdf` with its division outside the select.
        let (pdf_l, d) = (
            self.light_pdf[i],
            self.light_pdf[i] * self.light_pdf[i] + pdf_bsdf * pdf_bsdf,
        );
        let over = pdf_l / d;
        let mis = if (d > 0.0) & d.is_finite() { over } else { 0.0 };
        let weight = if self.light_delta[i] { 1.0 } else { mis };
        let k = local[2].abs() * weight;
        let c0 = self.beta[0][i] * f[0] * k * self.light_value[0][i];
        let c1 = self.beta[1][i] * f[1] * k * self.light_value[1][i];
        let c2 = self.beta[2][i] * f[2] * k * self.light_value[2][i];
        self.contrib[0][i] = c0;
        self.contrib[1][i] = c1;
        self.contrib[2][i] = c2;
        self.carries[i] = maxps(maxps(c0, c1), c2) > 0.0;
    }

    /// `bsdf_direction` then `bounce_along` for lanes `0..n` (and up to 7 beyond): the
    /// sampled direction in the world, its pdf and the updated throughput where there is a
    /// continuation.
    pub(super) fn bounces(&mut self, n: usize) {
        if self.bsdf.any_refracts(n) {
            over_lanes!(self, n, bounce_lane::<true>);
        } else {
            over_lanes!(self, n, bounce_lane::<false>);
        }
    }

    #[inline(always)]
    fn bounce_lane<const REFRACT: bool>(&mut self, i: usize) {
        let (wi, sampled) =
            self.bsdf
                .sample_direction::<REFRACT>(i, self.u[0][i], self.u[1][i], self.u[2][i]);
        let (f, pdf) = self.bsdf.eval_sampled::<REFRACT>(i, wi);
        let (s, t, nn) = (
            get(&self.frame[0], i),
            get(&self.frame[1], i),
            get(&self.frame[2], i),
        );
        let dir = [
            s[0] * wi[0] + t[0] * wi[1] + nn[0] * wi[2],
            s[1] * wi[0] + t[1] * wi[1] + nn[1] * wi[2],
            s[2] * wi[0] + t[2] * wi[1] + nn[2] * wi[2],
        ];
        let side = dot(dir, get(&self.ng, i));
        let same_side = if wi[2] < 0.0 { side < 0.0 } else { side > 0.0 };
        let ok = self.bounce_on[i] & sampled & !(pdf <= 0.0) & same_side;
        let k = wi[2].abs() / pdf;
        self.dir[0][i] = dir[0];
        self.dir[1][i] = dir[1];
        self.dir[2][i] = dir[2];
        let b = [self.beta[0][i], self.beta[1][i], self.beta[2][i]];
        self.beta[0][i] = if ok { b[0] * (f[0] * k) } else { b[0] };
        self.beta[1][i] = if ok { b[1] * (f[1] * k) } else { b[1] };
        self.beta[2][i] = if ok { b[2] * (f[2] * k) } else { b[2] };
        self.pdf[i] = pdf;
        self.bounce_ok[i] = ok;
    }
}
