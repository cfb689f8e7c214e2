//! The CPU trainer links no GPU stack: `dataset`'s `render` feature (generation, verify, merge)
//! is off in the trainer's dependency tree, so no wgpu, naga or `renderer` crate is built for it.

use std::process::Command;

/// The crate names of `cargo tree -p PACKAGE -e normal` (the workspace's lock file).
fn tree(package: &str) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(&cargo)
        .args(["tree", "-e", "normal", "--locked", "--prefix", "none", "-p"])
        .arg(package)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap_or_else(|e| panic!("could not run {cargo} tree: {e}"));
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

fn gpu_crates(names: &[String]) -> Vec<&String> {
    let mut gpu: Vec<&String> = names
        .iter()
        .filter(|n| n.contains("wgpu") || n.contains("naga") || *n == "renderer")
        .collect();
    gpu.sort();
    gpu.dedup();
    gpu
}

#[test]
fn the_trainer_tree_has_no_wgpu_naga_or_renderer() {
    let trainer = tree("trainer");
    // The tree was really listed: the trainer, its reader and its tensor library are in it.
    for needed in ["trainer", "dataset", "scenes", "burn"] {
        assert!(
            trainer.iter().any(|n| n == needed),
            "`{needed}` missing from the trainer's tree: {trainer:?}"
        );
    }
    assert_eq!(
        gpu_crates(&trainer),
        Vec::<&String>::new(),
        "the trainer's tree pulls the GPU stack"
    );
    // The same check sees the GPU stack where it belongs: `dataset` with its default features.
    let dataset = tree("dataset");
    let gpu = gpu_crates(&dataset);
    assert!(
        gpu.iter().any(|n| *n == "renderer") && gpu.iter().any(|n| *n == "wgpu"),
        "dataset's default tree should hold renderer and wgpu: {gpu:?}"
    );
}
