//! The answer's interval: how far off the network is likely to be for this input, learned.
//!
//! A run's interval head (`interval.json` beside its weights) is a linear scale head on what
//! the network's output layer reads — its last hidden layer's activations (the mean over the
//! pair and its mirror image when answers are mirror-averaged) and, for mirror-averaged runs,
//! how far the two answers disagree (`|ln a − ln a_mirror|`). It gives the scale `b` of a
//! Laplace distribution of the log error `ln(answer / truth)`, fitted by maximum likelihood
//! on pairs the network did not train on (the run's validation pairs: other rooms and draws
//! of its training recipe), and a factor `k` calibrated on them so that
//! `[answer · e^(−k·b), answer · e^(k·b)]` holds the true distance [`LEVEL`] of the time
//! ([`fit`] lists the steps). The interval is a ratio around the answer, so it scales with
//! any baseline or camera factor the answer gets.
//!
//! The network's trunk is not changed: a run's answers are the same with or without a head.
//! Calibrated on the training recipe's own scenes, the interval is honest there; how well it
//! holds elsewhere `eval` measures (`interval` in its report).

pub mod fit;
mod readout;

pub use readout::HeadFile;
pub use readout::Readout;

use serde::{Deserialize, Serialize};

use crate::metrics::relative_error;
use crate::{Error, Result};

/// The interval head's file in a run folder.
pub const FILE: &str = "interval.json";
/// The schema tag of [`FILE`].
pub const SCHEMA: &str = "parallax.interval/1";
/// The share of true distances the stated interval is to hold: 90 %.
pub const LEVEL: f64 = 0.9;
/// The widest interval stated, in log distance: a factor of 10 either way. A linear
/// log-scale grows exponentially on inputs unlike any it was fitted on; beyond this the
/// interval only says the network cannot tell, which this width says as well.
pub const MAX_LOG_HALF_WIDTH: f64 = std::f64::consts::LN_10;
/// The fewest pairs a head is fitted on: half of them calibrate the other half's fit, and a
/// 90 % quantile of fewer than 20 scores is the largest one or next to it.
pub const MIN_PAIRS: usize = 40;

/// A run's interval head ([`FILE`]): the standardisation, the linear log-scale, the
/// calibrated factor and what they were fitted on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntervalHead {
    /// [`SCHEMA`].
    pub schema: String,
    /// The share of true distances the interval is calibrated to hold.
    pub level: f64,
    /// The log-scale `s` of the Laplace scale `b = e^s`.
    #[serde(flatten)]
    pub readout: Readout,
    /// `k`: the interval's half-width in log distance is `k·b`.
    pub factor: f64,
    /// The narrowest half-width on the pairs fitted on, log distance: no input is stated more
    /// precisely than any of them was (features far outside theirs would otherwise shrink the
    /// interval towards zero).
    pub min_log_half_width: f64,
    /// What the head was fitted and calibrated on.
    pub fitted_on: Calibration,
}

/// The pairs a head was fitted on and its figures there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Pairs used (pairs whose answer is not a positive distance are left out).
    pub pairs: usize,
    /// The ridge chosen by the held-out likelihood ([`fit::RIDGES`]).
    pub ridge: f64,
    /// The mean held-out Laplace negative log-likelihood at that ridge.
    pub held_out_nll: f64,
    /// The median interval half-width over the pairs, percent of the answer (`e^(k·b) − 1`).
    pub median_half_width_percent: f64,
    /// The share of the pairs' held-out scores within the factor, percent (by construction
    /// at least the level).
    pub held_out_coverage_percent: f64,
}

/// The features of one pair, raw: its hidden activations (averaged with the mirror image's
/// when given) and, when `disagreement` is given ([`disagreement`]), that value last.
pub fn features(hidden: &[f32], mirrored: Option<&[f32]>, disagreement: Option<f64>) -> Vec<f64> {
    let mut x: Vec<f64> = match mirrored {
        Some(m) => hidden
            .iter()
            .zip(m)
            .map(|(a, b)| 0.5 * (f64::from(*a) + f64::from(*b)))
            .collect(),
        None => hidden.iter().map(|&v| f64::from(v)).collect(),
    };
    x.extend(disagreement);
    x
}

/// `|ln a − ln b|` of two answers (0 when either is not positive: no log to compare).
pub fn disagreement(a: f64, b: f64) -> f64 {
    if a > 0.0 && b > 0.0 {
        (a / b).ln().abs()
    } else {
        0.0
    }
}

impl IntervalHead {
    /// Fit and calibrate a head on raw `features` ([`features`]) and the answers' log errors
    /// `ln(answer / truth)`, pair by pair; pairs with a non-finite error are left out. At
    /// least [`MIN_PAIRS`] must remain.
    pub fn fit(
        features: &[Vec<f64>],
        errors: &[f64],
        hidden_units: usize,
        mirror_disagreement: bool,
    ) -> Result<IntervalHead> {
        let kept: Vec<usize> = (0..errors.len().min(features.len()))
            .filter(|&i| errors[i].is_finite() && features[i].iter().all(|v| v.is_finite()))
            .collect();
        let width = hidden_units + usize::from(mirror_disagreement);
        if kept.len() < MIN_PAIRS {
            return Err(Error::Invalid(format!(
                "the interval needs at least {MIN_PAIRS} held-out pairs with a positive answer \
                 to fit and calibrate on, found {}",
                kept.len()
            )));
        }
        if let Some(bad) = kept.iter().find(|&&i| features[i].len() != width) {
            return Err(Error::Invalid(format!(
                "pair {bad} has {} interval features, expected {width}",
                features[*bad].len()
            )));
        }
        let raw: Vec<Vec<f64>> = kept.iter().map(|&i| features[i].clone()).collect();
        let errors: Vec<f64> = kept.iter().map(|&i| errors[i]).collect();
        let (mean, spread) = fit::standardisation(&raw);
        let x: Vec<Vec<f64>> = raw
            .iter()
            .map(|f| fit::standardise(f, &mean, &spread))
            .collect();
        let problem = fit::Problem {
            features: &x,
            errors: &errors,
        };
        let cross = fit::cross_fit(&problem, LEVEL).ok_or_else(|| {
            Error::Invalid("the interval's held-out pairs have no finite scores".into())
        })?;
        let fitted = fit::fit(&problem, cross.ridge);
        let mut log_half_widths: Vec<f64> =
            x.iter().map(|f| cross.factor * fitted.scale(f)).collect();
        log_half_widths.sort_by(f64::total_cmp);
        let median = log_half_widths[log_half_widths.len() / 2];
        let within = cross.scores.iter().filter(|&&s| s <= cross.factor).count();
        Ok(IntervalHead {
            schema: SCHEMA.into(),
            level: LEVEL,
            readout: Readout::new(hidden_units, mirror_disagreement, (mean, spread), fitted),
            factor: cross.factor,
            min_log_half_width: log_half_widths[0],
            fitted_on: Calibration {
                pairs: errors.len(),
                ridge: cross.ridge,
                held_out_nll: cross.held_out_nll,
                median_half_width_percent: 100.0 * (median.exp() - 1.0),
                held_out_coverage_percent: 100.0 * within as f64 / errors.len() as f64,
            },
        })
    }

    /// The interval's half-width in log distance for raw `features`: `k·b`, between
    /// [`IntervalHead::min_log_half_width`] and [`MAX_LOG_HALF_WIDTH`] (the latter also for
    /// features that are not numbers).
    pub fn log_half_width(&self, features: &[f64]) -> f64 {
        let h = self.factor * self.readout.value(features).exp();
        if h <= MAX_LOG_HALF_WIDTH {
            h.max(self.min_log_half_width)
        } else {
            MAX_LOG_HALF_WIDTH
        }
    }

    /// The interval around `answer_m` for raw `features`, metres: `None` for an answer that
    /// is not a positive distance, and for features the head does not read (the answer of a
    /// pair alone for a head fitted on mirror-averaged answers).
    pub fn interval_m(&self, answer_m: f64, features: &[f64]) -> Option<[f64; 2]> {
        if !(answer_m > 0.0 && answer_m.is_finite() && self.readout.reads(features)) {
            return None;
        }
        let h = self.log_half_width(features);
        Some([answer_m * (-h).exp(), answer_m * h.exp()])
    }

    /// The line that reports a fitted head.
    pub fn summary(&self) -> String {
        let f = &self.fitted_on;
        format!(
            "{:.0} % interval fitted on {} held-out pairs (ridge {}): median half-width \
             ±{:.1} %, cross-fitted coverage {:.1} %",
            100.0 * self.level,
            f.pairs,
            f.ridge,
            f.median_half_width_percent,
            f.held_out_coverage_percent
        )
    }
}

impl HeadFile for IntervalHead {
    const FILE: &'static str = FILE;
    const SCHEMA: &'static str = SCHEMA;

    fn schema(&self) -> &str {
        &self.schema
    }

    fn readout(&self) -> &Readout {
        &self.readout
    }

    fn own_problem(&self) -> Option<String> {
        (!(self.factor.is_finite() && self.factor > 0.0))
            .then(|| format!("factor {} is not a positive number", self.factor))
    }
}

/// How often an evaluation's true distances lay inside their intervals (`eval --json` →
/// `interval`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// The level the intervals are calibrated to, percent.
    pub level_percent: f64,
    /// Pairs with an interval.
    pub pairs: usize,
    /// Share of them whose true distance lies inside, percent.
    pub covered_percent: f64,
    /// The same over the pairs answered `ok`, percent (`None` without any).
    pub covered_ok_percent: Option<f64>,
    /// The median half-width, percent of the answer (the upper end's distance above it).
    pub median_half_width_percent: f64,
    /// Among pairs off by more than 25 %, the share whose interval reached their truth,
    /// percent (`None` without any such pair).
    pub covered_when_25_percent_off: Option<f64>,
}

impl Coverage {
    /// Coverage of `intervals` (per pair, `None` where none was given) over the true
    /// distances `truths_m`, with each pair's answer and whether it was answered `ok`.
    pub fn compute(
        intervals: &[Option<[f64; 2]>],
        answers_m: &[f64],
        truths_m: &[f64],
        ok: &[bool],
    ) -> Option<Coverage> {
        let mut pairs = 0;
        let (mut covered, mut ok_pairs, mut ok_covered) = (0, 0, 0);
        let (mut far_off, mut far_covered) = (0, 0);
        let mut half_widths = Vec::new();
        for (i, interval) in intervals.iter().enumerate() {
            let Some([lo, hi]) = *interval else { continue };
            let (answer, truth) = (answers_m[i], truths_m[i]);
            let inside = lo <= truth && truth <= hi;
            pairs += 1;
            covered += usize::from(inside);
            if ok[i] {
                ok_pairs += 1;
                ok_covered += usize::from(inside);
            }
            if relative_error(&[answer], &[truth]) > 0.25 {
                far_off += 1;
                far_covered += usize::from(inside);
            }
            half_widths.push(100.0 * (hi / answer - 1.0));
        }
        if pairs == 0 {
            return None;
        }
        half_widths.sort_by(f64::total_cmp);
        let share = |n: usize, of: usize| (of > 0).then(|| 100.0 * n as f64 / of as f64);
        Some(Coverage {
            level_percent: 100.0 * LEVEL,
            pairs,
            covered_percent: 100.0 * covered as f64 / pairs as f64,
            covered_ok_percent: share(ok_covered, ok_pairs),
            median_half_width_percent: half_widths[half_widths.len() / 2],
            covered_when_25_percent_off: share(far_covered, far_off),
        })
    }

    /// The line `eval` prints.
    pub fn line(&self) -> String {
        let ok = self
            .covered_ok_percent
            .map_or(String::new(), |c| format!(" ({c:.1} % of the ok ones)"));
        format!(
            "{:.0} % interval: holds the true distance for {:.1} % of {} pairs{ok}; median \
             half-width ±{:.1} %",
            self.level_percent, self.covered_percent, self.pairs, self.median_half_width_percent
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::RunDir;
    use std::path::Path;

    fn head_on(features: &[Vec<f64>], errors: &[f64]) -> IntervalHead {
        IntervalHead::fit(features, errors, features[0].len() - 1, true).unwrap()
    }

    /// Pairs whose error grows with their first feature: `±0.01·(1 + 4·x₀)`, alternating.
    fn spread_with_first_feature(n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let features: Vec<Vec<f64>> = (0..n)
            .map(|i| vec![(i % 10) as f64 / 10.0, ((i * 7) % 13) as f64, 0.0])
            .collect();
        let errors = features
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let size = 0.01 * (1.0 + 4.0 * f[0]) * (0.2 + (i % 7) as f64 / 5.0);
                if i % 2 == 0 { size } else { -size }
            })
            .collect();
        (features, errors)
    }

    #[test]
    fn intervals_widen_where_the_errors_were_larger() {
        let (features, errors) = spread_with_first_feature(400);
        let head = head_on(&features, &errors);
        assert_eq!(head.schema, SCHEMA);
        let narrow = head.interval_m(5.0, &[0.0, 6.0, 0.0]).unwrap();
        let wide = head.interval_m(5.0, &[0.9, 6.0, 0.0]).unwrap();
        assert!(
            wide[1] - wide[0] > 2.5 * (narrow[1] - narrow[0]),
            "{narrow:?} {wide:?}"
        );
        // A ratio around the answer: low·high = answer².
        assert!((narrow[0] * narrow[1] - 25.0).abs() < 1e-9);
        assert!(head.fitted_on.held_out_coverage_percent >= 90.0);
        assert_eq!(head.interval_m(-1.0, &[0.0, 6.0, 0.0]), None);
        assert_eq!(head.interval_m(f64::NAN, &[0.0, 6.0, 0.0]), None);
        // Without the mirror disagreement the head fitted with it has nothing to say.
        assert_eq!(head.interval_m(5.0, &[0.0, 6.0]), None);
        // Far outside the fitted features the interval stops at a factor of 10 either way.
        let capped = head.interval_m(5.0, &[1e6, 6.0, 0.0]).unwrap();
        assert!((capped[1] - 50.0).abs() < 1e-9 && (capped[0] - 0.5).abs() < 1e-9);
        let unknown = head.interval_m(5.0, &[f64::NAN, 6.0, 0.0]).unwrap();
        assert!((unknown[1] - 50.0).abs() < 1e-9);
        // ... and never narrows below the narrowest it was fitted with.
        let floor = head.interval_m(5.0, &[-1e6, 6.0, 0.0]).unwrap();
        assert!((floor[1] / 5.0).ln() >= head.min_log_half_width - 1e-12);
        assert!((floor[1] / 5.0).ln() > 1e-3, "{floor:?}");
    }

    #[test]
    fn too_few_pairs_or_bad_widths_are_refused() {
        let (features, errors) = spread_with_first_feature(39);
        let e = IntervalHead::fit(&features, &errors, 2, true).unwrap_err();
        assert!(e.to_string().contains("at least 40"), "{e}");
        let (features, mut errors) = spread_with_first_feature(45);
        errors[0] = f64::NAN;
        errors[1] = f64::NEG_INFINITY;
        // 43 finite pairs remain: enough.
        assert_eq!(head_on(&features, &errors).fitted_on.pairs, 43);
        let e = IntervalHead::fit(&features, &errors, 5, true).unwrap_err();
        assert!(e.to_string().contains("expected 6"), "{e}");
    }

    #[test]
    fn a_head_for_another_network_is_refused_naming_its_file() {
        let (features, errors) = spread_with_first_feature(100);
        let head = head_on(&features, &errors);
        let path = Path::new("run/interval.json");
        assert!(head.check(2, true, path).is_ok());
        let e = head.check(128, true, path).unwrap_err().to_string();
        assert!(e.contains("run/interval.json") && e.contains("128"), "{e}");
        let e = head.check(2, false, path).unwrap_err().to_string();
        assert!(e.contains("--no-mirror-average"), "{e}");
        let mut bad = head.clone();
        bad.factor = f64::NAN;
        assert!(bad.check(2, true, path).is_err());
    }

    #[test]
    fn the_head_survives_its_file() {
        let (features, errors) = spread_with_first_feature(100);
        let head = head_on(&features, &errors);
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        assert_eq!(IntervalHead::load(&run).unwrap(), None);
        head.save(&run).unwrap();
        assert_eq!(IntervalHead::load(&run).unwrap(), Some(head));
    }

    #[test]
    fn coverage_counts_truths_inside_and_the_far_misses() {
        let intervals = [Some([1.8, 2.2]), Some([2.7, 3.3]), None, Some([3.6, 4.4])];
        let answers = [2.0, 3.0, 9.0, 4.0];
        let truths = [2.1, 3.5, 1.0, 6.0];
        let ok = [true, true, true, false];
        let c = Coverage::compute(&intervals, &answers, &truths, &ok).unwrap();
        assert_eq!(c.pairs, 3);
        assert!((c.covered_percent - 100.0 / 3.0).abs() < 1e-9);
        assert_eq!(c.covered_ok_percent, Some(50.0));
        // Only the last pair is more than 25 % off (4 for 6), and its interval missed.
        assert_eq!(c.covered_when_25_percent_off, Some(0.0));
        assert!((c.median_half_width_percent - 10.0).abs() < 1e-9);
        assert_eq!(Coverage::compute(&[None], &[1.0], &[1.0], &[true]), None);
    }

    #[test]
    fn mirror_features_average_and_append_the_disagreement() {
        let x = features(&[1.0, 3.0], Some(&[3.0, 5.0]), Some(disagreement(2.0, 1.0)));
        assert_eq!(x[..2], [2.0, 4.0]);
        assert!((x[2] - 2f64.ln()).abs() < 1e-12);
        assert_eq!(features(&[1.0], None, None), vec![1.0]);
        assert_eq!(disagreement(-1.0, 2.0), 0.0);
    }
}
