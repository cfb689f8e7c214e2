//! A tmpfs mounted for one test and unmounted when the guard drops (also when the test fails
//! and unwinds), so a test can make a full disk or a read-only folder on any Linux machine
//! where the tests run as root. Where mounting is impossible the test fails, saying how to
//! run it: a test that cannot do what it checks must not pass.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A tmpfs mounted at a folder; dropping it unmounts it.
pub struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    /// Mount a tmpfs with `options` (`mount -o`, e.g. `size=64k` or `ro,size=64k`) at `dir`,
    /// creating the folder. Panics with what to do when the mount is refused.
    pub fn mount(dir: &Path, options: &str) -> Self {
        std::fs::create_dir_all(dir)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
        let output = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(dir)
            .output();
        match output {
            Ok(o) if o.status.success() => Self {
                dir: dir.to_path_buf(),
            },
            Ok(o) => panic!(
                "this test mounts a tmpfs (`mount -t tmpfs -o {options}`) and the mount was \
                 refused ({}): run the tests as root, or in a container with CAP_SYS_ADMIN \
                 (`docker run --cap-add SYS_ADMIN`)",
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(e) => panic!(
                "this test mounts a tmpfs and cannot run `mount` ({e}): install util-linux \
                 (`apt-get install mount`) and run the tests as root"
            ),
        }
    }

    /// The mounted folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Change the mount's options (`mount -o remount,OPTIONS`), e.g. to give space back.
    pub fn remount(&self, options: &str) {
        let ok = Command::new("mount")
            .args(["-o", &format!("remount,{options}")])
            .arg(&self.dir)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "cannot remount {} with {options}", self.dir.display());
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let unmounted = Command::new("umount")
            .arg(&self.dir)
            .status()
            .is_ok_and(|s| s.success());
        if !unmounted {
            // Busy (a child still holds a file): detach it now, the kernel frees it when idle.
            let _ = Command::new("umount").arg("-l").arg(&self.dir).status();
        }
    }
}
