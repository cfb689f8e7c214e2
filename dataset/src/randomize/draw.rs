//! Drawing a [`Distribution`] from a pair's seeded RNG, portably: the arithmetic uses `libm`
//! (pure Rust), so the same seed gives the same bits on every platform.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::Distribution;

use crate::sampling::splitmix64;

/// ChaCha8 stream of the randomisation RNG (stream 0 draws the cameras).
pub const RANDOMIZE_STREAM: u64 = 1;

/// The randomisation RNG of camera pair `camera_pair`: the same key as
/// [`crate::sampling::sample_rng`], stream [`RANDOMIZE_STREAM`]. A separate stream keeps the
/// camera draws of stream 0 exactly as without randomisation.
pub fn randomize_rng(seed: u64, camera_pair: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(camera_pair)));
    rng.set_stream(RANDOMIZE_STREAM);
    rng
}

/// One draw. `fixed` draws nothing; `uniform` is `min + (max − min)·u` with u in [0, 1);
/// `normal` is Box–Muller (two uniforms) clamped to its bounds; `choice` takes one index.
pub fn draw(d: &Distribution, rng: &mut ChaCha8Rng) -> f64 {
    match d {
        Distribution::Fixed(v) => *v,
        Distribution::Uniform { min, max } => {
            // Clamp: min + (max − min)·u can round up to max + 1 ulp.
            (min + (max - min) * rng.random::<f64>()).clamp(*min, *max)
        }
        Distribution::Normal {
            mean,
            std,
            min,
            max,
        } => {
            let mut v = mean + std * standard_normal(rng);
            if let Some(lo) = min {
                v = v.max(*lo);
            }
            if let Some(hi) = max {
                v = v.min(*hi);
            }
            v
        }
        Distribution::Choice(values) => values[rng.random_range(0..values.len())],
    }
}

/// A draw rounded to the nearest integer (counts), never negative.
pub fn draw_count(d: &Distribution, rng: &mut ChaCha8Rng) -> usize {
    draw(d, rng).round().max(0.0) as usize
}

/// An optional distribution: its draw, or `None` (and no RNG use) when absent.
pub fn draw_opt(d: &Option<Distribution>, rng: &mut ChaCha8Rng) -> Option<f64> {
    d.as_ref().map(|d| draw(d, rng))
}

/// A standard normal number (Box–Muller, cosine branch).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]: the log is finite
    let u2 = rng.random::<f64>();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::sample_rng;

    #[test]
    fn every_draw_lies_in_the_support_and_moments_match() {
        let cases = [
            Distribution::Fixed(2.5),
            Distribution::Uniform {
                min: -3.0,
                max: 7.0,
            },
            Distribution::Normal {
                mean: 1.0,
                std: 2.0,
                min: Some(-1.0),
                max: Some(4.0),
            },
            Distribution::Normal {
                mean: 10.0,
                std: 0.5,
                min: None,
                max: None,
            },
            Distribution::Choice(vec![10.0, 20.0, 40.0]),
        ];
        for d in &cases {
            let (lo, hi) = d.support();
            let mut rng = randomize_rng(3, 0);
            let draws: Vec<f64> = (0..20_000).map(|_| draw(d, &mut rng)).collect();
            assert!(draws.iter().all(|v| *v >= lo && *v <= hi), "{d:?}");
            if let Distribution::Choice(values) = d {
                for v in values {
                    let n = draws.iter().filter(|x| *x == v).count();
                    assert!((n as f64 / 20_000.0 - 1.0 / 3.0).abs() < 0.02, "{v}: {n}");
                }
            }
        }
        // Unclamped normal: mean and standard deviation within 2 % of the parameters.
        let mut rng = randomize_rng(4, 1);
        let xs: Vec<f64> = (0..50_000).map(|_| draw(&cases[3], &mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        assert!(
            (mean - 10.0).abs() < 0.01 && (std - 0.5).abs() < 0.01,
            "mean {mean} std {std}"
        );
        // Uniform: mean of U(−3, 7) is 2.
        let mut rng = randomize_rng(5, 2);
        let m = (0..50_000).map(|_| draw(&cases[1], &mut rng)).sum::<f64>() / 50_000.0;
        assert!((m - 2.0).abs() < 0.05, "uniform mean {m}");
    }

    #[test]
    fn the_randomisation_stream_is_separate_and_reproducible() {
        let mut a = randomize_rng(9, 4);
        let mut b = randomize_rng(9, 4);
        let mut camera = sample_rng(9, 4);
        let xa: Vec<u64> = (0..8).map(|_| a.random()).collect();
        let xb: Vec<u64> = (0..8).map(|_| b.random()).collect();
        let xc: Vec<u64> = (0..8).map(|_| camera.random()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        assert_eq!(draw_count(&Distribution::Fixed(2.6), &mut a), 3);
        assert_eq!(draw_count(&Distribution::Fixed(-1.0), &mut a), 0);
    }
}
