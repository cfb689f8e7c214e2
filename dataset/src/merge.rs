//! `parallax merge`: join the folders of an N-way sharded run into one dataset whose bytes equal
//! a single-process run (same files, same index, same manifest).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fsio;
use crate::generate::finalise;
use crate::layout::{FOLDERS, INDEX, MANIFEST};
use crate::manifest::{Manifest, read_json};
use crate::shard::Shard;

/// Merge complete shard folders into `out` (which must be new or empty). Every copied file is
/// checked against its shard manifest's SHA-256. Returns the merged manifest.
pub fn merge(out: &Path, shard_dirs: &[PathBuf]) -> Result<Manifest> {
    let invalid = |path: &Path, message: String| Error::InvalidDataset {
        path: path.to_path_buf(),
        message,
    };
    if shard_dirs.is_empty() {
        return Err(Error::InvalidArgument(
            "merge needs at least one shard folder".into(),
        ));
    }
    let mut manifests = Vec::new();
    for dir in shard_dirs {
        let path = dir.join(MANIFEST);
        if !dir.is_dir() {
            let what = if dir.exists() {
                "is not a folder"
            } else {
                "does not exist"
            };
            return Err(invalid(
                dir,
                format!("{what}: give the shard folders `generate --shard K/N --out DIR` wrote"),
            ));
        }
        if !path.is_file() {
            return Err(invalid(
                dir,
                "no manifest.json: the shard run is unfinished (rerun it with --resume)".into(),
            ));
        }
        let m: Manifest = read_json(&path)?;
        manifests.push((dir.clone(), m));
    }
    let first = &manifests[0].1;
    let count = first.shard.unwrap_or(Shard::WHOLE).count;
    let mut seen: BTreeMap<u32, PathBuf> = BTreeMap::new();
    for (dir, m) in &manifests {
        if m.run != first.run {
            return Err(invalid(
                dir,
                format!(
                    "was made with other settings than {}",
                    manifests[0].0.display()
                ),
            ));
        }
        let shard = m.shard.unwrap_or(Shard::WHOLE);
        if shard.count != count {
            return Err(invalid(
                dir,
                format!(
                    "is shard {shard}, but {} is one of {count}",
                    manifests[0].0.display()
                ),
            ));
        }
        if let Some(other) = seen.insert(shard.index, dir.clone()) {
            return Err(invalid(
                dir,
                format!("is shard {shard}, the same as {}", other.display()),
            ));
        }
    }
    if seen.len() as u32 != count {
        let missing: Vec<String> = (0..count)
            .filter(|k| !seen.contains_key(k))
            .map(|k| format!("{k}/{count}"))
            .collect();
        return Err(Error::InvalidArgument(format!(
            "shards missing: {}",
            missing.join(", ")
        )));
    }

    if out.exists() {
        let empty = out.is_dir()
            && fs::read_dir(out)
                .map_err(|source| Error::Io {
                    path: out.to_path_buf(),
                    source,
                })?
                .next()
                .is_none();
        if !empty {
            return Err(Error::OutputFolder {
                path: out.to_path_buf(),
                message: "must be a new or empty folder for merge".into(),
            });
        }
    }
    fsio::create_dir(out)?;
    for folder in FOLDERS {
        fsio::create_dir(&out.join(folder))?;
    }
    let mut known = BTreeMap::new();
    for (dir, m) in &manifests {
        for (path, sha) in &m.files {
            if path == INDEX {
                continue;
            }
            let bytes = fsio::read(&dir.join(path))?;
            if &fsio::sha256_hex(&bytes) != sha {
                return Err(invalid(
                    &dir.join(path),
                    "content does not match its manifest SHA-256 (corrupted shard)".into(),
                ));
            }
            fsio::write_atomic(&out.join(path), &bytes)?;
            known.insert(path.clone(), sha.clone());
        }
    }
    let indices: Vec<u64> = (0..first.run.pairs).collect();
    finalise(out, &first.run, Shard::WHOLE, &indices, &known)
}
