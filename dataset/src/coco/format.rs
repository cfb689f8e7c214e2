//! The COCO instances file as written: `images`, `categories`, `annotations`, one entry per
//! line in a fixed key order, so the same content always gives the same bytes (and a file
//! diffs and greps line by line).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::objects::Category;
use crate::error::{Error, Result};

/// One COCO file: the views of one camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CocoFile {
    /// One per pair, by id.
    pub images: Vec<Image>,
    /// Every mesh of the scene, by id.
    pub categories: Vec<Category>,
    /// One per object visible in a view, by id.
    pub annotations: Vec<Annotation>,
}

/// One view.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Image {
    /// The pair index.
    pub id: u64,
    /// The colour image, relative to the dataset root, as the pair's label names it.
    pub file_name: String,
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
}

/// One object visible in one view.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Annotation {
    /// Pair index × 65 536 + instance id: unique, and the same in a shard as in the whole run.
    pub id: u64,
    /// The pair index.
    pub image_id: u64,
    /// The object's mesh.
    pub category_id: u32,
    /// Its pixels in the id map.
    pub segmentation: Rle,
    /// Number of its pixels.
    pub area: u64,
    /// `[x, y, width, height]`, pixels (pycocotools' `toBbox` of the mask).
    pub bbox: [u32; 4],
    /// Always 0: one object per annotation.
    pub iscrowd: u8,
    /// Its instance id in `ids/*.png`.
    pub parallax_id: u16,
    /// Its object name in the scene.
    pub parallax_object: String,
    /// Whether it is the pair's target.
    pub parallax_target: bool,
}

/// COCO's compressed run-length encoding of a mask.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rle {
    /// `[height, width]`.
    pub size: [u32; 2],
    /// `rleToString` of the column-major runs.
    pub counts: String,
}

/// The file's bytes: each list entry on a line of its own, a trailing newline.
pub fn to_bytes(file: &CocoFile, what: &Path) -> Result<Vec<u8>> {
    let mut out = b"{\n".to_vec();
    list(&mut out, "images", &file.images, what)?;
    out.extend_from_slice(b",\n");
    list(&mut out, "categories", &file.categories, what)?;
    out.extend_from_slice(b",\n");
    list(&mut out, "annotations", &file.annotations, what)?;
    out.extend_from_slice(b"\n}\n");
    Ok(out)
}

fn list<T: Serialize>(out: &mut Vec<u8>, key: &str, items: &[T], what: &Path) -> Result<()> {
    out.extend_from_slice(format!("\"{key}\": [").as_bytes());
    for (k, item) in items.iter().enumerate() {
        out.extend_from_slice(if k == 0 { b"\n" } else { b",\n" });
        serde_json::to_writer(&mut *out, item).map_err(|e| Error::Json {
            path: what.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    if !items.is_empty() {
        out.push(b'\n');
    }
    out.push(b']');
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_entry_per_line_in_a_fixed_order_and_back() {
        let file = CocoFile {
            images: vec![Image {
                id: 3,
                file_name: "images/000003_1.png".into(),
                width: 4,
                height: 2,
            }],
            categories: vec![Category {
                id: 1,
                name: "builtin:vase".into(),
                supercategory: "target".into(),
            }],
            annotations: Vec::new(),
        };
        let bytes = to_bytes(&file, Path::new("a.json")).unwrap();
        assert_eq!(
            String::from_utf8(bytes.clone()).unwrap(),
            "{\n\"images\": [\n{\"id\":3,\"file_name\":\"images/000003_1.png\",\"width\":4,\"height\":2}\n],\n\
             \"categories\": [\n{\"id\":1,\"name\":\"builtin:vase\",\"supercategory\":\"target\"}\n],\n\
             \"annotations\": []\n}\n"
        );
        let back: CocoFile = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(back, file);
    }
}
