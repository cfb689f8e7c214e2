//! Classical block matching between the two views the network sees: for blocks on a grid of
//! view 1, the horizontal shift to view 2 that correlates best (normalised cross-correlation,
//! a row above or below allowed), kept only when the best match is clear of every other shift
//! and matching back from view 2 lands where it started; and of those, the *coherent* ones —
//! a neighbouring block on the grid matched with nearly the same shift. A chance match between
//! unrelated textures is rarely coherent; a surface seen by both cameras is.
//!
//! The disparity of a block is `x₁ − x₂` in input pixels: positive for anything in front of a
//! parallel rig whose camera 2 stands to the right of camera 1, as parallax's rigs do.

/// One grey view, row-major, values in `[0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width · height` values.
    pub data: Vec<f32>,
}

impl Plane {
    /// A plane of `width × height` values `value(x, y)`, row by row.
    pub fn from_fn(width: usize, height: usize, value: impl Fn(usize, usize) -> f32) -> Plane {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| value(x, y))
            .collect();
        Plane {
            width,
            height,
            data,
        }
    }
}

/// Half the side of a matched block: 7 × 7 pixels, enough texture to match at the 64–128 px
/// widths the networks take, small enough to sit on one object.
const HALF: usize = 3;
/// Grid step between block centres, pixels.
const STEP: usize = 4;
/// A block is textured when its standard deviation is at least this (about 5 grey levels):
/// below it, flat walls, black, white and saturated regions match anything.
pub const MIN_BLOCK_STD: f32 = 0.02;
/// A block whose pixels are this close to 0 or 1 is clipped.
const CLIPPED: f32 = 1.0 / 255.0;
/// A match needs at least this correlation.
const MIN_CORRELATION: f32 = 0.8;
/// ... and must beat every shift more than [`PEAK_WIDTH`] pixels away by this much, or the
/// texture repeats (stripes) and the match is a guess.
const MIN_MARGIN: f32 = 0.1;
/// Shifts within this many pixels of the best belong to its peak.
const PEAK_WIDTH: isize = 2;
/// Matching back from view 2 must land within this many pixels of the start.
const BACK_TOLERANCE: f32 = 1.0;
/// Neighbouring matches are coherent when their disparities differ by at most this many
/// pixels, or [`COHERENT_FRACTION`] of the disparity when that is more.
const COHERENT_PX: f32 = 1.5;
/// See [`COHERENT_PX`].
const COHERENT_FRACTION: f32 = 0.1;

/// Sums over blocks in O(1): an integral image of the values and of their squares.
struct Integral {
    width: usize,
    sum: Vec<f64>,
    squares: Vec<f64>,
}

impl Integral {
    fn new(plane: &Plane) -> Integral {
        let (w, h) = (plane.width, plane.height);
        let mut sum = vec![0.0; (w + 1) * (h + 1)];
        let mut squares = vec![0.0; (w + 1) * (h + 1)];
        for y in 0..h {
            let (mut row, mut row_sq) = (0.0, 0.0);
            for x in 0..w {
                let v = f64::from(plane.data[y * w + x]);
                row += v;
                row_sq += v * v;
                let at = (y + 1) * (w + 1) + x + 1;
                sum[at] = sum[at - (w + 1)] + row;
                squares[at] = squares[at - (w + 1)] + row_sq;
            }
        }
        Integral {
            width: w,
            sum,
            squares,
        }
    }

    /// Mean and standard deviation of the block centred on `(x, y)`.
    fn stats(&self, x: usize, y: usize) -> (f32, f32) {
        let stride = self.width + 1;
        let (x0, y0, x1, y1) = (x - HALF, y - HALF, x + HALF + 1, y + HALF + 1);
        let take = |t: &[f64]| {
            t[y1 * stride + x1] - t[y0 * stride + x1] - t[y1 * stride + x0] + t[y0 * stride + x0]
        };
        let n = ((2 * HALF + 1) * (2 * HALF + 1)) as f64;
        let mean = take(&self.sum) / n;
        let var = (take(&self.squares) / n - mean * mean).max(0.0);
        (mean as f32, var.sqrt() as f32)
    }
}

/// One view prepared for matching.
struct Indexed<'a> {
    plane: &'a Plane,
    integral: Integral,
}

impl Indexed<'_> {
    /// Whether the block at `(x, y)` has texture and is not mostly clipped.
    fn textured(&self, x: usize, y: usize) -> bool {
        let (_, std) = self.integral.stats(x, y);
        if std < MIN_BLOCK_STD {
            return false;
        }
        let w = self.plane.width;
        let mut clipped = 0;
        for yy in y - HALF..=y + HALF {
            for &v in &self.plane.data[yy * w + x - HALF..=yy * w + x + HALF] {
                clipped += usize::from(!(CLIPPED..=1.0 - CLIPPED).contains(&v));
            }
        }
        2 * clipped < (2 * HALF + 1) * (2 * HALF + 1)
    }
}

/// Normalised cross-correlation of the block at `a` in `from` with the block at `b` in `to`;
/// −1 when either block is flat.
fn correlation(from: &Indexed, a: (usize, usize), to: &Indexed, b: (usize, usize)) -> f32 {
    let (ma, sa) = from.integral.stats(a.0, a.1);
    let (mb, sb) = to.integral.stats(b.0, b.1);
    if sa < MIN_BLOCK_STD / 2.0 || sb < MIN_BLOCK_STD / 2.0 {
        return -1.0;
    }
    let (wa, wb) = (from.plane.width, to.plane.width);
    let mut acc = 0.0f32;
    for dy in 0..=2 * HALF {
        let ra = &from.plane.data[(a.1 + dy - HALF) * wa + a.0 - HALF..][..2 * HALF + 1];
        let rb = &to.plane.data[(b.1 + dy - HALF) * wb + b.0 - HALF..][..2 * HALF + 1];
        for (p, q) in ra.iter().zip(rb) {
            acc += (p - ma) * (q - mb);
        }
    }
    acc / (((2 * HALF + 1) * (2 * HALF + 1)) as f32 * sa * sb)
}

/// The best match of the block at `(x, y)` of `from` along rows `y − 1 … y + 1` of `to`, as
/// `(x_from − x_to, row of the match)` with a sub-pixel shift, or `None` when it is not clear.
fn best_match(from: &Indexed, x: usize, y: usize, to: &Indexed) -> Option<(f32, usize)> {
    let w = to.plane.width;
    let rows = y.saturating_sub(1).max(HALF)..=(y + 1).min(to.plane.height - 1 - HALF);
    let mut best = (f32::NEG_INFINITY, 0usize, 0usize);
    let mut scores: Vec<(usize, usize, f32)> = Vec::new();
    for row in rows {
        for xt in HALF..w - HALF {
            let c = correlation(from, (x, y), to, (xt, row));
            scores.push((xt, row, c));
            if c > best.0 {
                best = (c, xt, row);
            }
        }
    }
    let (c, xt, row) = best;
    if c < MIN_CORRELATION {
        return None;
    }
    let rival = scores
        .iter()
        .filter(|(xs, _, _)| (*xs as isize - xt as isize).abs() > PEAK_WIDTH)
        .map(|s| s.2)
        .fold(f32::NEG_INFINITY, f32::max);
    if c - rival < MIN_MARGIN {
        return None;
    }
    // Sub-pixel: the vertex of the parabola through the best shift and its neighbours.
    let at = |xs: usize| scores.iter().find(|s| s.0 == xs && s.1 == row).map(|s| s.2);
    let mut offset = 0.0;
    if let (Some(l), Some(r)) = (at(xt.wrapping_sub(1)), at(xt + 1)) {
        let curve = l - 2.0 * c + r;
        if curve < 0.0 {
            offset = (0.5 * (l - r) / curve).clamp(-0.5, 0.5);
        }
    }
    Some((x as f32 - (xt as f32 + offset), row))
}

/// What block matching found between two views.
#[derive(Debug, Clone, PartialEq)]
pub struct Matches {
    /// Blocks on the grid.
    pub blocks: usize,
    /// Textured blocks of view 1 and of view 2 (at the same grid points).
    pub textured: [usize; 2],
    /// Blocks of view 1 with a clear two-way match.
    pub matched: usize,
    /// The disparities (`x₁ − x₂`, input pixels) of the coherent matches, ascending.
    pub disparities_px: Vec<f32>,
    /// Those of them whose block of view 1 lies in the middle third of the view (both ways),
    /// ascending: where a rig aimed at its target sees it.
    pub central_px: Vec<f32>,
}

/// The matches (grid column, grid row, disparity) that have a coherent neighbour among the
/// eight around them.
fn coherent(grid: &[(usize, usize, f32)]) -> Vec<(usize, usize, f32)> {
    grid.iter()
        .filter(|&&(x, y, d)| {
            grid.iter().any(|&(x2, y2, d2)| {
                (x2, y2) != (x, y)
                    && x2.abs_diff(x) <= 1
                    && y2.abs_diff(y) <= 1
                    && (d - d2).abs() <= COHERENT_PX.max(COHERENT_FRACTION * d.abs())
            })
        })
        .copied()
        .collect()
}

/// Match the blocks of `first` in `second` (views of equal size; smaller than a block gives
/// no blocks).
pub fn match_views(first: &Plane, second: &Plane) -> Matches {
    let mut m = Matches {
        blocks: 0,
        textured: [0, 0],
        matched: 0,
        disparities_px: Vec::new(),
        central_px: Vec::new(),
    };
    if first.width != second.width
        || first.height != second.height
        || first.width < 2 * HALF + 3
        || first.height < 2 * HALF + 3
    {
        return m;
    }
    let a = Indexed {
        plane: first,
        integral: Integral::new(first),
    };
    let b = Indexed {
        plane: second,
        integral: Integral::new(second),
    };
    let (w, h) = (first.width, first.height);
    let mut grid = Vec::new();
    for y in (HALF + 1..h - HALF - 1).step_by(STEP) {
        for x in (HALF..w - HALF).step_by(STEP) {
            m.blocks += 1;
            m.textured[1] += usize::from(b.textured(x, y));
            if !a.textured(x, y) {
                continue;
            }
            m.textured[0] += 1;
            let Some((d, row)) = best_match(&a, x, y, &b) else {
                continue;
            };
            let xt = (x as f32 - d)
                .round()
                .clamp(HALF as f32, (w - HALF - 1) as f32) as usize;
            let back = best_match(&b, xt, row, &a);
            if let Some((d_back, _)) = back
                && (d + d_back).abs() <= BACK_TOLERANCE + (d - d.round()).abs()
            {
                grid.push((x / STEP, y / STEP, d));
            }
        }
    }
    m.matched = grid.len();
    let coherent = coherent(&grid);
    // The middle third of the view; a grid cell g holds the block centred within STEP pixels
    // of g·STEP.
    let central = |g: usize, size: usize| {
        let at = g * STEP;
        3 * at >= size && 3 * at < 2 * size
    };
    m.central_px = coherent
        .iter()
        .filter(|&&(x, y, _)| central(x, w) && central(y, h))
        .map(|g| g.2)
        .collect();
    m.central_px.sort_by(f32::total_cmp);
    m.disparities_px = coherent.into_iter().map(|g| g.2).collect();
    m.disparities_px.sort_by(f32::total_cmp);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured plane (value noise) shifted left by `shift` pixels.
    fn pattern(width: usize, height: usize, shift: f32) -> Plane {
        Plane::from_fn(width, height, |x, y| {
            crate::test_support::value_noise(5, x as f32 + shift, y as f32)
        })
    }

    #[test]
    fn a_shifted_pattern_matches_at_its_shift() {
        let first = pattern(96, 48, 0.0);
        let second = pattern(96, 48, 9.0);
        let m = match_views(&first, &second);
        assert!(m.textured[0] > m.blocks / 2, "{m:?}");
        // Of 24 block columns the 3 within 12 px of the left edge have no counterpart.
        let n = m.disparities_px.len();
        assert!(n >= m.textured[0] * 2 / 3, "{n} of {m:?}");
        let median = m.disparities_px[n / 2];
        assert!((median - 9.0).abs() < 0.2, "median {median}");
        let off = m
            .disparities_px
            .iter()
            .filter(|d| (*d - 9.0).abs() > 0.5)
            .count();
        assert!(off * 20 <= n, "{off} of {n} matches off by more than ½ px");
        assert!(m.disparities_px.iter().all(|d| (d - 9.0).abs() < 2.0));
    }

    #[test]
    fn a_sub_pixel_shift_is_measured_to_a_fraction_of_a_pixel() {
        let m = match_views(&pattern(96, 48, 0.0), &pattern(96, 48, 4.4));
        let median = m.disparities_px[m.disparities_px.len() / 2];
        assert!((median - 4.4).abs() < 0.15, "median {median}");
    }

    #[test]
    fn flat_and_mismatched_views_give_no_matches() {
        let flat = Plane {
            width: 64,
            height: 48,
            data: vec![0.5; 64 * 48],
        };
        let m = match_views(&flat, &flat);
        assert_eq!((m.textured, m.disparities_px.len()), ([0, 0], 0));
        // Differently sized views are not matched at all.
        let m = match_views(&pattern(64, 48, 0.0), &pattern(60, 48, 0.0));
        assert_eq!(m.blocks, 0);
    }
}
