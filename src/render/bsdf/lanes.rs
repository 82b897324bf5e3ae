//! The reflection model of a batch of paths in structure-of-arrays lanes, so that making
//! the vertices, evaluating and sampling run over all of them in loops the compiler turns
//! into SIMD instructions. Each lane runs the scalar model's own functions
//! ([`super::BsdfAt`]'s), so it gives their bits.

use super::{eval_checked, eval_valid, prepare, sample_direction_at, Bsdf, BsdfAt};
use crate::render::simd::{lanes_of, LANES};

lanes_of! {
    /// [`Bsdf`]s of a batch of paths (the inputs of making each path's vertex).
    BsdfInputLanes of Bsdf {
        vec3: [diffuse, f0, f90, transmission],
        scalar: [fd0: f32, fd_rise: f32, alpha: f32, volume_ior: f32],
    }
}

lanes_of! {
    /// [`BsdfAt`]s of a batch of paths: the BSDFs at their vertices, view direction fixed.
    BsdfLanes of BsdfAt {
        vec3: [wo, diffuse_f, f0, f90, transmission],
        scalar: [
            valid: bool,
            fd0: f32,
            fd_rise: f32,
            alpha: f32,
            a2: f32,
            ps: f32,
            pt: f32,
            k_o: f32,
            etap: f32,
        ],
    }
}

impl BsdfLanes {
    /// Lane `i` takes [`Bsdf::at`] of `b` at `wo` (local frame), wo `outside` or not.
    #[inline(always)]
    pub(crate) fn set_at(&mut self, i: usize, b: &Bsdf, wo: [f32; 3], outside: bool) {
        self.set(i, &prepare(b, wo, outside));
    }

    /// Whether any of lanes `0..n` refracts: the kernels then run with the refraction lobe.
    #[inline]
    pub(crate) fn any_refracts(&self, n: usize) -> bool {
        self.etap[..n.min(LANES)].iter().any(|&e| e > 0.0)
    }

    /// [`BsdfAt::eval`] of lane `i` at `wi` (local frame); `REFRACT` as for
    /// [`Self::any_refracts`] (the same bits either way for a lane that does not refract).
    #[inline(always)]
    pub(crate) fn eval<const REFRACT: bool>(&self, i: usize, wi: [f32; 3]) -> ([f32; 3], f32) {
        eval_checked::<REFRACT>(&self.get(i), wi)
    }

    /// `eval` without the zero test, for directions from [`Self::sample_direction`].
    #[inline(always)]
    pub(crate) fn eval_sampled<const REFRACT: bool>(
        &self,
        i: usize,
        wi: [f32; 3],
    ) -> ([f32; 3], f32) {
        eval_valid::<REFRACT>(&self.get(i), wi)
    }

    /// [`BsdfAt::sample_direction`] of lane `i`: the direction, and whether there is one.
    #[inline(always)]
    pub(crate) fn sample_direction<const REFRACT: bool>(
        &self,
        i: usize,
        u_lobe: f32,
        u: f32,
        v: f32,
    ) -> ([f32; 3], bool) {
        sample_direction_at::<REFRACT>(&self.get(i), u_lobe, u, v)
    }

    /// Whether lane `i`'s surface transmits.
    #[inline(always)]
    pub(crate) fn transmits(&self, i: usize) -> bool {
        self.pt[i] > 0.0
    }
}
