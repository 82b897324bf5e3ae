//! The integration tests, as one test binary (one link of the library and Embree instead of
//! one per file). Each module is one area of the tool, tested through its loaders and its CLI.

mod common;

mod analytic;
mod blender_export;
mod blender_mistakes;
mod cli_outputs;
mod cli_render;
mod compare;
mod compare_colour;
mod diffusors;
mod envmap;
mod exr_io;
mod falsecolor;
mod gltf_surface_detail;
mod grids;
mod guiding;
mod illuminance_image;
mod light_selection;
mod malformed;
mod materials_reference;
mod module_cycles;
mod photometry;
mod regress;
mod regress_detect;
mod scene_load;
mod scene_warnings;
mod scenes_generated;
mod shards;
mod sky;
mod slurm;
mod stability;
mod sun;
mod survey_claims;
mod time_to_error;
mod tonemap_cli;
mod tonemap_props;
mod tonemap_stderr;
mod tonemap_vectors;
mod view_e2e;
