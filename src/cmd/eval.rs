//! `parallax eval`: the thesis's Table 5.1 for a trained run on a dataset.

use std::path::{Path, PathBuf};

use anyhow::Context;
use trainer::loader::LoaderConfig;
use trainer::{PairAnswer, Trained};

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
    /// Also report the errors per value of this label field (dotted path, e.g. sweep_value,
    /// target.name, target.size_m, randomization.sun.elevation_deg) and plot them.
    #[arg(long, value_name = "KEY")]
    pub by: Option<String>,
    /// With --by: where to write the plot of MAPE and MAE against the key's value
    /// (default RUN/eval_by_KEY.png).
    #[arg(long, value_name = "FILE", requires = "by")]
    pub plot: Option<PathBuf>,
    /// Answer for each pair alone. By default, a run trained with mirrored pairs on data whose
    /// two cameras stood equally far from the target (the parallel rig) answers the mean of its
    /// answers for the pair and for the pair's mirror image (both views flipped and swapped).
    #[arg(long)]
    pub no_mirror_average: bool,
    /// Also write every pair's answer to this CSV file (label, target, true and predicted
    /// distance, error in metres and percent), in dataset order.
    #[arg(long, value_name = "FILE.csv")]
    pub predictions: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut trained = Trained::load(&args.run)
        .with_context(|| format!("cannot load the run {}", args.run.display()))?;
    if args.no_mirror_average {
        trained = trained.without_mirror_average();
    }
    let loader = LoaderConfig {
        workers: args.workers.max(1),
        prefetch: 4,
    };
    if let Some(key) = &args.by {
        let evaluation = trained
            .evaluate_by(&args.data, key, loader)
            .with_context(|| format!("evaluation by {key:?} failed"))?;
        let report = &evaluation.report;
        let plot = args
            .plot
            .clone()
            .unwrap_or_else(|| args.run.join(trainer::grouped_plot_name(key)));
        if let Some(parent) = plot.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).with_context(|| {
                format!("cannot create the folder {} for --plot", parent.display())
            })?;
        }
        trainer::plot_grouped(&plot, report)
            .with_context(|| format!("cannot write the plot {}", plot.display()))?;
        write_predictions(args.predictions.as_deref(), &evaluation.pairs)?;
        if args.json {
            let mut value = serde_json::to_value(&evaluation)?;
            value["plot"] = serde_json::Value::String(plot.display().to_string());
            println!("{value}");
        } else {
            print!("{}", report.table());
            println!("\nplot: {}", plot.display());
            print!("{}", evaluation.notes());
        }
        return Ok(());
    }
    let evaluation = trained
        .evaluate(&args.data, loader)
        .context("evaluation failed")?;
    write_predictions(args.predictions.as_deref(), &evaluation.pairs)?;
    if args.json {
        println!("{}", serde_json::to_string(&evaluation)?);
    } else {
        print!("{}", evaluation.report.table());
        print!("{}", evaluation.notes());
    }
    Ok(())
}

/// Write `--predictions`, when given, whole or not at all.
fn write_predictions(path: Option<&Path>, pairs: &[PairAnswer]) -> anyhow::Result<()> {
    let Some(path) = path else {
        return Ok(());
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| {
            format!(
                "cannot create the folder {} for --predictions",
                parent.display()
            )
        })?;
    }
    dataset::write_atomic(path, PairAnswer::csv(pairs).as_bytes())
        .with_context(|| format!("cannot write --predictions {}", path.display()))
}
