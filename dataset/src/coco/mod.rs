//! COCO instance annotations beside a dataset: `annotations/coco_1.json` and `coco_2.json`,
//! the views of camera 1 and camera 2 in the COCO instances format (`docs/dataset-format.md`).
//!
//! Both files are made from what the dataset already holds, the labels and the id PNGs, plus
//! the category table of the prepared scene (`objects`). So `generate --coco` (after its
//! pairs are written, resumed ones included), `parallax coco` on an older dataset and
//! `verify` share one code path; `merge` joins the shards' files, whose categories agree
//! because no shard's table depends on its pairs.

mod format;
pub(crate) mod objects;
mod rle;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use scenes::Scene;
use scenes::camera::ImageSize;

use crate::error::{Error, Result};
use crate::fsio;
use crate::generate::finalise;
use crate::label::{CameraLabel, PairLabel};
use crate::layout::PairPaths;
use crate::manifest::{Manifest, RunParams, read_json};
use crate::pair::{PairMaker, PreparedScene};
use crate::shard::Shard;
use format::{Annotation, CocoFile, Image, Rle};
use objects::ObjectTable;
use rle::{IdMap, compress};

/// The folder of the annotation files.
pub const FOLDER: &str = "annotations";

/// Relative path of camera `camera`'s file (0-based: `annotations/coco_1.json` for camera 1).
pub fn path(camera: usize) -> String {
    format!("{FOLDER}/coco_{}.json", camera + 1)
}

/// The annotation files a dataset made with `run` holds (none without `run.coco`).
pub fn files(run: &RunParams) -> Vec<String> {
    if run.coco {
        (0..2).map(path).collect()
    } else {
        Vec::new()
    }
}

/// Whether a manifest path is one of the annotation files.
pub fn is_annotation_file(relative: &str) -> bool {
    (0..2).any(|k| path(k) == relative)
}

/// The bytes of both files for pairs `indices` of the dataset in `dir`, from its labels and
/// id PNGs. Errors name the file that is missing or malformed.
pub fn build(
    dir: &Path,
    run: &RunParams,
    indices: &[u64],
    table: &ObjectTable,
) -> Result<[Vec<u8>; 2]> {
    let mut files = [(); 2].map(|()| CocoFile {
        images: Vec::new(),
        categories: table.categories().to_vec(),
        annotations: Vec::new(),
    });
    for &index in indices {
        let paths = PairPaths::new(index, run.image_format);
        let label_path = dir.join(&paths.label);
        let label: PairLabel = read_json(&label_path)?;
        if label.index != index || label.cameras.len() != 2 {
            return Err(Error::InvalidDataset {
                path: label_path,
                message: format!(
                    "expected the label of pair {index} with 2 cameras, found pair {} with {}",
                    label.index,
                    label.cameras.len()
                ),
            });
        }
        for ((camera, ids), file) in label.cameras.iter().zip(&paths.ids).zip(&mut files) {
            // The layout's id PNG, not a path read from the label: only our own files are opened.
            let ids_path = dir.join(ids);
            let view = View {
                index,
                camera,
                target: label.target.id,
                ids: &read_ids(&ids_path, camera.image_size)?,
                path: &ids_path,
            };
            view.annotate(file, table)?;
        }
    }
    let [one, two] = &files;
    Ok([
        format::to_bytes(one, &dir.join(path(0)))?,
        format::to_bytes(two, &dir.join(path(1)))?,
    ])
}

/// One camera's view of a pair while it is annotated.
struct View<'a> {
    index: u64,
    camera: &'a CameraLabel,
    target: u16,
    ids: &'a [u16],
    path: &'a Path,
}

impl View<'_> {
    /// Add the view's image and one annotation per visible object to `file`.
    fn annotate(&self, file: &mut CocoFile, table: &ObjectTable) -> Result<()> {
        let invalid = |message: String| Error::InvalidDataset {
            path: self.path.to_path_buf(),
            message,
        };
        let ImageSize { width, height } = self.camera.image_size;
        let map = IdMap::new(self.ids, width, height).map_err(invalid)?;
        file.images.push(Image {
            id: self.index,
            file_name: self.camera.image.clone(),
            width,
            height,
        });
        let first_id = self
            .index
            .checked_mul(1 << 16)
            .ok_or_else(|| invalid(format!("pair index {} is too large", self.index)))?;
        for mask in map.instances() {
            let (name, category_id) = table.object(mask.id).ok_or_else(|| {
                invalid(format!(
                    "instance id {} names no object of the dataset's scene",
                    mask.id
                ))
            })?;
            file.annotations.push(Annotation {
                id: first_id + u64::from(mask.id),
                image_id: self.index,
                category_id,
                segmentation: Rle {
                    size: [height, width],
                    counts: compress(&mask.counts),
                },
                area: mask.area,
                bbox: mask.bbox,
                iscrowd: 0,
                parallax_id: mask.id,
                parallax_object: name.to_string(),
                parallax_target: mask.id == self.target,
            });
        }
        Ok(())
    }
}

/// The 16-bit instance ids of an id PNG of `size`.
fn read_ids(path: &Path, size: ImageSize) -> Result<Vec<u16>> {
    let fault = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let bytes = fsio::read_plain(path)?;
    let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| fault(e.to_string()))?;
    let image::DynamicImage::ImageLuma16(ids) = image else {
        return Err(fault(
            "not a 16-bit greyscale id PNG (ids/*.png of a parallax dataset)".into(),
        ));
    };
    if ids.dimensions() != (size.width, size.height) {
        return Err(fault(format!(
            "is {}×{} pixels but its label says {}×{}",
            ids.width(),
            ids.height(),
            size.width,
            size.height
        )));
    }
    Ok(ids.into_raw())
}

/// Write both files for pairs `indices` of `dir`; returns their SHA-256 by relative path.
pub fn annotate(
    dir: &Path,
    run: &RunParams,
    indices: &[u64],
    table: &ObjectTable,
) -> Result<BTreeMap<String, String>> {
    let built = build(dir, run, indices, table)?;
    fsio::create_dir(&dir.join(FOLDER))?;
    let mut hashes = BTreeMap::new();
    for (k, bytes) in built.iter().enumerate() {
        fsio::write_atomic(&dir.join(path(k)), bytes)?;
        hashes.insert(path(k), fsio::sha256_hex(bytes));
    }
    Ok(hashes)
}

/// `verify`: the annotation files of the dataset in `dir` that differ from what its labels and
/// id PNGs give with `maker`'s scene (both when those cannot be read: `verify` reports the
/// broken file itself). None without annotations.
pub fn differing(dir: &Path, manifest: &Manifest, maker: &PairMaker) -> Vec<String> {
    let run = &manifest.run;
    if !run.coco {
        return Vec::new();
    }
    let table = ObjectTable::of_maker(maker);
    let indices: Vec<u64> = manifest
        .shard
        .unwrap_or(Shard::WHOLE)
        .indices(run.pairs)
        .collect();
    let built = build(dir, run, &indices, &table);
    files(run)
        .into_iter()
        .enumerate()
        .filter(|(k, p)| match &built {
            Ok(bytes) => fsio::read_plain(&dir.join(p)).ok().as_ref() != Some(&bytes[*k]),
            Err(_) => true,
        })
        .map(|(_, p)| p)
        .collect()
}

/// `merge`: join the shards' annotation files into `out` (nothing when the run has none).
/// Each shard file is checked against its manifest's SHA-256 and must list the same
/// categories. Returns the merged files' SHA-256 by relative path.
pub fn merge_shards(
    out: &Path,
    shards: &[(PathBuf, Manifest)],
) -> Result<BTreeMap<String, String>> {
    let mut hashes = BTreeMap::new();
    let Some((_, first)) = shards.first() else {
        return Ok(hashes);
    };
    for relative in files(&first.run) {
        let mut merged: Option<CocoFile> = None;
        for (dir, manifest) in shards {
            let shard_path = dir.join(&relative);
            let file = read_shard_file(&shard_path, manifest.files.get(&relative))?;
            match &mut merged {
                None => merged = Some(file),
                Some(m) if m.categories != file.categories => {
                    return Err(Error::InvalidDataset {
                        path: shard_path,
                        message: format!(
                            "lists other categories than {} (shards of different scenes?)",
                            shards[0].0.join(&relative).display()
                        ),
                    });
                }
                Some(m) => {
                    m.images.extend(file.images);
                    m.annotations.extend(file.annotations);
                }
            }
        }
        let Some(mut file) = merged else { continue };
        // Ids are pair indices (images) and index × 65 536 + instance id (annotations), so
        // sorting gives the order of a single-process run.
        file.images.sort_by_key(|i| i.id);
        file.annotations.sort_by_key(|a| a.id);
        let target = out.join(&relative);
        let bytes = format::to_bytes(&file, &target)?;
        fsio::create_dir(&out.join(FOLDER))?;
        fsio::write_atomic(&target, &bytes)?;
        hashes.insert(relative, fsio::sha256_hex(&bytes));
    }
    Ok(hashes)
}

/// A shard's annotation file, checked against the SHA-256 its manifest lists.
fn read_shard_file(path: &Path, sha: Option<&String>) -> Result<CocoFile> {
    let invalid = |message: &str| Error::InvalidDataset {
        path: path.to_path_buf(),
        message: message.into(),
    };
    let sha = sha.ok_or_else(|| invalid("is not listed in its shard's manifest"))?;
    let bytes = fsio::read_plain(path)?;
    if &fsio::sha256_hex(&bytes) != sha {
        return Err(invalid(
            "content does not match its manifest SHA-256 (corrupted shard)",
        ));
    }
    serde_json::from_slice(&bytes).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// `parallax coco`: write the annotation files of a finished dataset (or shard) made without
/// them, from its id PNGs, and rewrite its manifest as `generate --coco` would have written
/// it. `scene` is the dataset's scene (as `verify` loads it). Returns the new manifest.
pub fn add_to_dataset(dir: &Path, manifest: &Manifest, scene: Scene) -> Result<Manifest> {
    // The folder is read before anything is written: no links, no stray or missing files.
    crate::inventory::check_listing(dir, manifest)?;
    let run = RunParams {
        coco: true,
        ..manifest.run.clone()
    };
    let prepared = PreparedScene::new(scene, &run)?;
    let table = ObjectTable::new(prepared.scene(), prepared.targets());
    let shard = manifest.shard.unwrap_or(Shard::WHOLE);
    let indices: Vec<u64> = shard.indices(run.pairs).collect();
    let mut known = manifest.files.clone();
    known.extend(annotate(dir, &run, &indices, &table)?);
    finalise(dir, &run, shard, &indices, &known)
}
