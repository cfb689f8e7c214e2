//! `parallax`: render labelled synthetic stereo datasets headlessly and train a distance network.

mod cmd;

use clap::{Parser, Subcommand};

/// Headless synthetic stereo datasets and a CPU distance-estimation trainer.
#[derive(Parser)]
#[command(name = "parallax", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one view of a scene (colour, planar depth, instance ids) to a folder.
    RenderView(cmd::render_view::Args),
    /// Built-in procedural assets.
    #[command(subcommand)]
    Assets(cmd::assets::Command),
    /// Generate a labelled stereo dataset from a scene file.
    Generate(cmd::generate::Args),
    /// Join shard folders into one dataset.
    Merge(cmd::merge::Args),
    /// Re-render a dataset's pairs and report any byte mismatch.
    Verify(cmd::verify::Args),
    /// Preprocess images as the trainer does (files in, files out).
    Prep(cmd::prep::Args),
    /// Train a distance network on parallax datasets.
    Train(cmd::train::Args),
    /// Evaluate a trained run on a dataset.
    Eval(cmd::eval::Args),
    /// Predict distance for one image pair.
    Predict(cmd::predict::Args),
    /// Reproduce one of the thesis's experiments: data, training, evaluation, report.
    Experiment(cmd::experiment::Args),
    /// Print performance figures.
    #[command(subcommand)]
    Bench(cmd::bench::Command),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::RenderView(args) => cmd::render_view::run(args),
        Command::Assets(command) => cmd::assets::run(command),
        Command::Generate(args) => cmd::generate::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::Verify(args) => cmd::verify::run(args),
        Command::Prep(args) => cmd::prep::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Predict(args) => cmd::predict::run(args),
        Command::Experiment(args) => cmd::experiment::run(args),
        Command::Bench(command) => cmd::bench::run(command),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            cmd::report_error(&error);
            std::process::ExitCode::FAILURE
        }
    }
}
