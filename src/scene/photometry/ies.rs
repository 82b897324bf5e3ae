//! IES LM-63 photometric files (1986, 1991, 1995, 2002 and 2019), type C photometry.
//!
//! The header is read line by line (a version line, `[KEYWORD]` lines or free text, up to
//! the `TILT=` line); everything after it is one stream of numbers separated by white
//! space or commas, wrapped across lines however the writer liked. Candela values are
//! multiplied by the candela multiplier and the ballast factor (and, in LM-63-1995 files,
//! the ballast-lamp photometric factor); lumens per lamp −1 marks absolute photometry.
//! Tilt data (`TILT=INCLUDE` or a tilt file) is read past and ignored with a warning: the
//! luminaire is rendered as measured. Type A and B photometry are refused.

use super::MAX_ANGLES;
use super::{check_angles, check_candela, Distribution, Numbers, ParseError, Symmetry, Token};

/// Parse the text of an `.ies` file: the distribution and warnings.
pub(crate) fn parse(text: &str) -> Result<(Distribution, Vec<String>), ParseError> {
    let mut warnings = Vec::new();
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    let first = lines.first().map(|l| l.trim()).unwrap_or("");
    let upper = first.to_ascii_uppercase();
    let version = if upper.starts_with("IESNA:LM-63-1995") {
        "LM-63-1995"
    } else if upper.starts_with("IESNA:LM-63-2002") {
        "LM-63-2002"
    } else if upper.starts_with("IES:LM-63-2019") || upper.starts_with("IESNA:LM-63-2019") {
        "LM-63-2019"
    } else if upper.starts_with("IESNA91") {
        "LM-63-1991"
    } else if upper.starts_with("IESNA") {
        return Err((
            Some(1),
            format!("unknown LM-63 version line '{first}' (known: IESNA:LM-63-1995, IESNA:LM-63-2002, IES:LM-63-2019, IESNA91)"),
        ));
    } else {
        "LM-63-1986"
    };
    let Some(tilt_at) = lines
        .iter()
        .position(|l| l.trim_start().to_ascii_uppercase().starts_with("TILT"))
    else {
        return Err((
            None,
            "no TILT= line: not an IES LM-63 file, or its header is cut off".into(),
        ));
    };
    let tilt_line = lines[tilt_at].trim();
    let tilt = tilt_line
        .split_once('=')
        .map(|(_, v)| v.trim())
        .ok_or_else(|| {
            (
                Some(tilt_at + 1),
                format!("'{tilt_line}' is not TILT=NONE, TILT=INCLUDE or TILT=<file>"),
            )
        })?;
    let mut tokens = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(tilt_at + 1) {
        for t in l.split(|c: char| c.is_whitespace() || c == ',') {
            if !t.is_empty() {
                tokens.push(Token {
                    text: t,
                    line: i + 1,
                });
            }
        }
    }
    let mut n = Numbers::new(tokens, lines.len().max(1));
    match tilt.to_ascii_uppercase().as_str() {
        "NONE" => {}
        "INCLUDE" => {
            let _geometry = n.number("the tilt data's lamp-to-luminaire geometry")?;
            let pairs = n.count("the number of tilt angles", MAX_ANGLES)?;
            if 2 * pairs > n.remaining() {
                return Err((
                    Some(n.line()),
                    format!(
                        "{pairs} tilt angles declared but the file holds only {} values",
                        n.remaining()
                    ),
                ));
            }
            for _ in 0..2 * pairs {
                n.number("a tilt angle or factor")?;
            }
            warnings.push(format!(
                "line {}: TILT=INCLUDE: tilt factors ignored; the luminaire is rendered as measured (untilted)",
                tilt_at + 1
            ));
        }
        file => {
            let _ = file;
            warnings.push(format!(
                "line {}: tilt file '{tilt}' not read; the luminaire is rendered as measured (untilted)",
                tilt_at + 1
            ));
        }
    }
    let lamps = n.number("the number of lamps")?;
    let lumens_line = n.line();
    let lumens = n.number("the lumens per lamp")?;
    let mline = n.line();
    let multiplier = n.number("the candela multiplier")?;
    let nv = n.count("the number of vertical angles", MAX_ANGLES)?;
    let nh = n.count("the number of horizontal angles", MAX_ANGLES)?;
    let tline = n.line();
    let ptype = n.number("the photometric type")?;
    let _units = n.number("the units type")?;
    let _width = n.number("the luminous width")?;
    let _length = n.number("the luminous length")?;
    let _height = n.number("the luminous height")?;
    let bline = n.line();
    let ballast = n.number("the ballast factor")?;
    let fline = n.line();
    let future = n.number("the ballast-lamp photometric factor (future use)")?;
    let _watts = n.number("the input watts")?;
    if !(lamps > 0.0) {
        return Err((
            Some(lumens_line),
            format!("number of lamps must be positive, got {lamps}"),
        ));
    }
    if !(lumens == -1.0 || lumens > 0.0) {
        return Err((
            Some(lumens_line),
            format!(
                "lumens per lamp must be positive, or −1 for absolute photometry; got {lumens}"
            ),
        ));
    }
    if !(multiplier > 0.0) {
        return Err((
            Some(mline),
            format!("candela multiplier must be positive, got {multiplier}"),
        ));
    }
    match ptype {
        1.0 => {}
        2.0 | 3.0 => {
            return Err((
                Some(tline),
                format!(
                    "photometric type {} ({}) is not supported; only type C (1), the type of building luminaires",
                    ptype,
                    if ptype == 2.0 { "type B" } else { "type A" }
                ),
            ))
        }
        _ => {
            return Err((
                Some(tline),
                format!("photometric type must be 1 (C), 2 (B) or 3 (A), got {ptype}"),
            ))
        }
    }
    if !(ballast > 0.0) {
        return Err((
            Some(bline),
            format!("ballast factor must be positive, got {ballast}"),
        ));
    }
    let mut scale = multiplier * ballast;
    if version == "LM-63-1995" || version == "LM-63-1991" || version == "LM-63-1986" {
        if !(future > 0.0) {
            return Err((
                Some(fline),
                format!("ballast-lamp photometric factor must be positive, got {future}"),
            ));
        }
        scale *= future;
    } else if future != 1.0 {
        warnings.push(format!(
            "line {fline}: the 'future use' field is {future}, not 1; ignored ({version} does not define it)"
        ));
    }
    // Counts checked against what the file holds before anything is allocated.
    let want = nv.saturating_add(nh).saturating_add(nv.saturating_mul(nh));
    n.need(
        want,
        &format!("{nv} vertical × {nh} horizontal angles and their candela need"),
    )?;
    let vline = n.line();
    let gamma = n.list(nv, "a vertical angle")?;
    check_angles(&gamma, "vertical angles", 0.0, 180.0, vline)?;
    if nv < 2 {
        return Err((Some(vline), "at least 2 vertical angles are needed".into()));
    }
    let hline = n.line();
    let c = n.list(nh, "a horizontal angle")?;
    check_angles(&c, "horizontal angles", 0.0, 360.0, hline)?;
    let (c0, c1) = (c[0], c[nh - 1]);
    let symmetry = match (c0, c1) {
        (a, b) if a == 0.0 && b == 0.0 => Symmetry::Rotational,
        (a, b) if a == 0.0 && b == 90.0 => Symmetry::Quadrant,
        (a, b) if a == 0.0 && b == 180.0 => Symmetry::Bilateral0,
        (a, b) if a == 90.0 && b == 270.0 => Symmetry::Bilateral90,
        (a, b) if a == 0.0 && b == 360.0 => Symmetry::None,
        _ => {
            return Err((
                Some(hline),
                format!("horizontal angles run from {c0}° to {c1}°; LM-63 allows 0 (rotational symmetry), 0–90, 0–180, 90–270 or 0–360"),
            ))
        }
    };
    let mut values = Vec::with_capacity(nv * nh);
    let cline = n.line();
    for _ in 0..nv * nh {
        values.push(n.number("a candela value")? * scale);
    }
    check_candela(&values, cline)?;
    warnings.extend(n.leftover("candela table"));
    let rows: Vec<&[f64]> = values.chunks(nv).collect();
    let declared = (lumens > 0.0).then_some(lamps * lumens);
    Ok((
        Distribution::new(
            &gamma,
            &c,
            &rows,
            symmetry,
            format!("IES {version}"),
            declared,
        ),
        warnings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "IESNA:LM-63-2002\r\n[TEST] t\r\n[MANUFAC] m\r\nTILT=NONE\r\n1 1000 2.0 3 1 1 2 0 0 0\r\n1.0 1.0 10\r\n0 45\r\n 90\r\n0\r\n100 50,\r\n0\r\n";

    #[test]
    fn crlf_wrapped_values_and_multiplier() {
        let (d, w) = parse(FILE).unwrap();
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(d.format, "IES LM-63-2002");
        assert_eq!(d.declared_lamp_lm, Some(1000.0));
        assert_eq!(d.intensity_at_deg(0.0, 0.0), 200.0);
        assert_eq!(d.intensity_at_deg(77.0, 45.0), 100.0);
    }

    #[test]
    fn errors_name_the_line() {
        let bad = FILE.replace("100 50,", "100 x5,");
        let (line, msg) = parse(&bad).unwrap_err();
        assert_eq!(line, Some(10), "{msg}");
        assert!(msg.contains("'x5' is not a number"), "{msg}");
    }
}
