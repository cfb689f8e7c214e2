//! `parallax train` (being written).

/// Arguments of `parallax train`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`parallax train` is not available yet")
}
