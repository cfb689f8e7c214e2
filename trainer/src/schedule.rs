//! Learning-rate schedules: the rate of every optimiser step as a function of the step number,
//! so a resumed run uses exactly the rates an uninterrupted one would.

use serde::{Deserialize, Serialize};

/// How the learning rate changes over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LrSchedule {
    /// The same rate at every step.
    #[default]
    Constant,
    /// Cosine decay from the rate to 1 % of it at the last step (no restarts).
    Cosine,
}

/// Fraction of the initial rate a cosine schedule ends at.
const COSINE_FLOOR: f64 = 0.01;

impl LrSchedule {
    /// The rate of step `step` (0-based) of a run of `total_steps` steps starting at `lr`.
    pub fn rate(self, lr: f64, step: u64, total_steps: u64) -> f64 {
        match self {
            LrSchedule::Constant => lr,
            LrSchedule::Cosine => {
                let progress = if total_steps <= 1 {
                    1.0
                } else {
                    (step as f64 / (total_steps - 1) as f64).min(1.0)
                };
                let floor = lr * COSINE_FLOOR;
                floor + 0.5 * (lr - floor) * (1.0 + (std::f64::consts::PI * progress).cos())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_starts_at_the_rate_halves_midway_and_ends_at_the_floor() {
        let s = LrSchedule::Cosine;
        assert_eq!(s.rate(1e-3, 0, 101), 1e-3);
        assert!((s.rate(1e-3, 50, 101) - (1e-5 + 0.5 * (1e-3 - 1e-5))).abs() < 1e-15);
        assert!((s.rate(1e-3, 100, 101) - 1e-5).abs() < 1e-15);
        assert!(
            (s.rate(1e-3, 500, 101) - 1e-5).abs() < 1e-15,
            "steps past the end stay at the floor"
        );
        let rates: Vec<f64> = (0..101).map(|i| s.rate(1e-3, i, 101)).collect();
        assert!(rates.windows(2).all(|w| w[1] <= w[0]), "monotone decay");
    }

    #[test]
    fn constant_is_constant_and_configs_without_the_field_read_as_constant() {
        assert_eq!(LrSchedule::Constant.rate(0.01, 7, 10), 0.01);
        assert_eq!(LrSchedule::default(), LrSchedule::Constant);
        assert_eq!(
            serde_json::from_str::<LrSchedule>("\"cosine\"").unwrap(),
            LrSchedule::Cosine
        );
    }
}
