//! Experiments: reproduce one of the thesis's experiments (or one of ours) end to end —
//! generate its data, train, evaluate — and write a report (Markdown + PNG plots) to a folder
//! (`parallax experiment NAME`).
//!
//! Each step runs as a child `parallax` command in the experiment folder, so the report lists
//! commands a user can repeat by hand, with the wall time, CPU time and peak memory of each.
//! [`run`] takes the [`Options`]; each experiment builds its steps on one plan (folder, seed,
//! overrides, the steps run so far) and returns its report.

mod first_results;
mod generalise;
mod lighting;
mod real_photos;
mod report;
mod runner;
mod simulated_photo;
mod unseen_object;

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use runner::Runner;
use scenes::recipe::RigKind;

/// The experiments (also the command line's choices of `parallax experiment NAME`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Name {
    /// Thesis §4.3.5: 2 500 pairs of one object, greyscale; thesis-a beside parallax.
    FirstResults,
    /// Thesis §5 (Experiment 1): train on monkey heads of five sizes, test on the unseen vase,
    /// then fine-tune on the vase until validation MAPE < 15 %.
    UnseenObject,
    /// Thesis §6 (Experiment 2), simulated: held-out distorted, noisy "drone photos" through the
    /// real-photo path, with and without domain randomisation in training.
    SimulatedPhoto,
    /// A sun-elevation sweep evaluated per elevation (`eval --by sweep_value`), fixed-sun
    /// training against random-sun training.
    Lighting,
    /// The default network trained on procedurally varied rooms, evaluated on scene families
    /// it never saw (thesis rooms, moved targets, left-out objects, styles and placements),
    /// beside the default network trained on the thesis rooms alone.
    Generalise,
    /// The shipped default network on real rectified photograph pairs with ground truth
    /// (Middlebury 2014) and on inputs made from them that have no answer; no training.
    RealPhotos,
}

/// What to run, where, and with which overrides.
#[derive(Debug, Clone)]
pub struct Options {
    /// Which experiment to run.
    pub name: Name,
    /// Folder for its scene files, datasets, runs, plots and `report.md` (must be new or empty).
    pub out: PathBuf,
    /// Seed of everything (datasets use SEED, SEED+1000, ...; training uses SEED).
    pub seed: u64,
    /// Epochs of parallax's own network (default: the experiment's, stated in its report).
    pub epochs: Option<u64>,
    /// parallax's own network in the thesis experiments (a preset or a JSON model file; default
    /// [`OWN_MODEL`]). `generalise` always trains the default network of `train`.
    pub model: Option<String>,
    /// The camera rig of every scene the thesis steps render (default: each scene's own).
    /// Not for `generalise`, which uses both rigs by design.
    pub rig: Option<RigKind>,
    /// A tiny smoke run (a few pairs, one epoch) that checks the pipeline, not the numbers.
    pub quick: bool,
    /// Graphics backend of the generation steps.
    pub backend: renderer::Backend,
    /// `real-photos` only: the run folder to ask instead of the shipped network.
    pub run: Option<PathBuf>,
    /// `real-photos` only: a folder of scenes in the Middlebury layout to use instead of the
    /// shipped ones ([`crate::real_pairs::SceneFiles::all_in`]).
    pub scenes: Option<PathBuf>,
    /// The `parallax` executable every step runs (the running binary, for the command line).
    pub parallax: PathBuf,
}

/// Sizes of an experiment: the documented defaults, or tiny ones for `--quick`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settings {
    /// Smoke-run sizes.
    pub quick: bool,
}

impl Settings {
    /// A pair count: the full one, or a few for a quick run.
    pub fn pairs(&self, full: u64) -> u64 {
        if self.quick {
            (full / 100).clamp(6, 30)
        } else {
            full
        }
    }

    /// An epoch count: the full one, or 1 for a quick run.
    pub fn epochs(&self, full: u64) -> u64 {
        if self.quick { 1 } else { full }
    }
}

/// An experiment in progress: its folder, seed and the steps run so far.
pub(crate) struct Plan {
    /// The experiment folder.
    pub dir: PathBuf,
    /// The experiment's seed.
    pub seed: u64,
    /// Epoch override for parallax's own network.
    pub epochs: Option<u64>,
    /// Model override for parallax's own network in the thesis experiments.
    pub model: Option<String>,
    /// Rig override for the scenes the experiment writes.
    pub rig: Option<String>,
    /// Sizes.
    pub settings: Settings,
    /// The run `real-photos` asks (absolute), instead of the shipped network.
    pub run: Option<PathBuf>,
    /// The scenes folder `real-photos` reads instead of the shipped scenes.
    pub scenes: Option<PathBuf>,
    backend: renderer::Backend,
    runner: Runner,
}

/// How [`Plan::predict_photo_set`] shows photos to a network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PhotoPath {
    /// The files as the generator wrote them (distorted).
    AsTaken,
    /// Undistorted with the label's `K` and `dist_coeffs`.
    Undistorted,
    /// Undistorted, resampled to the training camera, answer scaled for the label's baseline.
    Calibrated,
}

/// Image size every experiment renders at (the networks read 64×48 views).
const RENDER_SIZE: (u32, u32) = (128, 96);

/// The network the thesis experiments train as "ours" unless `--model` says otherwise.
pub const OWN_MODEL: &str = "parallax";

impl Plan {
    /// parallax's own network in a thesis experiment: `--model`, or [`OWN_MODEL`].
    pub fn own_model(&self) -> String {
        self.model.clone().unwrap_or_else(|| OWN_MODEL.to_string())
    }

    /// The row label of parallax's own network: `parallax`, or the `--model` given.
    pub fn own_label(&self) -> String {
        self.model.clone().unwrap_or_else(|| "parallax".to_string())
    }

    /// A note for the report's settings line when `--model` replaced the documented network
    /// or `--rig` the scenes' rig.
    pub fn overrides_note(&self) -> String {
        let mut note = match &self.model {
            Some(m) => format!(
                " — run with `--model {m}`: rows and settings named parallax are that network, \
                 reading its own default input (docs/training.md)"
            ),
            None => String::new(),
        };
        if let Some(rig) = &self.rig {
            note += &format!(
                " — run with `--rig {rig}`: every scene file in `scenes/` renders with the \
                 {rig} rig"
            );
        }
        note
    }

    /// Write one of the shipped experiment scene files into `scenes/` and return its path
    /// relative to the experiment folder.
    pub fn write_scene(&self, name: &str) -> anyhow::Result<String> {
        self.write_scene_with_rig(name, self.rig.as_deref())
    }

    /// [`Plan::write_scene`] keeping the file's own rig whatever `--rig` says: for the steps
    /// whose rig is what they measure.
    pub fn write_scene_own_rig(&self, name: &str) -> anyhow::Result<String> {
        self.write_scene_with_rig(name, None)
    }

    fn write_scene_with_rig(&self, name: &str, rig: Option<&str>) -> anyhow::Result<String> {
        let shipped =
            scene_text(name).with_context(|| format!("no shipped experiment scene {name}"))?;
        let text = match rig {
            Some(rig) => with_rig(shipped, rig)
                .with_context(|| format!("cannot set the rig of shipped scene {name}"))?,
            None => shipped.to_string(),
        };
        let rel = format!("scenes/{name}");
        let path = self.dir.join(&rel);
        std::fs::create_dir_all(self.dir.join("scenes"))
            .with_context(|| format!("cannot create {}", self.dir.join("scenes").display()))?;
        dataset::write_atomic(&path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(rel)
    }

    /// `parallax generate SCENE --out OUT --pairs N --seed S` at the experiments' image size,
    /// 4× MSAA as in the documented runs (made before `generate` defaulted to 1).
    pub fn generate(
        &mut self,
        title: &str,
        scene: &str,
        out: &str,
        pairs: u64,
        seed: u64,
    ) -> anyhow::Result<()> {
        let (w, h) = RENDER_SIZE;
        let args = vec![
            "generate".into(),
            scene.into(),
            "--out".into(),
            out.into(),
            "--pairs".into(),
            pairs.to_string(),
            "--seed".into(),
            seed.to_string(),
            "--width".into(),
            w.to_string(),
            "--height".into(),
            h.to_string(),
            "--backend".into(),
            backend_flag(self.backend).into(),
            "--msaa".into(),
            "4".into(),
        ];
        self.runner.run(title, &args).map(|_| ())
    }

    /// `parallax train --data D... --out RUN --seed SEED EXTRA...`.
    pub fn train(
        &mut self,
        title: &str,
        run: &str,
        data: &[&str],
        extra: &[&str],
    ) -> anyhow::Result<()> {
        let mut args: Vec<String> = vec!["train".into(), "--out".into(), run.into()];
        for d in data {
            args.extend(["--data".into(), d.to_string()]);
        }
        args.extend(["--seed".into(), self.seed.to_string(), "--quiet".into()]);
        args.extend(extra.iter().map(|s| s.to_string()));
        self.runner.run(title, &args).map(|_| ())
    }

    /// [`Plan::train`] of parallax's own network ([`Plan::own_model`]) for `epochs` epochs with
    /// cosine decay, then `extra`.
    pub fn train_own(
        &mut self,
        title: &str,
        run: &str,
        data: &[&str],
        epochs: &str,
        extra: &[&str],
    ) -> anyhow::Result<()> {
        let model = self.own_model();
        let mut args = vec![
            "--model",
            &model,
            "--epochs",
            epochs,
            "--lr-schedule",
            "cosine",
        ];
        args.extend_from_slice(extra);
        self.train(title, run, data, &args)
    }

    /// `parallax eval --run RUN --data D... --json`, parsed.
    pub fn eval(
        &mut self,
        title: &str,
        run: &str,
        data: &[&str],
    ) -> anyhow::Result<report::EvalNumbers> {
        let mut args: Vec<String> =
            vec!["eval".into(), "--run".into(), run.into(), "--json".into()];
        for d in data {
            args.extend(["--data".into(), d.to_string()]);
        }
        report::parse_eval(&self.runner.run(title, &args)?)
    }

    /// [`Plan::eval`] that also writes every pair's answer to `csv` (`eval --predictions`, a
    /// path in the folder) and returns them ([`parse_rows`]): one inference pass gives the
    /// numbers, a scatter plot's points and the intervals' coverage.
    pub fn eval_with_answers(
        &mut self,
        title: &str,
        run: &str,
        data: &[&str],
        csv: &str,
    ) -> anyhow::Result<(report::EvalNumbers, Vec<AnsweredPair>)> {
        let mut args: Vec<String> = vec![
            "eval".into(),
            "--run".into(),
            run.into(),
            "--json".into(),
            "--predictions".into(),
            csv.into(),
        ];
        for d in data {
            args.extend(["--data".into(), d.to_string()]);
        }
        let numbers = report::parse_eval(&self.runner.run(title, &args)?)?;
        let path = self.dir.join(csv);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let answers = parse_rows(&text).with_context(|| format!("in {}", path.display()))?;
        Ok((numbers, answers))
    }

    /// Run any `parallax` subcommand as a step; returns its stdout.
    pub fn run_step(&mut self, title: &str, args: &[&str]) -> anyhow::Result<String> {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        self.runner.run(title, &args)
    }

    /// The command line of the last step run.
    pub fn last_command(&self) -> String {
        self.runner
            .records
            .last()
            .map(|r| r.command.clone())
            .unwrap_or_default()
    }

    /// Predict every pair of a photo dataset the way `path` says (as taken, undistorted with the
    /// calibration in its own label as `parallax predict --calibration LABEL` does, or also
    /// resampled to the training camera and scaled for the label's baseline, as `predict
    /// --calibration LABEL --match-camera` does) and compare with the labelled distances. Except
    /// as taken, also writes `plots/NAME-photos.png` (NAME = the run folder's name; `-calibrated`
    /// appended for the calibrated path).
    pub fn predict_photo_set(
        &self,
        run: &str,
        photos: &str,
        path: PhotoPath,
    ) -> anyhow::Result<report::EvalNumbers> {
        use dataset::optics::photo::{LensSource, PhotoSteps, baseline_from_calibration_file};
        let trained = trainer::Trained::load(&self.dir.join(run))
            .with_context(|| format!("cannot load the run {run}"))?;
        let pairs = dataset::reader::list_pairs(&self.dir.join(photos))
            .context("cannot list the photo pairs")?;
        let (mut preds, mut truths, mut points) = (Vec::new(), Vec::new(), Vec::new());
        for p in &pairs {
            let steps = PhotoSteps {
                undistort: match path {
                    PhotoPath::AsTaken => None,
                    _ => Some(LensSource::from_calibration_file(&p.label)?),
                },
                ..PhotoSteps::default()
            };
            let rig = match path {
                PhotoPath::Calibrated => trainer::RigCalibration {
                    match_camera: true,
                    baseline_m: baseline_from_calibration_file(&p.label)?,
                    zoom: true,
                },
                _ => trainer::RigCalibration::default(),
            };
            let predicted = trained
                .predict_photos(&p.images[0], &p.images[1], &steps, &rig)
                .with_context(|| format!("cannot predict photo pair {}", p.label.display()))?;
            preds.push(vec![predicted.distance_m]);
            truths.push(vec![p.distance_m]);
            points.push((p.distance_m, predicted.distance_m));
        }
        if path != PhotoPath::AsTaken {
            let name = Path::new(run)
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("run");
            let (suffix, how) = match path {
                PhotoPath::Calibrated => ("-calibrated", "undistorted, calibrated"),
                _ => ("", "undistorted"),
            };
            let png = self.dir.join(format!("plots/{name}-photos{suffix}.png"));
            std::fs::create_dir_all(self.dir.join("plots")).context("cannot create plots/")?;
            trainer::plot_scatter(&png, &format!("{run} on the {how} photos"), &points)?;
        }
        let report = trainer::metrics::Report::compute(trainer::Target::Distance, &preds, &truths);
        Ok(report)
    }

    /// (true, predicted) distance of every pair of the datasets, predicted by the run.
    pub fn predictions(&self, run: &str, data: &[&str]) -> anyhow::Result<Vec<(f64, f64)>> {
        let trained = trainer::Trained::load(&self.dir.join(run))
            .with_context(|| format!("cannot load the run {run}"))?;
        let roots: Vec<PathBuf> = data.iter().map(|d| self.dir.join(d)).collect();
        let loader = trainer::loader::LoaderConfig {
            workers: 2,
            prefetch: 4,
        };
        let evaluation = trained
            .evaluate(&roots, loader)
            .with_context(|| format!("cannot predict the pairs of {}", data.join(", ")))?;
        Ok(evaluation
            .pairs
            .iter()
            .map(|p| (p.true_m, p.predicted_m))
            .collect())
    }

    /// Plot predicted against true distance of a run on datasets, as a PNG in the folder.
    pub fn scatter(&self, run: &str, data: &[&str], png: &str) -> anyhow::Result<()> {
        let points = self.predictions(run, data)?;
        self.scatter_points(png, &format!("{run}: predicted vs true distance"), &points)
    }

    /// Plot answers' errors against their stated intervals as a PNG in the folder (pairs not
    /// refused and with an interval; [`trainer::plot_interval_errors`]).
    pub fn interval_plot(
        &self,
        png: &str,
        title: &str,
        answers: &[AnsweredPair],
    ) -> anyhow::Result<()> {
        let points: Vec<trainer::IntervalPoint> = answers
            .iter()
            .filter(|a| !a.refused)
            .filter_map(|a| {
                let [lo, hi] = a.interval_m?;
                Some(trainer::IntervalPoint {
                    half_width_percent: 100.0 * (hi / a.predicted_m - 1.0),
                    error_percent: 100.0 * (a.predicted_m - a.true_m).abs() / a.true_m,
                    covered: lo <= a.true_m && a.true_m <= hi,
                })
            })
            .collect();
        let path = self.folder_file(png)?;
        trainer::plot_interval_errors(&path, title, &points)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }

    /// A file of the folder, its parent folder created.
    fn folder_file(&self, name: &str) -> anyhow::Result<PathBuf> {
        let path = self.dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        Ok(path)
    }

    /// Plot (true, predicted) distances as a PNG in the folder.
    pub fn scatter_points(
        &self,
        png: &str,
        title: &str,
        points: &[(f64, f64)],
    ) -> anyhow::Result<()> {
        let path = self.folder_file(png)?;
        trainer::plot_scatter(&path, title, points)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}

/// The `--backend` value of a step's command line.
fn backend_flag(backend: renderer::Backend) -> &'static str {
    match backend {
        renderer::Backend::Auto => "auto",
        renderer::Backend::Vulkan => "vulkan",
        renderer::Backend::Gl => "gl",
    }
}

/// The rig's name in scene recipes (`recipe.rig`) and on the command line.
fn rig_name(rig: RigKind) -> &'static str {
    match rig {
        RigKind::Converged => "converged",
        RigKind::Parallel => "parallel",
    }
}

/// `scene` (a scene file's text) with `recipe.rig` set to `rig`, the recipe created if absent.
fn with_rig(scene: &str, rig: &str) -> anyhow::Result<String> {
    let mut value: serde_json::Value = serde_json::from_str(scene)?;
    let root = value
        .as_object_mut()
        .context("the scene file is not a JSON object")?;
    let recipe = root
        .entry("recipe")
        .or_insert_with(|| serde_json::json!({}));
    let recipe = recipe
        .as_object_mut()
        .context("the scene's recipe is not a JSON object")?;
    recipe.insert("rig".into(), rig.into());
    Ok(serde_json::to_string_pretty(&value)? + "\n")
}

/// Text of a shipped experiment scene (`scenes/scenes/experiments/`).
fn scene_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "thesis-rooms.json" => scenes::DEFAULT_SCENE_TEXT,
        "photo-train-randomized.json" => {
            include_str!("../../scenes/scenes/experiments/photo-train-randomized.json")
        }
        "photo-test.json" => include_str!("../../scenes/scenes/experiments/photo-test.json"),
        "photo-train-varied.json" => {
            include_str!("../../scenes/scenes/experiments/photo-train-varied.json")
        }
        "photo-test-parallel.json" => {
            include_str!("../../scenes/scenes/experiments/photo-test-parallel.json")
        }
        "lighting-randomized.json" => {
            include_str!("../../scenes/scenes/experiments/lighting-randomized.json")
        }
        "lighting-sweep.json" => {
            include_str!("../../scenes/scenes/experiments/lighting-sweep.json")
        }
        "first-results.json" => {
            include_str!("../../scenes/scenes/experiments/first-results.json")
        }
        "monkey-sizes.json" => include_str!("../../scenes/scenes/experiments/monkey-sizes.json"),
        "monkey-randomized.json" => {
            include_str!("../../scenes/scenes/experiments/monkey-randomized.json")
        }
        "vase-sizes.json" => include_str!("../../scenes/scenes/experiments/vase-sizes.json"),
        "varied-rooms.json" => include_str!("../../scenes/scenes/varied-rooms.json"),
        "varied-halls.json" => include_str!("../../scenes/scenes/experiments/varied-halls.json"),
        "thesis-moved.json" => include_str!("../../scenes/scenes/experiments/thesis-moved.json"),
        "thesis-parallel.json" => {
            include_str!("../../scenes/scenes/experiments/thesis-parallel.json")
        }
        "thesis-parallel-moved.json" => {
            include_str!("../../scenes/scenes/experiments/thesis-parallel-moved.json")
        }
        "varied-heldout-objects.json" => {
            include_str!("../../scenes/scenes/experiments/varied-heldout-objects.json")
        }
        "varied-heldout-places.json" => {
            include_str!("../../scenes/scenes/experiments/varied-heldout-places.json")
        }
        "varied-heldout-styles.json" => {
            include_str!("../../scenes/scenes/experiments/varied-heldout-styles.json")
        }
        "varied-heldout-ceilings.json" => {
            include_str!("../../scenes/scenes/experiments/varied-heldout-ceilings.json")
        }
        _ => return None,
    })
}

/// Run the experiment: every step, then `report.md` in the folder; progress goes to stderr.
pub fn run(args: Options) -> anyhow::Result<()> {
    if matches!(args.name, Name::RealPhotos)
        && (args.rig.is_some() || args.model.is_some() || args.epochs.is_some())
    {
        bail!(
            "--rig, --model and --epochs do not apply to `experiment real-photos`: it trains \
             nothing and asks the shipped network about real photographs"
        );
    }
    if args.run.is_some() && !matches!(args.name, Name::RealPhotos) {
        bail!(
            "--run applies only to `experiment real-photos`: the other experiments train their own runs"
        );
    }
    if args.scenes.is_some() && !matches!(args.name, Name::RealPhotos) {
        bail!(
            "--scenes applies only to `experiment real-photos`: the other experiments render \
             their own scenes"
        );
    }
    if args.rig.is_some() && matches!(args.name, Name::Generalise) {
        bail!(
            "--rig does not apply to `experiment generalise`: its varied rooms use the parallel \
             rig and its thesis-room check the converged one, both part of what it measures"
        );
    }
    if args.model.is_some() && matches!(args.name, Name::Generalise) {
        bail!(
            "--model does not apply to `experiment generalise`: it always trains the default \
             network of `train` (hint: train another network on its datasets with `parallax train \
             --data DIR/data/varied-train --model ...`)"
        );
    }
    prepare_dir(&args.out)?;
    let mut plan = Plan {
        dir: args.out.clone(),
        seed: args.seed,
        epochs: args.epochs,
        model: args.model,
        rig: args.rig.map(|r| rig_name(r).to_string()),
        settings: Settings { quick: args.quick },
        run: args.run.map(|r| std::path::absolute(&r).unwrap_or(r)),
        scenes: args.scenes,
        backend: args.backend,
        runner: Runner::new(&args.parallax, &args.out),
    };
    let mut report = match args.name {
        Name::FirstResults => first_results::run(&mut plan)?,
        Name::UnseenObject => unseen_object::run(&mut plan)?,
        Name::SimulatedPhoto => simulated_photo::run(&mut plan)?,
        Name::Lighting => lighting::run(&mut plan)?,
        Name::Generalise => generalise::run(&mut plan)?,
        Name::RealPhotos => real_photos::run(&mut plan)?,
    };
    report.steps(&plan.runner);
    report.write(&plan.dir)?;
    eprintln!(
        "\nreport: {} ({:.1} min in total)",
        plan.dir.join("report.md").display(),
        plan.runner.total_wall_s() / 60.0
    );
    Ok(())
}

/// Create the experiment folder, refusing one that already holds files (an experiment's
/// steps would otherwise mix with an earlier run's).
fn prepare_dir(dir: &Path) -> anyhow::Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            bail!("--out {} exists and is not a folder", dir.display());
        }
        let mut entries =
            std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
        if entries.next().is_some() {
            bail!(
                "--out {} is not empty\n  hint: give a new folder; every step of an experiment writes into it",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// One row of `eval --predictions`'s CSV, as the experiments read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnsweredPair {
    /// True distance, metres.
    pub true_m: f64,
    /// Predicted distance, metres.
    pub predicted_m: f64,
    /// Whether the answer was refused (`no_answer`).
    pub refused: bool,
    /// The stated interval, metres (empty fields: none).
    pub interval_m: Option<[f64; 2]>,
}

/// The rows of `eval --predictions`'s CSV. The fields are read from the right
/// (`…,verdict,true_m,predicted_m,error_m,error_percent,interval_low_m,interval_high_m`), so a
/// label path or target name with a comma in it (quoted) cannot shift them.
pub fn parse_rows(csv: &str) -> anyhow::Result<Vec<AnsweredPair>> {
    csv.lines()
        .skip(1)
        .filter(|line| !line.is_empty())
        .enumerate()
        .map(|(i, line)| {
            let fields: Vec<&str> = line.rsplitn(8, ',').collect();
            let field = |k: usize| fields.get(k).copied().unwrap_or_default();
            let number = |k: usize| -> anyhow::Result<f64> {
                field(k)
                    .parse()
                    .with_context(|| format!("line {}: {:?} is not a number", i + 2, field(k)))
            };
            let interval_m = match (field(1), field(0)) {
                ("", "") => None,
                _ => Some([number(1)?, number(0)?]),
            };
            Ok(AnsweredPair {
                true_m: number(5)?,
                predicted_m: number(4)?,
                refused: field(6) == "no_answer",
                interval_m,
            })
        })
        .collect()
}

/// The share of answered pairs whose true distance lies in their interval, percent, and how
/// many had one (`None` without any).
pub fn interval_coverage(rows: &[AnsweredPair]) -> Option<(f64, usize)> {
    let with: Vec<(f64, [f64; 2])> = rows
        .iter()
        .filter(|r| !r.refused)
        .filter_map(|r| r.interval_m.map(|i| (r.true_m, i)))
        .collect();
    let inside = with
        .iter()
        .filter(|(t, [lo, hi])| lo <= t && t <= hi)
        .count();
    (!with.is_empty()).then(|| (100.0 * inside as f64 / with.len() as f64, with.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::recipe::RigKind;

    fn rig_of(text: &str) -> RigKind {
        scenes::load_scene_str(text, "test", Path::new("."))
            .unwrap()
            .recipe
            .rig
    }

    #[test]
    fn with_rig_sets_the_rig_of_shipped_scenes_and_keeps_the_rest() {
        // The default scene has no recipe, the photo scenes have one with other fields.
        for name in ["thesis-rooms.json", "photo-test.json"] {
            let shipped = scene_text(name).unwrap();
            assert_eq!(rig_of(shipped), RigKind::Converged, "{name}");
            let parallel = with_rig(shipped, "parallel").unwrap();
            assert_eq!(rig_of(&parallel), RigKind::Parallel, "{name}");
            let a: serde_json::Value = serde_json::from_str(shipped).unwrap();
            let mut b: serde_json::Value = serde_json::from_str(&parallel).unwrap();
            let recipe = b["recipe"].as_object_mut().unwrap();
            recipe.remove("rig");
            if recipe.is_empty() {
                b.as_object_mut().unwrap().remove("recipe");
            }
            assert_eq!(a, b, "{name}: only the rig may change");
        }
        assert!(with_rig("[1, 2]", "parallel").is_err());
    }

    #[test]
    fn answers_are_read_from_the_right_of_each_line() {
        let csv = "label,target,verdict,true_m,predicted_m,error_m,error_percent,interval_low_m,interval_high_m\n\
                   a/labels/000000.json,builtin:vase,ok,2.000000,2.100000,0.100000,5.0000,2.000000,2.200000\n\
                   \"b,c/labels/000001.json\",\"odd,name\",no_answer,4.000000,3.000000,-1.000000,-25.0000,,\n\
                   x/labels/000002.json,box,uncertain,4.000000,3.000000,-1.000000,-25.0000,2.500000,3.600000\n";
        let rows = parse_rows(csv).unwrap();
        let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.true_m, r.predicted_m)).collect();
        assert_eq!(points, vec![(2.0, 2.1), (4.0, 3.0), (4.0, 3.0)]);
        assert_eq!(rows[0].interval_m, Some([2.0, 2.2]));
        assert!(rows[1].refused && rows[1].interval_m.is_none());
        assert!(!rows[2].refused);
        // Of the two answered pairs the first holds its truth, the second does not.
        assert_eq!(interval_coverage(&rows), Some((50.0, 2)));
        let err = parse_rows("header\nx,y,z\n").unwrap_err();
        assert!(format!("{err:#}").contains("line 2"), "{err:#}");
    }
}
