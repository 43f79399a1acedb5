//! What every cavs binary shares on its command line, and its log setup.

use std::path::PathBuf;

use tracing_subscriber::EnvFilter;

/// Options every service takes.
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    /// Namespace prefixed to every topic, so several pipelines can run at once.
    #[arg(long, default_value = "cavs", env = "CAVS_NS")]
    pub ns: String,
    /// Scenario file (TOML, see config/conrod.toml).
    #[arg(long, default_value = "config/conrod.toml", env = "CAVS_SCENARIO")]
    pub scenario: PathBuf,
}

/// Logs to stderr with the process name; the level comes from `CAVS_LOG`
/// (e.g. `debug`, `joint_server=trace`), `info` by default.
pub fn init_logging() {
    let filter = EnvFilter::try_from_env("CAVS_LOG").unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}

/// Prints one line on stderr and exits with code 1 (runtime failure; config
/// errors use [`ConfigError::exit`](crate::config::ConfigError::exit), code 2).
pub fn fatal(process: &str, message: impl core::fmt::Display) -> ! {
    eprintln!("{process}: error: {message}");
    std::process::exit(1)
}
