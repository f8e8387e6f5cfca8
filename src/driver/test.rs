//! `hnnc test [paths...]`: every verify block of every `.hnn` file under the paths (folders
//! searched recursively, in name order), run and compared with its `expect`. One line per
//! block, then `N passed, N failed`; exit 0 only when every block with an `expect` met it
//! and every file checked. Files without verify blocks (modules) are skipped.

use super::EXIT_SPEC_ERRORS;
use super::verify::{RunError, VerifyArgs, run_blocks};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code: some block did not meet its expectation, or some file has errors.
pub const EXIT_MISMATCH: u8 = 1;

/// Folders deeper than this are not searched (a guard against link cycles).
const MAX_DEPTH: usize = 32;

fn collect(path: &Path, depth: usize, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if !path.is_dir() {
        out.push(path.to_path_buf());
        return Ok(());
    }
    if depth > MAX_DEPTH {
        return Ok(());
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(path)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for e in entries {
        if e.is_dir() {
            collect(&e, depth + 1, out)?;
        } else if e.extension().is_some_and(|x| x == "hnn") {
            out.push(e);
        }
    }
    Ok(())
}

/// The folder of a missing network file when the spec's only errors are network files
/// whose folder does not exist at all (peer data that is not installed, such as
/// `../shared/peers` in a plain clone): such a spec is skipped, not failed. A missing
/// file in an existing folder is an error as usual.
fn absent_data(spec: &Path) -> Option<String> {
    use crate::diag::Code;
    let checked = super::run_check(spec);
    let errors: Vec<_> = checked.diagnostics.iter().filter(|d| d.is_error()).collect();
    if errors.is_empty() || errors.iter().any(|d| d.code != Code::NetworkFile) {
        return None;
    }
    let missing: Vec<&std::path::Path> = checked
        .model
        .networks
        .iter()
        .map(|n| Path::new(&n.path))
        .filter(|p| !p.exists())
        .filter_map(|p| p.parent())
        .collect();
    if missing.is_empty() || missing.iter().any(|folder| folder.exists()) {
        return None;
    }
    missing.first().map(|f| f.display().to_string())
}

pub fn test(paths: &[PathBuf], args: &VerifyArgs) -> ExitCode {
    let default = [PathBuf::from("specs")];
    let paths = if paths.is_empty() { &default[..] } else { paths };
    let mut files = Vec::new();
    for p in paths {
        if !p.exists() {
            eprintln!("error: `{}` does not exist", p.display());
            return ExitCode::from(EXIT_SPEC_ERRORS);
        }
        if let Err(e) = collect(p, 0, &mut files) {
            eprintln!("error: cannot read `{}`: {e}", p.display());
            return ExitCode::from(EXIT_SPEC_ERRORS);
        }
    }
    let args = VerifyArgs { quiet: true, only: None, report: None, ..args.clone() };
    let (mut passed, mut failed) = (0usize, 0usize);
    for file in &files {
        let name = file.display();
        if let Some(folder) = absent_data(file) {
            println!("skip {name}: its network files are in `{folder}`, which is not present");
            continue;
        }
        match run_blocks(file, &args) {
            Err(RunError::Spec) => {
                println!("FAIL {name}: the spec has errors");
                failed += 1;
            }
            Err(RunError::Message(m)) => {
                println!("FAIL {name}: {m}");
                failed += 1;
            }
            Ok(blocks) => {
                for (plan, b) in blocks {
                    let what = format!("{name}: {}", crate::report::title(&plan));
                    let answer = crate::report::answer_text(&plan, &b);
                    let got = format!("{answer} in {:.2} s, {} cells", b.wall_s, b.stats.cells);
                    let expect = b.expect.clone().unwrap_or_default();
                    match b.met {
                        Some(true) => {
                            println!("ok   {what}: {got} (expect {expect})");
                            passed += 1;
                        }
                        Some(false) => {
                            println!("FAIL {what}: {got}, expected {expect}: {}", b.reason);
                            failed += 1;
                        }
                        None => println!("skip {what}: {got} (no expect)"),
                    }
                }
            }
        }
    }
    println!("{passed} passed, {failed} failed");
    if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(EXIT_MISMATCH) }
}
