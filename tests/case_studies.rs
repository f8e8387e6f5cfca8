//! The left turn shows the paper's contrast on one scenario (issue 15's acceptance): the
//! hierarchical planner is SAFE with at least three modes among its flowpipe's branches,
//! and the single planner on the same scenario is UNSAFE with a validated counterexample,
//! whose figure (`--flowpipe-always`) carries the reach sets too.

use std::path::Path;
use std::process::Command;

fn verify(block: &str, extra: &[&str], name: &str) -> (Option<i32>, serde_json::Value) {
    let dir = std::env::temp_dir().join(format!("hnnc-case-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let report = dir.join("r.json");
    let out = Command::new(env!("CARGO_BIN_EXE_hnnc"))
        .args(["verify", "specs/left_turn.hnn", "--quiet", "--only", block, "--report"])
        .arg(&report)
        .args(extra)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")))
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (out.status.code(), doc["results"][0].clone())
}

#[test]
fn hierarchical_safe_with_three_modes_where_the_single_planner_is_unsafe() {
    let (code, h) = verify("Hierarchical on CommonShrinking", &[], "hier");
    assert_eq!((code, h["verdict"].as_str()), (Some(0), Some("safe")), "{}", h["reason"]);
    let mut modes: Vec<&str> = h["flowpipe"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["branch"].as_array().unwrap().iter().filter_map(|m| m.as_str()))
        .collect();
    modes.sort_unstable();
    modes.dedup();
    assert_eq!(modes, ["proceed", "stop", "yield"]);
    let (code, s) = verify("Single on CommonShrinking", &["--flowpipe-always"], "single");
    assert_eq!((code, s["verdict"].as_str()), (Some(1), Some("unsafe")), "{}", s["reason"]);
    assert_eq!(s["scenario"], h["scenario"]);
    let c = &s["counterexample"];
    assert!(c["proof"].is_object(), "a validated counterexample: {c}");
    assert!(!s["flowpipe"].as_array().unwrap().is_empty(), "--flowpipe-always keeps the reach sets");
}
