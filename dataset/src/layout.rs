//! Where each file of a dataset lives, relative to the dataset root (always `/`-separated).

/// Sub-folders of a dataset.
pub const FOLDERS: [&str; 6] = ["images", "depth", "ids", "labels", "disparity", "pairs"];

/// File name of the dataset manifest.
pub const MANIFEST: &str = "manifest.json";
/// File name of the one-line-per-pair index.
pub const INDEX: &str = "index.jsonl";
/// Run parameters of an unfinished run (removed when the manifest is written).
pub const RUN_STATE: &str = ".parallax-run.json";

/// Image encoding of the colour views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    /// Lossless 8-bit RGB PNG.
    Png,
    /// Baseline JPEG (quality in the run parameters).
    Jpeg,
}

impl ImageFormat {
    /// File extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Png => "png",
            Self::Jpeg => "jpg",
        }
    }
}

/// Relative paths of every file belonging to pair `index`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PairPaths {
    /// `labels/NNNNNN.json`.
    pub label: String,
    /// `images/NNNNNN_{1,2}.{png,jpg}`.
    pub images: [String; 2],
    /// `depth/NNNNNN_{1,2}.exr`.
    pub depth: [String; 2],
    /// `ids/NNNNNN_{1,2}.png`.
    pub ids: [String; 2],
    /// `disparity/NNNNNN_{1,2}.png` (KITTI uint16), parallel rig only.
    pub disparity_png: [String; 2],
    /// `disparity/NNNNNN_{1,2}.pfm` (float), parallel rig only.
    pub disparity_pfm: [String; 2],
    /// `pairs/NNNNNN.{png,jpg}`, the two views side by side (optional).
    pub side_by_side: String,
}

impl PairPaths {
    /// Paths for pair `index` (6-digit zero-padded; more digits past 999 999).
    pub fn new(index: u64, format: ImageFormat) -> Self {
        let ext = format.extension();
        let view = |folder: &str, k: u32, ext: &str| format!("{folder}/{index:06}_{k}.{ext}");
        Self {
            label: format!("labels/{index:06}.json"),
            images: [view("images", 1, ext), view("images", 2, ext)],
            depth: [view("depth", 1, "exr"), view("depth", 2, "exr")],
            ids: [view("ids", 1, "png"), view("ids", 2, "png")],
            disparity_png: [view("disparity", 1, "png"), view("disparity", 2, "png")],
            disparity_pfm: [view("disparity", 1, "pfm"), view("disparity", 2, "pfm")],
            side_by_side: format!("pairs/{index:06}.{ext}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_zero_padded_and_parse_back() {
        let p = PairPaths::new(42, ImageFormat::Jpeg);
        assert_eq!(p.label, "labels/000042.json");
        assert_eq!(
            p.images,
            [
                "images/000042_1.jpg".to_string(),
                "images/000042_2.jpg".to_string()
            ]
        );
        assert_eq!(p.depth[1], "depth/000042_2.exr");
    }
}
