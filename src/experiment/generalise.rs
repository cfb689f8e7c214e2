//! Experiment `generalise`: does a network trained on procedurally varied rooms keep its error
//! on scene families it never saw — the thesis's own rooms, targets standing elsewhere, objects
//! and room styles left out of training, rooms closed by a ceiling? Beside it, the
//! out-of-the-box check that shows the problem it fixes: the default network trained on the
//! thesis's rooms alone, evaluated on those rooms and on the same rooms with every target moved
//! 2.5 m away from its end wall.
//!
//! The varied run is left at `runs/default`; `parallax eval --run DIR/runs/default --data D`
//! works on any dataset rendered with the thesis's camera at any size (preprocessing resizes).

use std::fmt::Write as _;

use trainer::metrics::{self, BandErrors, band_errors};

use super::report::{Report, eval_row};
use super::{Plan, Settings};

/// Goal MAPE on every held-out family, percent (the generalisation goal).
const TARGET_HELD_OUT_MAPE: f64 = 5.0;
/// Goal MAPE on held-out pairs of the training family, percent (the generalisation goal).
const TARGET_TRAINING_MAPE: f64 = 3.0;
/// Goal MAPE on the far family (targets 8.7–40 m from a 1 m rig), percent.
const TARGET_FAR_MAPE: f64 = 8.0;

/// Training pairs of the varied family at full size. 12 000 since 2026-12-24 (8 000 before, 12
/// epochs): the network overfitted 8 000 pairs (its training MAPE 0.3–0.5 points under its
/// validation MAPE at the end), and 12 000 pairs for 8 epochs — the same steps — did better on
/// all seven test families of a paired trial (seed 1; training family 2.76 → 2.41 %; 1 000
/// pairs more for 12 epochs, or 1 000 pairs with near cameras, helped about as much at 12 %
/// more time; docs/experiments.md). Generating them takes about a minute longer.
const TRAIN_PAIRS: u64 = 12000;
/// Test pairs of each family at full size. 1000 since 2026-12-24 (300 before): a few pairs the
/// rig cannot triangulate are 50–100 % off, so one pair moved a 300-pair MAPE by up to 0.3
/// points — as much as the training family's distance to its 3 % goal.
const TEST_PAIRS: u64 = 1000;
/// Test pairs of each set of the out-of-the-box check (a new user's first try had 300).
const OUT_OF_BOX_TEST_PAIRS: u64 = 300;
/// Epochs of the default network on the varied family (`train`'s default is 10): as many steps
/// as 12 epochs of 8 000 pairs, which took the whole experiment 22.6 min on the 2-core AVX2
/// machine with the direct convolution kernels (2026-12-24; 28.8 min before them), leaving
/// room for this machine kind's slower days (docs/experiments.md).
const VARIED_EPOCHS: u64 = 8;
/// The out-of-the-box check: pairs and epochs as a new user's first try.
const OUT_OF_BOX_PAIRS: u64 = 1500;
const OUT_OF_BOX_EPOCHS: u64 = 10;

/// One family of test scenes: what it holds out, its shipped scene file, its seed offset and
/// its goal MAPE (percent).
struct Family {
    name: &'static str,
    holds_out: &'static str,
    scene: &'static str,
    seed_offset: u64,
    goal: f64,
}

/// The training family and the families the varied network never trained on.
const FAMILIES: [Family; 8] = [
    Family {
        name: "varied rooms (training family)",
        holds_out: "only the pairs: new rooms, places and draws of the training recipe",
        scene: "varied-rooms.json",
        seed_offset: 1000,
        goal: TARGET_TRAINING_MAPE,
    },
    Family {
        name: "thesis rooms",
        holds_out: "the thesis's six rooms and targets, unchanged but for the parallel rig the varied \
                    network is trained on",
        scene: "thesis-parallel.json",
        seed_offset: 1001,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "thesis rooms, targets moved",
        holds_out: "every target 2.5 m further from its end wall than any thesis target stood",
        scene: "thesis-parallel-moved.json",
        seed_offset: 1002,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "placements left out",
        holds_out: "pedestals 1.5–2 m and counters 0.95–1.2 m high, rooms 20–26 × 12–16 m",
        scene: "varied-heldout-places.json",
        seed_offset: 1005,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "objects left out",
        holds_out: "targets drawn only from library objects no training pair showed",
        scene: "varied-heldout-objects.json",
        seed_offset: 1003,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "room styles left out",
        holds_out: "room shapes, materials and textures of styles no training room had",
        scene: "varied-heldout-styles.json",
        seed_offset: 1004,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "rooms with a ceiling",
        holds_out: "every room closed by a ceiling and lit by 1–4 lamps instead of the sun (the \
                    training rooms are open to the sky)",
        scene: "varied-heldout-ceilings.json",
        seed_offset: 1006,
        goal: TARGET_HELD_OUT_MAPE,
    },
    Family {
        name: "far targets in halls",
        holds_out: "halls 45–70 m long, targets four times the training sizes 8.7–40 m away: \
                    beyond the trained distances, where the verdicts should refuse",
        scene: "varied-halls.json",
        seed_offset: 1009,
        goal: TARGET_FAR_MAPE,
    },
];

/// Distance bands of the report, metres (from camera 2): lower bounds, the last is open.
const BANDS: [(f64, &str); 4] = [
    (0.0, "0.2–2 m"),
    (2.0, "2–4 m"),
    (4.0, "4–8.7 m"),
    (8.7, "8.7–40 m"),
];

/// [`BANDS`]' lower bounds.
fn band_bounds() -> Vec<f64> {
    BANDS.iter().map(|b| b.0).collect()
}

/// The goal column: met or missed, and whether the MAPE's 95 % interval lies on the same side
/// of the goal (when it does not, another test set of the family could land on the other side).
fn verdict(mape: f64, interval: Option<(f64, f64)>, goal: f64) -> String {
    let met = mape <= goal;
    let head = if met { "met" } else { "**missed**" };
    match interval {
        Some((_, hi)) if met && hi > goal => format!("{head}; its interval reaches above"),
        Some((lo, _)) if !met && lo <= goal => format!("{head}; its interval reaches below"),
        _ => head.to_string(),
    }
}

/// Run the experiment; returns its report.
pub fn run(plan: &mut Plan) -> anyhow::Result<Report> {
    let epochs = plan.settings.epochs(plan.epochs.unwrap_or(VARIED_EPOCHS));
    let rows = held_out_families(plan, epochs)?;
    let out_of_box = out_of_the_box(plan)?;
    Ok(report(plan, epochs, &rows, &out_of_box))
}

/// The fixed network, trained on the varied family only, evaluated on every family: one row
/// each.
fn held_out_families(plan: &mut Plan, epochs: u64) -> anyhow::Result<Vec<Row<'static>>> {
    let s = plan.settings;
    let varied = plan.write_scene(FAMILIES[0].scene)?;
    plan.generate(
        "generate varied training pairs",
        &varied,
        "data/varied-train",
        s.pairs(TRAIN_PAIRS),
        plan.seed,
    )?;
    let mut test_dirs = Vec::new();
    for family in &FAMILIES {
        let scene = plan.write_scene(family.scene)?;
        let dir = format!("data/test-{}", slug(family.scene));
        plan.generate(
            &format!("generate test pairs: {}", family.name),
            &scene,
            &dir,
            s.pairs(TEST_PAIRS),
            plan.seed + family.seed_offset,
        )?;
        test_dirs.push(dir);
    }
    plan.train(
        "train the default network on varied rooms",
        "runs/default",
        &["data/varied-train"],
        &["--epochs", &epochs.to_string(), "--lr-schedule", "cosine"],
    )?;
    let mut rows = Vec::new();
    for (family, dir) in FAMILIES.iter().zip(&test_dirs) {
        let (numbers, answers) = plan.eval_with_answers(
            &format!("evaluate on {}", family.name),
            "runs/default",
            &[dir.as_str()],
            &format!("answers/default-{}.csv", slug(family.scene)),
        )?;
        let points: Vec<(f64, f64)> = answers.iter().map(|a| (a.true_m, a.predicted_m)).collect();
        let scatter_png = format!("plots/default-{}.png", slug(family.scene));
        plan.scatter_points(
            &scatter_png,
            &format!("varied network on {}", family.name),
            &points,
        )?;
        let interval_png = format!("plots/intervals-{}.png", slug(family.scene));
        plan.interval_plot(
            &interval_png,
            &format!("90 % intervals on {}", family.name),
            &answers,
        )?;
        rows.push(Row {
            family,
            bands: band_errors(&points, &band_bounds()),
            mape_interval: metrics::mape_interval(&points),
            coverage: super::interval_coverage(&answers),
            numbers,
            scatter_png,
            interval_png,
        });
    }
    Ok(rows)
}

/// The out-of-the-box check's network (its epochs) on the thesis rooms and with the targets
/// moved.
struct OutOfBox {
    epochs: u64,
    same: super::report::EvalNumbers,
    elsewhere: super::report::EvalNumbers,
}

/// The out-of-the-box check: the default network on the thesis rooms alone, as a new user's
/// first try, against the same rooms with the targets moved.
fn out_of_the_box(plan: &mut Plan) -> anyhow::Result<OutOfBox> {
    let s = plan.settings;
    let thesis = plan.write_scene("thesis-rooms.json")?;
    let moved = plan.write_scene("thesis-moved.json")?;
    plan.generate(
        "generate thesis-room training pairs (out-of-the-box check)",
        &thesis,
        "data/thesis-train",
        s.pairs(OUT_OF_BOX_PAIRS),
        plan.seed + 2000,
    )?;
    plan.generate(
        "generate thesis-room test pairs",
        &thesis,
        "data/thesis-test",
        s.pairs(OUT_OF_BOX_TEST_PAIRS),
        plan.seed + 2001,
    )?;
    plan.generate(
        "generate thesis-room test pairs, targets moved",
        &moved,
        "data/thesis-moved-test",
        s.pairs(OUT_OF_BOX_TEST_PAIRS),
        plan.seed + 2002,
    )?;
    let box_epochs = s.epochs(OUT_OF_BOX_EPOCHS);
    plan.train(
        "train the default network on the thesis rooms only",
        "runs/thesis-only",
        &["data/thesis-train"],
        &["--epochs", &box_epochs.to_string()],
    )?;
    let same = plan.eval(
        "evaluate the thesis-only network on the thesis rooms",
        "runs/thesis-only",
        &["data/thesis-test"],
    )?;
    let elsewhere = plan.eval(
        "evaluate the thesis-only network with the targets moved",
        "runs/thesis-only",
        &["data/thesis-moved-test"],
    )?;
    Ok(OutOfBox {
        epochs: box_epochs,
        same,
        elsewhere,
    })
}

/// The experiment's report: the held-out families, per distance band, the out-of-the-box
/// check and the scatter plots.
fn report(plan: &Plan, epochs: u64, rows: &[Row], out_of_box: &OutOfBox) -> Report {
    let s = plan.settings;
    let OutOfBox {
        epochs: box_epochs,
        same,
        elsewhere,
    } = out_of_box;
    let box_epochs = *box_epochs;
    let mut report = Report::new(
        "Experiment: generalisation to scenes the network never saw",
        "A network that scores 1 % on the rooms it was trained in and 30 % once the target \
         stands elsewhere has learned the room, not the distance (the thesis's real-photo \
         failure). Here the default network trains on procedurally varied rooms \
         (`varied-rooms.json`: room sizes, shapes and styles, furniture, targets drawn from the \
         object library and placed anywhere, approach directions drawn per pair) and is \
         evaluated on families of scenes it never saw, and on far targets (8.7–40 m) beyond \
         the distances it was trained on.",
        plan.seed,
        &settings_line(&s, epochs, box_epochs),
    );
    report.section("Held-out families", &family_table(rows));
    report.section("Per distance band", &band_table(rows));
    report.section(
        "Out-of-the-box check: the room-memorising network",
        &format!(
            "The default network trained on {} pairs of the thesis's rooms alone ({box_epochs} \
             epochs), as a new user would:\n\n{}\n{}\n{}\n\nThe same network on the same rooms \
             with the targets moved shows how much of its accuracy was the room.",
            s.pairs(OUT_OF_BOX_PAIRS),
            super::report::EVAL_HEADER,
            eval_row("thesis rooms, new pairs", same),
            eval_row("thesis rooms, targets moved 2.5 m", elsewhere),
        ),
    );
    let plots = |png: for<'r> fn(&'r Row<'r>) -> &'r str| -> String {
        rows.iter()
            .map(|r| format!("{}: ![{}]({})\n\n", r.family.name, r.family.name, png(r)))
            .collect()
    };
    report.section(
        "Predicted against true distance",
        &plots(|r| r.scatter_png.as_str()),
    );
    report.section(
        "Errors against the stated intervals",
        &format!(
            "Every answer not refused: its error against its 90 % interval's half-width. Red \
             answers' truth lay outside their interval.\n\n{}",
            plots(|r| r.interval_png.as_str())
        ),
    );
    report
}

/// A file-name-safe stem of a scene file name.
fn slug(scene: &str) -> String {
    scene.trim_end_matches(".json").to_string()
}

fn settings_line(s: &Settings, epochs: u64, box_epochs: u64) -> String {
    format!(
        "{} varied training pairs, {} test pairs per family, rendered at 128×96; the default \
         network (`train` without `--model`, its MAE loss on log distance and mirrored pairs), \
         {epochs} epochs with cosine decay, evaluated as `eval` does by default (for the varied \
         network each answer is the mean of its answers for the pair and for the pair's mirror \
         image; the converged rig of the out-of-the-box check has no such mean); out-of-the-box check {} thesis-room pairs, \
         {box_epochs} epochs{}",
        s.pairs(TRAIN_PAIRS),
        s.pairs(TEST_PAIRS),
        s.pairs(OUT_OF_BOX_PAIRS),
        if s.quick {
            " — QUICK SMOKE RUN, numbers are meaningless"
        } else {
            ""
        }
    )
}

/// A test family's row of the report.
struct Row<'a> {
    family: &'a Family,
    /// Its numbers from `eval`.
    numbers: super::report::EvalNumbers,
    /// Per distance band.
    bands: Vec<BandErrors>,
    /// The MAPE's 95 % interval ([`metrics::mape_interval`]).
    mape_interval: Option<(f64, f64)>,
    /// How often the answers' 90 % intervals held the truth, percent, and of how many
    /// ([`super::interval_coverage`]).
    coverage: Option<(f64, usize)>,
    /// Its scatter plot of predicted against true distance.
    scatter_png: String,
    /// Its plot of errors against the stated intervals.
    interval_png: String,
}

fn family_table(rows: &[Row]) -> String {
    let mut t = String::from(
        "Trained on the varied family only; each row is a test family.\n\n\
         | test family | holds out | pairs | MAPE | 95 % interval | MAE | largest error | goal | truth in the answers' 90 % intervals |\n\
         |---|---|---:|---:|---:|---:|---:|---|---:|\n",
    );
    for Row {
        family: f,
        numbers: e,
        mape_interval: interval,
        coverage,
        ..
    } in rows
    {
        let goal = f.goal;
        let largest = e.distance.map_or(f64::NAN, |d| d.max);
        let range = interval.map_or("–".to_string(), |(lo, hi)| format!("{lo:.2}–{hi:.2} %"));
        let held = coverage.map_or("–".to_string(), |(c, n)| format!("{c:.1} % of {n}"));
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.2} % | {range} | {:.3} m | {:.3} m | ≤ {goal} %: {} | {held} |",
            f.name,
            f.holds_out,
            e.count,
            e.mape_percent,
            e.mae_m,
            largest,
            verdict(e.mape_percent, *interval, goal)
        );
    }
    t.push_str(
        "\nThe interval is the MAPE ± 1.96 standard errors of the pairs' relative errors: how \
         far another test set of the same family could move it. A few pairs the rig cannot \
         triangulate (a target whose near side no two views share, a thin lamp against a \
         far wall) are 50–250 % off and widen it. The last column counts the pairs not \
         refused: the share whose true distance lay in the 90 % interval `predict` states \
         (calibrated on the training family's validation pairs; goal 85–95 %).\n",
    );
    t
}

fn band_table(rows: &[Row]) -> String {
    let mut t = String::from("| test family |");
    for (_, name) in BANDS {
        let _ = write!(t, " {name}: pairs / MAPE / MAE / largest |");
    }
    t.push_str("\n|---|");
    t.push_str(&"---|".repeat(BANDS.len()));
    t.push('\n');
    for Row { family, bands, .. } in rows {
        let _ = write!(t, "| {} |", family.name);
        for b in bands {
            if b.count == 0 {
                t.push_str(" 0 / – / – / – |");
                continue;
            }
            let _ = write!(
                t,
                " {} / {:.1} % / {:.3} m / {:.3} m |",
                b.count, b.mape_percent, b.mae_m, b.max_error_m
            );
        }
        t.push('\n');
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_says_where_the_interval_reaches() {
        // Relative errors 0 %, 2 %, 4 %: mean 2, sample standard deviation 2.
        let points = [(1.0, 1.0), (2.0, 2.04), (5.0, 4.8)];
        let (lo, hi) = metrics::mape_interval(&points).unwrap();
        assert_eq!(
            verdict(2.0, Some((lo, hi)), 3.0),
            "met; its interval reaches above"
        );
        assert_eq!(verdict(2.0, Some((1.5, 2.5)), 3.0), "met");
        assert_eq!(
            verdict(3.2, Some((2.8, 3.6)), 3.0),
            "**missed**; its interval reaches below"
        );
        assert_eq!(verdict(3.2, Some((3.1, 3.3)), 3.0), "**missed**");
    }
}
