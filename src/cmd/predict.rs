//! `parallax predict` (being written).

/// Arguments of `parallax predict`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`parallax predict` is not available yet")
}
