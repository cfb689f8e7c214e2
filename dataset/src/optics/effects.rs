//! Per-view sensor effects drawn from the recipe's `sensor` section.
//!
//! **RNG.** Camera pair `i` of a dataset with seed `s` draws its sensor effects from ChaCha8
//! stream [`SENSOR_STREAM`] of the same key as its camera RNG
//! ([`crate::sampling::sample_rng`], stream 0) and its randomisation RNG (stream 1). Streams
//! are independent, so adding or changing a `sensor` section never changes a camera, a light
//! or a material. Draw order: every present field of view 1 in the order `exposure_ev`,
//! `vignette`, `blur_sigma_px`, `photons_at_white`, `noise_sigma`, `jpeg_quality`, then the same
//! for view 2; then view 1's noise, then view 2's (see [`crate::optics::sensor::SensorEffects::apply`]).
//! With a `sweep`, every value of the sweep uses the camera pair's stream: the same noise.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use renderer::Frame;
use scenes::recipe::SensorSpec;

use crate::error::Result;
use crate::optics::sensor::SensorEffects;
use crate::randomize::draw::draw_opt;
use crate::sampling::splitmix64;

/// ChaCha8 stream of the sensor RNG (0 draws the cameras, 1 the randomisation).
pub const SENSOR_STREAM: u64 = 2;

/// The sensor RNG of camera pair `camera_pair` (see the module docs).
pub fn sensor_rng(seed: u64, camera_pair: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(camera_pair)));
    rng.set_stream(SENSOR_STREAM);
    rng
}

/// Draw one view's effects (absent fields are off and draw nothing).
pub fn draw_effects(spec: &SensorSpec, rng: &mut ChaCha8Rng) -> SensorEffects {
    let off = SensorEffects::default();
    let f = |v: Option<f64>, default: f32| v.map_or(default, |v| v as f32);
    let exposure_ev = f(draw_opt(&spec.exposure_ev, rng), off.exposure_ev);
    let vignette = f(draw_opt(&spec.vignette, rng), off.vignette);
    let blur_sigma_px = f(draw_opt(&spec.blur_sigma_px, rng), off.blur_sigma_px);
    let photons_at_white = draw_opt(&spec.photons_at_white, rng).map(|v| v as f32);
    let noise_sigma = f(draw_opt(&spec.noise_sigma, rng), off.noise_sigma);
    let jpeg_quality = draw_opt(&spec.jpeg_quality, rng).map(|q| q.round().clamp(1.0, 100.0) as u8);
    SensorEffects {
        exposure_ev,
        vignette,
        blur_sigma_px,
        photons_at_white,
        noise_sigma,
        jpeg_quality,
    }
}

/// Apply the section to both views' colour images (in place) and return what was applied;
/// `None` (and no RNG use, no pixel changed) for an empty section.
pub fn apply_to_views(
    spec: &SensorSpec,
    seed: u64,
    camera_pair: u64,
    frames: &mut [Frame; 2],
) -> Result<Option<[SensorEffects; 2]>> {
    if spec.is_empty() {
        return Ok(None);
    }
    let mut rng = sensor_rng(seed, camera_pair);
    let effects = [draw_effects(spec, &mut rng), draw_effects(spec, &mut rng)];
    for (frame, e) in frames.iter_mut().zip(&effects) {
        frame.rgb = e.apply(&frame.rgb, frame.width, frame.height, &mut rng)?;
    }
    Ok(Some(effects))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::sample_rng;
    use rand::Rng;
    use scenes::Distribution;

    fn spec() -> SensorSpec {
        serde_json::from_str(
            r#"{"exposure_ev": {"uniform": [-1, 0.5]}, "vignette": {"choice": [0.1, 0.4]},
                "blur_sigma_px": {"normal": {"mean": 0.8, "std": 0.5, "min": 0, "max": 2}},
                "photons_at_white": {"uniform": [200, 5000]}, "noise_sigma": {"uniform": [0, 4]},
                "jpeg_quality": {"uniform": [40, 95]}}"#,
        )
        .unwrap()
    }

    fn frames() -> [Frame; 2] {
        let (w, h) = (64u32, 48u32);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| ((i * 7) % 256) as u8).collect();
        let f = Frame {
            width: w,
            height: h,
            rgb,
            depth: vec![],
            ids: vec![],
            silhouette: vec![],
        };
        [f.clone(), f]
    }

    #[test]
    fn every_drawn_value_lies_in_its_distributions_support() {
        let s = spec();
        let within = |v: f64, d: &Option<Distribution>| {
            let (lo, hi) = d.as_ref().unwrap().support();
            v >= lo && v <= hi
        };
        for pair in 0..500 {
            let mut rng = sensor_rng(11, pair);
            for _ in 0..2 {
                let e = draw_effects(&s, &mut rng);
                assert!(within(f64::from(e.exposure_ev), &s.exposure_ev), "{e:?}");
                assert!(e.vignette == 0.1 || e.vignette == 0.4, "{e:?}");
                assert!(
                    within(f64::from(e.blur_sigma_px), &s.blur_sigma_px),
                    "{e:?}"
                );
                assert!(
                    within(f64::from(e.photons_at_white.unwrap()), &s.photons_at_white),
                    "{e:?}"
                );
                assert!(within(f64::from(e.noise_sigma), &s.noise_sigma), "{e:?}");
                assert!((40..=95).contains(&e.jpeg_quality.unwrap()), "{e:?}");
                assert!(e.validate().is_ok());
            }
        }
    }

    #[test]
    fn same_seed_gives_the_same_bytes_and_other_pairs_differ() {
        let run = |seed, pair| {
            let mut f = frames();
            let labels = apply_to_views(&spec(), seed, pair, &mut f)
                .unwrap()
                .unwrap();
            (f, labels)
        };
        let (a, la) = run(3, 9);
        let (b, lb) = run(3, 9);
        assert_eq!(la, lb);
        assert!(a[0].rgb == b[0].rgb && a[1].rgb == b[1].rgb);
        assert_ne!(la[0], la[1], "the two views draw their own values");
        let (c, lc) = run(3, 10);
        assert_ne!(la, lc);
        assert!(a[0].rgb != c[0].rgb);
        assert!(a[0].rgb != frames()[0].rgb, "the effects changed the image");
    }

    #[test]
    fn an_empty_section_changes_nothing_and_the_stream_is_not_the_cameras() {
        let mut f = frames();
        assert!(
            apply_to_views(&SensorSpec::default(), 1, 2, &mut f)
                .unwrap()
                .is_none()
        );
        assert_eq!(f, frames());
        let camera: u64 = sample_rng(1, 2).random();
        let sensor: u64 = sensor_rng(1, 2).random();
        let randomize: u64 = crate::randomize::draw::randomize_rng(1, 2).random();
        assert!(camera != sensor && sensor != randomize);
    }

    #[test]
    fn fixed_values_are_applied_exactly_as_labelled() {
        let s = SensorSpec {
            exposure_ev: Some(Distribution::Fixed(1.0)),
            jpeg_quality: Some(Distribution::Fixed(70.4)),
            ..SensorSpec::default()
        };
        let mut f = frames();
        let [l1, l2] = apply_to_views(&s, 0, 0, &mut f).unwrap().unwrap();
        assert_eq!(l1, l2);
        assert_eq!(
            (l1.exposure_ev, l1.jpeg_quality, l1.photons_at_white),
            (1.0, Some(70), None)
        );
        let want = SensorEffects {
            exposure_ev: 1.0,
            jpeg_quality: Some(70),
            ..SensorEffects::default()
        }
        .apply(&frames()[0].rgb, 64, 48, &mut sensor_rng(0, 0))
        .unwrap();
        assert_eq!(f[0].rgb, want);
    }
}
