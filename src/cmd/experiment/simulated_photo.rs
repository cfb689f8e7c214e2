//! Experiment `simulated-photo` (thesis §6, Experiment 2, simulated): the thesis's network
//! failed on a real drone photo pair (3.45 m predicted for 0.13 m). Without a drone, the closest
//! honest stand-in is a held-out set of "photos" rendered through another lens (barrel
//! distortion), with sensor noise, blur, vignetting, JPEG, a low warm sun and textures no
//! training pair had — run through the real-photo path (undistortion with the photos'
//! calibration, as `parallax predict --calibration` does). Two networks are compared: one
//! trained on plain renders, one with domain randomisation.

use super::report::{EVAL_HEADER, EvalNumbers, Report, eval_row};
use super::{Plan, Settings};

/// Run the experiment; returns its report.
pub fn run(plan: &mut Plan) -> anyhow::Result<Report> {
    let s = plan.settings;
    let plain = plan.write_scene("thesis-rooms.json")?;
    let randomized = plan.write_scene("photo-train-randomized.json")?;
    let photos = plan.write_scene("photo-test.json")?;
    plan.generate(
        "generate plain training pairs",
        &plain,
        "data/plain",
        s.pairs(2000),
        plan.seed,
    )?;
    plan.generate(
        "generate randomised training pairs",
        &randomized,
        "data/random",
        s.pairs(2000),
        plan.seed + 3000,
    )?;
    plan.generate(
        "generate the held-out photos",
        &photos,
        "photos",
        s.pairs(200),
        plan.seed + 4000,
    )?;

    let epochs = s.epochs(plan.epochs.unwrap_or(10)).to_string();
    let mut rows = Vec::new();
    for (name, data) in [("plain", "data/plain"), ("randomised", "data/random")] {
        let run = format!("runs/{name}");
        plan.train_own(
            &format!("train parallax on {name} pairs"),
            &run,
            &[data],
            &epochs,
            &[],
        )?;
        let undistorted = plan.predict_photo_set(&run, "photos", true)?;
        let raw = plan.predict_photo_set(&run, "photos", false)?;
        rows.push((name, undistorted, raw));
    }
    // One pair the way a user would run it on their own photos.
    let label = "photos/labels/000000.json";
    let pair = dataset::reader::load_label(&plan.dir.join(label))?;
    let example = plan.run_step(
        "predict one photo pair (randomised network)",
        &[
            "predict",
            "--run",
            "runs/randomised",
            "--left",
            &format!("photos/{}", pair.cameras[0].image),
            "--right",
            &format!("photos/{}", pair.cameras[1].image),
            "--calibration",
            label,
        ],
    )?;

    let mut report = Report::new(
        "Experiment 2, simulated: drone photos (thesis §6)",
        "The thesis's network, trained on its renders, predicted 3.45 m for an object 0.13 m away in \
         a real drone photo pair; its authors name lighting and missing shadows, colours, lens \
         distortion and units as likely causes. We have no drone, so the held-out set is a stand-in: \
         the thesis rooms through a barrel-distorting lens (k1 = −0.18), with shot and read noise, \
         blur, vignetting and JPEG, a low warm sun (12–22° elevation, 3 000–3 600 K) and wall and \
         floor textures from a texture pool no training set drew from. Each photo pair goes through \
         the real-photo path: undistortion with the calibration written in its label (what \
         `parallax predict --calibration` does), then the run's preprocessing.",
        plan.seed,
        &(settings_line(&s, &epochs) + &plan.overrides_note()),
    );
    let mut body = format!("{EVAL_HEADER}\n");
    for (name, undistorted, raw) in &rows {
        body.push_str(&eval_row(
            &format!("trained on {name} renders, photos undistorted"),
            undistorted,
        ));
        body.push('\n');
        body.push_str(&eval_row(
            &format!("trained on {name} renders, photos as taken"),
            raw,
        ));
        body.push('\n');
    }
    body.push_str("| thesis (one real drone pair, §6.4) | 1 | 2 554 % | 3.32 m | – | 3.45 m predicted for 0.13 m |\n");
    body.push_str(&verdict(&rows));
    report.section("Result", &body);
    report.section(
        "One pair through `parallax predict`",
        &format!(
            "`{}`\n\n```text\n{}\n```\n\nTrue distance: {:.3} m.",
            plan.last_command(),
            example.trim(),
            pair.distance_m
        ),
    );
    report.section(
        "Plots",
        "Predicted against true distance on the undistorted photos — plain: \
         ![plain](plots/plain-photos.png) randomised: ![randomised](plots/randomised-photos.png)\n\n\
         Validation MAPE during training (on renders like the training pairs) — plain: \
         ![plain](runs/plain/mape.png) randomised: ![randomised](runs/randomised/mape.png)",
    );
    Ok(report)
}

fn settings_line(s: &Settings, epochs: &str) -> String {
    format!(
        "{} plain and {} randomised training pairs, {} photo pairs, 128×96 renders; parallax \
         network {epochs} epochs (grey 64×48 as channels, Adam 1e-3 with cosine decay, batch 20){}",
        s.pairs(2000),
        s.pairs(2000),
        s.pairs(200),
        if s.quick {
            " — QUICK SMOKE RUN, numbers are meaningless"
        } else {
            ""
        }
    )
}

fn verdict(rows: &[(&str, EvalNumbers, EvalNumbers)]) -> String {
    match rows {
        [(_, plain, _), (_, random, _)] => format!(
            "\nDomain randomisation changes the photo MAPE from {:.2} % to {:.2} % ({}).",
            plain.mape_percent,
            random.mape_percent,
            if random.mape_percent < plain.mape_percent {
                "better"
            } else {
                "not better"
            }
        ),
        _ => String::new(),
    }
}
