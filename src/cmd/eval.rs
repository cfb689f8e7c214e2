//! `parallax eval` (being written).

/// Arguments of `parallax eval`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`parallax eval` is not available yet")
}
