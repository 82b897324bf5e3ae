//! OBJ/MTL (through tobj) → [`SceneDesc`](super::SceneDesc).
//!
//! tobj does the parsing (`triangulate` + `single_index`); its errors carry no line number,
//! so on an error the text is re-scanned with a simple tokenizer ([`find_bad_line`]) to name
//! the first line that looks wrong. OBJ has no cameras or lights: those come from a sidecar.
use super::files::{folder_of, resolve_in_folder};
use super::images::{decode_texture, read_image_file};
use super::obj_check::{check_mtl, check_obj, MtlBlock};
use super::triangles::{degenerate_warning, keep_triangle};
use super::{Material, Mesh, SceneDesc, Specular, TextureRef};
use crate::Error;
use glam::{Vec2, Vec3};
use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// Options the sidecar gives an OBJ load.
#[derive(Debug, Clone)]
pub struct ObjOptions {
    /// Metres per OBJ unit.
    pub metres_per_unit: f32,
}

impl Default for ObjOptions {
    fn default() -> Self {
        ObjOptions {
            metres_per_unit: 1.0,
        }
    }
}

/// One `mtllib` as tobj asked for it: the resolved file, how many materials it gave, or
/// why it failed, and what the re-reading of its text found.
struct MtlRecord {
    file: PathBuf,
    result: Result<usize, String>,
    scan: MtlScan,
}

/// An MTL text read again for line numbers ([`check_mtl`]).
#[derive(Default)]
struct MtlScan {
    /// Each material's statement lines, in tobj's order.
    blocks: Vec<MtlBlock>,
    /// (line, message) for each statement not used.
    warnings: Vec<(usize, String)>,
}

/// Load an OBJ file and its MTL files.
pub fn load(path: &Path, options: &ObjOptions) -> crate::Result<SceneDesc> {
    // Last-resort guard: tobj parses untrusted text; a panic in it (none is known; see the
    // `obj_mangled_lines_never_panic` test) becomes an error instead of taking the program down.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load_inner(path, options)))
        .unwrap_or_else(|_| Err(Error::scene(path, "malformed OBJ: the OBJ reader failed")))
}

/// `tobj::load_mtl`, but first refusing the lines tobj 4.0.5 panics on: `Ka`/`Kd`/`Ks`/`Ke`
/// with fewer than three values reach `parse_float3`, which `.unwrap()`s a short `Vec`
/// into `[f32; 3]` (found by the `obj` fuzz target; regression file
/// `tests/malformed/obj-fuzz-mtl-short-kd.obj`). Such a line becomes a MaterialParseError,
/// the error tobj gives for a malformed number on the same line.
fn load_mtl_checked(full: &Path, scan: &mut MtlScan) -> tobj::MTLLoadResult {
    let bytes = std::fs::read(full).map_err(|_| tobj::LoadError::OpenFileFailed)?;
    (scan.blocks, scan.warnings) = check_mtl(&String::from_utf8_lossy(&bytes));
    for line in bytes.split(|&b| b == b'\n') {
        let Ok(line) = std::str::from_utf8(line) else {
            continue; // tobj's own UTF-8 check reports this line as a ReadError
        };
        let mut words = line.split_whitespace();
        if matches!(words.next(), Some("Ka" | "Kd" | "Ks" | "Ke")) && words.count() < 3 {
            return Err(tobj::LoadError::MaterialParseError);
        }
    }
    tobj::load_mtl_buf(&mut std::io::Cursor::new(bytes))
}

fn load_inner(path: &Path, options: &ObjOptions) -> crate::Result<SceneDesc> {
    let mpu = options.metres_per_unit;
    if !(mpu.is_finite() && mpu > 0.0) {
        return Err(Error::scene(
            path,
            format!("metres_per_unit must be a positive number, got {mpu}"),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if let Some(what) = binary_kind(&bytes) {
        return Err(Error::scene(
            path,
            format!("not an OBJ file: it holds binary data ({what}); an OBJ file is text"),
        ));
    }
    let text = String::from_utf8_lossy(&bytes);
    let folder = folder_of(path);
    let mtls: RefCell<Vec<MtlRecord>> = RefCell::new(Vec::new());
    let loader = |p: &Path| {
        let rel = p.to_string_lossy().to_string();
        match resolve_in_folder(&folder, &rel) {
            Err(m) => {
                mtls.borrow_mut().push(MtlRecord {
                    file: folder.join(&rel),
                    result: Err(format!("MTL file '{rel}' {m}")),
                    scan: MtlScan::default(),
                });
                Err(tobj::LoadError::OpenFileFailed)
            }
            Ok(full) => {
                let mut scan = MtlScan::default();
                let r = load_mtl_checked(&full, &mut scan);
                let result = match &r {
                    Ok((mats, _)) => Ok(mats.len()),
                    Err(e) => Err(format!("MTL file '{rel}': {}", describe(e))),
                };
                mtls.borrow_mut().push(MtlRecord {
                    file: full,
                    result,
                    scan,
                });
                r
            }
        }
    };
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, materials) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(text.as_bytes()), &opts, loader).map_err(
            |e| match find_bad_line(&text) {
                Some((line, why)) => Error::scene_at(
                    path,
                    format!("line {line}"),
                    format!("OBJ parse error: {} ({why})", describe(&e)),
                ),
                None => Error::scene(path, format!("OBJ parse error: {}", describe(&e))),
            },
        )?;
    let mtls = mtls.into_inner();
    if let Some(bad) = mtls.iter().find_map(|m| m.result.as_ref().err()) {
        return Err(Error::scene(path, bad.clone()));
    }
    let materials = materials
        .map_err(|e| Error::scene(path, format!("cannot load materials: {}", describe(&e))))?;

    let mut scene = SceneDesc {
        source: path.to_path_buf(),
        ..Default::default()
    };
    let warn =
        |scene: &mut SceneDesc, m: String| scene.warnings.push(format!("{}: {m}", path.display()));
    for (line, w) in check_obj(&text) {
        scene
            .warnings
            .push(format!("{}:{line}: {w}", path.display()));
    }
    for rec in &mtls {
        for (line, w) in &rec.scan.warnings {
            scene
                .warnings
                .push(format!("{}:{line}: {w}", rec.file.display()));
        }
    }
    // Material i came from the MTL whose range of indices holds i (tobj appends in order),
    // and is the k-th `newmtl` of that file.
    let mut mtl_of = Vec::with_capacity(materials.len());
    for rec in &mtls {
        for k in 0..*rec.result.as_ref().unwrap_or(&0) {
            mtl_of.push((rec.file.as_path(), rec.scan.blocks.get(k)));
        }
    }
    for (i, m) in materials.iter().enumerate() {
        let (mtl, block) = mtl_of.get(i).copied().unwrap_or((path, None));
        let mat = material(&mut scene, path, mtl, block, m)?;
        scene.materials.push(mat);
    }
    let mut default_material = None;
    let mut dropped = (0, 0);
    for model in &models {
        let mesh = &model.mesh;
        let name = model.name.clone();
        if mesh.positions.len() % 3 != 0 {
            return Err(Error::scene(
                path,
                format!("object '{name}': position data is not a multiple of 3"),
            ));
        }
        let n = mesh.positions.len() / 3;
        let positions: Vec<Vec3> = mesh
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]) * mpu)
            .collect();
        if let Some(v) = positions.iter().position(|p| !p.is_finite()) {
            let loc = find_bad_line(&text)
                .map(|(l, _)| format!("line {l}"))
                .unwrap_or_else(|| format!("object '{name}' vertex {v}"));
            return Err(Error::scene_at(
                path,
                loc,
                format!("object '{name}': vertex position is NaN or infinite"),
            ));
        }
        let normals = if mesh.normals.is_empty() {
            None
        } else if mesh.normals.len() != mesh.positions.len() {
            warn(
                &mut scene,
                format!("object '{name}': only some faces have normals (vn); flat shading used"),
            );
            None
        } else {
            let nv: Vec<Vec3> = mesh
                .normals
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]).normalize_or_zero())
                .collect();
            if nv.iter().any(|v| *v == Vec3::ZERO || !v.is_finite()) {
                warn(
                    &mut scene,
                    format!("object '{name}': zero or non-finite normals (vn); flat shading used"),
                );
                None
            } else {
                Some(nv)
            }
        };
        let uvs = if mesh.texcoords.is_empty() {
            None
        } else if mesh.texcoords.len() != 2 * n {
            warn(
                &mut scene,
                format!("object '{name}': only some faces have texture coordinates (vt); ignored"),
            );
            None
        } else if mesh.texcoords.iter().any(|c| !c.is_finite()) {
            return Err(Error::scene(
                path,
                format!("object '{name}': texture coordinate is NaN or infinite"),
            ));
        } else {
            // OBJ's texture origin is bottom-left, glTF's (ours) top-left.
            Some(
                mesh.texcoords
                    .chunks_exact(2)
                    .map(|c| Vec2::new(c[0], 1.0 - c[1]))
                    .collect(),
            )
        };
        if mesh.indices.len() % 3 != 0 {
            return Err(Error::scene(
                path,
                format!("object '{name}': face data did not triangulate"),
            ));
        }
        let mut indices = Vec::with_capacity(mesh.indices.len() / 3);
        for c in mesh.indices.chunks_exact(3) {
            let t = [c[0], c[1], c[2]];
            if let Some(bad) = t.iter().find(|&&i| i as usize >= n) {
                return Err(Error::scene(
                    path,
                    format!("object '{name}': face index {bad} ≥ vertex count {n}"),
                ));
            }
            if keep_triangle(&positions, t, &mut dropped) {
                indices.push(t);
            }
        }
        if indices.is_empty() {
            continue;
        }
        let material = match mesh.material_id {
            Some(i) if i < scene.materials.len() => i,
            _ => *default_material.get_or_insert_with(|| {
                scene.materials.push(Material::default());
                scene.materials.len() - 1
            }),
        };
        scene.meshes.push(Mesh {
            name,
            positions,
            normals,
            uvs,
            indices,
            material,
            ..Mesh::default()
        });
    }
    if let Some(w) = degenerate_warning(dropped) {
        warn(&mut scene, w);
    }
    Ok(scene)
}

/// One MTL material as tonemeter renders it: `Kd` (else 0.8 grey) the Lambertian base
/// colour, `Ks` a GGX lobe of constant reflectance added to it, with its roughness from
/// `Ns`, and `Ke` the emitted luminance. `illum 0` and `1` mean "no specular" in MTL and are
/// honoured: `Ks` is then not used (with a warning if it is not zero). Exporters write `Ks`
/// even when nothing glossy was meant: Blender's writes its Specular value, `Ks 0.5 0.5 0.5`
/// by default, which gives a glossy lobe and, over a bright `Kd`, more reflected light than
/// received (warned). `Ks 0` (or no `Ks`) is a Lambertian surface.
fn material(
    scene: &mut SceneDesc,
    obj: &Path,
    mtl: &Path,
    block: Option<&MtlBlock>,
    m: &tobj::Material,
) -> crate::Result<Material> {
    let mtl_name = mtl
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    // `key`'s line in this material's block (the newmtl line if absent), for messages.
    let at = |key: &str| {
        block
            .map(|b| format!(":{}", b.line_of(key)))
            .unwrap_or_default()
    };
    let warn = |scene: &mut SceneDesc, line: String, s: String| {
        scene.warnings.push(format!("{}{line}: {s}", mtl.display()))
    };
    let name = m.name.clone();
    let finite3 = |v: Option<[f32; 3]>, what: &str| -> crate::Result<Option<[f32; 3]>> {
        match v {
            Some(c) if c.iter().any(|x| !x.is_finite() || *x < 0.0) => Err(Error::scene(
                mtl,
                format!("material '{name}': {what} must be finite and non-negative"),
            )),
            other => Ok(other),
        }
    };
    let kd = finite3(m.diffuse, "Kd")?;
    let ks = finite3(m.specular, "Ks")?;
    let ke = finite3(m.emissive, "Ke")?;
    let ka = finite3(m.ambient, "Ka")?;
    let mut mat = Material {
        name: name.clone(),
        base_color: kd.unwrap_or([0.8; 3]),
        ..Material::default()
    };
    let ks = match (ks, m.illumination_model) {
        (Some(k), Some(illum @ (0 | 1))) if k.iter().any(|&x| x > 0.0) => {
            warn(
                scene,
                at("Ks"),
                format!(
                    "material '{name}': Ks {} {} {} not used: illum {illum} means no specular reflection (Kd only); write illum 2 for a glossy lobe",
                    short(k[0]), short(k[1]), short(k[2])
                ),
            );
            [0.0; 3]
        }
        (k, _) => k.unwrap_or([0.0; 3]),
    };
    // MTL's `Ks` is the Phong lobe's reflectance: zero (or absent) is a Lambertian surface.
    mat.specular = Specular::Constant(ks);
    if ks.iter().any(|&x| x > 0.0) {
        let ns = m
            .shininess
            .filter(|s| s.is_finite())
            .unwrap_or(0.0)
            .max(0.0);
        // Phong exponent → GGX alpha (Walter et al.'s Beckmann fit) → perceptual roughness.
        let alpha = (2.0 / (ns + 2.0)).sqrt();
        mat.roughness = alpha.sqrt();
    }
    let over: Vec<String> = ["red", "green", "blue"]
        .iter()
        .zip(mat.base_color.iter().zip(&ks))
        .filter(|(_, (d, s))| *d + *s > 1.0)
        .map(|(c, (d, s))| format!("{c} {} + {} = {}", short(*d), short(*s), short(d + s)))
        .collect();
    if !over.is_empty() {
        warn(
            scene,
            at("newmtl"),
            format!(
                "material '{name}': Kd + Ks is above 1 ({}): the surface reflects more light than it receives",
                over.join(", ")
            ),
        );
    }
    mat.metallic = 0.0;
    if let Some(ke) = ke {
        mat.emission_cd_m2 = ke;
    } else if ka.is_some_and(|a| a.iter().any(|&x| x > 1.0)) {
        warn(
            scene,
            at("Ka"),
            format!("material '{name}': Ka above 1 (old exporters' emission) is not treated as emission; give it an [[emitter]] in a sidecar or a Ke"),
        );
    }
    if let Some(tex) = m.diffuse_texture.as_deref() {
        // `map_Kd -opt value file.png`: the file is the last word.
        let file = if tex.trim_start().starts_with('-') {
            tex.split_whitespace().last().unwrap_or(tex)
        } else {
            tex.trim()
        };
        let what = format!("map_Kd of material '{name}' in {mtl_name}");
        let bytes =
            read_image_file(&folder_of(mtl), file, &what).map_err(|m| Error::scene(obj, m))?;
        let t =
            decode_texture(&bytes, file.to_string(), &what).map_err(|m| Error::scene(obj, m))?;
        scene.textures.push(t);
        mat.base_color_texture = Some(TextureRef::new(scene.textures.len() - 1));
    }
    Ok(mat)
}

/// A number for a message: at most 4 decimals, no float noise (0.8 + 0.5 prints as 1.3).
fn short(x: f32) -> String {
    format!("{}", (f64::from(x) * 1e4).round() / 1e4)
}

/// tobj's error kinds in plain words.
fn describe(e: &tobj::LoadError) -> String {
    use tobj::LoadError as L;
    let s = match e {
        L::OpenFileFailed => "the file cannot be opened",
        L::ReadError => "the file cannot be read",
        L::UnrecognizedCharacter => "unrecognised character",
        L::PositionParseError => "a vertex position (v) is malformed",
        L::NormalParseError => "a normal (vn) is malformed",
        L::TexcoordParseError => "a texture coordinate (vt) is malformed",
        L::FaceParseError => "a face (f) is malformed",
        L::MaterialParseError => "a material statement is malformed",
        L::InvalidObjectName => "an object name is invalid",
        L::InvalidPolygon => "a face has fewer than 3 vertices",
        L::FaceVertexOutOfBounds => "a face refers to a vertex that does not exist",
        L::FaceTexCoordOutOfBounds => "a face refers to a texture coordinate that does not exist",
        L::FaceNormalOutOfBounds => "a face refers to a normal that does not exist",
        L::ColorParseError => "a colour is malformed",
        L::ScalingByZeroError => "a scale of zero",
        _ => return format!("{e:?}"),
    };
    s.to_string()
}

/// The first line (1-based) that a simple tokenizer finds wrong, and why: numbers that do
/// not parse (or are not finite), faces with fewer than 3 corners, references to vertices,
/// texture coordinates or normals not yet defined.
pub(crate) fn find_bad_line(text: &str) -> Option<(usize, String)> {
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    let floats_ok = |w: &[&str], n: usize| {
        w.len() >= n
            && w.iter()
                .take(n)
                .all(|t| t.parse::<f32>().is_ok_and(f32::is_finite))
    };
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((&key, rest)) = words.split_first() else {
            continue;
        };
        let bad = |why: &str| Some((i + 1, why.to_string()));
        match key {
            "v" if !floats_ok(rest, 3) => return bad("a vertex needs 3 finite numbers"),
            "v" => nv += 1,
            "vn" if !floats_ok(rest, 3) => return bad("a normal needs 3 finite numbers"),
            "vn" => nvn += 1,
            "vt" if !floats_ok(rest, 1) => return bad("a texture coordinate needs finite numbers"),
            "vt" => nvt += 1,
            "usemtl" | "mtllib" | "newmtl" if rest.is_empty() => {
                return bad(&format!("'{key}' needs a name"))
            }
            "f" => {
                if rest.len() < 3 {
                    return bad("a face needs at least 3 corners");
                }
                for corner in rest {
                    for (k, part) in corner.split('/').enumerate() {
                        let count = match k {
                            0 => nv,
                            1 => nvt,
                            2 => nvn,
                            _ => return bad("a face corner has more than 3 parts"),
                        };
                        if part.is_empty() && k > 0 {
                            continue;
                        }
                        match part.parse::<i64>() {
                            Ok(ix) if ix != 0 && ix.abs() <= count => {}
                            Ok(_) => {
                                return bad(&format!(
                                "face corner '{corner}' refers to an element that does not exist"
                            ))
                            }
                            Err(_) => {
                                return bad(&format!("face corner '{corner}' is not a number"))
                            }
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// What a file that cannot be OBJ text looks like (a known signature, else a NUL byte near
/// the start), so that e.g. a renamed PNG is named as such instead of loading as an empty
/// scene.
fn binary_kind(bytes: &[u8]) -> Option<&'static str> {
    const SIGNATURES: [(&[u8], &str); 5] = [
        (b"\x89PNG", "it starts like a PNG image"),
        (b"\xFF\xD8\xFF", "it starts like a JPEG image"),
        (b"glTF", "it starts like a binary glTF (.glb)"),
        (b"\x76\x2F\x31\x01", "it starts like an OpenEXR image"),
        (b"PK\x03\x04", "it starts like a ZIP archive"),
    ];
    SIGNATURES
        .iter()
        .find(|(sig, _)| bytes.starts_with(sig))
        .map(|(_, what)| *what)
        .or_else(|| {
            bytes[..bytes.len().min(8192)]
                .contains(&0)
                .then_some("a NUL byte near the start")
        })
}

#[cfg(test)]
mod tests {
    use super::find_bad_line;

    #[test]
    fn bad_line_finder() {
        assert_eq!(find_bad_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), None);
        assert_eq!(
            find_bad_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n"),
            None
        );
        assert_eq!(
            find_bad_line("# c\nv 0 0 0\nv 1 x 0\n").map(|b| b.0),
            Some(3)
        );
        assert_eq!(find_bad_line("v 0 0 0\nf 1 1\n").map(|b| b.0), Some(2));
        assert_eq!(
            find_bad_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n").map(|b| b.0),
            Some(4)
        );
        assert_eq!(
            find_bad_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2 3\n").map(|b| b.0),
            Some(4)
        );
        assert_eq!(find_bad_line("v inf 0 0\n").map(|b| b.0), Some(1));
    }
}
