//! Whether the network recognises its input as a pair it can answer: a learned check for
//! inputs that have no answer but pass the classical ones (a photo pair given the wrong way
//! round whose calibration hides the negative parallax, two views of different rooms that
//! match here and there by chance).
//!
//! A run's pair-check head (`pair-check.json` beside its weights) is a linear logistic head on
//! the features the interval head reads ([`crate::interval::features`]: the last hidden layer,
//! mirror-averaged, and the mirror disagreement). Its score is the log-odds that the input is
//! a pair like those the network was calibrated on. It is fitted on the run's validation
//! pairs (pairs the network did not train on) against two inputs made from each of them that
//! have no answer: the pair with its views swapped, and its view 1 with the view 2 of another
//! pair (two scenes). The steps, in order:
//! 1. Standardise every feature over all inputs ([`fit::standardisation`]).
//! 2. For each ridge of [`RIDGES`], fit on the inputs made from the even-numbered pairs and
//!    score those made from the odd ones, and the other way round: the held-out log loss
//!    picks the ridge.
//! 3. The threshold is the held-out score of the valid pairs below which [`REFUSED_SHARE`] of
//!    them fall: by construction about one pair in a hundred like the validation pairs is
//!    refused.
//! 4. The head itself is then fitted on all inputs with that ridge, and keeps that threshold.
//!
//! The log loss is convex, so Newton's method reaches its one minimum from zero weights and
//! the same pairs give the same head, byte for byte.

use serde::{Deserialize, Serialize};

use crate::interval::fit::{self, Fitted};
use crate::interval::{HeadFile, Readout};
use crate::{Error, Result};

/// The pair-check head's file in a run folder.
pub const FILE: &str = "pair-check.json";
/// The schema tag of [`FILE`].
pub const SCHEMA: &str = "parallax.pair-check/1";
/// The share of held-out valid pairs the threshold refuses: 1 %.
pub const REFUSED_SHARE: f64 = 0.01;
/// Ridges tried, per standardised feature.
pub const RIDGES: [f64; 4] = [1e-3, 1e-2, 0.1, 1.0];
/// The fewest valid pairs a head is fitted on (a 1 % quantile of fewer than 100 held-out
/// scores is the lowest one).
pub const MIN_PAIRS: usize = 100;

/// A run's pair-check head ([`FILE`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairCheckHead {
    /// [`SCHEMA`].
    pub schema: String,
    /// The log-odds that the input is a pair the network can answer.
    #[serde(flatten)]
    pub readout: Readout,
    /// Inputs scoring below this are refused.
    pub threshold: f64,
    /// What the head was fitted and calibrated on.
    pub fitted_on: PairCheckCalibration,
}

/// The inputs a head was fitted on and its held-out figures there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairCheckCalibration {
    /// Valid pairs (each also gave one swapped and one two-scenes input).
    pub pairs: usize,
    /// The ridge chosen by the held-out log loss ([`RIDGES`]).
    pub ridge: f64,
    /// The mean held-out log loss at that ridge.
    pub held_out_log_loss: f64,
    /// Held-out valid pairs refused, percent (about [`REFUSED_SHARE`] by construction).
    pub refused_valid_percent: f64,
    /// Held-out swapped inputs refused, percent.
    pub refused_swapped_percent: f64,
    /// Held-out two-scenes inputs refused, percent.
    pub refused_two_scenes_percent: f64,
}

/// A pair's score against its head's threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairScore {
    /// The log-odds that the input is a pair the network can answer.
    pub score: f64,
    /// The head's threshold: below it the input is refused.
    pub threshold: f64,
}

impl PairScore {
    /// Whether the head refuses the input (a score that is not a number is refused too).
    pub fn refused(&self) -> bool {
        self.score.is_nan() || self.score < self.threshold
    }
}

/// The inputs one fit reads: standardised features, whether each is valid, and its weight.
struct Problem<'a> {
    features: &'a [Vec<f64>],
    valid: &'a [bool],
    weights: &'a [f64],
}

/// `ln(1 + e^s) − y·s`, the log loss of log-odds `s`, computed without overflow.
fn log_loss(s: f64, valid: bool) -> f64 {
    let softplus = s.max(0.0) + (-s.abs()).exp().ln_1p();
    softplus - if valid { s } else { 0.0 }
}

/// The weighted mean log loss of `fit` on `p`, plus the ridge.
fn objective(p: &Problem, fit: &Fitted, ridge: f64) -> f64 {
    let total: f64 = p.weights.iter().sum();
    let loss: f64 = p
        .features
        .iter()
        .zip(p.valid.iter().zip(p.weights))
        .map(|(x, (&y, w))| w * log_loss(fit.linear(x), y))
        .sum::<f64>()
        / total.max(f64::MIN_POSITIVE);
    loss + ridge * fit.weights.iter().map(|w| w * w).sum::<f64>()
}

/// Minimise the objective with ridge `ridge` (Newton's method, [`fit::minimise`], from
/// zero: even odds).
fn fit_logistic(p: &Problem, ridge: f64) -> Fitted {
    let width = p.features.first().map_or(0, Vec::len);
    let start = Fitted {
        weights: vec![0.0; width],
        bias: 0.0,
    };
    fit::minimise(
        start,
        |f| objective(p, f, ridge),
        |f| derivatives(p, f, ridge),
    )
}

/// The gradient and Hessian of the objective in `(weights, bias)`, the bias last.
fn derivatives(p: &Problem, fit: &Fitted, ridge: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let width = fit.weights.len();
    let total: f64 = p.weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let mut g = vec![0.0; width + 1];
    let mut h = vec![vec![0.0; width + 1]; width + 1];
    let mut x1 = vec![0.0; width + 1];
    for (x, (&y, &w)) in p.features.iter().zip(p.valid.iter().zip(p.weights)) {
        x1[..width].copy_from_slice(x);
        x1[width] = 1.0;
        let q = 1.0 / (1.0 + (-fit.linear(x)).exp());
        let residual = w * (q - f64::from(u8::from(y))) / total;
        let curvature = w * q * (1.0 - q) / total;
        for i in 0..=width {
            g[i] += residual * x1[i];
            let ci = curvature * x1[i];
            for (hij, xj) in h[i].iter_mut().zip(&x1).take(i + 1) {
                *hij += ci * xj;
            }
        }
    }
    fit::complete(&mut g, &mut h, &fit.weights, ridge);
    // A tiny curvature on the constant keeps the system solvable when every input is
    // predicted with certainty.
    h[width][width] += 1e-12;
    (g, h)
}

/// The `share` quantile of `scores` (the lowest score at or above that share of them).
fn lower_quantile(scores: &[f64], share: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = scores.iter().copied().filter(|s| s.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let rank = (sorted.len() as f64 * share).floor() as usize;
    Some(sorted[rank.min(sorted.len() - 1)])
}

/// The three kinds of input a head is fitted on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Valid,
    Swapped,
    TwoScenes,
}

impl PairCheckHead {
    /// Fit and calibrate a head on the raw features ([`crate::interval::features`]) of valid
    /// pairs and of the swapped and two-scenes inputs made from them (`swapped[i]` and
    /// `two_scenes[i]` from `valid[i]`'s pair). At least [`MIN_PAIRS`] valid pairs.
    pub fn fit(
        valid: &[Vec<f64>],
        swapped: &[Vec<f64>],
        two_scenes: &[Vec<f64>],
        hidden_units: usize,
        mirror_disagreement: bool,
    ) -> Result<PairCheckHead> {
        let width = hidden_units + usize::from(mirror_disagreement);
        if valid.len() < MIN_PAIRS {
            return Err(Error::Invalid(format!(
                "the pair check needs at least {MIN_PAIRS} held-out pairs to fit and calibrate \
                 on, found {}",
                valid.len()
            )));
        }
        let mut raw = Vec::new();
        let mut kinds = Vec::new();
        let mut half = Vec::new();
        for (kind, set) in [
            (Kind::Valid, valid),
            (Kind::Swapped, swapped),
            (Kind::TwoScenes, two_scenes),
        ] {
            for (i, x) in set.iter().enumerate() {
                if x.len() != width {
                    return Err(Error::Invalid(format!(
                        "input {i} has {} pair-check features, expected {width}",
                        x.len()
                    )));
                }
                if x.iter().all(|v| v.is_finite()) {
                    raw.push(x.clone());
                    kinds.push(kind);
                    half.push(i % 2);
                }
            }
        }
        let (mean, spread) = fit::standardisation(&raw);
        let x: Vec<Vec<f64>> = raw
            .iter()
            .map(|f| fit::standardise(f, &mean, &spread))
            .collect();
        let is_valid: Vec<bool> = kinds.iter().map(|k| *k == Kind::Valid).collect();
        // Valid and invalid inputs weigh the same in total, the two invalid kinds half each.
        let weights: Vec<f64> = kinds
            .iter()
            .map(|k| if *k == Kind::Valid { 1.0 } else { 0.5 })
            .collect();
        let select = |h: usize| -> (Vec<Vec<f64>>, Vec<bool>, Vec<f64>, Vec<usize>) {
            let idx: Vec<usize> = (0..x.len()).filter(|&i| half[i] == h).collect();
            (
                idx.iter().map(|&i| x[i].clone()).collect(),
                idx.iter().map(|&i| is_valid[i]).collect(),
                idx.iter().map(|&i| weights[i]).collect(),
                idx,
            )
        };
        let halves = [select(0), select(1)];
        let mut best: Option<(f64, f64, Vec<f64>)> = None;
        for ridge in RIDGES {
            let mut scores = vec![f64::NAN; x.len()];
            let mut loss = 0.0;
            for (fit_on, score_on) in [(0, 1), (1, 0)] {
                let (f, v, w, _) = &halves[fit_on];
                let fitted = fit_logistic(
                    &Problem {
                        features: f,
                        valid: v,
                        weights: w,
                    },
                    ridge,
                );
                let (f, v, w, idx) = &halves[score_on];
                let held = Problem {
                    features: f,
                    valid: v,
                    weights: w,
                };
                loss += objective(&held, &fitted, 0.0) * w.iter().sum::<f64>();
                for (&i, xi) in idx.iter().zip(f) {
                    scores[i] = fitted.linear(xi);
                }
            }
            let loss = loss / weights.iter().sum::<f64>();
            if best.as_ref().is_none_or(|b| loss < b.1) {
                best = Some((ridge, loss, scores));
            }
        }
        let Some((ridge, held_out_log_loss, scores)) = best else {
            return Err(Error::Invalid(
                "the pair check has no ridge to fit with".into(),
            ));
        };
        let of = |kind: Kind| -> Vec<f64> {
            (0..x.len())
                .filter(|&i| kinds[i] == kind)
                .map(|i| scores[i])
                .collect()
        };
        let threshold = lower_quantile(&of(Kind::Valid), REFUSED_SHARE).ok_or_else(|| {
            Error::Invalid("the pair check's held-out pairs have no finite scores".into())
        })?;
        let refused = |kind: Kind| {
            let s = of(kind);
            100.0 * s.iter().filter(|&&v| v.is_nan() || v < threshold).count() as f64
                / s.len().max(1) as f64
        };
        let fitted = fit_logistic(
            &Problem {
                features: &x,
                valid: &is_valid,
                weights: &weights,
            },
            ridge,
        );
        Ok(PairCheckHead {
            schema: SCHEMA.into(),
            readout: Readout::new(hidden_units, mirror_disagreement, (mean, spread), fitted),
            threshold,
            fitted_on: PairCheckCalibration {
                pairs: of(Kind::Valid).len(),
                ridge,
                held_out_log_loss,
                refused_valid_percent: refused(Kind::Valid),
                refused_swapped_percent: refused(Kind::Swapped),
                refused_two_scenes_percent: refused(Kind::TwoScenes),
            },
        })
    }

    /// The score of raw `features`; `None` for features the head does not read (the answer
    /// of a pair alone for a head fitted on mirror-averaged answers).
    pub fn score(&self, features: &[f64]) -> Option<PairScore> {
        self.readout.reads(features).then(|| PairScore {
            score: self.readout.value(features),
            threshold: self.threshold,
        })
    }

    /// The line that reports a fitted head.
    pub fn summary(&self) -> String {
        let f = &self.fitted_on;
        format!(
            "pair check fitted on {} held-out pairs and a swapped and a two-scenes input made \
             from each (ridge {}): refuses {:.1} % of held-out pairs, {:.1} % of swapped \
             inputs, {:.1} % of two-scenes inputs",
            f.pairs,
            f.ridge,
            f.refused_valid_percent,
            f.refused_swapped_percent,
            f.refused_two_scenes_percent
        )
    }
}

impl HeadFile for PairCheckHead {
    const FILE: &'static str = FILE;
    const SCHEMA: &'static str = SCHEMA;

    fn schema(&self) -> &str {
        &self.schema
    }

    fn readout(&self) -> &Readout {
        &self.readout
    }

    fn own_problem(&self) -> Option<String> {
        (!self.threshold.is_finite())
            .then(|| format!("threshold {} is not a number", self.threshold))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::path::Path;

    /// Features of three kinds: valid inputs around (+1, +1) in features 0 and 1, swapped ones
    /// around (−1, +1), two-scenes ones around (+1, −1), each ±0.4 — the sum of the two
    /// separates valid from both; feature 2 is noise.
    fn inputs(n: usize, seed: u64) -> [Vec<Vec<f64>>; 3] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |a: f64, b: f64| -> Vec<f64> {
            vec![
                a + rng.random_range(-0.4..0.4),
                b + rng.random_range(-0.4..0.4),
                rng.random_range(-1.0..1.0),
            ]
        };
        let valid = (0..n).map(|_| draw(1.0, 1.0)).collect();
        let swapped = (0..n).map(|_| draw(-1.0, 1.0)).collect();
        let two = (0..n).map(|_| draw(1.0, -1.0)).collect();
        [valid, swapped, two]
    }

    #[test]
    fn the_head_refuses_about_one_valid_pair_in_a_hundred_and_the_others() {
        let [v, s, t] = inputs(400, 1);
        let head = PairCheckHead::fit(&v, &s, &t, 2, true).unwrap();
        let f = &head.fitted_on;
        assert!((0.0..=2.0).contains(&f.refused_valid_percent), "{f:?}");
        // Separable by features 0 and 1: every invalid input refused.
        assert!(
            f.refused_swapped_percent > 99.0 && f.refused_two_scenes_percent > 99.0,
            "{f:?}"
        );
        // On new inputs of the same kinds, too.
        let [v2, s2, t2] = inputs(400, 2);
        let refused = |set: &[Vec<f64>]| {
            set.iter()
                .filter(|x| head.score(x).unwrap().refused())
                .count()
        };
        assert!(refused(&v2) <= 12, "{} of 400 valid refused", refused(&v2));
        assert!(refused(&s2) >= 396 && refused(&t2) >= 396);
        // The noise feature weighs little beside the two that separate.
        assert!(
            head.readout.weights[2].abs() < 0.2 * head.readout.weights[0].abs(),
            "{:?}",
            head.readout.weights
        );
    }

    #[test]
    fn the_fit_is_the_same_every_time() {
        let [v, s, t] = inputs(200, 3);
        let a = PairCheckHead::fit(&v, &s, &t, 2, true).unwrap();
        let b = PairCheckHead::fit(&v, &s, &t, 2, true).unwrap();
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
    }

    #[test]
    fn too_few_pairs_or_features_of_another_width_are_refused() {
        let [v, s, t] = inputs(50, 4);
        let e = PairCheckHead::fit(&v, &s, &t, 2, true).unwrap_err();
        assert!(e.to_string().contains("at least 100"), "{e}");
        let [v, s, t] = inputs(200, 4);
        let e = PairCheckHead::fit(&v, &s, &t, 3, true).unwrap_err();
        assert!(e.to_string().contains("expected 4"), "{e}");
        let head = PairCheckHead::fit(&v, &s, &t, 2, true).unwrap();
        assert_eq!(head.score(&[0.0, 0.0]), None);
        let path = Path::new("run/pair-check.json");
        assert!(head.check(2, true, path).is_ok());
        let e = head.check(2, false, path).unwrap_err().to_string();
        assert!(e.contains("pair-check.json") && e.contains("mirror"), "{e}");
        assert!(head.check(5, true, path).is_err());
    }

    #[test]
    fn a_score_that_is_not_a_number_is_refused() {
        let s = PairScore {
            score: f64::NAN,
            threshold: -1.0,
        };
        assert!(s.refused());
        assert!(
            !PairScore {
                score: -0.5,
                threshold: -1.0
            }
            .refused()
        );
    }
}
