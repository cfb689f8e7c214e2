//! `parallax assets`: the built-in procedural assets.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// `parallax assets` subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Write every built-in asset as DIR/NAME.glb (monkey-head.glb, vase.glb).
    Export {
        /// Output folder (created if missing).
        dir: PathBuf,
    },
}

/// Run the command.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Export { dir } => export(&dir),
    }
}

fn export(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    for name in scenes::assets::BUILTIN_NAMES {
        let Some(meshes) = scenes::assets::builtin(name) else {
            bail!("built-in asset {name:?} is listed but not available (a bug in parallax)");
        };
        let bytes = scenes::assets::export_glb_named(name, &meshes)
            .with_context(|| format!("cannot encode built-in asset {name}"))?;
        let path = dir.join(format!("{name}.glb"));
        // Write under a temporary name, then rename: never a half-written file at its final name.
        let tmp = dir.join(format!(".{name}.glb.tmp"));
        std::fs::write(&tmp, &bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
        let triangles: usize = meshes.iter().map(|m| m.indices.len() / 3).sum();
        println!(
            "{}  ({triangles} triangles, {} bytes)",
            path.display(),
            bytes.len()
        );
    }
    Ok(())
}
