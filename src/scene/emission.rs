//! Emission scale: one factor on every material's emission, for files whose emission is not
//! in cd/m². Blender's glTF exporter (Lighting Mode "Standard") converts a light's watts to
//! candela (× 683/4π) but writes Emission Strength as it is, a radiance in Blender's
//! W/(m²·sr); the named scale `blender` (683 lm/W) puts the emitters back in proportion.

use super::SceneDesc;

/// lm/W: the factor Blender's exporter applies to light power (`PBR_WATTS_TO_LUMENS`) and
/// not to Emission Strength.
pub const BLENDER: f32 = 683.0;

/// The start of the warning for a Blender export with unscaled emitters (so that a scale
/// given later answers it).
const BLENDER_WARNING: &str = "written by Blender's exporter with emissive materials and punctual lights, and no emission scale";

/// An emission scale as written in a sidecar or on the command line: a finite non-negative
/// number, or `blender`.
pub fn parse(s: &str) -> Result<f32, String> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("blender") {
        return Ok(BLENDER);
    }
    match t.parse::<f32>() {
        Ok(k) => check(k),
        Err(_) => Err(format!(
            "emission scale must be a non-negative number or 'blender', got '{s}'"
        )),
    }
}

/// A numeric emission scale must be finite and non-negative.
pub fn check(k: f32) -> Result<f32, String> {
    if k.is_finite() && k >= 0.0 {
        Ok(k)
    } else {
        Err(format!(
            "emission scale must be a finite non-negative number, got {k}"
        ))
    }
}

/// Multiply every material's emission by `k`; this answers the Blender warning.
pub(crate) fn apply(scene: &mut SceneDesc, k: f32) {
    for m in &mut scene.materials {
        for c in &mut m.emission_cd_m2 {
            *c *= k;
        }
    }
    scene.warnings.retain(|w| !w.contains(BLENDER_WARNING));
}

/// The warning for a glTF whose `asset.generator` names Blender, with punctual lights and an
/// emissive material in use: its emitters are likely 683× too dim against its lights.
pub(crate) fn blender_warning(generator: Option<&str>, scene: &SceneDesc) -> Option<String> {
    let blender = generator.is_some_and(|g| g.contains("Blender"));
    let emissive = scene
        .meshes
        .iter()
        .any(|m| scene.materials[m.material].is_emissive());
    (blender && emissive && !scene.lights.is_empty()).then(|| {
        format!(
            "asset.generator: {BLENDER_WARNING}: the exporter converts light watts to candela \
             (× 683/4π) but writes Emission Strength unconverted, so the emitters are likely \
             683× too dim against the lights; set emission_scale = \"blender\" in a sidecar \
             or pass --emission-scale blender (or 1 to keep the file's values)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_numbers_and_the_blender_name() {
        assert_eq!(parse("blender"), Ok(683.0));
        assert_eq!(parse(" Blender "), Ok(683.0));
        assert_eq!(parse("2.5"), Ok(2.5));
        assert_eq!(parse("0"), Ok(0.0));
        for bad in ["-1", "nan", "inf", "blend", ""] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
