//! `parallax fit-interval`: fit and calibrate a run's interval head — and, with enough pairs,
//! its pair check — on held-out pairs.

use std::path::PathBuf;

use anyhow::Context;
use trainer::heads::Heads;
use trainer::interval::MIN_PAIRS;
use trainer::loader::{LoaderConfig, Sample};
use trainer::{RunDir, Trained, train};

/// Arguments of `parallax fit-interval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder written by `parallax train`; the heads are written to RUN/interval.json and
    /// RUN/pair-check.json.
    #[arg(long)]
    pub run: PathBuf,
    /// Dataset folder(s) to fit on. By default only their validation pairs are used — the
    /// pairs `train` holds out at the run's --val-fraction — so the run's own training data
    /// gives pairs the network never trained on.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Fit on every pair of --data (datasets the run never trained on).
    #[arg(long)]
    pub all_pairs: bool,
    /// Image decoding threads.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let trained = Trained::load_network(&args.run)
        .with_context(|| format!("cannot load the run {}", args.run.display()))?;
    let config = &trained.config;
    let fraction = if args.all_pairs {
        0.0
    } else {
        config.setup.val_fraction
    };
    let data = train::load_data(&args.data, config.setup.target, fraction)
        .context("cannot read --data")?;
    let pairs = if args.all_pairs { data.train } else { data.val };
    anyhow::ensure!(
        pairs.len() >= MIN_PAIRS,
        "--data holds {} {}pairs; the interval needs at least {MIN_PAIRS} (give more data, or \
         --all-pairs for datasets the run never trained on)",
        pairs.len(),
        if args.all_pairs { "" } else { "validation " }
    );
    let loader = LoaderConfig {
        workers: args.workers.max(1),
        prefetch: 4,
    };
    let heads = fit_and_save(&trained, &RunDir::new(&args.run), &pairs, loader)?;
    println!("{}", heads.summary(&args.run));
    Ok(())
}

/// Fit the heads on `pairs` and write them into `run` ([`Heads::save`]).
pub fn fit_and_save(
    trained: &Trained,
    run: &RunDir,
    pairs: &std::sync::Arc<Vec<Sample>>,
    loader: LoaderConfig,
) -> anyhow::Result<Heads> {
    let heads = trained
        .fit_heads(pairs, loader)
        .context("cannot fit the interval head and the pair check")?;
    heads
        .save(run)
        .with_context(|| format!("cannot write the heads into {}", run.root.display()))?;
    Ok(heads)
}
