//! The scene graph: nodes traversed from the scene's roots with their world transforms
//! (cycles and depth refused), and what each node carries: meshes (through
//! [`primitives`](super::primitives)), `KHR_lights_punctual` lights, perspective cameras,
//! diffusors from node `extras`, and the sky from the scene's `extras`.
use super::json::{unknown_keys, vec3};
use super::Ctx;
use crate::scene::{Camera, Diffusor, DiffusorSource, Light};
use glam::{Mat4, Vec3};
use serde_json::Value;

/// Deepest node hierarchy accepted (guards against stack-like blow-ups on hostile files).
const MAX_NODE_DEPTH: usize = 1024;

impl Ctx<'_> {
    pub(super) fn traverse(&mut self) -> crate::Result<()> {
        let doc = self.doc;
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        let roots: Vec<gltf::Node> = match &scene {
            Some(s) => s.nodes().collect(),
            None => {
                let mut is_child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        if let Some(slot) = is_child.get_mut(c.index()) {
                            *slot = true;
                        }
                    }
                }
                if doc.nodes().len() > 0 {
                    self.warn("the file has no scene; rendering all root nodes");
                }
                doc.nodes()
                    .filter(|n| !is_child.get(n.index()).copied().unwrap_or(false))
                    .collect()
            }
        };
        if let Some(s) = &scene {
            self.scene_extras(s.index())?;
        }
        let mut visited = vec![false; doc.nodes().len()];
        let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY, 0))
            .collect();
        while let Some((node, parent, depth)) = stack.pop() {
            let ni = node.index();
            let loc = format!("nodes[{ni}]");
            match visited.get_mut(ni) {
                Some(v) if !*v => *v = true,
                _ => {
                    return Err(self.err(
                        loc,
                        "node is reached twice (a cycle, or a node with two parents)",
                    ))
                }
            }
            if depth > MAX_NODE_DEPTH {
                return Err(self.err(loc, format!("node hierarchy deeper than {MAX_NODE_DEPTH}")));
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            if !local.is_finite() {
                return Err(self.err(loc, "transform is NaN or infinite"));
            }
            let world = parent * local;
            self.node(&node, &world)?;
            let children: Vec<gltf::Node> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world, depth + 1));
            }
        }
        Ok(())
    }

    fn node(&mut self, node: &gltf::Node, world: &Mat4) -> crate::Result<()> {
        let ni = node.index();
        if let Some(mesh) = node.mesh() {
            let det = world.determinant();
            if det == 0.0 || !det.is_finite() {
                self.warn(format!(
                    "nodes[{ni}]: transform is singular; mesh {} skipped",
                    mesh.index()
                ));
            } else {
                for prim in mesh.primitives() {
                    if let Some(m) = self.primitive(&mesh, &prim, world, det < 0.0)? {
                        self.scene.meshes.push(m);
                    }
                }
            }
        }
        let origin = world.transform_point3(Vec3::ZERO);
        let minus_z = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let photometry = self.photometry_extras(node)?;
        if let Some(light) = node.light() {
            self.light(node, &light, origin, minus_z)?;
            if let Some(p) = photometry {
                self.photometric(node, &light, world, p)?;
            }
        } else if photometry.is_some() {
            self.warn(format!(
                "nodes[{ni}].extras.photometry: the node carries no KHR_lights_punctual light; ignored"
            ));
        }
        if let Some(cam) = node.camera() {
            self.camera(node, &cam, world);
        }
        self.diffusor(node, world, origin)?;
        self.diffusor_grid(node, world)?;
        Ok(())
    }

    /// `extras.diffusor_grid`: a sensor grid whose rectangle is in the node's local
    /// coordinates (the fields of a sidecar `[[grid]]`), so an Empty or a plane carries it.
    fn diffusor_grid(&mut self, node: &gltf::Node, world: &Mat4) -> crate::Result<()> {
        let Some(g) = extras_entry(node, "diffusor_grid") else {
            return Ok(());
        };
        let g = &g;
        let loc = format!("nodes[{}].extras.diffusor_grid", node.index());
        let Value::Object(o) = g else {
            return Err(self.err(
                loc,
                "must be an object with the grid's fields (name, origin/u/v or min/max, spacing or counts, normal, height, margin)",
            ));
        };
        for w in unknown_keys(o, &loc, crate::scene::sensors::GRID_KEYS) {
            self.warn(w);
        }
        let known: serde_json::Map<String, Value> = o
            .iter()
            .filter(|(k, _)| crate::scene::sensors::GRID_KEYS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let fields: crate::scene::sensors::GridFields =
            serde_json::from_value(Value::Object(known))
                .map_err(|e| self.err(loc.clone(), format!("{e}")))?;
        let default_name = node
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("grid{}", self.scene.sensor_sets.len()));
        let set = fields
            .spec(&default_name, world)
            .and_then(|s| s.build(DiffusorSource::Gltf))
            .map_err(|e| self.err(loc, e))?;
        self.scene.sensor_sets.push(set);
        Ok(())
    }

    fn light(
        &mut self,
        node: &gltf::Node,
        light: &gltf::khr_lights_punctual::Light,
        origin: Vec3,
        dir: Vec3,
    ) -> crate::Result<()> {
        use gltf::khr_lights_punctual::Kind;
        let li = light.index();
        let loc = format!("extensions.KHR_lights_punctual.lights[{li}]");
        let name = light
            .name()
            .or(node.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("light{}", self.scene.lights.len()));
        let c = light.color();
        let i = light.intensity();
        if !i.is_finite() || i < 0.0 || c.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(self.err(
                loc,
                format!("light '{name}': intensity and color must be finite and non-negative"),
            ));
        }
        if dir == Vec3::ZERO && !matches!(light.kind(), Kind::Point) {
            return Err(self.err(
                format!("nodes[{}]", node.index()),
                format!("light '{name}': the node's transform gives no direction"),
            ));
        }
        let v = c.map(|x| x * i);
        if light.range().is_some_and(f32::is_finite) {
            self.warn(format!(
                "{loc} '{name}': range ignored (lights fall off with the inverse square law only)"
            ));
        }
        let l = match light.kind() {
            Kind::Point => Light::Point {
                name,
                position: origin,
                intensity_cd: v,
            },
            Kind::Directional => Light::Directional {
                name,
                direction: dir,
                illuminance_lux: v,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                // The extension requires 0 ≤ inner < outer ≤ π/2; the gltf crate does not check.
                let ok = inner_cone_angle >= 0.0
                    && inner_cone_angle < outer_cone_angle
                    && outer_cone_angle <= std::f32::consts::FRAC_PI_2 + 1e-6;
                if !ok {
                    return Err(self.err(
                        loc,
                        format!("spot light '{name}': need 0 ≤ innerConeAngle < outerConeAngle ≤ π/2, got {inner_cone_angle} and {outer_cone_angle}"),
                    ));
                }
                Light::Spot {
                    name,
                    position: origin,
                    direction: dir,
                    intensity_cd: v,
                    inner_cone_rad: inner_cone_angle,
                    outer_cone_rad: outer_cone_angle,
                }
            }
        };
        self.scene.lights.push(l);
        Ok(())
    }

    /// `extras.photometry = {"file": ..., "multiplier": ...}` of a node, if present.
    fn photometry_extras(&mut self, node: &gltf::Node) -> crate::Result<Option<(String, f32)>> {
        let Some(raw) = node.extras() else {
            return Ok(None);
        };
        let Ok(extras) = serde_json::from_str::<Value>(raw.get()) else {
            return Ok(None);
        };
        let Some(p) = extras.get("photometry") else {
            return Ok(None);
        };
        let loc = format!("nodes[{}].extras.photometry", node.index());
        let Value::Object(o) = p else {
            return Err(self.err(
                loc,
                "must be an object {\"file\": \"lamp.ies\", \"multiplier\": 1.0}",
            ));
        };
        for w in unknown_keys(o, &loc, &["file", "multiplier"]) {
            self.warn(w);
        }
        let file = match o.get("file") {
            Some(Value::String(f)) if !f.is_empty() => f.clone(),
            _ => {
                return Err(self.err(
                    loc,
                    "'file' (an .ies or .ldt file relative to the scene) is required",
                ))
            }
        };
        let multiplier = match o.get("multiplier") {
            None => 1.0,
            Some(v) => match v.as_f64() {
                Some(m) if m.is_finite() && m >= 0.0 => m as f32,
                _ => {
                    return Err(self.err(
                        loc,
                        format!("'multiplier' must be a non-negative number, got {v}"),
                    ))
                }
            },
        };
        Ok(Some((file, multiplier)))
    }

    /// Replace the light just added for `node` by a photometric light reading `file`.
    fn photometric(
        &mut self,
        node: &gltf::Node,
        light: &gltf::khr_lights_punctual::Light,
        world: &Mat4,
        (file, multiplier): (String, f32),
    ) -> crate::Result<()> {
        use crate::scene::photometry::{frame, photometric_light, PhotometryError};
        use gltf::khr_lights_punctual::Kind;
        let loc = format!("nodes[{}].extras.photometry", node.index());
        let Some(Light::Point { name, .. } | Light::Spot { name, .. }) = self.scene.lights.pop()
        else {
            return Err(self.err(
                loc,
                "photometry applies to point and spot lights, not to a directional light",
            ));
        };
        let attached_to = match light.kind() {
            Kind::Spot { .. } => {
                self.warn(format!(
                    "{loc} (light '{name}'): the spot's cone angles are ignored; the photometric table gives the whole distribution"
                ));
                "spot"
            }
            _ => "point",
        };
        if light.intensity() != 1.0 {
            self.warn(format!(
                "{loc} (light '{name}'): intensity {} ignored; the photometric file gives the candela (scale it with 'multiplier')",
                light.intensity()
            ));
        }
        let Some(axes) = frame(
            world.transform_vector3(Vec3::X),
            world.transform_vector3(Vec3::Z),
            world.determinant() < 0.0,
        ) else {
            return Err(self.err(
                format!("nodes[{}]", node.index()),
                format!("light '{name}': the node's transform gives no orientation for the photometric table"),
            ));
        };
        let position = world.transform_point3(Vec3::ZERO);
        let (l, warnings) = photometric_light(
            &self.folder,
            &file,
            name,
            position,
            axes,
            light.color(),
            multiplier,
            attached_to,
        )
        .map_err(|e| match e {
            PhotometryError::Resolve(m) => self.err(loc, m),
            PhotometryError::Read(e) => e,
        })?;
        self.scene.warnings.extend(warnings);
        self.scene.lights.push(l);
        Ok(())
    }

    fn camera(&mut self, node: &gltf::Node, cam: &gltf::Camera, world: &Mat4) {
        let name = cam
            .name()
            .or(node.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("camera{}", self.scene.cameras.len()));
        match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let (_s, r, t) = world.to_scale_rotation_translation();
                let yfov = p.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    self.warn(format!(
                        "cameras[{}] '{name}': yfov {yfov} out of range; camera skipped",
                        cam.index()
                    ));
                    return;
                }
                let aspect = p.aspect_ratio().filter(|a| a.is_finite() && *a > 0.0);
                self.scene.cameras.push(Camera {
                    name,
                    world_from_camera: Mat4::from_rotation_translation(r.normalize(), t),
                    yfov_rad: yfov,
                    aspect_ratio: aspect,
                });
            }
            gltf::camera::Projection::Orthographic(_) => {
                self.warn(format!(
                    "cameras[{}] '{name}': orthographic cameras are not supported; skipped",
                    cam.index()
                ));
            }
        }
    }

    fn diffusor(&mut self, node: &gltf::Node, world: &Mat4, origin: Vec3) -> crate::Result<()> {
        let Some(d) = extras_entry(node, "diffusor") else {
            return Ok(());
        };
        let d = &d;
        let loc = format!("nodes[{}].extras.diffusor", node.index());
        let nd = self.scene.diffusors.len();
        let default_name = || {
            node.name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("diffusor{nd}"))
        };
        let y_axis = world.transform_vector3(Vec3::Y).normalize_or_zero();
        let (name, normal) = match (switch(d), d) {
            (Some(false), _) => return Ok(()),
            (Some(true), _) => (default_name(), y_axis),
            (None, Value::Object(o)) => {
                for w in unknown_keys(o, &loc, &["name", "normal"]) {
                    self.warn(w);
                }
                let name = match o.get("name") {
                    None => default_name(),
                    Some(Value::String(s)) => s.clone(),
                    Some(_) => return Err(self.err(loc, "'name' must be a string")),
                };
                let normal = match o.get("normal") {
                    None => y_axis,
                    Some(v) => {
                        let Some(n) = vec3(v) else {
                            return Err(self.err(loc, "'normal' must be an array of 3 numbers"));
                        };
                        Vec3::from_array(n).normalize_or_zero()
                    }
                };
                (name, normal)
            }
            (None, other) => {
                return Err(self.err(
                    loc,
                    format!(
                        "node '{}': {other} is not a diffusor switch; use true (or 1, 1.0, \"true\"), \
                         false (or 0, \"false\") or an object {{\"name\": ..., \"normal\": [x, y, z]}}",
                        default_name()
                    ),
                ))
            }
        };
        if normal == Vec3::ZERO || !normal.is_finite() {
            return Err(self.err(
                loc,
                format!("diffusor '{name}': normal is zero or not finite"),
            ));
        }
        self.scene.diffusors.push(Diffusor {
            name,
            position: origin,
            normal,
            source: DiffusorSource::Gltf,
        });
        Ok(())
    }

    fn scene_extras(&mut self, si: usize) -> crate::Result<()> {
        let Some(tm) = self
            .raw
            .get("scenes")
            .and_then(|s| s.get(si))
            .and_then(|s| s.get("extras"))
            .and_then(|e| e.get("tonemeter"))
        else {
            return Ok(());
        };
        let loc = format!("scenes[{si}].extras.tonemeter");
        let Some(obj) = tm.as_object() else {
            return Err(self.err(loc, "must be an object"));
        };
        for w in unknown_keys(obj, &loc, &["sky_luminance_cd_m2", "sky_color"]) {
            self.warn(w);
        }
        let color = match obj.get("sky_color") {
            None => [1.0; 3],
            Some(v) => match vec3(v) {
                Some(c) if c.iter().all(|x| x.is_finite() && *x >= 0.0) => c,
                _ => return Err(self.err(loc, "'sky_color' must be 3 non-negative numbers")),
            },
        };
        match obj
            .get("sky_luminance_cd_m2")
            .map(|v| v.as_f64().map(|f| f as f32))
        {
            None => {
                if obj.contains_key("sky_color") {
                    self.warn(format!(
                        "{loc}: sky_color without sky_luminance_cd_m2 ignored"
                    ));
                }
            }
            Some(Some(l)) if l.is_finite() && l >= 0.0 => {
                self.scene.sky_cd_m2 = Some(crate::color::with_luminance(color, l))
            }
            Some(_) => {
                return Err(self.err(loc, "'sky_luminance_cd_m2' must be a non-negative number"))
            }
        }
        Ok(())
    }
}

/// `extras[key]` of a node whose extras are a JSON object with that key.
fn extras_entry(node: &gltf::Node, key: &str) -> Option<Value> {
    let extras: Value = serde_json::from_str(node.extras().as_ref()?.get()).ok()?;
    extras.get(key).cloned()
}

/// `extras.diffusor` as an on/off switch: a boolean, or the forms a Blender custom property
/// takes (its default is the float 1.0, and a string is the other easy choice), so `1`,
/// `1.0` and `"true"` mean true and `0`, `"false"` false. `None` for anything else.
fn switch(v: &Value) -> Option<bool> {
    match v {
        Value::Bool(b) => Some(*b),
        Value::Number(n) => match n.as_f64() {
            Some(x) if x == 1.0 => Some(true),
            Some(x) if x == 0.0 => Some(false),
            _ => None,
        },
        Value::String(t) => match t.trim().to_ascii_lowercase().as_str() {
            "true" | "1" => Some(true),
            "false" | "0" => Some(false),
            _ => None,
        },
        _ => None,
    }
}
