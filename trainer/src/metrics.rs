//! Error statistics in metres: the thesis's Table 5.1 (average, minimum and maximum absolute
//! error per axis or for the distance) plus MAPE, MAE and RMSE.

use serde::{Deserialize, Serialize};

use crate::target::Target;

/// Average, minimum and maximum absolute error, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Mean absolute error.
    pub avg: f64,
    /// Smallest absolute error.
    pub min: f64,
    /// Largest absolute error.
    pub max: f64,
}

/// Per-axis statistics for x, y, z targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerAxis {
    /// x.
    pub x: ErrorStats,
    /// y.
    pub y: ErrorStats,
    /// z.
    pub z: ErrorStats,
}

/// The evaluation of predictions against truths (also read back from `parallax eval --json`,
/// whose top level holds these fields).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Samples evaluated.
    pub count: usize,
    /// Mean absolute percentage error: `100 · mean(|p − t| / |t|)` for distances,
    /// `100 · mean(‖p − t‖ / ‖t‖)` for x, y, z (relative to the distance).
    pub mape_percent: f64,
    /// Mean absolute error over all predicted values, metres.
    pub mae_m: f64,
    /// Root mean squared error over all predicted values, metres.
    pub rmse_m: f64,
    /// Per-axis statistics (x, y, z targets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub per_axis: Option<PerAxis>,
    /// Distance statistics (distance target).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<ErrorStats>,
    /// Camera-axes runs evaluated on labelled pairs: the per-axis errors again in world axes
    /// (each prediction turned with camera 2's known orientation), comparable with the
    /// thesis's x, y, z.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub per_axis_world: Option<PerAxis>,
}

/// Average, minimum and maximum absolute error of each of three axes.
pub fn per_axis(preds: &[Vec<f64>], truths: &[Vec<f64>]) -> PerAxis {
    let axis = |k: usize| {
        stats(
            preds
                .iter()
                .zip(truths)
                .map(move |(p, t)| (p[k] - t[k]).abs()),
        )
    };
    PerAxis {
        x: axis(0),
        y: axis(1),
        z: axis(2),
    }
}

fn stats(errors: impl Iterator<Item = f64> + Clone) -> ErrorStats {
    let n = errors.clone().count().max(1) as f64;
    ErrorStats {
        avg: errors.clone().sum::<f64>() / n,
        min: errors.clone().fold(f64::INFINITY, f64::min),
        max: errors.fold(0.0, f64::max),
    }
}

/// Relative error of one sample (see [`Report::mape_percent`]); truths below 1 mm count as 1 mm.
pub fn relative_error(pred: &[f64], truth: &[f64]) -> f64 {
    let err: f64 = pred
        .iter()
        .zip(truth)
        .map(|(p, t)| (p - t).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = truth.iter().map(|t| t * t).sum::<f64>().sqrt();
    err / norm.max(1e-3)
}

impl Report {
    /// The thesis's Table 5.1 "average": the mean over x, y, z of the average absolute error in
    /// world axes (for distance runs, the average distance error; else the MAE).
    pub fn average_error_m(&self) -> f64 {
        match (&self.per_axis_world, &self.per_axis, &self.distance) {
            (Some(a), _, _) | (None, Some(a), _) => (a.x.avg + a.y.avg + a.z.avg) / 3.0,
            (None, None, Some(d)) => d.avg,
            (None, None, None) => self.mae_m,
        }
    }
    /// Compare `preds` with `truths` (one row of metres per sample).
    pub fn compute(target: Target, preds: &[Vec<f64>], truths: &[Vec<f64>]) -> Report {
        let count = preds.len().min(truths.len());
        let rows = || preds.iter().zip(truths).take(count);
        let abs = rows().flat_map(|(p, t)| p.iter().zip(t).map(|(a, b)| (a - b).abs()));
        let values = abs.clone().count().max(1) as f64;
        let mae_m = abs.clone().sum::<f64>() / values;
        let rmse_m = (abs.map(|e| e * e).sum::<f64>() / values).sqrt();
        let mape_percent =
            100.0 * rows().map(|(p, t)| relative_error(p, t)).sum::<f64>() / count.max(1) as f64;
        let (preds, truths) = (&preds[..count], &truths[..count]);
        let (per_axis, distance) = match target {
            Target::Distance | Target::Disparity => (
                None,
                Some(stats(
                    preds.iter().zip(truths).map(|(p, t)| (p[0] - t[0]).abs()),
                )),
            ),
            Target::XyzWorld | Target::XyzCamera => (Some(per_axis(preds, truths)), None),
        };
        Report {
            count,
            mape_percent,
            mae_m,
            rmse_m,
            per_axis,
            distance,
            per_axis_world: None,
        }
    }

    /// The thesis's Table 5.1 as text.
    pub fn table(&self) -> String {
        let mut s = format!(
            "pairs evaluated: {}\n\n                    error (m)\n",
            self.count
        );
        let row = |s: &mut String, kind: &str, name: &str, v: f64| {
            s.push_str(&format!("{kind:<14}{name:<9}{v:>9.3}\n"));
        };
        if let Some(a) = &self.per_axis {
            let axes = [("x", a.x), ("y", a.y), ("z", a.z)];
            for (kind, pick) in [
                (
                    "average",
                    (|e: &ErrorStats| e.avg) as fn(&ErrorStats) -> f64,
                ),
                ("minimum", |e: &ErrorStats| e.min),
                ("maximum", |e: &ErrorStats| e.max),
            ] {
                for (i, (name, e)) in axes.iter().enumerate() {
                    row(&mut s, if i == 0 { kind } else { "" }, name, pick(e));
                }
                if kind == "average" {
                    row(
                        &mut s,
                        "",
                        "mean",
                        axes.iter().map(|(_, e)| e.avg).sum::<f64>() / 3.0,
                    );
                }
            }
        }
        if let Some(a) = &self.per_axis_world {
            s.push_str("\nin world axes (camera-2 predictions turned by its known orientation)\n");
            for (name, e) in [("x", a.x), ("y", a.y), ("z", a.z)] {
                s.push_str(&format!(
                    "{:<14}{name:<9}{:>9.3}   min {:.3}   max {:.3}\n",
                    if name == "x" { "average" } else { "" },
                    e.avg,
                    e.min,
                    e.max
                ));
            }
            row(&mut s, "", "mean", (a.x.avg + a.y.avg + a.z.avg) / 3.0);
        }
        if let Some(d) = &self.distance {
            row(&mut s, "average", "distance", d.avg);
            row(&mut s, "minimum", "distance", d.min);
            row(&mut s, "maximum", "distance", d.max);
        }
        s.push_str(&format!(
            "\nMAPE {:.2} %   MAE {:.4} m   RMSE {:.4} m\n",
            self.mape_percent, self.mae_m, self.rmse_m
        ));
        s
    }
}

/// Errors of the predictions whose true distance lies in one band.
#[derive(Debug, Clone, PartialEq)]
pub struct BandErrors {
    /// Pairs in the band.
    pub count: usize,
    /// Mean absolute percentage error (NaN for an empty band, never a misleading 0).
    pub mape_percent: f64,
    /// Mean absolute error, metres (NaN for an empty band).
    pub mae_m: f64,
    /// Largest absolute error, metres (NaN for an empty band).
    pub max_error_m: f64,
}

/// Split (true, predicted) distances into bands by true distance — `lower_bounds` ascending,
/// band *k* from `lower_bounds[k]` up to the next bound, the last open — and summarise each.
pub fn band_errors(points: &[(f64, f64)], lower_bounds: &[f64]) -> Vec<BandErrors> {
    (0..lower_bounds.len())
        .map(|b| {
            let lo = lower_bounds[b];
            let hi = lower_bounds.get(b + 1).copied().unwrap_or(f64::INFINITY);
            let errors: Vec<(f64, f64)> = points
                .iter()
                .filter(|(t, _)| *t >= lo && *t < hi)
                .map(|&(t, p)| ((p - t).abs(), t))
                .collect();
            let n = errors.len();
            let mean = |f: &dyn Fn(&(f64, f64)) -> f64| {
                if n == 0 {
                    f64::NAN
                } else {
                    errors.iter().map(f).sum::<f64>() / n as f64
                }
            };
            BandErrors {
                count: n,
                mape_percent: mean(&|(e, t)| 100.0 * e / t),
                mae_m: mean(&|(e, _)| *e),
                max_error_m: errors.iter().map(|(e, _)| *e).fold(f64::NAN, f64::max),
            }
        })
        .collect()
}

/// The 95 % interval of a MAPE from its pairs' (true, predicted) distances: the mean relative
/// error ± 1.96 standard errors, percent. Why: another test set drawn from the same family
/// moves the MAPE by about this much, a few pairs far off making most of the difference.
/// `None` for fewer than two pairs.
pub fn mape_interval(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let errors: Vec<f64> = points
        .iter()
        .map(|&(t, p)| 100.0 * (p - t).abs() / t)
        .collect();
    let mean = errors.iter().sum::<f64>() / n as f64;
    let variance = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = 1.96 * (variance / n as f64).sqrt();
    Some((mean - half, mean + half))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_xyz_example() {
        let truths = vec![vec![1.0, 2.0, 2.0], vec![3.0, 0.0, 4.0]];
        let preds = vec![vec![1.5, 2.0, 1.0], vec![3.0, -1.0, 4.0]];
        let r = Report::compute(Target::XyzWorld, &preds, &truths);
        // |errors| x: .5, 0; y: 0, 1; z: 1, 0.
        let a = r.per_axis.unwrap();
        assert_eq!((a.x.avg, a.x.min, a.x.max), (0.25, 0.0, 0.5));
        assert_eq!((a.y.avg, a.y.min, a.y.max), (0.5, 0.0, 1.0));
        assert_eq!((a.z.avg, a.z.min, a.z.max), (0.5, 0.0, 1.0));
        assert!((r.mae_m - 2.5 / 6.0).abs() < 1e-12);
        assert!((r.rmse_m - (2.25f64 / 6.0).sqrt()).abs() < 1e-12);
        // ‖e‖/‖t‖: √1.25 / 3 and 1 / 5.
        let mape = 100.0 * ((1.25f64).sqrt() / 3.0 + 0.2) / 2.0;
        assert!((r.mape_percent - mape).abs() < 1e-9);
        assert!(r.distance.is_none());
    }

    #[test]
    fn hand_computed_distance_example() {
        let r = Report::compute(
            Target::Distance,
            &[vec![2.2], vec![3.0], vec![3.5]],
            &[vec![2.0], vec![4.0], vec![3.5]],
        );
        let d = r.distance.unwrap();
        assert!((d.avg - 0.4).abs() < 1e-12 && (d.max - 1.0).abs() < 1e-12 && d.min == 0.0);
        assert!((r.mape_percent - 100.0 * (0.1 + 0.25) / 3.0).abs() < 1e-9);
        assert!((r.rmse_m - ((0.04 + 1.0) / 3.0f64).sqrt()).abs() < 1e-9);
        let json = serde_json::to_value(&r).unwrap();
        assert!(json.get("per_axis").is_none() && json["distance"]["max"].is_number());
    }

    #[test]
    fn bands_split_by_true_distance_and_summarise() {
        // (true, predicted): two near pairs, one middle, one far with a 1 m error.
        let points = [(1.0, 1.1), (1.5, 1.2), (3.0, 3.0), (8.0, 9.0)];
        let b = band_errors(&points, &[0.0, 2.0, 4.0]);
        assert_eq!(b.len(), 3);
        assert_eq!(b[0].count, 2);
        assert!((b[0].mae_m - 0.2).abs() < 1e-12, "{:?}", b[0]);
        assert!((b[0].mape_percent - 15.0).abs() < 1e-9, "(10 % + 20 %) / 2");
        assert!((b[0].max_error_m - 0.3).abs() < 1e-12);
        assert_eq!((b[1].count, b[1].mae_m), (1, 0.0));
        assert!((b[2].mape_percent - 12.5).abs() < 1e-12);
        assert_eq!(b[2].max_error_m, 1.0);
    }

    #[test]
    fn an_empty_band_reports_no_numbers_instead_of_zeros() {
        let b = band_errors(&[(3.0, 3.5)], &[0.0, 2.0, 4.0]);
        assert_eq!(b[0].count, 0);
        assert!(b[0].mape_percent.is_nan() && b[0].max_error_m.is_nan());
    }

    #[test]
    fn the_mape_interval_is_two_standard_errors_wide_each_side() {
        // Relative errors 0 %, 2 %, 4 %: mean 2, sample standard deviation 2.
        let points = [(1.0, 1.0), (2.0, 2.04), (5.0, 4.8)];
        let (lo, hi) = mape_interval(&points).unwrap();
        let half = 1.96 * 2.0 / 3f64.sqrt();
        assert!((lo - (2.0 - half)).abs() < 1e-9 && (hi - (2.0 + half)).abs() < 1e-9);
        assert_eq!(mape_interval(&points[..1]), None);
    }

    #[test]
    fn a_report_reads_back_from_its_json_and_gives_the_thesis_average() {
        let json = r#"{"count":4,"mape_percent":12.5,"mae_m":0.3,"rmse_m":0.4,"warnings":[],
            "per_axis":{"x":{"avg":0.3,"min":0.1,"max":0.6},"y":{"avg":0.2,"min":0.0,"max":0.3},
                        "z":{"avg":0.4,"min":0.2,"max":0.9}}}"#;
        let r: Report = serde_json::from_str(json).unwrap();
        assert_eq!((r.count, r.distance, r.per_axis_world), (4, None, None));
        assert!((r.average_error_m() - 0.3).abs() < 1e-12);
        let again: Report = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(again, r);
    }
}
