//! `parallax verify`: check a dataset's files against its manifest and re-render pairs to
//! compare byte for byte. The folder is checked first as `merge` checks a shard
//! (`inventory`): a link, a special file or a file the manifest does not list is an error, and
//! no file outside the folder is opened.

use std::path::Path;

use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use scenes::Scene;

use crate::dataset_path;
use crate::error::{Error, Result};
use crate::fsio;
use crate::inventory::{self, Discrepancy};
use crate::layout::MANIFEST;
use crate::manifest::{AdapterInfo, Manifest};
use crate::pair::{PairMaker, encode_pair, pair_files};
use crate::shard::Shard;

/// What `verify` found.
#[derive(Debug, Clone, Default)]
pub struct VerifyReport {
    /// Files whose bytes were checked against the manifest.
    pub files_hashed: usize,
    /// Files missing or differing from their manifest SHA-256.
    pub corrupt: Vec<String>,
    /// Pairs re-rendered.
    pub pairs_rendered: usize,
    /// Re-rendered files that differ from the dataset's.
    pub mismatches: Vec<String>,
    /// Set when the renderer adapter differs from the dataset's (pixels may then differ).
    pub other_adapter: Option<AdapterInfo>,
}

impl VerifyReport {
    /// Whether everything matched.
    pub fn ok(&self) -> bool {
        self.corrupt.is_empty() && self.mismatches.is_empty()
    }
}

/// Verify `dir`: hash every file of the manifest, then re-render all pairs of the folder or
/// `sample` of them chosen with `pick_seed`, calling `progress` after each re-rendered pair.
pub fn verify(
    dir: &Path,
    manifest: &Manifest,
    scene: Scene,
    renderer: renderer::Renderer,
    sample_count: Option<usize>,
    pick_seed: u64,
    progress: &dyn Fn(usize, usize),
) -> Result<VerifyReport> {
    let mut report = VerifyReport::default();
    for path in manifest.files.keys() {
        dataset_path::check(path).map_err(|message| Error::InvalidDataset {
            path: dir.join(MANIFEST),
            message: format!("file table: {message}"),
        })?;
    }
    // A link or a stray file is refused outright; a missing file is what verify reports.
    let listing = inventory::scan(dir)?;
    for discrepancy in inventory::compare(manifest, &listing) {
        match discrepancy {
            Discrepancy::Missing(_) => {}
            other => return Err(other.to_error(dir)),
        }
    }
    for (path, sha) in &manifest.files {
        report.files_hashed += 1;
        match fsio::read_plain(&dir.join(path)) {
            Ok(bytes) if &fsio::sha256_hex(&bytes) == sha => {}
            _ => report.corrupt.push(path.clone()),
        }
    }
    let adapter = AdapterInfo::from(renderer.adapter());
    if adapter != manifest.run.adapter {
        report.other_adapter = Some(adapter);
    }
    let indices: Vec<u64> = manifest
        .shard
        .unwrap_or(Shard::WHOLE)
        .indices(manifest.run.pairs)
        .collect();
    let chosen: Vec<u64> = match sample_count {
        Some(n) if n < indices.len() => {
            let mut rng = ChaCha8Rng::seed_from_u64(pick_seed);
            let mut picked: Vec<u64> = sample(&mut rng, indices.len(), n)
                .into_iter()
                .map(|k| indices[k])
                .collect();
            picked.sort_unstable();
            picked
        }
        _ => indices,
    };
    let mut maker = PairMaker::new(renderer, scene, &manifest.run)?;
    for (done, &index) in chosen.iter().enumerate() {
        let pair = maker.make(index)?;
        let files = encode_pair(&pair, &manifest.run)?;
        debug_assert_eq!(
            files.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>(),
            pair_files(index, &manifest.run)
        );
        for (path, bytes) in files {
            match fsio::read_plain(&dir.join(&path)) {
                Ok(on_disk) if on_disk == bytes => {}
                _ => report.mismatches.push(path),
            }
        }
        report.pairs_rendered += 1;
        progress(done + 1, chosen.len());
    }
    report
        .mismatches
        .extend(crate::coco::differing(dir, manifest, &maker));
    Ok(report)
}
