//! Running the binary such that file permissions bind it, also as root.

use std::process::{Command, Output};

/// Whether the tests run as root (who reads files without read permission).
pub(super) fn is_root() -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(0)
        == 0
}

/// A command running `program` such that file permissions bind it: as root, under `setpriv`
/// without the capabilities that let root read and search past them (CAP_DAC_OVERRIDE,
/// CAP_DAC_READ_SEARCH); as another user, plainly.
pub(super) fn bound_by_permissions(program: &str) -> Command {
    if !is_root() {
        return Command::new(program);
    }
    let drop = "-dac_override,-dac_read_search";
    let mut command = Command::new("setpriv");
    command
        .args(["--inh-caps", drop, "--bounding-set", drop, "--"])
        .arg(program);
    command
}

/// Run `command`, failing the test with what to install when it cannot start.
pub(super) fn output_of(mut command: Command) -> Output {
    command.output().unwrap_or_else(|e| {
        panic!(
            "cannot run {:?} ({e}): this test drops root's file-permission override with \
             `setpriv`; install util-linux (`apt-get install util-linux`)",
            command.get_program()
        )
    })
}
