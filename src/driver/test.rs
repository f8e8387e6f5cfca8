//! `hnnc test [paths...]`: every verify block of every `.hnn` file under the paths (folders
//! searched recursively, in name order), run and compared with its `expect`. One line per
//! block, then `N passed, N failed` (`--format junit|json`: one document instead); exit 0
//! only when every block with an `expect` met it and every file checked. Files without
//! verify blocks (modules) are skipped.

use super::EXIT_SPEC_ERRORS;
use super::junit;
use super::verify::{Prepared, Ran, RunError, VerifyArgs, prepare, run_all, spec_files};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code: some block did not meet its expectation, or some file has errors.
pub const EXIT_MISMATCH: u8 = 1;

/// Folders deeper than this are not searched (a guard against link cycles).
const MAX_DEPTH: usize = 32;

/// `hnnc test --format`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TestFormat {
    /// A line per block on standard output, as the blocks finish.
    #[default]
    Human,
    /// JUnit XML: a testsuite per spec, a testcase per block with an `expect`.
    Junit,
    /// One JSON document (`docs/cli.md`).
    Json,
}

pub(super) fn collect(path: &Path, depth: usize, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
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

/// One spec's outcome, for every output format.
#[derive(Debug, Clone, Serialize)]
pub(super) struct FileOutcome {
    pub spec: String,
    /// `ok` (every expectation met), `fail` or `skip`.
    pub status: &'static str,
    /// Why the file failed before any block ran, or was skipped.
    pub message: Option<String>,
    pub blocks: Vec<BlockOutcome>,
}

#[derive(Debug, Clone, Serialize)]
pub(super) struct BlockOutcome {
    pub name: String,
    pub planner: String,
    pub scenario: String,
    /// As human text prints it (`SAFE`, `WINDOW [lo, hi]`, ...).
    pub answer: String,
    pub expect: Option<String>,
    pub met: Option<bool>,
    pub reason: String,
    pub wall_s: f64,
    pub cells: usize,
    /// `ok`, `fail` or `skip` (no `expect`).
    pub status: &'static str,
    #[serde(skip)]
    title: String,
}

fn outcome(spec: &str, ran: Ran) -> FileOutcome {
    let blocks: Vec<BlockOutcome> = ran
        .blocks
        .into_iter()
        .map(|(plan, b)| BlockOutcome {
            answer: crate::report::answer_text(&plan, &b),
            title: crate::report::title(&plan),
            status: match b.met {
                Some(true) => "ok",
                Some(false) => "fail",
                None => "skip",
            },
            name: b.name,
            planner: b.planner,
            scenario: b.scenario,
            expect: b.expect,
            met: b.met,
            reason: b.reason,
            wall_s: b.wall_s,
            cells: b.stats.cells,
        })
        .collect();
    let status = if blocks.iter().any(|b| b.status == "fail") { "fail" } else { "ok" };
    FileOutcome { spec: spec.to_string(), status, message: None, blocks }
}

fn print_human(o: &FileOutcome) {
    let name = &o.spec;
    if let Some(m) = &o.message {
        let word = if o.status == "skip" { "skip" } else { "FAIL" };
        println!("{word} {name}: {m}");
    }
    for b in &o.blocks {
        let what = format!("{name}: {}", b.title);
        let got = format!("{} in {:.2} s, {} cells", b.answer, b.wall_s, b.cells);
        let expect = b.expect.clone().unwrap_or_default();
        match b.met {
            Some(true) => println!("ok   {what}: {got} (expect {expect})"),
            Some(false) => println!("FAIL {what}: {got}, expected {expect}: {}", b.reason),
            None => println!("skip {what}: {got} (no expect)"),
        }
    }
}

/// Passed and failed counts: blocks that met or missed their `expect`, and files that
/// failed before running.
pub(super) fn counts(files: &[FileOutcome]) -> (usize, usize) {
    let blocks = files.iter().flat_map(|f| &f.blocks);
    let passed = blocks.clone().filter(|b| b.status == "ok").count();
    let failed = blocks.filter(|b| b.status == "fail").count()
        + files.iter().filter(|f| f.status == "fail" && f.message.is_some()).count();
    (passed, failed)
}

pub fn test(paths: &[PathBuf], args: &VerifyArgs, format: TestFormat) -> ExitCode {
    let default = [PathBuf::from("specs")];
    let paths = if paths.is_empty() { &default[..] } else { paths };
    let files = match spec_files(paths) {
        Ok(f) => f,
        Err(m) => {
            eprintln!("error: {m}");
            return ExitCode::from(EXIT_SPEC_ERRORS);
        }
    };
    let args = VerifyArgs { only: None, report: None, ..args.clone() };
    // Files that cannot run get their outcome now; the others run in parallel below.
    let mut early: Vec<Option<FileOutcome>> = Vec::new();
    let mut preps: Vec<Option<Prepared>> = Vec::new();
    for file in &files {
        let spec = super::stdio::spec_name(file);
        let stop =
            |status, m: String| Some(FileOutcome { spec: spec.clone(), status, message: Some(m), blocks: vec![] });
        let (e, p) = match absent_data(file) {
            Some(folder) => (stop("skip", format!("its network files are in `{folder}`, which is not present")), None),
            None => match prepare(file, &args) {
                Err(RunError::Spec) => (stop("fail", "the spec has errors".into()), None),
                Err(RunError::Message(m)) => (stop("fail", m), None),
                Ok(p) => (None, Some(p)),
            },
        };
        early.push(e);
        preps.push(p);
    }
    let mut outcomes: Vec<FileOutcome> = Vec::new();
    let ran = run_all(&preps, &args, |i, r| {
        let o = match (early[i].take(), r) {
            (Some(o), _) => o,
            (None, r) => outcome(&super::stdio::spec_name(&files[i]), r.unwrap_or_default()),
        };
        if format == TestFormat::Human {
            print_human(&o);
        }
        outcomes.push(o);
    });
    if let Err(m) = ran {
        eprintln!("error: {m}");
        return ExitCode::from(EXIT_SPEC_ERRORS);
    }
    let (passed, failed) = counts(&outcomes);
    match format {
        TestFormat::Human => println!("{passed} passed, {failed} failed"),
        TestFormat::Junit => print!("{}", junit::document(&outcomes)),
        TestFormat::Json => {
            let doc = serde_json::json!({
                "format": "hnnc-test", "version": 1, "passed": passed, "failed": failed, "files": outcomes,
            });
            match serde_json::to_string_pretty(&doc) {
                Ok(t) => println!("{t}"),
                Err(e) => {
                    eprintln!("error: cannot serialise the result: {e}");
                    return ExitCode::from(EXIT_SPEC_ERRORS);
                }
            }
        }
    }
    if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(EXIT_MISMATCH) }
}
