//! Real rectified stereo photographs with metric ground truth: the three Middlebury 2014 scenes
//! shipped in `tests/real-photos/middlebury/` (licence and origin in its README), or any
//! folder of scenes in the archive's own layout ([`SceneFiles::from_dir`]: `im0.png`,
//! `im1.png`, `calib.txt` and the ground-truth disparity, `disp0GT.pfm` as the archive has it
//! or `disp0GT.png` as shipped here).
//!
//! A parallax network answers for the target the rig is aimed at: the object on the ray from
//! the middle of the baseline along the cameras' common axis. [`RealPair::rig_centre_target`]
//! finds that object in the photographs and its distance from camera 2 (the right camera) from
//! the ground-truth disparity, and [`RealPair::calibration_json`] writes the archive's
//! calibration as a parallax calibration file — each camera its own `K` (their principal
//! points differ by the archive's `doffs`) and the baseline —, the file a user of such a rig
//! gives `predict --calibration`.

use std::path::Path;

use anyhow::{Context, bail};
use image::RgbImage;
use scenes::Intrinsics;

mod pfm;

/// One shipped scene: its name and the bytes of its files.
pub struct ShippedScene {
    /// The scene's name in the archive.
    pub name: &'static str,
    /// Left photograph (`im0.png`).
    pub left_png: &'static [u8],
    /// Right photograph (`im1.png`).
    pub right_png: &'static [u8],
    /// The archive's `calib.txt`.
    pub calib: &'static str,
    /// Ground-truth disparity of the left photograph, 16-bit PNG, value = disparity × 256.
    pub disparity_png: &'static [u8],
}

macro_rules! shipped {
    ($name:literal) => {
        ShippedScene {
            name: $name,
            left_png: include_bytes!(concat!(
                "../tests/real-photos/middlebury/",
                $name,
                "/im0.png"
            )),
            right_png: include_bytes!(concat!(
                "../tests/real-photos/middlebury/",
                $name,
                "/im1.png"
            )),
            calib: include_str!(concat!(
                "../tests/real-photos/middlebury/",
                $name,
                "/calib.txt"
            )),
            disparity_png: include_bytes!(concat!(
                "../tests/real-photos/middlebury/",
                $name,
                "/disp0GT.png"
            )),
        }
    };
}

/// The shipped Middlebury 2014 scenes (quarter resolution).
pub const SHIPPED: [ShippedScene; 3] = [
    shipped!("Adirondack"),
    shipped!("Motorcycle"),
    shipped!("Recycle"),
];

/// A rectified pair: both photographs, each camera's intrinsics, the baseline and the
/// ground-truth disparity of the left photograph.
pub struct RealPair {
    /// Scene name.
    pub name: String,
    /// Left photograph (camera 1).
    pub left: RgbImage,
    /// Right photograph (camera 2, `baseline_m` to the right of camera 1).
    pub right: RgbImage,
    /// Intrinsics of the left photograph.
    pub left_k: Intrinsics,
    /// Intrinsics of the right photograph (same focal length and row, its own `cx`).
    pub right_k: Intrinsics,
    /// Distance between the camera centres, metres.
    pub baseline_m: f64,
    /// Disparity of each left pixel in pixels (`x_left − x_right` of the archive's images),
    /// NaN where unknown; row-major.
    disparity: Vec<f32>,
}

/// The target a rig aimed from the middle of its baseline along the cameras' axis would answer
/// for, from the ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigCentreTarget {
    /// Where it appears in the left photograph, pixels.
    pub left_pixel: (f64, f64),
    /// Its depth (along the cameras' axis), metres.
    pub depth_m: f64,
    /// Its distance from camera 2, metres: what `predict` answers.
    pub distance_m: f64,
    /// The nearest and farthest distance from camera 2 in the 9×9-pixel window around it: how
    /// clear-cut "the target" is (a wide span means an edge between near and far).
    pub span_m: (f64, f64),
}

impl ShippedScene {
    /// The scene's files.
    pub fn files(&self) -> SceneFiles {
        SceneFiles {
            name: self.name.to_string(),
            left_png: self.left_png.to_vec(),
            right_png: self.right_png.to_vec(),
            calib: self.calib.to_string(),
            ground_truth: GroundTruth::Png16(self.disparity_png.to_vec()),
        }
    }

    /// Decode the scene.
    pub fn load(&self) -> anyhow::Result<RealPair> {
        self.files().load()
    }
}

/// How a scene's ground-truth disparity is stored.
#[derive(Debug, Clone)]
pub enum GroundTruth {
    /// `disp0GT.png`: 16-bit grey, value = disparity × 256, 0 = unknown (as shipped here).
    Png16(Vec<u8>),
    /// `disp0GT.pfm`: the archive's own file, 32-bit floats, infinity = unknown.
    Pfm(Vec<u8>),
}

impl GroundTruth {
    /// The file name the archive layout gives it.
    fn file_name(&self) -> &'static str {
        match self {
            GroundTruth::Png16(_) => "disp0GT.png",
            GroundTruth::Pfm(_) => "disp0GT.pfm",
        }
    }

    fn bytes(&self) -> &[u8] {
        match self {
            GroundTruth::Png16(b) | GroundTruth::Pfm(b) => b,
        }
    }

    /// The disparity of every left pixel, row-major from the top, NaN where unknown.
    fn decode(&self) -> anyhow::Result<Disparity> {
        match self {
            GroundTruth::Png16(bytes) => {
                let image = image::load_from_memory(bytes)
                    .context("cannot decode disp0GT.png")?
                    .to_luma16();
                let values = image
                    .pixels()
                    .map(|p| match p.0[0] {
                        0 => f32::NAN,
                        v => f32::from(v) / 256.0,
                    })
                    .collect();
                Ok(Disparity {
                    width: image.width(),
                    height: image.height(),
                    values,
                })
            }
            GroundTruth::Pfm(bytes) => pfm::decode(bytes).context("disp0GT.pfm"),
        }
    }
}

/// A ground-truth disparity map: pixels of the left photograph, NaN where unknown.
struct Disparity {
    width: u32,
    height: u32,
    /// Row-major from the top row.
    values: Vec<f32>,
}

/// One scene's files, as the archive lays them out.
#[derive(Debug, Clone)]
pub struct SceneFiles {
    /// The scene's name (its folder's).
    pub name: String,
    /// Left photograph (`im0.png`).
    pub left_png: Vec<u8>,
    /// Right photograph (`im1.png`).
    pub right_png: Vec<u8>,
    /// The archive's `calib.txt`.
    pub calib: String,
    /// Ground-truth disparity of the left photograph.
    pub ground_truth: GroundTruth,
}

impl SceneFiles {
    /// Read a scene folder in the archive's layout: `im0.png`, `im1.png`, `calib.txt`, and
    /// `disp0GT.pfm` (the archive's ground truth) or `disp0GT.png` (16-bit, × 256).
    pub fn from_dir(dir: &Path) -> anyhow::Result<SceneFiles> {
        let read = |file: &str| {
            let path = dir.join(file);
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))
        };
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .with_context(|| format!("{}: not a scene folder", dir.display()))?;
        let ground_truth = if dir.join("disp0GT.pfm").is_file() {
            GroundTruth::Pfm(read("disp0GT.pfm")?)
        } else if dir.join("disp0GT.png").is_file() {
            GroundTruth::Png16(read("disp0GT.png")?)
        } else {
            bail!(
                "{}: no ground truth (hint: copy the scene's disp0GT.pfm from the archive's \
                 ground-truth download, MiddEval3-GT0, beside im0.png)",
                dir.display()
            );
        };
        let calib = String::from_utf8(read("calib.txt")?)
            .with_context(|| format!("{}: calib.txt is not text", dir.display()))?;
        Ok(SceneFiles {
            name,
            left_png: read("im0.png")?,
            right_png: read("im1.png")?,
            calib,
            ground_truth,
        })
    }

    /// Every scene folder in `dir` (sub-folders holding a `calib.txt`), by name; an error with
    /// fewer than two scenes that are not retakes of each other (the two-scenes input pairs
    /// each scene with another, see [`other_scene`]).
    pub fn all_in(dir: &Path) -> anyhow::Result<Vec<SceneFiles>> {
        let entries = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read the scenes folder {}", dir.display()))?;
        let mut folders = Vec::new();
        for entry in entries {
            let path = entry
                .with_context(|| format!("cannot read the scenes folder {}", dir.display()))?
                .path();
            if path.join("calib.txt").is_file() {
                folders.push(path);
            }
        }
        folders.sort();
        let scenes: Vec<SceneFiles> = folders
            .iter()
            .map(|f| SceneFiles::from_dir(f))
            .collect::<anyhow::Result<_>>()?;
        let names: Vec<&str> = scenes.iter().map(|s| s.name.as_str()).collect();
        if other_scene(&names, 0).is_none() {
            bail!(
                "{}: {} scene folders (with calib.txt) found, at least 2 of different scenes \
                 needed (the two-scenes input pairs one scene's left view with another's right; \
                 retakes such as Motorcycle and MotorcycleE are one scene)",
                dir.display(),
                folders.len()
            );
        }
        Ok(scenes)
    }

    /// Decode the scene.
    pub fn load(&self) -> anyhow::Result<RealPair> {
        let decode = |bytes: &[u8], file: &str| {
            image::load_from_memory(bytes)
                .with_context(|| format!("{}: cannot decode {file}", self.name))
                .map(|i| i.to_rgb8())
        };
        let left = decode(&self.left_png, "im0.png")?;
        let right = decode(&self.right_png, "im1.png")?;
        let disparity = self
            .ground_truth
            .decode()
            .with_context(|| format!("scene {}", self.name))?;
        RealPair::new(&self.name, left, right, &self.calib, disparity)
            .with_context(|| format!("scene {}", self.name))
    }

    /// Write the scene's files into `dir` (created), as in the archive.
    pub fn write_to(&self, dir: &Path) -> anyhow::Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        for (file, bytes) in [
            ("im0.png", self.left_png.as_slice()),
            ("im1.png", self.right_png.as_slice()),
            ("calib.txt", self.calib.as_bytes()),
            (self.ground_truth.file_name(), self.ground_truth.bytes()),
        ] {
            let path = dir.join(file);
            dataset::write_atomic(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
}

impl RealPair {
    /// A pair from its photographs, the text of its `calib.txt` and its ground-truth disparity.
    fn new(
        name: &str,
        left: RgbImage,
        right: RgbImage,
        calib: &str,
        disparity: Disparity,
    ) -> anyhow::Result<RealPair> {
        let calib = Calib::parse(calib).context("calib.txt")?;
        let size = left.dimensions();
        if right.dimensions() != size || (disparity.width, disparity.height) != size {
            bail!(
                "im0 is {}×{}, im1 {}×{}, the disparity {}×{}: they must agree",
                size.0,
                size.1,
                right.width(),
                right.height(),
                disparity.width,
                disparity.height
            );
        }
        if (calib.width, calib.height) != size {
            bail!(
                "calib.txt gives {}×{}, the photographs are {}×{}",
                calib.width,
                calib.height,
                size.0,
                size.1
            );
        }
        let k = |cam: [f64; 3]| Intrinsics {
            width: size.0,
            height: size.1,
            fx: cam[0],
            fy: cam[0],
            cx: cam[1],
            cy: cam[2],
        };
        Ok(RealPair {
            name: name.to_string(),
            left,
            right,
            left_k: k(calib.cam0),
            right_k: k(calib.cam1),
            baseline_m: calib.baseline_mm / 1000.0,
            disparity: disparity.values,
        })
    }

    /// The pair's calibration as a parallax calibration file: `cameras[0]` the left camera
    /// (view 1), `cameras[1]` the right (view 2), each with its `K`, no distortion (the archive's
    /// photographs are rectified), the calibration's image size and `baseline_m`.
    pub fn calibration_json(&self) -> String {
        let camera = |k: &Intrinsics| {
            serde_json::json!({
                "K": [[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]],
                "dist_coeffs": [0.0, 0.0, 0.0, 0.0, 0.0],
                "image_size": {"width": k.width, "height": k.height},
            })
        };
        let file = serde_json::json!({
            "cameras": [camera(&self.left_k), camera(&self.right_k)],
            "baseline_m": self.baseline_m,
        });
        format!("{file:#}\n")
    }

    /// Ground-truth disparity (archive convention, without `doffs`) at left pixel (x, y).
    fn disparity_at(&self, x: i64, y: i64) -> Option<f64> {
        let (w, h) = (i64::from(self.left_k.width), i64::from(self.left_k.height));
        if !(0..w).contains(&x) || !(0..h).contains(&y) {
            return None;
        }
        let d = self.disparity[(y * w + x) as usize];
        d.is_finite().then_some(f64::from(d))
    }

    /// Depth and distance from camera 2 of the left pixel (x, y) with archive disparity `d`.
    fn point(&self, x: f64, y: f64, d: f64) -> (f64, f64) {
        let k = &self.left_k;
        let full = d + (self.right_k.cx - k.cx);
        let depth = k.fx * self.baseline_m / full;
        let (px, py) = ((x - k.cx) * depth / k.fx, (y - k.cy) * depth / k.fy);
        let distance = ((px - self.baseline_m).powi(2) + py.powi(2) + depth.powi(2)).sqrt();
        (depth, distance)
    }

    /// The target on the ray from the middle of the baseline along the cameras' axis, found in
    /// the left photograph where that ray appears (`x = cx + (d + doffs)/2` on row `cy`, solved
    /// for the ground truth's `d`), with the median disparity of the 9×9 window around it.
    /// `None` when the ground truth there is mostly unknown.
    pub fn rig_centre_target(&self) -> Option<RigCentreTarget> {
        let k = &self.left_k;
        let doffs = self.right_k.cx - k.cx;
        let y = k.cy.round() as i64;
        let mut x = k.cx + doffs / 2.0;
        let mut window = Vec::new();
        for _ in 0..20 {
            window.clear();
            let xi = x.round() as i64;
            for dy in -4..=4 {
                for dx in -4..=4 {
                    window.extend(self.disparity_at(xi + dx, y + dy));
                }
            }
            if window.len() < 41 {
                return None;
            }
            window.sort_by(f64::total_cmp);
            let next = k.cx + (window[window.len() / 2] + doffs) / 2.0;
            let moved = (next - x).abs();
            x = next;
            if moved < 0.01 {
                break;
            }
        }
        let median = window[window.len() / 2];
        let (depth_m, distance_m) = self.point(x, k.cy, median);
        // Larger disparity is nearer.
        let near = self.point(x, k.cy, window[window.len() - 1]).1;
        let far = self.point(x, k.cy, window[0]).1;
        Some(RigCentreTarget {
            left_pixel: (x, k.cy),
            depth_m,
            distance_m,
            span_m: (near, far),
        })
    }
}

/// The values of a Middlebury `calib.txt` parallax uses.
struct Calib {
    /// `[f, cx, cy]` of camera 0 and camera 1.
    cam0: [f64; 3],
    cam1: [f64; 3],
    baseline_mm: f64,
    width: u32,
    height: u32,
}

impl Calib {
    /// Parse `key=value` lines; `cam0`/`cam1` are `[f 0 cx; 0 f cy; 0 0 1]`.
    fn parse(text: &str) -> anyhow::Result<Calib> {
        let value = |key: &str| -> anyhow::Result<&str> {
            text.lines()
                .filter_map(|line| line.split_once('='))
                .find(|(k, _)| k.trim() == key)
                .map(|(_, v)| v.trim())
                .with_context(|| format!("no `{key}=` line"))
        };
        let number = |key: &str| -> anyhow::Result<f64> {
            let v = value(key)?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .with_context(|| format!("`{key}={v}` is not a number"))
        };
        let camera = |key: &str| -> anyhow::Result<[f64; 3]> {
            let v = value(key)?;
            let numbers: Vec<f64> = v
                .trim_matches(|c| c == '[' || c == ']')
                .split([' ', ';'])
                .filter(|s| !s.is_empty())
                .map(str::parse)
                .collect::<Result<_, _>>()
                .with_context(|| format!("`{key}` is not a 3×3 matrix of numbers"))?;
            match numbers.as_slice() {
                [f, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0] if f == fy && *f > 0.0 => {
                    Ok([*f, *cx, *cy])
                }
                _ => bail!("`{key}` is not [f 0 cx; 0 f cy; 0 0 1] with f > 0"),
            }
        };
        let (cam0, cam1) = (camera("cam0")?, camera("cam1")?);
        if cam0[0] != cam1[0] || cam0[2] != cam1[2] {
            bail!("cam0 and cam1 differ in focal length or cy: the pair is not rectified");
        }
        let baseline_mm = number("baseline")?;
        if baseline_mm <= 0.0 {
            bail!("baseline={baseline_mm}: expected millimetres > 0");
        }
        let size = |key: &str| -> anyhow::Result<u32> {
            let v = number(key)?;
            if v >= 1.0 && v.fract() == 0.0 && v <= f64::from(u32::MAX) {
                Ok(v as u32)
            } else {
                bail!("`{key}={v}` is not a size in pixels")
            }
        };
        Ok(Calib {
            cam0,
            cam1,
            baseline_mm,
            width: size("width")?,
            height: size("height")?,
        })
    }
}

/// The scene a retake shows: Middlebury 2014 names the retakes of one scene by one capital
/// letter after its name (`MotorcycleE` another exposure, `PianoL` other lighting,
/// `PlaytableP` perfect rectification), and a pair made of two retakes is a true stereo pair.
fn scene_of(name: &str) -> &str {
    let mut chars = name.chars().rev();
    match (chars.next(), chars.next()) {
        (Some('E' | 'L' | 'P'), Some(before)) if before.is_lowercase() => &name[..name.len() - 1],
        _ => name,
    }
}

/// The scene whose right view the two-scenes input gives beside scene `i`'s left: the next
/// one in order (wrapping round) that is not a retake of the same scene; `None` when every
/// name is a retake of `names[i]`'s scene.
pub fn other_scene(names: &[&str], i: usize) -> Option<usize> {
    let own = scene_of(names.get(i)?);
    (1..names.len())
        .map(|k| (i + k) % names.len())
        .find(|&j| scene_of(names[j]) != own)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_files_parse_and_bad_ones_are_refused() {
        let c = Calib::parse(SHIPPED[1].calib).unwrap();
        assert_eq!(c.cam0, [999.421, 294.182, 252.932]);
        assert_eq!(c.cam1[1], 326.96);
        assert_eq!((c.baseline_mm, c.width, c.height), (193.001, 741, 497));
        let broken = SHIPPED[1].calib.replace("baseline=", "base=");
        let err = Calib::parse(&broken).err().unwrap().to_string();
        assert!(err.contains("no `baseline=` line"), "{err}");
        let skew = SHIPPED[1]
            .calib
            .replace("[ 999.421 0 294.182", "[ 999.421 3 294.182");
        assert!(Calib::parse(&skew).is_err());
    }

    #[test]
    fn the_rig_centre_target_lies_on_the_rig_centre_ray() {
        for scene in &SHIPPED {
            let pair = scene.load().unwrap();
            let t = pair.rig_centre_target().unwrap();
            let k = &pair.left_k;
            // Seen from the left camera, a point on the ray from the baseline's middle along
            // the axis lies half a baseline to the right: x − cx = f · (B/2) / Z.
            let expected_x = k.cx + k.fx * pair.baseline_m / 2.0 / t.depth_m;
            assert!(
                (t.left_pixel.0 - expected_x).abs() < 0.05,
                "{}: {t:?}",
                scene.name
            );
            // From camera 2 it is half a baseline to the left of the axis.
            let distance = (t.depth_m.powi(2) + (pair.baseline_m / 2.0).powi(2)).sqrt();
            assert!((t.distance_m - distance).abs() < 1e-9, "{}", scene.name);
            assert!(
                t.span_m.0 <= t.distance_m && t.distance_m <= t.span_m.1,
                "{}: {t:?}",
                scene.name
            );
            // Indoor scenes about 2–5 m deep.
            assert!((1.5..6.0).contains(&t.depth_m), "{}: {t:?}", scene.name);
        }
    }

    /// The scene's ground truth as the archive's PFM (little-endian, bottom row first,
    /// infinity where unknown).
    fn as_pfm(pair: &RealPair) -> Vec<u8> {
        let (w, h) = (pair.left_k.width as usize, pair.left_k.height as usize);
        let mut bytes = format!("Pf\n{w} {h}\n-1.0\n").into_bytes();
        for row in (0..h).rev() {
            for &d in &pair.disparity[row * w..(row + 1) * w] {
                let v = if d.is_nan() { f32::INFINITY } else { d };
                bytes.extend(v.to_le_bytes());
            }
        }
        bytes
    }

    #[test]
    fn the_two_scenes_input_never_pairs_two_retakes_of_one_scene() {
        // MiddEval3's training scenes in order: the retakes (E, L, P) follow their scene.
        let names = [
            "Adirondack",
            "ArtL",
            "Jadeplant",
            "Motorcycle",
            "MotorcycleE",
            "Piano",
            "PianoL",
            "Pipes",
            "Playroom",
            "Playtable",
            "PlaytableP",
            "Recycle",
            "Shelves",
            "Teddy",
            "Vintage",
        ];
        let other: Vec<&str> = (0..names.len())
            .map(|i| names[other_scene(&names, i).unwrap()])
            .collect();
        assert_eq!(
            other,
            [
                "ArtL",
                "Jadeplant",
                "Motorcycle",
                "Piano",
                "Piano",
                "Pipes",
                "Pipes",
                "Playroom",
                "Playtable",
                "Recycle",
                "Recycle",
                "Shelves",
                "Teddy",
                "Vintage",
                "Adirondack",
            ]
        );
        // Names ending in a lower-case e or a lone capital are scenes of their own.
        assert_eq!(other_scene(&["Recycl", "Recycle"], 0), Some(1));
        assert_eq!(other_scene(&["P", "PP"], 0), Some(1));
        assert_eq!(other_scene(&["Piano", "PianoL"], 1), None);
        assert_eq!(other_scene(&["Piano"], 0), None);
    }

    #[test]
    fn a_scenes_folder_in_the_archive_layout_reads_like_the_shipped_scenes() {
        let dir = tempfile::tempdir().unwrap();
        for scene in &SHIPPED[..2] {
            let mut files = scene.files();
            files.ground_truth = GroundTruth::Pfm(as_pfm(&scene.load().unwrap()));
            files.write_to(&dir.path().join(scene.name)).unwrap();
        }
        // A folder without calib.txt is not a scene and is passed over.
        std::fs::create_dir(dir.path().join("notes")).unwrap();
        let scenes = SceneFiles::all_in(dir.path()).unwrap();
        let names: Vec<&str> = scenes.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["Adirondack", "Motorcycle"]);
        for (read, shipped) in scenes.iter().zip(&SHIPPED) {
            assert!(matches!(read.ground_truth, GroundTruth::Pfm(_)));
            let (a, b) = (read.load().unwrap(), shipped.load().unwrap());
            assert_eq!(
                a.rig_centre_target(),
                b.rig_centre_target(),
                "{}",
                read.name
            );
            assert_eq!(a.calibration_json(), b.calibration_json());
        }
        // Without ground truth: an error naming the folder, with where to get it.
        let bare = dir.path().join("Bare");
        SHIPPED[2].files().write_to(&bare).unwrap();
        std::fs::remove_file(bare.join("disp0GT.png")).unwrap();
        let err = format!("{:#}", SceneFiles::all_in(dir.path()).err().unwrap());
        assert!(
            err.contains("Bare: no ground truth") && err.contains("MiddEval3-GT0"),
            "{err}"
        );
        // One scene is too few: the two-scenes input needs another.
        let one = tempfile::tempdir().unwrap();
        SHIPPED[0]
            .files()
            .write_to(&one.path().join("Room"))
            .unwrap();
        let err = format!("{:#}", SceneFiles::all_in(one.path()).err().unwrap());
        assert!(err.contains("1 scene folders"), "{err}");
        // Two retakes of one scene are one scene too.
        SHIPPED[0]
            .files()
            .write_to(&one.path().join("RoomE"))
            .unwrap();
        let err = format!("{:#}", SceneFiles::all_in(one.path()).err().unwrap());
        assert!(
            err.contains("2 scene folders") && err.contains("retakes"),
            "{err}"
        );
        // A broken PFM names the scene and the file.
        let broken = tempfile::tempdir().unwrap();
        for name in ["A", "B"] {
            let mut files = SHIPPED[0].files();
            files.ground_truth = GroundTruth::Pfm(b"Pf\n741 497\n-1.0\n".to_vec());
            files.write_to(&broken.path().join(name)).unwrap();
        }
        let err = format!(
            "{:#}",
            SceneFiles::all_in(broken.path()).unwrap()[0]
                .load()
                .err()
                .unwrap()
        );
        assert!(
            err.contains("scene A") && err.contains("disp0GT.pfm"),
            "{err}"
        );
    }

    #[test]
    fn the_calibration_file_gives_each_camera_its_own_k_and_the_baseline() {
        use dataset::optics::photo::{LensSource, baseline_from_calibration_file};
        let pair = SHIPPED[0].load().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rig.json");
        std::fs::write(&path, pair.calibration_json()).unwrap();
        let (second, first) = LensSource::pair_from_calibration_file(&path).unwrap();
        let (w, h) = (pair.left.width(), pair.left.height());
        let k = |source: &LensSource| *source.lens(w, h).unwrap().intrinsics();
        let (k1, k2) = (k(&first.expect("two cameras")), k(&second));
        assert_eq!((k1.cx, k2.cx), (pair.left_k.cx, pair.right_k.cx));
        assert_eq!((k1.fx, k2.fy), (pair.left_k.fx, pair.right_k.fy));
        // Adirondack's doffs: the principal points 53.271 px apart.
        assert!((k2.cx - k1.cx - 53.271).abs() < 1e-9);
        let baseline = baseline_from_calibration_file(&path).unwrap().unwrap();
        assert!((baseline - 0.176252).abs() < 1e-12, "{baseline}");
    }
}
