//! `parallax predict`: distance (and x, y, z) for one image pair.

use std::path::PathBuf;

use anyhow::Context;
use trainer::infer::Trained;

/// Arguments of `parallax predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run folder written by `parallax train`.
    #[arg(long)]
    pub run: PathBuf,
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
    #[arg(long, value_parser = ["converged", "parallel"])]
    pub rig: Option<String>,
    #[command(flatten)]
    pub photo: super::prep::PhotoArgs,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let trained = Trained::load(&args.run)
        .with_context(|| format!("cannot load the run {}", args.run.display()))?;
    trained
        .check_rig(args.rig.as_deref())
        .context("the run cannot answer for this pair")?;
    let steps = args.photo.steps()?;
    let p = if steps.is_identity() {
        trained.predict(&args.left, &args.right)
    } else {
        trained.predict_photos(&args.left, &args.right, &steps)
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
        println!("distance from camera 2: {:.3} m", p.distance_m);
        if let (Some([x, y, z]), Some(frame)) = (p.xyz_m, p.frame) {
            println!("x {x:.3} m  y {y:.3} m  z {z:.3} m  ({frame} axes)");
        }
        for w in &p.warnings {
            println!("warning: {}", w.message);
        }
    }
    Ok(())
}
