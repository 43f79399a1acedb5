//! The run directory: created fresh under `--runs-dir`, never reused, and
//! the files copied into it.

use std::path::{Path, PathBuf};

use common::cli::fatal;

/// `base/name`, which must not exist yet.
pub fn make_named_run_dir(base: &Path, name: &str) -> PathBuf {
    let dir = base.join(name);
    if dir.exists() {
        fatal(
            "launcher",
            format!("run directory {} exists already", dir.display()),
        );
    }
    if let Err(e) = std::fs::create_dir_all(&dir) {
        fatal(
            "launcher",
            format!("cannot create run directory {}: {e}", dir.display()),
        );
    }
    dir
}

pub fn make_run_dir(base: &Path, stamp: &str) -> PathBuf {
    for i in 0..100 {
        let dir = if i == 0 {
            base.join(stamp)
        } else {
            base.join(format!("{stamp}-{i}"))
        };
        if dir.exists() {
            continue;
        }
        match std::fs::create_dir_all(&dir) {
            Ok(()) => return dir,
            Err(e) => fatal(
                "launcher",
                format!("cannot create run directory {}: {e}", dir.display()),
            ),
        }
    }
    fatal(
        "launcher",
        format!("no free run directory name under {}", base.display()),
    )
}

pub fn copy_or_die(from: &Path, to: &Path) {
    if let Err(e) = std::fs::copy(from, to) {
        fatal(
            "launcher",
            format!("cannot copy {} to {}: {e}", from.display(), to.display()),
        );
    }
}
