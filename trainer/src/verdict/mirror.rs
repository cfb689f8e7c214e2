//! Whether view 2 is view 1's mirror image (left and right exchanged), as a photo and its
//! flipped copy are: then both views come from one camera position and the input has no
//! distance, yet a mirror-symmetric target sits in the mirror where a second camera of a
//! parallel rig aimed at it would see it, so block matching and the network alone can be
//! fooled.
//!
//! The test compares view 2 with view 1 as given and mirrored, each at the horizontal shift
//! within [`MAX_SHIFT_PX`] that fits best (a mirror about the image's centre may land a pixel
//! off, by the rounding of the centre), over the columns both cover. Larger shifts are not
//! tried: they would leave a view's content outside the compared columns, and two featureless
//! strips always agree.

use super::Plane;

/// The largest shift tried, pixels.
const MAX_SHIFT_PX: isize = 2;

/// The mean absolute difference between view 2 and view 1 at the horizontal shift that fits
/// best, `[as given, mirrored]`, in `[0, 1]`; `None` when the views differ in size or are
/// too small to shift.
pub fn shifted_differences(first: &Plane, second: &Plane) -> Option<[f64; 2]> {
    if first.width != second.width || first.height != second.height || first.width < 4 {
        return None;
    }
    let w = first.width;
    let max_shift = MAX_SHIFT_PX;
    let at = |p: &Plane, x: usize, y: usize| p.data[y * w + x];
    let best = |mirrored: bool| {
        (-max_shift..=max_shift)
            .map(|shift| {
                let mut sum = 0.0f64;
                let mut n = 0usize;
                for y in 0..first.height {
                    for x in 0..w {
                        let source = x as isize + shift;
                        if !(0..w as isize).contains(&source) {
                            continue;
                        }
                        let source = source as usize;
                        let source = if mirrored { w - 1 - source } else { source };
                        sum += f64::from((at(second, x, y) - at(first, source, y)).abs());
                        n += 1;
                    }
                }
                sum / n.max(1) as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    Some([best(false), best(true)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured plane: a pattern without any mirror symmetry.
    fn texture(width: usize, height: usize) -> Plane {
        Plane::from_fn(width, height, |x, y| {
            let v = (x * 7 + y * 13 + x * x * 3 + (x * y) % 11) % 29;
            v as f32 / 29.0
        })
    }

    fn mirror(p: &Plane, shift: isize) -> Plane {
        Plane::from_fn(p.width, p.height, |x, y| {
            let source = (p.width as isize - 1 - x as isize + shift).clamp(0, p.width as isize - 1);
            p.data[y * p.width + source as usize]
        })
    }

    #[test]
    fn a_mirrored_copy_is_found_a_pixel_or_two_off_and_a_shifted_view_is_not_a_mirror() {
        let view = texture(128, 96);
        for shift in [0, 1, -2] {
            let [direct, mirrored] = shifted_differences(&view, &mirror(&view, shift)).unwrap();
            assert!(mirrored < 1e-6, "shift {shift}: {mirrored}");
            assert!(direct > 0.1, "shift {shift}: {direct}");
        }
        // Farther off, it is no copy.
        let [_, mirrored] = shifted_differences(&view, &mirror(&view, 8)).unwrap();
        assert!(mirrored > 0.1, "{mirrored}");
        // View 2 the same texture moved by 2 pixels (a true pair's parallax): not a mirror.
        let moved = Plane::from_fn(128, 96, |x, y| view.data[y * 128 + (x + 2).min(127)]);
        let [direct, mirrored] = shifted_differences(&view, &moved).unwrap();
        assert!(direct < 1e-6 && mirrored > 0.1, "{direct} {mirrored}");
        // A view whose content sits at one edge against a featureless wall, and its mirror:
        // found, though a large shift would push both contents out of the compared columns.
        let edge = Plane::from_fn(128, 96, |x, y| {
            if x >= 100 {
                view.data[y * 128 + x]
            } else {
                0.5
            }
        });
        let [direct, mirrored] = shifted_differences(&edge, &mirror(&edge, 0)).unwrap();
        assert!(mirrored < 1e-6 && direct > 0.02, "{direct} {mirrored}");
        // Views of two sizes are not compared.
        assert!(shifted_differences(&view, &texture(64, 96)).is_none());
    }
}
