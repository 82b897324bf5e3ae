//! glTF materials → [`Material`]: the metallic-roughness factors and the extensions
//! tonemeter implements (emissive strength, ior, specular, transmission, volume), alpha
//! modes, and each texture slot's reference: image (decoded once per image), sampler and
//! `KHR_texture_transform`.
use super::Ctx;
use crate::scene::images::decode_texture;
use crate::scene::{AlphaMode, Material, Specular, TextureRef, TextureSampling, Wrap};
use glam::{Affine2, Mat2, Vec2};

/// `KHR_texture_transform` as an affine map of texture coordinates, uv' = T·R·S·uv. The
/// rotation turns the UVs counter-clockwise as seen in UV space, whose V axis points down
/// (the extension's text and its example, "offset [0, 1], rotation π/2, scale ½ uses the
/// lower left quadrant rotated clockwise", and the implementations it lists): u' = cos·u
/// + sin·v, v' = −sin·u + cos·v. (The GLSL listing's column-major matrix is the transpose,
/// which contradicts its own example.)
fn uv_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Affine2 {
    let (s, c) = rotation.sin_cos();
    let rs = Mat2::from_cols(Vec2::new(c, -s) * scale[0], Vec2::new(s, c) * scale[1]);
    Affine2::from_mat2_translation(rs, Vec2::from_array(offset))
}

impl Ctx<'_> {
    pub(super) fn material(&mut self, m: &gltf::Material) -> crate::Result<Material> {
        let idx = m.index().unwrap_or(0);
        let name = m
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("material{idx}"));
        let loc = format!("materials[{idx}]");
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let emissive = m.emissive_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = emissive.map(|c| c * strength);
        let mr = [pbr.metallic_factor(), pbr.roughness_factor()];
        let ior = m.ior().unwrap_or(1.5);
        let spec = m.specular();
        let specular_factor = spec.as_ref().map_or(1.0, |s| s.specular_factor());
        let specular_color = spec
            .as_ref()
            .map_or([1.0; 3], |s| s.specular_color_factor());
        let transmission = m.transmission();
        let transmission_factor = transmission
            .as_ref()
            .map_or(0.0, |t| t.transmission_factor());
        if bc
            .iter()
            .chain(emission.iter())
            .chain(mr.iter())
            .chain(specular_color.iter())
            .chain([specular_factor, transmission_factor].iter())
            .any(|v| !v.is_finite() || *v < 0.0)
        {
            return Err(self.err(
                loc,
                format!("material '{name}': factors must be finite and non-negative"),
            ));
        }
        if !(ior == 0.0 || (ior >= 1.0 && ior.is_finite())) {
            return Err(self.err(
                format!("{loc}.extensions.KHR_materials_ior.ior"),
                format!("material '{name}': ior must be at least 1 (or 0), got {ior}"),
            ));
        }
        let mut mat = Material {
            name: name.clone(),
            base_color: [bc[0], bc[1], bc[2]],
            base_color_texture: None,
            metallic: pbr.metallic_factor().min(1.0),
            roughness: pbr.roughness_factor().min(1.0),
            metallic_roughness_texture: None,
            specular: Specular::Dielectric {
                ior,
                factor: specular_factor.min(1.0),
                color: specular_color,
            },
            specular_texture: None,
            specular_color_texture: None,
            transmission: transmission_factor.min(1.0),
            transmission_texture: None,
            thin_walled: true,
            emission_cd_m2: emission,
            emission_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            double_sided: m.double_sided(),
            alpha_mode: AlphaMode::Opaque,
            alpha: bc[3].min(1.0),
        };
        if let Some(t) = pbr.base_color_texture() {
            mat.base_color_texture = Some(self.texture(&t, &name, "baseColorTexture")?);
        }
        if let Some(t) = m.emissive_texture() {
            mat.emission_texture = Some(self.texture(&t, &name, "emissiveTexture")?);
        }
        if let Some(t) = pbr.metallic_roughness_texture() {
            mat.metallic_roughness_texture =
                Some(self.texture(&t, &name, "metallicRoughnessTexture")?);
        }
        if let Some(s) = &spec {
            if let Some(t) = s.specular_texture() {
                mat.specular_texture = Some(self.texture(&t, &name, "specularTexture")?);
            }
            if let Some(t) = s.specular_color_texture() {
                mat.specular_color_texture =
                    Some(self.texture(&t, &name, "specularColorTexture")?);
            }
        }
        if let Some(t) = transmission.as_ref().and_then(|t| t.transmission_texture()) {
            mat.transmission_texture = Some(self.texture(&t, &name, "transmissionTexture")?);
        }
        if let Some(t) = m.normal_texture() {
            mat.normal_scale = t.scale();
            mat.normal_texture = Some(self.normal_texture(idx, &t, &name)?);
        }
        mat.alpha_mode = self.alpha_mode(m, &loc, &name)?;
        // KHR_materials_volume: a thickness above zero makes the mesh the boundary of a
        // volume, whose surfaces refract with the material's ior; zero (or no extension)
        // is a thin wall. (The thickness itself only serves rasterisers, which cannot
        // trace the volume: a path tracer meets the far surface.)
        mat.thin_walled = !m.volume().is_some_and(|v| v.thickness_factor() > 0.0);
        Ok(mat)
    }

    pub(super) fn default_material(&mut self) -> usize {
        if let Some(i) = self.default_material {
            return i;
        }
        // glTF 2.0 spec defaults: baseColorFactor [1,1,1,1], metallicFactor 1, roughnessFactor 1.
        self.scene.materials.push(Material {
            name: "default".into(),
            base_color: [1.0; 3],
            metallic: 1.0,
            roughness: 1.0,
            ..Material::default()
        });
        let i = self.scene.materials.len() - 1;
        self.default_material = Some(i);
        i
    }

    /// glTF `alphaMode` and `alphaCutoff` of material `m`.
    fn alpha_mode(&self, m: &gltf::Material, loc: &str, name: &str) -> crate::Result<AlphaMode> {
        Ok(match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            gltf::material::AlphaMode::Mask => {
                let cutoff = m.alpha_cutoff().unwrap_or(0.5);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(self.err(
                        format!("{loc}.alphaCutoff"),
                        format!("material '{name}': alphaCutoff must be a non-negative number, got {cutoff}"),
                    ));
                }
                AlphaMode::Mask(cutoff)
            }
        })
    }

    /// A material's `normalTexture` (the gltf crate reads no extensions on it, so its
    /// `KHR_texture_transform` comes from the JSON).
    fn normal_texture(
        &mut self,
        material: usize,
        t: &gltf::material::NormalTexture,
        mat: &str,
    ) -> crate::Result<TextureRef> {
        let slot = "normalTexture";
        let ext = self
            .raw
            .get("materials")
            .and_then(|ms| ms.get(material))
            .and_then(|m| m.get(slot))
            .and_then(|n| n.get("extensions"))
            .and_then(|x| x.get("KHR_texture_transform"));
        let transform = match ext {
            None => None,
            Some(v) => {
                let tt: gltf::json::extensions::texture::TextureTransform =
                    serde_json::from_value(v.clone()).map_err(|e| {
                        self.err(
                            format!(
                                "materials[{material}].{slot}.extensions.KHR_texture_transform"
                            ),
                            format!("material '{mat}': {e}"),
                        )
                    })?;
                Some((tt.offset.0, tt.rotation.0, tt.scale.0, tt.tex_coord))
            }
        };
        self.texture_ref(t.texture(), t.tex_coord(), transform, mat, slot)
    }

    fn texture(
        &mut self,
        info: &gltf::texture::Info,
        mat: &str,
        slot: &str,
    ) -> crate::Result<TextureRef> {
        let transform = info
            .texture_transform()
            .map(|t| (t.offset(), t.rotation(), t.scale(), t.tex_coord()));
        self.texture_ref(info.texture(), info.tex_coord(), transform, mat, slot)
    }

    /// The reference of one material slot to `texture`: its image (decoded once per
    /// image), its sampler, and its `KHR_texture_transform` (offset, rotation, scale,
    /// texCoord override).
    fn texture_ref(
        &mut self,
        texture: gltf::Texture,
        tex_coord: u32,
        transform: Option<([f32; 2], f32, [f32; 2], Option<u32>)>,
        mat: &str,
        slot: &str,
    ) -> crate::Result<TextureRef> {
        let tex_coord = transform.and_then(|t| t.3).unwrap_or(tex_coord);
        if tex_coord != 0 {
            self.warn(format!(
                "material '{mat}' {slot}: TEXCOORD_{tex_coord} not supported, TEXCOORD_0 used"
            ));
        }
        let transform = match transform {
            None => None,
            Some((offset, rotation, scale, _)) => {
                if !offset
                    .iter()
                    .chain(&scale)
                    .chain([&rotation])
                    .all(|v| v.is_finite())
                {
                    return Err(self.err(
                        format!("textures[{}]", texture.index()),
                        format!(
                            "material '{mat}' {slot}: KHR_texture_transform values must be finite"
                        ),
                    ));
                }
                Some(uv_transform(offset, rotation, scale))
            }
        };
        let sampler = texture.sampler();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        };
        let sampling = TextureSampling {
            wrap_s: wrap(sampler.wrap_s()),
            wrap_t: wrap(sampler.wrap_t()),
            nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
        };
        let reference = |t: usize| TextureRef {
            texture: t,
            sampling,
            transform,
        };
        let image = texture.source();
        let ii = image.index();
        if let Some(&t) = self.image_cache.get(&ii) {
            return Ok(reference(t));
        }
        let loc = format!("images[{ii}]");
        let what = format!("{slot} of material '{mat}'");
        let (bytes, name) = self.image_bytes(&image, &loc, &what)?;
        let tex = decode_texture(&bytes, name, &what).map_err(|m| self.err(&loc, m))?;
        self.scene.textures.push(tex);
        let t = self.scene.textures.len() - 1;
        self.image_cache.insert(ii, t);
        Ok(reference(t))
    }
}
