//! Comparing two float buffers, for the checks of a kernel against its reference: every figure
//! here is NaN as soon as any element is NaN, so a tolerance check (`difference < tol`) fails on
//! a kernel that writes NaN. A fold with `f32::max` would skip the NaN and let it pass.

/// The largest |a − b| over the elements; NaN when any element of either side is NaN (or the
/// difference is, as for ∞ − ∞) and when the lengths differ.
pub fn max_abs_difference(a: &[f32], b: &[f32]) -> f32 {
    if a.len() != b.len() {
        return f32::NAN;
    }
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, nan_max)
}

/// The largest |v|; NaN when any element is NaN.
pub fn max_abs(values: &[f32]) -> f32 {
    values.iter().map(|v| v.abs()).fold(0.0, nan_max)
}

/// [`max_abs_difference`] relative to the largest |want| (at least `floor`, so an all-zero
/// reference does not divide by zero); NaN as soon as any element is.
pub fn relative_difference(got: &[f32], want: &[f32], floor: f32) -> f32 {
    max_abs_difference(got, want) / max_abs(want).max(floor)
}

/// `max` that keeps a NaN instead of skipping it.
fn nan_max(m: f32, v: f32) -> f32 {
    if m.is_nan() || v.is_nan() {
        f32::NAN
    } else {
        m.max(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_the_largest_absolute_ones() {
        assert_eq!(max_abs_difference(&[1.0, -2.0, 3.0], &[1.5, 1.0, 3.0]), 3.0);
        assert_eq!(max_abs(&[0.5, -4.0, 2.0]), 4.0);
        assert_eq!(relative_difference(&[1.0, 2.0], &[1.0, 4.0], 1e-12), 0.5);
        assert_eq!(relative_difference(&[0.5], &[0.0], 1.0), 0.5);
    }

    #[test]
    fn a_nan_anywhere_fails_the_comparison() {
        let nan = f32::NAN;
        // The kernel check `difference < tol` must fail for an all-NaN (or partly NaN) result,
        // whichever side and position the NaN is in.
        for (got, want) in [
            (vec![nan, nan, nan], vec![1.0, 2.0, 3.0]),
            (vec![1.0, nan, 3.0], vec![1.0, 2.0, 3.0]),
            (vec![1.0, 2.0, nan], vec![1.0, 2.0, 3.0]),
            (vec![1.0, 2.0, 3.0], vec![nan, 2.0, 3.0]),
            (vec![f32::INFINITY], vec![f32::INFINITY]),
        ] {
            // The check as the kernel tests write it.
            let passes = |difference: f32| difference < 1e-3;
            let d = max_abs_difference(&got, &want);
            assert!(d.is_nan() && !passes(d), "{got:?} vs {want:?}: {d}");
            assert!(!passes(relative_difference(&got, &want, 1e-12)));
        }
        assert!(max_abs(&[1.0, nan]).is_nan());
        assert!(max_abs_difference(&[1.0], &[1.0, 2.0]).is_nan());
        // What the helper replaces: a fold with f32::max drops the NaN and passes.
        let skipped = [nan, nan].iter().fold(0.0f32, |m, v| m.max(*v));
        assert_eq!(skipped, 0.0);
    }
}
