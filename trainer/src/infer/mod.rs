//! Using a trained run: load it, predict one pair ([`evaluate`]: evaluate on datasets).

mod evaluate;
mod zoom;

use std::path::Path;

use burn::tensor::{Tensor, TensorData};
use dataset::optics::photo::{PhotoSteps, reframe};
use serde::Serialize;

pub use evaluate::PairAnswer;
use zoom::Zoom;

use crate::domain::{ImageFacts, Warning};
use crate::interval::{self, HeadFile, IntervalHead};
use crate::model::Net;
use crate::pair_check::{PairCheckHead, PairScore};
use crate::run::{RunConfig, RunDir};
use crate::target::{RigScale, Target};
use crate::train::infer_device;
use crate::verdict::{self, Answer, StereoEvidence, TrainedGeometry, Verdict, VerdictKind};
use crate::{Error, Result};

/// A trained run ready for inference.
pub struct Trained {
    /// The run's configuration.
    pub config: RunConfig,
    /// The network for inference: no autodiff, batch norms folded into their convolutions
    /// (as evaluation and prediction always run it).
    pub net: Net,
    /// Whether a prediction is the geometric mean of the network's answers for the pair and
    /// for its mirror image ([`Trained::mirror_average`]).
    mirror_average: bool,
    /// The run's interval head, when it has one ([`crate::interval`]).
    interval: Option<IntervalHead>,
    /// The run's pair-check head, when it has one ([`crate::pair_check`]).
    pair_check: Option<PairCheckHead>,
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
    /// What about this pair or answer the training data did not cover (a distance outside its
    /// range, another image size, aspect or camera); empty for runs without a record of their
    /// training data. The range check reads the network's own answer, before any baseline
    /// factor.
    pub warnings: Vec<Warning>,
    /// `fx, fy, cx, cy` of the training camera the photos were resampled to
    /// ([`RigCalibration::match_camera`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub matched_camera: Option<[f64; 4]>,
    /// The factor the answer was scaled by for the photo rig's baseline
    /// ([`RigCalibration::baseline_m`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_factor: Option<f64>,
    /// How many times the network was shown the middle of the photos magnified, the target's
    /// disparity being below its trained ones ([`RigCalibration::zoom`]); the answer is
    /// multiplied by it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zoom: Option<f64>,
    /// Whether the answer is the mean of the network's answers for the pair and for its mirror
    /// image ([`Trained::mirror_average`]).
    pub mirror_average: bool,
    /// The stated interval around the answer, metres ([`crate::interval`]; its level is
    /// [`interval::LEVEL`]): `None` for `no_answer` verdicts and runs without an interval head.
    pub interval_m: Option<[f64; 2]>,
    /// The pair check's score of the input against its threshold ([`crate::pair_check`]; runs
    /// with a pair-check head).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pair_check: Option<PairScore>,
    /// Disparity runs: the network's answer, the target's disparity in input pixels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disparity_px: Option<f64>,
    /// Disparity runs: the camera (`fx / W`) and baseline the disparity was turned into the
    /// distance with — the photos' own when known, else the middle training rig's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converted_with: Option<RigScale>,
    /// Whether to trust the answer ([`crate::verdict`]): `verdict`, `reason`, the stereo
    /// evidence and the cross-check, at the top level of the JSON.
    #[serde(flatten)]
    pub verdict: Verdict,
}

/// What is known of the rig that took a photo pair, to show the network the pair as its
/// training rig would have taken it (`predict --match-camera`, `--baseline`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RigCalibration {
    /// Resample both photos, after the photo steps, to the training data's camera (its field of
    /// view per pixel and principal point at the photos' size): a disparity then means the
    /// distance it meant in training. Needs the photos' camera, i.e. undistortion.
    pub match_camera: bool,
    /// The photo rig's baseline, metres: the answer is scaled by it over the training rigs'
    /// (the baseline factor of the training data).
    pub baseline_m: Option<f64>,
    /// With [`RigCalibration::match_camera`]: when the middle of the view moves by less than
    /// the network's training targets did, show it the middle of the photos magnified so that
    /// it moves as they did (the `zoom` module; docs/real-photos.md; `predict` does unless
    /// `--no-zoom`). Runs that answer one number (a distance or a disparity) and record their
    /// training camera and rig.
    pub zoom: bool,
}

impl Trained {
    /// Load `config.json`, the weights and the interval and pair-check heads (when it has
    /// them) of a run folder.
    pub fn load(run: &Path) -> Result<Trained> {
        let dir = RunDir::new(run);
        let (head, check) = (IntervalHead::load(&dir)?, PairCheckHead::load(&dir)?);
        let mut trained = Trained::load_network(run)?;
        trained.interval = trained.checked(head, &dir.root)?;
        trained.pair_check = trained.checked(check, &dir.root)?;
        Ok(trained)
    }

    /// Load a run's network without its heads (to fit new ones).
    pub fn load_network(run: &Path) -> Result<Trained> {
        let dir = RunDir::new(run);
        let config = dir.load_config()?;
        let net = dir.load_model(&config, &infer_device())?;
        Ok(Trained::from_parts(config, net))
    }

    /// The default network that ships inside parallax ([`crate::shipped`]): what `predict`
    /// and `eval` use without `--run`.
    pub fn shipped() -> Result<Trained> {
        let (config, net, head, check) = crate::shipped::load(&infer_device())?;
        let folder = Path::new(crate::shipped::FOLDER);
        let mut trained = Trained::from_parts(config, net);
        trained.interval = trained.checked(Some(head), folder)?;
        trained.pair_check = trained.checked(Some(check), folder)?;
        Ok(trained)
    }

    /// `head` (of the run folder `folder`), checked against this network.
    fn checked<H: HeadFile>(&self, head: Option<H>, folder: &Path) -> Result<Option<H>> {
        if let Some(h) = &head {
            h.check(
                self.hidden_units(),
                self.mirror_average,
                &folder.join(H::FILE),
            )?;
        }
        Ok(head)
    }

    /// The width of the network's last hidden layer (what an interval head reads).
    fn hidden_units(&self) -> usize {
        self.net.hidden_units().unwrap_or(0)
    }

    /// The run's interval head, when it has one.
    pub fn interval(&self) -> Option<&IntervalHead> {
        self.interval.as_ref()
    }

    /// A run's configuration and trained network, ready for inference (batch norms folded).
    fn from_parts(config: RunConfig, net: Net) -> Trained {
        let net = crate::fold::for_inference(&net);
        // A mirrored pair (both views flipped and swapped) is another pair the rig could have
        // taken, with camera 1 as camera 2. When both cameras stood equally far from the
        // target in every training pair and the network was trained on mirrored pairs too,
        // its answers for a pair and for its mirror image estimate the same distance, and
        // their mean is the better estimate: measured on the 14 test families of two
        // `experiment generalise` runs, MAPE fell on 11 (by up to 0.35 points) and rose by at
        // most 0.06 on the other 3 (docs/training.md).
        let mirror_average = config.setup.mirror
            && config.setup.target.outputs() == 1
            && config
                .training_data
                .as_ref()
                .is_some_and(|t| t.cameras_equidistant == Some(true));
        Trained {
            config,
            net,
            mirror_average,
            interval: None,
            pair_check: None,
        }
    }

    /// Whether predictions average the network's answer for a pair and for its mirror image
    /// (both views flipped left to right and swapped), in log space — the geometric mean —
    /// as the loss measures errors. On for runs trained with mirrored pairs on data whose two
    /// cameras were equally far from the target (the parallel rig, which aims from its
    /// centre); off otherwise, or after [`Trained::without_mirror_average`].
    pub fn mirror_average(&self) -> bool {
        self.mirror_average
    }

    /// The network's answer for the pair alone (`eval`/`predict --no-mirror-average`).
    pub fn without_mirror_average(mut self) -> Trained {
        self.mirror_average = false;
        // A head fitted on mirror-averaged answers reads their disagreement: it does not apply.
        fn for_the_pair_alone<H: HeadFile>(head: Option<H>) -> Option<H> {
            head.filter(|h| !h.readout().mirror_disagreement)
        }
        self.interval = for_the_pair_alone(self.interval.take());
        self.pair_check = for_the_pair_alone(self.pair_check.take());
        self
    }

    /// Predict one pair of image files (view 1 = camera 1, view 2 = camera 2).
    pub fn predict(&self, first: &Path, second: &Path) -> Result<Prediction> {
        self.predict_photos(
            first,
            second,
            &PhotoSteps::default(),
            &RigCalibration::default(),
        )
    }

    /// Predict one pair of photo files: the photo steps (undistort, rotate, aspect crop,
    /// resize) first, then the run's preprocessing. The two files must have the same size.
    /// `rig` may resample the photos to the training camera and scale the answer for the
    /// photo rig's baseline.
    pub fn predict_photos(
        &self,
        first: &Path,
        second: &Path,
        steps: &PhotoSteps,
        rig: &RigCalibration,
    ) -> Result<Prediction> {
        let [mut a, mut b] = steps.load_pair(first, second)?;
        // The camera of the image the steps made, when the photo steps know it (undistortion
        // with --lens, --K or --calibration).
        let mut k = match image::image_dimensions(first) {
            Ok((w, h)) => steps.output_intrinsics(w, h)?,
            Err(_) => None,
        };
        let mut matched_camera = None;
        if rig.match_camera {
            let from = k.ok_or_else(|| {
                Error::Invalid(
                    "matching the training camera needs the photos' camera: undistort them \
                     with --calibration, --K and --dist, or --lens"
                        .into(),
                )
            })?;
            let to = self
                .config
                .training_data
                .as_ref()
                .and_then(|t| t.images.intrinsics.as_ref())
                .ok_or_else(|| {
                    Error::Invalid(
                        "the run records no training camera to match (trained before parallax \
                         recorded one, or on labels without K)"
                            .into(),
                    )
                })?
                .camera_at(a.width(), a.height());
            a = reframe(&a, &from, &to)?;
            b = reframe(&b, &from, &to)?;
            matched_camera = Some([to.fx, to.fy, to.cx, to.cy]);
            k = Some(to);
        }
        // The domain is judged for the photos as matched: a zoom is exact, made on purpose
        // and stated.
        let facts = ImageFacts::single(a.width(), a.height(), k.map(|k| [k.fx, k.fy, k.cx, k.cy]));
        let mut x = self.photo_input(&a, &b, first, second, steps)?;
        // Block matching of the input as it stands: what chooses the zoom, and (without one)
        // the verdict's evidence.
        let mut stereo = self.stereo_evidence(&x.combined)?;
        let mut zoom = None;
        if rig.zoom
            && rig.match_camera
            && let Some(full) = k
            && let Some(chosen) = self.zoom_for(&stereo, a.width(), a.height())
        {
            let (crop, factor) = chosen.camera(&full);
            a = reframe(&a, &full, &crop)?;
            b = reframe(&b, &full, &crop)?;
            x = self.photo_input(&a, &b, first, second, steps)?;
            stereo = self.stereo_evidence(&x.combined)?;
            k = Some(crop);
            zoom = Some(factor);
        }
        let k = k.map(|k| [k.fx, k.fy, k.cx, k.cy]);
        let mut p = self.predict_inputs(x.combined, x.mirrored, Some(stereo))?;
        if let Some(t) = &self.config.training_data {
            let what = if steps.is_identity() {
                "input"
            } else {
                "input (after the photo steps)"
            };
            let differences = t.images.differences(&facts, what);
            // Photos, not renders of the training camera: the photo steps ran, or the images
            // are not of the training size. What their camera and rig were is then only known
            // when given.
            let photos = !steps.is_identity()
                || differences
                    .iter()
                    .any(|w| matches!(w.kind, "aspect" | "image_size"));
            p.warnings.extend(differences);
            p.warnings
                .extend(t.assumed_rig(photos, k.is_some(), rig.baseline_m.is_some()));
        }
        p.matched_camera = matched_camera;
        let network_m = p.distance_m;
        let mut factor = None;
        if self.config.setup.target == Target::Disparity {
            // The disparity means a distance on the photos' own camera and rig: exactly, with
            // no scaling of a metric answer.
            let reference = self.reference_rig()?;
            let used = RigScale {
                fx_per_width: k.map_or(reference.fx_per_width, |k| k[0] / f64::from(a.width())),
                baseline_m: match rig.baseline_m {
                    Some(b) if b.is_finite() && b > 0.0 => b,
                    Some(b) => {
                        return Err(Error::Invalid(format!(
                            "baseline {b} m: expected a distance between the camera centres > 0"
                        )));
                    }
                    None => reference.baseline_m,
                },
            };
            p.distance_m = used.distance_m(reference.disparity_per_width(network_m));
            factor = Some(p.distance_m / network_m);
            p.converted_with = Some(used);
        } else {
            if let Some(baseline) = rig.baseline_m {
                self.scale_for_baseline(&mut p, baseline)?;
            }
            // The zoomed target moved `zoom` times as much as it would at the training
            // camera's field of view: it is `zoom` times farther than the network's answer.
            if let Some(z) = zoom {
                p.distance_m *= z;
                if let Some(xyz) = &mut p.xyz_m {
                    xyz.iter_mut().for_each(|v| *v *= z);
                }
            }
            if p.baseline_factor.is_some() || zoom.is_some() {
                factor = Some(p.distance_m / network_m);
            }
        }
        p.zoom = zoom;
        let judged = Judged {
            network_m,
            baseline_factor: factor,
            interval_half_width: half_width(p.interval_m, network_m),
            same_photo: same_contents(first, second)?,
            pair_check: p.pair_check,
            zoom,
            mirror_test: true,
        };
        p.verdict = self.judge(p.verdict.stereo.clone(), judged, &p.warnings);
        // The interval is a ratio around the answer: it moves with the baseline's factor.
        let scale = p.distance_m / network_m;
        p.interval_m = match p.verdict.verdict {
            VerdictKind::NoAnswer => None,
            _ => p.interval_m.map(|i| i.map(|v| v * scale)),
        };
        Ok(p)
    }

    /// The zoom for photos `width × height` pixels (already at the training camera's field of
    /// view per pixel) whose input shows `stereo`, when the middle of their view moves by less
    /// than the training targets did ([`Zoom::choose`]); `None` for runs that answer more than
    /// one number or record no training geometry.
    fn zoom_for(&self, stereo: &StereoEvidence, width: u32, height: u32) -> Option<Zoom> {
        let training = self.config.training_data.as_ref()?;
        let geometry = TrainedGeometry::of(training, self.view_width())?;
        if self.config.setup.target.outputs() != 1 {
            return None;
        }
        let [_, h, _] = self.config.input_shape;
        let room = (f64::from(width) / self.view_width() as f64).min(f64::from(height) / h as f64);
        Zoom::choose(stereo, geometry.disparity_range_px(), room)
    }

    /// Both photos through the run's preprocessing, combined (and mirrored, for the mirror
    /// average); an error names the photo's file, and one of the wrong size says what to do.
    fn photo_input(
        &self,
        a: &image::RgbImage,
        b: &image::RgbImage,
        first: &Path,
        second: &Path,
        steps: &PhotoSteps,
    ) -> Result<PhotoInput> {
        let prep = &self.config.setup.prep;
        let named = |path: &Path, e: dataset::Error| match e {
            dataset::Error::InvalidArgument(message) => dataset::Error::Image {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        };
        let va = prep.prepare_view(a).map_err(|e| named(first, e))?;
        let vb = prep.prepare_view(b).map_err(|e| named(second, e))?;
        let combined = prep.combine(&va, &vb)?;
        let [c, h, w] = self.config.input_shape;
        if combined.len() != c * h * w {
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
                combined.len()
            )));
        }
        let mirrored = match self.mirror_average {
            true => Some(prep.combine(&vb.mirrored(), &va.mirrored())?),
            false => None,
        };
        Ok(PhotoInput { combined, mirrored })
    }

    /// A disparity run's middle training camera and baseline ([`TrainingData::reference_rig`]).
    ///
    /// [`TrainingData::reference_rig`]: crate::domain::TrainingData::reference_rig
    fn reference_rig(&self) -> Result<RigScale> {
        self.config
            .training_data
            .as_ref()
            .and_then(|t| t.reference_rig())
            .ok_or_else(|| {
                Error::Invalid(
                    "the disparity run records no training camera, baseline or disparities to \
                     turn its answers into distances"
                        .into(),
                )
            })
    }

    /// The width of one view of the network's input, pixels.
    fn view_width(&self) -> usize {
        let [_, _, w] = self.config.input_shape;
        match self.config.setup.prep.layout {
            dataset::prep::Layout::SideBySide => w / 2,
            dataset::prep::Layout::Channels => w,
        }
    }

    /// The range warning for the network's answer `network_m` (metres on its reference rig):
    /// a disparity run's against its training disparities, the others' against their
    /// training distances.
    fn answer_warning(&self, network_m: f64) -> Option<Warning> {
        let t = self.config.training_data.as_ref()?;
        match t.reference_rig() {
            Some(rig) => t.disparity_warning(rig.disparity_per_width(network_m), self.view_width()),
            None => t.distance_warning(network_m),
        }
    }

    /// Scale an answer for a rig of another baseline (see [`RigCalibration::baseline_m`]).
    fn scale_for_baseline(&self, p: &mut Prediction, baseline_m: f64) -> Result<()> {
        let t = self.config.training_data.as_ref().ok_or_else(|| {
            Error::Invalid(
                "a baseline was given, but the run records no training data to scale from".into(),
            )
        })?;
        if p.frame == Some("world") {
            return Err(Error::Invalid(
                "a baseline cannot rescale world x, y, z (they are not measured from the rig); \
                 use a run that predicts distance or camera-2 x, y, z"
                    .into(),
            ));
        }
        let factor = t.baseline_factor(baseline_m)?;
        p.distance_m *= factor;
        if let Some(xyz) = &mut p.xyz_m {
            xyz.iter_mut().for_each(|v| *v *= factor);
        }
        p.baseline_factor = Some(factor);
        Ok(())
    }

    /// The rig a pair to predict comes from: `rig` as given, else the run's only training rig.
    /// Refuses a rig the run was not trained on; runs without a record accept any.
    pub fn check_rig(&self, rig: Option<&str>) -> Result<Option<String>> {
        let Some(t) = &self.config.training_data else {
            return Ok(rig.map(str::to_string));
        };
        match rig {
            Some(r) => {
                t.check_rigs(&[r.to_string()], &format!("this pair (--rig {r})"))?;
                Ok(Some(r.to_string()))
            }
            None => Ok(match t.rigs.as_slice() {
                [only] => Some(only.clone()),
                _ => None,
            }),
        }
    }

    /// Predict from one preprocessed, combined input tensor (CHW, the run's `input_shape`): the
    /// network's answer for it alone (no mirror average).
    pub fn predict_input(&self, x: Vec<f32>) -> Result<Prediction> {
        let mut p = self.predict_inputs(x, None, None)?;
        if p.verdict.verdict == VerdictKind::NoAnswer {
            p.interval_m = None;
        }
        Ok(p)
    }

    /// The network's answer for `x`, averaged with its answer for `mirrored` (the same pair's
    /// mirror image) when given.
    fn predict_inputs(
        &self,
        x: Vec<f32>,
        mirrored: Option<Vec<f32>>,
        stereo: Option<StereoEvidence>,
    ) -> Result<Prediction> {
        let mirror_average = mirrored.is_some();
        let stereo = match stereo {
            Some(s) => s,
            None => self.stereo_evidence(&x)?,
        };
        let (mut v, hidden) = self.forward_one(x)?;
        let features = match mirrored {
            Some(m) => {
                let (vm, hidden_m) = self.forward_one(m)?;
                let apart = interval::disagreement(v[0], vm[0]);
                v.iter_mut()
                    .zip(vm)
                    .for_each(|(a, b)| *a = geometric_mean(*a, b));
                interval::features(&hidden, Some(&hidden_m), Some(apart))
            }
            None => interval::features(&hidden, None, None),
        };
        let mut disparity_px = None;
        let mut converted_with = None;
        let (distance_m, xyz_m, frame) = match self.config.setup.target {
            Target::Distance => (v[0], None, None),
            Target::Disparity => {
                let reference = self.reference_rig()?;
                disparity_px = Some(v[0] * self.view_width() as f64);
                converted_with = Some(reference);
                (reference.distance_m(v[0]), None, None)
            }
            t => (
                norm(&v[..3]),
                Some([v[0], v[1], v[2]]),
                Some(if t == Target::XyzWorld {
                    "world"
                } else {
                    "camera2"
                }),
            ),
        };
        let warnings: Vec<Warning> = self.answer_warning(distance_m).into_iter().collect();
        // Kept whatever the verdict: the photo path may judge again with the photos'
        // baseline; the callers drop the interval of a refused answer.
        let interval_m = self
            .interval
            .as_ref()
            .and_then(|head| head.interval_m(distance_m, &features));
        let pair_check = self.pair_check.as_ref().and_then(|h| h.score(&features));
        let judged = Judged {
            network_m: distance_m,
            baseline_factor: None,
            interval_half_width: half_width(interval_m, distance_m),
            same_photo: false,
            pair_check,
            zoom: None,
            mirror_test: true,
        };
        let verdict = self.judge(stereo, judged, &warnings);
        Ok(Prediction {
            distance_m,
            xyz_m,
            frame,
            warnings,
            matched_camera: None,
            baseline_factor: None,
            zoom: None,
            mirror_average,
            interval_m,
            pair_check,
            disparity_px,
            converted_with,
            verdict,
        })
    }

    /// Refuse a combined input that is not the run's `input_shape`.
    fn check_input_len(&self, x: &[f32]) -> Result<()> {
        let [c, h, w] = self.config.input_shape;
        if x.len() == c * h * w {
            return Ok(());
        }
        Err(Error::Invalid(format!(
            "input has {} values but the run's network takes {c}×{h}×{w}",
            x.len()
        )))
    }

    /// What block matching finds between the two views of a combined input.
    fn stereo_evidence(&self, x: &[f32]) -> Result<StereoEvidence> {
        self.check_input_len(x)?;
        let [a, b] = verdict::views_of_input(x, self.config.input_shape, &self.config.setup.prep);
        Ok(StereoEvidence::measure(&a, &b))
    }

    /// The verdict on an answer for views with evidence `stereo`
    /// ([`crate::verdict::judge`]).
    fn judge(&self, stereo: StereoEvidence, judged: Judged, warnings: &[Warning]) -> Verdict {
        let training = self.config.training_data.as_ref();
        let view_width = self.view_width();
        verdict::judge(
            stereo,
            &Answer {
                network_m: judged.network_m,
                baseline_factor: judged.baseline_factor,
                geometry: training.and_then(|t| TrainedGeometry::of(t, view_width)),
                parallel: training.is_some_and(verdict::parallel_only),
                warnings,
                interval_half_width: judged.interval_half_width,
                same_photo: judged.same_photo,
                pair_check: judged.pair_check,
                zoom: judged.zoom,
                mirror_test: judged.mirror_test,
            },
        )
    }

    /// The network's denormalised outputs for one preprocessed input, and the activations
    /// of its last hidden layer.
    fn forward_one(&self, x: Vec<f32>) -> Result<(Vec<f64>, Vec<f32>)> {
        self.check_input_len(&x)?;
        let [c, h, w] = self.config.input_shape;
        let device = infer_device();
        let input = Tensor::<4>::from_data(TensorData::new(x, [1, c, h, w]), &device);
        let (hidden, out) = self.net.forward_with_hidden(input);
        let values = |t: Tensor<2>| {
            t.into_data()
                .try_into_vec::<f32>()
                .map_err(|e| Error::Invalid(format!("reading the prediction failed: {e:?}")))
        };
        let out = values(out)?;
        Ok((self.config.normalisation.denormalise(&out), values(hidden)?))
    }
}

/// A photo pair as the network takes it.
struct PhotoInput {
    /// The combined input.
    combined: Vec<f32>,
    /// The pair's mirror image, for runs that average over it.
    mirrored: Option<Vec<f32>>,
}

/// What a verdict reads of an answer besides the views and the warnings.
#[derive(Debug, Clone, Copy)]
struct Judged {
    /// The network's distance on the training rig, before any baseline factor, metres.
    network_m: f64,
    /// The photo rig's (or the pair's) factor to it, when one applies.
    baseline_factor: Option<f64>,
    /// The interval's upper end's distance above the answer, a fraction.
    interval_half_width: Option<f64>,
    /// Whether the two photo files hold the same bytes ([`verdict::Answer::same_photo`]).
    same_photo: bool,
    /// The pair check's score ([`verdict::Answer::pair_check`]).
    pair_check: Option<PairScore>,
    /// The photos' zoom ([`verdict::Answer::zoom`]).
    zoom: Option<f64>,
    /// Whether the views may be a copy and its mirror ([`verdict::Answer::mirror_test`]).
    mirror_test: bool,
}

/// An interval's upper end's distance above `answer_m`, a fraction.
fn half_width(interval: Option<[f64; 2]>, answer_m: f64) -> Option<f64> {
    interval.map(|[_, high]| high / answer_m - 1.0)
}

/// Whether two files hold the same bytes (one photo given twice, maybe under two names).
fn same_contents(first: &Path, second: &Path) -> Result<bool> {
    if first == second {
        return Ok(true);
    }
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).map_err(Error::io(p));
    if size(first)? != size(second)? {
        return Ok(false);
    }
    let read = |p: &Path| std::fs::read(p).map_err(Error::io(p));
    Ok(read(first)? == read(second)?)
}

/// The length of an answer: the distance itself, or the norm of x, y, z.
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// `√(a·b)`, the mean in log space of two distance answers; a non-positive answer (a linear
/// output layer can give one) makes it meaningless, so then the plain mean.
fn geometric_mean(a: f64, b: f64) -> f64 {
    if a > 0.0 && b > 0.0 {
        (a * b).sqrt()
    } else {
        0.5 * (a + b)
    }
}
