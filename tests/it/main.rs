//! The integration tests, as one test binary (one link of the library and Embree instead of
//! one per file). Each module is one area of the tool, tested through its loaders and its CLI.

mod common;

mod analytic;
mod cli_render;
mod compare;
mod diffusors;
mod exr_io;
mod gltf_surface_detail;
mod malformed;
mod materials_reference;
mod module_cycles;
mod photometry;
mod regress;
mod regress_detect;
mod scene_load;
mod scene_warnings;
mod scenes_generated;
mod stability;
mod survey_claims;
mod tonemap_cli;
mod tonemap_props;
mod tonemap_stderr;
mod tonemap_vectors;
mod view_e2e;
