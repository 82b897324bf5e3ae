//! Reading the glTF's raw JSON where the gltf crate's document does not reach (the guards
//! before it validates, the checker's warnings, tonemeter's own `extras`): arrays by key,
//! 3-vectors, and the warnings for keys not in a list.
use crate::scene::names::hint;
use serde_json::{Map, Value};

/// `v[key]` as a slice; empty where the key is missing or not an array.
pub(super) fn array<'v>(v: &'v Value, key: &str) -> &'v [Value] {
    v.get(key)
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[])
}

/// An array of exactly three numbers, as `f32`.
pub(super) fn vec3(v: &Value) -> Option<[f32; 3]> {
    let [x, y, z] = v.as_array()?.as_slice() else {
        return None;
    };
    let number = |c: &Value| c.as_f64().map(|f| f as f32);
    Some([number(x)?, number(y)?, number(z)?])
}

/// `loc.key: unknown key ignored (did you mean ...?)` for each key of `obj` not in `valid`
/// (just `key: ...` at the document's root, where `loc` is empty).
pub(super) fn unknown_keys<'o>(
    obj: &'o Map<String, Value>,
    loc: &'o str,
    valid: &'o [&str],
) -> impl Iterator<Item = String> + 'o {
    obj.keys()
        .filter(|k| !valid.contains(&k.as_str()))
        .map(move |k| {
            let at = if loc.is_empty() {
                k.to_string()
            } else {
                format!("{loc}.{k}")
            };
            format!("{at}: unknown key ignored{}", hint(k, valid))
        })
}
