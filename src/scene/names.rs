//! The nearest valid name to a misspelt one, for the loaders' "did you mean ...?" hints.
//!
//! Distance is the optimal-string-alignment form of Damerau–Levenshtein (insertions,
//! deletions, substitutions and swaps of two neighbours each cost 1), compared without
//! regard to ASCII case, so `Diffusor` is at distance 0 from `diffusor` and
//! `strenght` at distance 1 from `strength`.

/// Edit distance between `a` and `b` ignoring ASCII case: optimal string alignment
/// (Damerau–Levenshtein without editing a substring twice).
pub fn distance(a: &str, b: &str) -> usize {
    osa_rows(a, b).1
}

/// The smallest distance from `name` to a prefix of `full` (`thickness` is 0 from
/// `thicknessFactor`).
fn prefix_distance(name: &str, full: &str) -> usize {
    osa_rows(full, name).0
}

/// Optimal string alignment of `a` against `b`, case-insensitively: (the smallest
/// distance of `b` to any prefix of `a`, the distance of `b` to all of `a`).
fn osa_rows(a: &str, b: &str) -> (usize, usize) {
    let a: Vec<char> = a.chars().map(|c| c.to_ascii_lowercase()).collect();
    let b: Vec<char> = b.chars().map(|c| c.to_ascii_lowercase()).collect();
    let w = b.len() + 1;
    // Three rows of the (a.len()+1) × (b.len()+1) table: two back for the swap.
    let mut rows = vec![vec![0usize; w]; 3];
    for (j, slot) in rows[0].iter_mut().enumerate() {
        *slot = j;
    }
    let mut best_prefix = b.len();
    for i in 1..=a.len() {
        let (cur, prev, prev2) = (i % 3, (i + 2) % 3, (i + 1) % 3);
        rows[cur][0] = i;
        for j in 1..w {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (rows[prev][j] + 1)
                .min(rows[cur][j - 1] + 1)
                .min(rows[prev][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(rows[prev2][j - 2] + 1);
            }
            rows[cur][j] = d;
        }
        best_prefix = best_prefix.min(rows[cur][b.len()]);
    }
    (best_prefix, rows[a.len() % 3][b.len()])
}

/// The valid name one edit (or a difference of case) away from `name`, if there is one:
/// strict, for free-form places (node extras), where a suggestion is a warning about a key
/// that may well be the user's own (`diffusion` is not taken for `diffusor`).
pub fn nearest<'a>(name: &str, valid: &[&'a str]) -> Option<&'a str> {
    best(name, valid, false)
}

/// The valid name closest to `name`, if it is close enough to be a likely misspelling:
/// within max(2, ⌊len/3⌋) edits (len = the longer of the two) and fewer edits than the
/// shorter one has characters (so that `xy` does not suggest `v`), or within max(2,
/// ⌊len/3⌋) of the start or the end of a valid name at one edit more (`thickness` →
/// `thicknessFactor`, `strength` → `emissiveStrength`; names of 4 characters or more). An
/// exact match is not a suggestion; a match differing only in case is. Ties go to the first
/// in `valid`. For places where any unknown name is warned about anyway.
pub fn nearest_key<'a>(name: &str, valid: &[&'a str]) -> Option<&'a str> {
    best(name, valid, true)
}

fn best<'a>(name: &str, valid: &[&'a str], affixes: bool) -> Option<&'a str> {
    let n = name.chars().count();
    let reversed: String = name.chars().rev().collect();
    let mut best: Option<(usize, &'a str)> = None;
    for &v in valid {
        if v == name {
            return None;
        }
        let m = v.chars().count();
        let full = distance(name, v);
        let limit = if affixes { (n.max(m) / 3).max(2) } else { 1 };
        let mut score = (full <= limit && full < n.min(m)).then_some(full);
        if affixes && n >= 4 {
            let rv: String = v.chars().rev().collect();
            let affix = prefix_distance(name, v).min(prefix_distance(&reversed, &rv)) + 1;
            if affix <= (n / 3).max(2) {
                score = Some(score.map_or(affix, |s| s.min(affix)));
            }
        }
        if let Some(d) = score.filter(|&d| best.is_none_or(|(bd, _)| d < bd)) {
            best = Some((d, v));
        }
    }
    best.map(|(_, v)| v)
}

/// ` (did you mean 'X'?)` for the nearest valid name, or an empty string.
pub fn did_you_mean(name: &str, valid: &[&str]) -> String {
    nearest_key(name, valid)
        .map(|v| format!(" (did you mean '{v}'?)"))
        .unwrap_or_default()
}

/// ` (did you mean 'X'?)` if a valid name is close, else ` (valid: a, b, c)`.
pub fn hint(name: &str, valid: &[&str]) -> String {
    match nearest_key(name, valid) {
        Some(v) => format!(" (did you mean '{v}'?)"),
        None => format!(" (valid: {})", valid.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance straight from its recursive definition (exponential; short words only).
    fn reference(a: &[u8], b: &[u8]) -> usize {
        let (i, j) = (a.len(), b.len());
        if i == 0 || j == 0 {
            return i + j;
        }
        let cost = usize::from(!a[i - 1].eq_ignore_ascii_case(&b[j - 1]));
        let mut d = (reference(&a[..i - 1], b) + 1)
            .min(reference(a, &b[..j - 1]) + 1)
            .min(reference(&a[..i - 1], &b[..j - 1]) + cost);
        if i > 1
            && j > 1
            && a[i - 1].eq_ignore_ascii_case(&b[j - 2])
            && a[i - 2].eq_ignore_ascii_case(&b[j - 1])
        {
            d = d.min(reference(&a[..i - 2], &b[..j - 2]) + 1);
        }
        d
    }

    #[test]
    fn distance_matches_the_recursive_definition() {
        let words = [
            "", "a", "ab", "ba", "abc", "acb", "ca", "abcd", "Kd", "kd", "Ks", "Ns", "Ni", "d",
            "Tr", "map_Kd", "map_kd", "normal", "normall", "nromal",
        ];
        for a in words {
            for b in words {
                assert_eq!(
                    distance(a, b),
                    reference(a.as_bytes(), b.as_bytes()),
                    "{a:?} {b:?}"
                );
            }
        }
        // Known values: a swap is one edit; "ca" → "abc" is 3 in this variant (OSA).
        assert_eq!(distance("strenght", "strength"), 1);
        assert_eq!(distance("ca", "abc"), 3);
        assert_eq!(distance("kitten", "sitting"), 3);
    }

    #[test]
    fn suggestions_only_when_close() {
        let keys = ["baseColorFactor", "baseColorTexture", "metallicFactor"];
        assert_eq!(
            nearest_key("baseColuorFacter", &keys),
            Some("baseColorFactor")
        );
        assert_eq!(nearest("baseColuorFacter", &keys), None, "3 edits");
        assert_eq!(nearest("diffusion", &["diffusor"]), None);
        assert_eq!(nearest("tonemetre", &["tonemeter"]), Some("tonemeter"));
        assert_eq!(nearest_key("idx", &["index"]), Some("index"));
        assert_eq!(nearest("baseColourFactor", &keys), Some("baseColorFactor"));
        assert_eq!(nearest("basecolorfactor", &keys), Some("baseColorFactor"));
        assert_eq!(nearest("baseColorFactor", &keys), None, "exact");
        assert_eq!(nearest("roughness", &keys), None);
        assert_eq!(nearest("Diffusor", &["diffusor"]), Some("diffusor"));
        assert_eq!(nearest("difusor", &["diffusor"]), Some("diffusor"));
        assert_eq!(nearest("other", &["diffusor"]), None);
        assert_eq!(nearest("xy", &["v", "f"]), None);
        assert_eq!(nearest("kd", &["Kd", "Ks"]), Some("Kd"));
        assert_eq!(
            did_you_mean(
                "KHR_materials_emissive_strenght",
                &["KHR_materials_ior", "KHR_materials_emissive_strength"]
            ),
            " (did you mean 'KHR_materials_emissive_strength'?)"
        );
        assert_eq!(hint("zzz", &["name", "normal"]), " (valid: name, normal)");
        // Beginnings and ends of valid keys, for closed key sets only.
        let volume = ["thicknessFactor", "attenuationDistance"];
        assert_eq!(nearest_key("thickness", &volume), Some("thicknessFactor"));
        assert_eq!(nearest("thickness", &volume), None);
        assert_eq!(
            nearest_key("strength", &["emissiveStrength"]),
            Some("emissiveStrength")
        );
        assert_eq!(
            nearest_key(
                "transmision",
                &["transmissionFactor", "transmissionTexture"]
            ),
            Some("transmissionFactor")
        );
        assert_eq!(nearest_key("name", &["normalTexture"]), None);
        assert_eq!(nearest_key("diff", &["diffusor"]), Some("diffusor"));
        assert_eq!(
            nearest("diff", &["diffusor"]),
            None,
            "free-form extras stay quiet"
        );
    }
}
