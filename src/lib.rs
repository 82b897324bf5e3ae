//! tonemeter: a path tracer with a built-in light meter.
//!
//! The pipeline, one module per stage:
//! `scene` (files → plain data) → `accel` (Embree 4) → `render` (integrator, sensors:
//! camera film and virtual diffusors, one pass) → `image` (absolute-unit images, EXR/PNG)
//! → `tonemap` (the survey's global operators, renderer-independent) → output.
//!
//! The library never prints and never exits; the `tonemeter` binary does.
#![warn(missing_docs)]
#![deny(unsafe_code)]
// `!(x > 0.0)` and the like are deliberate: they are true for NaN, which the plain
// `x <= 0.0` is not, and each marks a NaN-safe check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod analysis;
pub mod color;
pub mod compare;
pub mod error;
pub mod image;
pub mod io;
pub mod meter;
pub mod output;
pub mod regress;
pub mod render;
pub mod report;
pub mod scene;
pub mod scene_builder;
pub mod texture;
pub mod tonemap;
pub mod uniformity;
pub mod view;

pub use error::{Error, Result};
