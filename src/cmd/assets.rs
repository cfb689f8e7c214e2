//! `parallax assets`: the built-in procedural assets.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::Vec3;
use scenes::Mesh;
use scenes::assets::{BUILTINS, Sizing};

/// `parallax assets` subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Print every built-in asset: name, size in metres (x × y × z at scale 1), triangle
    /// count and a one-line description.
    List,
    /// Write every built-in asset as DIR/NAME.glb (monkey-head.glb, vase.glb, mug.glb, ...).
    Export {
        /// Output folder (created if missing).
        dir: PathBuf,
    },
}

/// Run the command.
pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::List => list(),
        Command::Export { dir } => export(&dir),
    }
}

/// The meshes of a listed built-in (every listed name exists; anything else is a bug).
fn meshes_of(name: &str) -> anyhow::Result<Vec<std::sync::Arc<Mesh>>> {
    match scenes::assets::builtin(name) {
        Some(meshes) => Ok(meshes),
        None => bail!("built-in asset {name:?} is listed but not available (a bug in parallax)"),
    }
}

/// Full extents of the meshes' joint bounding box.
fn size(meshes: &[std::sync::Arc<Mesh>]) -> Vec3 {
    let (mut lo, mut hi) = (Vec3::MAX, Vec3::MIN);
    for p in meshes.iter().flat_map(|m| &m.positions) {
        lo = lo.min(Vec3::from(*p));
        hi = hi.max(Vec3::from(*p));
    }
    hi - lo
}

fn triangles(meshes: &[std::sync::Arc<Mesh>]) -> usize {
    meshes.iter().map(|m| m.indices.len() / 3).sum()
}

fn list() -> anyhow::Result<()> {
    println!(
        "{:<13} {:<21} {:>9}  description",
        "name", "size x × y × z (m)", "triangles"
    );
    for info in &BUILTINS {
        let meshes = meshes_of(info.name)?;
        let s = size(&meshes);
        let note = match info.sizing {
            Sizing::Normalised => " (normalised: use \"scale\")",
            Sizing::RealSize => "",
        };
        println!(
            "{:<13} {:<21} {:>9}  {}{note}",
            info.name,
            format!("{:.3} × {:.3} × {:.3}", s.x, s.y, s.z),
            triangles(&meshes),
            info.description
        );
    }
    println!(
        "{:<13} {:<21} {:>9}  calibration board (layout from the object's \"checkerboard\" entry)",
        "checkerboard", "depends on layout", "-"
    );
    Ok(())
}

fn export(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    for name in scenes::assets::BUILTIN_NAMES {
        let meshes = meshes_of(name)?;
        let bytes = scenes::assets::export_glb_named(name, &meshes)
            .with_context(|| format!("cannot encode built-in asset {name}"))?;
        let path = dir.join(format!("{name}.glb"));
        // Write under a temporary name, then rename: never a half-written file at its final name.
        let tmp = dir.join(format!(".{name}.glb.tmp"));
        std::fs::write(&tmp, &bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
        println!(
            "{}  ({} triangles, {} bytes)",
            path.display(),
            triangles(&meshes),
            bytes.len()
        );
    }
    Ok(())
}
