//! Dataset reader: list a dataset's pairs cheaply from `index.jsonl` (or by scanning `labels/`),
//! and load a pair's label as a [`PairSummary`], the fields the trainer reads. Unknown JSON keys
//! are ignored so newer writers stay readable.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::dataset_path;
use crate::{Error, Result};

/// `schema` of a pair label: the one schema the generator writes and this reader understands.
pub const PAIR_SCHEMA: &str = "parallax.pair/1";

/// One pair as listed in a dataset's `index.jsonl`, with paths resolved against its root.
#[derive(Debug, Clone, PartialEq)]
pub struct PairEntry {
    /// The dataset folder this pair belongs to.
    pub root: PathBuf,
    /// The pair's index inside its dataset.
    pub index: u64,
    /// Absolute (root-joined) path of the label JSON.
    pub label: PathBuf,
    /// Root-joined paths of view 1 and view 2.
    pub images: [PathBuf; 2],
    /// Distance from camera 2 to the target, metres.
    pub distance_m: f64,
    /// Target name.
    pub target: String,
}

/// `image_size` of a camera (the type the generator writes).
pub use scenes::camera::ImageSize;

/// The trainer's view of one camera of a pair label (OpenCV camera axes: x right, y down,
/// z forward; metres); the full camera the generator writes is `label::CameraLabel`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CameraSummary {
    /// Image path relative to the dataset root.
    pub image: String,
    /// Image size in pixels.
    pub image_size: ImageSize,
    /// Intrinsic matrix as written by the generator.
    #[serde(rename = "K")]
    pub k: serde_json::Value,
    /// World-to-camera rotation as written by the generator.
    #[serde(rename = "R_world_to_cam")]
    pub r_world_to_cam: serde_json::Value,
    /// World-to-camera translation.
    pub t_world_to_cam: [f64; 3],
    /// Camera centre in world coordinates.
    pub position_world: [f64; 3],
    /// Target centre in this camera's OpenCV axes, metres.
    pub target_in_cam: [f64; 3],
    /// Target centre minus camera centre, world axes, metres.
    pub target_offset_world: [f64; 3],
    /// Distance from this camera to the target centre, metres.
    pub distance_m: f64,
}

/// The trainer's view of the target of a pair; the full one the generator writes is
/// `label::TargetLabel`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TargetSummary {
    /// Target name.
    pub name: String,
    /// Target centre, world coordinates.
    pub center_world: [f64; 3],
    /// Target size, metres (as written by the generator).
    pub size_m: serde_json::Value,
}

/// The trainer's view of a pair's label (`labels/NNNNNN.json`): the fields it reads, lenient
/// so that old and hand-made toy datasets stay readable (`K` and `R` as raw JSON, `rig`
/// optional, unknown keys ignored). The full label written by generation is
/// `label::PairLabel` (with the `render` feature); every label it writes reads back as this.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PairSummary {
    /// Always [`PAIR_SCHEMA`].
    pub schema: String,
    /// Pair index.
    pub index: u64,
    /// Seed the pair was sampled from.
    pub seed: u64,
    /// The target.
    pub target: TargetSummary,
    /// Camera 1 then camera 2.
    pub cameras: [CameraSummary; 2],
    /// Distance from camera 2 to the target, metres.
    pub distance_m: f64,
    /// The camera rig (absent in labels written before the rig was recorded).
    #[serde(default)]
    pub rig: Option<RigSummary>,
}

/// The trainer's view of the camera rig of a pair (`rig` of the label): its kind and baseline;
/// the full rig the generator writes is `label::RigLabel`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RigSummary {
    /// `converged`, `parallel` or `calibration`.
    pub kind: String,
    /// Distance between the camera centres, metres.
    #[serde(default)]
    pub baseline_m: Option<f64>,
}

#[derive(Deserialize)]
struct IndexLine {
    index: u64,
    label: String,
    images: [String; 2],
    distance_m: f64,
    target: String,
}

/// List the pairs of one dataset folder, sorted by index.
///
/// Reads `index.jsonl` when present (cheap: no label is opened); otherwise scans `labels/*.json`
/// and reads each label.
pub fn list_pairs(root: &Path) -> Result<Vec<PairEntry>> {
    if !root.is_dir() {
        return Err(Error::InvalidDataset {
            path: root.to_path_buf(),
            message: "not a folder (expected a parallax dataset with index.jsonl or labels/)"
                .into(),
        });
    }
    let index_path = root.join("index.jsonl");
    let mut pairs = if index_path.is_file() {
        read_index(root, &index_path)?
    } else {
        scan_labels(root)?
    };
    pairs.sort_by_key(|p| p.index);
    if let Some(w) = pairs.windows(2).find(|w| w[0].index == w[1].index) {
        return Err(Error::InvalidDataset {
            path: root.to_path_buf(),
            message: format!("pair index {} is listed twice", w[0].index),
        });
    }
    Ok(pairs)
}

/// List the pairs of several dataset folders, in the order given, each sorted by index.
pub fn list_pairs_all(roots: &[PathBuf]) -> Result<Vec<PairEntry>> {
    let mut all = Vec::new();
    for root in roots {
        let pairs = list_pairs(root)?;
        if pairs.is_empty() {
            return Err(Error::InvalidDataset {
                path: root.clone(),
                message: "the dataset has no pairs".into(),
            });
        }
        all.extend(pairs);
    }
    Ok(all)
}

fn read_index(root: &Path, index_path: &Path) -> Result<Vec<PairEntry>> {
    let bytes = std::fs::read(index_path).map_err(|source| Error::Io {
        path: index_path.to_path_buf(),
        source,
    })?;
    parse_index(&bytes, root, index_path)
}

/// Parse the bytes of an `index.jsonl` (`index_path` names it in errors); paths are joined to
/// `root`. Blank lines are skipped; every other line must be one pair, with relative paths that
/// stay inside the dataset and a finite, non-negative distance.
pub fn parse_index(bytes: &[u8], root: &Path, index_path: &Path) -> Result<Vec<PairEntry>> {
    let text = std::str::from_utf8(bytes).map_err(|e| Error::Json {
        path: index_path.to_path_buf(),
        message: format!("not UTF-8 text ({e})"),
    })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, line)| {
            let bad = |message: String| Error::Json {
                path: index_path.to_path_buf(),
                message: format!("line {}: {message}", n + 1),
            };
            let l: IndexLine = serde_json::from_str(line).map_err(|e| {
                // serde_json counts lines within the one line given: report the column only.
                let message = e.to_string();
                let fault = message
                    .rsplit_once(" at line ")
                    .map_or(message.as_str(), |(fault, _)| fault);
                Error::Json {
                    path: index_path.to_path_buf(),
                    message: format!("line {}, column {}: {fault}", n + 1, e.column()),
                }
            })?;
            check_distance(l.distance_m).map_err(&bad)?;
            for p in [&l.label, &l.images[0], &l.images[1]] {
                dataset_path::check(p).map_err(&bad)?;
            }
            Ok(PairEntry {
                root: root.to_path_buf(),
                index: l.index,
                label: root.join(l.label),
                images: l.images.map(|i| root.join(i)),
                distance_m: l.distance_m,
                target: l.target,
            })
        })
        .collect()
}

/// A distance the trainer can learn from: finite and not negative.
fn check_distance(d: f64) -> std::result::Result<(), String> {
    if d.is_finite() && d >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "distance_m = {d} must be a finite number of metres >= 0"
        ))
    }
}

fn scan_labels(root: &Path) -> Result<Vec<PairEntry>> {
    let dir = root.join("labels");
    let io = |source| Error::Io {
        path: dir.clone(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::InvalidDataset {
            path: root.to_path_buf(),
            message: format!("neither index.jsonl nor a readable labels/ folder: {e}"),
        })?
        .map(|e| e.map(|e| e.path()).map_err(io))
        .collect::<Result<_>>()?;
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let label = load_label(&path)?;
            Ok(PairEntry {
                root: root.to_path_buf(),
                index: label.index,
                images: [0, 1].map(|i| root.join(&label.cameras[i].image)),
                distance_m: label.distance_m,
                target: label.target.name.clone(),
                label: path,
            })
        })
        .collect()
}

/// Read and check one label file.
pub fn load_label(path: &Path) -> Result<PairSummary> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_label(&bytes, path)
}

/// Parse and check the bytes of a label file (`path` names it in errors): the schema, a
/// finite non-negative distance per camera and for the pair, relative image paths inside the
/// dataset, finite target vectors.
pub fn parse_label(bytes: &[u8], path: &Path) -> Result<PairSummary> {
    let bad = |message: String| Error::Json {
        path: path.to_path_buf(),
        message,
    };
    let label: PairSummary =
        serde_json::from_slice(bytes).map_err(|e| bad(format!("not a valid pair label: {e}")))?;
    if label.schema != PAIR_SCHEMA {
        return Err(bad(format!(
            "schema is {:?}, this reader understands {PAIR_SCHEMA:?}",
            label.schema
        )));
    }
    check_distance(label.distance_m).map_err(&bad)?;
    for (n, cam) in label.cameras.iter().enumerate() {
        let field = |m: String| bad(format!("cameras[{n}]: {m}"));
        check_distance(cam.distance_m).map_err(field)?;
        dataset_path::check(&cam.image).map_err(field)?;
        let vectors = [
            ("target_in_cam", cam.target_in_cam),
            ("target_offset_world", cam.target_offset_world),
        ];
        if let Some((name, v)) = vectors
            .iter()
            .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        {
            return Err(field(format!("{name} = {v:?} must be finite")));
        }
    }
    Ok(label)
}

impl PairEntry {
    /// Load this pair's label.
    pub fn load_label(&self) -> Result<PairSummary> {
        load_label(&self.label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label_json(index: u64, d: f64) -> String {
        let cam = |n: u32| {
            format!(
                r#"{{"image":"images/{index:06}_{n}.png","image_size":{{"width":8,"height":6}},
                "K":[[10,0,4],[0,10,3],[0,0,1]],"R_world_to_cam":[[1,0,0],[0,1,0],[0,0,1]],
                "t_world_to_cam":[0,0,0],"position_world":[0,0,0],"target_in_cam":[0.1,0.2,{d}],
                "target_offset_world":[{d},0.5,-0.2],"distance_m":{d},"extra":1}}"#
            )
        };
        format!(
            r#"{{"schema":"parallax.pair/1","index":{index},"seed":7,"future_key":[1,2],
            "target":{{"name":"cube","center_world":[1,2,3],"size_m":0.3}},
            "cameras":[{},{}],"distance_m":{d}}}"#,
            cam(1),
            cam(2)
        )
    }

    #[test]
    fn index_and_label_scan_agree() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        std::fs::create_dir(root.join("labels")).unwrap();
        let mut index = String::new();
        for i in [2u64, 0, 1] {
            std::fs::write(
                root.join(format!("labels/{i:06}.json")),
                label_json(i, 1.0 + i as f64),
            )
            .unwrap();
            index += &format!(
                "{{\"index\":{i},\"label\":\"labels/{i:06}.json\",\"images\":[\"images/{i:06}_1.png\",\"images/{i:06}_2.png\"],\"distance_m\":{},\"target\":\"cube\"}}\n",
                1.0 + i as f64
            );
        }
        let scanned = list_pairs(root).unwrap();
        std::fs::write(root.join("index.jsonl"), index).unwrap();
        let listed = list_pairs(root).unwrap();
        assert_eq!(scanned, listed);
        assert_eq!(
            listed.iter().map(|p| p.index).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        assert_eq!(listed[2].images[1], root.join("images/000002_2.png"));
        let label = listed[1].load_label().unwrap();
        assert_eq!(label.cameras[1].target_offset_world, [2.0, 0.5, -0.2]);
        assert_eq!(label.distance_m, 2.0);
    }

    #[test]
    fn errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("index.jsonl");
        std::fs::write(&p, "{\"index\":0}\n").unwrap();
        let e = list_pairs(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("index.jsonl: line 1, column 11: missing field `label`"),
            "{e}"
        );
        let l = dir.path().join("bad.json");
        std::fs::write(&l, label_json(0, 1.0).replace("parallax.pair/1", "other/9")).unwrap();
        let e = load_label(&l).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains("schema"), "{e}");
        let e = list_pairs(&dir.path().join("missing"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing"), "{e}");
    }

    #[test]
    fn values_and_paths_are_checked() {
        let p = Path::new("labels/000000.json");
        let good = label_json(0, 1.5);
        assert!(parse_label(good.as_bytes(), p).is_ok());
        for (bad, fault) in [
            (
                good.replace("\"distance_m\":1.5}", "\"distance_m\":-1}"),
                "distance_m = -1",
            ),
            (
                good.replace("images/000000_2.png", "../../etc/passwd"),
                "cameras[1]",
            ),
            (
                good.replace("images/000000_1.png", "/etc/passwd"),
                "cameras[0]",
            ),
            (
                good.replace("[0.1,0.2,1.5]", "[0.1,0.2,1e999]"),
                "not a valid pair label",
            ),
            ("\u{0}".repeat(3), "not a valid pair label"),
        ] {
            let e = parse_label(bad.as_bytes(), p).unwrap_err().to_string();
            assert!(e.contains("000000.json") && e.contains(fault), "{e}");
        }
        let root = Path::new("/data");
        let line = |label: &str, d: &str| {
            format!(
                "\n{{\"index\":3,\"label\":\"{label}\",\"images\":[\"a.png\",\"b.png\"],\"distance_m\":{d},\"target\":\"t\"}}\n"
            )
        };
        let ok = parse_index(line("labels/x.json", "2").as_bytes(), root, p).unwrap();
        assert_eq!(ok[0].label, root.join("labels/x.json"));
        for (text, fault) in [
            (line("../x.json", "2"), "line 2: path \"../x.json\""),
            (line("", "2"), "line 2: path \"\""),
            (line("x.json", "-0.5"), "line 2: distance_m = -0.5"),
        ] {
            let e = parse_index(text.as_bytes(), root, p)
                .unwrap_err()
                .to_string();
            assert!(e.contains(fault), "{e}");
        }
        let e = parse_index(b"\xff\xfe", root, p).unwrap_err().to_string();
        assert!(e.contains("UTF-8"), "{e}");
    }
}
