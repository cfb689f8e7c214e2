//! `parallax predict`: distance (and x, y, z) for one image pair, with its verdict.

use std::path::PathBuf;

use anyhow::Context;
use trainer::verdict::VerdictKind;
use trainer::{RigCalibration, Trained};

use super::choices::RigArg;

/// Arguments of `parallax predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder written by `parallax train` (default: the built-in default network, the
    /// `runs/default` of `parallax experiment generalise`; see trainer/default-run/README.md).
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// View 1 (camera 1) image.
    #[arg(long)]
    pub left: PathBuf,
    /// View 2 (camera 2) image; distances are measured from this camera.
    #[arg(long)]
    pub right: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// The rig the two photos come from (default: the rig the run was trained on). A rig the
    /// run was not trained on is refused.
    #[arg(long, value_enum)]
    pub rig: Option<RigArg>,
    /// Resample both photos, after the photo steps, to the camera of the run's training data
    /// (its field of view per pixel and principal point), so a disparity means the distance it
    /// meant in training. Needs undistortion (--calibration, --K and --dist, or --lens).
    #[arg(long)]
    pub match_camera: bool,
    /// With --match-camera, never zoom. By default, when the middle of the view moves by less
    /// than the network's training targets did (a short baseline, a far target), the network
    /// is shown the middle of the photos magnified so that it moves as they did, and the answer
    /// is scaled back (exact; the photos' own pixels, never upsampled; docs/real-photos.md).
    #[arg(long)]
    pub no_zoom: bool,
    /// The baseline of the rig that took the photos, metres: the answer is scaled by it over the
    /// training rigs' baseline. Default: `baseline_m` (or `rig.baseline_m`) of the --calibration
    /// file when it gives one.
    #[arg(long, value_name = "METRES")]
    pub baseline: Option<f64>,
    #[command(flatten)]
    pub photo: super::prep::PhotoArgs,
    /// Answer for each pair alone. By default, a run trained with mirrored pairs on data whose
    /// two cameras stood equally far from the target (the parallel rig) answers the mean of its
    /// answers for the pair and for the pair's mirror image (both views flipped and swapped).
    #[arg(long)]
    pub no_mirror_average: bool,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut trained = match &args.run {
        Some(run) => {
            Trained::load(run).with_context(|| format!("cannot load the run {}", run.display()))?
        }
        None => Trained::shipped().context("cannot load the built-in default network")?,
    };
    if args.no_mirror_average {
        trained = trained.without_mirror_average();
    }
    trained
        .check_rig(args.rig.map(RigArg::name))
        .context("the run cannot answer for this pair")?;
    let steps = args.photo.steps()?;
    let baseline_m = match (args.baseline, &args.photo.calibration) {
        (Some(b), _) => Some(b),
        (None, Some(file)) => dataset::optics::photo::baseline_from_calibration_file(file)
            .context("cannot read the baseline of the calibration file")?,
        (None, None) => None,
    };
    let rig = RigCalibration {
        match_camera: args.match_camera,
        baseline_m,
        zoom: !args.no_zoom,
    };
    let p = if steps.is_identity() && rig == RigCalibration::default() {
        trained.predict(&args.left, &args.right)
    } else {
        trained.predict_photos(&args.left, &args.right, &steps, &rig)
    }
    .with_context(|| {
        if steps.is_identity() {
            "prediction failed".to_string()
        } else {
            format!(
                "prediction failed; {}",
                super::prep::photo_context(&steps, &args.photo)
            )
        }
    })?;
    if args.json {
        println!("{}", serde_json::to_string(&p)?);
    } else {
        let v = &p.verdict;
        match v.verdict {
            VerdictKind::NoAnswer => {
                println!("distance from camera 2: no answer — {}", v.reason);
                println!(
                    "(the network's output, {:.3} m, means nothing for this input)",
                    p.distance_m
                );
            }
            kind => {
                println!("distance from camera 2: {:.3} m", p.distance_m);
                if let Some([low, high]) = p.interval_m {
                    println!(
                        "{:.0} % interval: {low:.3}–{high:.3} m",
                        100.0 * trainer::interval::LEVEL
                    );
                }
                println!("verdict: {} — {}", kind.name(), v.reason);
            }
        }
        if let Some(c) = &v.cross_check
            && let (Some(d), Some(m)) = (c.nearest_disparity_px, c.nearest_distance_m)
        {
            println!(
                "cross-check: the answer implies a disparity of {:.1} px; {} block matches agree, \
                 the nearest moves {d:.1} px ({m:.3} m)",
                0.5 * (c.implied_disparity_px[0] + c.implied_disparity_px[1]),
                c.supporting_blocks
            );
        }
        if let (Some([x, y, z]), Some(frame)) = (p.xyz_m, p.frame) {
            println!("x {x:.3} m  y {y:.3} m  z {z:.3} m  ({frame} axes)");
        }
        if let Some([fx, fy, cx, cy]) = p.matched_camera {
            println!(
                "photos resampled to the training camera: fx {fx:.3}, fy {fy:.3}, cx {cx:.3}, cy {cy:.3}"
            );
        }
        if let Some(z) = p.zoom {
            println!(
                "zoomed ×{z:.2} on the middle of the photos (it moved too little for the network \
                 at their full field of view); the answer is scaled back"
            );
        }
        if let (Some(f), Some(b)) = (p.baseline_factor, baseline_m) {
            println!("scaled ×{f:.4} for the photo rig's {b:.3} m baseline");
        }
        if let (Some(d), Some(rig)) = (p.disparity_px, p.converted_with) {
            println!(
                "the network answers a disparity of {d:.2} px (at its input's width), turned into \
                 the distance with this camera's fx/W {:.4} and a {:.3} m baseline",
                rig.fx_per_width, rig.baseline_m
            );
        }
        if p.mirror_average {
            println!(
                "the mean of the network's answers for the pair and for its mirror image \
                 (--no-mirror-average: the pair alone)"
            );
        }
        for w in &p.warnings {
            println!("warning: {}", w.message);
        }
    }
    Ok(())
}
