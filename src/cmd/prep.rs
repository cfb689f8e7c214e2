//! `parallax prep` (being written).

/// Arguments of `parallax prep`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`parallax prep` is not available yet")
}
