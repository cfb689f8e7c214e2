//! A finished dataset folder checked against its manifest before `merge` or `verify` reads a
//! byte of its data. A shard folder comes back from a cluster job, a scratch disk or someone
//! else's machine, so everything in it is untrusted input.
//!
//! The checks, in order:
//! 1. `manifest.json` is a plain file (not a link), valid JSON of [`DATASET_SCHEMA`], with no
//!    duplicate entry in its file table, every path of which passes [`dataset_path::check`] and
//!    every hash of which is a SHA-256 in lower-case hex ([`parse_manifest`]);
//! 2. the folder holds only plain files and folders — a symbolic link, socket, FIFO or device
//!    anywhere inside is refused, never followed — at most [`MAX_DEPTH`] folders deep, with
//!    UTF-8 names ([`scan`]);
//! 3. the file table lists exactly the files present: a listed file that is missing, a listed
//!    path that is a folder and a present file that is not listed are each named ([`compare`]);
//! 4. for `merge`, the listed files are exactly the ones this shard's run writes, and
//!    `index.jsonl` lists this shard's pairs, as many as the manifest says ([`check_shard`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;

use crate::dataset_path::{self, shorten};
use crate::error::{Error, Result};
use crate::fsio;
use crate::layout::{INDEX, MANIFEST};
use crate::manifest::{DATASET_SCHEMA, Manifest};
use crate::pair::pair_files;
use crate::shard::Shard;

/// Deepest folder nesting accepted inside a dataset (our own datasets nest one level).
pub const MAX_DEPTH: usize = 8;

/// Parse and check the bytes of a `manifest.json` (`path` names it in errors): checks 1 of the
/// module comment, without touching the disk.
pub fn parse_manifest(bytes: &[u8], path: &Path) -> Result<Manifest> {
    let bad = |message: String| Error::InvalidDataset {
        path: path.to_path_buf(),
        message,
    };
    let manifest: Manifest = serde_json::from_slice(bytes).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: format!("not a valid dataset manifest: {e}"),
    })?;
    if manifest.schema != DATASET_SCHEMA {
        return Err(bad(format!(
            "schema is {:?}, this version understands {DATASET_SCHEMA:?}",
            shorten(&manifest.schema)
        )));
    }
    for (file, sha) in &manifest.files {
        dataset_path::check(file).map_err(|e| bad(format!("file table: {e}")))?;
        let is_sha256 = sha.len() == 64
            && sha
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        if !is_sha256 {
            return Err(bad(format!(
                "file table: {file:?}: {:?} is not a SHA-256 (64 lower-case hex digits)",
                shorten(sha)
            )));
        }
    }
    Ok(manifest)
}

/// Read and check a dataset folder's `manifest.json` (check 1), refusing a link.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join(MANIFEST);
    match fs::symlink_metadata(&path) {
        Ok(meta) if meta.is_file() => {}
        Ok(_) => {
            return Err(Error::InvalidDataset {
                path,
                message: "is not a plain file (a link or a folder): refused".into(),
            });
        }
        Err(_) => {
            return Err(Error::InvalidDataset {
                path: dir.to_path_buf(),
                message: "no manifest.json: not a finished parallax dataset".into(),
            });
        }
    }
    parse_manifest(&fsio::read_plain(&path)?, &path)
}

/// What a dataset folder holds, as `/`-separated paths relative to it (`manifest.json` left out).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Listing {
    /// Plain files.
    pub files: BTreeSet<String>,
    /// Folders.
    pub folders: BTreeSet<String>,
}

/// List `dir` without following any link (check 2). The error names the offending path.
pub fn scan(dir: &Path) -> Result<Listing> {
    let mut listing = Listing::default();
    scan_into(dir, "", 0, &mut listing)?;
    listing.files.remove(MANIFEST);
    Ok(listing)
}

fn scan_into(dir: &Path, prefix: &str, depth: usize, listing: &mut Listing) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::Io { path, source }
    };
    let mut entries = Vec::new();
    for entry in fs::read_dir(dir).map_err(io(dir))? {
        entries.push(entry.map_err(io(dir))?);
    }
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let path = entry.path();
        let refuse = |message: String| Error::InvalidDataset {
            path: path.clone(),
            message,
        };
        let Some(name) = entry.file_name().to_str().map(str::to_owned) else {
            return Err(refuse(
                "the name is not UTF-8: not a file parallax wrote".into(),
            ));
        };
        let relative = format!("{prefix}{name}");
        // `DirEntry::file_type` does not follow links, unlike `Path::is_file`.
        let kind = entry.file_type().map_err(io(&path))?;
        if kind.is_symlink() {
            return Err(refuse(
                "is a symbolic link: a dataset holds only plain files and folders, and merge and \
                 verify never follow a link"
                    .into(),
            ));
        }
        if kind.is_dir() {
            if depth + 1 >= MAX_DEPTH {
                return Err(refuse(format!(
                    "folders nest deeper than {MAX_DEPTH} levels: not a parallax dataset"
                )));
            }
            listing.folders.insert(relative.clone());
            scan_into(&path, &format!("{relative}/"), depth + 1, listing)?;
        } else if kind.is_file() {
            listing.files.insert(relative);
        } else {
            return Err(refuse(
                "is not a plain file or folder (a socket, FIFO or device): refused".into(),
            ));
        }
    }
    Ok(())
}

/// A difference between a manifest's file table and the folder (check 3).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Discrepancy {
    /// Listed in the manifest, not in the folder.
    Missing(String),
    /// Listed in the manifest, but a folder.
    NamesFolder(String),
    /// In the folder, not listed in the manifest.
    Unlisted(String),
}

impl Discrepancy {
    /// The path concerned.
    pub fn path(&self) -> &str {
        match self {
            Self::Missing(p) | Self::NamesFolder(p) | Self::Unlisted(p) => p,
        }
    }

    /// What is wrong, in words.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::Missing(_) => "is listed in manifest.json but missing",
            Self::NamesFolder(_) => "is listed in manifest.json as a file but is a folder",
            Self::Unlisted(_) => "is in the folder but not listed in manifest.json",
        }
    }

    /// As an error naming the file inside `dir`.
    pub fn to_error(&self, dir: &Path) -> Error {
        Error::InvalidDataset {
            path: dir.join(self.path()),
            message: self.describe().into(),
        }
    }
}

/// Compare a manifest's file table with a listing of its folder (check 3), in path order.
pub fn compare(manifest: &Manifest, listing: &Listing) -> Vec<Discrepancy> {
    let mut found = Vec::new();
    for path in manifest.files.keys() {
        if listing.folders.contains(path) {
            found.push(Discrepancy::NamesFolder(path.clone()));
        } else if !listing.files.contains(path) {
            found.push(Discrepancy::Missing(path.clone()));
        }
    }
    for path in &listing.files {
        if !manifest.files.contains_key(path) {
            found.push(Discrepancy::Unlisted(path.clone()));
        }
    }
    found.sort_by(|a, b| a.path().cmp(b.path()));
    found
}

/// The files a finished run of `shard` writes, relative to its folder (`manifest.json` aside).
pub fn expected_files(manifest: &Manifest) -> BTreeSet<String> {
    let shard = manifest.shard.unwrap_or(Shard::WHOLE);
    let mut files: BTreeSet<String> = shard
        .indices(manifest.run.pairs)
        .flat_map(|i| pair_files(i, &manifest.run))
        .collect();
    files.insert(INDEX.to_string());
    files.extend(crate::coco::files(&manifest.run));
    files
}

/// Check 2 and the listing half of check 3 on the folder `dir` of `manifest`: only plain files
/// and folders, exactly the files the manifest lists. The first discrepancy is the error.
pub fn check_listing(dir: &Path, manifest: &Manifest) -> Result<()> {
    let listing = scan(dir)?;
    match compare(manifest, &listing).first() {
        Some(first) => Err(first.to_error(dir)),
        None => Ok(()),
    }
}

/// Checks 1–4 on a shard folder `merge` is about to read: returns its manifest. Every error
/// names the shard folder and the path inside it.
pub fn check_shard(dir: &Path) -> Result<Manifest> {
    let manifest = read_manifest(dir)?;
    check_listing(dir, &manifest)?;
    let shard = manifest.shard.unwrap_or(Shard::WHOLE);
    if shard.count == 0 || shard.index >= shard.count {
        return Err(Error::InvalidDataset {
            path: dir.join(MANIFEST),
            message: format!("shard {shard} is not K/N with 0 <= K < N"),
        });
    }
    let expected = expected_files(&manifest);
    let listed: BTreeSet<String> = manifest.files.keys().cloned().collect();
    if let Some(extra) = listed.difference(&expected).next() {
        return Err(Error::InvalidDataset {
            path: dir.join(extra),
            message: format!("is not a file that shard {shard}'s run writes"),
        });
    }
    if let Some(absent) = expected.difference(&listed).next() {
        return Err(Error::InvalidDataset {
            path: dir.join(absent),
            message: format!(
                "shard {shard}'s run writes this file, but manifest.json does not list it"
            ),
        });
    }
    let index_path = dir.join(INDEX);
    let entries = crate::reader::parse_index(&fsio::read_plain(&index_path)?, dir, &index_path)?;
    let owned: Vec<u64> = shard.indices(manifest.run.pairs).collect();
    let listed_indices: Vec<u64> = entries.iter().map(|e| e.index).collect();
    if entries.len() as u64 != manifest.pairs_written || listed_indices != owned {
        return Err(Error::InvalidDataset {
            path: index_path,
            message: format!(
                "lists {} pair(s), but manifest.json says {} were written and shard {shard} of {} \
                 pairs owns {}",
                entries.len(),
                manifest.pairs_written,
                manifest.run.pairs,
                owned.len()
            ),
        });
    }
    Ok(manifest)
}

/// Deserialize a JSON object into a map, refusing a key that appears twice (serde's own map
/// keeps the last one silently, which would let a manifest say two things about one file).
pub fn unique_keys<'de, D>(
    deserializer: D,
) -> std::result::Result<BTreeMap<String, String>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    struct UniqueKeys;
    impl<'de> serde::de::Visitor<'de> for UniqueKeys {
        type Value = BTreeMap<String, String>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object of relative paths to SHA-256 strings")
        }

        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut access: A,
        ) -> std::result::Result<Self::Value, A::Error> {
            let mut map = BTreeMap::new();
            while let Some((key, value)) = access.next_entry::<String, String>()? {
                if map.contains_key(&key) {
                    return Err(serde::de::Error::custom(format!(
                        "duplicate entry {:?} in the file table",
                        shorten(&key)
                    )));
                }
                map.insert(key, value);
            }
            Ok(map)
        }
    }
    deserializer.deserialize_map(UniqueKeys)
}
