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
    /// Add COCO instance annotations (annotations/coco_{1,2}.json) to a dataset.
    Coco(cmd::coco::Args),
    /// Preprocess images as the trainer does (files in, files out).
    Prep(cmd::prep::Args),
    /// Train a distance network on parallax datasets.
    Train(cmd::train::Args),
    /// Evaluate a trained run on a dataset.
    Eval(cmd::eval::Args),
    /// Predict distance for one image pair.
    Predict(cmd::predict::Args),
    /// Fit a run's 90 % interval and pair check on held-out pairs (`train` does it for its
    /// validation pairs).
    FitInterval(cmd::fit_interval::Args),
    /// Reproduce one of the thesis's experiments: data, training, evaluation, report.
    Experiment(cmd::experiment::Args),
    /// Print performance figures.
    #[command(subcommand)]
    Bench(cmd::bench::Command),
}

fn main() -> std::process::ExitCode {
    silence_device_select_layer();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::RenderView(args) => cmd::render_view::run(args),
        Command::Assets(command) => cmd::assets::run(command),
        Command::Generate(args) => cmd::generate::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::Verify(args) => cmd::verify::run(args),
        Command::Coco(args) => cmd::coco::run(args),
        Command::Prep(args) => cmd::prep::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Predict(args) => cmd::predict::run(args),
        Command::FitInterval(args) => cmd::fit_interval::run(args),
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

/// Switch off Mesa's Vulkan device-select layer for this process unless the user configured it
/// (`NODEVICE_SELECT` or `MESA_VK_DEVICE_SELECT` set).
///
/// The layer only reorders GPUs for programs that take the first one; parallax picks its adapter
/// itself (`renderer::Backend`). On a machine without a display the layer probes for a Wayland
/// compositor while Vulkan starts, and libwayland prints `error: XDG_RUNTIME_DIR is invalid or
/// not set in the environment.` — twice per Vulkan start-up, on runs that succeed. A user reads
/// "error" and thinks the run failed, so the layer is disabled before the first Vulkan call.
fn silence_device_select_layer() {
    let configured = ["NODEVICE_SELECT", "MESA_VK_DEVICE_SELECT"];
    if configured
        .iter()
        .all(|name| std::env::var_os(name).is_none())
    {
        // SAFETY: called first thing in `main`, before any thread exists, so no other code can
        // read or write the environment concurrently.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}
