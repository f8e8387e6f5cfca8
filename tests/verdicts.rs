//! What `hnnc verify` answers for window queries (`expect window [a, b]`, `no window`,
//! `no window [a, b]`): WINDOW with the certified window, or NO WINDOW, which is verdict
//! `unknown` when the safety analysis was SAFE; the report's `answer` field, the table,
//! the summary lines, `hnnc test` and the figure's title; exit codes that follow verdicts.
//! Numbers in human text are rounded (`report::num`), never 17 digits.

mod common;

use common::hnnc;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hnnc-verdicts-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `hnnc verify SPEC --report R` (plus `extra`): the output and the report's results.
fn verify(spec: &Path, dir: &Path, extra: &[&str]) -> (Output, Vec<Value>) {
    let report = dir.join("report.json");
    let (s, r) = (spec.display().to_string(), report.display().to_string());
    let mut args = vec!["verify", &s, "--quiet", "--report", &r];
    args.extend(extra);
    let out = hnnc(&args);
    let text = std::fs::read_to_string(&report).unwrap_or_else(|e| panic!("no report ({e}): {}", stdout(&out)));
    let doc: Value = serde_json::from_str(&text).unwrap();
    // The typed schema reads it back.
    assert!(serde_json::from_str::<hnnc::report::Report>(&text).is_ok());
    (out, doc["results"].as_array().cloned().unwrap_or_default())
}

/// `tests/engine/window.hnn` (exact safe windows of x in [0, 10]: [0, 3) and (5.5, 10])
/// with another `expect` and, optionally, another unsafe set, in `dir`.
fn window_spec(dir: &Path, name: &str, expect: &str, unsafe_set: Option<&str>) -> PathBuf {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("tests/engine/window.hnn")).unwrap();
    let net = root.join("tests/engine/nets/const_one.json");
    let mut text = text
        .replace("\"nets/const_one.json\"", &format!("{:?}", net.display().to_string()))
        .replace("expect window [7, 9.5]", expect);
    if let Some(set) = unsafe_set {
        text = text.replace("unsafe beyond { x >= 10.4 }", set);
    }
    assert!(text.contains(expect));
    let path = dir.join(format!("{name}.hnn"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The numbers of a printed list of intervals, `[a, b], [c, d]`.
fn printed_intervals(text: &str) -> Vec<[f64; 2]> {
    text.split(']')
        .filter_map(|part| part.split('[').nth(1))
        .filter_map(|inner| {
            let (a, b) = inner.split_once(", ")?;
            Some([a.trim().parse().ok()?, b.trim().parse().ok()?])
        })
        .collect()
}

#[test]
fn merge_single_reads_no_window() {
    let dir = temp_dir("merge");
    let (out, results) = verify(Path::new("specs/highway_merging.hnn"), &dir, &["--only", "MergeSingle on CommonRamp"]);
    assert_eq!(out.status.code(), Some(3), "NO WINDOW is no SAFE answer: {}", stdout(&out));
    let r = &results[0];
    assert_eq!(r["verdict"], "unknown");
    assert_eq!(r["answer"], "no window");
    assert_eq!(r["met"], Value::Bool(true), "`expect no window [140, 150]` is met by NO WINDOW");
    let reason = r["reason"].as_str().unwrap_or("");
    assert!(reason.starts_with("no certified window of `merge_at` holds [140, 150]; certified: none"), "{reason}");
    assert_eq!(r["windows"].as_array().map(Vec::len), Some(0), "no window is certified: {}", r["windows"]);
    let text = stdout(&out);
    let row = text.lines().find(|l| l.starts_with("MergeSingle on CommonRamp ")).unwrap_or("");
    assert!(row.contains(" NO WINDOW ") && row.contains("no window [140, 150]") && row.contains(" yes "), "{text}");
    assert!(text.contains("MergeSingle on CommonRamp: NO WINDOW: no certified window"), "{text}");
    assert!(text.contains("safe windows of `merge_at`: none certified\n"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_found_window_is_safe_and_printed_inward() {
    let dir = temp_dir("found");
    let (out, results) = verify(&common::root().join("tests/engine/window.hnn"), &dir, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    let r = &results[0];
    assert_eq!(
        (r["verdict"].as_str(), r["answer"].as_str(), r["met"].as_bool()),
        (Some("safe"), Some("window"), Some(true))
    );
    let certified: Vec<[f64; 2]> = serde_json::from_value(r["windows"].clone()).unwrap();
    let holding: Vec<&[f64; 2]> = certified.iter().filter(|w| w[0] <= 7.0 && 9.5 <= w[1]).collect();
    assert_eq!(holding.len(), 1, "{certified:?}");
    let text = stdout(&out);
    let row = text.lines().find(|l| l.starts_with("Cruise on Obstacle ")).unwrap_or("");
    let shown = row.split("WINDOW ").nth(1).map(|s| s.split("  ").next().unwrap_or("")).unwrap_or("");
    // The answer is the one window that holds [7, 9.5], printed inside it and short.
    let printed = printed_intervals(shown);
    assert_eq!(printed.len(), 1, "{row}");
    let (p, w) = (printed[0], holding[0]);
    assert!(w[0] <= p[0] && p[1] <= w[1] && p[0] <= 7.0 && 9.5 <= p[1], "{p:?} is not inside {w:?}: {row}");
    assert!(shown.len() <= "[5.555, 10]".len() + 1, "not rounded: {row}");
    // Neither the table, the summary nor the reason has a 17-digit number.
    for line in text.lines() {
        assert!(!line.split(|c: char| !c.is_ascii_digit()).any(|d| d.len() > 7), "{line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tests/engine/FILE` as `dir/NAME.hnn` with its `expect window [..]` replaced by `expect`
/// (and its network found from there).
fn with_expect(dir: &Path, name: &str, file: &str, expect: &str) -> PathBuf {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("tests/engine").join(file)).unwrap();
    let net = root.join("tests/engine/nets/const_one.json");
    let at = text.find("{ expect window [").unwrap_or_else(|| panic!("{file}: no window expectation"));
    let close = at + text[at..].find(']').unwrap_or(0) + 1;
    let text = format!("{}{{ {expect}{}", &text[..at], &text[close..])
        .replace("\"nets/const_one.json\"", &format!("{:?}", net.display().to_string()));
    let path = dir.join(format!("{name}.hnn"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `hnnc simulate SPEC --samples N`: the number of trajectories that meet the queried
/// window's avoided set inside its range.
fn sampled_hits(spec: &Path, samples: &str) -> u64 {
    let out = hnnc(&["simulate", &spec.display().to_string(), "--samples", samples]);
    let text = stdout(&out);
    text.lines()
        .find_map(|l| l.trim().strip_prefix("window `clear` [")?.split("]: ").nth(1)?.split(' ').next()?.parse().ok())
        .unwrap_or_else(|| panic!("no window line: {text}"))
}

/// Windows as tight as the dynamics allow (issue 16, item 5). Over a linear plant with an
/// exactly known avoided region (each spec's doc comment derives it: x in [3, 5.5] for
/// window.hnn, [10, 35] for window_wide.hnn, whose cell is 2 m wide in x), the certified
/// windows' ends lie within 2 % of the region's width from the exact ends, and never
/// across them: the exact ends themselves are reached by avoided states, so a window that
/// held one would be unsound. Sampled trajectories never meet the avoided set inside either
/// certified window, and do meet it in a range that reaches 2 % past an exact end (the
/// check has teeth).
#[test]
fn window_ends_are_within_two_percent_of_the_exact_ones() {
    for (file, exact, range) in
        [("window.hnn", [3.0, 5.5], [0.0, 10.0]), ("window_wide.hnn", [10.0, 35.0], [0.0, 50.0])]
    {
        let dir = temp_dir(&format!("tight-{}", file.trim_end_matches(".hnn")));
        let (out, results) = verify(&common::root().join("tests/engine").join(file), &dir, &[]);
        assert_eq!(out.status.code(), Some(0), "{file}: {}", stdout(&out));
        let certified: Vec<[f64; 2]> = serde_json::from_value(results[0]["windows"].clone()).unwrap();
        assert_eq!(certified.len(), 2, "{file}: {certified:?}");
        let (below, above) = (certified[0], certified[1]);
        assert_eq!((below[0], above[1]), (range[0], range[1]), "{file}: {certified:?}");
        assert!(below[1] < exact[0] && exact[1] < above[0], "{file}: {certified:?} crosses the exact ends {exact:?}");
        let slack = 0.02 * (exact[1] - exact[0]);
        assert!(
            exact[0] - below[1] <= slack && above[0] - exact[1] <= slack,
            "{file}: {certified:?} is more than {slack} from the exact ends {exact:?}"
        );
        let queries = [
            (below, true),
            (above, true),
            ([range[0], exact[0] + slack], false),
            ([exact[1] - slack, range[1]], false),
        ];
        for (k, (w, inside)) in queries.into_iter().enumerate() {
            let spec = with_expect(&dir, &format!("query{k}"), file, &format!("expect window [{}, {}]", w[0], w[1]));
            let hits = sampled_hits(&spec, "2000");
            if inside {
                assert_eq!(hits, 0, "{file}: samples meet the avoided set inside the certified window {w:?}");
            } else {
                assert!(hits > 0, "{file}: no sample meets the avoided set in {w:?}, across an exact end");
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn no_window_expectations_and_their_answers() {
    let dir = temp_dir("queries");
    // No certified window holds [1, 5] (the avoided set has x in [3, 5.5]): NO WINDOW, met.
    let spec = window_spec(&dir, "none_holding", "expect no window [1, 5]", None);
    let (out, r) = verify(&spec, &dir, &[]);
    assert_eq!(out.status.code(), Some(3), "{}", stdout(&out));
    assert_eq!((r[0]["verdict"].as_str(), r[0]["answer"].as_str()), (Some("unknown"), Some("no window")));
    assert_eq!(r[0]["met"], Value::Bool(true));
    let reason = r[0]["reason"].as_str().unwrap_or("");
    assert!(reason.starts_with("no certified window of `clear` holds [1, 5]; certified: [0, "), "{reason}");
    assert!(stdout(&out).contains(" NO WINDOW "), "{}", stdout(&out));
    // `no window [7, 9.5]` is answered by the window that holds it: SAFE, not met.
    let spec = window_spec(&dir, "one_holding", "expect no window [7, 9.5]", None);
    let (out, r) = verify(&spec, &dir, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    assert_eq!((r[0]["verdict"].as_str(), r[0]["answer"].as_str()), (Some("safe"), Some("window")));
    assert_eq!(r[0]["met"], Value::Bool(false));
    // `no window` without a range is answered by every certified window.
    let spec = window_spec(&dir, "any", "expect no window", None);
    let (out, r) = verify(&spec, &dir, &[]);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!((r[0]["answer"].as_str(), r[0]["met"].as_bool()), (Some("window"), Some(false)));
    let text = stdout(&out);
    let row = text.lines().find(|l| l.starts_with("Cruise on Obstacle ")).unwrap_or("");
    let shown = row.split("WINDOW ").nth(1).unwrap_or("");
    assert_eq!(printed_intervals(shown).len(), 2, "both windows: {row}");
    // A window query that is UNSAFE stays UNSAFE (the counterexample decides).
    let spec = window_spec(&dir, "unsafe", "expect window [7, 9.5]", Some("unsafe beyond { x >= 9 }"));
    let (out, r) = verify(&spec, &dir, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    assert_eq!((r[0]["verdict"].as_str(), r[0]["answer"].as_str()), (Some("unsafe"), Some("unsafe")));
    assert!(stdout(&out).contains(" UNSAFE "), "{}", stdout(&out));
    // `hnnc test` compares with `expect` as before and prints the answers.
    let o = hnnc(&["test", &dir.display().to_string()]);
    let text = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.lines().any(|l| l.starts_with("ok ") && l.contains("none_holding") && l.contains("NO WINDOW in")),
        "{text}"
    );
    assert!(
        text.lines().any(|l| l.starts_with("FAIL") && l.contains("one_holding") && l.contains(": WINDOW [")),
        "{text}"
    );
    assert!(
        text.lines().any(|l| l.starts_with("FAIL") && l.contains("unsafe.hnn") && l.contains("UNSAFE in")),
        "{text}"
    );
    assert_eq!(text.lines().last(), Some("1 passed, 3 failed"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_figure_title_reads_as_the_answer() {
    let dir = temp_dir("title");
    let spec = window_spec(&dir, "title", "expect no window [1, 5]", None);
    let figs = dir.join("figs");
    let (out, r) = verify(&spec, &dir, &["--plot", &figs.display().to_string(), "--axes", "t,x"]);
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(r[0]["answer"], "no window");
    let svg = std::fs::read_to_string(figs.join("Cruise_on_Obstacle.svg")).unwrap();
    assert!(svg.contains("Cruise on Obstacle: NO WINDOW"), "title");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn flowpipe_always_draws_the_reach_set_with_the_counterexample() {
    let dir = temp_dir("always");
    let spec = common::root().join("tests/engine/single_gap.hnn");
    let figs = dir.join("figs");
    let f = figs.display().to_string();
    let (out, r) = verify(&spec, &dir, &["--plot", &f, "--flowpipe-always"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(r[0]["verdict"], "unsafe");
    let entries = r[0]["flowpipe"].as_array().map_or(0, Vec::len);
    assert!(entries >= 4, "{}", r[0]["flowpipe"]);
    let svg = std::fs::read_to_string(figs.join("Single_on_Gap.svg")).unwrap();
    assert!(svg.contains("Single on Gap: UNSAFE") && svg.contains("counterexample") && svg.contains("reachable set"));
    assert!(svg.matches("<rect").count() >= entries);
    // Without the flag: the counterexample alone.
    let (out, r) = verify(&spec, &dir, &["--plot", &f]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(r[0]["flowpipe"].as_array().map(Vec::len), Some(0));
    let svg = std::fs::read_to_string(figs.join("Single_on_Gap.svg")).unwrap();
    assert!(svg.contains("counterexample") && !svg.contains("reachable set"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// x' = 1 from x0 in [0, 0.1] enters `x >= 0.5` before t = 0.5 s; y' = sqrt(2 - x) cannot be
/// modelled once x may reach 2, and no split helps (refinement there runs into the time
/// limit): the reach sets after the counterexample stop, and the report says where.
const RAMP: &str = "system Ramp {\n    state x\n    state y\n    input u in [-2, 2]\n    der x = u\n    \
                    der y = sqrt(2 - x)\n}\nplanner Push for Ramp {\n    every 0.5 s\n    u = 1\n}\n\
                    scenario Climb for Ramp {\n    initial { x in [0, 0.1]; y = 0 }\n    unsafe high { x >= 0.5 }\n    \
                    horizon 3 s\n}\nverify Push on Climb { expect unsafe }\n";

#[test]
#[allow(clippy::disallowed_methods)] // the exact solution, a plain reference
fn flowpipe_always_that_stops_keeps_the_covered_steps() {
    let dir = temp_dir("stopped");
    let spec = dir.join("ramp.hnn");
    std::fs::write(&spec, RAMP).unwrap();
    let (out, r) = verify(&spec, &dir, &["--flowpipe-always", "--time-limit", "3"]);
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    let b = &r[0];
    assert_eq!(b["verdict"], "unsafe");
    let stopped = &b["flowpipe_stopped"];
    let at = stopped["step"].as_u64().unwrap_or_else(|| panic!("no flowpipe_stopped: {b}"));
    let why = stopped["why"].as_str().unwrap_or("");
    assert!(why.contains("time limit") || why.contains("flowpipe failed"), "{why}");
    let reason = b["reason"].as_str().unwrap_or("");
    assert!(reason.contains(&format!("the reach sets stopped at step {at}")), "{reason}");
    let entries = b["flowpipe"].as_array().cloned().unwrap_or_default();
    // x may reach 2 only from t = 1.9 s (step 3): the steps before are computed.
    assert!(!entries.is_empty() && at >= 3, "{}", b["flowpipe"]);
    for (k, e) in entries.iter().enumerate() {
        let step = e["step"].as_u64().unwrap_or(u64::MAX);
        assert_eq!(step, k as u64, "one entry per step, no step left out: {}", b["flowpipe"]);
        assert!(step < at, "an entry at or after the step where the run stopped: {e}");
        let t: [f64; 2] = serde_json::from_value(e["t"].clone()).unwrap();
        let bx: Vec<[f64; 2]> = serde_json::from_value(e["box"].clone()).unwrap();
        // The exact solution: x = x0 + t, y = 2/3 ((2 - x0)^1.5 - (2 - x0 - t)^1.5).
        for i in 0..=10 {
            for x0 in [0.0, 0.03, 0.1] {
                let s = t[0] + (t[1] - t[0]) * i as f64 / 10.0;
                let (x, y) = (x0 + s, 2.0 / 3.0 * ((2.0 - x0).powf(1.5) - (2.0 - x0 - s).powf(1.5)));
                let inside = |v: f64, iv: [f64; 2]| iv[0] - 1e-9 <= v && v <= iv[1] + 1e-9;
                assert!(inside(x, bx[0]) && inside(y, bx[1]), "t = {s}, x0 = {x0}: ({x}, {y}) outside {e}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
