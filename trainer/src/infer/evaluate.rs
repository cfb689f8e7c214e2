//! Evaluating a trained run on datasets: every pair's answer, verdict and interval, the error
//! report, the verdict shares and the intervals' coverage; and fitting an interval head on
//! held-out pairs, which reads the same answers.

use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

use super::{Judged, Trained, geometric_mean, half_width, norm};
use crate::Result;
use crate::domain::{self, OutsideRange, Warning};
use crate::group::{self, GroupedReport};
use crate::heads::Heads;
use crate::interval::{self, Coverage, IntervalHead};
use crate::loader::{self, LoaderConfig, Mirror, Sample};
use crate::metrics::{Report, per_axis};
use crate::pair_check::{self, PairCheckHead, PairScore};
use crate::target::{RigScale, Target, camera2_to_world};
use crate::train::forward_samples;
use crate::verdict::{Verdict, VerdictKind, VerdictShares};

/// `eval`'s answer: the error report plus what the evaluated data has that the training data
/// did not.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation<R> {
    /// The errors ([`Report`] or [`GroupedReport`]); its fields sit at the top level of the
    /// JSON.
    #[serde(flatten)]
    pub report: R,
    /// Predictions outside the training data's distance range (`None` for old runs).
    pub outside_training_range: Option<OutsideRange>,
    /// Differences between the evaluated data's images and cameras and the training data's.
    pub warnings: Vec<Warning>,
    /// Whether each prediction is the mean of the network's answers for the pair and for its
    /// mirror image ([`Trained::mirror_average`]).
    pub mirror_average: bool,
    /// How the answers were judged ([`crate::verdict`]).
    pub verdicts: VerdictShares,
    /// How often the true distance lay inside the stated interval (runs with an interval
    /// head).
    pub interval: Option<Coverage>,
    /// Every pair's answer, in dataset order (`eval --predictions` writes them as CSV; not in
    /// the JSON, whose size must not grow with the dataset).
    #[serde(skip)]
    pub pairs: Vec<PairAnswer>,
}

/// One evaluated pair: what it is, its true and its predicted distance.
#[derive(Debug, Clone, PartialEq)]
pub struct PairAnswer {
    /// The pair's label file.
    pub label: PathBuf,
    /// The target's name.
    pub target: String,
    /// True distance from camera 2, metres.
    pub true_m: f64,
    /// Predicted distance from camera 2 (for x, y, z runs the norm of the answer), metres.
    pub predicted_m: f64,
    /// The answer's verdict.
    pub verdict: VerdictKind,
    /// The stated interval, metres (runs with an interval head).
    pub interval_m: Option<[f64; 2]>,
}

impl PairAnswer {
    /// The CSV `eval --predictions` writes: a header, then one line per pair (label path,
    /// target, verdict, true and predicted distance, signed error in metres and percent, the
    /// interval's ends — empty without an interval head).
    pub fn csv(answers: &[PairAnswer]) -> String {
        let mut out = String::from(
            "label,target,verdict,true_m,predicted_m,error_m,error_percent,interval_low_m,\
             interval_high_m\n",
        );
        for a in answers {
            let error = a.predicted_m - a.true_m;
            let [low, high] = a.interval_m.map_or([String::new(), String::new()], |i| {
                i.map(|v| format!("{v:.6}"))
            });
            out.push_str(&format!(
                "{},{},{},{:.6},{:.6},{:.6},{:.4},{low},{high}\n",
                csv_field(&a.label.display().to_string()),
                csv_field(&a.target),
                a.verdict.name(),
                a.true_m,
                a.predicted_m,
                error,
                100.0 * error / a.true_m
            ));
        }
        out
    }
}

/// A CSV field, quoted when it holds a comma, quote or line break (a path may).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Each sample's [`PairAnswer`] from its prediction, verdict and interval.
fn pair_answers(
    samples: &[Sample],
    preds: &[Vec<f64>],
    verdicts: &[Verdict],
    intervals: &[Option<[f64; 2]>],
) -> Vec<PairAnswer> {
    samples
        .iter()
        .zip(preds)
        .zip(verdicts.iter().zip(intervals))
        .map(|((s, p), (v, interval))| PairAnswer {
            label: s.pair.label.clone(),
            target: s.pair.target.clone(),
            true_m: s.pair.distance_m,
            predicted_m: norm(p),
            verdict: v.verdict,
            interval_m: *interval,
        })
        .collect()
}

impl<R> Evaluation<R> {
    /// The lines `eval` prints after its table: the distance-range count and the warnings.
    pub fn notes(&self) -> String {
        let mut s = String::new();
        if self.mirror_average {
            s += "each prediction: the mean of the network's answers for the pair and for its \
                  mirror image (--no-mirror-average: the pair alone)\n";
        }
        s += &format!("{}\n", self.verdicts.line());
        if let Some(c) = &self.interval {
            s += &format!("{}\n", c.line());
        }
        if let Some(o) = &self.outside_training_range {
            let lead = if o.count > 0 { "warning: " } else { "" };
            s += &format!("{lead}{}\n", o.message);
        }
        for w in &self.warnings {
            s += &format!("warning: {}\n", w.message);
        }
        s
    }
}

/// Per pair its raw interval features ([`interval::features`]).
type Features = Vec<Vec<f64>>;

impl Trained {
    /// Predictions for samples in order: the pair's, or with [`Trained::mirror_average`] the
    /// geometric mean of the pair's and its mirror image's; with `features`, each pair's
    /// interval features too ([`interval::features`]; else none).
    fn predict_all(
        &self,
        samples: &Arc<Vec<Sample>>,
        loader: LoaderConfig,
        features: bool,
    ) -> Result<(Vec<Vec<f64>>, Features)> {
        let plain = forward_samples(
            &self.net,
            &self.config,
            samples,
            loader,
            Mirror::Off,
            features,
        )?;
        if !self.mirror_average {
            let x = plain
                .hidden
                .iter()
                .map(|h| interval::features(h, None, None))
                .collect();
            return Ok((plain.preds, x));
        }
        let mirrored = forward_samples(
            &self.net,
            &self.config,
            samples,
            loader,
            Mirror::All,
            features,
        )?;
        let x = plain
            .hidden
            .iter()
            .zip(&mirrored.hidden)
            .zip(plain.preds.iter().zip(&mirrored.preds))
            .map(|((h, hm), (p, m))| {
                interval::features(h, Some(hm), Some(interval::disagreement(p[0], m[0])))
            })
            .collect();
        let preds = plain
            .preds
            .iter()
            .zip(&mirrored.preds)
            .map(|(p, m)| {
                p.iter()
                    .zip(m)
                    .map(|(&a, &b)| geometric_mean(a, b))
                    .collect()
            })
            .collect();
        Ok((preds, x))
    }

    /// Fit and calibrate the heads for this network on `samples` — pairs it did not train
    /// on, such as its run's validation pairs: the interval ([`crate::interval`]) and, with at
    /// least [`pair_check::MIN_PAIRS`] pairs, the pair check ([`crate::pair_check`]). The
    /// pairs run through the network once for both.
    pub fn fit_heads(&self, samples: &Arc<Vec<Sample>>, loader: LoaderConfig) -> Result<Heads> {
        let (preds, features) = self.predict_all(samples, loader, true)?;
        let answers = self.answers(samples, preds)?;
        let errors: Vec<f64> = answers
            .metres
            .iter()
            .zip(&answers.truths)
            .map(|(p, t)| (norm(p) / norm(t)).ln())
            .collect();
        let interval =
            IntervalHead::fit(&features, &errors, self.hidden_units(), self.mirror_average)?;
        let pair_check = if samples.len() >= pair_check::MIN_PAIRS {
            Some(self.fit_pair_check(samples, &features, loader)?)
        } else {
            None
        };
        Ok(Heads {
            interval,
            pair_check,
        })
    }

    /// The pair check on `samples` (whose features are `valid`) against two inputs made from
    /// each that have no answer: the pair with its views swapped, and its view 1 with view 2
    /// of the pair half the list away (another room or draw).
    fn fit_pair_check(
        &self,
        samples: &Arc<Vec<Sample>>,
        valid: &Features,
        loader: LoaderConfig,
    ) -> Result<PairCheckHead> {
        let n = samples.len();
        let made = |make: &dyn Fn(usize) -> Sample| -> Arc<Vec<Sample>> {
            Arc::new((0..n).map(make).collect())
        };
        let swapped = made(&|i| {
            let mut s = samples[i].clone();
            s.pair.images.swap(0, 1);
            s
        });
        let two_scenes = made(&|i| {
            let mut s = samples[i].clone();
            s.pair.images[1] = samples[(i + n / 2) % n.max(1)].pair.images[1].clone();
            s
        });
        let features = |set: &Arc<Vec<Sample>>| -> Result<Features> {
            Ok(self.predict_all(set, loader, true)?.1)
        };
        PairCheckHead::fit(
            valid,
            &features(&swapped)?,
            &features(&two_scenes)?,
            self.hidden_units(),
            self.mirror_average,
        )
    }

    /// Each pair's interval ([`IntervalHead::interval_m`]), `None` without a head.
    fn intervals(&self, answers: &Answers, features: &[Vec<f64>]) -> Vec<Option<[f64; 2]>> {
        answers
            .metres
            .iter()
            .enumerate()
            .map(|(i, p)| match (&self.interval, features.get(i)) {
                (Some(head), Some(x)) => head.interval_m(norm(p), x),
                _ => None,
            })
            .collect()
    }

    /// Check evaluation pairs against the training data before predicting them: refuse pairs of
    /// a rig the run was not trained on, list differing image sizes, aspects and intrinsics.
    fn check_data(
        &self,
        data: &[PathBuf],
        pairs: &[dataset::reader::PairEntry],
    ) -> Result<Vec<Warning>> {
        let Some(t) = &self.config.training_data else {
            return Ok(Vec::new());
        };
        let survey = domain::survey(pairs)?;
        let names: Vec<String> = data.iter().map(|d| d.display().to_string()).collect();
        t.check_rigs(&survey.rigs, &format!("--data {}", names.join(" ")))?;
        Ok(match &survey.images {
            Some(images) => t.images.differences(images, "the evaluated data"),
            None => Vec::new(),
        })
    }

    /// The note that some pairs were answered for their own baseline ([`Answers::rescaled`]).
    fn rescaled_warning(&self, answers: &Answers) -> Option<Warning> {
        let t = self.config.training_data.as_ref()?;
        let [lo, hi] = t.baseline_m?;
        (answers.rescaled > 0).then(|| Warning {
            kind: "baseline_scaled",
            message: format!(
                "{} of {} pairs have a baseline outside the training {}: their answers are \
                 scaled by their own baseline over {:.2} m, as predict --baseline does",
                answers.rescaled,
                answers.network.len(),
                if t.baselines_vary() {
                    format!("rigs' {lo:.2}–{hi:.2} m")
                } else {
                    format!("rig's {:.2} m", 0.5 * (lo + hi))
                },
                0.5 * (lo + hi)
            ),
            input: serde_json::json!(answers.rescaled),
            training: serde_json::json!([lo, hi]),
        })
    }

    fn outside_range(&self, answers: &Answers) -> Option<OutsideRange> {
        let t = self.config.training_data.as_ref()?;
        let distances: Vec<f64> = answers.network.iter().map(|(m, _)| *m).collect();
        Some(t.outside_range(&distances))
    }

    /// The network's outputs for `samples` as distances: metres on each pair's own rig (a
    /// disparity run's through each label's camera and baseline; a distance run's scaled by
    /// the label's baseline over the training one when that lies outside the training rigs',
    /// as `predict --baseline` does), the truths beside them, and what each verdict reads.
    fn answers(&self, samples: &[Sample], preds: Vec<Vec<f64>>) -> Result<Answers> {
        let target = self.config.setup.target;
        if target != Target::Disparity {
            let mut answers = Answers {
                target,
                truths: samples.iter().map(|s| s.target.clone()).collect(),
                metres: Vec::with_capacity(preds.len()),
                network: Vec::with_capacity(preds.len()),
                rescaled: 0,
            };
            for (s, p) in samples.iter().zip(preds) {
                let factor = match target {
                    Target::Distance => self.foreign_baseline_factor(s)?,
                    _ => None,
                };
                answers.rescaled += usize::from(factor.is_some());
                answers.network.push((norm(&p), factor));
                answers
                    .metres
                    .push(p.iter().map(|v| v * factor.unwrap_or(1.0)).collect());
            }
            return Ok(answers);
        }
        let reference = self.reference_rig()?;
        let mut answers = Answers {
            target: Target::Distance,
            metres: Vec::with_capacity(preds.len()),
            truths: Vec::with_capacity(preds.len()),
            network: Vec::with_capacity(preds.len()),
            rescaled: 0,
        };
        for (s, p) in samples.iter().zip(&preds) {
            let own = RigScale::of_label(&s.pair.load_label()?, &s.pair.label)?;
            let (network_m, metres) = (reference.distance_m(p[0]), own.distance_m(p[0]));
            answers.metres.push(vec![metres]);
            answers.truths.push(vec![s.pair.distance_m]);
            answers.network.push((network_m, Some(metres / network_m)));
        }
        Ok(answers)
    }

    /// A distance run's factor for a pair whose label gives a baseline outside the training
    /// rigs' ([`crate::domain::TrainingData::foreign_baseline_factor`]); `None` for runs or
    /// labels that record no baseline.
    fn foreign_baseline_factor(&self, sample: &Sample) -> Result<Option<f64>> {
        let Some(t) = self.config.training_data.as_ref() else {
            return Ok(None);
        };
        let label = sample.pair.load_label()?;
        Ok(label
            .rig
            .and_then(|r| r.baseline_m)
            .and_then(|b| t.foreign_baseline_factor(b)))
    }

    /// Every sample's verdict: its views' evidence (the pair preprocessed as for the
    /// network) judged with its answer, the answer's range warning and the data's `warnings`.
    fn judge_samples(
        &self,
        samples: &[Sample],
        answers: &Answers,
        intervals: &[Option<[f64; 2]>],
        pair_checks: &[Option<PairScore>],
        warnings: &[Warning],
    ) -> Result<Vec<Verdict>> {
        use rayon::prelude::*;
        samples
            .par_iter()
            .zip(answers.network.par_iter().zip(pair_checks))
            .zip(answers.metres.par_iter().zip(intervals))
            .map(
                |((s, (&(network_m, factor), pair_check)), (metres, interval))| {
                    let [first, second] = &s.pair.images;
                    let x = self.config.setup.prep.load_pair(first, second)?;
                    let stereo = self.stereo_evidence(&x)?;
                    let mut all = warnings.to_vec();
                    all.extend(self.answer_warning(network_m));
                    let judged = Judged {
                        network_m,
                        baseline_factor: factor,
                        interval_half_width: half_width(*interval, norm(metres)),
                        same_photo: false,
                        pair_check: *pair_check,
                        zoom: None,
                        // A dataset's pairs are two cameras' by their labels.
                        mirror_test: false,
                    };
                    Ok(self.judge(stereo, judged, &all))
                },
            )
            .collect()
    }

    /// Evaluate on every pair of the given datasets. Pairs of a rig the run was not trained on
    /// are refused before any prediction.
    pub fn evaluate(&self, data: &[PathBuf], loader: LoaderConfig) -> Result<Evaluation<Report>> {
        let pairs = dataset::reader::list_pairs_all(data)?;
        let judged = self.judge_pairs(data, pairs, loader)?;
        let (preds, truths) = (&judged.answers.metres, &judged.answers.truths);
        let mut report = Report::compute(judged.answers.target, preds, truths);
        if self.config.setup.target == Target::XyzCamera {
            let mut world_preds = Vec::with_capacity(preds.len());
            let mut world_truths = Vec::with_capacity(preds.len());
            for (s, p) in judged.samples.iter().zip(preds) {
                let label = s.pair.load_label()?;
                world_preds.push(camera2_to_world(&label, &s.pair.label, p)?.to_vec());
                world_truths.push(label.cameras[1].target_offset_world.to_vec());
            }
            report.per_axis_world = Some(per_axis(&world_preds, &world_truths));
        }
        Ok(self.evaluation(report, judged))
    }

    /// Evaluate on every pair, grouped by the label field `key` (a dotted path, see
    /// `docs/training.md`). Every label is read first, so a missing key fails before any
    /// prediction.
    pub fn evaluate_by(
        &self,
        data: &[PathBuf],
        key: &str,
        loader: LoaderConfig,
    ) -> Result<Evaluation<GroupedReport>> {
        group::check_key(key)?;
        let pairs = dataset::reader::list_pairs_all(data)?;
        let values = pairs
            .iter()
            .map(|p| group::read_value(&p.label, key))
            .collect::<Result<Vec<_>>>()?;
        let judged = self.judge_pairs(data, pairs, loader)?;
        let (preds, truths) = (&judged.answers.metres, &judged.answers.truths);
        let report = GroupedReport::compute(judged.answers.target, key, &values, preds, truths);
        Ok(self.evaluation(report, judged))
    }

    /// Every pair's answer, verdict and interval: the data checked against the training data,
    /// the network run over it, each answer judged.
    fn judge_pairs(
        &self,
        data: &[PathBuf],
        pairs: Vec<dataset::reader::PairEntry>,
        loader: LoaderConfig,
    ) -> Result<JudgedPairs> {
        let warnings = self.check_data(data, &pairs)?;
        let samples = Arc::new(loader::samples(pairs, self.config.setup.target)?);
        let heads = self.interval.is_some() || self.pair_check.is_some();
        let (preds, features) = self.predict_all(&samples, loader, heads)?;
        let answers = self.answers(&samples, preds)?;
        let mut warnings = warnings;
        warnings.extend(self.rescaled_warning(&answers));
        let mut intervals = self.intervals(&answers, &features);
        let pair_checks: Vec<Option<PairScore>> = (0..samples.len())
            .map(|i| {
                let head = self.pair_check.as_ref()?;
                head.score(features.get(i)?)
            })
            .collect();
        let verdicts =
            self.judge_samples(&samples, &answers, &intervals, &pair_checks, &warnings)?;
        drop_refused(&mut intervals, &verdicts);
        Ok(JudgedPairs {
            samples,
            answers,
            verdicts,
            intervals,
            warnings,
        })
    }

    /// The evaluation of judged pairs with their error report.
    fn evaluation<R>(&self, report: R, judged: JudgedPairs) -> Evaluation<R> {
        let JudgedPairs {
            samples,
            answers,
            verdicts,
            intervals,
            warnings,
        } = judged;
        let (preds, truths) = (&answers.metres, &answers.truths);
        Evaluation {
            report,
            outside_training_range: self.outside_range(&answers),
            verdicts: VerdictShares::compute(&verdicts, preds, truths),
            interval: coverage(&intervals, &answers, &verdicts),
            pairs: pair_answers(&samples, preds, &verdicts, &intervals),
            warnings,
            mirror_average: self.mirror_average,
        }
    }
}

/// Pairs run through the network and judged ([`Trained::judge_pairs`]).
struct JudgedPairs {
    samples: Arc<Vec<Sample>>,
    answers: Answers,
    verdicts: Vec<Verdict>,
    /// Per pair the interval, `None` for refused pairs and without a head.
    intervals: Vec<Option<[f64; 2]>>,
    /// The data's differences from the training data.
    warnings: Vec<Warning>,
}

/// An evaluation's answers as distances ([`Trained::answers`]).
struct Answers {
    /// What `metres` and `truths` hold: the run's target, or the distance for disparity runs.
    target: Target,
    /// Per pair the answer, metres (x, y, z runs: three values).
    metres: Vec<Vec<f64>>,
    /// Per pair the truth, in the same units.
    truths: Vec<Vec<f64>>,
    /// Per pair what the verdict reads: the distance on the run's reference rig and the
    /// factor to the pair's own rig, when one applies.
    network: Vec<(f64, Option<f64>)>,
    /// Pairs of a distance run answered for their own baseline, outside the training rigs'.
    rescaled: usize,
}

/// No interval for refused pairs: a `no_answer` states no distance.
fn drop_refused(intervals: &mut [Option<[f64; 2]>], verdicts: &[Verdict]) {
    for (i, v) in intervals.iter_mut().zip(verdicts) {
        if v.verdict == VerdictKind::NoAnswer {
            *i = None;
        }
    }
}

/// How often the pairs' truths lay in their intervals ([`Coverage::compute`]).
fn coverage(
    intervals: &[Option<[f64; 2]>],
    answers: &Answers,
    verdicts: &[Verdict],
) -> Option<Coverage> {
    let answers_m: Vec<f64> = answers.metres.iter().map(|p| norm(p)).collect();
    let truths_m: Vec<f64> = answers.truths.iter().map(|t| norm(t)).collect();
    let ok: Vec<bool> = verdicts
        .iter()
        .map(|v| v.verdict == VerdictKind::Ok)
        .collect();
    Coverage::compute(intervals, &answers_m, &truths_m, &ok)
}
