//! What to tell the user when a scene lacks a camera or anything that emits light: the
//! likely cause, by the file's format and the program that wrote it (Blender's glTF
//! exporter leaves cameras and punctual lights out unless they are ticked under Include).

use super::SceneDesc;

/// The `asset.generator` of glTF files written by Blender's exporter contains this.
pub const BLENDER_GENERATOR: &str = "Khronos glTF Blender I/O";

/// The scene file's format, by extension.
fn format_of(desc: &SceneDesc) -> &'static str {
    match desc
        .source
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("gltf" | "glb") => "gltf",
        Some("obj") => "obj",
        Some("toml") => "toml",
        _ => "other",
    }
}

impl SceneDesc {
    /// Whether Blender's glTF exporter wrote the file.
    pub fn from_blender(&self) -> bool {
        self.generator
            .as_deref()
            .is_some_and(|g| g.contains(BLENDER_GENERATOR))
    }

    /// The likely cause of a missing camera, to append to the message (starts with "; ").
    pub fn missing_camera_advice(&self) -> String {
        let sidecar = format!(
            "a [camera] in a sidecar {}",
            self.source.with_extension("toml").display()
        );
        match format_of(self) {
            "gltf" if self.from_blender() => format!("; it was exported from Blender ({}) without cameras: export with Include › Cameras ticked, or add {sidecar}", self.generator.as_deref().unwrap_or_default()),
            "gltf" => format!("; add a camera node (from Blender: export with Include › Cameras), or {sidecar}"),
            "obj" => format!("; OBJ files have no cameras: add {sidecar}"),
            _ => "; add a [camera] table to the sidecar".into(),
        }
    }

    /// The likely cause of a scene with no lights, no emitters and no sky, to append to the
    /// "nothing to render" message (starts with "; ").
    pub fn missing_light_advice(&self) -> String {
        let sidecar = format!(
            "[[light]] tables in a sidecar {}",
            self.source.with_extension("toml").display()
        );
        match format_of(self) {
            "gltf" if self.from_blender() => format!("; it was exported from Blender ({}) without lights: export with Include › Punctual Lights ticked (its lamps become KHR_lights_punctual lights), or add {sidecar}", self.generator.as_deref().unwrap_or_default()),
            "gltf" => format!("; a glTF file lights a scene with KHR_lights_punctual lights or emissive materials (from Blender: export with Include › Punctual Lights), or add {sidecar}"),
            "obj" => format!("; an OBJ file lights a scene only with emissive materials (MTL Ke): add {sidecar}, or [[emitter]] tables that make a material emissive"),
            _ => "; add [[light]], [[emitter]] or [sky] tables to the sidecar".into(),
        }
    }
}
