//! The left turn shows the paper's contrast on one scenario (issue 15's acceptance): the
//! hierarchical planner is SAFE with at least three modes among its flowpipe's branches,
//! and the single planner on the same scenario is UNSAFE with a validated counterexample,
//! whose figure (`--flowpipe-always`) carries the reach sets too. The merging does on its
//! common set: the hierarchical planner certifies the merge window at the ramp's end with
//! both branches, the single planner does not, and samples show why.

use std::path::Path;
use std::process::Command;

fn verify(block: &str, extra: &[&str], name: &str) -> (Option<i32>, serde_json::Value) {
    verify_in("specs/left_turn.hnn", block, extra, name)
}

fn verify_in(spec: &str, block: &str, extra: &[&str], name: &str) -> (Option<i32>, serde_json::Value) {
    let dir = std::env::temp_dir().join(format!("hnnc-case-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("r.json");
    let out = Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(["verify", spec, "--quiet", "--only", block, "--report"])
        .arg(&report)
        .args(extra)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")))
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (out.status.code(), doc["results"][0].clone())
}

fn modes(r: &serde_json::Value) -> Vec<String> {
    let mut modes: Vec<String> = r["flowpipe"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["branch"].as_array().unwrap().iter().filter_map(|m| m.as_str().map(str::to_string)))
        .collect();
    modes.sort_unstable();
    modes.dedup();
    modes
}

/// `window NAME [a, b]: N trajectories meet its avoided set there` from `hnnc simulate`.
fn window_hits(block: &str) -> u64 {
    let out = Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(["simulate", "specs/highway_merging.hnn", "--samples", "100000", "--only", block])
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.trim().strip_prefix("window `merge_at` [140, 150]: ")?.split(' ').next()?.parse().ok())
        .unwrap_or_else(|| panic!("no window line: {text}"))
}

#[test]
fn merging_window_certified_for_the_hierarchical_planner_only() {
    let (code, h) = verify_in("specs/highway_merging.hnn", "MergeHierarchical on CommonRamp", &[], "mhier");
    assert_eq!((code, h["answer"].as_str()), (Some(0), Some("window")), "{}", h["reason"]);
    assert_eq!(modes(&h), ["proceed", "yield"]);
    let (code, s) = verify_in("specs/highway_merging.hnn", "MergeSingle on CommonRamp", &[], "msingle");
    assert_eq!((code, s["answer"].as_str(), s["verdict"].as_str()), (Some(3), Some("no window"), Some("unknown")));
    // Sampled: the single network keeps some trajectories beside the truck at the ramp's
    // end, the hierarchical planner none.
    assert!(window_hits("MergeSingle on CommonRamp") > 0);
    assert_eq!(window_hits("MergeHierarchical on CommonRamp"), 0);
}

#[test]
fn hierarchical_safe_with_three_modes_where_the_single_planner_is_unsafe() {
    let (code, h) = verify("Hierarchical on CommonShrinking", &[], "hier");
    assert_eq!((code, h["verdict"].as_str()), (Some(0), Some("safe")), "{}", h["reason"]);
    assert_eq!(modes(&h), ["proceed", "stop", "yield"]);
    let (code, s) = verify("Single on CommonShrinking", &["--flowpipe-always"], "single");
    assert_eq!((code, s["verdict"].as_str()), (Some(1), Some("unsafe")), "{}", s["reason"]);
    assert_eq!(s["scenario"], h["scenario"]);
    let c = &s["counterexample"];
    assert!(c["proof"].is_object(), "a validated counterexample: {c}");
    assert!(!s["flowpipe"].as_array().unwrap().is_empty(), "--flowpipe-always keeps the reach sets");
}
