//! The triangle filter every loader applies: triangles with a repeated index or zero area
//! are dropped, and counted into one warning per file.
use glam::Vec3;

/// Whether triangle `t` (indices already checked `< p.len()`) is kept: a repeated index
/// counts in `dropped.0`, an exactly zero area in `dropped.1`.
pub(crate) fn keep_triangle(p: &[Vec3], t: [u32; 3], dropped: &mut (usize, usize)) -> bool {
    let [a, b, c] = t;
    if a == b || b == c || a == c {
        dropped.0 += 1;
        return false;
    }
    let get = |i: u32| p.get(i as usize).copied().unwrap_or(Vec3::ZERO);
    let (pa, pb, pc) = (get(a), get(b), get(c));
    if (pb - pa).cross(pc - pa).length_squared() == 0.0 {
        dropped.1 += 1;
        return false;
    }
    true
}

/// The one warning for the triangles [`keep_triangle`] dropped, if any.
pub(crate) fn degenerate_warning((rep, zero): (usize, usize)) -> Option<String> {
    (rep + zero > 0).then(|| {
        format!(
            "dropped {} degenerate triangle(s): {rep} with a repeated index, {zero} with zero area",
            rep + zero
        )
    })
}
