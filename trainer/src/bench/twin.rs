//! The protocol with the PyTorch twin (`trainer/benches/torch_twin.py`): the spec files it reads,
//! the description and timings it prints, and the check that its networks and data are ours
//! before any speed ratio is stated.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use super::{
    BenchNet, LayerParams, TORCH_TWIN_PY, Throughput, correlation_fingerprint, data_batch, describe,
};
use crate::model::ModelSpec;
use crate::{Error, Result};

/// How the twin times each network: the same settings as our side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TwinTiming {
    /// Batch size.
    pub batch: usize,
    /// Untimed warm-up batches.
    pub warmup: usize,
    /// Timed batches (at least one).
    pub iters: usize,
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

/// One network of a [`TwinSpec`]: the twin builds it from the same model config.
#[derive(Serialize)]
struct TwinNet<'a> {
    name: &'a str,
    input: [usize; 3],
    outputs: usize,
    model: ModelSpec,
}

/// What the twin prints with `--describe`: its versions and each network's layers and data.
#[derive(Debug, Clone, Deserialize)]
pub struct TwinDescription {
    /// `torch.__version__`.
    pub torch_version: String,
    /// The threads PyTorch runs on.
    pub threads: usize,
    /// Each network the twin built, by preset name.
    pub nets: BTreeMap<String, TwinNetDescription>,
}

/// The twin's description of one network, compared with [`OurDescription`].
#[derive(Debug, Clone, Deserialize)]
pub struct TwinNetDescription {
    /// Its parameterised layers, in PyTorch's layout.
    pub layers: Vec<LayerParams>,
    /// Sums of its first sample's inputs and targets (see [`fingerprint`]).
    pub data_fingerprint: [f64; 2],
    /// The twin's [`correlation_fingerprint`] (nets with a correlation layer).
    #[serde(default)]
    pub correlation_fingerprint: Option<f64>,
}

/// What the twin prints with `--bench`: the figures of each network it timed.
#[derive(Debug, Clone, Deserialize)]
pub struct TwinBench {
    /// Samples per second, by preset name.
    pub nets: BTreeMap<String, Throughput>,
    /// The twin process's peak RSS (`ru_maxrss`), all its nets.
    #[serde(default)]
    pub peak_rss_mib: Option<f64>,
}

/// Run `python TWIN --spec SPEC MODE` and parse the last JSON line it prints.
fn run_twin<T: for<'de> Deserialize<'de>>(
    python: &Path,
    script: &Path,
    spec: &Path,
    mode: &str,
) -> Result<T> {
    let out = Command::new(python)
        .arg(script)
        .arg("--spec")
        .arg(spec)
        .arg(mode)
        .output()
        .map_err(|e| {
            Error::Invalid(format!(
                "cannot run {}: {e} (hint: make a venv with `python3 -m venv DIR && DIR/bin/pip \
                 install torch numpy` and pass --vs-pytorch DIR/bin/python)",
                python.display()
            ))
        })?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(Error::Invalid(format!(
            "the PyTorch twin ({} {mode}) failed: {}",
            python.display(),
            stderr.trim()
        )));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or("");
    serde_json::from_str(line).map_err(|e| {
        Error::Invalid(format!(
            "the PyTorch twin ({mode}) printed no result JSON ({e}): {stdout}{stderr}"
        ))
    })
}

/// Our side of what the twin is checked against, for one network.
#[derive(Debug, Clone, PartialEq)]
pub struct OurDescription {
    /// Our parameterised layers ([`describe`]).
    pub layers: Vec<LayerParams>,
    /// Our [`fingerprint`] of the data.
    pub data_fingerprint: [f64; 2],
    /// Our [`correlation_fingerprint`].
    pub correlation_fingerprint: Option<f64>,
}

impl OurDescription {
    /// The description of a preset built for `input` and `outputs`.
    pub fn of(name: &str, input: [usize; 3], outputs: usize) -> Result<OurDescription> {
        Ok(OurDescription {
            layers: describe(name, input, outputs)?,
            data_fingerprint: fingerprint(name, input, outputs)?,
            correlation_fingerprint: correlation_fingerprint(&ModelSpec::preset(name)?),
        })
    }
}

/// Why our description and the twin's differ, if they do: `None` when the layers are equal,
/// the data fingerprints agree to 1e-9 and the correlation probes to 1e-4 (relative).
pub fn compare_twin(ours: &OurDescription, theirs: &TwinNetDescription) -> Option<String> {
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
pub fn fingerprint(name: &str, input: [usize; 3], outputs: usize) -> Result<[f64; 2]> {
    let spec = ModelSpec::preset(name)?;
    let (x, y) = data_batch(&spec, input, outputs, 1, 0);
    let sum = |v: &[f32]| v.iter().map(|&a| f64::from(a)).sum::<f64>();
    Ok([sum(&x), sum(&y)])
}

/// The threads our side and the twin run on.
fn available_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// The PyTorch side of a run: the script and spec files (in a folder of their own, removed on
/// drop), the twin's description and the nets whose twin matches ours.
#[derive(Debug)]
pub struct TwinRun {
    python: PathBuf,
    dir: PathBuf,
    script: PathBuf,
    bench_spec: PathBuf,
    /// What the twin said of itself and of every network.
    pub description: TwinDescription,
    /// The networks whose twin matches ours: the ones [`TwinRun::bench`] times.
    pub twins: Vec<BenchNet>,
    /// Why each other network's twin is not the same network (no ratio for those).
    pub mismatches: BTreeMap<&'static str, String>,
}

impl TwinRun {
    /// Write the twin script, have it describe every network and compare with ours.
    pub fn prepare(timing: TwinTiming, nets: &[BenchNet], python: &Path) -> Result<TwinRun> {
        let dir = std::env::temp_dir().join(format!("parallax-torch-twin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
        let prepared = Self::prepare_in(&dir, timing, nets, python);
        if prepared.is_err() {
            let _ = std::fs::remove_dir_all(&dir);
        }
        prepared
    }

    /// [`TwinRun::prepare`] in its folder `dir`, which the caller removes on failure.
    fn prepare_in(
        dir: &Path,
        timing: TwinTiming,
        nets: &[BenchNet],
        python: &Path,
    ) -> Result<TwinRun> {
        let script = dir.join("torch_twin.py");
        std::fs::write(&script, TORCH_TWIN_PY).map_err(Error::io(&script))?;
        // The twin's layers and data against ours: no ratio for a net that differs.
        let description: TwinDescription = run_twin(
            python,
            &script,
            &write_spec(dir, "describe.json", timing, nets)?,
            "--describe",
        )?;
        let mut mismatches = BTreeMap::new();
        for &(name, input, outputs) in nets {
            let why = match description.nets.get(name) {
                None => Some("the twin did not describe it".to_string()),
                Some(theirs) => compare_twin(&OurDescription::of(name, input, outputs)?, theirs),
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
        let bench_spec = write_spec(dir, "bench.json", timing, &twins)?;
        Ok(TwinRun {
            python: python.to_path_buf(),
            dir: dir.to_path_buf(),
            script,
            bench_spec,
            description,
            twins,
            mismatches,
        })
    }

    /// One round of the twin: every matching network timed in one PyTorch process.
    pub fn bench(&self) -> Result<TwinBench> {
        run_twin(&self.python, &self.script, &self.bench_spec, "--bench")
    }
}

impl Drop for TwinRun {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Write the spec of `chosen` for the twin as `dir/file`.
fn write_spec(dir: &Path, file: &str, timing: TwinTiming, chosen: &[BenchNet]) -> Result<PathBuf> {
    let path = dir.join(file);
    let json = serde_json::to_string(&twin_spec(timing, chosen)?).map_err(|e| Error::Json {
        path: path.clone(),
        message: e.to_string(),
    })?;
    std::fs::write(&path, json).map_err(Error::io(&path))?;
    Ok(path)
}

/// The spec of `chosen`, each with its preset's model config.
fn twin_spec(timing: TwinTiming, chosen: &[BenchNet]) -> Result<TwinSpec<'static>> {
    Ok(TwinSpec {
        batch: timing.batch,
        warmup: timing.warmup,
        iters: timing.iters.max(1),
        threads: available_threads(),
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
            .collect::<Result<_>>()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn theirs(
        layers: Vec<LayerParams>,
        data_fingerprint: [f64; 2],
        correlation_fingerprint: Option<f64>,
    ) -> TwinNetDescription {
        TwinNetDescription {
            layers,
            data_fingerprint,
            correlation_fingerprint,
        }
    }

    #[test]
    fn a_twin_with_other_layers_or_data_gets_no_ratio() {
        let ours = OurDescription::of("thesis-a", [1, 48, 128], 1).unwrap();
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
        // A twin that claims a correlation the network does not have.
        let extra = theirs(ours.layers.clone(), print, Some(1.0));
        assert!(
            compare_twin(&ours, &extra)
                .unwrap()
                .contains("correlation differs")
        );
    }

    #[test]
    fn the_correlation_probe_is_checked_to_its_tolerance() {
        let ours = OurDescription::of("stereo", [2, 96, 128], 1).unwrap();
        let corr = ours.correlation_fingerprint.unwrap();
        let t = |c: Option<f64>| theirs(ours.layers.clone(), ours.data_fingerprint, c);
        assert!(compare_twin(&ours, &t(Some(corr * (1.0 + 1e-6)))).is_none());
        let why = compare_twin(&ours, &t(Some(corr * 1.01))).unwrap();
        assert!(why.contains("correlation differs"), "{why}");
        assert!(compare_twin(&ours, &t(None)).is_some());
    }

    #[test]
    fn the_fingerprint_sums_the_first_sample() {
        let spec = ModelSpec::preset("thesis-b").unwrap();
        let (x, y) = data_batch(&spec, [3, 48, 128], 3, 1, 0);
        let [sx, sy] = fingerprint("thesis-b", [3, 48, 128], 3).unwrap();
        assert_eq!(sx, x.iter().map(|&v| f64::from(v)).sum::<f64>());
        assert_eq!(sy, y.iter().map(|&v| f64::from(v)).sum::<f64>());
        // Uniform inputs in [0, 1): the sum is near half their count.
        let n = (3 * 48 * 128) as f64;
        assert!((sx / n - 0.5).abs() < 0.01, "{sx}");
        // A batch of 20 starts with the same sample.
        let (x20, _) = data_batch(&spec, [3, 48, 128], 3, 20, 0);
        assert_eq!(&x20[..x.len()], &x[..]);
        assert!(fingerprint("no-such-net", [3, 48, 128], 3).is_err());
    }

    #[test]
    fn the_spec_carries_the_timing_and_each_model() {
        let timing = TwinTiming {
            batch: 20,
            warmup: 3,
            iters: 0,
        };
        let nets = [("thesis-a", [1, 48, 128], 1)];
        let spec = serde_json::to_value(twin_spec(timing, &nets).unwrap()).unwrap();
        assert_eq!(spec["batch"], 20);
        assert_eq!(spec["iters"], 1, "at least one timed batch");
        assert_eq!(spec["nets"][0]["name"], "thesis-a");
        assert_eq!(spec["nets"][0]["input"], serde_json::json!([1, 48, 128]));
        let model = serde_json::to_value(ModelSpec::preset("thesis-a").unwrap()).unwrap();
        assert_eq!(spec["nets"][0]["model"], model);
    }

    #[test]
    fn a_missing_python_is_an_error_with_the_hint() {
        let dir = tempfile::tempdir().unwrap();
        let python = dir.path().join("no-python");
        let err = TwinRun::prepare(
            TwinTiming {
                batch: 2,
                warmup: 0,
                iters: 1,
            },
            &[("thesis-a", [1, 48, 128], 1)],
            &python,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("pip install torch numpy"), "{err}");
        assert!(err.contains("no-python"), "{err}");
    }
}
