//! Warnings for OBJ and MTL statements tonemeter does not use, with their line numbers.
//!
//! tobj parses the files but keeps no line numbers and drops statements it does not know
//! without a word, so the text is read again here, statement by statement. The values
//! themselves still come from tobj; this module only says what is not honoured, and where
//! each material's statements are (for the material checks in [`super::obj`]).
use super::names::nearest_key;

/// MTL statements tonemeter reads (see `obj::material` for how).
const MTL_USED: &[&str] = &[
    "newmtl", "Kd", "Ks", "Ke", "Ns", "map_Kd", "Ka", "d", "Tr", "illum",
];

/// MTL statements tonemeter does not use, with what that leaves out.
const MTL_IGNORED: &[(&str, &str)] = &[
    ("Ni", "index of refraction: MTL materials get no Fresnel term and no refraction; the Ks lobe reflects the same at every angle"),
    ("Tf", "transmission filter colour: transparency is not modelled"),
    ("sharpness", "reflection-map sharpness: reflection maps are not used"),
    ("map_Ka", "ambient texture: ambient light is not a term of its own in a path tracer"),
    ("map_Ks", "specular colour texture: Ks is used without it"),
    ("map_Ns", "shininess texture: Ns is used without it"),
    ("map_ns", "shininess texture: Ns is used without it"),
    ("map_NS", "shininess texture: Ns is used without it"),
    ("map_d", "opacity texture: transparency is not modelled; rendered opaque"),
    ("map_Tr", "transparency texture: transparency is not modelled; rendered opaque"),
    ("map_Bump", "bump map: shading normals come from the geometry"),
    ("map_bump", "bump map: shading normals come from the geometry"),
    ("bump", "bump map: shading normals come from the geometry"),
    ("norm", "normal map: shading normals come from the geometry"),
    ("disp", "displacement map: the geometry is used as it is"),
    ("decal", "decal texture: not applied"),
    ("refl", "reflection map: reflections are traced, not looked up"),
    ("map_Ke", "emission texture: Ke is used without it"),
    ("Pr", "PBR roughness: the roughness comes from Ns"),
    ("Pm", "PBR metallic: MTL materials are Kd plus a Ks lobe"),
    ("Ps", "PBR sheen: not rendered"),
    ("Pc", "PBR clear-coat thickness: not rendered"),
    ("Pcr", "PBR clear-coat roughness: not rendered"),
    ("aniso", "anisotropy: rendered isotropic"),
    ("anisor", "anisotropy rotation: rendered isotropic"),
    ("map_Pr", "PBR roughness texture: not used"),
    ("map_Pm", "PBR metallic texture: not used"),
    ("map_Ps", "PBR sheen texture: not used"),
];

/// OBJ statements tonemeter (through tobj) reads. `l` and `p` are read and have no surface.
const OBJ_USED: &[&str] = &[
    "v", "vt", "vn", "f", "o", "g", "s", "usemtl", "mtllib", "l", "p",
];

/// OBJ statements for free-form curves and surfaces.
const OBJ_FREEFORM: &[&str] = &[
    "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv",
    "sp", "end", "con", "ctech", "stech",
];

/// Other OBJ statements of the format that tonemeter does not support.
const OBJ_OTHER: &[&str] = &[
    "mg",
    "lod",
    "bevel",
    "c_interp",
    "d_interp",
    "usemap",
    "maplib",
    "shadow_obj",
    "trace_obj",
    "call",
    "csh",
];

/// Where one material's statements are in its MTL file (1-based lines).
#[derive(Debug, Default)]
pub(crate) struct MtlBlock {
    /// The `newmtl` line.
    pub line: usize,
    /// Each statement's keyword and line, in file order.
    pub statements: Vec<(String, usize)>,
}

impl MtlBlock {
    /// The line of the last `key` statement in the block (the one tobj keeps), else of
    /// `newmtl`.
    pub fn line_of(&self, key: &str) -> usize {
        self.statements
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map_or(self.line, |(_, l)| *l)
    }
}

/// A statement as quoted in a warning: whitespace collapsed, long ones shortened.
fn quote(line: &str) -> String {
    let s = line.split_whitespace().collect::<Vec<_>>().join(" ");
    match s.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s,
    }
}

/// The statements of an OBJ or MTL text: (1-based line, the line, its keyword, the words
/// after it), without blank lines and comments.
fn statements(
    text: &str,
) -> impl Iterator<Item = (usize, &str, &str, std::str::SplitWhitespace<'_>)> {
    text.lines().enumerate().filter_map(|(i, line)| {
        let mut words = line.split_whitespace();
        let key = words.next().filter(|k| !k.starts_with('#'))?;
        Some((i + 1, line, key, words))
    })
}

/// What `illum n` asks for that is not rendered; `None` for the models rendered as asked.
fn illum_not_honoured(n: &str) -> Option<&'static str> {
    Some(match n.parse::<u8>().ok()? {
        0 => "constant colour without lighting is not modelled; rendered as a lit surface",
        1..=3 => return None,
        4 => "glass transparency is not modelled; rendered as illum 2 (Kd plus an opaque Ks lobe)",
        5 => "Fresnel reflection is not modelled; rendered as illum 2 (Kd plus a Ks lobe that reflects the same at every angle)",
        6 => "refraction is not modelled; rendered as illum 2 (Kd plus an opaque Ks lobe)",
        7 => "refraction and Fresnel reflection are not modelled; rendered as illum 2 (Kd plus an opaque Ks lobe)",
        8 => "reflection from a reflection map without ray tracing is not modelled; rendered as illum 2 (reflections are traced)",
        9 => "glass transparency is not modelled; rendered as illum 2 (Kd plus an opaque Ks lobe)",
        10 => "casting shadows onto invisible surfaces is not modelled; rendered as illum 2",
        _ => "not an MTL illumination model (0 to 10); rendered as illum 2",
    })
}

/// Read an MTL text again: each material's statement lines (in `newmtl` order, as tobj
/// returns the materials), and a warning with its line for each statement not used.
pub(crate) fn check_mtl(text: &str) -> (Vec<MtlBlock>, Vec<(usize, String)>) {
    let mut blocks: Vec<MtlBlock> = Vec::new();
    let mut warnings = Vec::new();
    let known: Vec<&str> = MTL_USED
        .iter()
        .copied()
        .chain(MTL_IGNORED.iter().map(|(k, _)| *k))
        .collect();
    for (n, line, key, mut words) in statements(text) {
        let arg = words.next().unwrap_or("");
        let mut warn =
            |why: String| warnings.push((n, format!("'{}' ignored ({why})", quote(line))));
        if key == "newmtl" {
            blocks.push(MtlBlock {
                line: n,
                statements: Vec::new(),
            });
            continue;
        }
        let Some(block) = blocks.last_mut() else {
            warn("before the first newmtl, it belongs to no material".into());
            continue;
        };
        block.statements.push((key.to_string(), n));
        match key {
            "d" => {
                if arg.parse::<f32>().is_ok_and(|d| d < 1.0) {
                    warn("transparency is not modelled; rendered opaque".into());
                }
            }
            "Tr" => match arg.parse::<f32>() {
                Ok(t) if t > 0.0 => warn(format!(
                    "transparency {t}, that is d {}: transparency is not modelled; rendered opaque",
                    1.0 - t
                )),
                Ok(_) => {}
                Err(_) => warn("not a number".into()),
            },
            "illum" => {
                if let Some(why) = illum_not_honoured(arg) {
                    warn(why.into());
                }
            }
            k if MTL_USED.contains(&k) => {}
            k => match MTL_IGNORED.iter().find(|(name, _)| *name == k) {
                Some((_, why)) => warn((*why).into()),
                None => warn(match nearest_key(k, &known) {
                    Some(v) => format!("unknown MTL statement; did you mean '{v}'?"),
                    None => "unknown MTL statement".into(),
                }),
            },
        }
    }
    (blocks, warnings)
}

/// Read an OBJ text again: a warning with its line for each statement not used, and one
/// for smoothing groups in a file without normals (its faces are flat-shaded).
pub(crate) fn check_obj(text: &str) -> Vec<(usize, String)> {
    let mut warnings = Vec::new();
    let has_normals = text
        .lines()
        .any(|l| l.split_whitespace().next() == Some("vn"));
    let mut smoothing_warned = false;
    for (n, line, key, mut words) in statements(text) {
        let why = match key {
            "s" => {
                let on = !matches!(words.next(), None | Some("0" | "off"));
                if on && !has_normals && !smoothing_warned {
                    smoothing_warned = true;
                    "smoothing groups are not turned into normals; without vn the faces are flat-shaded".to_string()
                } else {
                    continue;
                }
            }
            k if OBJ_USED.contains(&k) => continue,
            k if OBJ_FREEFORM.contains(&k) => {
                "free-form curves and surfaces are not supported".into()
            }
            k if OBJ_OTHER.contains(&k) => "an OBJ statement tonemeter does not support".into(),
            k => match nearest_key(k, OBJ_USED) {
                Some(v) => format!("unknown OBJ statement; did you mean '{v}'?"),
                None => "unknown OBJ statement".into(),
            },
        };
        warnings.push((n, format!("'{}' ignored ({why})", quote(line))));
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mtl_blocks_and_lines() {
        let (blocks, w) = check_mtl(
            "# c\nKd 1 0 0\nnewmtl a\nKd 1 1 1\n\nnewmtl b\nKs 1 1 1\nKs 0 0 0\nkd 1 1 1\n",
        );
        assert_eq!(blocks.len(), 2);
        assert_eq!((blocks[0].line, blocks[0].line_of("Kd")), (3, 4));
        assert_eq!(blocks[1].line_of("Ks"), 8, "the last one, as tobj keeps");
        assert_eq!(blocks[1].line_of("Ke"), 6, "absent: the newmtl line");
        assert_eq!(w.len(), 2, "{w:?}");
        assert_eq!(w[0].0, 2);
        assert!(w[0].1.contains("before the first newmtl"), "{w:?}");
        assert_eq!(w[1].0, 9);
        assert!(w[1].1.contains("did you mean 'Kd'?"), "{w:?}");
    }

    #[test]
    fn quoting_shortens_long_statements() {
        assert_eq!(quote("  Ni    1.5 "), "Ni 1.5");
        let long = format!("map_Bump {}", "x".repeat(100));
        assert_eq!(quote(&long).chars().count(), 61);
    }
}
