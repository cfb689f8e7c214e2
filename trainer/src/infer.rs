//! Using a trained run: load it, predict one pair, evaluate on a dataset.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use dataset::prep::photo::PhotoSteps;
use serde::Serialize;

use crate::group::{self, GroupedReport};
use crate::loader::{self, LoaderConfig};
use crate::metrics::{Report, per_axis};
use crate::model::Net;
use crate::run::{RunConfig, RunDir};
use crate::target::{Target, camera2_to_world};
use crate::train::{infer_device, predict_samples};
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
        self.predict_photos(first, second, &PhotoSteps::default())
    }

    /// Predict one pair of photo files: the photo steps (undistort, rotate, aspect crop,
    /// resize) first, then the run's preprocessing. The two files must have the same size.
    pub fn predict_photos(
        &self,
        first: &Path,
        second: &Path,
        steps: &PhotoSteps,
    ) -> Result<Prediction> {
        let [a, b] = steps.load_pair(first, second)?;
        let prep = &self.config.setup.prep;
        let named = |path: &Path, e: dataset::Error| match e {
            dataset::Error::InvalidArgument(message) => dataset::Error::Image {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        };
        let va = prep.prepare_view(&a).map_err(|e| named(first, e))?;
        let vb = prep.prepare_view(&b).map_err(|e| named(second, e))?;
        let x = prep.combine(&va, &vb)?;
        let [c, h, w] = self.config.input_shape;
        if x.len() != c * h * w {
            let hint = if steps.is_identity() {
                "use images of the size the run was trained on"
            } else {
                "resize the photos to the size the run was trained on (--photo-size WxH)"
            };
            return Err(Error::Invalid(format!(
                "{}: a {}×{} image (after the photo steps) preprocesses to {} values but the \
                 run's network takes {c}×{h}×{w}; {hint}",
                first.display(),
                a.width(),
                a.height(),
                x.len()
            )));
        }
        self.predict_input(x)
    }

    /// Predict from one preprocessed, combined input tensor (CHW, the run's `input_shape`).
    pub fn predict_input(&self, x: Vec<f32>) -> Result<Prediction> {
        let [c, h, w] = self.config.input_shape;
        if x.len() != c * h * w {
            return Err(Error::Invalid(format!(
                "input has {} values but the run's network takes {c}×{h}×{w}",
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
        let target = self.config.setup.target;
        let samples = Arc::new(loader::samples(pairs, target)?);
        let (preds, _) = predict_samples(&self.net, &self.config, &samples, loader)?;
        let truths: Vec<Vec<f64>> = samples.iter().map(|s| s.target.clone()).collect();
        let mut report = Report::compute(target, &preds, &truths);
        if target == Target::XyzCamera {
            let mut world_preds = Vec::with_capacity(preds.len());
            let mut world_truths = Vec::with_capacity(preds.len());
            for (s, p) in samples.iter().zip(&preds) {
                let label = s.pair.load_label()?;
                world_preds.push(camera2_to_world(&label, &s.pair.label, p)?.to_vec());
                world_truths.push(label.cameras[1].target_offset_world.to_vec());
            }
            report.per_axis_world = Some(per_axis(&world_preds, &world_truths));
        }
        Ok(report)
    }

    /// Evaluate on every pair, grouped by the label field `key` (a dotted path, see
    /// [`crate::group`]). Every label is read first, so a missing key fails before any
    /// prediction.
    pub fn evaluate_by(
        &self,
        data: &[PathBuf],
        key: &str,
        loader: LoaderConfig,
    ) -> Result<GroupedReport> {
        group::check_key(key)?;
        let pairs = dataset::reader::list_pairs_all(data)?;
        let values = pairs
            .iter()
            .map(|p| group::read_value(&p.label, key))
            .collect::<Result<Vec<_>>>()?;
        let samples = Arc::new(loader::samples(pairs, self.config.setup.target)?);
        let (preds, _) = predict_samples(&self.net, &self.config, &samples, loader)?;
        let truths: Vec<Vec<f64>> = samples.iter().map(|s| s.target.clone()).collect();
        Ok(GroupedReport::compute(
            self.config.setup.target,
            key,
            &values,
            &preds,
            &truths,
        ))
    }
}
