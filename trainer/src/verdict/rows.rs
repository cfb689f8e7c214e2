//! Whether two views line up row by row, as the views of a rectified pair do. A parallel rig
//! moves everything along the rows, so an edge running across the view — the foot of a wall,
//! a table top, a shelf, the horizon — lies in the same rows of both views. Two views taken
//! from unrelated places (two scenes, or one room from two viewpoints) have their edges in
//! other rows, even where their textures match here and there by chance.
//!
//! The measure: for each row, how much it differs from the next one down (the mean absolute
//! difference over the columns both views see), as a profile from top to bottom; the
//! normalised correlation of the two views' profiles, the best of shifting one by a row up,
//! none or a row down (a pair rectified to within a row at the network's width still counts).

use super::matching::Plane;

/// The fewest rows a view needs for its profile to say anything.
const MIN_ROWS: usize = 8;

/// The row alignment of two views of equal size: the correlation, in `[-1, 1]`, of their
/// profiles of edges across the view, over the columns both see when view 2 shows view 1
/// moved left by `disparity_px` (clamped to half the width; negative counts as none).
/// `None` when the views differ in size, are too small, or either profile is flat (no edge
/// anywhere), so there is nothing to compare.
pub fn row_alignment(first: &Plane, second: &Plane, disparity_px: f64) -> Option<f64> {
    let (w, h) = (first.width, first.height);
    if second.width != w || second.height != h || h < MIN_ROWS || w < 2 {
        return None;
    }
    let shift = if disparity_px.is_finite() {
        (disparity_px.round().max(0.0) as usize).min(w / 2)
    } else {
        0
    };
    // View 1's columns `shift..w` show what view 2's columns `0..w - shift` show.
    let first = edge_profile(first, shift, w - shift);
    let second = edge_profile(second, 0, w - shift);
    [-1, 0, 1]
        .into_iter()
        .filter_map(|rows| correlation(&first, &second, rows))
        .reduce(f64::max)
}

/// For each row but the last, the mean absolute difference to the next row down over
/// `count` columns from `from`.
fn edge_profile(plane: &Plane, from: usize, count: usize) -> Vec<f64> {
    let w = plane.width;
    (0..plane.height - 1)
        .map(|y| {
            let row = &plane.data[y * w + from..][..count];
            let below = &plane.data[(y + 1) * w + from..][..count];
            row.iter()
                .zip(below)
                .map(|(a, b)| f64::from((a - b).abs()))
                .sum::<f64>()
                / count.max(1) as f64
        })
        .collect()
}

/// The normalised correlation of `a` with `b` moved down by `rows`, over the rows both have;
/// `None` when either is flat there.
fn correlation(a: &[f64], b: &[f64], rows: isize) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = (0..a.len())
        .filter_map(|y| {
            let yb = y.checked_add_signed(rows)?;
            b.get(yb).map(|&vb| (a[y], vb))
        })
        .collect();
    let n = pairs.len() as f64;
    let mean_a = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_b = pairs.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (va, vb) in &pairs {
        ab += (va - mean_a) * (vb - mean_b);
        aa += (va - mean_a) * (va - mean_a);
        bb += (vb - mean_b) * (vb - mean_b);
    }
    // Flat profiles (or none at all) carry no rows to line up; a tiny variance is rounding.
    (aa > 1e-12 && bb > 1e-12).then(|| ab / (aa * bb).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Value noise with horizontal bands (edges across the view), shifted left by `dx` and
    /// up by `dy` pixels.
    fn banded(width: usize, height: usize, dx: f32, dy: f32) -> Plane {
        Plane::from_fn(width, height, |x, y| {
            let (xs, ys) = (x as f32 + dx, y as f32 + dy);
            let band = if (ys / 9.0).floor() as i32 % 2 == 0 {
                0.3
            } else {
                0.0
            };
            band + 0.5 * crate::test_support::value_noise(11, xs, ys)
        })
    }

    #[test]
    fn a_rectified_pair_lines_up_and_a_vertical_move_does_not() {
        let first = banded(96, 72, 0.0, 0.0);
        // Moved along the rows by the disparity: the same edges in the same rows.
        let along = row_alignment(&first, &banded(96, 72, 10.0, 0.0), 10.0);
        assert!(along.is_some_and(|c| c > 0.95), "{along:?}");
        // A row of misalignment is still a rectified pair at this width.
        let one_row = row_alignment(&first, &banded(96, 72, 10.0, 1.0), 10.0);
        assert!(one_row.is_some_and(|c| c > 0.95), "{one_row:?}");
        // Moved four rows as well (another viewpoint): the bands no longer line up.
        let across = row_alignment(&first, &banded(96, 72, 10.0, 4.0), 10.0);
        assert!(across.is_some_and(|c| c < 0.4), "{across:?}");
    }

    #[test]
    fn flat_small_and_mismatched_views_have_no_alignment() {
        let flat = Plane {
            width: 64,
            height: 48,
            data: vec![0.5; 64 * 48],
        };
        assert_eq!(row_alignment(&flat, &flat, 0.0), None);
        let textured = banded(64, 48, 0.0, 0.0);
        assert_eq!(row_alignment(&textured, &flat, 0.0), None);
        assert_eq!(
            row_alignment(&textured, &banded(60, 48, 0.0, 0.0), 0.0),
            None
        );
        assert_eq!(
            row_alignment(&banded(64, 4, 0.0, 0.0), &banded(64, 4, 0.0, 0.0), 0.0),
            None
        );
        // A nonsensical disparity is taken as none, a huge one as half the width: no panic.
        assert!(row_alignment(&textured, &textured, f64::NAN).is_some_and(|c| c > 0.99));
        assert!(row_alignment(&textured, &textured, 1e9).is_some_and(|c| c.abs() <= 1.0));
    }
}
