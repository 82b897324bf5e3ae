//! The renderer, in layers from the bottom up (each uses only those above it in this list):
//!
//! - [`simd`]: the lane width and the per-lane helpers of the batched kernels;
//! - [`sampler`], [`sampling`]: deterministic random numbers, Monte Carlo warps;
//! - [`bsdf`], [`sky_distribution`], [`sky_sampling`], [`light`], [`shading`], [`camera`],
//!   [`framing`]: the reflection model, the sky's importance sampling and how each sky
//!   model uses it, the lights, the scene as the integrator reads it at hits, the pinhole
//!   camera and the automatic one of a scene without a camera;
//! - [`settings`]: what a render is asked to do;
//! - [`vertex`]: the path vertex and the stages of extending a path — the contract of
//! - [`guiding`]: the path guide (where light arrives from, learned in training passes)
//!   that the stages sample from when a render guides;
//! - [`path`]: the path tracer one path at a time, the readable reference, and
//! - [`batch`]: the same paths in batches, stage by stage in SIMD lanes, bit-identical to
//!   the reference (its tests compare the two);
//! - [`sensor`]: the film, the diffusors' light meter, and the accumulator both use;
//! - [`pass`]: the one pass over all sensors' work;
//! - [`shard`]: a share of every element's samples, and the merge of shards' sums.
//!
//! The public face is [`render`] with its [`RenderSettings`] and [`RenderOutput`].

pub(crate) mod batch;
pub(crate) mod bsdf;
pub(crate) mod camera;
pub(crate) mod framing;
pub(crate) mod guide_training;
pub(crate) mod guiding;
pub(crate) mod light;
pub(crate) mod light_select;
pub(crate) mod pass;
pub(crate) mod path;
pub(crate) mod sampler;
pub(crate) mod sampling;
pub(crate) mod sensor;
pub(crate) mod settings;
pub(crate) mod shading;
pub mod shard;
pub(crate) mod simd;
pub(crate) mod sky_distribution;
pub(crate) mod sky_sampling;
pub(crate) mod vertex;

pub use light_select::LightSelection;
pub use pass::{
    finish_merged, record_rays, render, render_share, GuidingStats, NoProgress, Progress,
    RelErrorCheck, RenderOutput, RenderStats, SensorSetOutput,
};
pub use settings::{
    IntegratorKind, RenderOverrides, RenderSettings, DEFAULT_GUIDING, MIN_SENSOR_SAMPLES,
};
