//! Camera sensor effects on RGB8 (sRGB-encoded, row-major, 3 bytes per pixel) images:
//! exposure, vignetting, blur, shot (Poisson) noise, read (Gaussian) noise and JPEG
//! re-encoding.
//!
//! Photometric effects work in linear light (sRGB decoded, changed, re-encoded). Random effects
//! draw from a caller-supplied [`ChaCha8Rng`] in a fixed order (pixel by pixel, row-major, R then
//! G then B), so the same seed always gives the same bytes on every platform.
//! [`SensorEffects::apply`] chains them in the physical order of a camera, keeping the image in
//! floating point between steps so they do not quantise one another.

use std::sync::OnceLock;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};

/// sRGB byte → linear value in [0, 1] (IEC 61966-2-1 transfer function).
pub fn srgb_to_linear(v: u8) -> f32 {
    static LUT: OnceLock<[f32; 256]> = OnceLock::new();
    LUT.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f64 / 255.0;
            (if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }) as f32
        })
    })[v as usize]
}

/// Linear value → sRGB on the 0–255 scale, unrounded (values outside [0, 1] are clamped).
fn linear_to_srgb_f32(v: f32) -> f32 {
    let c = v.clamp(0.0, 1.0);
    255.0
        * if c <= 0.003_130_8 {
            c * 12.92
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        }
}

/// Linear value → sRGB byte (clamped, rounded to nearest).
pub fn linear_to_srgb(v: f32) -> u8 {
    quantise(linear_to_srgb_f32(v))
}

fn quantise(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

fn decode(rgb: &[u8]) -> Vec<f32> {
    rgb.iter().map(|&v| srgb_to_linear(v)).collect()
}

fn encode_into(linear: &[f32], rgb: &mut [u8]) {
    for (o, &v) in rgb.iter_mut().zip(linear) {
        *o = linear_to_srgb(v);
    }
}

fn check_image(rgb_len: usize, width: u32, height: u32) -> Result<()> {
    let want = width as usize * height as usize * 3;
    if width == 0 || height == 0 || rgb_len != want {
        return Err(Error::InvalidArgument(format!(
            "RGB8 image of {width}×{height} needs {want} bytes, got {rgb_len}"
        )));
    }
    Ok(())
}

fn check_range(name: &str, value: f32, lo: f32, hi: f32, hint: &str) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!(
            "sensor {name} {value} must be in {hint}"
        )))
    }
}

/// Change exposure by `ev` stops: linear values are multiplied by 2^ev (then clipped).
pub fn exposure(rgb: &mut [u8], ev: f32) -> Result<()> {
    check_range("exposure", ev, -10.0, 10.0, "[-10, 10] EV")?;
    let mut lin = decode(rgb);
    scale(&mut lin, ev);
    encode_into(&lin, rgb);
    Ok(())
}

fn scale(lin: &mut [f32], ev: f32) {
    let factor = 2f32.powf(ev);
    lin.iter_mut().for_each(|v| *v *= factor);
}

/// Read noise: add independent N(0, σ²) to every channel, σ in 8-bit output levels.
pub fn gaussian_noise(rgb: &mut [u8], sigma: f32, rng: &mut ChaCha8Rng) -> Result<()> {
    check_range(
        "gaussian noise sigma",
        sigma,
        0.0,
        255.0,
        "[0, 255] grey levels",
    )?;
    let mut values: Vec<f32> = rgb.iter().map(|&v| f32::from(v)).collect();
    add_gaussian(&mut values, sigma, rng);
    for (o, v) in rgb.iter_mut().zip(values) {
        *o = quantise(v);
    }
    Ok(())
}

fn add_gaussian(values: &mut [f32], sigma: f32, rng: &mut ChaCha8Rng) {
    if sigma == 0.0 {
        return;
    }
    for pair in values.chunks_mut(2) {
        let [a, b] = standard_normal_pair(rng);
        pair[0] += sigma * a as f32;
        if let Some(second) = pair.get_mut(1) {
            *second += sigma * b as f32;
        }
    }
}

/// Two independent standard normal numbers (Box–Muller).
fn standard_normal_pair(rng: &mut ChaCha8Rng) -> [f64; 2] {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]: ln is finite
    let u2 = rng.random::<f64>();
    let radius = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    [radius * c, radius * s]
}

/// Shot noise: a channel of linear value v collects Poisson(v · `photons_at_white`) photons and
/// is re-normalised, so brighter pixels are noisier in absolute terms but cleaner relative to
/// their level. Fewer photons = noisier (e.g. 100 very noisy, 10 000 mild).
pub fn poisson_noise(rgb: &mut [u8], photons_at_white: f32, rng: &mut ChaCha8Rng) -> Result<()> {
    check_photons(photons_at_white)?;
    let mut lin = decode(rgb);
    add_shot_noise(&mut lin, photons_at_white, rng);
    encode_into(&lin, rgb);
    Ok(())
}

fn check_photons(photons: f32) -> Result<()> {
    check_range("photons at white", photons, 1.0, 1e7, "[1, 1e7]")
}

fn add_shot_noise(lin: &mut [f32], photons: f32, rng: &mut ChaCha8Rng) {
    let photons = f64::from(photons);
    for v in lin.iter_mut() {
        let mean = f64::from(v.max(0.0)) * photons;
        *v = (poisson(mean, rng) as f64 / photons) as f32;
    }
}

/// A Poisson(λ) sample: multiplication of uniforms for small λ; for λ ≥ 10 Hörmann's
/// transformed rejection with squeeze ("PTRS", 1993), which needs O(1) uniforms at any λ.
fn poisson(lambda: f64, rng: &mut ChaCha8Rng) -> u64 {
    if lambda <= 0.0 {
        return 0;
    }
    if lambda < 10.0 {
        let limit = (-lambda).exp();
        let mut k = 0;
        let mut p = rng.random::<f64>();
        while p > limit {
            k += 1;
            p *= rng.random::<f64>();
        }
        return k;
    }
    let sqrt_lambda = lambda.sqrt();
    let log_lambda = lambda.ln();
    let b = 0.931 + 2.53 * sqrt_lambda;
    let a = -0.059 + 0.02483 * b;
    let inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
    let v_r = 0.9277 - 3.6224 / (b - 2.0);
    loop {
        let u = rng.random::<f64>() - 0.5;
        let v = rng.random::<f64>();
        let us = 0.5 - u.abs();
        let k = ((2.0 * a / us + b) * u + lambda + 0.43).floor();
        if us >= 0.07 && v <= v_r {
            return k as u64;
        }
        if k < 0.0 || (us < 0.013 && v > us) {
            continue;
        }
        let log_accept = v.ln() + inv_alpha.ln() - (a / (us * us) + b).ln();
        if log_accept <= -lambda + k * log_lambda - ln_factorial(k) {
            return k as u64;
        }
    }
}

/// ln(k!) for integer-valued k ≥ 0: exact sums below 10, Stirling's series above (error < 1e-10).
fn ln_factorial(k: f64) -> f64 {
    if k < 10.0 {
        return (2..=k as u32).map(|i| f64::from(i).ln()).sum();
    }
    let n = k + 1.0;
    (n - 0.5) * n.ln() - n + 0.5 * std::f64::consts::TAU.ln() + 1.0 / (12.0 * n)
        - 1.0 / (360.0 * n.powi(3))
        + 1.0 / (1260.0 * n.powi(5))
}

/// Gaussian blur with standard deviation `sigma_px` (separable, kernel radius ⌈3σ⌉, edges
/// clamped), in linear light. σ = 0 leaves the image unchanged.
pub fn gaussian_blur(rgb: &mut [u8], width: u32, height: u32, sigma_px: f32) -> Result<()> {
    check_image(rgb.len(), width, height)?;
    check_range("blur sigma", sigma_px, 0.0, 50.0, "[0, 50] pixels")?;
    if sigma_px == 0.0 {
        return Ok(());
    }
    let mut lin = decode(rgb);
    blur(&mut lin, width as usize, height as usize, sigma_px);
    encode_into(&lin, rgb);
    Ok(())
}

/// One separable pass over RGB f32 pixels along x (`horizontal`) or y, edges clamped.
fn convolve_axis(
    src: &[f32],
    dst: &mut [f32],
    w: usize,
    h: usize,
    kernel: &[f32],
    radius: isize,
    horizontal: bool,
) {
    let (len, step) = if horizontal { (w, 1) } else { (h, w) };
    for y in 0..h {
        for x in 0..w {
            let pos = if horizontal { x } else { y } as isize;
            let base = y * w + x - pos as usize * step;
            for c in 0..3 {
                dst[(y * w + x) * 3 + c] = kernel
                    .iter()
                    .enumerate()
                    .map(|(i, k)| {
                        let s = (pos + i as isize - radius).clamp(0, len as isize - 1) as usize;
                        k * src[(base + s * step) * 3 + c]
                    })
                    .sum();
            }
        }
    }
}

fn blur(lin: &mut [f32], w: usize, h: usize, sigma: f32) {
    if sigma == 0.0 {
        return;
    }
    let radius = (3.0 * sigma).ceil() as isize;
    let mut kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    let mut tmp = vec![0.0f32; lin.len()];
    // Horizontal pass into tmp, vertical pass back into lin.
    convolve_axis(lin, &mut tmp, w, h, &kernel, radius, true);
    convolve_axis(&tmp, lin, w, h, &kernel, radius, false);
}

/// Vignetting: linear values are multiplied by (1 + a·ρ²)⁻², the cos⁴ law of a pinhole whose
/// corner ray has tan²θ = a, with ρ the distance from the image centre relative to the corner
/// pixel's. `strength` is the light lost in the corners: corner factor = 1 − strength, centre
/// factor 1; `strength` in [0, 1).
pub fn vignette(rgb: &mut [u8], width: u32, height: u32, strength: f32) -> Result<()> {
    check_image(rgb.len(), width, height)?;
    check_vignette(strength)?;
    let mut lin = decode(rgb);
    apply_vignette(&mut lin, width as usize, height as usize, strength);
    encode_into(&lin, rgb);
    Ok(())
}

fn check_vignette(strength: f32) -> Result<()> {
    check_range("vignette strength", strength, 0.0, 0.99, "[0, 0.99]")
}

fn apply_vignette(lin: &mut [f32], w: usize, h: usize, strength: f32) {
    if strength == 0.0 {
        return;
    }
    let a = 1.0 / (1.0 - f64::from(strength)).sqrt() - 1.0;
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let corner2 = (cx * cx + cy * cy).max(1e-12);
    for y in 0..h {
        for x in 0..w {
            let rho2 = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)) / corner2;
            let factor = (1.0 + a * rho2).powi(-2) as f32;
            for c in 0..3 {
                lin[(y * w + x) * 3 + c] *= factor;
            }
        }
    }
}

/// Encode as baseline JPEG at `quality` (1–100, `image`'s encoder) and decode again: the
/// compression artefacts a real camera file has.
pub fn jpeg_round_trip(rgb: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>> {
    check_image(rgb.len(), width, height)?;
    if !(1..=100).contains(&quality) {
        return Err(Error::InvalidArgument(format!(
            "JPEG quality {quality} must be 1..=100"
        )));
    }
    let failed = |e: image::ImageError| {
        Error::InvalidArgument(format!("JPEG re-encoding at quality {quality} failed: {e}"))
    };
    let mut buffer = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buffer, quality)
        .encode(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(failed)?;
    let decoded =
        image::load_from_memory_with_format(&buffer, image::ImageFormat::Jpeg).map_err(failed)?;
    Ok(decoded.to_rgb8().into_raw())
}

/// A camera's sensor effects; [`Default`] is a perfect sensor (no change). Labels write the
/// values used as each camera's `sensor` object (`null` = that effect off).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorEffects {
    /// Exposure change in stops (linear ×2^ev), [-10, 10].
    pub exposure_ev: f32,
    /// Light lost in the corners, [0, 0.99] (see [`vignette`]).
    pub vignette: f32,
    /// Gaussian blur σ in pixels, [0, 50].
    pub blur_sigma_px: f32,
    /// Shot noise: photons collected by a white pixel (see [`poisson_noise`]); `None` = off.
    pub photons_at_white: Option<f32>,
    /// Read noise σ in 8-bit output levels, [0, 255].
    pub noise_sigma: f32,
    /// Re-encode as JPEG at this quality (1–100); `None` = off.
    pub jpeg_quality: Option<u8>,
}

impl Default for SensorEffects {
    fn default() -> Self {
        Self {
            exposure_ev: 0.0,
            vignette: 0.0,
            blur_sigma_px: 0.0,
            photons_at_white: None,
            noise_sigma: 0.0,
            jpeg_quality: None,
        }
    }
}

impl SensorEffects {
    /// Check every parameter's range.
    pub fn validate(&self) -> Result<()> {
        check_range("exposure", self.exposure_ev, -10.0, 10.0, "[-10, 10] EV")?;
        check_vignette(self.vignette)?;
        check_range(
            "blur sigma",
            self.blur_sigma_px,
            0.0,
            50.0,
            "[0, 50] pixels",
        )?;
        if let Some(p) = self.photons_at_white {
            check_photons(p)?;
        }
        check_range(
            "gaussian noise sigma",
            self.noise_sigma,
            0.0,
            255.0,
            "[0, 255] grey levels",
        )?;
        if let Some(q) = self.jpeg_quality
            && !(1..=100).contains(&q)
        {
            return Err(Error::InvalidArgument(format!(
                "JPEG quality {q} must be 1..=100"
            )));
        }
        Ok(())
    }

    /// Apply the effects in a camera's order: exposure → vignetting → blur (optics, linear
    /// light) → shot noise (linear) → sRGB encoding → read noise → 8-bit quantisation → JPEG.
    /// Random draws: shot noise first, then read noise, both from `rng`.
    pub fn apply(
        &self,
        rgb: &[u8],
        width: u32,
        height: u32,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<u8>> {
        check_image(rgb.len(), width, height)?;
        self.validate()?;
        let (w, h) = (width as usize, height as usize);
        let mut lin = decode(rgb);
        scale(&mut lin, self.exposure_ev);
        apply_vignette(&mut lin, w, h, self.vignette);
        blur(&mut lin, w, h, self.blur_sigma_px);
        if let Some(photons) = self.photons_at_white {
            add_shot_noise(&mut lin, photons, rng);
        }
        let mut encoded: Vec<f32> = lin.iter().map(|&v| linear_to_srgb_f32(v)).collect();
        add_gaussian(&mut encoded, self.noise_sigma, rng);
        let out: Vec<u8> = encoded.into_iter().map(quantise).collect();
        match self.jpeg_quality {
            Some(q) => jpeg_round_trip(&out, width, height, q),
            None => Ok(out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rng(seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed)
    }

    fn mean_std(values: impl Iterator<Item = f64>) -> (f64, f64) {
        let v: Vec<f64> = values.collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        (mean, var.sqrt())
    }

    /// A smooth test image.
    fn gradient(w: u32, h: u32) -> Vec<u8> {
        (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                [(x * 255 / (w - 1)) as u8, (y * 255 / (h - 1)) as u8, 128]
            })
            .collect()
    }

    #[test]
    fn srgb_transfer_round_trips_every_byte() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(v)), v);
        }
        assert!((srgb_to_linear(188) - 0.5).abs() < 0.003);
    }

    #[test]
    fn gaussian_noise_has_zero_mean_and_the_requested_std() {
        let mut img = vec![128u8; 200 * 200 * 3];
        gaussian_noise(&mut img, 6.0, &mut rng(1)).unwrap();
        let (mean, std) = mean_std(img.iter().map(|&v| f64::from(v) - 128.0));
        assert!(mean.abs() < 0.1, "noise mean {mean}");
        assert!((std - 6.0).abs() < 0.1, "noise std {std}");
        let mut again = vec![128u8; 200 * 200 * 3];
        gaussian_noise(&mut again, 6.0, &mut rng(1)).unwrap();
        assert_eq!(img, again, "same seed, same bytes");
        let mut other = vec![128u8; 200 * 200 * 3];
        gaussian_noise(&mut other, 6.0, &mut rng(2)).unwrap();
        assert_ne!(img, other);
    }

    #[test]
    fn poisson_sampler_has_mean_and_variance_lambda() {
        let mut r = rng(3);
        for lambda in [0.7, 3.5, 9.9, 10.0, 40.0, 1000.0, 123_456.0] {
            let (mean, std) = mean_std((0..40_000).map(|_| poisson(lambda, &mut r) as f64));
            let se = (lambda / 40_000.0f64).sqrt();
            assert!((mean - lambda).abs() < 5.0 * se, "λ {lambda}: mean {mean}");
            assert!(
                (std * std / lambda - 1.0).abs() < 0.05,
                "λ {lambda}: variance {}",
                std * std
            );
        }
        assert_eq!(poisson(0.0, &mut r), 0);
    }

    #[test]
    fn shot_noise_scales_with_photon_count() {
        // Linear 0.2 with 200 photons at white: λ = 40, linear std √40/200 ≈ 0.0316.
        let level = linear_to_srgb(0.2);
        let mut img = vec![level; 100 * 100 * 3];
        poisson_noise(&mut img, 200.0, &mut rng(4)).unwrap();
        let (mean, std) = mean_std(img.iter().map(|&v| f64::from(srgb_to_linear(v))));
        let base = f64::from(srgb_to_linear(level));
        assert!((mean - base).abs() < 0.002, "mean {mean} vs {base}");
        let expected = (base * 200.0).sqrt() / 200.0;
        assert!(
            (std / expected - 1.0).abs() < 0.08,
            "std {std} vs {expected}"
        );
        let mut many = vec![level; 100 * 100 * 3];
        poisson_noise(&mut many, 20_000.0, &mut rng(4)).unwrap();
        let (_, std_many) = mean_std(many.iter().map(|&v| f64::from(srgb_to_linear(v))));
        assert!(
            std_many < std / 5.0,
            "100× photons: std {std_many} vs {std}"
        );
    }

    #[test]
    fn exposure_plus_one_ev_doubles_linear_values() {
        let input: Vec<u8> = (0..=255u8).flat_map(|v| [v, v, v]).collect();
        let mut up = input.clone();
        exposure(&mut up, 1.0).unwrap();
        for (i, o) in input.iter().zip(&up) {
            let (li, lo) = (srgb_to_linear(*i), srgb_to_linear(*o));
            if li * 2.0 >= 1.0 {
                assert_eq!(*o, 255, "clipped");
            } else if *i >= 20 {
                assert!((lo / li - 2.0).abs() < 0.06, "byte {i}: {li} → {lo}");
            }
        }
        let mut down = input.clone();
        exposure(&mut down, -1.0).unwrap();
        assert_eq!(down[255 * 3], 188, "white −1 EV is linear 0.5");
        assert!(exposure(&mut down, f32::NAN).is_err());
    }

    #[test]
    fn blur_keeps_a_flat_image_and_spreads_an_impulse_by_sigma() {
        let mut flat = vec![90u8; 31 * 21 * 3];
        gaussian_blur(&mut flat, 31, 21, 2.5).unwrap();
        assert!(flat.iter().all(|&v| v == 90), "flat image changed");
        // Impulse in linear light: the blurred spot's energy and second moment.
        let (w, h) = (41u32, 41u32);
        let mut img = vec![0u8; (w * h * 3) as usize];
        let centre = ((20 * w + 20) * 3) as usize;
        img[centre..centre + 3].copy_from_slice(&[255; 3]);
        let mut lin = decode(&img);
        blur(&mut lin, w as usize, h as usize, 2.0);
        let (mut energy, mut moment, mut moment_y) = (0.0f64, 0.0f64, 0.0f64);
        for y in 0..h {
            for x in 0..w {
                let v = f64::from(lin[((y * w + x) * 3) as usize]);
                energy += v;
                moment += v * (f64::from(x) - 20.0).powi(2);
                moment_y += v * (f64::from(y) - 20.0).powi(2);
            }
        }
        assert!((energy - 1.0).abs() < 1e-4, "energy {energy}");
        let spread_y = (moment_y / energy).sqrt();
        assert!((spread_y - 2.0).abs() < 0.05, "vertical spread {spread_y}");
        assert!(
            ((moment / energy).sqrt() - 2.0).abs() < 0.05,
            "spread {}",
            (moment / energy).sqrt()
        );
        let mut mean_check = gradient(32, 24);
        let before: f64 = decode(&mean_check).iter().map(|&v| f64::from(v)).sum();
        gaussian_blur(&mut mean_check, 32, 24, 1.0).unwrap();
        let after: f64 = decode(&mean_check).iter().map(|&v| f64::from(v)).sum();
        assert!(
            (after / before - 1.0).abs() < 0.01,
            "blur changed mean {before} → {after}"
        );
    }

    #[test]
    fn vignetting_darkens_the_corners_not_the_centre() {
        let (w, h) = (41u32, 31u32);
        let mut img = vec![200u8; (w * h * 3) as usize];
        vignette(&mut img, w, h, 0.4).unwrap();
        let at = |x: u32, y: u32| img[((y * w + x) * 3) as usize];
        assert_eq!(at(20, 15), 200, "centre unchanged");
        let corner = srgb_to_linear(at(0, 0)) / srgb_to_linear(200);
        assert!(
            (corner - 0.6).abs() < 0.01,
            "corner keeps {corner} of its light, expected 0.6"
        );
        assert_eq!(at(0, 0), at(40, 30));
        assert!(at(10, 15) < 200 && at(10, 15) > at(0, 15) && at(0, 15) > at(0, 0));
        assert!(vignette(&mut img, w, h, 1.0).is_err());
    }

    #[test]
    fn jpeg_round_trip_loses_more_at_low_quality() {
        let img = gradient(48, 32);
        let err = |q: u8| {
            let out = jpeg_round_trip(&img, 48, 32, q).unwrap();
            assert_eq!(out.len(), img.len());
            out.iter()
                .zip(&img)
                .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
                .sum::<f64>()
                / img.len() as f64
        };
        let (high, low) = (err(95), err(5));
        assert!(high < 2.0, "quality 95 error {high}");
        assert!(low > 2.0 * high, "quality 5 error {low} vs {high}");
        assert_eq!(
            jpeg_round_trip(&img, 48, 32, 50).unwrap(),
            jpeg_round_trip(&img, 48, 32, 50).unwrap()
        );
        assert!(jpeg_round_trip(&img, 48, 32, 0).is_err());
        assert!(jpeg_round_trip(&img[1..], 48, 32, 50).is_err());
    }

    #[test]
    fn chained_effects_are_deterministic_per_seed_and_identity_by_default() {
        let img = gradient(40, 30);
        assert_eq!(
            SensorEffects::default()
                .apply(&img, 40, 30, &mut rng(9))
                .unwrap(),
            img
        );
        let fx = SensorEffects {
            exposure_ev: 0.5,
            vignette: 0.3,
            blur_sigma_px: 0.8,
            photons_at_white: Some(2000.0),
            noise_sigma: 2.0,
            jpeg_quality: Some(85),
        };
        let a = fx.apply(&img, 40, 30, &mut rng(9)).unwrap();
        assert_eq!(a, fx.apply(&img, 40, 30, &mut rng(9)).unwrap());
        assert_ne!(a, fx.apply(&img, 40, 30, &mut rng(10)).unwrap());
        assert_ne!(a, img);
        assert!(
            SensorEffects {
                jpeg_quality: Some(101),
                ..fx
            }
            .apply(&img, 40, 30, &mut rng(9))
            .is_err()
        );
        assert!(
            SensorEffects {
                blur_sigma_px: -1.0,
                ..fx
            }
            .validate()
            .is_err()
        );
    }
}
