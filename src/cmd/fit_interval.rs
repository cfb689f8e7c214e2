//! `parallax fit-interval`: fit and calibrate a run's interval head — and, with enough pairs,
//! its pair check — on held-out pairs.

use std::path::PathBuf;

use anyhow::Context;
use trainer::interval::{IntervalHead, MIN_PAIRS};
use trainer::loader::{LoaderConfig, Sample};
use trainer::pair_check::{self, PairCheckHead};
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

/// The heads fitted for a run.
pub struct Heads {
    /// The interval head.
    pub interval: IntervalHead,
    /// The pair check, `None` with fewer than [`pair_check::MIN_PAIRS`] pairs.
    pub pair_check: Option<PairCheckHead>,
}

/// Fit the heads on `pairs` and write them into `run`; with too few pairs for a pair check,
/// any earlier one is removed (it belonged to another fit).
pub fn fit_and_save(
    trained: &Trained,
    run: &RunDir,
    pairs: &std::sync::Arc<Vec<Sample>>,
    loader: LoaderConfig,
) -> anyhow::Result<Heads> {
    let written = |what: &str| format!("cannot write the {what} into {}", run.root.display());
    let interval = trained
        .fit_interval(pairs, loader)
        .context("cannot fit the interval head")?;
    interval
        .save(run)
        .with_context(|| written("interval head"))?;
    let pair_check = if pairs.len() >= pair_check::MIN_PAIRS {
        let head = trained
            .fit_pair_check(pairs, loader)
            .context("cannot fit the pair check")?;
        head.save(run).with_context(|| written("pair check"))?;
        Some(head)
    } else {
        let old = run.root.join(pair_check::FILE);
        if old.is_file() {
            std::fs::remove_file(&old)
                .with_context(|| format!("cannot remove the old {}", old.display()))?;
        }
        None
    };
    Ok(Heads {
        interval,
        pair_check,
    })
}

impl Heads {
    /// The lines that report the fitted heads.
    pub fn summary(&self, run: &std::path::Path) -> String {
        let f = &self.interval.fitted_on;
        let interval = format!(
            "{:.0} % interval fitted on {} held-out pairs (ridge {}): median half-width \
             ±{:.1} %, cross-fitted coverage {:.1} %; written to {}",
            100.0 * self.interval.level,
            f.pairs,
            f.ridge,
            f.median_half_width_percent,
            f.held_out_coverage_percent,
            run.join(trainer::interval::FILE).display()
        );
        let check = match &self.pair_check {
            Some(head) => format!(
                "{}; written to {}",
                head.summary(),
                run.join(pair_check::FILE).display()
            ),
            None => format!(
                "no pair check: it needs at least {} held-out pairs",
                pair_check::MIN_PAIRS
            ),
        };
        format!("{interval}\n{check}")
    }
}
