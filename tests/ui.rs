//! The UI suite: every `tests/ui/*.hnn` spec is checked, and the diagnostics it produces
//! must be exactly the ones its annotations expect.
//!
//! An annotation is a comment on the line of the diagnostic's primary label:
//!
//! ```text
//! der x = a   // error[E0301]: 5:13 unit mismatch
//! ```
//!
//! severity and code, then line:column of the primary label's start (1-based, columns in
//! characters), then a fragment the message must contain. Several may share a line.
//! Where a comment cannot stand on that line (an unterminated block comment swallows it,
//! a generated binary file has no lines), the same annotation lines go in a sidecar
//! `NAME.expected`, where the line number is not tied to the annotation's own line.
//!
//! Files that must not be committed (invalid UTF-8, binary, over the size limit) are
//! generated at test time from [`GENERATED`]; their annotations are in sidecars.
//! Imported helper modules live in `tests/ui/modules/` and may carry annotations for
//! diagnostics whose primary label is in them.

mod common;

use common::{options, root};
use hnnc::check::model::Trigger;
use hnnc::check::{Checked, DiskFiles, check_file};
use hnnc::diag::{Code, Severity};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One expected diagnostic.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Expected {
    /// The file the primary label is in, relative to `tests/ui/`.
    file: String,
    severity: Severity,
    code: String,
    line: usize,
    column: usize,
    fragment: String,
}

/// One diagnostic a check produced.
#[derive(Debug, Clone)]
struct Produced {
    file: String,
    severity: Severity,
    code: String,
    line: usize,
    column: usize,
    message: String,
}

fn severity_word(s: Severity) -> &'static str {
    match s {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// `file: error[E0101]: 5:13 text`, the annotation form, for both sides of a comparison.
fn annotation(
    f: &mut std::fmt::Formatter<'_>,
    file: &str,
    severity: Severity,
    code: &str,
    line: usize,
    column: usize,
    text: &str,
) -> std::fmt::Result {
    write!(f, "{file}: {}[{code}]: {line}:{column} {text}", severity_word(severity))
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        annotation(f, &self.file, self.severity, &self.code, self.line, self.column, &self.fragment)
    }
}

impl std::fmt::Display for Produced {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        annotation(f, &self.file, self.severity, &self.code, self.line, self.column, &self.message)
    }
}

fn ui_dir() -> PathBuf {
    root().join("tests/ui")
}

/// Specs that cannot be committed as files: generated into a temporary folder.
/// Each has a sidecar `tests/ui/NAME.expected`.
type Generator = fn() -> Vec<u8>;

const GENERATED: &[(&str, Generator)] =
    &[("E0001_invalid_utf8", invalid_utf8), ("E0002_file_too_large", too_large), ("E0003_binary_file", binary_utf16)];

/// A spec saved in Latin-1: the `µ` of a comment is the single byte 0xB5.
fn invalid_utf8() -> Vec<u8> {
    let mut bytes = b"system Cart {\n    state x: m      // position in ".to_vec();
    bytes.push(0xB5);
    bytes.extend_from_slice(b"m\n    state v: m/s\n    input a: m/s^2 in [-1, 1]\n");
    bytes.extend_from_slice(b"    der x = v\n    der v = a\n}\n");
    bytes
}

/// A spec padded past the 8 MiB source limit by a long generated comment.
fn too_large() -> Vec<u8> {
    let mut text = String::from("// generated weights, pasted into the spec by mistake\n");
    let line = "// 0.125, -0.5, 0.25, 0.0625, -0.03125, 0.5, -0.25, 0.125, 0.75, -0.375\n";
    while text.len() <= hnnc::syntax::MAX_SOURCE_BYTES {
        text.push_str(line);
    }
    text.push_str("system Cart { state x; der x = 0 }\n");
    text.into_bytes()
}

/// A spec saved as UTF-16 (little-endian, with a byte-order mark): every other byte is NUL.
fn binary_utf16() -> Vec<u8> {
    let text = "system Cart {\n    state x: m\n    der x = 1\n}\n";
    let mut bytes = vec![0xFF, 0xFE];
    for unit in text.encode_utf16() {
        bytes.extend_from_slice(&unit.to_le_bytes());
    }
    bytes
}

/// Parses the annotations in `text`. `inline` ties each annotation to its own line.
fn annotations(file: &str, text: &str, inline: bool) -> Result<Vec<Expected>, String> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let mut rest = line;
        loop {
            let at = [rest.find("// error["), rest.find("// warning[")].into_iter().flatten().min();
            let Some(at) = at else { break };
            let ann = &rest[at + 3..];
            let next =
                [ann.find("// error["), ann.find("// warning[")].into_iter().flatten().min().unwrap_or(ann.len());
            let one = ann[..next].trim();
            rest = &ann[next..];
            let bad = || format!("{file}:{}: malformed annotation `{one}`", k + 1);
            let (sev, tail) = one.split_once('[').ok_or_else(bad)?;
            let severity = match sev {
                "error" => Severity::Error,
                "warning" => Severity::Warning,
                _ => return Err(bad()),
            };
            let (code, tail) = tail.split_once("]:").ok_or_else(bad)?;
            let tail = tail.trim_start();
            let (pos, fragment) = tail.split_once(' ').unwrap_or((tail, ""));
            let (l, c) = pos.split_once(':').ok_or_else(bad)?;
            let (line_no, column) = (l.parse::<usize>().map_err(|_| bad())?, c.parse::<usize>().map_err(|_| bad())?);
            if fragment.trim().is_empty() {
                return Err(format!("{}: the annotation needs a message fragment", bad()));
            }
            if inline && line_no != k + 1 {
                return Err(format!("{file}:{}: annotation `{one}` is for line {line_no}; put it on that line", k + 1));
            }
            out.push(Expected {
                file: file.to_string(),
                severity,
                code: code.to_string(),
                line: line_no,
                column,
                fragment: fragment.trim().to_string(),
            });
        }
    }
    Ok(out)
}

/// Every expectation of the UI file `name` (inline and sidecar).
fn expectations_of(name: &str, text: Option<&str>) -> Result<Vec<Expected>, String> {
    let file = format!("{name}.hnn");
    let mut out = match text {
        Some(t) => annotations(&file, t, true)?,
        None => Vec::new(),
    };
    let sidecar = ui_dir().join(format!("{name}.expected"));
    if let Ok(t) = std::fs::read_to_string(&sidecar) {
        out.extend(annotations(&file, &t, false)?);
    }
    Ok(out)
}

/// The path of a source relative to `tests/ui/`, or as given when outside it.
fn ui_relative(path: &str, generated: &Path) -> String {
    let p = Path::new(path);
    if let Ok(r) = p.strip_prefix(generated) {
        return r.display().to_string();
    }
    match p.strip_prefix(ui_dir()) {
        Ok(r) => r.display().to_string(),
        Err(_) => path.to_string(),
    }
}

fn produced(c: &Checked, generated: &Path) -> Vec<Produced> {
    c.diagnostics
        .iter()
        .map(|d| {
            let (file, pos) = match &d.primary {
                Some(l) => (ui_relative(c.sources.name(l.file), generated), c.sources.line_col(l.file, l.span.start)),
                None => ("<no file>".to_string(), hnnc::diag::LineCol { line: 0, column: 0 }),
            };
            Produced {
                file,
                severity: d.severity,
                code: d.code.as_str().to_string(),
                line: pos.line,
                column: pos.column,
                message: d.message.clone(),
            }
        })
        .collect()
}

/// Expectations from the helper modules a check read (annotations in imported files).
fn module_expectations(c: &Checked, root_file: &str) -> Result<Vec<Expected>, String> {
    let mut out = Vec::new();
    // Every file the check read (the source map names ids past its end `<unknown>`).
    let ids = (0..).map(hnnc::diag::FileId).take_while(|id| c.sources.name(*id) != "<unknown>");
    for id in ids {
        let name = c.sources.name(id);
        let Ok(rel) = Path::new(name).strip_prefix(ui_dir()) else {
            continue;
        };
        let rel = rel.display().to_string();
        if rel != root_file && rel.starts_with("modules/") {
            out.extend(annotations(&rel, c.sources.text(id), true)?);
        }
    }
    Ok(out)
}

/// Compares as sets; returns a report of the differences (empty when they agree).
fn compare(expected: &[Expected], produced: &[Produced]) -> String {
    let mut used = vec![false; produced.len()];
    let mut report = String::new();
    let mut wrong_message = Vec::new();
    let mut missing = Vec::new();
    for e in expected {
        let same_place = |p: &Produced| {
            p.file == e.file && p.severity == e.severity && p.code == e.code && p.line == e.line && p.column == e.column
        };
        let hit =
            produced.iter().enumerate().position(|(i, p)| !used[i] && same_place(p) && p.message.contains(&e.fragment));
        match hit {
            Some(i) => used[i] = true,
            None => match produced.iter().find(|p| same_place(p)) {
                Some(p) => wrong_message.push((e, p)),
                None => missing.push(e),
            },
        }
    }
    for e in missing {
        let _ = writeln!(report, "  - expected, not produced: {e}");
    }
    for (e, p) in wrong_message {
        let _ = writeln!(report, "  ~ message lacks `{}`: {p}\n      (annotation: {e})", e.fragment);
    }
    for (p, _) in produced.iter().zip(&used).filter(|(_, u)| !**u) {
        let _ = writeln!(report, "  + produced, not annotated: {p}");
    }
    report
}

/// One UI case: its name, and the path to check.
struct Case {
    name: String,
    path: PathBuf,
    text: Option<String>,
}

fn generated_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("hnnc-ui")
}

/// Writes the generated specs once per process; each file is written under a temporary
/// name and renamed, so a test in another process never reads half a file.
fn generated() -> &'static [(&'static str, PathBuf)] {
    static FILES: std::sync::OnceLock<Vec<(&'static str, PathBuf)>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        let dir = generated_dir();
        let _ = std::fs::create_dir_all(&dir);
        GENERATED
            .iter()
            .map(|(name, make)| {
                let path = dir.join(format!("{name}.hnn"));
                let tmp = dir.join(format!("{name}.hnn.{}", std::process::id()));
                let written = std::fs::write(&tmp, make()).and_then(|()| std::fs::rename(&tmp, &path));
                if let Err(e) = written {
                    panic!("cannot write {}: {e}", path.display());
                }
                (*name, path)
            })
            .collect()
    })
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> =
        std::fs::read_dir(ui_dir()).map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
    names.sort();
    for p in names {
        if p.extension().and_then(|e| e.to_str()) != Some("hnn") {
            continue;
        }
        let Some(stem) = p.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        out.push(Case { name: stem.to_string(), text: std::fs::read_to_string(&p).ok(), path: p });
    }
    for (name, path) in generated() {
        out.push(Case { name: name.to_string(), path: path.clone(), text: None });
    }
    out
}

fn check(case: &Case) -> Checked {
    check_file(&case.path, &DiskFiles, &options())
}

#[test]
fn ui_specs_produce_exactly_their_annotated_diagnostics() {
    let cases = cases();
    assert!(cases.len() > 10, "no UI specs found in {}", ui_dir().display());
    let generated = generated_dir();
    let mut failures = String::new();
    for case in &cases {
        let file = format!("{}.hnn", case.name);
        let c = check(case);
        let expected = expectations_of(&case.name, case.text.as_deref()).and_then(|mut e| {
            e.extend(module_expectations(&c, &file)?);
            Ok(e)
        });
        let expected = match expected {
            Ok(e) => e,
            Err(msg) => {
                let _ = writeln!(failures, "tests/ui/{file}:\n  {msg}\n");
                continue;
            }
        };
        if expected.is_empty() {
            let _ = writeln!(failures, "tests/ui/{file}:\n  has no annotations\n");
            continue;
        }
        let report = compare(&expected, &produced(&c, &generated));
        if !report.is_empty() {
            let rendered = common::rendered(&c);
            let _ = writeln!(
                failures,
                "tests/ui/{file}:\n{report}\n  rendered:\n{}\n",
                rendered.lines().map(|l| format!("    | {l}")).collect::<Vec<_>>().join("\n")
            );
        }
    }
    assert!(
        failures.is_empty(),
        "UI specs disagree with their annotations \
         (`// error[CODE]: LINE:COL fragment` on the primary label's line):\n\n{failures}"
    );
}

/// Every expectation of a case: its own and those in the helper modules it imports.
fn all_expectations(case: &Case) -> Result<Vec<Expected>, String> {
    let mut out = expectations_of(&case.name, case.text.as_deref())?;
    if case.text.is_some() {
        out.extend(module_expectations(&check(case), &format!("{}.hnn", case.name))?);
    }
    Ok(out)
}

/// Every code that some UI spec expects.
fn expected_codes() -> BTreeSet<String> {
    cases().iter().filter_map(|c| all_expectations(c).ok()).flatten().map(|e| e.code).collect()
}

/// Codes that no input can produce yet. Each needs a UI spec once it can be produced;
/// the test below fails when a listed code gets one, so this list only shrinks.
const NOT_YET_EMITTED: &[Code] = &[];

#[test]
fn every_code_has_a_ui_spec() {
    let codes = expected_codes();
    let missing: Vec<&str> = Code::ALL
        .iter()
        .filter(|c| !NOT_YET_EMITTED.contains(c))
        .map(|c| c.as_str())
        .filter(|c| !codes.contains(*c))
        .collect();
    assert!(missing.is_empty(), "codes with no UI spec in tests/ui/ that expects them: {missing:?}");
    let stale: Vec<&str> = NOT_YET_EMITTED.iter().map(|c| c.as_str()).filter(|c| codes.contains(*c)).collect();
    assert!(stale.is_empty(), "{stale:?} now have UI specs: remove them from NOT_YET_EMITTED");
}

#[test]
fn ui_file_names_start_with_a_code_they_expect() {
    let known: BTreeSet<&str> = Code::ALL.iter().map(|c| c.as_str()).collect();
    let mut bad = Vec::new();
    for case in cases() {
        let code = case.name.split('_').next().unwrap_or_default().to_string();
        let slug_ok = case.name.len() > code.len() + 1;
        let expects = all_expectations(&case).map(|e| e.iter().any(|e| e.code == code)).unwrap_or(false);
        if !known.contains(code.as_str()) || !slug_ok || !expects {
            bad.push(case.name);
        }
    }
    assert!(bad.is_empty(), "UI specs must be named CODE_slug.hnn and expect CODE: {bad:?}");
}

#[test]
fn sidecars_belong_to_a_spec() {
    let mut orphans = Vec::new();
    for e in std::fs::read_dir(ui_dir()).into_iter().flatten().flatten() {
        let p = e.path();
        if p.extension().and_then(|x| x.to_str()) != Some("expected") {
            continue;
        }
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        let has_spec = p.with_extension("hnn").exists() || GENERATED.iter().any(|g| g.0 == stem);
        if !has_spec {
            orphans.push(stem.to_string());
        }
    }
    assert!(orphans.is_empty(), "sidecars without a spec: {orphans:?}");
}

#[test]
fn diagnostics_doc_mentions_every_code() {
    let path = root().join("docs/diagnostics.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_default();
    let missing: Vec<&str> =
        Code::ALL.iter().map(|c| c.as_str()).filter(|c| !doc.contains(&format!("## {c}"))).collect();
    assert!(missing.is_empty(), "{} has no `## CODE` section for {missing:?}", path.display());
}

/// Checks an in-memory spec (with a 1-input, 1-output network `nets/n.json`) that must
/// have no errors.
fn check_clean(spec: &str) -> hnnc::check::Model {
    let mut files = hnnc::check::MemFiles::new();
    files.insert("mem/spec.hnn", spec.as_bytes().to_vec());
    files.insert("mem/nets/n.json", common::json_net(1, 1).into_bytes());
    let c = check_file(Path::new("mem/spec.hnn"), &files, &options());
    assert!(!c.has_errors(), "{spec}\n{}", common::rendered(&c));
    c.model
}

/// Step counts are decided exactly in decimal: `1.2 / 0.1` is 12 although the doubles'
/// quotient is 11.999999999999998, and a period that is not a short decimal still
/// divides a horizon that is a whole number of it.
#[test]
fn decimal_step_counts_are_exact() {
    let spec = |every: &str, horizon: &str| {
        format!(
            "system Cart {{ state x: m; state t: s; input a: m/s in [-1, 1]; der x = a; der t = 1 }}
             network n = \"nets/n.json\"
             planner P for Cart {{
                 every {every}
                 behavior n(x) {{ slow if n < 0; fast otherwise }}
                 trigger every 0.3 s
                 mode slow {{ a = clamp(-x / 1 s, -0.1 m/s, 0.1 m/s) }}
                 mode fast {{ a = 0.5 }}
             }}
             scenario S for Cart {{
                 initial {{ x in [0.1, 0.3]; t = 0.1 }}
                 at t = 0.3 {{ x = 0 }}
                 at t = 0.7 {{ x = 0 }}
                 reach near {{ x <= 1 }} at 0.6 s
                 horizon {horizon}
             }}
             verify P on S {{ expect safe }}"
        )
    };
    let m = check_clean(&spec("0.1 s", "1.2 s"));
    let v = &m.verifies[0];
    assert_eq!(v.horizon_steps, 12);
    assert_eq!(v.update_steps, [2, 6]);
    assert_eq!(v.reach_steps, [6]);
    assert_eq!(v.trigger, Some(Trigger::Every { steps: 3 }));
    let m = check_clean(&spec("0.3 s", "0.9 s").replace("at t = 0.3 { x = 0 }", "at t = 0.4 { x = 0 }"));
    let v = &m.verifies[0];
    assert_eq!((v.horizon_steps, v.update_steps.as_slice(), v.reach_steps.as_slice()), (3, &[1, 2][..], &[2][..]));
    assert_eq!(v.trigger, Some(Trigger::Every { steps: 1 }));
    // A verify block's own period: 0.90000000000000006 is six periods of 0.15000000000000001
    // (and the planner's own period, 1e-17 s, divides the trigger interval too).
    let m = check_clean(
        &spec("1E-17 s", "0.90000000000000006 s")
            .replace("trigger every 0.3 s", "trigger every 0.30000000000000002 s")
            .replace("at t = 0.3 { x = 0 }\n", "\n")
            .replace("at t = 0.7 { x = 0 }", "at t = 0.40000000000000002 { x = 0 }")
            .replace("at 0.6 s", "at 0.60000000000000004 s")
            .replace("{ expect safe }", "{ expect safe; every 0.15000000000000001 s }"),
    );
    let v = &m.verifies[0];
    assert_eq!((v.horizon_steps, v.update_steps.as_slice(), v.reach_steps.as_slice()), (6, &[2][..], &[4][..]));
    assert_eq!(v.trigger, Some(Trigger::Every { steps: 2 }));
}

/// Hostile decimals build no huge numbers and never panic: a literal's exponent and
/// digits, and every exact result's size, are bounded (beyond them a value is inexact).
#[test]
fn hostile_decimals_stay_small() {
    let codes = |spec: &str| -> Vec<String> {
        let mut files = hnnc::check::MemFiles::new();
        files.insert("mem/spec.hnn", spec.as_bytes().to_vec());
        let c = check_file(Path::new("mem/spec.hnn"), &files, &options());
        c.diagnostics.iter().map(|d| d.code.as_str().to_string()).collect()
    };
    let run = |every: &str, horizon: &str| {
        codes(&format!(
            "const third = 1 / 3
             const c1 = third^64
             const c2 = c1^64
             const c3 = c2^64
             const c4 = c3^64
             system Cart {{ state x; input a in [-1, 1]; der x = a }}
             planner P for Cart {{ every {every}; a = 0 }}
             scenario S for Cart {{ initial {{ x in [0, 1] }}; horizon {horizon} }}
             verify P on S {{ expect safe }}"
        ))
    };
    assert_eq!(run("1 s", "1e-99999999 s"), ["E0608"]); // not positive (below every double)
    assert_eq!(run("1 s", "1e99999999 s"), ["E0008"]);
    assert_eq!(run("1e-300 s", "1e-300 s"), Vec::<String>::new());
    assert_eq!(run("1e-300 s", "1e300 s"), ["E0611"]);
    // 1 + 1e-500 is exact in no representation here: the horizon cannot be shown whole.
    assert_eq!(run("0.5 s", "(1 + 1e-500) * 1 s"), ["E0608"]);
    assert_eq!(run("0.5 s", &format!("1.{} s", "0".repeat(900))), Vec::<String>::new()); // exactly 1
    assert_eq!(run("0.5 s", &format!("1.{}1 s", "0".repeat(900))), ["E0608"]);
    assert_eq!(run("0.5 s", "(1 + c4) * 1 s"), ["E0608"]);
    assert_eq!(run("0.5 s", "(1 + c2 - c2) * 1 s"), Vec::<String>::new());
}

/// Rendered diagnostics of the most instructive specs, as a reader sees them.
const SNAPSHOTS: &[&str] = &[
    "E0004_syntax",
    "E0004_misspelt_keyword",
    "E0005_unclosed_brace",
    "E0101_unknown_name",
    "E0301_unit_mismatch",
    "E0403_network_arity",
    "E0501_mode_without_block",
    "E0601_non_linear_set",
    "E0607_update_off_step",
];

#[test]
fn rendered_diagnostics() {
    for name in SNAPSHOTS {
        let path = ui_dir().join(format!("{name}.hnn"));
        let c = check_file(&path, &DiskFiles, &options());
        insta::with_settings!({ omit_expression => true, description => format!("hnnc check tests/ui/{name}.hnn") }, {
            insta::assert_snapshot!(name.to_string(), common::rendered(&c));
        });
    }
}

#[test]
fn json_diagnostics() {
    let path = ui_dir().join("E0403_network_arity.hnn");
    let c = check_file(&path, &DiskFiles, &options());
    let json = hnnc::diag::render_json(&c.sources, &c.diagnostics).replace(&format!("{}/", root().display()), "");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap_or_default();
    assert_eq!(v["format"], "hnnc-diagnostics");
    assert_eq!(v["version"], 1);
    insta::assert_snapshot!("json_E0403_network_arity", json);
}

/// The hand-written networks the UI specs use have the shapes their names say
/// (`NAME_{inputs}x{outputs}.json`); `malformed.json` is broken on purpose.
#[test]
fn ui_networks_have_the_shapes_their_names_say() {
    use hnnc::check::netfile::{format_from_path, read_network};
    let dir = ui_dir().join("nets");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
        let path = e.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        let bytes = std::fs::read(&path).unwrap_or_default();
        let read = read_network(&bytes, format_from_path(&name), None);
        if name == "malformed.json" {
            assert!(read.is_err(), "{name} should not read");
            continue;
        }
        let net = match read {
            Ok(n) => n,
            Err(e) => panic!("{name}: {e}"),
        };
        if let Some((i, o)) = name.trim_end_matches(".json").rsplit('_').next().and_then(|s| s.split_once('x')) {
            assert_eq!((net.inputs.to_string(), net.outputs().to_string()), (i.to_string(), o.to_string()), "{name}");
        }
        seen += 1;
    }
    assert!(seen >= 5, "networks missing in {}", dir.display());
}
