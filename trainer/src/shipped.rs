//! The default network, built into parallax so that `predict` answers on a fresh checkout: the
//! `runs/default` of `parallax experiment generalise` at its defaults (seed 1), its
//! `config.json` and burnpack weights kept in `trainer/default-run/` and compiled in. The files,
//! their SHA-256 and the command that regenerates them byte for byte are in
//! `trainer/default-run/README.md`.

use std::path::Path;

use burn::tensor::Device;

use crate::interval::IntervalHead;
use crate::model::Net;
use crate::pair_check::PairCheckHead;
use crate::run::{RUN_SCHEMA, RunConfig, read_model_bytes};
use crate::{Error, Result};

/// Where the shipped files live in the repository (the name errors give them).
pub const FOLDER: &str = "trainer/default-run";
/// The shipped run's configuration.
pub const CONFIG: &[u8] = include_bytes!("../default-run/config.json");
/// The shipped run's weights (burnpack).
pub const WEIGHTS: &[u8] = include_bytes!("../default-run/model.bpk");
/// The shipped run's interval head ([`crate::interval`]).
pub const INTERVAL: &[u8] = include_bytes!("../default-run/interval.json");
/// The shipped run's pair-check head ([`crate::pair_check`]).
pub const PAIR_CHECK: &[u8] = include_bytes!("../default-run/pair-check.json");

/// The shipped run's configuration, network on `device`, interval head and pair check.
pub fn load(device: &Device) -> Result<(RunConfig, Net, IntervalHead, PairCheckHead)> {
    let config_path = Path::new(FOLDER).join("config.json");
    let config: RunConfig = serde_json::from_slice(CONFIG).map_err(|e| Error::Json {
        path: config_path.clone(),
        message: e.to_string(),
    })?;
    if config.schema != RUN_SCHEMA {
        return Err(Error::Json {
            path: config_path,
            message: format!("schema {:?}, expected {RUN_SCHEMA:?}", config.schema),
        });
    }
    let net =
        config
            .setup
            .model
            .build(config.input_shape, config.setup.target.outputs(), device)?;
    let net = read_model_bytes(net, WEIGHTS.to_vec(), &Path::new(FOLDER).join("model.bpk"))?;
    let head = serde_json::from_slice(INTERVAL).map_err(|e| Error::Json {
        path: Path::new(FOLDER).join(crate::interval::FILE),
        message: e.to_string(),
    })?;
    let check = serde_json::from_slice(PAIR_CHECK).map_err(|e| Error::Json {
        path: Path::new(FOLDER).join(crate::pair_check::FILE),
        message: e.to_string(),
    })?;
    Ok((config, net, head, check))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};

    /// The SHA-256 of the shipped files, as `trainer/default-run/README.md` states them.
    fn stated(file: &str) -> String {
        let readme = include_str!("../default-run/README.md");
        let line = readme
            .lines()
            .find(|l| l.contains(&format!("`{file}`")) && l.contains("sha256"))
            .unwrap_or_else(|| panic!("README names no SHA-256 for {file}"));
        line.split('`')
            .find(|w| w.len() == 64 && w.chars().all(|c| c.is_ascii_hexdigit()))
            .unwrap_or_else(|| panic!("no 64-digit hash in {line:?}"))
            .to_string()
    }

    #[test]
    fn the_shipped_files_are_the_ones_documented() {
        let hex = |b: &[u8]| format!("{:x}", Sha256::digest(b));
        assert_eq!(hex(CONFIG), stated("config.json"));
        assert_eq!(hex(WEIGHTS), stated("model.bpk"));
        assert_eq!(hex(INTERVAL), stated("interval.json"));
        assert_eq!(hex(PAIR_CHECK), stated("pair-check.json"));
    }

    #[test]
    fn the_shipped_weights_are_the_regenerated_ones_byte_for_byte() {
        // Burnpack files carry burn's random parameter ids, so two trainings give different
        // model.bpk bytes for the same weights; the safetensors a run writes beside it hold the
        // weights alone. Written from the shipped network they must be the documented file.
        let (_, net, _, _) = load(&crate::train::infer_device()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.safetensors");
        crate::run::write_safetensors(&net, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(
            format!("{:x}", Sha256::digest(&bytes)),
            stated("model.safetensors")
        );
    }

    #[test]
    fn the_shipped_network_loads_and_is_the_default_stereo_network() {
        let (config, _net, _head, _check) = load(&crate::train::infer_device()).unwrap();
        assert_eq!(config.input_shape, [2, 96, 128]);
        let t = config.training_data.unwrap();
        assert_eq!(t.rigs, ["parallel"]);
        assert!(
            t.distance_m[0] < 1.6 && t.distance_m[1] > 8.6,
            "{:?}",
            t.distance_m
        );
    }
}
