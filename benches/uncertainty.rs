//! Uncertainty (issue 16): what parameters, disturbances and sensor noise cost. For each
//! spec with an exactly known answer under `tests/engine/`, `hnnc verify` is run `RUNS`
//! times (the median time, the answer, cell runs); the parameter spec is also run as its
//! state-rewritten twin (`param k in R` as `state k`, `der k = 0`, `k in R` in the initial
//! set), which must give the same answer. Writes the table between the `uncertainty`
//! markers of `docs/performance.md`.
//!
//! `cargo bench --bench uncertainty`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const RUNS: usize = 5;
const BEGIN: &str = "<!-- uncertainty:begin (cargo bench --bench uncertainty; do not edit by hand) -->";
const END: &str = "<!-- uncertainty:end -->";

/// (spec under tests/engine, block, what it shows)
const CASES: [(&str, &str, &str); 6] = [
    ("param_timed.hnn", "Idle on Reverse", "parameter k in [0.9, 1.1]"),
    ("disturbance_signal.hnn", "Idle on Turn", "disturbance whose switching signal is unsafe"),
    ("disturbance_signal.hnn", "Idle on Calm", "disturbance, every signal safe"),
    ("disturbance_signal.hnn", "IdleConstant on TurnConstant", "the same plant, w a parameter"),
    ("noise_input.hnn", "Measured on Low", "noise on a network input, safe"),
    ("noise_input.hnn", "Measured on Lower", "noise on a network input, unsafe"),
];

/// Median wall time, answer and cell runs of one block.
fn measure(spec: &Path, block: &str, scratch: &Path) -> (f64, String, u64) {
    let report = scratch.join("r.json");
    let mut times = Vec::new();
    let mut last = serde_json::Value::Null;
    for _ in 0..RUNS {
        let out = Command::new(env!("CARGO_BIN_EXE_hnnc"))
            .args(["verify", &spec.display().to_string(), "--quiet", "--only", block, "--report"])
            .arg(&report)
            .output()
            .expect("hnnc runs");
        assert!(matches!(out.status.code(), Some(0 | 1 | 3)), "{}", String::from_utf8_lossy(&out.stderr));
        let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        last = doc["results"][0].clone();
        times.push(last["wall_s"].as_f64().unwrap_or(f64::NAN));
    }
    times.sort_by(f64::total_cmp);
    let answer = last["answer"].as_str().or(last["verdict"].as_str()).unwrap_or("?").to_uppercase();
    (times[RUNS / 2], answer, last["stats"]["cells"].as_u64().unwrap_or(0))
}

/// The parameter spec with its parameter written as a state with derivative 0.
fn state_twin(root: &Path, scratch: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root.join("tests/engine/param_timed.hnn")).unwrap();
    let twin = text
        .replace("    param k in [0.9, 1.1]\n", "    state k\n")
        .replace("    der t = 1\n", "    der t = 1\n    der k = 0\n")
        .replace("g = 1; t = 0 }", "g = 1; t = 0; k in [0.9, 1.1] }")
        .replace("\"nets/", &format!("\"{}/", root.join("tests/engine/nets").display()));
    assert_ne!(twin, text);
    let path = scratch.join("param_as_state.hnn");
    std::fs::write(&path, twin).unwrap();
    path
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scratch = std::env::temp_dir().join(format!("hnnc-uncertainty-bench-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let mut rows: Vec<(String, String, f64, String, u64)> = Vec::new();
    for (spec, block, what) in CASES {
        let (t, a, c) = measure(&root.join("tests/engine").join(spec), block, &scratch);
        eprintln!("{spec} {block}: {a} in {t:.3} s, {c} cells");
        rows.push((format!("`{spec}` {block}"), what.to_string(), t, a, c));
    }
    let (t, a, c) = measure(&state_twin(root, &scratch), "Idle on Reverse", &scratch);
    rows.insert(1, ("the same, k as a state (`der k = 0`)".into(), "its state-rewritten twin".into(), t, a, c));
    let _ = std::fs::remove_dir_all(&scratch);

    let date = Command::new("date").args(["-u", "+%Y-%m-%d"]).output().ok();
    let date = date.map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()).unwrap_or_default();
    let mut s = String::new();
    let _ = writeln!(s, "{BEGIN}");
    let _ = writeln!(s, "Measured {date} on 2 cores, median of {RUNS} runs of `hnnc verify --only BLOCK`.\n");
    let _ = writeln!(s, "| block | what | answer | time (s) | cell runs |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (b, w, t, a, c) in &rows {
        let _ = writeln!(s, "| {b} | {w} | {a} | {t:.3} | {c} |");
    }
    let _ = write!(s, "{END}");
    let doc = root.join("docs/performance.md");
    let text = std::fs::read_to_string(&doc).unwrap_or_default();
    let out = match (text.find(BEGIN), text.find(END)) {
        (Some(a), Some(b)) if b > a => format!("{}{s}{}", &text[..a], &text[b + END.len()..]),
        _ => format!("{text}\n## Uncertainty (`cargo bench --bench uncertainty`)\n\n{s}\n"),
    };
    std::fs::write(&doc, out).expect("write docs/performance.md");
    println!("{s}");
}
