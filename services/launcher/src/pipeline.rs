//! The pipeline file: which processes a run starts, in which order, with
//! which arguments, and how a user swaps one for another binary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::config::{ConfigError, load_toml};
use serde::Deserialize;

/// `config/pipeline.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    pub run: RunSettings,
    /// The teach step: commands run to completion, in order, that leave
    /// `reference.png` and `reference_features.toml` in the run directory.
    #[serde(default)]
    pub teach: Vec<TeachStep>,
    #[serde(rename = "process")]
    pub processes: Vec<ProcessSpec>,
}

/// One command of the teach step.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeachStep {
    /// Step name: log file `teach-<name>.log`.
    pub name: String,
    /// Workspace binary name or a path.
    pub binary: String,
    /// Arguments, with the placeholders of [`ProcessSpec::args`].
    #[serde(default)]
    pub args: Vec<String>,
    /// This step renders the reference image: skipped when the user supplies
    /// one with `--reference`.
    #[serde(default)]
    pub renders_reference: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSettings {
    /// The run is stopped (and fails) after this long, s.
    pub timeout_s: f64,
    /// Longest wait for a process's first status heartbeat, s.
    pub ready_timeout_s: f64,
    /// Grace period between SIGTERM and SIGKILL when stopping, s.
    pub stop_grace_s: f64,
    /// Run the teach step before the processes on a plain `./run.sh`.
    #[serde(default)]
    pub teach_first: bool,
    /// Longest a teach step may take, s.
    #[serde(default = "default_teach_timeout_s")]
    pub teach_timeout_s: f64,
}

fn default_teach_timeout_s() -> f64 {
    60.0
}

/// How a process takes part in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Runs until the run ends; exiting early fails the run.
    Service,
    /// The run ends when every driver has exited with code 0.
    Driver,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// Process name: log file `<name>.log`, status topic `{ns}/status/<name>`.
    pub name: String,
    /// Workspace binary name (looked up next to the launcher) or a path.
    pub binary: String,
    /// Arguments; `{ns}`, `{scenario}`, `{run_dir}` and `{name}` are substituted.
    #[serde(default)]
    pub args: Vec<String>,
    pub role: Role,
    /// Wait for the first heartbeat on `{ns}/status/<name>` before starting
    /// the next process.
    #[serde(default)]
    pub wait_ready: bool,
    /// Stop order at the end of a run: stage 0 first, then 1, ... Each stage
    /// has exited (or was killed after the grace period) before the next is
    /// signalled. The joint server stops after the controllers so that its
    /// own safety layer brakes the arm; the recorder after it, to record the
    /// braking.
    #[serde(default)]
    pub stop_stage: u32,
    /// What the launcher does when the process exits with an error (or a
    /// service exits at all): default `on-failure` for services, `never`
    /// for drivers.
    #[serde(default)]
    pub restart: Option<RestartPolicy>,
    /// Restarts allowed in one run before its failure fails the run (default 3).
    #[serde(default)]
    pub max_restarts: Option<u32>,
    /// Wait before each restart, s (default 0.5).
    #[serde(default)]
    pub restart_backoff_s: Option<f64>,
}

/// `restart` of a `[[process]]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Its failure fails the run.
    Never,
    /// Started again (after the backoff) until `max_restarts` is spent.
    OnFailure,
    /// Started again only when it crashed: killed by a signal, or a Rust
    /// panic (exit code 101). A clean exit with an error code (a controller
    /// that stops with a stated reason) ends the run as with `never`.
    OnCrash,
}

/// Exit code of a Rust process that panicked.
const PANIC_EXIT_CODE: i32 = 101;

/// Default [`ProcessSpec::max_restarts`].
pub const DEFAULT_MAX_RESTARTS: u32 = 3;
/// Default [`ProcessSpec::restart_backoff_s`], s.
pub const DEFAULT_RESTART_BACKOFF_S: f64 = 0.5;

impl ProcessSpec {
    /// The policy in force: the file's, or the role's default.
    pub fn restart_policy(&self) -> RestartPolicy {
        self.restart.unwrap_or(match self.role {
            Role::Service => RestartPolicy::OnFailure,
            Role::Driver => RestartPolicy::Never,
        })
    }

    pub fn max_restarts(&self) -> u32 {
        match self.restart_policy() {
            RestartPolicy::Never => 0,
            RestartPolicy::OnFailure | RestartPolicy::OnCrash => {
                self.max_restarts.unwrap_or(DEFAULT_MAX_RESTARTS)
            }
        }
    }

    /// Whether an exit with `exit` is one the policy restarts after (the
    /// restarts left are counted by the caller). A service exiting at all
    /// is a failure; a driver only when it exits with an error.
    pub fn restarts_after(&self, exit: std::process::ExitStatus) -> bool {
        let failed = self.role == Role::Service || !exit.success();
        match self.restart_policy() {
            RestartPolicy::Never => false,
            RestartPolicy::OnFailure => failed,
            RestartPolicy::OnCrash => failed && exit.code().is_none_or(|c| c == PANIC_EXIT_CODE),
        }
    }

    pub fn restart_backoff(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(
            self.restart_backoff_s.unwrap_or(DEFAULT_RESTART_BACKOFF_S),
        )
    }
}

/// What the substitutions of [`ProcessSpec::args`] refer to.
pub struct RunContext<'a> {
    pub ns: &'a str,
    pub scenario: &'a Path,
    pub run_dir: &'a Path,
    /// `joint_server.cpu_affinity`: the CPU every process but the joint
    /// server is kept off.
    pub joint_server_cpu: Option<usize>,
    /// CLOCK_MONOTONIC time the run's processes start, ns: the origin of the
    /// scenario's timed events (object motion, faults), passed to every
    /// process as `CAVS_RUN_START_NS`.
    pub run_start_ns: u64,
}

impl Pipeline {
    pub fn load(file: &Path) -> Result<Pipeline, ConfigError> {
        let pipeline: Pipeline = load_toml(file)?;
        pipeline.validate(file)?;
        Ok(pipeline)
    }

    fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::new(
                    file,
                    key,
                    format!("{v} is out of range, expected a number > 0"),
                ))
            }
        };
        positive("run.timeout_s", self.run.timeout_s)?;
        positive("run.ready_timeout_s", self.run.ready_timeout_s)?;
        positive("run.stop_grace_s", self.run.stop_grace_s)?;
        positive("run.teach_timeout_s", self.run.teach_timeout_s)?;
        if self.processes.is_empty() {
            return Err(ConfigError::new(
                file,
                "process",
                "no processes, expected at least one [[process]]",
            ));
        }
        let mut seen = BTreeMap::new();
        for (i, p) in self.processes.iter().enumerate() {
            let ok = !p.name.is_empty()
                && p.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if !ok {
                return Err(ConfigError::new(
                    file,
                    &format!("process[{i}].name"),
                    format!("`{}` is invalid, expected [A-Za-z0-9_-]+", p.name),
                ));
            }
            if let Some(b) = p.restart_backoff_s
                && !(b.is_finite() && (0.0..=60.0).contains(&b))
            {
                return Err(ConfigError::new(
                    file,
                    &format!("process[{i}].restart_backoff_s"),
                    format!("{b} is out of range, expected 0 to 60 s"),
                ));
            }
            if seen.insert(p.name.clone(), i).is_some() {
                return Err(ConfigError::new(
                    file,
                    &format!("process[{i}].name"),
                    format!("`{}` appears twice, expected unique names", p.name),
                ));
            }
        }
        Ok(())
    }

    /// Applies `--replace NAME=BINARY` and `--without NAME`, refusing names the
    /// pipeline does not have (a typo must not silently run the default).
    pub fn customise(
        &mut self,
        replace: &[(String, String)],
        without: &[String],
    ) -> Result<(), String> {
        let names = self_names(&self.processes);
        for (name, binary) in replace {
            if let Some(p) = self.processes.iter_mut().find(|p| &p.name == name) {
                p.binary = binary.clone();
            } else if let Some(t) = self.teach.iter_mut().find(|t| &t.name == name) {
                t.binary = binary.clone();
            } else {
                return Err(format!(
                    "--replace {name}=...: no process `{name}` in the pipeline, expected one of {names}"
                ));
            }
        }
        for name in without {
            let before = self.processes.len();
            self.processes.retain(|p| &p.name != name);
            if self.processes.len() == before {
                return Err(format!(
                    "--without {name}: no process `{name}` in the pipeline"
                ));
            }
        }
        Ok(())
    }
}

fn self_names(processes: &[ProcessSpec]) -> String {
    processes
        .iter()
        .map(|p| p.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Arguments with the placeholders filled in.
pub fn expand_args(args: &[String], name: &str, ctx: &RunContext) -> Vec<String> {
    args.iter()
        .map(|a| {
            a.replace("{ns}", ctx.ns)
                .replace("{scenario}", &ctx.scenario.display().to_string())
                .replace("{run_dir}", &ctx.run_dir.display().to_string())
                .replace("{name}", name)
        })
        .collect()
}

/// The executable: a path if `binary` contains `/`, else the workspace
/// binary of that name beside `bin_dir`.
pub fn executable(binary: &str, bin_dir: &Path) -> PathBuf {
    if binary.contains('/') {
        PathBuf::from(binary)
    } else {
        bin_dir.join(binary)
    }
}

impl ProcessSpec {
    pub fn expanded_args(&self, ctx: &RunContext) -> Vec<String> {
        expand_args(&self.args, &self.name, ctx)
    }

    pub fn executable(&self, bin_dir: &Path) -> PathBuf {
        executable(&self.binary, bin_dir)
    }
}

/// Parses `NAME=BINARY`.
pub fn parse_replacement(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((name, bin)) if !name.is_empty() && !bin.is_empty() => {
            Ok((name.to_string(), bin.to_string()))
        }
        _ => Err(format!("`{s}` is not NAME=BINARY")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pipeline() -> Pipeline {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pipeline.toml");
        Pipeline::load(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn shipped_pipeline_has_a_joint_server_and_a_driver() {
        let p = pipeline();
        assert!(
            p.processes
                .iter()
                .any(|p| p.name == "joint-server" && p.stop_stage > 0)
        );
        assert!(p.processes.iter().any(|p| p.role == Role::Driver));
        let stage = |name: &str| {
            p.processes
                .iter()
                .find(|p| p.name == name)
                .map(|p| p.stop_stage)
        };
        assert!(
            stage("recorder") > stage("joint-server"),
            "the recorder records the braking"
        );
    }

    #[test]
    fn restart_policies_default_by_role_and_spare_the_arm() {
        let p = pipeline();
        let spec = |name: &str| {
            p.processes
                .iter()
                .find(|p| p.name == name)
                .unwrap_or_else(|| panic!("{name}"))
        };
        assert_eq!(spec("tracker").restart_policy(), RestartPolicy::OnFailure);
        assert_eq!(spec("tracker").max_restarts(), DEFAULT_MAX_RESTARTS);
        // The controller, a driver, is restarted when it crashes, but a
        // stop with a stated reason (exit 1) ends the run.
        let mpc = spec("mpc");
        assert_eq!(mpc.restart_policy(), RestartPolicy::OnCrash);
        assert_eq!(mpc.max_restarts(), DEFAULT_MAX_RESTARTS);
        use std::os::unix::process::ExitStatusExt;
        use std::process::ExitStatus;
        let (killed, panicked) = (ExitStatus::from_raw(9), ExitStatus::from_raw(101 << 8));
        let (stopped, done) = (ExitStatus::from_raw(1 << 8), ExitStatus::from_raw(0));
        assert!(mpc.restarts_after(killed) && mpc.restarts_after(panicked));
        assert!(!mpc.restarts_after(stopped) && !mpc.restarts_after(done));
        // A driver without a policy is never restarted.
        let mut driver = mpc.clone();
        driver.restart = None;
        assert_eq!(driver.restart_policy(), RestartPolicy::Never);
        assert!(!driver.restarts_after(killed));
        // The joint server resumes from the arm's last measured state.
        assert_eq!(
            spec("joint-server").restart_policy(),
            RestartPolicy::OnFailure
        );
        assert!(
            spec("joint-server").restarts_after(done),
            "a service exiting at all fails"
        );
        // A restarted recorder continues its record.
        assert_eq!(spec("recorder").restart_policy(), RestartPolicy::OnFailure);
    }

    #[test]
    fn placeholders_are_substituted() {
        let p = pipeline();
        let ctx = RunContext {
            ns: "n1",
            scenario: Path::new("s.toml"),
            run_dir: Path::new("runs/x"),
            joint_server_cpu: None,
            run_start_ns: 0,
        };
        let args = p.processes[0].expanded_args(&ctx);
        assert!(args.iter().any(|a| a == "n1"), "{args:?}");
        assert!(args.iter().all(|a| !a.contains('{')), "{args:?}");
    }

    #[test]
    fn replacing_an_unknown_process_is_an_error() {
        let mut p = pipeline();
        assert!(p.customise(&[("nope".into(), "x".into())], &[]).is_err());
        p.customise(&[("mpc".into(), "/bin/true".into())], &[])
            .expect("mpc exists");
        let mpc = p.processes.iter().find(|p| p.name == "mpc").expect("mpc");
        assert_eq!(
            mpc.executable(Path::new("/bin")),
            PathBuf::from("/bin/true")
        );
        assert!(parse_replacement("a=b").is_ok() && parse_replacement("ab").is_err());
    }
}
