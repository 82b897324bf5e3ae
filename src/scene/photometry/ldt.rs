//! EULUMDAT (`.ldt`) photometric files.
//!
//! The header is one field per line (26 lines plus 6 per lamp set, then 10 direct ratios);
//! the C angles, γ angles and intensities after it are read as one stream of numbers, one
//! per line in the standard but tolerated wrapped. Intensities are in cd per 1000 lm of
//! lamp flux: candela = value × the conversion factor × the first lamp set's flux / 1000
//! (a negative number of lamps marks absolute photometry, where that flux is the
//! luminaire's). A decimal comma (`0,5`) is read as a point. The stored C planes follow
//! the symmetry indicator Isym 0–4.

use super::MAX_ANGLES;
use super::{check_angles, check_candela, Distribution, Numbers, ParseError, Symmetry, Token};

/// Largest number of lamp sets accepted.
const MAX_LAMP_SETS: usize = 50;

/// Parse the text of an `.ldt` file: the distribution and warnings.
pub(crate) fn parse(text: &str) -> Result<(Distribution, Vec<String>), ParseError> {
    let mut warnings = Vec::new();
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    let field = |i: usize, what: &str| -> Result<&str, ParseError> {
        lines.get(i - 1).map(|l| l.trim()).ok_or_else(|| {
            (
                Some(lines.len().max(1)),
                format!("the file ends before line {i} ({what})"),
            )
        })
    };
    let number = |i: usize, what: &str| -> Result<f64, ParseError> {
        let t = field(i, what)?;
        match t.replace(',', ".").parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err((Some(i), format!("{what}: '{t}' is not a finite number"))),
        }
    };
    let count = |i: usize, what: &str, max: usize| -> Result<usize, ParseError> {
        let v = number(i, what)?;
        if v.fract() != 0.0 || v < 0.0 || v > max as f64 {
            return Err((
                Some(i),
                format!("{what} must be a whole number in 0..={max}, got {v}"),
            ));
        }
        Ok(v as usize)
    };
    let _ityp = number(2, "the type indicator Ityp")?;
    let isym = count(3, "the symmetry indicator Isym", 4)?;
    let mc = count(4, "the number of C planes Mc", MAX_ANGLES)?;
    let ng = count(6, "the number of intensities per C plane Ng", MAX_ANGLES)?;
    if mc == 0 {
        return Err((Some(4), "the number of C planes Mc must be positive".into()));
    }
    if ng < 2 {
        return Err((
            Some(6),
            format!("at least 2 intensities per C plane are needed, got {ng}"),
        ));
    }
    let conversion = number(24, "the conversion factor for luminous intensities")?;
    if !(conversion > 0.0) {
        return Err((
            Some(24),
            format!("the conversion factor must be positive, got {conversion}"),
        ));
    }
    let sets = count(26, "the number of lamp sets", MAX_LAMP_SETS)?;
    if sets == 0 {
        return Err((
            Some(26),
            "at least one lamp set is needed (its flux scales the intensities)".into(),
        ));
    }
    let lamps = number(27, "the number of lamps of set 1")?;
    let flux_line = 27 + 2 * sets;
    let flux = number(flux_line, "the total luminous flux of lamp set 1")?;
    if !(flux > 0.0) {
        return Err((
            Some(flux_line),
            format!("the lamp flux must be positive, got {flux} lm"),
        ));
    }
    // Stored planes: (first index, count) into the Mc angles, per Isym.
    let need = |k: usize| -> Result<(), ParseError> {
        if mc % k != 0 {
            return Err((
                Some(4),
                format!("Isym {isym} needs Mc divisible by {k}, got {mc}"),
            ));
        }
        Ok(())
    };
    let (first, stored, symmetry) = match isym {
        0 => (0, mc, Symmetry::None),
        1 => (0, 1, Symmetry::Rotational),
        2 => {
            need(2)?;
            (0, mc / 2 + 1, Symmetry::Bilateral0)
        }
        3 => {
            need(4)?;
            (3 * mc / 4, mc / 2 + 1, Symmetry::Bilateral90)
        }
        _ => {
            need(4)?;
            (0, mc / 4 + 1, Symmetry::Quadrant)
        }
    };
    let data_start = 26 + 6 * sets + 10 + 1;
    let mut tokens = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(data_start - 1) {
        for t in l.split_whitespace() {
            tokens.push(Token {
                text: t,
                line: i + 1,
            });
        }
    }
    let owned: Vec<String> = tokens.iter().map(|t| t.text.replace(',', ".")).collect();
    let tokens: Vec<Token> = tokens
        .iter()
        .zip(&owned)
        .map(|(t, s)| Token {
            text: s,
            line: t.line,
        })
        .collect();
    let mut n = Numbers::new(tokens, lines.len().max(1));
    let want = mc
        .saturating_add(ng)
        .saturating_add(stored.saturating_mul(ng));
    n.need(want, &format!("Mc = {mc}, Ng = {ng} and Isym {isym} need"))?;
    let cline = n.line();
    let c_all = n.list(mc, "a C angle")?;
    check_angles(&c_all, "C angles", 0.0, 360.0, cline)?;
    let gline = n.line();
    let gamma = n.list(ng, "a γ angle")?;
    check_angles(&gamma, "γ angles", 0.0, 180.0, gline)?;
    let c: Vec<f64> = (0..stored).map(|k| c_all[(first + k) % mc]).collect();
    let expect = |at: usize, deg: f64| -> Result<(), ParseError> {
        if (c[at] - deg).abs() > 1e-6 {
            return Err((
                Some(cline),
                format!(
                    "Isym {isym}: the stored C planes must run {}, but plane {} is at {}°",
                    match isym {
                        2 => "0–180°",
                        3 => "270–90° (through 0°)",
                        _ => "0–90°",
                    },
                    at + 1,
                    c[at]
                ),
            ));
        }
        Ok(())
    };
    match isym {
        2 => {
            expect(0, 0.0)?;
            expect(stored - 1, 180.0)?;
        }
        3 => {
            expect(0, 270.0)?;
            expect(stored - 1, 90.0)?;
        }
        4 => {
            expect(0, 0.0)?;
            expect(stored - 1, 90.0)?;
        }
        _ => {}
    }
    let scale = conversion * flux / 1000.0;
    let vline = n.line();
    let mut values = Vec::with_capacity(stored * ng);
    for _ in 0..stored * ng {
        values.push(n.number("a luminous intensity")? * scale);
    }
    check_candela(&values, vline)?;
    warnings.extend(n.leftover("intensity table"));
    let rows: Vec<&[f64]> = values.chunks(ng).collect();
    let declared = (lamps >= 0.0).then_some(flux);
    Ok((
        Distribution::new(&gamma, &c, &rows, symmetry, "EULUMDAT".into(), declared),
        warnings,
    ))
}
