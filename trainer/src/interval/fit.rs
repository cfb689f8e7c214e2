//! Fitting the scale head: the Laplace likelihood of held-out errors, maximised by Newton's
//! method, its ridge chosen and its coverage calibrated by cross-fitting.
//!
//! The steps, in order:
//! 1. Standardise every feature (mean 0, spread 1 over the pairs; a constant feature keeps
//!    scale 1 and so cannot move the answer).
//! 2. For each ridge of [`RIDGES`], fit on the even-numbered pairs and score the odd ones, and
//!    the other way round: the held-out negative log-likelihood picks the ridge.
//! 3. The held-out scores `|r| / b` of that ridge give the factor `k` that makes
//!    `[−k·b, k·b]` hold the asked share of them (split-conformal calibration).
//! 4. The head itself is then fitted on all pairs with that ridge, and keeps that `k`.
//!
//! The objective `mean(|r|·e^(−s) + s) + ridge·|w|²` with `s = w·x + c` is the Laplace negative
//! log-likelihood of the errors `r` with scale `b = e^s` (constants dropped). It is convex in
//! `(w, c)`, so Newton's method from any start reaches the one minimum, and the fit is
//! deterministic: the same pairs give the same head, byte for byte.

/// Ridges tried, per standardised feature (the mean objective is per pair, so these do not
/// grow with the number of pairs).
pub const RIDGES: [f64; 8] = [1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0];
/// Errors below this (a tenth of a per mille in log distance) count as this: an exact answer
/// must not make its pair's term push the scale to zero.
const FLOOR: f64 = 1e-4;
/// Newton iterations at most ([`minimise`]); the objectives are smooth and convex, 20–30
/// usually suffice.
const MAX_ITERATIONS: usize = 100;

/// Standardised features and their errors: what one fit reads.
pub struct Problem<'a> {
    /// Per pair the standardised features.
    pub features: &'a [Vec<f64>],
    /// Per pair the log error `ln(answer / truth)`.
    pub errors: &'a [f64],
}

/// A fitted linear log-scale: `s = weights · x + bias`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// One weight per standardised feature.
    pub weights: Vec<f64>,
    /// The constant.
    pub bias: f64,
}

impl Fitted {
    /// `s = weights · x + bias` for standardised features `x`.
    pub fn linear(&self, x: &[f64]) -> f64 {
        self.bias + self.weights.iter().zip(x).map(|(w, v)| w * v).sum::<f64>()
    }

    /// The Laplace scale `b = e^s` for standardised features `x`.
    pub fn scale(&self, x: &[f64]) -> f64 {
        self.linear(x).exp()
    }
}

/// Feature means and spreads over the pairs (a spread of 0 becomes 1).
pub fn standardisation(features: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = features.len().max(1) as f64;
    let width = features.first().map_or(0, Vec::len);
    let mut mean = vec![0.0; width];
    for f in features {
        mean.iter_mut().zip(f).for_each(|(m, v)| *m += v / n);
    }
    let mut spread = vec![0.0; width];
    for f in features {
        spread
            .iter_mut()
            .zip(f.iter().zip(&mean))
            .for_each(|(s, (v, m))| *s += (v - m) * (v - m) / n);
    }
    let spread = spread
        .into_iter()
        .map(|v| if v > 1e-24 { v.sqrt() } else { 1.0 })
        .collect();
    (mean, spread)
}

/// `(x − mean) / spread`, feature by feature.
pub fn standardise(x: &[f64], mean: &[f64], spread: &[f64]) -> Vec<f64> {
    x.iter()
        .zip(mean.iter().zip(spread))
        .map(|(v, (m, s))| (v - m) / s)
        .collect()
}

/// The mean objective (negative log-likelihood plus the ridge) of `fit` on `p`.
fn objective(p: &Problem, fit: &Fitted, ridge: f64) -> f64 {
    let n = p.errors.len().max(1) as f64;
    let nll: f64 = p
        .features
        .iter()
        .zip(p.errors)
        .map(|(x, r)| {
            let b = fit.scale(x);
            r.abs().max(FLOOR) / b + b.ln()
        })
        .sum::<f64>()
        / n;
    nll + ridge * fit.weights.iter().map(|w| w * w).sum::<f64>()
}

/// The mean held-out negative log-likelihood of `fit` on `p` (without the ridge).
pub fn held_out_nll(p: &Problem, fit: &Fitted) -> f64 {
    objective(p, fit, 0.0)
}

/// Maximise the Laplace likelihood of `p`'s errors with ridge `ridge` (Newton's method with
/// a backtracking line search, from the best constant scale).
pub fn fit(p: &Problem, ridge: f64) -> Fitted {
    let width = p.features.first().map_or(0, Vec::len);
    let n = p.errors.len().max(1) as f64;
    let mean_abs = p.errors.iter().map(|r| r.abs().max(FLOOR)).sum::<f64>() / n;
    let start = Fitted {
        weights: vec![0.0; width],
        bias: mean_abs.ln(),
    };
    minimise(
        start,
        |f| objective(p, f, ridge),
        |f| derivatives(p, f, ridge),
    )
}

/// Newton's method with a backtracking line search from `start`, for a smooth convex
/// `objective` of a linear model's weights and bias; `derivatives` gives its gradient and
/// Hessian in `(weights, bias)`, the bias last.
pub(crate) fn minimise(
    start: Fitted,
    objective: impl Fn(&Fitted) -> f64,
    derivatives: impl Fn(&Fitted) -> (Vec<f64>, Vec<Vec<f64>>),
) -> Fitted {
    let width = start.weights.len();
    let mut current = start;
    let mut value = objective(&current);
    for _ in 0..MAX_ITERATIONS {
        let (gradient, hessian) = derivatives(&current);
        let Some(step) = solve(hessian, &gradient) else {
            break;
        };
        let mut t = 1.0;
        let mut improved = None;
        while t > 1e-8 {
            let trial = Fitted {
                weights: current
                    .weights
                    .iter()
                    .zip(&step)
                    .map(|(w, d)| w - t * d)
                    .collect(),
                bias: current.bias - t * step[width],
            };
            let v = objective(&trial);
            if v.is_finite() && v <= value {
                improved = Some((trial, v));
                break;
            }
            t *= 0.5;
        }
        let Some((next, v)) = improved else { break };
        let change = value - v;
        (current, value) = (next, v);
        if change <= 1e-13 * value.abs().max(1.0) {
            break;
        }
    }
    current
}

/// The gradient and Hessian of the objective in `(weights, bias)`, the bias last.
fn derivatives(p: &Problem, fit: &Fitted, ridge: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let width = fit.weights.len();
    let n = p.errors.len().max(1) as f64;
    let mut g = vec![0.0; width + 1];
    let mut h = vec![vec![0.0; width + 1]; width + 1];
    let mut x1 = vec![0.0; width + 1];
    for (x, r) in p.features.iter().zip(p.errors) {
        x1[..width].copy_from_slice(x);
        x1[width] = 1.0;
        // d/ds (|r|·e^(−s) + s) = 1 − q and d²/ds² = q, with q = |r|·e^(−s).
        let q = r.abs().max(FLOOR) / fit.scale(x);
        for i in 0..=width {
            g[i] += (1.0 - q) * x1[i] / n;
            let qi = q * x1[i] / n;
            for (hij, xj) in h[i].iter_mut().zip(&x1).take(i + 1) {
                *hij += qi * xj;
            }
        }
    }
    complete(&mut g, &mut h, &fit.weights, ridge);
    (g, h)
}

/// Finish a gradient and Hessian summed over pairs: mirror the Hessian's lower triangle (the
/// only one summed) and add the ridge `ridge·|weights|²` (not on the bias, which comes last).
pub(crate) fn complete(g: &mut [f64], h: &mut [Vec<f64>], weights: &[f64], ridge: f64) {
    for i in 1..h.len() {
        let (upper, lower) = h.split_at_mut(i);
        for (row, &value) in upper.iter_mut().zip(&lower[0][..i]) {
            row[i] = value;
        }
    }
    for (i, w) in weights.iter().enumerate() {
        g[i] += 2.0 * ridge * w;
        h[i][i] += 2.0 * ridge;
    }
}

/// Solve `a · x = b` for a symmetric positive definite `a` (Cholesky); `None` when `a` is not.
fn solve(mut a: Vec<Vec<f64>>, b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    for j in 0..n {
        let d = a[j][j] - (0..j).map(|k| a[j][k] * a[j][k]).sum::<f64>();
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        a[j][j] = d.sqrt();
        for i in j + 1..n {
            let s = a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>();
            a[i][j] = s / a[j][j];
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = (b[i] - (0..i).map(|k| a[i][k] * y[k]).sum::<f64>()) / a[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| a[k][i] * x[k]).sum::<f64>()) / a[i][i];
    }
    Some(x)
}

/// The smallest `k` with at least `level` of `scores` at or below it, counting one more
/// score than there are (the split-conformal quantile: a new pair exchangeable with these is
/// covered with probability at least `level`).
pub fn conformal_quantile(scores: &[f64], level: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = scores.iter().copied().filter(|s| s.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let rank = ((sorted.len() + 1) as f64 * level).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// The result of cross-fitting: the chosen ridge, the calibrated factor and the held-out
/// figures behind them.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossFit {
    /// The ridge with the least held-out negative log-likelihood.
    pub ridge: f64,
    /// Its mean held-out negative log-likelihood.
    pub held_out_nll: f64,
    /// The factor on the Laplace scale that holds `level` of the held-out errors.
    pub factor: f64,
    /// Every pair's held-out score `|r| / b`, in pair order.
    pub scores: Vec<f64>,
}

/// Steps 2 and 3 of the module: the ridge and the factor from fits on one half scored on the
/// other. `None` with fewer than two pairs in either half.
pub fn cross_fit(p: &Problem, level: f64) -> Option<CrossFit> {
    let halves: [Vec<usize>; 2] = [0, 1].map(|h| (h..p.errors.len()).step_by(2).collect());
    if halves.iter().any(|h| h.len() < 2) {
        return None;
    }
    let part = |idx: &[usize]| -> (Vec<Vec<f64>>, Vec<f64>) {
        (
            idx.iter().map(|&i| p.features[i].clone()).collect(),
            idx.iter().map(|&i| p.errors[i]).collect(),
        )
    };
    let parts = [part(&halves[0]), part(&halves[1])];
    let mut best: Option<CrossFit> = None;
    for ridge in RIDGES {
        let mut scores = vec![0.0; p.errors.len()];
        let mut nll = 0.0;
        for (fit_on, score_on) in [(0, 1), (1, 0)] {
            let fitted = fit(
                &Problem {
                    features: &parts[fit_on].0,
                    errors: &parts[fit_on].1,
                },
                ridge,
            );
            let held = Problem {
                features: &parts[score_on].0,
                errors: &parts[score_on].1,
            };
            nll += held_out_nll(&held, &fitted) * held.errors.len() as f64;
            for (&i, (x, r)) in halves[score_on]
                .iter()
                .zip(held.features.iter().zip(held.errors))
            {
                scores[i] = r.abs() / fitted.scale(x);
            }
        }
        let nll = nll / p.errors.len() as f64;
        if best.as_ref().is_none_or(|b| nll < b.held_out_nll) {
            let factor = conformal_quantile(&scores, level)?;
            best = Some(CrossFit {
                ridge,
                held_out_nll: nll,
                factor,
                scores,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Laplace errors whose log-scale is `0.8·x₀ − 0.4·x₁ − 3`; `x₂` is noise.
    fn synthetic(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut features = Vec::new();
        let mut errors = Vec::new();
        for _ in 0..n {
            let x: Vec<f64> = (0..3).map(|_| rng.random_range(-1.5..1.5)).collect();
            let b = (0.8 * x[0] - 0.4 * x[1] - 3.0f64).exp();
            // A Laplace draw: an exponential with a random sign.
            let u: f64 = rng.random_range(1e-12..1.0);
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            errors.push(sign * -b * u.ln());
            features.push(x);
        }
        (features, errors)
    }

    #[test]
    fn the_fit_recovers_the_scale_that_made_the_errors() {
        let (features, errors) = synthetic(4000, 1);
        let p = Problem {
            features: &features,
            errors: &errors,
        };
        let f = fit(&p, 1e-4);
        let want = [0.8, -0.4, 0.0];
        for (w, t) in f.weights.iter().zip(want) {
            assert!(
                (w - t).abs() < 0.06,
                "weights {:?}, want {want:?}",
                f.weights
            );
        }
        assert!((f.bias + 3.0).abs() < 0.05, "bias {}", f.bias);
        // The fit is a minimum: nudging any parameter raises the objective.
        let base = objective(&p, &f, 1e-4);
        for i in 0..3 {
            for d in [-0.01, 0.01] {
                let mut g = f.clone();
                g.weights[i] += d;
                assert!(objective(&p, &g, 1e-4) > base);
            }
        }
    }

    #[test]
    fn a_larger_ridge_shrinks_the_weights() {
        let (features, errors) = synthetic(500, 2);
        let p = Problem {
            features: &features,
            errors: &errors,
        };
        let norm = |f: &Fitted| f.weights.iter().map(|w| w * w).sum::<f64>();
        assert!(norm(&fit(&p, 1.0)) < 0.5 * norm(&fit(&p, 1e-3)));
    }

    #[test]
    fn the_cross_fitted_factor_covers_new_pairs_at_its_level() {
        let (features, errors) = synthetic(1200, 3);
        let p = Problem {
            features: &features,
            errors: &errors,
        };
        let c = cross_fit(&p, 0.9).unwrap();
        assert!(RIDGES.contains(&c.ridge));
        // For a Laplace error the 90 % half-width is ln 10 scales.
        assert!(
            (c.factor - 10f64.ln()).abs() < 0.3,
            "factor {} against ln 10",
            c.factor
        );
        let head = fit(&p, c.ridge);
        let (new_x, new_r) = synthetic(4000, 4);
        let covered = new_x
            .iter()
            .zip(&new_r)
            .filter(|(x, r)| r.abs() <= c.factor * head.scale(x))
            .count() as f64
            / new_r.len() as f64;
        assert!((0.87..=0.93).contains(&covered), "coverage {covered}");
        // A constant scale (the features ignored) needs a wider interval for the same share.
        let constant = Fitted {
            weights: vec![0.0; 3],
            bias: head.bias,
        };
        let widths = |f: &Fitted, k: f64| new_x.iter().map(|x| k * f.scale(x)).sum::<f64>();
        let k_const = conformal_quantile(
            &errors
                .iter()
                .zip(&features)
                .map(|(r, x)| r.abs() / constant.scale(x))
                .collect::<Vec<_>>(),
            0.9,
        )
        .unwrap();
        assert!(widths(&head, c.factor) < widths(&constant, k_const));
    }

    #[test]
    fn the_fit_is_the_same_every_time() {
        let (features, errors) = synthetic(300, 5);
        let p = Problem {
            features: &features,
            errors: &errors,
        };
        assert_eq!(fit(&p, 1e-2), fit(&p, 1e-2));
        assert_eq!(cross_fit(&p, 0.9), cross_fit(&p, 0.9));
    }

    #[test]
    fn the_conformal_quantile_counts_one_more_score() {
        let scores: Vec<f64> = (1..=9).map(f64::from).collect();
        // (9 + 1)·0.9 = 9: the largest of nine.
        assert_eq!(conformal_quantile(&scores, 0.9), Some(9.0));
        assert_eq!(conformal_quantile(&scores, 0.5), Some(5.0));
        assert_eq!(conformal_quantile(&[f64::NAN], 0.9), None);
        assert_eq!(
            cross_fit(
                &Problem {
                    features: &[],
                    errors: &[]
                },
                0.9
            ),
            None
        );
    }

    #[test]
    fn standardised_features_have_mean_zero_and_spread_one() {
        let features = vec![vec![1.0, 5.0], vec![3.0, 5.0], vec![5.0, 5.0]];
        let (m, s) = standardisation(&features);
        assert_eq!(m, vec![3.0, 5.0]);
        assert!((s[0] - (8.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s[1], 1.0, "a constant feature keeps scale 1");
        assert_eq!(standardise(&[3.0, 5.0], &m, &s), vec![0.0, 0.0]);
    }
}
