//! `parallax bench train`: training and inference samples/s of the thesis networks (and with
//! `--all` the default network), batch 20; with `--vs-pytorch PYTHON` side by side with their
//! PyTorch twin in the same run, the only way this project states a speed ratio.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;
use serde::{Deserialize, Serialize};
use trainer::bench::{LayerParams, TORCH_TWIN_PY, Throughput, data_batch, describe, measure};
use trainer::model::ModelSpec;

/// Arguments of `parallax bench train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON: {"thesis-a": {"train_samples_per_s": .., "infer_samples_per_s": ..}, ...}
    /// (with --vs-pytorch: both sides, the ratios and the CPU, see docs/training.md).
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
    /// Also measure the default `parallax` network (2×48×64 input).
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
}

/// One benchmarked network: preset, input `[c, h, w]`, outputs.
type BenchNet = (&'static str, [usize; 3], usize);

/// The networks measured: the thesis's two, and with `all` the default one.
fn bench_nets(all: bool) -> Vec<BenchNet> {
    let mut nets = vec![("thesis-a", [1, 48, 128], 1), ("thesis-b", [3, 48, 128], 3)];
    if all {
        nets.push(("parallax", [2, 48, 64], 1));
    }
    nets
}

/// Run the benchmark.
pub fn run(args: Args) -> anyhow::Result<()> {
    let nets = bench_nets(args.all);
    if let Some(python) = &args.vs_pytorch {
        return vs_pytorch(&args, &nets, python);
    }
    let mut results: BTreeMap<String, Throughput> = BTreeMap::new();
    for (name, input, outputs) in nets {
        let t = measure_ours(&args, name, input, outputs)?;
        if !args.json {
            println!(
                "{name:<9} input {}×{}×{}  batch {}: train {:7.1} samples/s   inference {:7.1} samples/s",
                input[0],
                input[1],
                input[2],
                args.batch,
                t.train_samples_per_s,
                t.infer_samples_per_s
            );
        }
        results.insert(name.to_string(), t);
    }
    if args.json {
        println!("{}", serde_json::to_string(&results)?);
    }
    Ok(())
}

fn measure_ours(
    args: &Args,
    name: &str,
    input: [usize; 3],
    outputs: usize,
) -> anyhow::Result<Throughput> {
    Ok(measure(
        name,
        input,
        outputs,
        args.batch,
        args.warmup,
        args.iters.max(1),
    )?)
}

/// The CPU: model name and the widest vector instructions its flags announce.
#[derive(Debug, Clone, Serialize)]
pub struct Cpu {
    /// `model name` of /proc/cpuinfo.
    pub model: String,
    /// "AVX-512" (avx512f), "AVX2", "no AVX2" or "unknown" (no /proc/cpuinfo).
    pub vector_width: String,
}

/// Read /proc/cpuinfo (first processor).
pub fn cpu() -> Cpu {
    let Ok(text) = std::fs::read_to_string("/proc/cpuinfo") else {
        return Cpu {
            model: "unknown".into(),
            vector_width: "unknown".into(),
        };
    };
    cpu_from_cpuinfo(&text)
}

/// [`cpu`] from the text of /proc/cpuinfo.
pub fn cpu_from_cpuinfo(text: &str) -> Cpu {
    let field = |name: &str| {
        text.lines()
            .find(|l| l.split(':').next().map(str::trim) == Some(name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name").unwrap_or_else(|| "unknown".into());
    let vector_width = match field("flags") {
        None => "unknown",
        Some(flags) => {
            let has = |f: &str| flags.split_whitespace().any(|x| x == f);
            if has("avx512f") {
                "AVX-512"
            } else if has("avx2") {
                "AVX2"
            } else {
                "no AVX2"
            }
        }
    };
    Cpu {
        model,
        vector_width: vector_width.into(),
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
}

#[derive(Deserialize)]
struct TwinBench {
    nets: BTreeMap<String, Throughput>,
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
}

/// One network's side-by-side result.
#[derive(Debug, Clone, Serialize)]
struct Row {
    params: usize,
    parallax_train: Figure,
    parallax_infer: Figure,
    pytorch_train: Option<Figure>,
    pytorch_infer: Option<Figure>,
    /// parallax ÷ PyTorch of the best figures (absent when the twin differs).
    train_ratio: Option<f64>,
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

/// Why our description and the twin's differ, if they do.
fn compare_twin(
    ours: &[LayerParams],
    theirs: &TwinNetDescription,
    fingerprint: [f64; 2],
) -> Option<String> {
    if ours != theirs.layers.as_slice() {
        let sum = |l: &[LayerParams]| l.iter().map(|p| p.params).sum::<usize>();
        return Some(format!(
            "the twin's layers differ from ours ({} parameters in {} layers vs our {} in {}): \
             ours {:?}, the twin's {:?}",
            sum(&theirs.layers),
            theirs.layers.len(),
            sum(ours),
            ours.len(),
            ours,
            theirs.layers
        ));
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
    if !(close(fingerprint[0], theirs.data_fingerprint[0])
        && close(fingerprint[1], theirs.data_fingerprint[1]))
    {
        return Some(format!(
            "the twin's data differs from ours (first sample sums {:?} vs our {fingerprint:?})",
            theirs.data_fingerprint
        ));
    }
    None
}

/// Sums of the first sample's inputs and targets (what the twin reports as its fingerprint).
fn fingerprint(name: &str, input: [usize; 3], outputs: usize) -> anyhow::Result<[f64; 2]> {
    let spec = ModelSpec::preset(name)?;
    let (x, y) = data_batch(&spec, input, outputs, 1, 0);
    let sum = |v: &[f32]| v.iter().map(|&a| f64::from(a)).sum::<f64>();
    Ok([sum(&x), sum(&y)])
}

fn vs_pytorch(args: &Args, nets: &[BenchNet], python: &Path) -> anyhow::Result<()> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let dir = std::env::temp_dir().join(format!("parallax-torch-twin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = (|| {
        let script = dir.join("torch_twin.py");
        std::fs::write(&script, TORCH_TWIN_PY)
            .with_context(|| format!("cannot write {}", script.display()))?;
        let spec_of = |chosen: &[BenchNet]| -> anyhow::Result<PathBuf> {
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
            let path = dir.join("spec.json");
            std::fs::write(&path, serde_json::to_string(&spec)?)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(path)
        };
        // 1. The twin's layers and data against ours: no ratio for a net that differs.
        let description: TwinDescription =
            run_twin(python, &script, &spec_of(nets)?, "--describe")?;
        let mut mismatches: BTreeMap<&str, String> = BTreeMap::new();
        let mut params: BTreeMap<&str, usize> = BTreeMap::new();
        for &(name, input, outputs) in nets {
            let ours = describe(name, input, outputs)?;
            params.insert(name, ours.iter().map(|l| l.params).sum());
            let why = match description.nets.get(name) {
                None => Some("the twin did not describe it".to_string()),
                Some(theirs) => compare_twin(&ours, theirs, fingerprint(name, input, outputs)?),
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
        let twin_spec = spec_of(&twins)?;
        // 2. Rounds: ours, then the twin's, so both sides see the same machine state.
        let mut ours: BTreeMap<&str, Vec<Throughput>> = BTreeMap::new();
        let mut theirs: BTreeMap<String, Vec<Throughput>> = BTreeMap::new();
        for round in 0..args.rounds.max(1) {
            for &(name, input, outputs) in nets {
                eprintln!("round {}: parallax {name}", round + 1);
                ours.entry(name)
                    .or_default()
                    .push(measure_ours(args, name, input, outputs)?);
            }
            if !twins.is_empty() {
                eprintln!("round {}: PyTorch twin", round + 1);
                let bench: TwinBench = run_twin(python, &script, &twin_spec, "--bench")?;
                for (name, t) in bench.nets {
                    theirs.entry(name).or_default().push(t);
                }
            }
        }
        let mut rows: BTreeMap<&str, Row> = BTreeMap::new();
        for &(name, _, _) in nets {
            let figure = |v: &[Throughput], f: fn(&Throughput) -> f64| {
                Figure::of(&v.iter().map(f).collect::<Vec<_>>())
            };
            let train = |t: &Throughput| t.train_samples_per_s;
            let infer = |t: &Throughput| t.infer_samples_per_s;
            let mine = &ours[name];
            let twin = theirs.get(name).filter(|v| !v.is_empty());
            let (pt, pi) = match twin {
                Some(v) => (Some(figure(v, train)), Some(figure(v, infer))),
                None => (None, None),
            };
            let (ot, oi) = (figure(mine, train), figure(mine, infer));
            rows.insert(
                name,
                Row {
                    params: params[name],
                    parallax_train: ot,
                    parallax_infer: oi,
                    train_ratio: pt.map(|p| ot.best / p.best),
                    infer_ratio: pi.map(|p| oi.best / p.best),
                    pytorch_train: pt,
                    pytorch_infer: pi,
                    mismatch: mismatches.get(name).cloned(),
                },
            );
        }
        let cpu = cpu();
        let table = table(&rows, &cpu, &description, args);
        if args.json {
            eprint!("{table}");
            println!(
                "{}",
                serde_json::json!({
                    "cpu": cpu, "threads": threads, "torch_version": description.torch_version,
                    "torch_threads": description.threads, "batch": args.batch,
                    "iters": args.iters.max(1), "rounds": args.rounds.max(1), "nets": rows,
                })
            );
        } else {
            print!("{table}");
        }
        if !mismatches.is_empty() {
            let list: Vec<String> = mismatches
                .iter()
                .map(|(n, w)| format!("{n}: {w}"))
                .collect();
            anyhow::bail!(
                "no ratio stated where the twin is not the same network: {}",
                list.join("; ")
            );
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn table(rows: &BTreeMap<&str, Row>, cpu: &Cpu, d: &TwinDescription, args: &Args) -> String {
    let mut s = format!(
        "CPU: {} ({}); parallax {} threads, PyTorch {} {} threads; batch {}, {} timed steps, \
         best of {} round(s), samples/s\n\n",
        cpu.model,
        cpu.vector_width,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        d.torch_version,
        d.threads,
        args.batch,
        args.iters.max(1),
        args.rounds.max(1)
    );
    s += &format!(
        "{:<9} {:>9} {:>10} {:>10} {:>7} {:>10} {:>10} {:>7}\n",
        "net", "params", "train", "PyTorch", "ratio", "inference", "PyTorch", "ratio"
    );
    let f = |v: Option<f64>, digits: usize| match v {
        Some(x) => format!("{x:.digits$}"),
        None => "—".into(),
    };
    for (name, r) in rows {
        s += &format!(
            "{name:<9} {:>9} {:>10.1} {:>10} {:>7} {:>10.1} {:>10} {:>7}\n",
            r.params,
            r.parallax_train.best,
            f(r.pytorch_train.map(|p| p.best), 1),
            f(r.train_ratio, 2).to_string() + if r.train_ratio.is_some() { "×" } else { "" },
            r.parallax_infer.best,
            f(r.pytorch_infer.map(|p| p.best), 1),
            f(r.infer_ratio, 2).to_string() + if r.infer_ratio.is_some() { "×" } else { "" },
        );
        if let Some(m) = &r.mismatch {
            s += &format!("          no ratio: {m}\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_width_from_cpuinfo_flags() {
        let info = |flags: &str| {
            format!(
                "processor\t: 0\nmodel name\t: Test CPU\nflags\t\t: fpu sse2 {flags}\n\nprocessor\t: 1\n"
            )
        };
        let c = cpu_from_cpuinfo(&info("avx avx2 avx512f avx512bw"));
        assert_eq!(
            (c.model.as_str(), c.vector_width.as_str()),
            ("Test CPU", "AVX-512")
        );
        assert_eq!(cpu_from_cpuinfo(&info("avx avx2 fma")).vector_width, "AVX2");
        assert_eq!(cpu_from_cpuinfo(&info("avx")).vector_width, "no AVX2");
        assert_eq!(cpu_from_cpuinfo("").vector_width, "unknown");
    }

    #[test]
    fn a_twin_with_other_layers_gets_no_ratio() {
        let ours = describe("thesis-a", [1, 48, 128], 1).unwrap();
        let print = fingerprint("thesis-a", [1, 48, 128], 1).unwrap();
        let same = TwinNetDescription {
            layers: ours.clone(),
            data_fingerprint: print,
        };
        assert!(compare_twin(&ours, &same, print).is_none());
        let mut layers = ours.clone();
        layers[1].params -= 64; // a convolution without bias
        let other = TwinNetDescription {
            layers,
            data_fingerprint: print,
        };
        let why = compare_twin(&ours, &other, print).unwrap();
        assert!(
            why.contains("76609 parameters in 3 layers vs our 76673 in 3"),
            "{why}"
        );
        let shifted = TwinNetDescription {
            layers: ours.clone(),
            data_fingerprint: [print[0] + 1.0, print[1]],
        };
        assert!(
            compare_twin(&ours, &shifted, print)
                .unwrap()
                .contains("data differs")
        );
    }
}
