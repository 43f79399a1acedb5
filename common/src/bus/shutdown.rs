//! One process-wide shutdown flag set by SIGINT/SIGTERM/SIGHUP (ctrlc with the
//! `termination` feature), because iceoryx2's own handling is disabled.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

static SHUTDOWN: AtomicBool = AtomicBool::new(false);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// Installs the handler once per process; later calls return the first result.
pub fn install_shutdown_handler() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| {
            ctrlc::set_handler(|| SHUTDOWN.store(true, Ordering::SeqCst))
                .map_err(|e| format!("cannot install the signal handler: {e}"))
        })
        .clone()
}

/// True once a termination signal arrived (or [`request_shutdown`] was called).
pub fn shutdown_requested() -> bool {
    SHUTDOWN.load(Ordering::SeqCst)
}

/// Whether a termination signal arrived since the last call, clearing it:
/// for a supervisor that reacts to each Ctrl-C in turn (the campaign runner).
pub fn take_shutdown_request() -> bool {
    SHUTDOWN.swap(false, Ordering::SeqCst)
}

/// Asks every loop of this process to finish, as a signal would.
pub fn request_shutdown() {
    SHUTDOWN.store(true, Ordering::SeqCst);
}
