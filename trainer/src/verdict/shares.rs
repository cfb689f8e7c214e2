//! An evaluation's verdicts in numbers: how many pairs each verdict and each deciding check
//! got, and the error over the pairs answered as well as over all.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{Check, Verdict, VerdictKind};
use crate::metrics::relative_error;

/// How an evaluation's answers were judged (`eval --json` → `verdicts`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VerdictShares {
    /// Pairs judged.
    pub pairs: usize,
    /// Pairs answered `ok`.
    pub ok: usize,
    /// Pairs answered `uncertain`.
    pub uncertain: usize,
    /// Pairs answered `no_answer`.
    pub no_answer: usize,
    /// Pairs per deciding check.
    pub checks: BTreeMap<Check, usize>,
    /// MAPE over the `ok` pairs, percent (`None` without any).
    pub mape_ok_percent: Option<f64>,
    /// MAPE over the pairs not refused (`ok` and `uncertain`), percent.
    pub mape_answered_percent: Option<f64>,
    /// MAPE over every pair, refused or not, percent.
    pub mape_all_percent: Option<f64>,
}

impl VerdictShares {
    /// Count `verdicts`, with each pair's prediction and truth (in the same order) for the
    /// errors.
    pub fn compute(verdicts: &[Verdict], preds: &[Vec<f64>], truths: &[Vec<f64>]) -> VerdictShares {
        let count = |kind: VerdictKind| verdicts.iter().filter(|v| v.verdict == kind).count();
        let mut checks = BTreeMap::new();
        for v in verdicts {
            *checks.entry(v.check).or_insert(0) += 1;
        }
        let mape = |keep: &dyn Fn(VerdictKind) -> bool| {
            let errors: Vec<f64> = verdicts
                .iter()
                .zip(preds.iter().zip(truths))
                .filter(|(v, _)| keep(v.verdict))
                .map(|(_, (p, t))| 100.0 * relative_error(p, t))
                .collect();
            (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64)
        };
        VerdictShares {
            pairs: verdicts.len(),
            ok: count(VerdictKind::Ok),
            uncertain: count(VerdictKind::Uncertain),
            no_answer: count(VerdictKind::NoAnswer),
            checks,
            mape_ok_percent: mape(&|k| k == VerdictKind::Ok),
            mape_answered_percent: mape(&|k| k != VerdictKind::NoAnswer),
            mape_all_percent: mape(&|_| true),
        }
    }

    /// The line `eval` prints: each verdict's share, and the error of the pairs answered.
    pub fn line(&self) -> String {
        let share = |n: usize| 100.0 * n as f64 / self.pairs.max(1) as f64;
        let mape = |m: Option<f64>| m.map_or("–".to_string(), |m| format!("{m:.2} %"));
        let refused: Vec<String> = self
            .checks
            .iter()
            .filter(|(c, _)| c.refuses())
            .map(|(c, n)| format!("{} {n}", c.name()))
            .collect();
        let why = match refused.is_empty() {
            true => String::new(),
            false => format!(" ({})", refused.join(", ")),
        };
        format!(
            "verdicts: ok {:.1} %, uncertain {:.1} %, no_answer {:.1} %{why} of {} pairs; MAPE \
             over ok {}, over answered {}, over all {}",
            share(self.ok),
            share(self.uncertain),
            share(self.no_answer),
            self.pairs,
            mape(self.mape_ok_percent),
            mape(self.mape_answered_percent),
            mape(self.mape_all_percent)
        )
    }
}
