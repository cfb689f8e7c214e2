//! Light colour helpers for domain randomisation: colour temperature (kelvin → linear RGB) and
//! HSV conversions for base-colour jitter.
//!
//! Colour temperature is computed from first principles rather than a curve fit to display
//! values: Planck's black-body spectrum is integrated against an analytic approximation of the
//! CIE 1931 2° colour-matching functions (the multi-lobe piecewise-Gaussian fit published by
//! Wyman, Sloan and Shirley, "Simple Analytic Approximations to the CIE XYZ Color Matching
//! Functions", JCGT 2013), the resulting XYZ is converted to linear sRGB/Rec.709 primaries (D65
//! white), negative channels (outside the sRGB gamut: blue near 1000 K) are clipped to 0, and
//! the result is scaled so its largest channel is 1. D65 itself is not a black body, so 6500 K
//! comes out close to but not exactly white (≈ (1, 0.94, 0.99)). Sample values: 2000 K ≈
//! (1, 0.27, 0.01), 4000 K ≈ (1, 0.66, 0.38), 10000 K ≈ (0.61, 0.70, 1).

use crate::error::{Error, Result};

/// Lowest colour temperature accepted by [`kelvin_to_linear_rgb`].
pub const KELVIN_MIN: f64 = 1000.0;
/// Highest colour temperature accepted by [`kelvin_to_linear_rgb`].
pub const KELVIN_MAX: f64 = 40000.0;

/// Piecewise Gaussian lobe: different widths left and right of the peak.
fn lobe(lambda_nm: f64, mu: f64, sigma_left: f64, sigma_right: f64) -> f64 {
    let sigma = if lambda_nm < mu {
        sigma_left
    } else {
        sigma_right
    };
    let t = (lambda_nm - mu) / sigma;
    (-0.5 * t * t).exp()
}

/// Analytic CIE 1931 colour-matching functions x̄, ȳ, z̄ at a wavelength in nanometres.
fn cie_xyz_bar(lambda_nm: f64) -> [f64; 3] {
    let l = lambda_nm;
    [
        1.056 * lobe(l, 599.8, 37.9, 31.0) + 0.362 * lobe(l, 442.0, 16.0, 26.7)
            - 0.065 * lobe(l, 501.1, 20.4, 26.2),
        0.821 * lobe(l, 568.8, 46.9, 40.5) + 0.286 * lobe(l, 530.9, 16.3, 31.1),
        1.217 * lobe(l, 437.0, 11.8, 36.0) + 0.681 * lobe(l, 459.0, 26.0, 13.8),
    ]
}

/// Black-body spectral radiance up to a constant factor (the result is normalised anyway).
fn planck_relative(lambda_nm: f64, kelvin: f64) -> f64 {
    // Second radiation constant c2 = h·c/k_B in nm·K.
    const C2_NM_K: f64 = 1.438_776_877e7;
    let l_um = lambda_nm * 1e-3; // micrometres keep the powers in a comfortable range
    1.0 / (l_um.powi(5) * ((C2_NM_K / (lambda_nm * kelvin)).exp() - 1.0))
}

/// Colour of a black body at `kelvin` as linear sRGB, largest channel = 1.
///
/// Accepts `KELVIN_MIN..=KELVIN_MAX` (1000–40000 K).
pub fn kelvin_to_linear_rgb(kelvin: f64) -> Result<[f32; 3]> {
    if !(KELVIN_MIN..=KELVIN_MAX).contains(&kelvin) {
        return Err(Error::Value(format!(
            "colour temperature {kelvin} K is outside the supported {KELVIN_MIN}–{KELVIN_MAX} K"
        )));
    }
    let mut xyz = [0.0f64; 3];
    // 1 nm steps over the visible range: the CMFs are negligible outside 380–780 nm.
    for step in 0..=400 {
        let lambda = 380.0 + f64::from(step);
        let b = planck_relative(lambda, kelvin);
        let bar = cie_xyz_bar(lambda);
        for c in 0..3 {
            xyz[c] += b * bar[c];
        }
    }
    let [x, y, z] = xyz;
    // XYZ → linear sRGB (IEC 61966-2-1, D65 white).
    let rgb = [
        3.2406 * x - 1.5372 * y - 0.4986 * z,
        -0.9689 * x + 1.8758 * y + 0.0415 * z,
        0.0557 * x - 0.2040 * y + 1.0570 * z,
    ]
    .map(|v| v.max(0.0));
    let max = rgb.iter().copied().fold(0.0f64, f64::max);
    Ok(rgb.map(|v| (v / max) as f32))
}

/// Linear RGB → HSV: hue in degrees [0, 360), saturation in [0, 1], value = max channel
/// (unbounded above for HDR colours). Negative channels are treated as 0.
pub fn rgb_to_hsv(rgb: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = rgb.map(|c| c.max(0.0));
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let hue = if delta <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / delta).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    let saturation = if max > 0.0 { delta / max } else { 0.0 };
    [hue.rem_euclid(360.0), saturation, max]
}

/// HSV → linear RGB, the inverse of `rgb_to_hsv`. Hue wraps; saturation is clamped to [0, 1]
/// and value to ≥ 0.
pub fn hsv_to_rgb(hsv: [f32; 3]) -> [f32; 3] {
    let h = hsv[0].rem_euclid(360.0) / 60.0;
    let s = hsv[1].clamp(0.0, 1.0);
    let v = hsv[2].max(0.0);
    let sector = (h.floor() as i32).rem_euclid(6);
    let f = h - h.floor();
    let p = v * (1.0 - s);
    let q = v * (1.0 - s * f);
    let t = v * (1.0 - s * (1.0 - f));
    match sector {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// Base-colour jitter in HSV: rotate the hue by `hue_shift_deg`, add `saturation_delta` to the
/// saturation (clamped to [0, 1]) and multiply the value by `value_scale` (≥ 0). The caller
/// draws the three numbers from its seeded RNG; alpha is not touched by this function.
pub fn jitter_hsv(
    rgb: [f32; 3],
    hue_shift_deg: f32,
    saturation_delta: f32,
    value_scale: f32,
) -> [f32; 3] {
    let [h, s, v] = rgb_to_hsv(rgb);
    hsv_to_rgb([
        h + hue_shift_deg,
        (s + saturation_delta).clamp(0.0, 1.0),
        v * value_scale.max(0.0),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn daylight_6500k_is_nearly_white() {
        let c = kelvin_to_linear_rgb(6500.0).unwrap();
        let spread =
            c.iter().copied().fold(f32::MIN, f32::max) - c.iter().copied().fold(f32::MAX, f32::min);
        assert!(spread < 0.1, "6500 K = {c:?}");
    }

    #[test]
    fn candle_light_is_red_over_green_over_blue() {
        let c = kelvin_to_linear_rgb(2000.0).unwrap();
        assert!(c[0] > c[1] && c[1] > c[2], "2000 K = {c:?}");
        assert_eq!(c[0], 1.0);
        // 1000 K is deep orange-red: blue is outside the gamut and clipped.
        let c = kelvin_to_linear_rgb(1000.0).unwrap();
        assert!(c[0] == 1.0 && c[1] < 0.2 && c[2] < 0.01, "1000 K = {c:?}");
    }

    #[test]
    fn blue_sky_10000k_has_blue_at_least_red() {
        let c = kelvin_to_linear_rgb(10000.0).unwrap();
        assert!(c[2] >= c[0], "10000 K = {c:?}");
        let c = kelvin_to_linear_rgb(40000.0).unwrap();
        assert!(c[2] == 1.0 && c[0] < 0.7, "40000 K = {c:?}");
    }

    #[test]
    fn temperature_changes_blue_to_red_ratio_monotonically() {
        let mut last = 0.0f32;
        for k in (1000..=40000).step_by(500) {
            let c = kelvin_to_linear_rgb(f64::from(k)).unwrap();
            assert!(c.iter().all(|v| (0.0..=1.0).contains(v)));
            let ratio = c[2] / c[0];
            assert!(ratio >= last, "{k} K: blue/red {ratio} < {last}");
            last = ratio;
        }
    }

    #[test]
    fn documented_sample_values_hold() {
        for (k, want) in [
            (2000.0, [1.0, 0.27, 0.01]),
            (4000.0, [1.0, 0.66, 0.38]),
            (6500.0, [1.0, 0.94, 0.99]),
            (10000.0, [0.61, 0.70, 1.0]),
        ] {
            let c = kelvin_to_linear_rgb(k).unwrap();
            for ch in 0..3 {
                assert!(
                    (c[ch] - want[ch]).abs() < 0.01,
                    "{k} K = {c:?}, documented {want:?}"
                );
            }
        }
    }

    #[test]
    fn out_of_range_temperature_is_an_error() {
        assert!(kelvin_to_linear_rgb(999.0).is_err());
        assert!(kelvin_to_linear_rgb(40001.0).is_err());
        assert!(kelvin_to_linear_rgb(f64::NAN).is_err());
    }

    #[test]
    fn hsv_round_trip_and_known_values() {
        assert_eq!(rgb_to_hsv([1.0, 0.0, 0.0]), [0.0, 1.0, 1.0]);
        assert_eq!(rgb_to_hsv([0.0, 0.5, 0.0]), [120.0, 1.0, 0.5]);
        assert_eq!(rgb_to_hsv([0.0, 0.0, 0.25]), [240.0, 1.0, 0.25]);
        assert_eq!(rgb_to_hsv([0.3, 0.3, 0.3])[1], 0.0);
        let mut worst = 0.0f32;
        for r in 0..=10 {
            for g in 0..=10 {
                for b in 0..=10 {
                    let c = [r as f32 / 10.0, g as f32 / 10.0, b as f32 * 0.15];
                    let back = hsv_to_rgb(rgb_to_hsv(c));
                    for k in 0..3 {
                        worst = worst.max((back[k] - c[k]).abs());
                    }
                }
            }
        }
        assert!(worst < 1e-6, "worst HSV round-trip error {worst}");
    }

    #[test]
    fn jitter_rotates_hue_and_scales_value() {
        let red = [0.8, 0.0, 0.0];
        let green = jitter_hsv(red, 120.0, 0.0, 1.0);
        assert!((green[0]).abs() < 1e-6 && (green[1] - 0.8).abs() < 1e-6 && green[2].abs() < 1e-6);
        let darker = jitter_hsv([0.4, 0.2, 0.1], 0.0, 0.0, 0.5);
        for (d, o) in darker.iter().zip([0.2, 0.1, 0.05]) {
            assert!((d - o).abs() < 1e-6);
        }
        let grey = jitter_hsv([0.5, 0.25, 0.25], 0.0, -1.0, 1.0);
        assert!(
            grey.iter().all(|c| (c - 0.5).abs() < 1e-6),
            "desaturated: {grey:?}"
        );
        let wrapped = jitter_hsv(red, -360.0 * 3.0, 0.0, 1.0);
        assert!((wrapped[0] - 0.8).abs() < 1e-5);
    }
}
