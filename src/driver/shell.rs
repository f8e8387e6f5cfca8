//! `hnnc completions SHELL` and `hnnc man`: generated from the command line's own
//! definition (clap), which `main.rs` passes in, so they never go stale.

use super::EXIT_SPEC_ERRORS;
use std::process::ExitCode;

/// The completion script of `shell` for `cmd`, on standard output.
pub fn completions(shell: clap_complete::Shell, mut cmd: clap::Command) -> ExitCode {
    let name = cmd.get_name().to_string();
    clap_complete::generate(shell, &mut cmd, name, &mut std::io::stdout());
    ExitCode::SUCCESS
}

/// The man page of `cmd` (roff), on standard output.
pub fn man(cmd: clap::Command) -> ExitCode {
    let mut out = Vec::new();
    if let Err(e) = clap_mangen::Man::new(cmd).render(&mut out) {
        eprintln!("error: cannot render the man page: {e}");
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(&out);
    ExitCode::SUCCESS
}
