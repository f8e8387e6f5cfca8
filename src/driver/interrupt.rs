//! Ctrl-C during `verify` and `test`: the first stops the analysis cleanly (the running
//! blocks end UNKNOWN "interrupted", the report is still written), a second ends the
//! process at once with the shell's code for SIGINT.

use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the first Ctrl-C; the engine reads it where it reads its deadline.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Exit code of a process ended by SIGINT (128 + 2).
pub const EXIT_SIGINT: i32 = 130;

/// Installs the handler once; without one (it could not be installed) Ctrl-C ends the
/// process as usual.
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                std::process::exit(EXIT_SIGINT);
            }
            eprintln!("\ninterrupted: finishing the report (Ctrl-C again to quit at once)");
        });
    });
}

pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}
