//! `parallax bench train`: training and inference samples/s of the thesis networks (and with
//! `--all` the default `stereo` network and `parallax`), batch 20, best of `--rounds` with the
//! range, and the peak resident memory per network; with `--vs-pytorch PYTHON` side by side with
//! their PyTorch twin in the same run, the only way this project states a speed ratio.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;
use serde::{Deserialize, Serialize};
use trainer::bench::{
    LayerParams, TORCH_TWIN_PY, Throughput, correlation_fingerprint, data_batch, describe, measure,
    peak_rss_mib, reset_peak_rss,
};
use trainer::machine::{Cpu, cpu};
use trainer::model::ModelSpec;

/// Arguments of `parallax bench train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON: {"cpu": .., "rounds": .., "peak_rss_mib": .., "nets": {"thesis-a": {"input":
    /// [..], "parallax_train": {"best": .., "range": [..]}, ..}}} (with --vs-pytorch also the
    /// PyTorch side and the ratios, see docs/training.md).
    #[arg(long)]
    pub json: bool,
    /// Timed batches per network.
    #[arg(long, default_value_t = 20)]
    pub iters: usize,
    /// Untimed warm-up batches.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Batch size.
    #[arg(long, default_value_t = 20)]
    pub batch: usize,
    /// Also measure the default network `train` uses (`stereo`, 2×96×128 input) and `parallax`
    /// (2×48×64).
    #[arg(long)]
    pub all: bool,
    /// Then run the same networks in PyTorch with this Python (it needs torch and numpy:
    /// `python3 -m venv DIR && DIR/bin/pip install torch numpy`, pass DIR/bin/python) and print
    /// both with their ratio. The twin's layers are checked against ours first.
    #[arg(long, value_name = "PYTHON")]
    pub vs_pytorch: Option<PathBuf>,
    /// Rounds (parallax then PyTorch in each): the best and the range of each figure are kept.
    #[arg(long, default_value_t = 1)]
    pub rounds: usize,
    /// Time inference with burn's eval-mode batch norm instead of folding it into the
    /// convolutions (the A/B of the fold; `eval` and `predict` always fold).
    #[arg(long)]
    pub no_fold: bool,
}

/// One benchmarked network: preset, input `[c, h, w]`, outputs.
type BenchNet = (&'static str, [usize; 3], usize);

/// The networks measured, each at the input `train` gives it ([`trainer::preset`]): the
/// thesis's two, and with `all` the default one and `parallax`.
fn bench_nets(all: bool) -> Vec<BenchNet> {
    let mut names = vec!["thesis-a", "thesis-b"];
    if all {
        names.extend([trainer::preset::DEFAULT_MODEL, "parallax"]);
    }
    names
        .into_iter()
        .filter_map(|name| {
            trainer::preset::preset_shape(name).map(|(input, outputs)| (name, input, outputs))
        })
        .collect()
}

/// One round of one network on our side: the figures and the peak resident memory while it ran.
struct Ours {
    throughput: Throughput,
    peak_rss_mib: Option<f64>,
}

/// Measure one network, with its own peak RSS when the kernel lets us restart the peak.
fn measure_ours(args: &Args, net: BenchNet) -> anyhow::Result<Ours> {
    let (name, input, outputs) = net;
    reset_peak_rss();
    let throughput = measure(
        name,
        input,
        outputs,
        args.batch,
        args.warmup,
        args.iters.max(1),
        !args.no_fold,
    )?;
    Ok(Ours {
        throughput,
        peak_rss_mib: peak_rss_mib(),
    })
}

/// Run the benchmark.
pub fn run(args: Args) -> anyhow::Result<()> {
    let nets = bench_nets(args.all);
    let twin = match &args.vs_pytorch {
        Some(python) => Some(TwinRun::prepare(&args, &nets, python)?),
        None => None,
    };
    let result = run_rounds(&args, &nets, twin.as_ref());
    if let Some(t) = &twin {
        let _ = std::fs::remove_dir_all(&t.dir);
    }
    result
}

fn run_rounds(args: &Args, nets: &[BenchNet], twin: Option<&TwinRun>) -> anyhow::Result<()> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let peak_resettable = reset_peak_rss();
    // Rounds: ours, then the twin's, so both sides see the same machine state.
    let mut ours: BTreeMap<&str, Vec<Ours>> = BTreeMap::new();
    let mut theirs: BTreeMap<String, Vec<Throughput>> = BTreeMap::new();
    let mut torch_peak: Option<f64> = None;
    for round in 0..args.rounds.max(1) {
        for &net in nets {
            eprintln!("round {}: parallax {}", round + 1, net.0);
            ours.entry(net.0)
                .or_default()
                .push(measure_ours(args, net)?);
        }
        if let Some(t) = twin.filter(|t| !t.twins.is_empty()) {
            eprintln!("round {}: PyTorch twin", round + 1);
            let bench: TwinBench = run_twin(&t.python, &t.script, &t.bench_spec, "--bench")?;
            for (name, v) in bench.nets {
                theirs.entry(name).or_default().push(v);
            }
            torch_peak = max_option(torch_peak, bench.peak_rss_mib);
        }
    }
    let mut rows: Vec<(&str, Row)> = Vec::new();
    for &(name, input, outputs) in nets {
        let mine = &ours[name];
        let figure = |v: &[Throughput], f: fn(&Throughput) -> f64| {
            Figure::of(&v.iter().map(f).collect::<Vec<_>>())
        };
        let train = |t: &Throughput| t.train_samples_per_s;
        let infer = |t: &Throughput| t.infer_samples_per_s;
        let mine_t: Vec<Throughput> = mine.iter().map(|o| o.throughput).collect();
        let (ot, oi) = (figure(&mine_t, train), figure(&mine_t, infer));
        let (pt, pi) = match theirs.get(name).filter(|v| !v.is_empty()) {
            Some(v) => (Some(figure(v, train)), Some(figure(v, infer))),
            None => (None, None),
        };
        let params = describe(name, input, outputs)?
            .iter()
            .map(|l| l.params)
            .sum();
        rows.push((
            name,
            Row {
                input,
                params,
                parallax_train: ot,
                parallax_infer: oi,
                // The smallest over the rounds: after the first round the allocator keeps
                // memory of the networks measured before, which a restarted peak still counts.
                peak_rss_mib: mine.iter().filter_map(|o| o.peak_rss_mib).reduce(f64::min),
                train_ratio: pt.map(|p| ot.best / p.best),
                infer_ratio: pi.map(|p| oi.best / p.best),
                pytorch_train: pt,
                pytorch_infer: pi,
                mismatch: twin.and_then(|t| t.mismatches.get(name).cloned()),
            },
        ));
    }
    let cpu = cpu();
    let process_peak = ours
        .values()
        .flatten()
        .fold(None, |m, o| max_option(m, o.peak_rss_mib));
    let table = table(
        &rows,
        &cpu,
        twin.map(|t| &t.description),
        args,
        Peaks {
            process: process_peak,
            per_net: peak_resettable,
            torch: torch_peak,
        },
    );
    if args.json {
        eprint!("{table}");
        let mut json = serde_json::json!({
            "cpu": cpu, "threads": threads, "batch": args.batch, "warmup": args.warmup,
            "iters": args.iters.max(1), "rounds": args.rounds.max(1),
            "batch_norm_folded": !args.no_fold,
            "peak_rss_mib": process_peak, "peak_rss_per_net": peak_resettable,
            "nets": rows.iter().map(|(n, r)| (n.to_string(), r)).collect::<BTreeMap<_, _>>(),
        });
        if let Some(t) = twin {
            json["torch_version"] = t.description.torch_version.clone().into();
            json["torch_threads"] = t.description.threads.into();
            json["torch_peak_rss_mib"] = torch_peak.into();
        }
        println!("{json}");
    } else {
        print!("{table}");
    }
    if let Some(t) = twin.filter(|t| !t.mismatches.is_empty()) {
        let list: Vec<String> = t
            .mismatches
            .iter()
            .map(|(n, w)| format!("{n}: {w}"))
            .collect();
        anyhow::bail!(
            "no ratio stated where the twin is not the same network: {}",
            list.join("; ")
        );
    }
    Ok(())
}

fn max_option(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// The spec file the twin reads.
#[derive(Serialize)]
struct TwinSpec<'a> {
    batch: usize,
    warmup: usize,
    iters: usize,
    threads: usize,
    nets: Vec<TwinNet<'a>>,
}

#[derive(Serialize)]
struct TwinNet<'a> {
    name: &'a str,
    input: [usize; 3],
    outputs: usize,
    model: ModelSpec,
}

#[derive(Deserialize)]
struct TwinDescription {
    torch_version: String,
    threads: usize,
    nets: BTreeMap<String, TwinNetDescription>,
}

#[derive(Deserialize)]
struct TwinNetDescription {
    layers: Vec<LayerParams>,
    data_fingerprint: [f64; 2],
    /// The twin's [`correlation_fingerprint`] (nets with a correlation layer).
    #[serde(default)]
    correlation_fingerprint: Option<f64>,
}

#[derive(Deserialize)]
struct TwinBench {
    nets: BTreeMap<String, Throughput>,
    /// The twin process's peak RSS (`ru_maxrss`), all its nets.
    #[serde(default)]
    peak_rss_mib: Option<f64>,
}

/// Best and range of one figure over the rounds.
#[derive(Debug, Clone, Copy, Serialize)]
struct Figure {
    best: f64,
    range: [f64; 2],
}

impl Figure {
    fn of(values: &[f64]) -> Figure {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Figure {
            best: hi,
            range: [lo, hi],
        }
    }

    /// `best (lo–hi)`.
    fn text(&self) -> String {
        format!(
            "{:.1} ({:.1}–{:.1})",
            self.best, self.range[0], self.range[1]
        )
    }
}

/// One network's result.
#[derive(Debug, Clone, Serialize)]
struct Row {
    input: [usize; 3],
    params: usize,
    parallax_train: Figure,
    parallax_infer: Figure,
    /// Peak RSS while this network ran (the smallest over the rounds), MiB; it includes memory
    /// the allocator kept from the networks measured before it.
    peak_rss_mib: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pytorch_train: Option<Figure>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pytorch_infer: Option<Figure>,
    /// parallax ÷ PyTorch of the best figures (absent when the twin differs).
    #[serde(skip_serializing_if = "Option::is_none")]
    train_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    infer_ratio: Option<f64>,
    /// Why there is no ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    mismatch: Option<String>,
}

/// Run `python TWIN --spec SPEC MODE` and parse its JSON.
fn run_twin<T: for<'de> Deserialize<'de>>(
    python: &Path,
    script: &Path,
    spec: &Path,
    mode: &str,
) -> anyhow::Result<T> {
    let out = Command::new(python)
        .arg(script)
        .arg("--spec")
        .arg(spec)
        .arg(mode)
        .output()
        .with_context(|| {
            format!(
                "cannot run {} (hint: make a venv with `python3 -m venv DIR && DIR/bin/pip \
                 install torch numpy` and pass --vs-pytorch DIR/bin/python)",
                python.display()
            )
        })?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    anyhow::ensure!(
        out.status.success(),
        "the PyTorch twin ({} {mode}) failed: {}",
        python.display(),
        stderr.trim()
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or("");
    serde_json::from_str(line).with_context(|| {
        format!("the PyTorch twin ({mode}) printed no result JSON: {stdout}{stderr}")
    })
}

/// Our side of what the twin is checked against, for one network.
struct OurDescription {
    layers: Vec<LayerParams>,
    data_fingerprint: [f64; 2],
    correlation_fingerprint: Option<f64>,
}

impl OurDescription {
    fn of(name: &str, input: [usize; 3], outputs: usize) -> anyhow::Result<OurDescription> {
        Ok(OurDescription {
            layers: describe(name, input, outputs)?,
            data_fingerprint: fingerprint(name, input, outputs)?,
            correlation_fingerprint: correlation_fingerprint(&ModelSpec::preset(name)?),
        })
    }
}

/// Why our description and the twin's differ, if they do.
fn compare_twin(ours: &OurDescription, theirs: &TwinNetDescription) -> Option<String> {
    let layers = &ours.layers;
    if layers != &theirs.layers {
        let sum = |l: &[LayerParams]| l.iter().map(|p| p.params).sum::<usize>();
        return Some(format!(
            "the twin's layers differ from ours ({} parameters in {} layers vs our {} in {}): \
             ours {:?}, the twin's {:?}",
            sum(&theirs.layers),
            theirs.layers.len(),
            sum(layers),
            layers.len(),
            layers,
            theirs.layers
        ));
    }
    let close = |a: f64, b: f64, rel: f64| (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0);
    let print = ours.data_fingerprint;
    if !(close(print[0], theirs.data_fingerprint[0], 1e-9)
        && close(print[1], theirs.data_fingerprint[1], 1e-9))
    {
        return Some(format!(
            "the twin's data differs from ours (first sample sums {:?} vs our {print:?})",
            theirs.data_fingerprint
        ));
    }
    match (ours.correlation_fingerprint, theirs.correlation_fingerprint) {
        (None, None) => None,
        // f32 sums of products on both sides, in different orders.
        (Some(a), Some(b)) if close(a, b, 1e-4) => None,
        (a, b) => Some(format!(
            "the twin's correlation differs from ours (probe {b:?} vs our {a:?})"
        )),
    }
}

/// Sums of the first sample's inputs and targets (what the twin reports as its fingerprint).
fn fingerprint(name: &str, input: [usize; 3], outputs: usize) -> anyhow::Result<[f64; 2]> {
    let spec = ModelSpec::preset(name)?;
    let (x, y) = data_batch(&spec, input, outputs, 1, 0);
    let sum = |v: &[f32]| v.iter().map(|&a| f64::from(a)).sum::<f64>();
    Ok([sum(&x), sum(&y)])
}

/// The PyTorch side of a run: the script and spec files, the twin's description and the nets
/// whose twin matches ours.
struct TwinRun {
    python: PathBuf,
    dir: PathBuf,
    script: PathBuf,
    bench_spec: PathBuf,
    description: TwinDescription,
    twins: Vec<BenchNet>,
    mismatches: BTreeMap<&'static str, String>,
}

impl TwinRun {
    /// Write the twin script, have it describe every network and compare with ours.
    fn prepare(args: &Args, nets: &[BenchNet], python: &Path) -> anyhow::Result<TwinRun> {
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        let dir = std::env::temp_dir().join(format!("parallax-torch-twin-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let prepared = (|| {
            let script = dir.join("torch_twin.py");
            std::fs::write(&script, TORCH_TWIN_PY)
                .with_context(|| format!("cannot write {}", script.display()))?;
            let spec_of = |chosen: &[BenchNet], file: &str| -> anyhow::Result<PathBuf> {
                let spec = TwinSpec {
                    batch: args.batch,
                    warmup: args.warmup,
                    iters: args.iters.max(1),
                    threads,
                    nets: chosen
                        .iter()
                        .map(|&(name, input, outputs)| {
                            Ok(TwinNet {
                                name,
                                input,
                                outputs,
                                model: ModelSpec::preset(name)?,
                            })
                        })
                        .collect::<anyhow::Result<_>>()?,
                };
                let path = dir.join(file);
                std::fs::write(&path, serde_json::to_string(&spec)?)
                    .with_context(|| format!("cannot write {}", path.display()))?;
                Ok(path)
            };
            // The twin's layers and data against ours: no ratio for a net that differs.
            let description: TwinDescription = run_twin(
                python,
                &script,
                &spec_of(nets, "describe.json")?,
                "--describe",
            )?;
            let mut mismatches = BTreeMap::new();
            for &(name, input, outputs) in nets {
                let why = match description.nets.get(name) {
                    None => Some("the twin did not describe it".to_string()),
                    Some(theirs) => {
                        compare_twin(&OurDescription::of(name, input, outputs)?, theirs)
                    }
                };
                if let Some(why) = why {
                    mismatches.insert(name, why);
                }
            }
            let twins: Vec<BenchNet> = nets
                .iter()
                .copied()
                .filter(|(n, _, _)| !mismatches.contains_key(n))
                .collect();
            let bench_spec = spec_of(&twins, "bench.json")?;
            Ok(TwinRun {
                python: python.to_path_buf(),
                dir: dir.clone(),
                script,
                bench_spec,
                description,
                twins,
                mismatches,
            })
        })();
        if prepared.is_err() {
            let _ = std::fs::remove_dir_all(&dir);
        }
        prepared
    }
}

/// Peak resident memory figures for the table's notes.
struct Peaks {
    /// Our process, over every network, MiB.
    process: Option<f64>,
    /// Whether each network's figure is its own (the peak restarted before it).
    per_net: bool,
    /// The twin's process, MiB.
    torch: Option<f64>,
}

fn table(
    rows: &[(&str, Row)],
    cpu: &Cpu,
    twin: Option<&TwinDescription>,
    args: &Args,
    peaks: Peaks,
) -> String {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let torch = twin
        .map(|d| format!(", PyTorch {} {} threads", d.torch_version, d.threads))
        .unwrap_or_default();
    let mut s = format!(
        "CPU: {} ({}); parallax {threads} threads{torch}; batch {}, {} timed steps, best of {} \
         round(s) (range), samples/s{}\n\n",
        cpu.model,
        cpu.vector_width,
        args.batch,
        args.iters.max(1),
        args.rounds.max(1),
        if args.no_fold {
            "; inference with batch norm not folded (--no-fold)"
        } else {
            ""
        }
    );
    let w = 20;
    let ratio = |r: Option<f64>| match r {
        Some(x) => format!("{x:.2}×"),
        None => "—".into(),
    };
    let figure = |f: Option<Figure>| f.map(|f| f.text()).unwrap_or_else(|| "—".into());
    s += &format!(
        "{:<9} {:<9} {:>8} {:>w$}",
        "net", "input", "params", "train"
    );
    if twin.is_some() {
        s += &format!(" {:>w$} {:>6}", "PyTorch", "ratio");
    }
    s += &format!(" {:>w$}", "inference");
    if twin.is_some() {
        s += &format!(" {:>w$} {:>6}", "PyTorch", "ratio");
    }
    s += &format!(" {:>8}\n", "RSS MiB");
    for (name, r) in rows {
        let [c, h, wd] = r.input;
        s += &format!(
            "{name:<9} {:<9} {:>8} {:>w$}",
            format!("{c}×{h}×{wd}"),
            r.params,
            r.parallax_train.text()
        );
        if twin.is_some() {
            s += &format!(
                " {:>w$} {:>6}",
                figure(r.pytorch_train),
                ratio(r.train_ratio)
            );
        }
        s += &format!(" {:>w$}", r.parallax_infer.text());
        if twin.is_some() {
            s += &format!(
                " {:>w$} {:>6}",
                figure(r.pytorch_infer),
                ratio(r.infer_ratio)
            );
        }
        let rss = r
            .peak_rss_mib
            .map(|m| format!("{m:.0}"))
            .unwrap_or("—".into());
        s += &format!(" {rss:>8}\n");
        if let Some(m) = &r.mismatch {
            s += &format!("          no ratio: {m}\n");
        }
    }
    let mib = |m: Option<f64>| m.map(|m| format!("{m:.0} MiB")).unwrap_or("unknown".into());
    s += &format!(
        "\npeak RSS of parallax (VmHWM): {}{}",
        mib(peaks.process),
        if peaks.per_net {
            ", per network the peak while it ran (restarted before it; the smallest over the \
             rounds; includes memory kept from networks measured before it)"
        } else {
            ", per network the process's peak so far (the peak could not be restarted)"
        }
    );
    if twin.is_some() {
        s += &format!("; of the PyTorch twin process: {}", mib(peaks.torch));
    }
    s += "\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twin_with_other_layers_gets_no_ratio() {
        let ours = OurDescription::of("thesis-a", [1, 48, 128], 1).unwrap();
        let theirs = |layers: Vec<LayerParams>, data_fingerprint, correlation_fingerprint| {
            TwinNetDescription {
                layers,
                data_fingerprint,
                correlation_fingerprint,
            }
        };
        let print = ours.data_fingerprint;
        let same = theirs(ours.layers.clone(), print, None);
        assert!(compare_twin(&ours, &same).is_none());
        let mut layers = ours.layers.clone();
        layers[1].params -= 64; // a convolution without bias
        let why = compare_twin(&ours, &theirs(layers, print, None)).unwrap();
        assert!(
            why.contains("76609 parameters in 3 layers vs our 76673 in 3"),
            "{why}"
        );
        let shifted = theirs(ours.layers.clone(), [print[0] + 1.0, print[1]], None);
        assert!(
            compare_twin(&ours, &shifted)
                .unwrap()
                .contains("data differs")
        );
    }

    #[test]
    fn the_default_network_is_measured_with_its_correlation_checked() {
        // --all measures what `train` trains by default, at the input `train` gives it.
        let nets = bench_nets(true);
        let default_net = ("stereo", [2, 96, 128], 1);
        assert_eq!(
            nets,
            vec![
                ("thesis-a", [1, 48, 128], 1),
                ("thesis-b", [3, 48, 128], 3),
                default_net,
                ("parallax", [2, 48, 64], 1)
            ]
        );
        assert!(!bench_nets(false).contains(&default_net));
        let (name, input, outputs) = default_net;
        let ours = OurDescription::of(name, input, outputs).unwrap();
        let corr = ours.correlation_fingerprint.unwrap();
        let t = |c: Option<f64>| TwinNetDescription {
            layers: ours.layers.clone(),
            data_fingerprint: ours.data_fingerprint,
            correlation_fingerprint: c,
        };
        assert!(compare_twin(&ours, &t(Some(corr * (1.0 + 1e-6)))).is_none());
        let why = compare_twin(&ours, &t(Some(corr * 1.01))).unwrap();
        assert!(why.contains("correlation differs"), "{why}");
        assert!(compare_twin(&ours, &t(None)).is_some());
    }
}
