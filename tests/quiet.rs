//! A successful run on a machine without a display prints no line that says "error".
//!
//! The runs here start as a new user's shell would on a headless server: no `NODEVICE_SELECT`,
//! no `XDG_RUNTIME_DIR`, no `WAYLAND_DISPLAY` or `DISPLAY`. Mesa's device-select layer used to
//! print `error: XDG_RUNTIME_DIR is invalid or not set in the environment.` twice per Vulkan
//! start-up there, on runs that succeeded.

use std::process::{Command, Output};

/// Run parallax with the display-related environment of a headless server.
fn headless(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parallax"))
        .args(args)
        .env_remove("NODEVICE_SELECT")
        .env_remove("MESA_VK_DEVICE_SELECT")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY")
        .output()
        .expect("the parallax binary runs")
}

/// Assert success and that neither stream has a line mentioning "error" (any case).
fn assert_quiet_success(args: &[&str]) {
    let out = headless(args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "parallax {args:?} failed:\n{stdout}\n{stderr}"
    );
    let noisy: Vec<&str> = stdout
        .lines()
        .chain(stderr.lines())
        .filter(|line| line.to_lowercase().contains("error"))
        .collect();
    assert!(
        noisy.is_empty(),
        "parallax {args:?} succeeded but printed: {noisy:#?}"
    );
}

#[test]
fn render_view_is_quiet_on_both_backends() {
    let dir = tempfile::tempdir().expect("temp dir");
    for backend in ["vulkan", "gl", "auto"] {
        let out = dir.path().join(backend);
        let out = out.to_str().expect("utf-8 temp path");
        assert_quiet_success(&[
            "render-view",
            "--backend",
            backend,
            "--width",
            "64",
            "--height",
            "48",
            "--out",
            out,
        ]);
    }
}

#[test]
fn generate_is_quiet() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("ds");
    let out = out.to_str().expect("utf-8 temp path");
    assert_quiet_success(&[
        "generate", "--out", out, "--pairs", "2", "--width", "64", "--height", "48",
    ]);
}
