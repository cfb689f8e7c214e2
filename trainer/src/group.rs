//! Evaluation grouped by a label field (`parallax eval --by KEY`): the error report per value
//! of, e.g., `sweep_value` (lighting sweeps), `target.name` or `target.size_m`.
//!
//! A key is a dotted path into the pair label JSON; a path part that is a number indexes an
//! array (`cameras.1.distance_m`). Values must be numbers or strings (booleans count as
//! strings). If every pair's value is a number the groups are numeric and sorted by value;
//! otherwise every value is used as text and the groups are sorted alphabetically.

use std::cmp::Ordering;
use std::path::Path;

use serde::Serialize;

use crate::metrics::Report;
use crate::target::Target;
use crate::{Error, Result};

/// One pair's value of the grouping key.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum GroupValue {
    /// A JSON number.
    Number(f64),
    /// A JSON string (or boolean, as text).
    Text(String),
}

impl GroupValue {
    /// As text: strings as they are, numbers in their shortest exact form (`10`, `0.25`).
    pub fn text(&self) -> String {
        match self {
            // Rust's shortest round-trip form: 10 for 10.0, 0.25 for 0.25.
            Self::Number(v) => v.to_string(),
            Self::Text(s) => s.clone(),
        }
    }

    fn order(&self, other: &Self) -> Ordering {
        match (self, other) {
            (Self::Number(a), Self::Number(b)) => a.total_cmp(b),
            _ => self.text().cmp(&other.text()),
        }
    }
}

/// The field at a dotted `key` of a JSON value, if present.
pub fn lookup<'a>(root: &'a serde_json::Value, key: &str) -> Option<&'a serde_json::Value> {
    key.split('.').try_fold(root, |v, part| match v {
        serde_json::Value::Array(items) => items.get(part.parse::<usize>().ok()?),
        serde_json::Value::Object(map) => map.get(part),
        _ => None,
    })
}

/// Check a key's syntax (non-empty parts).
pub fn check_key(key: &str) -> Result<()> {
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(Error::Invalid(format!(
            "--by {key:?}: expected a label field as a dotted path, e.g. sweep_value or target.name"
        )));
    }
    Ok(())
}

/// Read the grouping value of one label file; errors name the file and the key.
pub fn read_value(label_path: &Path, key: &str) -> Result<GroupValue> {
    let bytes = std::fs::read(label_path).map_err(Error::io(label_path))?;
    let root: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| Error::Json {
        path: label_path.to_path_buf(),
        message: format!("not valid JSON: {e}"),
    })?;
    let bad = |message: String| Error::Json {
        path: label_path.to_path_buf(),
        message,
    };
    match lookup(&root, key) {
        Some(serde_json::Value::Number(n)) => n
            .as_f64()
            .filter(|v| v.is_finite())
            .map(GroupValue::Number)
            .ok_or_else(|| bad(format!("{key:?} is not a finite number"))),
        Some(serde_json::Value::String(s)) => Ok(GroupValue::Text(s.clone())),
        Some(serde_json::Value::Bool(b)) => Ok(GroupValue::Text(b.to_string())),
        Some(other) => Err(bad(format!(
            "{key:?} is {}, not a number or a string; group by one of its fields \
             (e.g. {key}.FIELD)",
            match other {
                serde_json::Value::Null => "null",
                serde_json::Value::Array(_) => "a list",
                _ => "an object",
            }
        ))),
        None => {
            let keys: Vec<&str> = root
                .as_object()
                .map(|m| m.keys().map(String::as_str).collect())
                .unwrap_or_default();
            Err(bad(format!(
                "the label has no field {key:?} (eval --by {key}); its top-level fields: {}",
                keys.join(", ")
            )))
        }
    }
}

/// One group's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// The key's value shared by the group's pairs.
    pub value: GroupValue,
    /// The group's error statistics (same fields as `parallax eval --json`).
    #[serde(flatten)]
    pub report: Report,
}

/// The evaluation grouped by a key, plus the overall report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupedReport {
    /// The grouping key as given.
    pub by: String,
    /// Whether every value is a number (groups sorted numerically).
    pub numeric: bool,
    /// One entry per distinct value, sorted by value.
    pub groups: Vec<Group>,
    /// All pairs together (what `parallax eval` reports).
    pub overall: Report,
}

impl GroupedReport {
    /// Group samples by `values` (one per sample, in the order of `preds` and `truths`).
    pub fn compute(
        target: Target,
        by: &str,
        values: &[GroupValue],
        preds: &[Vec<f64>],
        truths: &[Vec<f64>],
    ) -> GroupedReport {
        let numeric = values.iter().all(|v| matches!(v, GroupValue::Number(_)));
        let values: Vec<GroupValue> = values
            .iter()
            .map(|v| match v {
                // −0 and 0 are one group.
                GroupValue::Number(x) if numeric => GroupValue::Number(*x + 0.0),
                other => GroupValue::Text(other.text()),
            })
            .collect();
        let mut order: Vec<usize> = (0..values.len().min(preds.len()).min(truths.len())).collect();
        order.sort_by(|&a, &b| values[a].order(&values[b]).then(a.cmp(&b)));
        let mut groups = Vec::new();
        let mut start = 0;
        while start < order.len() {
            let value = &values[order[start]];
            let end = start
                + order[start..]
                    .iter()
                    .take_while(|&&i| values[i] == *value)
                    .count();
            let members = &order[start..end];
            let p: Vec<Vec<f64>> = members.iter().map(|&i| preds[i].clone()).collect();
            let t: Vec<Vec<f64>> = members.iter().map(|&i| truths[i].clone()).collect();
            groups.push(Group {
                value: value.clone(),
                report: Report::compute(target, &p, &t),
            });
            start = end;
        }
        GroupedReport {
            by: by.to_string(),
            numeric,
            groups,
            overall: Report::compute(target, preds, truths),
        }
    }

    /// One line per group (count, MAPE, MAE, RMSE, average/min/max error per axis or for the
    /// distance), then the overall table.
    pub fn table(&self) -> String {
        let mut s = format!("evaluation by {}\n\n", self.by);
        let width = self
            .groups
            .iter()
            .map(|g| g.value.text().chars().count())
            .chain([self.by.chars().count(), 5])
            .max()
            .unwrap_or(5);
        let axes: Vec<&str> = match self.groups.first().map(|g| &g.report) {
            Some(r) if r.per_axis.is_some() => vec!["x", "y", "z"],
            _ => vec!["distance"],
        };
        s.push_str(&format!(
            "{:<width$}  {:>6}  {:>8}  {:>8}  {:>8}",
            self.by, "count", "MAPE %", "MAE m", "RMSE m"
        ));
        for a in &axes {
            s.push_str(&format!("  {:>26}", format!("{a} avg / min / max m")));
        }
        s.push('\n');
        for g in &self.groups {
            let r = &g.report;
            s.push_str(&format!(
                "{:<width$}  {:>6}  {:>8.2}  {:>8.4}  {:>8.4}",
                g.value.text(),
                r.count,
                r.mape_percent,
                r.mae_m,
                r.rmse_m
            ));
            let stats = match (&r.per_axis, &r.distance) {
                (Some(p), _) => vec![p.x, p.y, p.z],
                (None, Some(d)) => vec![*d],
                _ => vec![],
            };
            for e in stats {
                s.push_str(&format!(
                    "  {:>26}",
                    format!("{:.3} / {:.3} / {:.3}", e.avg, e.min, e.max)
                ));
            }
            s.push('\n');
        }
        s.push_str("\noverall\n");
        s.push_str(&self.overall.table());
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_lookup_reads_objects_and_arrays() {
        let v: serde_json::Value = serde_json::json!({
            "sweep_value": 30, "target": {"name": "vase", "size_m": 0.2},
            "cameras": [{"distance_m": 1.0}, {"distance_m": 2.5}]
        });
        assert_eq!(lookup(&v, "sweep_value"), Some(&serde_json::json!(30)));
        assert_eq!(lookup(&v, "target.name"), Some(&serde_json::json!("vase")));
        assert_eq!(
            lookup(&v, "cameras.1.distance_m"),
            Some(&serde_json::json!(2.5))
        );
        assert_eq!(lookup(&v, "cameras.x"), None);
        assert_eq!(lookup(&v, "target.size_m.more"), None);
        assert!(check_key("a..b").is_err() && check_key("").is_err() && check_key("a.b").is_ok());
    }

    #[test]
    fn read_value_errors_name_the_label() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("000007.json");
        std::fs::write(
            &p,
            r#"{"index": 7, "target": {"name": "box"}, "flag": true}"#,
        )
        .unwrap();
        assert_eq!(read_value(&p, "index").unwrap(), GroupValue::Number(7.0));
        assert_eq!(
            read_value(&p, "flag").unwrap(),
            GroupValue::Text("true".into())
        );
        let e = read_value(&p, "sweep_value").unwrap_err().to_string();
        assert!(
            e.contains("000007.json") && e.contains("sweep_value") && e.contains("index, target"),
            "{e}"
        );
        let e = read_value(&p, "target").unwrap_err().to_string();
        assert!(e.contains("an object") && e.contains("target.FIELD"), "{e}");
    }

    #[test]
    fn hand_computed_groups() {
        // Four pairs: sweep values 40, 10, 40, 10 (unsorted on purpose).
        let values = [40.0, 10.0, 40.0, 10.0].map(GroupValue::Number);
        let truths = vec![vec![2.0], vec![4.0], vec![3.0], vec![5.0]];
        let preds = vec![vec![2.5], vec![4.4], vec![3.0], vec![4.0]];
        let r = GroupedReport::compute(Target::Distance, "sweep_value", &values, &preds, &truths);
        assert!(r.numeric);
        assert_eq!(r.groups.len(), 2);
        // Value 10: errors 0.4 and 1.0 → MAE 0.7, MAPE (10 % + 20 %)/2 = 15 %,
        // RMSE √((0.16 + 1)/2), min 0.4, max 1.0.
        let g = &r.groups[0];
        assert_eq!(g.value, GroupValue::Number(10.0));
        assert_eq!(g.report.count, 2);
        assert!((g.report.mae_m - 0.7).abs() < 1e-12);
        assert!((g.report.mape_percent - 15.0).abs() < 1e-9);
        assert!((g.report.rmse_m - 0.58f64.sqrt()).abs() < 1e-12);
        let d = g.report.distance.unwrap();
        assert!((d.min - 0.4).abs() < 1e-12 && (d.max - 1.0).abs() < 1e-12);
        // Value 40: errors 0.5 and 0 → MAE 0.25, MAPE (25 % + 0)/2 = 12.5 %.
        let g = &r.groups[1];
        assert_eq!(g.value, GroupValue::Number(40.0));
        assert!((g.report.mae_m - 0.25).abs() < 1e-12);
        assert!((g.report.mape_percent - 12.5).abs() < 1e-9);
        assert_eq!(r.overall.count, 4);
        assert!((r.overall.mae_m - 1.9 / 4.0).abs() < 1e-12);
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["by"], "sweep_value");
        assert_eq!(json["groups"][0]["value"], 10.0);
        assert_eq!(json["groups"][1]["count"], 2);
        assert!(json["groups"][0]["distance"]["max"].is_number());
        assert_eq!(json["overall"]["count"], 4);
        let t = r.table();
        assert!(
            t.contains("sweep_value") && t.contains("15.00") && t.contains("12.50"),
            "{t}"
        );
    }

    #[test]
    fn mixed_values_group_as_text_sorted_alphabetically() {
        let values = [
            GroupValue::Text("vase".into()),
            GroupValue::Number(2.0),
            GroupValue::Text("box".into()),
            GroupValue::Text("vase".into()),
        ];
        let t = vec![vec![1.0, 0.0, 0.0]; 4];
        let p = vec![vec![1.0, 0.5, 0.0]; 4];
        let r = GroupedReport::compute(Target::XyzWorld, "target.name", &values, &p, &t);
        assert!(!r.numeric);
        let names: Vec<String> = r.groups.iter().map(|g| g.value.text()).collect();
        assert_eq!(names, ["2", "box", "vase"]);
        assert_eq!(r.groups[2].report.count, 2);
        assert!((r.groups[2].report.per_axis.unwrap().y.avg - 0.5).abs() < 1e-12);
    }
}
