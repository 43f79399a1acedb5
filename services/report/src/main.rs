//! `report <RUN_DIR>`: writes the run's plots (PNG + SVG) and `index.html`
//! into the run directory.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;

/// Plots and an HTML page for a cavs run directory, or the plot of a
/// campaign directory (`--campaign DIR`).
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run directory holding record.cavsrec (and scenario.toml,
    /// reference_features.toml, summary.json when present).
    #[arg(required_unless_present = "campaign", conflicts_with = "campaign")]
    run_dir: Option<PathBuf>,
    /// Campaign directory holding campaign.json: writes campaign.png/.svg.
    #[arg(long, value_name = "DIR")]
    campaign: Option<PathBuf>,
    /// Recompute RUN_DIR/summary.json from the record first (keeping the
    /// launcher's process_restarts), then draw.
    #[arg(long, conflicts_with = "campaign")]
    summary: bool,
    /// Print nothing on success.
    #[arg(short, long)]
    quiet: bool,
}

fn main() -> ExitCode {
    // clap exits with 2 on bad arguments and 0 on --help.
    let args = Args::parse();
    let start = Instant::now();
    if let Some(dir) = &args.campaign {
        return match report::campaign::report_campaign_dir(dir) {
            Ok(files) => {
                if let Some(first) = files.first().filter(|_| !args.quiet) {
                    println!("report: {}", first.display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("report: {e}");
                ExitCode::from(1)
            }
        };
    }
    let Some(run_dir) = args.run_dir else {
        eprintln!("report: expected a run directory or --campaign DIR");
        return ExitCode::from(2);
    };
    if args.summary {
        match report::resummarize::rewrite_summary(&run_dir) {
            Ok(path) if !args.quiet => println!("report: wrote {}", path.display()),
            Ok(_) => {}
            Err(e) => {
                eprintln!("report: {e}");
                return ExitCode::from(1);
            }
        }
    }
    match report::report_run_dir(&run_dir) {
        Ok(files) => {
            if !args.quiet {
                println!(
                    "report: {} files in {:.2} s, open {}",
                    files.len(),
                    start.elapsed().as_secs_f64(),
                    run_dir.join(report::INDEX_FILE).display()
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
