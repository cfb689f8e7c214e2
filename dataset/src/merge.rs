//! `parallax merge`: join the folders of an N-way sharded run into one dataset whose bytes equal
//! a single-process run (same files, same index, same manifest).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fsio;
use crate::generate::finalise;
use crate::inventory;
use crate::layout::{FOLDERS, INDEX, MANIFEST};
use crate::manifest::Manifest;
use crate::shard::Shard;

/// Merge complete shard folders into `out` (which must be new or empty). Each shard folder is
/// checked first (`inventory::check_shard`: only plain files, exactly the files its run
/// writes, every path inside it); every copied file is checked against its shard manifest's
/// SHA-256; nothing is written outside `out`, and on any error nothing is left behind.
/// Returns the merged manifest.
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
        if fs::symlink_metadata(dir.join(MANIFEST)).is_err() {
            return Err(invalid(
                dir,
                "no manifest.json: the shard run is unfinished (rerun it with --resume)".into(),
            ));
        }
        manifests.push((dir.clone(), inventory::check_shard(dir)?));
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

    let output = Output::create(out)?;
    let mut known = BTreeMap::new();
    for (dir, m) in &manifests {
        for (path, sha) in &m.files {
            if path == INDEX || crate::coco::is_annotation_file(path) {
                continue;
            }
            let bytes = fsio::read_plain(&dir.join(path))?;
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
    known.extend(crate::coco::merge_shards(out, &manifests)?);
    let indices: Vec<u64> = (0..first.run.pairs).collect();
    let manifest = finalise(out, &first.run, Shard::WHOLE, &indices, &known)?;
    output.keep();
    Ok(manifest)
}

/// The output folder while a merge fills it: unless [`Output::keep`] is called, dropping it
/// removes everything the merge created — the folder's contents, the folder itself and any
/// parent folders it had to create — so a refused merge leaves the disk as it found it.
struct Output {
    /// The outermost folder this merge created (`None`: `--out` existed, empty).
    created: Option<PathBuf>,
    /// The `--out` folder.
    path: PathBuf,
    kept: bool,
}

impl Output {
    /// Check that `out` is new or an empty folder, then create it and the dataset's folders.
    fn create(out: &Path) -> Result<Self> {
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
        let created = out
            .ancestors()
            .filter(|a| !a.as_os_str().is_empty())
            .take_while(|a| fs::symlink_metadata(a).is_err())
            .last()
            .map(Path::to_path_buf);
        let output = Self {
            created,
            path: out.to_path_buf(),
            kept: false,
        };
        fsio::create_dir(out)?;
        for folder in FOLDERS {
            fsio::create_dir(&out.join(folder))?;
        }
        Ok(output)
    }

    /// The merge succeeded: leave the folder.
    fn keep(mut self) {
        self.kept = true;
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if self.kept {
            return;
        }
        // Best effort: the merge's own error is what the user must see.
        match &self.created {
            Some(created) => {
                let _ = fs::remove_dir_all(created);
            }
            None => {
                if let Ok(entries) = fs::read_dir(&self.path) {
                    for entry in entries.flatten() {
                        let path = entry.path();
                        let _ = match entry.file_type() {
                            Ok(kind) if kind.is_dir() => fs::remove_dir_all(&path),
                            _ => fs::remove_file(&path),
                        };
                    }
                }
            }
        }
    }
}
