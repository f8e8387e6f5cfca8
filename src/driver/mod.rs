//! What each CLI command does, for `main.rs` to call: run the pipeline, print, and pick
//! the exit code. Exit codes: 0 success, 2 the spec has errors (see `docs/cli.md`).

use crate::check::{Checked, DiskFiles};
use crate::diag::{render_json, render_terminal};
use std::io::Write;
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

/// Checks a spec; `-` reads it from standard input.
fn run_check(spec: &Path) -> Checked {
    stdio::check_spec(spec)
}

/// Prints the diagnostics: human ones on standard error; JSON on standard output, or on
/// standard error when standard output carries another document (`json_to_stderr`).
fn print_diagnostics(checked: &Checked, format: Format, json_to_stderr: bool) {
    match format {
        Format::Json if json_to_stderr => eprintln!("{}", render_json(&checked.sources, &checked.diagnostics)),
        Format::Json => println!("{}", render_json(&checked.sources, &checked.diagnostics)),
        Format::Human => {
            let text = render_terminal(&checked.sources, &checked.diagnostics, colour_stderr());
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(text.as_bytes());
            let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
            let warnings = checked.diagnostics.len() - errors;
            if errors > 0 {
                let _ = writeln!(err, "error: {errors} error(s), {warnings} warning(s); nothing was compiled");
            }
        }
    }
}

/// `hnnc check SPEC`: diagnostics only.
/// Exit code when standard output was closed by the reader (`hnnc verify x | head`), as a
/// process killed by SIGPIPE reports it.
pub const CLOSED_OUTPUT: i32 = 141;

/// Makes a closed standard output end the program quietly with [`CLOSED_OUTPUT`] instead
/// of a panic message (Rust ignores SIGPIPE, so printing to a closed pipe panics).
pub fn quiet_on_closed_output() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg =
            payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied());
        if msg.is_some_and(|m| m.starts_with("failed printing to std") && m.contains("Broken pipe")) {
            std::process::exit(CLOSED_OUTPUT);
        }
        default(info)
    }));
}

pub fn check(spec: &Path, format: Format) -> ExitCode {
    let checked = run_check(spec);
    print_diagnostics(&checked, format, false);
    if checked.has_errors() {
        ExitCode::from(EXIT_SPEC_ERRORS)
    } else {
        if format == Format::Human {
            eprintln!("{}: ok", stdio::spec_name(spec));
        }
        ExitCode::SUCCESS
    }
}

/// `hnnc plan SPEC [-o FILE]`: the reachability plan of every verify block, as JSON.
pub fn plan(spec: &Path, out: Option<&Path>, format: Format) -> ExitCode {
    let checked = run_check(spec);
    if !checked.diagnostics.is_empty() {
        // The plan is the one document on standard output.
        print_diagnostics(&checked, format, true);
    }
    if checked.has_errors() {
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    let plan = crate::plan::build(&checked.model, &checked.sources, &stdio::spec_name(spec));
    let text = match serde_json::to_string_pretty(&plan) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot serialise the plan: {e}");
            return ExitCode::from(EXIT_SPEC_ERRORS);
        }
    };
    if let Err(m) = stdio::write_document(out, &text) {
        eprintln!("error: {m}");
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    ExitCode::SUCCESS
}

/// `hnnc net FILE [--format F] [--activation A] [--eval x1,x2,...]`: a network file's
/// architecture, or (with `--eval`) its outputs at a point, one per line, in the shortest
/// form that reads back to the same `f64`.
pub fn net(file: &Path, format: Option<&str>, activation: Option<&str>, eval: Option<&str>) -> ExitCode {
    use crate::check::netfile::{self, NetFormat, ReachnnActivation};
    let fail = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(EXIT_SPEC_ERRORS)
    };
    let format = match format {
        None => netfile::format_from_path(&file.display().to_string()),
        Some("json") => NetFormat::Json,
        Some("polar") => NetFormat::Polar,
        Some("reachnn") => NetFormat::Reachnn,
        Some("onnx") => NetFormat::Onnx,
        Some(other) => return fail(format!("unknown format `{other}` (json, polar, reachnn, onnx)")),
    };
    let act = match activation.map(|a| (a, ReachnnActivation::from_word(a))) {
        None => None,
        Some((_, Some(a))) => Some(a),
        Some((a, None)) => {
            return fail(format!("unknown activation `{a}` (relu, tanh, sigmoid, linear, or e.g. relu_tanh)"));
        }
    };
    let bytes = match crate::check::Files::read(&DiskFiles, file) {
        Ok(b) => b,
        Err(e) => return fail(format!("[E0401] cannot read `{}`: {e}", file.display())),
    };
    let parsed = match netfile::read_network(&bytes, format, act) {
        Ok(n) => n,
        Err(e) => return fail(format!("[E0402] `{}`: {e}", file.display())),
    };
    let network = crate::nn::Network::from(&parsed);
    let mut out = std::io::stdout().lock();
    match eval {
        Some(list) => {
            let point: Result<Vec<f64>, _> = list.split(',').map(|s| s.trim().parse::<f64>()).collect();
            let point = match point {
                Ok(p) if p.iter().all(|v| v.is_finite()) => p,
                _ => return fail(format!("--eval takes finite numbers separated by commas, got `{list}`")),
            };
            if point.len() != network.inputs {
                return fail(format!("the network has {} inputs; --eval gave {}", network.inputs, point.len()));
            }
            for y in network.eval(&point) {
                let _ = writeln!(out, "{y:?}");
            }
        }
        None => {
            let _ = writeln!(out, "network: {} ({})", file.display(), format!("{:?}", parsed.format).to_lowercase());
            let _ = writeln!(out, "inputs: {}", network.inputs);
            let mut width = network.inputs;
            for (k, l) in network.layers.iter().enumerate() {
                let act = format!("{:?}", l.activation).to_lowercase();
                let _ = writeln!(out, "layer {}: {width} -> {}, {act}", k + 1, l.rows);
                width = l.rows;
            }
            let _ = writeln!(out, "outputs: {}", network.outputs());
            let _ = writeln!(out, "input offset: {:?}", network.input_offset);
            let _ = writeln!(out, "input scale: {:?}", network.input_scale);
            let _ = writeln!(out, "output offset: {:?}", network.output_offset);
            let _ = writeln!(out, "output scale: {:?}", network.output_scale);
            let _ = writeln!(out, "lipschitz bound (inf-norm, sound): {:?}", crate::nn::lipschitz_bound(&network));
        }
    }
    ExitCode::SUCCESS
}

/// `hnnc lsp`: the language server on stdio; exit 0 after `exit`, 1 on a protocol error.
pub fn lsp() -> ExitCode {
    match crate::lsp::run_stdio(check_options()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hnnc lsp: {e}");
            ExitCode::FAILURE
        }
    }
}

mod explain;
mod interrupt;
mod junit;
mod merge;
mod progress;
mod settings;
mod shard;
mod shell;
mod simulate;
mod stdio;
mod test;
mod verify;
pub use explain::explain;
pub use merge::{MergeArgs, merge};
pub use progress::ProgressMode;
pub use settings::{Colour, Settings, check_options, colour_stderr, configure, progress_template};
pub use shard::{MAX_SHARD_CELLS, ShardArg, default_cells, parse_cells, parse_shard};
pub use shell::{completions, man};
pub use simulate::{SimulateArgs, density_path, simulate};
pub use test::{TestFormat, test};
pub use verify::{DEFAULT_TIME_LIMIT_S, TimeLimit, VerifyArgs, file_stem, parse_time_limit, plot_path, verify};
