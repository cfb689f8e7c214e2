//! `parallax prep`: the trainer's preprocessing as files in, files out, optionally after the
//! real-photo steps (undistort, rotate, aspect crop, resize; `docs/real-photos.md`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use dataset::optics::photo::{Aspect, LensSource, PhotoSteps, PinholeK, Rotation, parse_dist};
use dataset::prep::{PrepConfig, Resize};

use super::choices::{ColourArg, LayoutArg};

/// Parse `WIDTHxHEIGHT` for the flag `flag`.
fn parse_size(flag: &str, s: &str) -> anyhow::Result<(u32, u32)> {
    s.split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)))
        .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0)
        .with_context(|| {
            format!("{flag} {s:?}: expected WIDTHxHEIGHT with positive integers, e.g. 64x48")
        })
}

/// The real-photo steps, shared by `prep` and `predict`. They run before the preprocessing, in
/// this order: undistort → rotate → crop to an aspect ratio → resize.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PhotoArgs {
    /// Undistort with a lens preset scaled to each photo's size (pinhole, webcam, drone-wide,
    /// tele-pincushion; fx = fy = fx_per_width · width, centred).
    #[arg(long, value_name = "PRESET", conflicts_with_all = ["k", "calibration"], help_heading = "Photo steps")]
    pub lens: Option<String>,
    /// Undistort with these intrinsics, in pixels of the photo file as stored (needs --dist).
    #[arg(
        long = "K",
        id = "k",
        value_name = "FX,FY,CX,CY",
        requires = "dist",
        conflicts_with = "calibration",
        help_heading = "Photo steps"
    )]
    pub k: Option<String>,
    /// OpenCV distortion coefficients for --K.
    #[arg(
        long,
        value_name = "K1,K2,P1,P2[,K3]",
        requires = "k",
        allow_hyphen_values = true,
        help_heading = "Photo steps"
    )]
    pub dist: Option<String>,
    /// Undistort with `K` and `dist_coeffs` (and `image_size`, to rescale K) from a JSON file,
    /// at the top level or in `cameras[0]` as in a parallax pair label.
    #[arg(long, value_name = "FILE", help_heading = "Photo steps")]
    pub calibration: Option<PathBuf>,
    /// Then rotate clockwise by 90, 180 or 270 degrees (−90 = 270).
    #[arg(
        long,
        value_name = "DEGREES",
        allow_hyphen_values = true,
        help_heading = "Photo steps"
    )]
    pub rotate: Option<i32>,
    /// Then crop the centred region with this aspect ratio, e.g. 4:3.
    #[arg(long, value_name = "W:H", help_heading = "Photo steps")]
    pub crop_aspect: Option<String>,
    /// Then resize the photo to WIDTHxHEIGHT (bilinear) before the preprocessing, e.g. to the
    /// size of the training images.
    #[arg(long, value_name = "WxH", help_heading = "Photo steps")]
    pub photo_size: Option<String>,
}

impl PhotoArgs {
    /// The photo steps the flags describe (all off by default).
    pub fn steps(&self) -> anyhow::Result<PhotoSteps> {
        let mut view1_undistort = None;
        let undistort = if let Some(name) = &self.lens {
            dataset::optics::lens::lens_preset(name).with_context(|| format!("--lens {name}"))?;
            Some(LensSource::Preset(name.clone()))
        } else if let (Some(k), Some(d)) = (&self.k, &self.dist) {
            Some(LensSource::Calibrated {
                k: PinholeK::parse(k).context("--K")?,
                dist: parse_dist(d).context("--dist")?,
                size: None,
            })
        } else if let Some(path) = &self.calibration {
            let (second, first) =
                LensSource::pair_from_calibration_file(path).context("--calibration")?;
            view1_undistort = first;
            Some(second)
        } else {
            None
        };
        let rotate = match self.rotate {
            Some(d) => Rotation::from_degrees(d).context("--rotate")?,
            None => Rotation::None,
        };
        let crop_aspect = match &self.crop_aspect {
            Some(a) => Some(Aspect::parse(a).context("--crop-aspect")?),
            None => None,
        };
        let resize = match &self.photo_size {
            Some(s) => Some(parse_size("--photo-size", s)?),
            None => None,
        };
        Ok(PhotoSteps {
            undistort,
            view1_undistort,
            rotate,
            crop_aspect,
            resize,
        })
    }

    /// Which flag gave the lens, for error messages.
    pub fn lens_flag(&self) -> &'static str {
        if self.lens.is_some() {
            "--lens"
        } else if self.k.is_some() {
            "--K/--dist"
        } else {
            "--calibration"
        }
    }
}

/// Load one photo through the steps and the preprocessing.
fn load_view(
    config: &PrepConfig,
    steps: &PhotoSteps,
    photo: &PhotoArgs,
    path: &Path,
) -> anyhow::Result<dataset::prep::View> {
    if steps.is_identity() {
        return Ok(config.load_view(path)?);
    }
    let img = steps
        .load(path)
        .with_context(|| photo_context(steps, photo))?;
    prepare(config, &img, path)
}

fn prepare(
    config: &PrepConfig,
    img: &image::RgbImage,
    path: &Path,
) -> anyhow::Result<dataset::prep::View> {
    config
        .prepare_view(img)
        .with_context(|| format!("{}: preprocessing after the photo steps", path.display()))
}

/// With undistortion, say on stderr which pinhole camera the photo steps produced from `path`
/// (the K a network must have been trained with to see this image as its training images).
fn report_intrinsics(steps: &PhotoSteps, path: &Path) -> anyhow::Result<()> {
    if steps.undistort.is_none() {
        return Ok(());
    }
    let (w, h) = image::image_dimensions(path)
        .with_context(|| format!("{}: cannot read the image size", path.display()))?;
    if let Some(k) = steps.output_intrinsics(w, h)? {
        eprintln!(
            "{}: after the photo steps a {}×{} pinhole image with fx {:.3}, fy {:.3}, cx {:.3}, cy {:.3}",
            path.display(),
            k.width,
            k.height,
            k.fx,
            k.fy,
            k.cx,
            k.cy
        );
    }
    Ok(())
}

/// What the photo steps were, for an error's context line.
pub fn photo_context(steps: &PhotoSteps, photo: &PhotoArgs) -> String {
    if steps.undistort.is_some() {
        format!(
            "photo steps failed (undistorting with {})",
            photo.lens_flag()
        )
    } else {
        "photo steps failed".to_string()
    }
}

/// Preprocessing flags, shared by `prep` and `train` (unset flags keep the model's defaults).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PrepArgs {
    /// Greyscale (`grey`) or colour (`colour`) views.
    #[arg(long, value_enum)]
    pub colour: Option<ColourArg>,
    /// Resize every view to WIDTHxHEIGHT pixels (after cropping), e.g. 64x48.
    #[arg(long, value_name = "WxH", conflicts_with = "resize_percent")]
    pub size: Option<String>,
    /// Resize every view to this percentage of its (cropped) size instead.
    #[arg(long, value_name = "PERCENT")]
    pub resize_percent: Option<f32>,
    /// Keep the views at their (cropped) size.
    #[arg(long, conflicts_with_all = ["size", "resize_percent"])]
    pub no_resize: bool,
    /// Cut this margin from every side, percent of width/height.
    #[arg(long, value_name = "PERCENT")]
    pub crop: Option<f32>,
    /// Multiply the HSV saturation by this factor.
    #[arg(long)]
    pub saturation: Option<f32>,
    /// Contrast α of saturate(|α·x + β|) (OpenCV convertScaleAbs).
    #[arg(long)]
    pub alpha: Option<f32>,
    /// Brightness β of saturate(|α·x + β|), 8-bit levels.
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f32>,
    /// Combine the two views side by side or stacked as channels.
    #[arg(long, value_enum)]
    pub layout: Option<LayoutArg>,
}

impl PrepArgs {
    /// Apply the given flags over `base`.
    pub fn apply(&self, mut base: PrepConfig) -> anyhow::Result<PrepConfig> {
        if let Some(c) = self.colour {
            base.colour = c.into();
        }
        if let Some(s) = &self.size {
            let (w, h) = parse_size("--size", s)?;
            base.resize = Some(Resize::Size {
                width: w,
                height: h,
            });
        }
        if let Some(p) = self.resize_percent {
            base.resize = Some(Resize::Percent(p));
        }
        if self.no_resize {
            base.resize = None;
        }
        if let Some(v) = self.crop {
            base.crop_percent = v;
        }
        if let Some(v) = self.saturation {
            base.saturation = v;
        }
        if let Some(v) = self.alpha {
            base.alpha = v;
        }
        if let Some(v) = self.beta {
            base.beta = v;
        }
        if let Some(l) = self.layout {
            base.layout = l.into();
        }
        base.validate()?;
        Ok(base)
    }
}

/// Arguments of `parallax prep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Images to preprocess.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder (created); each input becomes OUT/<name>.png.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Treat the inputs as (view 1, view 2) pairs and write each pair side by side as
    /// OUT/<name1>+<name2>.png, as the network sees it.
    #[arg(long)]
    pub pairs: bool,
    #[command(flatten)]
    pub prep: PrepArgs,
    #[command(flatten)]
    pub photo: PhotoArgs,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.out.exists() && !args.out.is_dir() {
        anyhow::bail!(
            "--out {} exists and is not a folder: pick a folder for the images",
            args.out.display()
        );
    }
    let config = args.prep.apply(PrepConfig::default())?;
    let steps = args.photo.steps()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output folder {}", args.out.display()))?;
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "image".into())
    };
    if args.pairs {
        anyhow::ensure!(
            args.inputs.len().is_multiple_of(2),
            "--pairs needs an even number of images (view 1, view 2, view 1, view 2, ...)"
        );
        for pair in args.inputs.chunks(2) {
            let (a, b) = if steps.is_identity() {
                (config.load_view(&pair[0])?, config.load_view(&pair[1])?)
            } else {
                let [a, b] = steps
                    .load_pair(&pair[0], &pair[1])
                    .with_context(|| photo_context(&steps, &args.photo))?;
                (
                    prepare(&config, &a, &pair[0])?,
                    prepare(&config, &b, &pair[1])?,
                )
            };
            let joined = dataset::prep::side_by_side(&a, &b)
                .with_context(|| format!("{} and {}", pair[0].display(), pair[1].display()))?;
            let out = args
                .out
                .join(format!("{}+{}.png", stem(&pair[0]), stem(&pair[1])));
            dataset::prep::save_view(&joined, &out)?;
            println!("{}", out.display());
        }
    } else {
        anyhow::ensure!(
            steps.view1_undistort.is_none(),
            "{} gives each camera its own intrinsics, so it needs to know which photo is which: \
             use --pairs (view 1, view 2, ...)",
            args.photo
                .calibration
                .as_deref()
                .map_or("the calibration".into(), |p| p.display().to_string())
        );
        for input in &args.inputs {
            let view = load_view(&config, &steps, &args.photo, input)?;
            report_intrinsics(&steps, input)?;
            let out = args.out.join(format!("{}.png", stem(input)));
            dataset::prep::save_view(&view, &out)?;
            println!("{}", out.display());
        }
    }
    Ok(())
}
