//! `parallax merge`: join shard folders into one dataset (bytes equal to a single-process run).

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `parallax merge`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (new or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// The finished shard folders (all N of one `--shard K/N` run, any order).
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let manifest = dataset::merge(&args.out, &args.shards).with_context(|| {
        format!(
            "cannot merge {} shard folder(s) into {}",
            args.shards.len(),
            args.out.display()
        )
    })?;
    println!(
        "{}: merged {} shard(s), {} pairs, {} files",
        args.out.display(),
        args.shards.len(),
        manifest.pairs_written,
        manifest.files.len() + 1
    );
    Ok(())
}
