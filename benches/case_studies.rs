//! Robustness of the case studies over training seeds (issue 15): for every seed, retrains
//! every planner of `specs/left_turn.hnn` and `specs/highway_merging.hnn` with
//! `hnnc train --seed S` (in a scratch copy of the spec), then runs every verify block:
//! `hnnc verify` (verdict, the modes among the flowpipe's branches, time) and
//! `hnnc simulate --samples 1000000` (the fraction of sampled trajectories that violate).
//! Writes the table between the `seeds` markers of `docs/case-studies.md`.
//!
//! `cargo bench --bench case_studies [-- --seeds 1,2,3 --samples N --time-limit S]`.
//! Defaults: seeds 1 to 8, 10^6 samples, the 60 s time limit of the peer benchmarks.
//! Seed 1 is the one the committed networks were trained with (`seed 1` in the specs), so
//! its rows are those of the committed files. About 4 minutes per seed on 2 cores.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SPECS: [&str; 2] = ["left_turn.hnn", "highway_merging.hnn"];
const BEGIN: &str = "<!-- seeds:begin (cargo bench --bench case_studies; do not edit by hand) -->";
const END: &str = "<!-- seeds:end -->";

struct Row {
    seed: u64,
    spec: &'static str,
    block: String,
    answer: String,
    modes: String,
    violating: String,
    time_s: f64,
}

fn arg(args: &[String], key: &str) -> Option<String> {
    args.iter().position(|a| a == key).and_then(|i| args.get(i + 1)).cloned()
}

fn hnnc(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run hnnc {args:?}: {e}"))
}

/// A scratch copy of `specs/` (specs and network folders) for one seed.
fn scratch(root: &Path, seed: u64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-case-studies-{}-{seed}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let specs = dir.join("specs");
    for folder in ["nets/left_turn", "nets/merge"] {
        std::fs::create_dir_all(specs.join(folder)).expect("scratch folder");
    }
    for spec in SPECS {
        std::fs::copy(root.join("specs").join(spec), specs.join(spec)).expect("copy spec");
    }
    if root.join("stdlib").is_dir() {
        let _ = std::fs::create_dir_all(dir.join("stdlib"));
        for e in std::fs::read_dir(root.join("stdlib")).into_iter().flatten().flatten() {
            let _ = std::fs::copy(e.path(), dir.join("stdlib").join(e.file_name()));
        }
    }
    dir
}

/// The samples that violate, from `hnnc simulate`'s output for one block: for a window
/// query (`window NAME [a, b]: N trajectories meet its avoided set there`) those that meet
/// the avoided set inside the queried range, otherwise `violations: N; ...`.
fn violations(out: &str) -> Option<u64> {
    let window = out.lines().find_map(|l| {
        let l = l.trim().strip_prefix("window `")?;
        l.split("]: ").nth(1)?.split(' ').next()?.parse().ok()
    });
    window.or_else(|| {
        out.lines().find_map(|l| l.trim().strip_prefix("violations: ")?.split(';').next()?.trim().parse().ok())
    })
}

fn run_seed(root: &Path, seed: u64, samples: u64, limit: f64, rows: &mut Vec<Row>) {
    let dir = scratch(root, seed);
    for spec in SPECS {
        let rel = format!("specs/{spec}");
        let t0 = Instant::now();
        let out = hnnc(&dir, &["train", &rel, "--seed", &seed.to_string()]);
        assert!(out.status.success(), "train {spec} seed {seed}: {}", String::from_utf8_lossy(&out.stderr));
        eprintln!("seed {seed}: trained {spec} in {:.0} s", t0.elapsed().as_secs_f64());
        let report = dir.join(format!("{spec}.json"));
        let lim = limit.to_string();
        let out =
            hnnc(&dir, &["verify", &rel, "--quiet", "--time-limit", &lim, "--report", &report.display().to_string()]);
        assert!(
            matches!(out.status.code(), Some(0 | 1 | 3)),
            "verify {spec}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&report).expect("report");
        let doc: serde_json::Value = serde_json::from_str(&text).expect("report JSON");
        for r in doc["results"].as_array().into_iter().flatten() {
            let block =
                format!("{} on {}", r["planner"].as_str().unwrap_or("?"), r["scenario"].as_str().unwrap_or("?"));
            let answer = r["answer"].as_str().or(r["verdict"].as_str()).unwrap_or("?").to_uppercase();
            let mut modes: Vec<String> = r["flowpipe"]
                .as_array()
                .into_iter()
                .flatten()
                .flat_map(|e| e["branch"].as_array().cloned().unwrap_or_default())
                .filter_map(|m| m.as_str().map(str::to_string))
                .collect();
            modes.sort();
            modes.dedup();
            let sim = hnnc(&dir, &["simulate", &rel, "--samples", &samples.to_string(), "--only", &block]);
            let violating = match violations(&String::from_utf8_lossy(&sim.stdout)) {
                Some(v) => format!("{v} / {samples} ({:.4}%)", 100.0 * v as f64 / samples as f64),
                None => "-".into(),
            };
            let row = Row {
                seed,
                spec,
                block,
                answer,
                modes: if modes.is_empty() { "-".into() } else { modes.join(", ") },
                violating,
                time_s: r["wall_s"].as_f64().unwrap_or(f64::NAN),
            };
            eprintln!(
                "  {} {}: {} [{}] {} in {:.2} s",
                row.spec, row.block, row.answer, row.modes, row.violating, row.time_s
            );
            rows.push(row);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn table(rows: &[Row], samples: u64, limit: f64) -> String {
    let mut s = String::new();
    let date = Command::new("date").args(["-u", "+%Y-%m-%d %H:%M UTC"]).output().ok();
    let date = date.map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()).unwrap_or_default();
    let rev = Command::new("git").args(["rev-parse", "--short", "HEAD"]).output().ok();
    let rev = rev.map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()).unwrap_or_default();
    let _ = writeln!(s, "{BEGIN}");
    let _ = writeln!(
        s,
        "Measured {date} at `{rev}` on 2 cores: `hnnc train --seed S`, then `hnnc verify --time-limit {limit}` \
         and `hnnc simulate --samples {samples}` per block. Seed 1 is the committed networks. Modes: the modes \
         among the flowpipe's branches (`-`: no flowpipe, as after an early counterexample). Violating samples: \
         those that enter an unsafe set, or for a window query (merging) those that meet the window's avoided \
         set inside the queried range.\n"
    );
    let _ = writeln!(s, "| seed | spec | block | answer | modes in the flowpipe | violating samples | time (s) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.2} |",
            r.seed,
            r.spec.trim_end_matches(".hnn"),
            r.block,
            r.answer,
            r.modes,
            r.violating,
            r.time_s
        );
    }
    let _ = write!(s, "{END}");
    s
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: Vec<u64> = arg(&args, "--seeds")
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| (1..=8).collect());
    let samples: u64 = arg(&args, "--samples").and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let limit: f64 = arg(&args, "--time-limit").and_then(|s| s.parse().ok()).unwrap_or(60.0);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut rows = Vec::new();
    for &seed in &seeds {
        run_seed(root, seed, samples, limit, &mut rows);
    }
    let doc = root.join("docs/case-studies.md");
    let text = std::fs::read_to_string(&doc).unwrap_or_default();
    let new = table(&rows, samples, limit);
    let out = match (text.find(BEGIN), text.find(END)) {
        (Some(a), Some(b)) if b > a => format!("{}{new}{}", &text[..a], &text[b + END.len()..]),
        _ => format!("{text}\n{new}\n"),
    };
    std::fs::write(&doc, out).expect("write docs/case-studies.md");
    println!("{new}");
}
