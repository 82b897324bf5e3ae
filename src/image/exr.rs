//! OpenEXR output and input of radiance images with tonemeter's metadata.
