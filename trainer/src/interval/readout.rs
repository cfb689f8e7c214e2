//! The linear readout both learned heads are — the interval's log-scale and the pair check's
//! log-odds: a linear function of the standardised head features ([`super::features`]), with
//! what it was fitted to read, and the checks that it fits a network.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::fit::{self, Fitted};
use crate::run::{RunDir, read_json, write_json};
use crate::{Error, Result};

/// `s = weights · ((x − mean) / spread) + bias` of a network's raw head features `x`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Readout {
    /// Hidden activations read (the width of the network's last hidden layer).
    pub hidden_units: usize,
    /// Whether the last feature is the disagreement of the pair's and its mirror image's
    /// answers (mirror-averaged runs).
    pub mirror_disagreement: bool,
    /// Per feature the mean subtracted before the weights.
    pub feature_mean: Vec<f64>,
    /// Per feature the spread divided by before the weights.
    pub feature_spread: Vec<f64>,
    /// Per standardised feature its weight.
    pub weights: Vec<f64>,
    /// The constant.
    pub bias: f64,
}

impl Readout {
    /// The readout of a fit on features standardised by `mean` and `spread`.
    pub fn new(
        hidden_units: usize,
        mirror_disagreement: bool,
        (mean, spread): (Vec<f64>, Vec<f64>),
        fitted: Fitted,
    ) -> Readout {
        Readout {
            hidden_units,
            mirror_disagreement,
            feature_mean: mean,
            feature_spread: spread,
            weights: fitted.weights,
            bias: fitted.bias,
        }
    }

    /// Whether `features` are what this readout reads (their number).
    pub fn reads(&self, features: &[f64]) -> bool {
        features.len() == self.weights.len()
    }

    /// `s` for raw `features`.
    pub fn value(&self, features: &[f64]) -> f64 {
        let x = fit::standardise(features, &self.feature_mean, &self.feature_spread);
        self.bias + self.weights.iter().zip(&x).map(|(w, v)| w * v).sum::<f64>()
    }

    /// Why a head with this readout and `schema` (the file's, the expected) does not fit a
    /// network whose last hidden layer has `hidden_units` and whose answers are
    /// mirror-averaged or not, if it does not.
    pub(crate) fn mismatch(
        &self,
        (schema, expected): (&str, &str),
        hidden_units: usize,
        mirror_average: bool,
    ) -> Option<String> {
        let width = self.hidden_units + usize::from(self.mirror_disagreement);
        if schema != expected {
            Some(format!("schema {schema:?}, expected {expected:?}"))
        } else if self.hidden_units != hidden_units {
            Some(format!(
                "reads {} hidden units, but the network's last hidden layer has {hidden_units}",
                self.hidden_units
            ))
        } else if [&self.feature_mean, &self.feature_spread, &self.weights]
            .iter()
            .any(|v| v.len() != width)
        {
            Some(format!("its feature lists are not all {width} long"))
        } else if self.mirror_disagreement && !mirror_average {
            Some(
                "fitted on mirror-averaged answers: without the mirror average \
                 (--no-mirror-average) it does not apply"
                    .into(),
            )
        } else {
            None
        }
    }
}

/// A learned head kept as one JSON file in a run folder that reads the network's head
/// features through a [`Readout`]: its file, how it is checked against the network it is to
/// read, and how it is read and written. The interval head and the pair check are both one.
pub trait HeadFile: Serialize + DeserializeOwned {
    /// The head's file in a run folder.
    const FILE: &'static str;
    /// The schema tag the file carries.
    const SCHEMA: &'static str;

    /// The schema tag this head was read with.
    fn schema(&self) -> &str;

    /// Its readout.
    fn readout(&self) -> &Readout;

    /// What is wrong with the head's own numbers besides its readout, if anything.
    fn own_problem(&self) -> Option<String>;

    /// Refuse a head that does not fit the network it is to read: one whose last hidden layer
    /// has `hidden_units` and whose answers are mirror-averaged or not (`path` names the file).
    fn check(&self, hidden_units: usize, mirror_average: bool, path: &Path) -> Result<()> {
        let problem = self
            .readout()
            .mismatch((self.schema(), Self::SCHEMA), hidden_units, mirror_average)
            .or_else(|| self.own_problem());
        match problem {
            Some(message) => Err(Error::Json {
                path: path.to_path_buf(),
                message,
            }),
            None => Ok(()),
        }
    }

    /// Read a run's head, `None` when the run has none.
    fn load(run: &RunDir) -> Result<Option<Self>> {
        let path = run.root.join(Self::FILE);
        if !path.is_file() {
            return Ok(None);
        }
        read_json(&path).map(Some)
    }

    /// Write the head into a run folder.
    fn save(&self, run: &RunDir) -> Result<()> {
        write_json(&run.root.join(Self::FILE), self)
    }
}
