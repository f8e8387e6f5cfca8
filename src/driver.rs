//! What each CLI command does, for `main.rs` to call: run the pipeline, print, and pick
//! the exit code. Exit codes: 0 success, 2 the spec has errors (see `docs/cli.md`).

use crate::check::{self, Checked, DiskFiles, Options};
use crate::diag::{render_json, render_terminal};
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

/// How diagnostics are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Human,
    Json,
}

/// Exit code: the spec has errors (or could not be read).
pub const EXIT_SPEC_ERRORS: u8 = 2;

fn run_check(spec: &Path) -> Checked {
    check::check_file(spec, &DiskFiles, &Options::from_env())
}

fn print_diagnostics(checked: &Checked, format: Format) {
    match format {
        Format::Json => println!("{}", render_json(&checked.sources, &checked.diagnostics)),
        Format::Human => {
            let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
            let text = render_terminal(&checked.sources, &checked.diagnostics, colour);
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(text.as_bytes());
            let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
            let warnings = checked.diagnostics.len() - errors;
            if errors > 0 {
                let _ = writeln!(
                    err,
                    "error: {errors} error(s), {warnings} warning(s); nothing was compiled"
                );
            }
        }
    }
}

/// `hnnc check SPEC`: diagnostics only.
pub fn check(spec: &Path, format: Format) -> ExitCode {
    let checked = run_check(spec);
    print_diagnostics(&checked, format);
    if checked.has_errors() {
        ExitCode::from(EXIT_SPEC_ERRORS)
    } else {
        if format == Format::Human {
            eprintln!("{}: ok", spec.display());
        }
        ExitCode::SUCCESS
    }
}

/// `hnnc plan SPEC [-o FILE]`: the reachability plan of every verify block, as JSON.
pub fn plan(spec: &Path, out: Option<&Path>, format: Format) -> ExitCode {
    let checked = run_check(spec);
    if checked.has_errors() || !checked.diagnostics.is_empty() {
        print_diagnostics(&checked, format);
    }
    if checked.has_errors() {
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    let plan = crate::plan::build(
        &checked.model,
        &checked.sources,
        &spec.display().to_string(),
    );
    let text = match serde_json::to_string_pretty(&plan) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot serialise the plan: {e}");
            return ExitCode::from(EXIT_SPEC_ERRORS);
        }
    };
    match out {
        None => println!("{text}"),
        Some(path) => {
            if let Err(e) = std::fs::write(path, text + "\n") {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                return ExitCode::from(EXIT_SPEC_ERRORS);
            }
        }
    }
    ExitCode::SUCCESS
}
