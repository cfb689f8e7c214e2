//! `experiment real-photos`: the shipped default network on real rectified photograph pairs
//! with metric ground truth (the Middlebury 2014 scenes of [`crate::real_pairs`], or those of
//! a `--scenes` folder in the archive's layout), through the
//! documented photo path (`predict --calibration rig.json --crop-aspect 4:3 --match-camera`,
//! the rig file giving each camera its own `K` and the baseline), and on inputs made from them
//! that have no answer: one photograph as both views, the views swapped, and views of two
//! different scenes.
//!
//! No training: it measures what a user gets from `parallax predict` without `--run` (or,
//! with the experiment's `--run`, from that run).

use std::fmt::Write as _;

use anyhow::Context;

use super::Plan;
use super::report::Report;
use crate::real_pairs::{RealPair, RigCentreTarget, SHIPPED, SceneFiles, other_scene};

/// What an input is, and so which verdicts are right for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    /// The scene's pair, the right view in the left camera: an answer exists.
    Pair,
    /// The left photograph as both views.
    SameViewTwice,
    /// The pair with its views swapped (negative parallax).
    Swapped,
    /// The left view of this scene, the right view of the next other scene (not a retake).
    TwoScenes,
}

impl Input {
    const ALL: [Input; 4] = [
        Input::Pair,
        Input::SameViewTwice,
        Input::Swapped,
        Input::TwoScenes,
    ];

    fn describe(self) -> &'static str {
        match self {
            Input::Pair => "the pair",
            Input::SameViewTwice => "one view twice",
            Input::Swapped => "views swapped",
            Input::TwoScenes => "two scenes",
        }
    }
}

/// One `predict` answer.
struct Answer {
    scene: String,
    input: Input,
    /// The rig-centre target (for [`Input::Pair`]).
    target: Option<RigCentreTarget>,
    distance_m: f64,
    /// The stated 90 % interval, metres (absent for `no_answer` and runs without one).
    interval_m: Option<[f64; 2]>,
    verdict: String,
    check: String,
    reason: String,
    /// The network's distances at this pair's baseline and zoom, metres (training range ×
    /// factor × zoom).
    range_m: (f64, f64),
    /// How many times `predict` magnified the middle of the photos (1 without a zoom).
    zoom: f64,
    /// The pair's baseline, metres.
    baseline_m: f64,
}

/// Run the experiment.
pub fn run(plan: &mut Plan) -> anyhow::Result<Report> {
    let trained = match &plan.run {
        Some(run) => trainer::Trained::load(run)
            .with_context(|| format!("cannot load the run {}", run.display()))?,
        None => trainer::Trained::shipped().context("cannot load the shipped network")?,
    };
    let training_range = trained
        .config
        .training_data
        .as_ref()
        .map(|t| t.distance_m)
        .context("the shipped network records no training distances")?;
    let baseline_trained = trained
        .config
        .training_data
        .as_ref()
        .and_then(|t| t.baseline_m)
        .map(|[lo, hi]| (lo + hi) / 2.0)
        .context("the shipped network records no training baseline")?;
    let scenes: Vec<SceneFiles> = match &plan.scenes {
        Some(dir) => SceneFiles::all_in(dir)?,
        None => SHIPPED.iter().map(|s| s.files()).collect(),
    };
    let pairs: Vec<RealPair> = scenes
        .iter()
        .map(SceneFiles::load)
        .collect::<anyhow::Result<_>>()?;
    for (scene, pair) in scenes.iter().zip(&pairs) {
        let dir = plan.dir.join("photos").join(&scene.name);
        scene.write_to(&dir)?;
        let rig = dir.join("rig.json");
        dataset::write_atomic(&rig, pair.calibration_json().as_bytes())
            .with_context(|| format!("cannot write {}", rig.display()))?;
    }
    let names: Vec<&str> = scenes.iter().map(|s| s.name.as_str()).collect();
    let mut answers = Vec::new();
    for (i, pair) in pairs.iter().enumerate() {
        let scene = names[i];
        let next = other_scene(&names, i)
            .map(|j| names[j])
            .with_context(|| format!("no scene other than {scene}'s retakes to pair it with"))?;
        // The other scene's right view at this scene's size, so both views have one size.
        let other = image::imageops::resize(
            &image::open(plan.dir.join(format!("photos/{next}/im1.png")))
                .context("cannot read the other scene's right view")?
                .to_rgb8(),
            pair.left.width(),
            pair.left.height(),
            image::imageops::FilterType::Triangle,
        );
        save(
            &other,
            &plan.dir.join(format!("photos/{scene}/im1-of-{next}.png")),
        )?;
        let factor = pair.baseline_m / baseline_trained;
        for input in Input::ALL {
            let (left, right) = match input {
                Input::Pair => ("im0.png", "im1.png".to_string()),
                Input::SameViewTwice => ("im0.png", "im0.png".to_string()),
                Input::Swapped => ("im1.png", "im0.png".to_string()),
                Input::TwoScenes => ("im0.png", format!("im1-of-{next}.png")),
            };
            let args = [
                "predict".to_string(),
                "--left".into(),
                format!("photos/{scene}/{left}"),
                "--right".into(),
                format!("photos/{scene}/{right}"),
                "--calibration".into(),
                format!("photos/{scene}/rig.json"),
                "--crop-aspect".into(),
                "4:3".into(),
                "--match-camera".into(),
                "--json".into(),
            ];
            let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
            let run = plan.run.as_ref().map(|r| r.display().to_string());
            if let Some(run) = &run {
                args.extend(["--run", run.as_str()]);
            }
            let title = format!("predict {scene}: {}", input.describe());
            let out = plan.run_step(&title, &args)?;
            let json: serde_json::Value = serde_json::from_str(out.trim())
                .with_context(|| format!("unexpected output of {title}: {out}"))?;
            let text = |key: &str| json[key].as_str().unwrap_or_default().to_string();
            let zoom = json["zoom"].as_f64().unwrap_or(1.0);
            answers.push(Answer {
                scene: scene.to_string(),
                input,
                target: match input {
                    Input::Pair => pair.rig_centre_target(),
                    _ => None,
                },
                distance_m: json["distance_m"].as_f64().unwrap_or(f64::NAN),
                interval_m: match &json["interval_m"] {
                    serde_json::Value::Array(ends) => match ends.as_slice() {
                        [lo, hi] => lo.as_f64().zip(hi.as_f64()).map(|(l, h)| [l, h]),
                        _ => None,
                    },
                    _ => None,
                },
                verdict: text("verdict"),
                check: text("check"),
                reason: text("reason"),
                range_m: (
                    training_range[0] * factor * zoom,
                    training_range[1] * factor * zoom,
                ),
                zoom,
                baseline_m: pair.baseline_m,
            });
        }
    }
    Ok(report(plan, &answers))
}

/// Write a PNG into the experiment folder.
fn save(image: &image::RgbImage, path: &std::path::Path) -> anyhow::Result<()> {
    let bytes = dataset::png_rgb8(image.as_raw(), image.width(), image.height())
        .with_context(|| format!("cannot encode {}", path.display()))?;
    dataset::write_atomic(path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

fn report(plan: &Plan, answers: &[Answer]) -> Report {
    let network = match &plan.run {
        Some(run) => format!("the run {}", run.display()),
        None => "the shipped default network".to_string(),
    };
    let scenes = answers.iter().filter(|a| a.input == Input::Pair).count();
    let source = match &plan.scenes {
        Some(dir) => format!("the scenes of {}", dir.display()),
        None => "Middlebury 2014, quarter resolution; tests/real-photos/middlebury/README.md"
            .to_string(),
    };
    let mut report = Report::new(
        "Real photographs: a network on real rectified stereo pairs",
        &format!(
            "{scenes} real photograph pairs with sub-pixel ground truth ({source}), each through \
             `predict` as a user with a calibrated rectified rig would call it, and three inputs \
             made from each that have no answer. The target is what the rig's centre ray meets \
             (found in the ground truth); its truth is its distance from camera 2 (the right \
             camera)."
        ),
        plan.seed,
        &format!(
            "{network} (no training); each scene's own calibration; no random draws (the seed \
             is not used)"
        ),
    );
    report.section("Answers", &answers_table(answers));
    report.section("Verdicts by input", &shares_table(answers));
    report.section("Against the goals", &goals(answers));
    report
}

fn answers_table(answers: &[Answer]) -> String {
    let mut t = String::from(
        "| scene | input | truth | zoom | network range at this baseline and zoom | answer | 90 % interval | error | verdict | reason |\n\
         |---|---|---:|---:|---|---:|---|---:|---|---|\n",
    );
    for a in answers {
        let truth = a.target.map(|t| t.distance_m);
        let (truth_text, error_text) = match truth {
            Some(z) => (
                format!(
                    "{z:.2} m (window {:.2}–{:.2})",
                    a.target.map_or(z, |t| t.span_m.0),
                    a.target.map_or(z, |t| t.span_m.1)
                ),
                format!("{:+.1} %", 100.0 * (a.distance_m - z) / z),
            ),
            None => ("—".into(), "—".into()),
        };
        let (lo, hi) = a.range_m;
        let range = format!("{lo:.2}–{hi:.2} m");
        let interval = a
            .interval_m
            .map_or("—".to_string(), |[l, h]| format!("{l:.2}–{h:.2} m"));
        let zoom = match a.zoom {
            z if z > 1.0 => format!("×{z:.2}"),
            _ => "—".to_string(),
        };
        let _ = writeln!(
            t,
            "| {} | {} | {truth_text} | {zoom} | {range} | {:.2} m | {interval} | {error_text} | {} ({}) | {} |",
            a.scene,
            a.input.describe(),
            a.distance_m,
            a.verdict,
            a.check,
            a.reason.replace('|', "/")
        );
    }
    t
}

fn shares_table(answers: &[Answer]) -> String {
    let mut t = String::from("| input | ok | uncertain | no_answer |\n|---|---:|---:|---:|\n");
    for input in Input::ALL {
        let of: Vec<&Answer> = answers.iter().filter(|a| a.input == input).collect();
        let count = |v: &str| of.iter().filter(|a| a.verdict == v).count();
        let _ = writeln!(
            t,
            "| {} | {} of {n} | {} of {n} | {} of {n} |",
            input.describe(),
            count("ok"),
            count("uncertain"),
            count("no_answer"),
            n = of.len()
        );
    }
    t
}

/// The goals, each marked hit or miss.
fn goals(answers: &[Answer]) -> String {
    let mut t = String::new();
    let refusals: Vec<&Answer> = answers.iter().filter(|a| a.input != Input::Pair).collect();
    let refused = refusals.iter().filter(|a| a.verdict == "no_answer").count();
    let _ = writeln!(
        t,
        "- Inputs without an answer, 100 % `no_answer`: {refused} of {} — **{}**.",
        refusals.len(),
        hit(refused == refusals.len())
    );
    let pairs: Vec<&Answer> = answers.iter().filter(|a| a.input == Input::Pair).collect();
    let mut inside = 0;
    let mut good = 0;
    let mut judged = 0;
    let mut answered = 0;
    for a in &pairs {
        let Some(target) = a.target else {
            continue;
        };
        judged += 1;
        let (lo, hi) = a.range_m;
        let error = ((a.distance_m - target.distance_m) / target.distance_m).abs();
        let within = (lo..=hi).contains(&target.distance_m);
        inside += usize::from(within);
        let fine = if within {
            a.verdict == "ok" && error <= 0.10
        } else {
            a.verdict != "ok" || error <= 0.10
        };
        good += usize::from(fine);
        answered += usize::from(within && a.verdict == "ok");
    }
    let unknown = match pairs.len() - judged {
        0 => String::new(),
        n => format!(
            " ({n} more without a target: the ground truth around the rig's centre ray is \
             mostly unknown)"
        ),
    };
    let _ = writeln!(
        t,
        "- Real pairs: {inside} of {judged} targets inside the network's range at their \
         baseline and zoom{unknown}. Goal: inside, `ok` within 10 %; outside, `no_answer` or \
         `uncertain` (or `ok` within 10 %): {good} of {judged} — **{}**.",
        hit(good == judged)
    );
    let _ = writeln!(
        t,
        "- Real pairs inside the range answered `ok` (goal: at least 80 %): {answered} of \
         {inside} — **{}**.",
        hit(inside > 0 && 5 * answered >= 4 * inside)
    );
    let wrong = pairs
        .iter()
        .filter(|a| {
            a.verdict == "ok"
                && a.target
                    .is_some_and(|t| ((a.distance_m - t.distance_m) / t.distance_m).abs() > 0.25)
        })
        .count();
    let _ = writeln!(
        t,
        "- Real pairs off by more than 25 % and still `ok` (goal: none): {wrong} — **{}**.",
        hit(wrong == 0)
    );
    if inside == 0 {
        let baselines = pairs.iter().map(|a| a.baseline_m);
        let (lo, hi) = baselines.fold((f64::INFINITY, 0.0f64), |(lo, hi), b| {
            (lo.min(b), hi.max(b))
        });
        let _ = writeln!(
            t,
            "- No target is inside the range, so these pairs cannot show a right answer on a \
             real photograph, only an honest refusal: their baselines ({lo:.2}–{hi:.2} m) put \
             every target outside the distances the network was trained on."
        );
    }
    t
}

fn hit(yes: bool) -> &'static str {
    if yes { "hit" } else { "miss" }
}
