//! `parallax bench`: performance figures printed, never asserted in tests.

pub mod generate;

/// What to benchmark.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Dataset generation pairs/s at 320×240 and 640×480 (end-to-end and render-only).
    Generate(generate::Args),
}

/// Run the benchmark.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Generate(args) => generate::run(args),
    }
}
