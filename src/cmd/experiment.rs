//! `parallax experiment NAME`: the flags of [`parallax::experiment::Options`].

use std::path::PathBuf;

use anyhow::Context;
use parallax::experiment::{Name, Options};

use super::choices::RigArg;
use super::common::BackendArg;

/// Arguments of `parallax experiment`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which experiment to run.
    #[arg(value_enum)]
    pub name: Name,
    /// Folder for its scene files, datasets, runs, plots and `report.md` (must be new or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of everything (datasets use SEED, SEED+1000, ...; training uses SEED).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Epochs of parallax's own network (default: the experiment's, stated in its report).
    #[arg(long)]
    pub epochs: Option<u64>,
    /// parallax's own network in the thesis experiments (a preset or a JSON model file; default
    /// `parallax`, the network their documented figures used). `generalise` always trains the
    /// default network of `train`.
    #[arg(long)]
    pub model: Option<String>,
    /// The camera rig of every scene the thesis steps render (default: each scene's own, the
    /// thesis's converged rig). `parallel` with `--model stereo` tries the default network on
    /// its own rig; not for `generalise` (which uses both rigs by design) nor for the
    /// default-network arm of `simulated-photo` (always the parallel rig).
    #[arg(long, value_enum)]
    pub rig: Option<RigArg>,
    /// A tiny smoke run (a few pairs, one epoch) that checks the pipeline, not the numbers.
    #[arg(long)]
    pub quick: bool,
    /// Graphics backend for generation.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// `real-photos` only: a run folder written by `parallax train` to ask instead of the
    /// network shipped in the binary.
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// `real-photos` only: a folder of Middlebury 2014 scenes in the archive's layout (one
    /// sub-folder per scene with `im0.png`, `im1.png`, `calib.txt` and `disp0GT.pfm`, e.g.
    /// MiddEval3's `trainingQ` with the ground truth of MiddEval3-GT0 copied in) to use
    /// instead of the three shipped scenes.
    #[arg(long)]
    pub scenes: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let parallax = std::env::current_exe().context("cannot find the parallax executable")?;
    parallax::experiment::run(Options {
        name: args.name,
        out: args.out,
        seed: args.seed,
        epochs: args.epochs,
        model: args.model,
        rig: args.rig.map(Into::into),
        quick: args.quick,
        backend: args.backend.into(),
        run: args.run,
        scenes: args.scenes,
        parallax,
    })
}
