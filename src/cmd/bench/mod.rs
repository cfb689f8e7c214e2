//! `parallax bench`: performance figures printed, never asserted in tests.

pub mod generate;
pub mod render;
pub mod soak;
pub mod train;

/// What to benchmark.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Dataset generation pairs/s at 320×240 and 640×480 (end-to-end and render-only).
    Generate(generate::Args),
    /// Renderer ms per view at 320×240 and 640×480, MSAA 1/4, shadows on/off.
    Render(render::Args),
    /// Memory soak: 5 000 views in one process, resident memory every 500 and its growth.
    Soak(soak::Args),
    /// Trainer samples/s (train and inference) of thesis-a and thesis-b (--all: and the default
    /// network) at batch 20; --vs-pytorch: side by side with their PyTorch twin.
    Train(train::Args),
}

/// Run the benchmark.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Generate(args) => generate::run(args),
        Command::Render(args) => render::run(args),
        Command::Soak(args) => soak::run(args),
        Command::Train(args) => train::run(args),
    }
}
