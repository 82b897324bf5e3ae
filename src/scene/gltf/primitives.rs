//! Mesh primitives → world-space [`Mesh`]es: triangles from lists, strips and fans
//! (degenerate ones dropped), positions, normals, `TEXCOORD_0`, `COLOR_0`, and the tangents
//! a normal texture needs (the file's `TANGENT`, else MikkTSpace's).
use super::Ctx;
use crate::scene::triangles::keep_triangle;
use crate::scene::Mesh;
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::collections::HashMap;

/// A primitive's geometry in its own coordinates, for tangent generation.
struct LocalGeometry<'p> {
    positions: &'p [[f32; 3]],
    /// Present when the primitive's normals are used.
    normals: Option<&'p [[f32; 3]]>,
    /// Its node's world transform, and whether it mirrors.
    world: &'p Mat4,
    flip: bool,
}

/// [`mikktspace::Geometry`] over a primitive's triangles; collects the tangent of every
/// corner (xyz, w = handedness).
struct MikkGeometry<'p> {
    faces: &'p [[u32; 3]],
    positions: &'p [[f32; 3]],
    normals: Option<&'p [[f32; 3]]>,
    uvs: &'p [Vec2],
    tangents: Vec<[[f32; 4]; 3]>,
}

impl MikkGeometry<'_> {
    fn corner(&self, face: usize, vert: usize) -> usize {
        self.faces.get(face).map_or(0, |f| f[vert.min(2)] as usize)
    }
}

impl mikktspace::Geometry for MikkGeometry<'_> {
    fn num_faces(&self) -> usize {
        self.faces.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions
            .get(self.corner(face, vert))
            .copied()
            .unwrap_or_default()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        match self.normals {
            Some(n) => {
                Vec3::from_array(n.get(self.corner(face, vert)).copied().unwrap_or_default())
                    .normalize_or_zero()
                    .to_array()
            }
            // Flat shading: the face's normal.
            None => {
                let p = |k| Vec3::from_array(self.position(face, k));
                (p(1) - p(0))
                    .cross(p(2) - p(0))
                    .normalize_or_zero()
                    .to_array()
            }
        }
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let uv = self
            .uvs
            .get(self.corner(face, vert))
            .copied()
            .unwrap_or_default();
        [uv.x, 1.0 - uv.y]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        if let Some(f) = self.tangents.get_mut(face) {
            f[vert.min(2)] = tangent;
        }
    }
}

impl Ctx<'_> {
    pub(super) fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        world: &Mat4,
        flip: bool,
    ) -> crate::Result<Option<Mesh>> {
        use gltf::mesh::Mode;
        let loc = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warn(format!(
                "{loc}: mode {mode:?} is not triangles; primitive skipped"
            ));
            return Ok(None);
        }
        let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
            return Err(self.err(loc, "primitive has no POSITION attribute"));
        };
        let local_pos =
            self.read_floats::<3>(&pos_acc, false, &format!("{loc}.attributes.POSITION"))?;
        let n = local_pos.len();
        if let Some(v) = local_pos
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(self.err(
                format!("{loc}.attributes.POSITION"),
                format!("vertex {v} position is NaN or infinite"),
            ));
        }
        let positions: Vec<Vec3> = local_pos
            .iter()
            .map(|p| world.transform_point3(Vec3::from_array(*p)))
            .collect();
        let mut local_normals = None;
        let normals = match prim.get(&gltf::Semantic::Normals) {
            None => None,
            Some(acc) => {
                let nl = self.read_floats::<3>(&acc, false, &format!("{loc}.attributes.NORMAL"))?;
                if nl.len() != n {
                    return Err(self.err(
                        format!("{loc}.attributes.NORMAL"),
                        format!("{} normals for {n} vertices", nl.len()),
                    ));
                }
                let nm = Mat3::from_mat4(*world).inverse().transpose();
                let out: Vec<Vec3> = nl
                    .iter()
                    .map(|v| (nm * Vec3::from_array(*v)).normalize_or_zero())
                    .collect();
                if out.iter().any(|v| *v == Vec3::ZERO || !v.is_finite()) {
                    self.warn(format!(
                        "{loc}: zero or non-finite normals; flat shading used"
                    ));
                    None
                } else {
                    local_normals = Some(nl);
                    Some(out)
                }
            }
        };
        let uvs = match prim.get(&gltf::Semantic::TexCoords(0)) {
            None => None,
            Some(acc) => {
                let t =
                    self.read_floats::<2>(&acc, true, &format!("{loc}.attributes.TEXCOORD_0"))?;
                if t.len() != n {
                    return Err(self.err(
                        format!("{loc}.attributes.TEXCOORD_0"),
                        format!("{} texture coordinates for {n} vertices", t.len()),
                    ));
                }
                if t.iter().any(|v| !v[0].is_finite() || !v[1].is_finite()) {
                    return Err(self.err(
                        format!("{loc}.attributes.TEXCOORD_0"),
                        "texture coordinate is NaN or infinite",
                    ));
                }
                Some(t.into_iter().map(Vec2::from_array).collect())
            }
        };
        let colors = match prim.get(&gltf::Semantic::Colors(0)) {
            None => None,
            Some(acc) => Some(self.vertex_colors(&acc, n, &format!("{loc}.attributes.COLOR_0"))?),
        };
        let flat: Vec<u32> = match prim.indices() {
            Some(acc) => self.read_indices(&acc, &format!("{loc}.indices"))?,
            None => (0..n as u32).collect(),
        };
        if let Some(bad) = flat.iter().find(|&&i| i as usize >= n) {
            return Err(self.err(
                format!("{loc}.indices"),
                format!("triangle index {bad} ≥ vertex count {n}"),
            ));
        }
        let tris: Vec<[u32; 3]> = match mode {
            Mode::TriangleStrip => (0..flat.len().saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [flat[i], flat[i + 1], flat[i + 2]]
                    } else {
                        [flat[i + 1], flat[i], flat[i + 2]]
                    }
                })
                .collect(),
            Mode::TriangleFan => (1..flat.len().saturating_sub(1))
                .map(|i| [flat[0], flat[i], flat[i + 1]])
                .collect(),
            _ => {
                if !flat.len().is_multiple_of(3) {
                    self.warn(format!(
                        "{loc}: index count {} is not a multiple of 3; the rest is ignored",
                        flat.len()
                    ));
                }
                flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
            }
        };
        let mut indices = Vec::with_capacity(tris.len());
        for t in tris {
            let [a, b, c] = t;
            if !keep_triangle(&positions, t, &mut self.degenerate) {
                continue;
            }
            // A mirroring transform turns CCW into CW: swap to keep the front face.
            indices.push(if flip { [a, c, b] } else { [a, b, c] });
        }
        if indices.is_empty() {
            return Ok(None);
        }
        let material = match prim.material().index() {
            Some(i) if i < self.scene.materials.len() => i,
            Some(i) => {
                return Err(self.err(
                    format!("{loc}.material"),
                    format!("material index {i} out of range"),
                ))
            }
            None => self.default_material(),
        };
        let name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("mesh{}", mesh.index()));
        let mut out = Mesh {
            name,
            positions,
            normals,
            uvs,
            colors,
            tangents: None,
            indices,
            material,
        };
        if self.scene.materials[material].normal_texture.is_some() {
            let local = LocalGeometry {
                positions: &local_pos,
                normals: local_normals.as_deref(),
                world,
                flip,
            };
            self.tangents(prim, &loc, &mut out, &local)?;
        }
        Ok(Some(out))
    }

    /// `COLOR_0` as linear RGBA (vec3 or vec4; float or normalized unsigned byte/short).
    fn vertex_colors(
        &mut self,
        acc: &gltf::Accessor,
        n: usize,
        loc: &str,
    ) -> crate::Result<Vec<[f32; 4]>> {
        use gltf::accessor::{DataType, Dimensions};
        if matches!(acc.data_type(), DataType::I8 | DataType::I16) {
            return Err(self.err(
                format!("{loc} (accessors[{}])", acc.index()),
                "vertex colours must be float or normalized unsigned byte/short",
            ));
        }
        let colors: Vec<[f32; 4]> = match acc.dimensions() {
            Dimensions::Vec3 => self
                .read_floats::<3>(acc, true, loc)?
                .into_iter()
                .map(|[r, g, b]| [r, g, b, 1.0])
                .collect(),
            _ => self.read_floats::<4>(acc, true, loc)?,
        };
        if colors.len() != n {
            return Err(self.err(loc, format!("{} colours for {n} vertices", colors.len())));
        }
        if let Some(v) = colors
            .iter()
            .position(|c| !c.iter().all(|x| x.is_finite() && *x >= 0.0))
        {
            return Err(self.err(
                loc,
                format!("vertex {v} colour is negative, NaN or infinite"),
            ));
        }
        Ok(colors)
    }

    /// World-space tangents of a mesh whose material has a normal texture: the
    /// primitive's `TANGENT`, else MikkTSpace's (the tangent space glTF specifies for
    /// normal textures when the file has none). MikkTSpace runs on the primitive's own
    /// coordinates and winding, with V flipped so that its bitangent points up in the
    /// image, which is glTF's +Y of a normal texel; it may split vertices whose faces
    /// disagree on the tangent.
    fn tangents(
        &mut self,
        prim: &gltf::Primitive,
        loc: &str,
        mesh: &mut Mesh,
        local: &LocalGeometry,
    ) -> crate::Result<()> {
        let n = mesh.positions.len();
        let Some(uvs) = mesh.uvs.clone() else {
            self.warn(format!(
                "{loc}: the material's normalTexture needs TEXCOORD_0, which the primitive lacks; not applied"
            ));
            return Ok(());
        };
        let m3 = Mat3::from_mat4(*local.world);
        let handedness = if local.flip { -1.0 } else { 1.0 };
        let to_world = |t: [f32; 4]| -> [f32; 4] {
            let v = (m3 * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
            let v = if v.is_finite() { v } else { Vec3::ZERO };
            let w = if t[3] < 0.0 { -handedness } else { handedness };
            [v.x, v.y, v.z, w]
        };
        if let Some(acc) = prim.get(&gltf::Semantic::Tangents) {
            let tl = self.read_floats::<4>(&acc, false, &format!("{loc}.attributes.TANGENT"))?;
            if tl.len() != n {
                return Err(self.err(
                    format!("{loc}.attributes.TANGENT"),
                    format!("{} tangents for {n} vertices", tl.len()),
                ));
            }
            mesh.tangents = Some(tl.into_iter().map(to_world).collect());
            return Ok(());
        }
        // The triangles in the file's winding.
        let faces: Vec<[u32; 3]> = mesh
            .indices
            .iter()
            .map(|&[a, b, c]| if local.flip { [a, c, b] } else { [a, b, c] })
            .collect();
        let mut geometry = MikkGeometry {
            faces: &faces,
            positions: local.positions,
            normals: local.normals,
            uvs: &uvs,
            tangents: vec![[[0.0; 4]; 3]; faces.len()],
        };
        if !mikktspace::generate_tangents(&mut geometry) {
            self.warn(format!(
                "{loc}: MikkTSpace could not generate tangents; normalTexture not applied"
            ));
            return Ok(());
        }
        // One vertex per distinct (vertex, tangent): faces that share a vertex but not a
        // tangent get copies of it.
        let mut welded: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
        let mut source: Vec<u32> = Vec::new();
        let mut tangents: Vec<[f32; 4]> = Vec::new();
        let mut indices = Vec::with_capacity(faces.len());
        for (face, corners) in faces.iter().zip(&geometry.tangents) {
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let t = to_world(corners[k]);
                let key = (face[k], t.map(f32::to_bits));
                tri[k] = *welded.entry(key).or_insert_with(|| {
                    source.push(face[k]);
                    tangents.push(t);
                    (source.len() - 1) as u32
                });
            }
            indices.push(if local.flip {
                [tri[0], tri[2], tri[1]]
            } else {
                tri
            });
        }
        fn gather<T: Copy>(v: &[T], source: &[u32]) -> Vec<T> {
            source.iter().map(|&i| v[i as usize]).collect()
        }
        mesh.positions = gather(&mesh.positions, &source);
        mesh.normals = mesh.normals.as_deref().map(|v| gather(v, &source));
        mesh.uvs = Some(gather(&uvs, &source));
        mesh.colors = mesh.colors.as_deref().map(|v| gather(v, &source));
        mesh.indices = indices;
        mesh.tangents = Some(tangents);
        Ok(())
    }
}
