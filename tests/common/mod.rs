//! Helpers shared by the end-to-end tests of the `parallax` binary.

use std::process::{Command, Output};

/// Run the binary built for these tests with `args` and collect its output.
pub fn parallax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parallax"))
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .expect("the parallax binary runs")
}
