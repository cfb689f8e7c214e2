//! `parallax coco`: add COCO instance annotations to a dataset generated without `--coco`.

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `parallax coco`.
#[derive(clap::Args)]
pub struct Args {
    /// The dataset (or shard) folder, with manifest.json.
    pub dir: PathBuf,
    /// Scene file to use instead of the one recorded in the manifest (its text must match).
    #[arg(long)]
    pub scene: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let what = || format!("cannot write COCO annotations for {}", args.dir.display());
    let manifest = dataset::inventory::read_manifest(&args.dir).with_context(what)?;
    // The scene only names the objects behind the id maps: nothing is rendered.
    let doc = super::verify::manifest_scene(&manifest, args.scene.as_deref())?;
    let written =
        dataset::coco::add_to_dataset(&args.dir, &manifest, doc.scene).with_context(what)?;
    println!(
        "{}: {} and {} for {} pairs; manifest updated ({} files)",
        args.dir.display(),
        dataset::coco::path(0),
        dataset::coco::path(1),
        written.pairs_written,
        written.files.len() + 1
    );
    Ok(())
}
