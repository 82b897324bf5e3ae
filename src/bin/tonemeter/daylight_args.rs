//! `render --sky` and `--sun`: their compact `key=value` lists turned into the sidecar's
//! `[sky]` and `[sun]` tables (TOML text), which the scene loader reads as it reads a sidecar.

/// `MODEL[,key=value...]` → a `[sky]` table.
pub fn parse_sky(s: &str) -> Result<String, String> {
    let mut parts = s.split(',');
    let model = parts.next().unwrap_or("").trim();
    if model.is_empty() || model.contains('=') {
        return Err(format!(
            "expected MODEL[,key=value...] (e.g. cie-clear,horizontal_illuminance_lux=20000), \
             got '{s}'"
        ));
    }
    let mut out = format!("[sky]\nmodel = {}\n", toml_value(model));
    for p in parts {
        out.push_str(&pair(p, s)?);
    }
    Ok(out)
}

/// `key=value[,key=value...]` → a `[sun]` table.
pub fn parse_sun(s: &str) -> Result<String, String> {
    let mut out = "[sun]\n".to_string();
    for p in s.split(',') {
        out.push_str(&pair(p, s)?);
    }
    Ok(out)
}

fn pair(p: &str, whole: &str) -> Result<String, String> {
    let (k, v) = p
        .split_once('=')
        .ok_or_else(|| format!("expected key=value, got '{p}' in '{whole}'"))?;
    let k = k.trim();
    if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!("'{k}' is not a key, in '{whole}'"));
    }
    Ok(format!("{k} = {}\n", toml_value(v.trim())))
}

/// A number as it is, anything else as a TOML string.
fn toml_value(v: &str) -> String {
    if v.parse::<f64>().is_ok_and(f64::is_finite) {
        v.to_string()
    } else {
        format!("{v:?}")
    }
}
