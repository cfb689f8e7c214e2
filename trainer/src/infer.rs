//! Using a trained run: load it, predict one pair, evaluate on a dataset.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use serde::Serialize;

use crate::loader::{self, LoaderConfig};
use crate::metrics::Report;
use crate::model::Net;
use crate::run::{RunConfig, RunDir};
use crate::target::Target;
use crate::train::{evaluate, infer_device};
use crate::{Error, Result};

/// A trained run ready for inference.
pub struct Trained {
    /// The run's configuration.
    pub config: RunConfig,
    /// The network (inference mode).
    pub net: Net,
}

/// One pair's prediction, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Distance from camera 2 (predicted directly, or the norm of x, y, z).
    pub distance_m: f64,
    /// x, y, z (world or camera-2 axes, see `frame`) when the run predicts them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub xyz_m: Option<[f64; 3]>,
    /// `"world"` or `"camera2"` for x, y, z runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<&'static str>,
}

impl Trained {
    /// Load `config.json` and the weights of a run folder.
    pub fn load(run: &Path) -> Result<Trained> {
        let dir = RunDir::new(run);
        let config = dir.load_config()?;
        let net = dir.load_model(&config, &infer_device())?.valid();
        Ok(Trained { config, net })
    }

    /// Predict one pair of image files (view 1 = camera 1, view 2 = camera 2).
    pub fn predict(&self, first: &Path, second: &Path) -> Result<Prediction> {
        let x = self.config.setup.prep.load_pair(first, second)?;
        let [c, h, w] = self.config.input_shape;
        if x.len() != c * h * w {
            let size = image::image_dimensions(first).unwrap_or((0, 0));
            return Err(Error::Invalid(format!(
                "{}: a {}×{} image preprocesses to {} values but the run's network takes \
                 {c}×{h}×{w}; use images of the size the run was trained on",
                first.display(),
                size.0,
                size.1,
                x.len()
            )));
        }
        let device = infer_device();
        let input = Tensor::<4>::from_data(TensorData::new(x, [1, c, h, w]), &device);
        let out = self
            .net
            .forward(input)
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| Error::Invalid(format!("reading the prediction failed: {e:?}")))?;
        let v = self.config.normalisation.denormalise(&out);
        Ok(match self.config.setup.target {
            Target::Distance => Prediction {
                distance_m: v[0],
                xyz_m: None,
                frame: None,
            },
            t => Prediction {
                distance_m: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                xyz_m: Some([v[0], v[1], v[2]]),
                frame: Some(if t == Target::XyzWorld {
                    "world"
                } else {
                    "camera2"
                }),
            },
        })
    }

    /// Evaluate on every pair of the given datasets.
    pub fn evaluate(&self, data: &[PathBuf], loader: LoaderConfig) -> Result<Report> {
        let pairs = dataset::reader::list_pairs_all(data)?;
        let samples = Arc::new(loader::samples(pairs, self.config.setup.target)?);
        Ok(evaluate(&self.net, &self.config, &samples, loader)?.0)
    }
}
