//! `parallax eval`: the thesis's Table 5.1 for a trained run on a dataset.

use std::path::PathBuf;

use anyhow::Context;
use trainer::infer::Trained;
use trainer::loader::LoaderConfig;

/// Arguments of `parallax eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder written by `parallax train`.
    #[arg(long)]
    pub run: PathBuf,
    /// Dataset folder(s) to evaluate on (every pair is used).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Image decoding threads.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let trained = Trained::load(&args.run)
        .with_context(|| format!("cannot load the run {}", args.run.display()))?;
    let report = trained
        .evaluate(
            &args.data,
            LoaderConfig {
                workers: args.workers.max(1),
                prefetch: 4,
            },
        )
        .context("evaluation failed")?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
