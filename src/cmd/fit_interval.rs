//! `parallax fit-interval`: fit and calibrate a run's interval head on held-out pairs.

use std::path::PathBuf;

use anyhow::Context;
use trainer::interval::{IntervalHead, MIN_PAIRS};
use trainer::loader::LoaderConfig;
use trainer::{RunDir, Trained, train};

/// Arguments of `parallax fit-interval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder written by `parallax train`; the head is written to RUN/interval.json.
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
    let head = fit_and_save(&trained, &RunDir::new(&args.run), &pairs, loader)?;
    println!("{}", summary(&head, &args.run));
    Ok(())
}

/// Fit the head on `pairs` and write it into `run`.
pub fn fit_and_save(
    trained: &Trained,
    run: &RunDir,
    pairs: &std::sync::Arc<Vec<trainer::loader::Sample>>,
    loader: LoaderConfig,
) -> anyhow::Result<IntervalHead> {
    let head = trained
        .fit_interval(pairs, loader)
        .context("cannot fit the interval head")?;
    head.save(run)
        .with_context(|| format!("cannot write the interval head into {}", run.root.display()))?;
    Ok(head)
}

/// The line that reports a fitted head.
pub fn summary(head: &IntervalHead, run: &std::path::Path) -> String {
    let f = &head.fitted_on;
    format!(
        "{:.0} % interval fitted on {} held-out pairs (ridge {}): median half-width ±{:.1} %, \
         cross-fitted coverage {:.1} %; written to {}",
        100.0 * head.level,
        f.pairs,
        f.ridge,
        f.median_half_width_percent,
        f.held_out_coverage_percent,
        run.join(trainer::interval::FILE).display()
    )
}
