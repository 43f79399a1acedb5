//! `--controllers`: the list checked before anything runs, each run's
//! comparison figures, and the comparison's files (the layout is in the
//! `campaign` module doc; the tables in `common::campaign::compare`).

use std::path::Path;

use common::campaign::compare::{self, COMPARISON_PLOT, ComparedRun, Comparison, Controller};
use common::campaign::{CAMPAIGN_FILE, COMPARISON_TABLE_FILE, CampaignRun};
use common::record::RunSummary;

/// The default pipeline's controller process: each controller runs as it
/// (`--replace mpc=BINARY`), with its arguments.
pub(super) const CONTROLLER_PROCESS: &str = "mpc";

const EXPECTED_LIST: &str =
    "expected a comma-separated list of controller binaries such as mpc,ibvs";

/// The controllers of `--controllers LIST`, in order: each a workspace
/// binary in `bin_dir` or a path to an executable (an entry with a `/`),
/// labelled by its file name; no label twice. Errors are one line.
pub(super) fn parse_controllers(list: &str, bin_dir: &Path) -> Result<Vec<Controller>, String> {
    if list.trim().is_empty() {
        return Err(format!(
            "--controllers `{list}`: no controller named, {EXPECTED_LIST}"
        ));
    }
    let mut out: Vec<Controller> = Vec::new();
    for (i, entry) in list.split(',').map(str::trim).enumerate() {
        if entry.is_empty() {
            return Err(format!(
                "--controllers {list}: entry {} is empty, {EXPECTED_LIST}",
                i + 1
            ));
        }
        let name = if entry.contains('/') {
            Path::new(entry)
                .file_name()
                .and_then(|n| n.to_str())
                .ok_or_else(|| {
                    format!(
                        "--controllers {list}: `{entry}` names no file, expected a path to a controller executable"
                    )
                })?
                .to_string()
        } else {
            entry.to_string()
        };
        if out.iter().any(|c| c.name == name) {
            return Err(format!(
                "--controllers {list}: controller `{name}` given twice, expected each controller once"
            ));
        }
        check_executable(list, entry, bin_dir)?;
        out.push(Controller {
            name,
            binary: entry.to_string(),
        });
    }
    Ok(out)
}

/// `entry` is an executable file: beside the launcher, or the path it is.
fn check_executable(list: &str, entry: &str, bin_dir: &Path) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    let path = crate::pipeline::executable(entry, bin_dir);
    match std::fs::metadata(&path) {
        Ok(m) if m.is_file() && m.permissions().mode() & 0o111 != 0 => Ok(()),
        Ok(m) if m.is_file() => Err(format!(
            "--controllers {list}: {} is not executable, expected a controller binary",
            path.display()
        )),
        _ if entry.contains('/') => Err(format!(
            "--controllers {list}: no such file {entry}, expected the path of a controller executable"
        )),
        _ => Err(format!(
            "--controllers {list}: no controller binary `{entry}` in {}, expected a workspace binary \
             (build it: cargo build --release -p {entry}) or a path to an executable",
            bin_dir.display()
        )),
    }
}

/// The pipeline runs its controller as `mpc`, and no `--replace mpc=...`
/// competes with the list.
pub(super) fn check_pipeline(processes: &[String], replaced: &[String]) -> Result<(), String> {
    if !processes.iter().any(|p| p == CONTROLLER_PROCESS) {
        return Err(format!(
            "--controllers: the pipeline has no process `{CONTROLLER_PROCESS}` to run each controller as, \
             expected a pipeline whose controller process is `{CONTROLLER_PROCESS}` (as config/pipeline.toml)"
        ));
    }
    if replaced.iter().any(|n| n == CONTROLLER_PROCESS) {
        return Err(format!(
            "--controllers with --replace {CONTROLLER_PROCESS}=...: both choose the controller, \
             expected only --controllers"
        ));
    }
    Ok(())
}

/// A run of `controller` with the summary's comparison figures.
pub(super) fn compared(
    controller: &Controller,
    run: CampaignRun,
    summary: Option<&RunSummary>,
) -> ComparedRun {
    ComparedRun {
        controller: controller.name.clone(),
        run,
        joint_path_length_rad: summary.and_then(|s| s.joint_path_length_rad),
        camera_path_length_m: summary.and_then(|s| s.camera_path_length_m),
        max_joint_limit_ratio: summary.and_then(|s| s.max_joint_limit_ratio),
        max_velocity_limit_ratio: summary.and_then(|s| s.max_velocity_limit_ratio),
    }
}

/// Writes `campaign.json` and `comparison.md`, draws `comparison.png`,
/// prints the worlds side by side and the verdict, and ends with the
/// comparison table. `asked`: the runs of a whole campaign. Returns the exit
/// code.
pub(super) fn finish(c: &Comparison, dir: &Path, bin_dir: &Path, asked: usize) -> i32 {
    if let Err(e) = write_files(dir, c) {
        eprintln!("run.sh campaign: {e}");
        return 1;
    }
    super::plot(bin_dir, dir, COMPARISON_PLOT);
    print!("{}", compare::runs_table(c));
    println!("campaign: {}", dir.join(COMPARISON_TABLE_FILE).display());
    let code = super::verdict(c.interrupted, c.runs.len(), asked, c.totals.passed);
    println!(
        "\ncontroller comparison: {} x {} worlds, perturbation {}, seed {}",
        c.scenario, c.worlds, c.perturbation, c.seed
    );
    print!("{}", compare::table(&c.comparison));
    code
}

fn write_files(dir: &Path, c: &Comparison) -> Result<(), String> {
    let json = dir.join(CAMPAIGN_FILE);
    let text = serde_json::to_string_pretty(c)
        .map_err(|e| format!("cannot encode the comparison: {e}"))?;
    std::fs::write(&json, text + "\n").map_err(|e| format!("{}: {e}", json.display()))?;
    let md = dir.join(COMPARISON_TABLE_FILE);
    std::fs::write(&md, compare::markdown(c)).map_err(|e| format!("{}: {e}", md.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A bin dir with executables `mpc`, `ibvs` and a plain file `notes`.
    fn bin_dir(tag: &str) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!(
            "cavs-launcher-controllers-{tag}-{}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).expect("temp dir");
        for (name, mode) in [("mpc", 0o755), ("ibvs", 0o755), ("notes", 0o644)] {
            let path = dir.join(name);
            std::fs::write(&path, "#!/bin/sh\n").expect("file");
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).expect("mode");
        }
        dir
    }

    fn one_line_error(list: &str, bin: &Path, want: &str) {
        let e = parse_controllers(list, bin).expect_err(list);
        assert!(e.contains(want) && !e.contains('\n'), "{list}: {e}");
    }

    #[test]
    fn names_and_paths_are_controllers_in_order() {
        let bin = bin_dir("ok");
        let own = bin.join("ibvs").display().to_string();
        let got = parse_controllers(&format!(" mpc , {own}"), &bin).expect("valid");
        assert_eq!(
            got,
            vec![
                Controller {
                    name: "mpc".into(),
                    binary: "mpc".into()
                },
                Controller {
                    name: "ibvs".into(),
                    binary: own
                },
            ]
        );
    }

    #[test]
    fn unknown_empty_duplicate_and_unexecutable_controllers_are_refused() {
        let bin = bin_dir("bad");
        one_line_error("mpc,pbvs", &bin, "no controller binary `pbvs` in ");
        one_line_error("mpc,pbvs", &bin, "cargo build --release -p pbvs");
        one_line_error("./nowhere/vs25d", &bin, "no such file ./nowhere/vs25d");
        one_line_error(
            "",
            &bin,
            "no controller named, expected a comma-separated list",
        );
        one_line_error(" ", &bin, "no controller named");
        one_line_error("mpc,,ibvs", &bin, "entry 2 is empty");
        one_line_error("mpc,", &bin, "entry 2 is empty");
        one_line_error("mpc,ibvs,mpc", &bin, "controller `mpc` given twice");
        let path = bin.join("mpc").display().to_string();
        one_line_error(&format!("mpc,{path}"), &bin, "controller `mpc` given twice");
        one_line_error("notes", &bin, "is not executable");
        one_line_error("mpc,/", &bin, "`/` names no file");
    }

    #[test]
    fn the_pipeline_must_run_mpc_and_not_replace_it() {
        let processes: Vec<String> = ["recorder", "camera", "mpc"].map(String::from).to_vec();
        assert_eq!(check_pipeline(&processes, &["camera".into()]), Ok(()));
        let e = check_pipeline(&processes, &["mpc".into()]).expect_err("replaced");
        assert!(e.contains("both choose the controller"), "{e}");
        let e = check_pipeline(&processes[..2], &[]).expect_err("no mpc");
        assert!(e.contains("no process `mpc`"), "{e}");
    }
}
