//! `report <RUN_DIR>`: writes the run's plots (PNG + SVG) and `index.html`
//! into the run directory.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;

/// Plots and an HTML page for a cavs run directory.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run directory holding record.cavsrec (and scenario.toml,
    /// reference_features.toml, summary.json when present).
    run_dir: PathBuf,
    /// Print nothing on success.
    #[arg(short, long)]
    quiet: bool,
}

fn main() -> ExitCode {
    // clap exits with 2 on bad arguments and 0 on --help.
    let args = Args::parse();
    let start = Instant::now();
    match report::report_run_dir(&args.run_dir) {
        Ok(files) => {
            if !args.quiet {
                println!(
                    "report: {} files in {:.2} s, open {}",
                    files.len(),
                    start.elapsed().as_secs_f64(),
                    args.run_dir.join(report::INDEX_FILE).display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("report: {e}");
            ExitCode::from(1)
        }
    }
}
