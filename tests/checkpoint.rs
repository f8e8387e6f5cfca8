//! Splitting a cell where it stood (`docs/engine.md`, section 3): a cell that fails late
//! is halved at a checkpoint between its start and the failure, its models restricted to
//! each half of one variable (`TaylorModel::halve`), and the steps before the checkpoint
//! are kept in the flowpipe. On a corner of TORA (the 3x100 ReLU controller), whose cells
//! fail late, the run splits that way, answers SAFE, and every sampled trajectory lies
//! in the reported flowpipe at every recorded time: the halves cover the whole cell, the
//! kept prefix holds the steps before them.

mod common;

use common::hnnc;
use serde_json::Value;
use std::path::PathBuf;

/// `specs/benchmarks/tora.hnn`'s plant and ReLU planner on 1/256 of its initial box.
fn spec(net: &str) -> String {
    format!(
        "
system TORA {{
    state x1; state x2; state x3; state x4
    input u
    der x1 = x2
    der x2 = -x1 + 0.1 * sin(x3)
    der x3 = x4
    der x4 = u
}}
network tora_relu = \"{net}\" {{ format polar }}
planner C for TORA {{ every 1 s; u = tora_relu(x1, x2, x3, x4) - 10 }}
scenario Corner for TORA {{
    initial {{ x1 in [0.6, 0.625]; x2 in [-0.7, -0.675]; x3 in [-0.4, -0.375]; x4 in [0.5, 0.525] }}
    unsafe x1_hi {{ x1 > 2 }}
    unsafe x1_lo {{ x1 < -2 }}
    unsafe x2_hi {{ x2 > 2 }}
    unsafe x2_lo {{ x2 < -2 }}
    unsafe x3_hi {{ x3 > 2 }}
    unsafe x3_lo {{ x3 < -2 }}
    unsafe x4_hi {{ x4 > 2 }}
    unsafe x4_lo {{ x4 < -2 }}
    horizon 20 s
}}
verify C on Corner {{}}
"
    )
}

#[test]
fn a_cell_split_where_it_stood_keeps_every_trajectory() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let net = root.join("specs/benchmarks/nets/TORA_ReLU_controller.polar");
    let dir = common::temp_dir("checkpoint-tora");
    let path = dir.join("tora_corner.hnn");
    std::fs::write(&path, spec(&net.display().to_string())).expect("write spec");
    let (p, report, samples) = (path.display().to_string(), dir.join("report.json"), dir.join("samples.json"));
    let v = hnnc(&[
        "verify",
        &p,
        "--quiet",
        "--jobs",
        "1",
        "--time-limit",
        "600",
        "--report",
        &report.display().to_string(),
    ]);
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    let block = &doc["results"][0];
    assert_eq!(block["verdict"], "safe", "{}\n{}", block["reason"], String::from_utf8_lossy(&v.stderr));
    assert_eq!(v.status.code(), Some(0));
    let rounds = block["tuning"]["rounds"].as_array().expect("rounds");
    let resumed: u64 = rounds.iter().map(|r| r["resumed"].as_u64().unwrap_or(0)).sum();
    assert!(resumed >= 1, "no cell was split at a checkpoint: {rounds:?}");
    let s = hnnc(&["simulate", &p, "--samples", "400", "--out", &samples.display().to_string()]);
    assert_eq!(s.status.code(), Some(0), "{}", String::from_utf8_lossy(&s.stderr));
    let sim: Value = serde_json::from_str(&std::fs::read_to_string(&samples).expect("samples")).expect("JSON");
    let checked = common::assert_samples_in_flowpipe(block, &sim);
    // `simulate` writes 100 of its samples, each at the 21 control steps.
    assert!(checked >= 100 * 21, "{checked} sampled states checked");
    let _ = std::fs::remove_dir_all(&dir);
}
