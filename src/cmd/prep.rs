//! `parallax prep`: the trainer's preprocessing as files in, files out.

use std::path::PathBuf;

use anyhow::Context;
use dataset::prep::{ColourMode, Layout, PrepConfig, Resize};

/// Preprocessing flags, shared by `prep` and `train` (unset flags keep the model's defaults).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PrepArgs {
    /// Greyscale (`grey`) or colour (`colour`) views.
    #[arg(long, value_parser = ["grey", "colour"])]
    pub colour: Option<String>,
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
    #[arg(long, value_parser = ["side-by-side", "channels"])]
    pub layout: Option<String>,
}

impl PrepArgs {
    /// Apply the given flags over `base`.
    pub fn apply(&self, mut base: PrepConfig) -> anyhow::Result<PrepConfig> {
        if let Some(c) = &self.colour {
            base.colour = if c == "grey" {
                ColourMode::Grey
            } else {
                ColourMode::Colour
            };
        }
        if let Some(s) = &self.size {
            let (w, h) = s
                .split_once(['x', 'X'])
                .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                .with_context(|| format!("--size {s:?}: expected WIDTHxHEIGHT, e.g. 64x48"))?;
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
        if let Some(l) = &self.layout {
            base.layout = if l == "channels" {
                Layout::Channels
            } else {
                Layout::SideBySide
            };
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
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let config = args.prep.apply(PrepConfig::default())?;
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
            let a = config.load_view(&pair[0])?;
            let b = config.load_view(&pair[1])?;
            let joined = dataset::prep::side_by_side(&a, &b)
                .with_context(|| format!("{} and {}", pair[0].display(), pair[1].display()))?;
            let out = args
                .out
                .join(format!("{}+{}.png", stem(&pair[0]), stem(&pair[1])));
            dataset::prep::save_view(&joined, &out)?;
            println!("{}", out.display());
        }
    } else {
        for input in &args.inputs {
            let view = config.load_view(input)?;
            let out = args.out.join(format!("{}.png", stem(input)));
            dataset::prep::save_view(&view, &out)?;
            println!("{}", out.display());
        }
    }
    Ok(())
}
