//! Setting up a run (pairs, split, normalisation, input shape) and the training loop with
//! validation, metrics, checkpoints, resume and the MAPE goal.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use dataset::splitmix64;
use dataset::write_atomic;

use crate::domain::TrainingData;
use crate::loader::{self, BatchStream, LoaderConfig, Mirror, Sample};
use crate::loss::{Loss, ToMetres};
use crate::metrics::{Report, relative_error};
use crate::model::Net;
pub use crate::run::RunSetup;
use crate::run::{MetricsLine, Progress, RUN_SCHEMA, RunConfig, RunDir, read_model, write_json};
use crate::target::{Normalisation, Target};
use crate::{Error, Result};

/// The pairs of a run, split and with targets.
pub struct RunData {
    /// Training samples.
    pub train: Arc<Vec<Sample>>,
    /// Validation samples.
    pub val: Arc<Vec<Sample>>,
}

/// List the datasets, read targets and split.
pub fn load_data(data: &[PathBuf], target: Target, val_fraction: f64) -> Result<RunData> {
    let pairs = dataset::reader::list_pairs_all(data)?;
    let all = loader::samples(pairs, target)?;
    let (train, val) = loader::split(all, data, val_fraction);
    if train.is_empty() {
        return Err(Error::Invalid(format!(
            "no training pairs left after holding out {:.0} % for validation",
            val_fraction * 100.0
        )));
    }
    Ok(RunData {
        train: Arc::new(train),
        val: Arc::new(val),
    })
}

/// Mirror augmentation is for the distance and disparity targets only: a mirrored pair's x, y, z
/// would be in another camera's mirrored axes.
fn check_mirror(setup: &RunSetup) -> Result<()> {
    if setup.mirror && setup.target.outputs() != 1 {
        return Err(Error::Invalid(
            "mirror augmentation needs the distance or disparity target (a mirrored pair's x, y, \
             z would be in another camera's mirrored axes): use --mirror off"
                .into(),
        ));
    }
    Ok(())
}

/// Complete a setup: input shape from the first training image, normalisation from the
/// training targets, model checked against the input.
pub fn prepare(setup: RunSetup, data: &RunData) -> Result<RunConfig> {
    check_mirror(&setup)?;
    if setup.batch == 0 || setup.epochs == 0 {
        return Err(Error::Invalid(
            "batch size and epochs must be at least 1".into(),
        ));
    }
    if !(setup.lr.is_finite() && setup.lr > 0.0) {
        return Err(Error::Invalid("the learning rate must be > 0".into()));
    }
    if !(0.0..1.0).contains(&setup.val_fraction) {
        return Err(Error::Invalid(
            "the validation fraction must be in [0, 1)".into(),
        ));
    }
    if setup.loss == Loss::Msle && setup.target.outputs() != 1 {
        return Err(Error::Invalid(
            "msle needs positive targets: use it with --target distance or disparity".into(),
        ));
    }
    setup.prep.validate()?;
    let first = &data.train[0].pair.images[0];
    let size = image::image_dimensions(first).map_err(|e| dataset::Error::Image {
        path: first.clone(),
        message: format!("cannot read the image size: {e}"),
    })?;
    let input_shape = setup.prep.input_shape(size.0, size.1)?;
    setup.model.check(input_shape)?;
    let normalisation = match &setup.init_from {
        // Fine-tuning keeps the normalisation the weights were trained with.
        Some(other) => {
            let other_dir = RunDir::new(other);
            let base = other_dir.load_config()?;
            if base.setup.model != setup.model
                || base.input_shape != input_shape
                || base.setup.target != setup.target
            {
                return Err(Error::Run {
                    path: other.clone(),
                    message: format!(
                        "--init needs the same model, input shape and target: that run has {} with \
                         input {:?} and target {:?}, this one {} with input {:?} and target {:?}",
                        base.setup.model_name,
                        base.input_shape,
                        base.setup.target,
                        setup.model_name,
                        input_shape,
                        setup.target
                    ),
                });
            }
            base.normalisation
        }
        None => {
            let targets: Vec<Vec<f64>> = data.train.iter().map(|s| s.target.clone()).collect();
            Normalisation::fit(
                &targets,
                setup.target.outputs(),
                setup.model.output_activation,
                &setup.target.positive_outputs(),
            )?
        }
    };
    let training_data = Some(TrainingData::survey(&data.train, setup.target)?);
    Ok(RunConfig {
        schema: RUN_SCHEMA.into(),
        input_shape,
        normalisation,
        counts: [data.train.len(), data.val.len()],
        training_data,
        setup,
    })
}

/// Progress of one training step, for a progress bar.
#[derive(Debug, Clone)]
pub struct StepInfo {
    /// Epoch (0-based).
    pub epoch: u64,
    /// Batch within the epoch (1-based, done).
    pub batch: usize,
    /// Batches per epoch.
    pub batches: usize,
    /// Steps done.
    pub step: u64,
    /// Running mean training loss of this epoch.
    pub loss: f64,
    /// Running training MAPE of this epoch, percent.
    pub mape: f64,
    /// Training throughput of this session.
    pub samples_per_s: f64,
}

/// Options of one training session that are not part of the run's config.
#[derive(Debug, Clone, Copy)]
pub struct SessionOptions {
    /// Loader threads and prefetch depth.
    pub loader: LoaderConfig,
    /// Stop (with a checkpoint) after this many steps in total — to time-box a session; resume
    /// later with `--resume`.
    pub stop_after_steps: Option<u64>,
}

/// How a session ended.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Steps done in total.
    pub steps: u64,
    /// Epochs completed.
    pub epochs: u64,
    /// Training seconds in total.
    pub elapsed_s: f64,
    /// Whether the run is finished (else it was stopped and can be resumed).
    pub finished: bool,
    /// Seconds until validation MAPE first reached the goal, if it did.
    pub goal_reached_s: Option<f64>,
    /// Last validation MAPE.
    pub last_val_mape: Option<f64>,
    /// Last metrics line.
    pub last: Option<MetricsLine>,
}

/// Callbacks of a session (progress bar, log lines).
pub trait Observer {
    /// After every step.
    fn step(&mut self, _info: &StepInfo) {}
    /// After every validation.
    fn validated(&mut self, _line: &MetricsLine) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

/// The training device: burn's flex CPU backend with autodiff.
pub fn train_device() -> Device {
    Device::flex().autodiff()
}

/// The inference device: flex without autodiff.
pub fn infer_device() -> Device {
    Device::flex()
}

/// Build a fresh model for `config` (seeded), with weights from `init_from` if given.
pub fn fresh_model(config: &RunConfig, device: &Device) -> Result<Net> {
    device.seed(config.setup.seed);
    let net =
        config
            .setup
            .model
            .build(config.input_shape, config.setup.target.outputs(), device)?;
    match &config.setup.init_from {
        Some(other) => {
            let other = RunDir::new(other);
            let path = if other.model().is_file() {
                other.model()
            } else {
                other.checkpoint().join("model.bpk")
            };
            read_model(net, &path)
        }
        None => Ok(net),
    }
}

/// Input and normalised target tensors of a batch.
fn batch_tensors(
    batch: &loader::Batch,
    config: &RunConfig,
    device: &Device,
) -> (Tensor<4>, Tensor<2>) {
    let [c, h, w] = config.input_shape;
    let x = Tensor::<4>::from_data(
        TensorData::new(batch.inputs.clone(), [batch.len, c, h, w]),
        device,
    );
    let k = config.setup.target.outputs();
    let y = Tensor::<2>::from_data(
        TensorData::new(
            config.normalisation.normalise(&batch.targets),
            [batch.len, k],
        ),
        device,
    );
    (x, y)
}

fn tensor_values(t: Tensor<2>) -> Result<Vec<f32>> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| Error::Invalid(format!("reading a tensor failed: {e:?}")))
}

/// Predictions (metres) for samples in order, plus the mean loss; with [`Mirror::All`] of every
/// pair's mirror image.
pub fn predict_samples(
    net: &Net,
    config: &RunConfig,
    samples: &Arc<Vec<Sample>>,
    loader: LoaderConfig,
    mirror: Mirror,
) -> Result<(Vec<Vec<f64>>, f64)> {
    let f = forward_samples(net, config, samples, loader, mirror, false)?;
    Ok((f.preds, f.loss))
}

/// What a pass of the network over samples gives ([`forward_samples`]).
pub(crate) struct Forwarded {
    /// Per sample the denormalised answer (metres, or the run's target).
    pub preds: Vec<Vec<f64>>,
    /// The mean loss.
    pub loss: f64,
    /// Per sample the last hidden layer's activations, when asked for.
    pub hidden: Vec<Vec<f32>>,
}

/// The network over samples in order (with [`Mirror::All`] their mirror images): answers, mean
/// loss and, with `keep_hidden`, the activations the output layer read.
pub(crate) fn forward_samples(
    net: &Net,
    config: &RunConfig,
    samples: &Arc<Vec<Sample>>,
    loader: LoaderConfig,
    mirror: Mirror,
    keep_hidden: bool,
) -> Result<Forwarded> {
    let device = infer_device();
    // No autodiff graph, batch norms folded (a no-op on a net folded already).
    let net = crate::fold::for_inference(net);
    let to_metres = ToMetres::new(&config.normalisation, &device);
    let order: Vec<usize> = (0..samples.len()).collect();
    let stream = BatchStream::new(
        samples.clone(),
        &config.setup.prep,
        config.input_shape,
        &order,
        config.setup.batch,
        0,
        loader,
        mirror,
    );
    let k = config.setup.target.outputs();
    let mut preds = Vec::with_capacity(samples.len());
    let mut hidden = Vec::new();
    let (mut loss_sum, mut n) = (0.0, 0usize);
    for batch in stream {
        let batch = batch?;
        let (x, y) = batch_tensors(&batch, config, &device);
        let (h, p) = net.forward_with_hidden(x);
        let loss = config
            .setup
            .loss
            .compute(p.clone(), y, &to_metres)
            .into_scalar::<f32>() as f64;
        loss_sum += loss * batch.len as f64;
        n += batch.len;
        let values = config.normalisation.denormalise(&tensor_values(p)?);
        preds.extend(values.chunks(k).map(<[f64]>::to_vec));
        if keep_hidden {
            let width = h.dims()[1];
            hidden.extend(tensor_values(h)?.chunks(width.max(1)).map(<[f32]>::to_vec));
        }
    }
    Ok(Forwarded {
        preds,
        loss: loss_sum / n.max(1) as f64,
        hidden,
    })
}

/// Evaluate a model on samples: the error report in metres and the mean loss.
pub fn evaluate(
    net: &Net,
    config: &RunConfig,
    samples: &Arc<Vec<Sample>>,
    loader: LoaderConfig,
) -> Result<(Report, f64)> {
    let (preds, loss) = predict_samples(net, config, samples, loader, Mirror::Off)?;
    let truths: Vec<Vec<f64>> = samples.iter().map(|s| s.target.clone()).collect();
    Ok((Report::compute(config.setup.target, &preds, &truths), loss))
}

/// Train (or resume) the run in `run`. A fresh run writes `config.json` first.
pub fn train(
    run: &RunDir,
    config: &RunConfig,
    data: &RunData,
    resume: bool,
    options: SessionOptions,
    observer: &mut dyn Observer,
) -> Result<Summary> {
    let device = train_device();
    let (net, optim, mut progress, history) = open_run(run, config, resume, &device)?;
    let summary = summary_so_far(config, &progress, &history);
    let mut session = Session {
        run,
        config,
        data,
        options,
        observer,
        history,
        summary,
    };
    if progress.finished {
        return Ok(session.summary);
    }
    // The goal may hold before any training (a fine-tune from weights that already
    // generalise): measure the starting point, and stop at once if it is met.
    if !resume
        && config.setup.until_mape.is_some()
        && session.goal_before_training(&net, &optim, &mut progress)?
    {
        return Ok(session.summary);
    }
    session.train_epochs(net, optim, progress, &device)
}

/// The model, optimiser, progress and metrics a session starts from: the checkpoint's and the
/// metrics written up to it when resuming (later lines are redone), else a fresh model after
/// writing `config.json`. The kept metrics are written back either way.
fn open_run(
    run: &RunDir,
    config: &RunConfig,
    resume: bool,
    device: &Device,
) -> Result<(Net, ModuleOptimizer, Progress, Vec<MetricsLine>)> {
    let mut net = fresh_model(config, device)?;
    let mut optim: ModuleOptimizer = config.setup.optimiser.build();
    let mut progress = Progress::start();
    let mut history: Vec<MetricsLine> = Vec::new();
    if resume {
        let (n, o, p) = run.load_checkpoint(net, optim)?;
        (net, optim, progress) = (n, o, p);
        if let Ok(text) = std::fs::read_to_string(run.metrics()) {
            history = text
                .lines()
                .filter_map(|l| serde_json::from_str::<MetricsLine>(l).ok())
                .filter(|l| l.step <= progress.step)
                .collect();
        }
    } else {
        std::fs::create_dir_all(&run.root).map_err(Error::io(&run.root))?;
        write_json(&run.config(), config)?;
    }
    write_metrics(&run.metrics(), &history)?;
    Ok((net, optim, progress, history))
}

/// The summary of a run as far as `progress` and `history` go.
fn summary_so_far(config: &RunConfig, progress: &Progress, history: &[MetricsLine]) -> Summary {
    Summary {
        steps: progress.step,
        epochs: progress.epoch,
        elapsed_s: progress.elapsed_s,
        finished: progress.finished,
        goal_reached_s: history
            .iter()
            .find(|l| goal_met(config, l.val_mape))
            .map(|l| l.elapsed_s),
        last_val_mape: history.last().and_then(|l| l.val_mape),
        last: history.last().cloned(),
    }
}

/// One training session: the run, its data and options, and the metrics and summary so far.
struct Session<'a> {
    run: &'a RunDir,
    config: &'a RunConfig,
    data: &'a RunData,
    options: SessionOptions,
    observer: &'a mut dyn Observer,
    history: Vec<MetricsLine>,
    summary: Summary,
}

/// Samples, loss and MAPE summed since the last metrics line.
type Sums = (f64, f64, usize);

/// The session's clock and sample count, for the steps' elapsed time and throughput.
struct Clock {
    start: Instant,
    base_elapsed: f64,
    samples: usize,
}

impl Session<'_> {
    /// Validate the untrained model; when it already meets the goal, finish the run (checkpoint,
    /// final weights, plots) and return `true`.
    fn goal_before_training(
        &mut self,
        net: &Net,
        optim: &ModuleOptimizer,
        progress: &mut Progress,
    ) -> Result<bool> {
        let line = validation_line(
            net,
            self.config,
            self.data,
            self.options.loader,
            progress,
            false,
            (0.0, 0.0, 0),
        )?;
        self.observer.validated(&line);
        self.summary.last_val_mape = line.val_mape;
        if goal_met(self.config, line.val_mape) {
            self.summary.goal_reached_s = Some(0.0);
        }
        self.history.push(line.clone());
        self.summary.last = Some(line);
        write_metrics(&self.run.metrics(), &self.history)?;
        if self.summary.goal_reached_s.is_none() {
            return Ok(false);
        }
        progress.finished = true;
        self.run.save_checkpoint(net, optim, progress)?;
        self.run.save_final(&net.valid())?;
        crate::plot::write_plots(self.run, &self.history, net)?;
        self.summary.finished = true;
        Ok(true)
    }

    /// The training samples of this session: mirrored pairs need camera 1's distance, read
    /// from the labels once per session.
    fn train_samples(&self) -> Result<Arc<Vec<Sample>>> {
        if !self.config.setup.mirror {
            return Ok(self.data.train.clone());
        }
        check_mirror(&self.config.setup)?;
        let mut samples = self.data.train.as_ref().clone();
        loader::add_mirror_targets(&mut samples, self.config.setup.target)?;
        Ok(Arc::new(samples))
    }

    /// The batches of the epoch in progress, from the batch it is at.
    fn epoch_stream(&self, samples: &Arc<Vec<Sample>>, progress: &Progress) -> BatchStream {
        let setup = &self.config.setup;
        let order = loader::epoch_order(self.data.train.len(), setup.seed, progress.epoch, true);
        let mirror = match setup.mirror {
            true => Mirror::Seeded(splitmix64(setup.seed ^ splitmix64(!progress.epoch))),
            false => Mirror::Off,
        };
        BatchStream::new(
            samples.clone(),
            &setup.prep,
            self.config.input_shape,
            &order,
            setup.batch,
            progress.batch_in_epoch as usize,
            self.options.loader,
            mirror,
        )
    }

    /// Train epoch by epoch until the run is done, the goal is met or the session's step limit
    /// is reached; then the final weights and plots (unless stopped).
    fn train_epochs(
        mut self,
        mut net: Net,
        mut optim: ModuleOptimizer,
        mut progress: Progress,
        device: &Device,
    ) -> Result<Summary> {
        let to_metres = ToMetres::new(&self.config.normalisation, device);
        let mut clock = Clock {
            start: Instant::now(),
            base_elapsed: progress.elapsed_s,
            samples: 0,
        };
        let mut sums: Sums = (progress.loss_sum, progress.mape_sum, progress.samples);
        let batches_per_epoch = self.batches_per_epoch();
        let mut stopped = false;
        let train_samples = self.train_samples()?;
        'epochs: while progress.epoch < self.config.setup.epochs {
            for batch in self.epoch_stream(&train_samples, &progress) {
                let batch = batch?;
                let (stepped, loss_value, mape) =
                    self.step(net, &mut optim, &batch, device, &to_metres, &progress)?;
                net = stepped;
                sums.0 += loss_value * batch.len as f64;
                sums.1 += 100.0 * mape;
                sums.2 += batch.len;
                clock.samples += batch.len;
                progress.step += 1;
                progress.batch_in_epoch += 1;
                progress.elapsed_s = clock.base_elapsed + clock.start.elapsed().as_secs_f64();
                self.observer.step(&StepInfo {
                    epoch: progress.epoch,
                    batch: progress.batch_in_epoch as usize,
                    batches: batches_per_epoch,
                    step: progress.step,
                    loss: sums.0 / sums.2.max(1) as f64,
                    mape: sums.1 / sums.2.max(1) as f64,
                    samples_per_s: clock.samples as f64 / clock.start.elapsed().as_secs_f64(),
                });
                match self.after_step(&net, &optim, &mut progress, &mut sums)? {
                    AfterStep::Go => {}
                    AfterStep::Done => break 'epochs,
                    AfterStep::Stopped => {
                        stopped = true;
                        break 'epochs;
                    }
                }
            }
        }
        if !stopped {
            // The last step saved the finished checkpoint; the final weights and plots remain.
            progress.finished = true;
            self.run.save_final(&net.valid())?;
            crate::plot::write_plots(self.run, &self.history, &net)?;
        }
        self.summary.steps = progress.step;
        self.summary.epochs = progress.epoch;
        self.summary.elapsed_s = progress.elapsed_s;
        self.summary.finished = progress.finished;
        Ok(self.summary)
    }

    fn batches_per_epoch(&self) -> usize {
        self.data.train.len().div_ceil(self.config.setup.batch)
    }

    /// One optimiser step on `batch` (dropout reseeded from the step, so a resumed run draws
    /// what the uninterrupted one would have): the stepped model, the batch's loss and its
    /// summed relative error. A loss that is not finite is an error.
    fn step(
        &self,
        net: Net,
        optim: &mut ModuleOptimizer,
        batch: &loader::Batch,
        device: &Device,
        to_metres: &ToMetres,
        progress: &Progress,
    ) -> Result<(Net, f64, f64)> {
        let setup = &self.config.setup;
        // Dropout draws from burn's global RNG: reseed per step so a resumed run draws
        // exactly what the uninterrupted one would have.
        device.seed(splitmix64(setup.seed ^ (progress.step + 1).rotate_left(17)));
        let (x, y) = batch_tensors(batch, self.config, device);
        let pred = net.forward(x);
        let loss = setup.loss.compute(pred.clone(), y, to_metres);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        let total_steps = setup.epochs * self.batches_per_epoch() as u64;
        let lr = setup.lr_schedule.rate(setup.lr, progress.step, total_steps);
        let net = optim.step(lr, net, grads);
        let loss_value = loss.into_scalar::<f32>() as f64;
        if !loss_value.is_finite() {
            return Err(Error::Invalid(format!(
                "the loss became {loss_value} at step {}: lower --lr or pick another loss",
                progress.step + 1
            )));
        }
        let k = setup.target.outputs();
        let p = self
            .config
            .normalisation
            .denormalise(&tensor_values(pred.detach())?);
        let mape: f64 = p
            .chunks(k)
            .zip(batch.targets.chunks(k))
            .map(|(p, t)| relative_error(p, t))
            .sum();
        Ok((net, loss_value, mape))
    }

    /// After a step: the epoch's end, validation (at the end of an epoch and every
    /// `val_every` steps) and checkpoints (when done, stopped, periodic or at an epoch's end).
    fn after_step(
        &mut self,
        net: &Net,
        optim: &ModuleOptimizer,
        progress: &mut Progress,
        sums: &mut Sums,
    ) -> Result<AfterStep> {
        let setup = &self.config.setup;
        let epoch_end = progress.batch_in_epoch as usize >= self.batches_per_epoch();
        if epoch_end {
            progress.epoch += 1;
            progress.batch_in_epoch = 0;
        }
        let validate =
            epoch_end || (setup.val_every > 0 && progress.step.is_multiple_of(setup.val_every));
        if validate {
            let line = validation_line(
                net,
                self.config,
                self.data,
                self.options.loader,
                progress,
                epoch_end,
                *sums,
            )?;
            *sums = (0.0, 0.0, 0);
            if self.summary.goal_reached_s.is_none() && goal_met(self.config, line.val_mape) {
                self.summary.goal_reached_s = Some(line.elapsed_s);
            }
            self.summary.last_val_mape = line.val_mape;
            self.observer.validated(&line);
            self.history.push(line.clone());
            self.summary.last = Some(line);
            write_metrics(&self.run.metrics(), &self.history)?;
        }
        let goal = self.summary.goal_reached_s.is_some() && setup.until_mape.is_some();
        let done = goal || progress.epoch >= setup.epochs;
        let stop = self
            .options
            .stop_after_steps
            .is_some_and(|s| progress.step >= s);
        let periodic =
            setup.checkpoint_every > 0 && progress.step.is_multiple_of(setup.checkpoint_every);
        if done {
            progress.finished = true;
        }
        if done || stop || periodic || epoch_end {
            (progress.loss_sum, progress.mape_sum, progress.samples) = *sums;
            self.run.save_checkpoint(net, optim, progress)?;
        }
        Ok(if done {
            AfterStep::Done
        } else if stop {
            AfterStep::Stopped
        } else {
            AfterStep::Go
        })
    }
}

/// What the session does after a step.
enum AfterStep {
    /// Train on.
    Go,
    /// The run is done (its epochs, or the goal).
    Done,
    /// The session's step limit is reached: stopped with a checkpoint, to be resumed.
    Stopped,
}

fn goal_met(config: &RunConfig, val_mape: Option<f64>) -> bool {
    matches!((config.setup.until_mape, val_mape), (Some(goal), Some(m)) if m <= goal)
}

fn validation_line(
    net: &Net,
    config: &RunConfig,
    data: &RunData,
    loader: LoaderConfig,
    progress: &Progress,
    epoch_end: bool,
    (loss_acc, mape_acc, seen): (f64, f64, usize),
) -> Result<MetricsLine> {
    let (val_loss, val_mape, val_mae_m) = if data.val.is_empty() {
        (None, None, None)
    } else {
        let (report, loss) = evaluate(net, config, &data.val, loader)?;
        (Some(loss), Some(report.mape_percent), Some(report.mae_m))
    };
    Ok(MetricsLine {
        epoch: if epoch_end {
            progress.epoch - 1
        } else {
            progress.epoch
        },
        step: progress.step,
        epoch_end,
        train_loss: (seen > 0).then(|| loss_acc / seen as f64),
        train_mape: (seen > 0).then(|| mape_acc / seen as f64),
        val_loss,
        val_mape,
        val_mae_m,
        elapsed_s: progress.elapsed_s,
    })
}

fn write_metrics(path: &Path, lines: &[MetricsLine]) -> Result<()> {
    let mut text = String::new();
    for l in lines {
        text += &serde_json::to_string(l).map_err(|e| Error::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        text.push('\n');
    }
    Ok(write_atomic(path, text.as_bytes())?)
}
