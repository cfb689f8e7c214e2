//! Crash safety of `parallax train`: SIGKILL at many moments — before the first checkpoint,
//! while a checkpoint is being written (its temporary folder on disk), between checkpoints and
//! between the two renames that swap a checkpoint in — then `--resume`, until the run is done.
//! The final weights must be byte-identical to an uninterrupted run's, and no file under its
//! final name may ever be torn.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "../trainer/tests/common/toy_dataset.rs"]
mod toy_dataset;
use toy_dataset::make_dataset;

const BIN: &str = env!("CARGO_BIN_EXE_parallax");

mod common;
use common::{TINY_TRAINING, path_str as s};

/// Big enough that a checkpoint write takes a measurable time (≈ 2.5 MB with Adam state: a few ms).
const MODEL: &str = r#"{"layers":[{"type":"conv","filters":8,"kernel":3},{"type":"pool"},
  {"type":"conv","filters":16,"kernel":3},{"type":"pool"},{"type":"dense","units":128}]}"#;

/// `train` of 10 epochs × 4 steps (14 training pairs, batch 4), a checkpoint after every step,
/// validation every epoch.
fn spawn_train(data: &Path, out: &Path, model: &Path) -> Child {
    let mut args = vec![
        "train",
        "--data",
        s(data),
        "--out",
        s(out),
        "--quiet",
        "--workers",
        "1",
    ];
    if out.join("config.json").is_file() {
        args.push("--resume");
    } else {
        args.extend([
            "--model",
            s(model),
            "--epochs",
            "10",
            "--val-fraction",
            "0.25",
            "--checkpoint-every",
            "1",
            "--seed",
            "3",
        ]);
        args.extend(TINY_TRAINING);
    }
    Command::new(BIN)
        .args(&args)
        .env("NODEVICE_SELECT", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait for `child` to end; panics with its stderr if it failed.
fn finish(child: Child, what: &str) {
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{what} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// When to kill one attempt.
#[derive(Debug, Clone, Copy)]
enum Kill {
    /// As soon as `config.json` exists (before any checkpoint).
    AtConfig,
    /// As soon as `.checkpoint.tmp/` exists: in the middle of writing a checkpoint.
    DuringCheckpointWrite,
    /// After this many milliseconds.
    After(u64),
}

/// Poll `child` until `ready()` or it exits; then SIGKILL it. Returns whether it was killed
/// while still running.
fn kill_when(child: &mut Child, ready: impl Fn() -> bool) -> bool {
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        if ready() {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(300), "the run hangs");
        // A busy poll: the write of a small checkpoint takes about a millisecond.
        std::thread::yield_now();
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    true
}

/// Files that are only ever written whole must parse whenever they exist under their name.
fn assert_not_torn(run: &Path) {
    let json = |p: &Path| {
        if p.is_file() {
            let text = std::fs::read_to_string(p).unwrap();
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("{} is torn: {e}", p.display()));
        }
    };
    json(&run.join("config.json"));
    json(&run.join("checkpoint/progress.json"));
    if let Ok(text) = std::fs::read_to_string(run.join("metrics.jsonl")) {
        for line in text.lines() {
            serde_json::from_str::<serde_json::Value>(line)
                .unwrap_or_else(|e| panic!("metrics.jsonl is torn: {e}: {line}"));
        }
    }
    if run.join("checkpoint").is_dir() {
        for f in ["model.bpk", "optim.bpk", "progress.json"] {
            assert!(
                run.join("checkpoint").join(f).is_file(),
                "checkpoint/{f} missing"
            );
        }
    }
}

/// metrics.jsonl without the wall-clock field: the numbers a resumed run must reproduce.
fn metrics_without_time(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("elapsed_s");
            v
        })
        .collect()
}

/// The step of the checkpoint a `--resume` would load (`checkpoint/`, or `.checkpoint.old/`
/// left by a kill inside the swap), if there is one.
fn saved_step(run: &Path) -> Option<u64> {
    ["checkpoint", ".checkpoint.old"].iter().find_map(|dir| {
        let text = std::fs::read_to_string(run.join(dir).join("progress.json")).ok()?;
        let progress: serde_json::Value = serde_json::from_str(&text).ok()?;
        progress["step"].as_u64()
    })
}

#[test]
fn killed_training_resumes_to_the_weights_of_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    make_dataset(&data, 16, 0);
    let model = dir.path().join("model.json");
    std::fs::write(&model, MODEL).unwrap();

    let reference = dir.path().join("reference");
    let t = Instant::now();
    finish(
        spawn_train(&data, &reference, &model),
        "the uninterrupted run",
    );
    let full_ms = t.elapsed().as_millis() as u64;

    // Random moments from a fixed-seed generator (xorshift), spread over a whole run's time.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut random_ms = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        // A sixth of a run at most, so that the kills cannot finish it between them.
        state % (full_ms / 6).max(20)
    };
    let mut plan = vec![Kill::AtConfig];
    for _ in 0..4 {
        plan.extend([Kill::DuringCheckpointWrite, Kill::After(random_ms())]);
    }
    plan.extend([Kill::DuringCheckpointWrite, Kill::DuringCheckpointWrite]);

    let killed = dir.path().join("killed");
    // Kills that hit a running process, those of them that hit a resumed run, and those
    // that landed during a checkpoint write; the checkpoint's step after the last kill.
    let (mut kills, mut resumed_kills, mut mid_write) = (0, 0, 0);
    let mut checkpoint_step = 0;
    for (attempt, kill) in plan.iter().enumerate() {
        let resuming = killed.join("config.json").is_file();
        let mut child = spawn_train(&data, &killed, &model);
        let was_running = match *kill {
            Kill::AtConfig => kill_when(&mut child, || killed.join("config.json").is_file()),
            Kill::DuringCheckpointWrite => {
                kill_when(&mut child, || killed.join(".checkpoint.tmp").exists())
            }
            Kill::After(ms) => {
                let start = Instant::now();
                kill_when(&mut child, || start.elapsed() >= Duration::from_millis(ms))
            }
        };
        if !was_running {
            println!("attempt {attempt} ({kill:?}): the run ended before it was killed");
            continue;
        }
        kills += 1;
        if resuming {
            resumed_kills += 1;
        }
        if killed.join(".checkpoint.tmp").exists() {
            mid_write += 1;
        }
        assert_not_torn(&killed);
        // A resumed run continues from its checkpoint: the saved step never goes back.
        if let Some(step) = saved_step(&killed) {
            assert!(
                step >= checkpoint_step,
                "attempt {attempt}: the checkpoint went back from step {checkpoint_step} to {step}"
            );
            checkpoint_step = step;
        }
        assert!(
            !killed.join("model.safetensors").exists(),
            "attempt {attempt}: the run reached its last checkpoint during the kills; make it longer"
        );
        if attempt == 4
            && killed.join("checkpoint").is_dir()
            && !killed.join(".checkpoint.old").exists()
        {
            // The on-disk state of a kill between the two renames of a checkpoint swap (a
            // window of microseconds, too short to hit by polling): only `.checkpoint.old/`.
            // (When `.checkpoint.old/` already exists the kill landed inside the swap itself.)
            std::fs::rename(killed.join("checkpoint"), killed.join(".checkpoint.old")).unwrap();
        }
    }
    println!("{kills} kills, {mid_write} of them during a checkpoint write");
    assert_eq!(
        kills,
        plan.len(),
        "only {kills} of {} attempts were killed while running; make the run longer",
        plan.len()
    );
    // Every attempt but the first started with `--resume` from the state the kill left.
    assert_eq!(resumed_kills, plan.len() - 1, "kills of a resumed run");
    assert!(
        mid_write >= 2,
        "only {mid_write} of {kills} kills landed during a checkpoint write"
    );

    finish(spawn_train(&data, &killed, &model), "the final --resume");
    // model.safetensors, not model.bpk: burnpack also stores burn's parameter ids, which are
    // random per process, so two uninterrupted runs differ there too.
    assert!(
        std::fs::read(reference.join("model.safetensors")).unwrap()
            == std::fs::read(killed.join("model.safetensors")).unwrap(),
        "model.safetensors differs from the uninterrupted run's"
    );
    assert_eq!(
        metrics_without_time(&reference),
        metrics_without_time(&killed)
    );
    assert!(!killed.join(".checkpoint.tmp").exists() && !killed.join(".checkpoint.old").exists());
}
