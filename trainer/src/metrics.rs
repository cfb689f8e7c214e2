//! Error statistics in metres: the thesis's Table 5.1 (average, minimum and maximum absolute
//! error per axis or for the distance) plus MAPE, MAE and RMSE.

use serde::Serialize;

use crate::target::Target;

/// Average, minimum and maximum absolute error, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean absolute error.
    pub avg: f64,
    /// Smallest absolute error.
    pub min: f64,
    /// Largest absolute error.
    pub max: f64,
}

/// Per-axis statistics for x, y, z targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PerAxis {
    /// x.
    pub x: ErrorStats,
    /// y.
    pub y: ErrorStats,
    /// z.
    pub z: ErrorStats,
}

/// The evaluation of predictions against truths.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
            Target::Distance => (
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
}
