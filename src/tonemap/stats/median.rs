//! The median of the diffusor readings and its first-order standard error.

/// Median of a list (numpy convention: mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Standard error of [`median`] given each value's standard error (first order: the
/// median moves with the middle reading; for an even count, the mean of the two middle
/// readings, SE `sqrt(se1² + se2²)/2`). `None` without errors or values.
pub fn median_std_error(values: &[f64], std_errors: Option<&[f64]>) -> Option<f64> {
    let se = std_errors?;
    if values.is_empty() || se.len() != values.len() || se.iter().any(|s| !(*s >= 0.0)) {
        return None;
    }
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = idx.len();
    Some(if n % 2 == 1 {
        se[idx[n / 2]]
    } else {
        let (a, b) = (se[idx[n / 2 - 1]], se[idx[n / 2]]);
        (a * a + b * b).sqrt() / 2.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_standard_error() {
        assert_eq!(
            median_std_error(&[3.0, 1.0, 2.0], Some(&[0.3, 0.1, 0.2])),
            Some(0.2)
        );
        let se = median_std_error(&[4.0, 1.0, 3.0, 2.0], Some(&[0.4, 0.1, 0.3, 0.2])).unwrap();
        assert!((se - (0.2f64.powi(2) + 0.3f64.powi(2)).sqrt() / 2.0).abs() < 1e-15);
        assert_eq!(median_std_error(&[1.0], None), None);
    }
}
