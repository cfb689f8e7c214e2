//! A run folder: `config.json` (everything needed to rebuild model, preprocessing and
//! normalisation), `metrics.jsonl`, `checkpoint/` (model + optimiser + progress), final weights
//! as burnpack and safetensors. Every file is written to a temporary name and renamed.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::{BurnToPyTorchAdapter, ModuleSnapshot, SafetensorsStore};
use burn::tensor::Device;
use dataset::prep::PrepConfig;
use dataset::write_atomic;
use serde::{Deserialize, Serialize};

use crate::loss::Loss;
use crate::model::{ModelSpec, Net};
use crate::optim::OptimSpec;
use crate::target::{Normalisation, Target};
use crate::{Error, Result};

/// The schema tag of `config.json`.
pub const RUN_SCHEMA: &str = "parallax.run/1";

/// What the user chose for a new run; [`crate::train::prepare`] completes it into the run's
/// config (`config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSetup {
    /// Dataset folders.
    pub data: Vec<PathBuf>,
    /// Preset name or model file name (for the record).
    pub model_name: String,
    /// The network.
    pub model: ModelSpec,
    /// Preprocessing.
    pub prep: PrepConfig,
    /// Target.
    pub target: Target,
    /// Loss.
    pub loss: Loss,
    /// Optimiser.
    pub optimiser: OptimSpec,
    /// Learning rate (of the first step, for a decaying schedule).
    pub lr: f64,
    /// How the learning rate changes over the run (absent in older configs: constant).
    #[serde(default)]
    pub lr_schedule: crate::schedule::LrSchedule,
    /// Batch size.
    pub batch: usize,
    /// Epochs.
    pub epochs: u64,
    /// Seed.
    pub seed: u64,
    /// Validation fraction.
    pub val_fraction: f64,
    /// Checkpoint interval in steps (0 = epoch ends only).
    pub checkpoint_every: u64,
    /// Validation interval in steps (0 = epoch ends only).
    pub val_every: u64,
    /// MAPE goal, percent.
    pub until_mape: Option<f64>,
    /// Run to take initial weights from.
    pub init_from: Option<PathBuf>,
    /// Mirror augmentation: each epoch, half the training pairs (a hash of seed, epoch and
    /// position) are shown mirrored — both views flipped left to right and swapped, the target
    /// the distance from camera 1 (absent in older configs: off).
    #[serde(default)]
    pub mirror: bool,
}

/// Everything about a run; `config.json`: the user's choices plus what was derived from the
/// training data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Always [`RUN_SCHEMA`].
    pub schema: String,
    /// What the user chose (its fields sit at the top level of `config.json`).
    #[serde(flatten)]
    pub setup: RunSetup,
    /// Network input `[channels, height, width]`.
    pub input_shape: [usize; 3],
    /// Target normalisation fitted on the training set.
    pub normalisation: Normalisation,
    /// Training pairs and validation pairs.
    pub counts: [usize; 2],
    /// What the training pairs looked like (distances, image sizes, intrinsics, rigs), for
    /// `eval` and `predict` to flag inputs unlike them. Absent in runs trained before it was
    /// recorded: nothing is checked, as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training_data: Option<crate::domain::TrainingData>,
}

/// Progress saved with a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Optimiser steps done.
    pub step: u64,
    /// Epoch in progress (0-based).
    pub epoch: u64,
    /// Batches of that epoch done.
    pub batch_in_epoch: u64,
    /// Training seconds so far.
    pub elapsed_s: f64,
    /// Whether the run has finished (epochs done or MAPE goal reached).
    pub finished: bool,
    /// Training loss summed since the last metrics line (so a resumed line matches).
    #[serde(default)]
    pub loss_sum: f64,
    /// Training MAPE summed since the last metrics line.
    #[serde(default)]
    pub mape_sum: f64,
    /// Samples since the last metrics line.
    #[serde(default)]
    pub samples: usize,
}

impl Progress {
    /// The progress of a run that has not taken a step yet.
    pub fn start() -> Self {
        Self {
            step: 0,
            epoch: 0,
            batch_in_epoch: 0,
            elapsed_s: 0.0,
            finished: false,
            loss_sum: 0.0,
            mape_sum: 0.0,
            samples: 0,
        }
    }
}

/// One line of `metrics.jsonl`, written after every validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsLine {
    /// Epoch (0-based) the validation happened in.
    pub epoch: u64,
    /// Steps done.
    pub step: u64,
    /// Whether this closes an epoch.
    pub epoch_end: bool,
    /// Mean training loss since the previous line (absent on the line of step 0, which
    /// `--until-mape` writes before any training).
    pub train_loss: Option<f64>,
    /// Training MAPE since the previous line, percent (absent on step 0).
    pub train_mape: Option<f64>,
    /// Validation loss (absent without validation pairs).
    pub val_loss: Option<f64>,
    /// Validation MAPE, percent.
    pub val_mape: Option<f64>,
    /// Validation MAE, metres.
    pub val_mae_m: Option<f64>,
    /// Training seconds so far.
    pub elapsed_s: f64,
}

/// Write `value` as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    text.push('\n');
    Ok(write_atomic(path, text.as_bytes())?)
}

/// Read a JSON file.
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
    serde_json::from_str(&text).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Paths inside a run folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The run folder.
    pub root: PathBuf,
}

impl RunDir {
    /// A run folder (not checked).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }
    /// `config.json`.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.json")
    }
    /// `metrics.jsonl`.
    pub fn metrics(&self) -> PathBuf {
        self.root.join("metrics.jsonl")
    }
    /// Final weights (burnpack).
    pub fn model(&self) -> PathBuf {
        self.root.join("model.bpk")
    }
    /// Final weights (safetensors, PyTorch names and layouts).
    pub fn safetensors(&self) -> PathBuf {
        self.root.join("model.safetensors")
    }
    /// Checkpoint folder.
    pub fn checkpoint(&self) -> PathBuf {
        self.root.join("checkpoint")
    }

    /// Read `config.json`, with a hint when the folder is not a run.
    pub fn load_config(&self) -> Result<RunConfig> {
        let path = self.config();
        if !path.is_file() {
            return Err(Error::Run {
                path: self.root.clone(),
                message: "no config.json: not a training run folder (create one with `parallax train --out`)".into(),
            });
        }
        let config: RunConfig = read_json(&path)?;
        if config.schema != RUN_SCHEMA {
            return Err(Error::Json {
                path,
                message: format!("schema {:?}, expected {RUN_SCHEMA:?}", config.schema),
            });
        }
        Ok(config)
    }

    /// Save the model (burnpack + safetensors) and optimiser with their progress as one
    /// checkpoint: written to a fresh folder, then swapped in by renames, so `checkpoint/` (or,
    /// for the instant between the two renames, `.checkpoint.old/`) always holds a complete
    /// checkpoint. A `finished` checkpoint writes the final weights first: a run killed right
    /// after it still has them.
    pub fn save_checkpoint(
        &self,
        net: &Net,
        optim: &ModuleOptimizer,
        progress: &Progress,
    ) -> Result<()> {
        let dir = self.checkpoint();
        let tmp = self.root.join(".checkpoint.tmp");
        let old = self.root.join(".checkpoint.old");
        if !dir.is_dir() && old.is_dir() {
            // A save was killed between its renames: the old checkpoint is the only complete
            // one, so put it back rather than delete it.
            std::fs::rename(&old, &dir).map_err(Error::io(&old))?;
        }
        for d in [&tmp, &old] {
            if d.exists() {
                std::fs::remove_dir_all(d).map_err(Error::io(d))?;
            }
        }
        if progress.finished {
            self.save_final(&net.valid())?;
        }
        let written = (|| {
            std::fs::create_dir_all(&tmp).map_err(Error::io(&tmp))?;
            write_model(net, &tmp.join("model.bpk"))?;
            let optim_path = tmp.join("optim.bpk");
            let bytes = optim.into_bytes().map_err(|e| Error::Record {
                path: optim_path.clone(),
                message: e.to_string(),
            })?;
            write_atomic(&optim_path, &bytes)?;
            write_json(&tmp.join("progress.json"), progress)
        })();
        if written.is_err() {
            // E.g. a full disk: free the space; the previous checkpoint stays in place.
            let _ = std::fs::remove_dir_all(&tmp);
        }
        written?;
        if dir.exists() {
            std::fs::rename(&dir, &old).map_err(Error::io(&dir))?;
        }
        std::fs::rename(&tmp, &dir).map_err(Error::io(&dir))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(Error::io(&old))?;
        }
        Ok(())
    }

    /// Load the checkpoint into `net` and `optim`. Falls back to the previous checkpoint if a
    /// crash happened between the two renames of [`save_checkpoint`](Self::save_checkpoint).
    /// A run that has `config.json` but no complete checkpoint yet (it was stopped before its
    /// first one) resumes from the start: `net` and `optim` as given, zero progress.
    pub fn load_checkpoint(
        &self,
        net: Net,
        optim: ModuleOptimizer,
    ) -> Result<(Net, ModuleOptimizer, Progress)> {
        let mut dir = self.checkpoint();
        if !dir.is_dir() {
            let old = self.root.join(".checkpoint.old");
            if old.is_dir() {
                dir = old;
            } else if self.config().is_file() {
                return Ok((net, optim, Progress::start()));
            } else {
                return Err(Error::Run {
                    path: self.root.clone(),
                    message: "no checkpoint/ to resume from".into(),
                });
            }
        }
        let progress: Progress = read_json(&dir.join("progress.json"))?;
        let net = read_model(net, &dir.join("model.bpk"))?;
        let optim_path = dir.join("optim.bpk");
        let bytes = std::fs::read(&optim_path).map_err(Error::io(&optim_path))?;
        let optim = optim
            .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
            .map_err(|e| Error::Record {
                path: optim_path,
                message: e.to_string(),
            })?;
        Ok((net, optim, progress))
    }

    /// Write the final weights (burnpack + safetensors).
    pub fn save_final(&self, net: &Net) -> Result<()> {
        write_model(net, &self.model())?;
        write_safetensors(net, &self.safetensors())
    }

    /// Load a run's model for inference on `device`: final weights, else the checkpoint's.
    pub fn load_model(&self, config: &RunConfig, device: &Device) -> Result<Net> {
        let net =
            config
                .setup
                .model
                .build(config.input_shape, config.setup.target.outputs(), device)?;
        let path = if self.model().is_file() {
            self.model()
        } else if self.checkpoint().join("model.bpk").is_file() {
            self.checkpoint().join("model.bpk")
        } else {
            return Err(Error::Run {
                path: self.root.clone(),
                message: "no model.bpk nor checkpoint/model.bpk: the run has no weights yet".into(),
            });
        };
        read_model(net, &path)
    }
}

/// Save a model as burnpack, atomically.
pub fn write_model(net: &Net, path: &Path) -> Result<()> {
    let bytes = net
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| Error::Record {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(write_atomic(path, &bytes)?)
}

/// Load burnpack weights into a model of the right structure.
pub fn read_model(net: Net, path: &Path) -> Result<Net> {
    let bytes = std::fs::read(path).map_err(Error::io(path))?;
    read_model_bytes(net, bytes, path)
}

/// Load burnpack weights held in memory (`path` names them in errors).
pub fn read_model_bytes(net: Net, bytes: Vec<u8>, path: &Path) -> Result<Net> {
    let record = burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
        .map_err(|e| Error::Record {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    net.try_load_record(record).map_err(|e| Error::Record {
        path: path.to_path_buf(),
        message: format!("weights do not fit the run's model: {e}"),
    })
}

/// Save weights as safetensors with PyTorch names and layouts (dense weights transposed).
pub fn write_safetensors(net: &Net, path: &Path) -> Result<()> {
    let err = |e: String| Error::Record {
        path: path.to_path_buf(),
        message: e,
    };
    let mut store = SafetensorsStore::from_bytes(None)
        .with_to_adapter(BurnToPyTorchAdapter)
        .skip_enum_variants(true)
        // One metadata key only: burn keeps metadata in a HashMap, whose order would make the
        // file bytes differ between identical runs.
        .clear_metadata()
        .metadata("format", "pt");
    net.save_into(&mut store).map_err(|e| err(e.to_string()))?;
    let bytes = store.get_bytes().map_err(|e| err(e.to_string()))?;
    Ok(write_atomic(path, &bytes)?)
}
