//! `parallax train`: train a distance network on parallax datasets.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use trainer::Loss;
use trainer::LrSchedule;
use trainer::MetricsLine;
use trainer::RunConfig;
use trainer::RunDir;
use trainer::Target;
use trainer::Trained;
use trainer::loader::LoaderConfig;
use trainer::train::{self, Observer, RunData, RunSetup, SessionOptions, StepInfo};

use super::choices::{LossArg, OptimiserArg, ScheduleArg, Switch, TargetArg};
use super::prep::PrepArgs;

/// Arguments of `parallax train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder (repeat to combine several).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Run folder to write (config.json, metrics.jsonl, checkpoint/, model.*, plots).
    #[arg(long)]
    pub out: PathBuf,
    /// Preset (stereo, parallax, thesis-a, thesis-b) or a JSON model file [default: stereo, or with
    /// --init the model, preprocessing and target of that run].
    #[arg(long)]
    pub model: Option<String>,
    /// What the network predicts (default: xyz-world for thesis-b, else distance).
    #[arg(long, value_enum)]
    pub target: Option<TargetArg>,
    /// Passes over the training pairs.
    #[arg(long, default_value_t = 10)]
    pub epochs: u64,
    /// Pairs per step.
    #[arg(long, default_value_t = 20)]
    pub batch: usize,
    /// Learning rate (default 0.001; 0.01 for sgd).
    #[arg(long)]
    pub lr: Option<f64>,
    /// Learning-rate schedule (cosine decays to 1 % of --lr at the last step) [default: cosine
    /// for the default `stereo` network, whose recipe it is; constant for the thesis presets and
    /// model files, as the thesis trained].
    #[arg(long, value_enum)]
    pub lr_schedule: Option<ScheduleArg>,
    /// Optimiser.
    #[arg(long, value_enum, default_value_t = OptimiserArg::Adam)]
    pub optimiser: OptimiserArg,
    /// Momentum for sgd and rmsprop (dampening 0, as PyTorch/Keras).
    #[arg(long, default_value_t = 0.9)]
    pub momentum: f64,
    /// Nesterov momentum (sgd).
    #[arg(long)]
    pub nesterov: bool,
    /// Weight decay (decoupled for adamw, L2 otherwise).
    #[arg(long, default_value_t = 0.0)]
    pub weight_decay: f64,
    /// Loss [default: mae for the default `stereo` network — on its log-distance targets an
    /// absolute error is a relative one, what MAPE scores; mse for the thesis presets and model
    /// files, as the thesis trained].
    #[arg(long, value_enum)]
    pub loss: Option<LossArg>,
    /// Mirror augmentation: each epoch half the training pairs are shown mirrored (both views
    /// flipped left to right and swapped; the target is the distance from camera 1, read from
    /// the label). Distance and disparity targets only [default: on for the default `stereo`
    /// network with either — better on all six scene families in a 3-epoch trial, even to better in
    /// full runs (docs/experiments.md); off otherwise].
    #[arg(long, value_enum)]
    pub mirror: Option<Switch>,
    /// Seed of initialisation, shuffling and dropout: the same seed gives the same run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fraction of pairs held out for validation (chosen by a hash of the pair index).
    #[arg(long, default_value_t = 0.1)]
    pub val_fraction: f64,
    /// Also validate every N steps (0 = at epoch ends only).
    #[arg(long, default_value_t = 0)]
    pub val_every: u64,
    /// Write a checkpoint every N steps (epoch ends and the end always get one).
    #[arg(long, default_value_t = 500)]
    pub checkpoint_every: u64,
    /// Stop once the validation MAPE is at most this many percent; the time is reported.
    #[arg(long, value_name = "PERCENT")]
    pub until_mape: Option<f64>,
    /// Continue the run in --out from its checkpoint (other options come from its config.json).
    #[arg(long)]
    pub resume: bool,
    /// Start from the weights of another run (same model and input) to fine-tune.
    #[arg(long, value_name = "RUN")]
    pub init: Option<PathBuf>,
    /// Image decoding threads.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Batches decoded ahead (bounded queue).
    #[arg(long, default_value_t = 4)]
    pub prefetch: usize,
    /// Stop after this many steps in total, with a checkpoint (time-box; continue with --resume).
    #[arg(long, value_name = "STEPS")]
    pub stop_after: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub prep: PrepArgs,
}

pub use trainer::preset::DEFAULT_MODEL;

struct Bar {
    bar: Option<ProgressBar>,
    epochs: u64,
}

impl Observer for Bar {
    fn step(&mut self, i: &StepInfo) {
        if let Some(b) = &self.bar {
            if b.length() != Some(i.batches as u64) {
                b.set_length(i.batches as u64);
            }
            b.set_position(i.batch as u64);
            b.set_prefix(format!("epoch {}/{}", i.epoch + 1, self.epochs));
            b.set_message(format!(
                "loss {:.4}  MAPE {:.2} %  {:.0} samples/s",
                i.loss, i.mape, i.samples_per_s
            ));
        }
    }
    fn validated(&mut self, l: &MetricsLine) {
        let val = match (l.val_loss, l.val_mape) {
            (Some(v), Some(m)) => format!("val loss {v:.4}  val MAPE {m:.2} %"),
            _ => "no validation pairs".into(),
        };
        let train = match (l.train_loss, l.train_mape) {
            (Some(v), Some(m)) => format!("train loss {v:.4}  MAPE {m:.2} %"),
            _ => "before training".into(),
        };
        let line = format!(
            "epoch {:>3} step {:>6}: {train}  {val}  ({:.1} s)",
            l.epoch + 1,
            l.step,
            l.elapsed_s
        );
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Before the (slow) data loading: a file as --out would only fail at the first write.
    if args.out.exists() && !args.out.is_dir() {
        anyhow::bail!(
            "--out {} exists and is not a folder: pick a folder for the run",
            args.out.display()
        );
    }
    let run = RunDir::new(&args.out);
    let options = SessionOptions {
        loader: LoaderConfig {
            workers: args.workers.max(1),
            prefetch: args.prefetch.max(1),
        },
        stop_after_steps: args.stop_after,
    };
    let (config, data) = if args.resume {
        resumed_run(&run)?
    } else {
        anyhow::ensure!(
            !run.config().exists(),
            "{} already holds a run: continue it with --resume or pick another --out",
            args.out.display()
        );
        let setup = new_setup(&args)?;
        let data = train::load_data(&setup.data, setup.target, setup.val_fraction)
            .context("cannot read the training data")?;
        let config = train::prepare(setup, &data).context("invalid training setup")?;
        (config, data)
    };
    eprintln!(
        "{}: {} training / {} validation pairs, input {}×{}×{}, target {:?}",
        args.out.display(),
        data.train.len(),
        data.val.len(),
        config.input_shape[0],
        config.input_shape[1],
        config.input_shape[2],
        config.setup.target
    );
    if let Some(t) = &config.training_data {
        eprintln!("{}", t.summary());
    }
    let mut observer = Bar {
        bar: (!args.quiet).then(progress_bar),
        epochs: config.setup.epochs,
    };
    let loader = options.loader;
    let summary = train::train(&run, &config, &data, args.resume, options, &mut observer)
        .with_context(|| format!("training {} failed", args.out.display()))?;
    if let Some(b) = &observer.bar {
        b.finish_and_clear();
    }
    report(&args, &run, &config, &summary);
    if summary.finished {
        fit_heads(&args, &run, &data, loader)?;
    }
    Ok(())
}

/// After training: the interval head and the pair check on the validation pairs, when there
/// are enough.
fn fit_heads(
    args: &Args,
    run: &RunDir,
    data: &RunData,
    loader: LoaderConfig,
) -> anyhow::Result<()> {
    if data.val.len() < trainer::interval::MIN_PAIRS {
        eprintln!(
            "no interval: {} validation pairs, at least {} needed (fit one with `parallax \
             fit-interval --run {} --data HELD_OUT --all-pairs`)",
            data.val.len(),
            trainer::interval::MIN_PAIRS,
            args.out.display()
        );
        return Ok(());
    }
    let trained = Trained::load_network(&args.out)
        .with_context(|| format!("cannot load the trained run {}", args.out.display()))?;
    let heads = super::fit_interval::fit_and_save(&trained, run, &data.val, loader)?;
    eprintln!("{}", heads.summary(&args.out));
    Ok(())
}

/// The config and data of the run in `run`, to resume it.
fn resumed_run(run: &RunDir) -> anyhow::Result<(RunConfig, RunData)> {
    let config = run
        .load_config()
        .context("--resume needs a run folder written by `parallax train`")?;
    let data = train::load_data(
        &config.setup.data,
        config.setup.target,
        config.setup.val_fraction,
    )
    .context("cannot read the training data")?;
    Ok((config, data))
}

/// The setup of a new run from the options: the model's (or with `--init` the other run's)
/// preprocessing and target unless given, and the default network's loss, schedule and
/// mirroring when it is the one trained.
fn new_setup(args: &Args) -> anyhow::Result<RunSetup> {
    let init_config = match &args.init {
        Some(init) => Some(
            RunDir::new(init)
                .load_config()
                .with_context(|| format!("--init {}: not a run folder", init.display()))?,
        ),
        None => None,
    };
    // Fine-tuning continues the other run's network: its model, preprocessing and target
    // are the defaults, so `--init RUN --data NEW` is enough.
    let (model_name, model, prep, default_target) = match (&args.model, &init_config) {
        (None, Some(c)) => (
            c.setup.model_name.clone(),
            c.setup.model.clone(),
            c.setup.prep.clone(),
            c.setup.target,
        ),
        (model, _) => {
            let model = model.as_deref().unwrap_or(DEFAULT_MODEL);
            let (spec, prep, target) = trainer::preset::model_with_defaults(model)
                .context("cannot choose the network (--model)")?;
            (model.to_string(), spec, prep, target)
        }
    };
    let prep = args.prep.apply(prep)?;
    let target = args.target.map_or(default_target, Target::from);
    let lr = args.lr.unwrap_or(args.optimiser.default_lr());
    let optimiser = args
        .optimiser
        .spec(args.momentum, args.nesterov, args.weight_decay);
    let lr_schedule = match args.lr_schedule {
        Some(choice) => LrSchedule::from(choice),
        None if model_name == DEFAULT_MODEL => LrSchedule::Cosine,
        None => LrSchedule::Constant,
    };
    let model_name_is_default = model_name == DEFAULT_MODEL;
    let loss = match args.loss {
        Some(choice) => Loss::from(choice),
        None if model_name == DEFAULT_MODEL => Loss::Mae,
        None => Loss::Mse,
    };
    Ok(RunSetup {
        data: args.data.clone(),
        model_name,
        model,
        prep,
        target,
        loss,
        optimiser,
        lr,
        lr_schedule,
        batch: args.batch,
        epochs: args.epochs,
        seed: args.seed,
        val_fraction: args.val_fraction,
        checkpoint_every: args.checkpoint_every,
        val_every: args.val_every,
        until_mape: args.until_mape,
        init_from: args.init.clone(),
        mirror: match args.mirror {
            Some(choice) => choice.is_on(),
            None => model_name_is_default && target.outputs() == 1,
        },
    })
}

/// The progress bar of the training steps.
fn progress_bar() -> ProgressBar {
    let b = ProgressBar::new(0);
    b.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b
}

/// How the session ended: done or stopped, and whether the MAPE goal was reached.
fn report(args: &Args, run: &RunDir, config: &RunConfig, summary: &train::Summary) {
    if summary.finished {
        eprintln!(
            "done: {} steps, {} epochs in {:.1} s; weights in {}",
            summary.steps,
            summary.epochs,
            summary.elapsed_s,
            run.model().display()
        );
    } else {
        eprintln!(
            "stopped after {} steps ({:.1} s); continue with `parallax train --out {} --data ... --resume`",
            summary.steps,
            summary.elapsed_s,
            args.out.display()
        );
    }
    if let Some(goal) = config.setup.until_mape {
        match summary.goal_reached_s {
            Some(t) => eprintln!("validation MAPE reached {goal} % after {t:.1} s of training"),
            None => eprintln!(
                "validation MAPE did not reach {goal} % (last: {})",
                summary
                    .last_val_mape
                    .map(|m| format!("{m:.2} %"))
                    .unwrap_or("none".into())
            ),
        }
    }
}
