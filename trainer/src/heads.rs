//! The learned heads a run carries beside its weights — the 90 % interval
//! ([`crate::interval`]) and the pair check ([`crate::pair_check`]) —, fitted together on
//! held-out pairs ([`crate::Trained::fit_heads`]) and written into the run folder together.

use std::path::Path;

use crate::interval::{self, HeadFile, IntervalHead};
use crate::pair_check::{self, PairCheckHead};
use crate::run::RunDir;
use crate::{Error, Result};

/// A run's fitted heads.
#[derive(Debug, Clone, PartialEq)]
pub struct Heads {
    /// The interval head.
    pub interval: IntervalHead,
    /// The pair check, `None` when fitted on fewer than [`pair_check::MIN_PAIRS`] pairs.
    pub pair_check: Option<PairCheckHead>,
}

impl Heads {
    /// Write the heads into `run`. Without a pair check any earlier `pair-check.json` is
    /// removed: it belonged to another fit, and would judge this one's answers.
    pub fn save(&self, run: &RunDir) -> Result<()> {
        self.interval.save(run)?;
        match &self.pair_check {
            Some(head) => head.save(run),
            None => {
                let old = run.root.join(pair_check::FILE);
                if old.is_file() {
                    std::fs::remove_file(&old).map_err(Error::io(&old))?;
                }
                Ok(())
            }
        }
    }

    /// The lines that report the fitted heads, naming their files in `run`.
    pub fn summary(&self, run: &Path) -> String {
        let interval = format!(
            "{}; written to {}",
            self.interval.summary(),
            run.join(interval::FILE).display()
        );
        let check = match &self.pair_check {
            Some(head) => format!(
                "{}; written to {}",
                head.summary(),
                run.join(pair_check::FILE).display()
            ),
            None => format!(
                "no pair check: it needs at least {} held-out pairs",
                pair_check::MIN_PAIRS
            ),
        };
        format!("{interval}\n{check}")
    }
}
