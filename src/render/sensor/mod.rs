//! The sensors of the render pass: the camera's film ([`film`]) and the virtual
//! diffusors' light meter ([`meter`], placed by [`placement`]), which average their samples
//! with the same [`accumulator`].

pub(crate) mod accumulator;
pub(crate) mod film;
pub(crate) mod fixed;
pub(crate) mod meter;
pub(crate) mod placement;
pub mod sums;
