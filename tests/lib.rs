//! Support for integration tests that launch the real binaries: where they
//! are, unique namespaces, logs, and clean-up on drop.

pub mod pipeline;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A shipped file under `config/`.
pub fn config(name: &str) -> PathBuf {
    workspace().join("config").join(name)
}

/// Directory of the built binaries: `CAVS_BIN_DIR`, else the profile
/// directory this test executable was built into (`target/<profile>`).
pub fn bin_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("CAVS_BIN_DIR") {
        return PathBuf::from(dir);
    }
    let exe = std::env::current_exe().expect("current_exe");
    // target/<profile>/deps/<test>-<hash>
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf()
}

/// Path of a workspace binary, or a panic that says how to build it.
pub fn binary(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.is_file(),
        "binary {} not found: build the binaries of the same profile first (the README test command does: cargo build --release --workspace --bins)",
        path.display()
    );
    path
}

/// A namespace no other test or run uses.
pub fn unique_ns(tag: &str) -> String {
    let nanos = common::timing::now_ns();
    format!("it-{tag}-{}-{}", std::process::id(), nanos % 1_000_000_000)
}

/// A scratch directory for one test's logs and files.
pub fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(unique_ns(tag));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A child process killed on drop, with its output in a log file.
pub struct Proc {
    pub name: String,
    pub child: Child,
    pub log: PathBuf,
}

impl Proc {
    pub fn spawn(name: &str, args: &[&str], dir: &Path) -> Proc {
        let log = dir.join(format!("{name}.log"));
        let out = std::fs::File::create(&log).expect("log file");
        let err = out.try_clone().expect("log file");
        let child = Command::new(binary(name))
            .args(args)
            .current_dir(workspace())
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        Proc {
            name: name.to_string(),
            child,
            log,
        }
    }

    /// Waits for the exit, panicking after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                return status;
            }
            assert!(
                start.elapsed() < timeout,
                "{} did not exit within {timeout:?}; log:\n{}",
                self.name,
                self.log_text()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.signal(libc::SIGKILL);
            let _ = self.child.wait();
        }
    }
}

/// Runs a binary to completion and returns (exit status, stdout, stderr).
pub fn run_to_end(name: &str, args: &[&str], timeout: Duration) -> (ExitStatus, String, String) {
    let mut child = Command::new(binary(name))
        .args(args)
        .current_dir(workspace())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
    let start = Instant::now();
    while child.try_wait().expect("try_wait").is_none() {
        if start.elapsed() > timeout {
            let _ = child.kill();
            panic!("{name} {args:?} did not exit within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Writes a copy of a shipped scenario with text replacements applied.
pub fn scenario_variant(base: &str, edits: &[(&str, &str)], dir: &Path, name: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(config(base)).expect("scenario");
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` not in {base}");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write scenario");
    path
}
