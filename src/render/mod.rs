//! The renderer: camera film and virtual diffusors in one rayon pass.
